#include "rangepose/cost_functions/odometry_residual.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/gradient_checker.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <array>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "rangepose/cost_functions/pose2_manifold.h"
#include "rangepose/testing/instances.h"

namespace rangepose {
namespace {

using testing::Uniform;

Pose2 RandomPose(std::mt19937_64& rng) {
  return Pose2{Uniform(rng, -10, 10), Uniform(rng, -10, 10),
               Uniform(rng, -M_PI, M_PI)};
}

// A random SPD covariance with standard deviations ~ 0.01-0.2 and
// correlations.
Eigen::Matrix3d RandomCovariance(std::mt19937_64& rng) {
  // Drawn last to first (see testing::DrawVector2).
  const double sd_theta = Uniform(rng, 0.005, 0.05);
  const double sd_y = Uniform(rng, 0.01, 0.2);
  const Eigen::Vector3d sd(Uniform(rng, 0.01, 0.2), sd_y, sd_theta);
  const Eigen::Matrix3d K = 0.5 * testing::RandomCorrelation(3, rng) +
                            0.5 * Eigen::Matrix3d::Identity();
  return sd.asDiagonal() * K * sd.asDiagonal();
}

std::unique_ptr<ceres::CostFunction> Make(const Pose2& increment,
                                          const Eigen::Matrix3d& covariance) {
  return std::unique_ptr<ceres::CostFunction>(
      OdometryResidual::Create(increment, covariance));
}

Eigen::Vector3d Residual(const ceres::CostFunction& cost, const Pose2& a,
                         const Pose2& b) {
  const double pa[3] = {a.x, a.y, a.theta}, pb[3] = {b.x, b.y, b.theta};
  const double* blocks[2] = {pa, pb};
  Eigen::Vector3d r;
  EXPECT_TRUE(cost.Evaluate(blocks, r.data(), nullptr));
  return r;
}

TEST(OdometryResidualTest, ZeroWhenMeasuredIncrementIsTrue) {
  std::mt19937_64 rng(1);
  for (int trial = 0; trial < 20; ++trial) {
    const Pose2 a = RandomPose(rng), b = RandomPose(rng);
    const Pose2 increment = a.Inverse().Compose(b);
    auto cost = Make(increment, RandomCovariance(rng));
    ASSERT_NE(cost, nullptr);
    EXPECT_LT(Residual(*cost, a, b).norm(), 1e-8);
  }
  // Across the +-pi seam: th_b - th_a - dth = 2 pi, wrapped to 0.
  const Pose2 a{0.0, 0.0, 3.1}, b{1.0, 0.0, -3.1};
  const Pose2 increment = a.Inverse().Compose(b);
  auto cost = Make(increment, Eigen::Matrix3d::Identity() * 0.01);
  EXPECT_LT(Residual(*cost, a, b).norm(), 1e-12);
  Pose2 unwrapped = increment;
  unwrapped.theta += 2.0 * M_PI;
  EXPECT_LT(
      Residual(*Make(unwrapped, Eigen::Matrix3d::Identity()), a, b).norm(),
      1e-12);
}

// |r|^2 = e^T P^-1 e with e from Pose2 algebra (independent of the code).
TEST(OdometryResidualTest, WhiteningGivesMahalanobisDistance) {
  std::mt19937_64 rng(2);
  for (int trial = 0; trial < 20; ++trial) {
    const Pose2 a = RandomPose(rng), b = RandomPose(rng);
    Pose2 measured = a.Inverse().Compose(b);
    measured.x += Uniform(rng, -0.3, 0.3);
    measured.y += Uniform(rng, -0.3, 0.3);
    measured.theta += Uniform(rng, -0.3, 0.3);
    const Eigen::Matrix3d P = RandomCovariance(rng);
    const Pose2 delta = a.Inverse().Compose(b);
    const Eigen::Vector3d e(delta.x - measured.x, delta.y - measured.y,
                            WrapAngle(delta.theta - measured.theta));
    const double expected = e.dot(P.ldlt().solve(e));
    EXPECT_NEAR(Residual(*Make(measured, P), a, b).squaredNorm(), expected,
                1e-9 * expected);

    Eigen::Matrix3d S;
    ASSERT_TRUE(OdometrySqrtInformation(P, &S).ok());
    EXPECT_LT((S.transpose() * S - P.inverse()).norm(),
              1e-9 * P.inverse().norm());
  }
}

TEST(OdometryResidualTest, PassesGradientCheckerAndMatchesAutodiff) {
  Pose2Manifold manifold;
  for (uint64_t seed = 1; seed <= 10; ++seed) {
    std::mt19937_64 rng(seed);
    const Pose2 a = RandomPose(rng), b = RandomPose(rng);
    // A measurement near the truth keeps the heading error away from the
    // +-pi seam, where the wrapped residual jumps.
    Pose2 measured = a.Inverse().Compose(b);
    measured.x += Uniform(rng, -0.5, 0.5);
    measured.y += Uniform(rng, -0.5, 0.5);
    measured.theta += Uniform(rng, -1.0, 1.0);
    const Eigen::Matrix3d P = RandomCovariance(rng);
    auto cost = Make(measured, P);
    ASSERT_NE(cost, nullptr);
    const double pa[3] = {a.x, a.y, a.theta}, pb[3] = {b.x, b.y, b.theta};
    const double* blocks[2] = {pa, pb};

    std::vector<const ceres::Manifold*> manifolds = {&manifold, &manifold};
    // Probe's ProbeResults would hold Eigen heap objects allocated inside
    // libceres; with different vectorisation flags this code could free them
    // with another alignment scheme (crash), so only the verdict is read.
    ceres::NumericDiffOptions options;
    options.ridders_relative_initial_step_size = 1e-4;  // See range tests.
    ceres::GradientChecker checker(cost.get(), &manifolds, options);
    EXPECT_TRUE(checker.Probe(blocks, 1e-7, nullptr));

    Eigen::Matrix3d S;
    ASSERT_TRUE(OdometrySqrtInformation(P, &S).ok());
    ceres::AutoDiffCostFunction<OdometryFunctor, 3, 3, 3> autodiff(
        new OdometryFunctor(measured, S));
    Eigen::Matrix<double, 3, 3, Eigen::RowMajor> ja, jb, ra, rb;
    Eigen::Vector3d r, r_ref;
    double* jacobians[2] = {ja.data(), jb.data()};
    double* ref_jacobians[2] = {ra.data(), rb.data()};
    ASSERT_TRUE(cost->Evaluate(blocks, r.data(), jacobians));
    ASSERT_TRUE(autodiff.Evaluate(blocks, r_ref.data(), ref_jacobians));
    EXPECT_LT((r - r_ref).norm(), 1e-10 * (1.0 + r.norm()));
    EXPECT_LT((ja - ra).norm(), 1e-10 * (1.0 + ja.norm()));
    EXPECT_LT((jb - rb).norm(), 1e-10 * (1.0 + jb.norm()));
  }
}

TEST(OdometryResidualTest, BadCovarianceFailsGracefully) {
  const Pose2 increment{1.0, 0.0, 0.1};
  ceres::CostFunction* cost = nullptr;
  Eigen::Matrix3d indefinite;
  indefinite << 1, 2, 0, 2, 1, 0, 0, 0, 1;
  Status status = OdometryResidual::Create(increment, indefinite, &cost);
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(cost, nullptr);
  EXPECT_NE(status.message().find("positive definite"), std::string::npos);

  Eigen::Matrix3d zero_variance = Eigen::Matrix3d::Identity();
  zero_variance(2, 2) = 0.0;
  EXPECT_EQ(OdometryResidual::Create(increment, zero_variance), nullptr);
  EXPECT_EQ(OdometryResidual::Create(increment, Eigen::Matrix3d::Zero()),
            nullptr);
  EXPECT_EQ(OdometryResidual::Create(increment, -Eigen::Matrix3d::Identity()),
            nullptr);
  Eigen::Matrix3d asymmetric = Eigen::Matrix3d::Identity();
  asymmetric(0, 2) = 0.3;
  status = OdometryResidual::Create(increment, asymmetric, &cost);
  EXPECT_NE(status.message().find("symmetric"), std::string::npos);
  Eigen::Matrix3d with_nan = Eigen::Matrix3d::Identity();
  with_nan(1, 1) = NAN;
  EXPECT_EQ(OdometryResidual::Create(increment, with_nan), nullptr);
  EXPECT_EQ(OdometryResidual::Create(Pose2{NAN, 0.0, 0.0},
                                     Eigen::Matrix3d::Identity()),
            nullptr);
  Eigen::Matrix3d S;
  EXPECT_FALSE(OdometrySqrtInformation(indefinite, &S).ok());
}

// A chain of odometry residuals with the first pose fixed reproduces dead
// reckoning, with the headings kept in (-pi, pi] by the manifold.
TEST(OdometryResidualTest, ChainConvergesToDeadReckoning) {
  std::mt19937_64 rng(3);
  const int num_poses = 8;
  std::vector<Pose2> truth = {Pose2{1.0, 2.0, 3.0}};
  std::vector<Pose2> increments;
  for (int k = 1; k < num_poses; ++k) {
    increments.push_back(Pose2{Uniform(rng, 0.5, 2.0), Uniform(rng, -0.5, 0.5),
                               Uniform(rng, -1.0, 1.0)});
    truth.push_back(truth.back().Compose(increments.back()));
  }
  std::vector<std::array<double, 3>> poses(num_poses);
  for (int k = 0; k < num_poses; ++k) {
    poses[k] = {truth[k].x + (k > 0 ? Uniform(rng, -0.3, 0.3) : 0.0),
                truth[k].y + (k > 0 ? Uniform(rng, -0.3, 0.3) : 0.0),
                truth[k].theta + (k > 0 ? Uniform(rng, -0.2, 0.2) : 0.0)};
  }
  ceres::Problem problem;
  auto* manifold = new Pose2Manifold;  // Shared; owned by the problem.
  for (int k = 1; k < num_poses; ++k) {
    problem.AddResidualBlock(
        OdometryResidual::Create(increments[k - 1], RandomCovariance(rng)),
        nullptr, poses[k - 1].data(), poses[k].data());
  }
  for (auto& p : poses) problem.SetManifold(p.data(), manifold);
  problem.SetParameterBlockConstant(poses[0].data());
  ceres::Solver::Options options;
  options.function_tolerance = 1e-14;
  options.gradient_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  ASSERT_TRUE(summary.IsSolutionUsable()) << summary.BriefReport();
  for (int k = 0; k < num_poses; ++k) {
    EXPECT_NEAR(poses[k][0], truth[k].x, 1e-8) << "pose " << k;
    EXPECT_NEAR(poses[k][1], truth[k].y, 1e-8) << "pose " << k;
    EXPECT_NEAR(WrapAngle(poses[k][2] - truth[k].theta), 0.0, 1e-8);
    EXPECT_LE(std::abs(poses[k][2]), M_PI) << "pose " << k;
  }
}

}  // namespace
}  // namespace rangepose
