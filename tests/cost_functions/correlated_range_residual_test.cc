#include "rangepose/cost_functions/correlated_range_residual.h"

#include <ceres/dynamic_autodiff_cost_function.h>
#include <ceres/gradient_checker.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "rangepose/cost_functions/pose2_manifold.h"
#include "rangepose/cost_functions/range_residual.h"
#include "rangepose/testing/instances.h"

namespace rangepose {
namespace {

using testing::GenerateInstance;
using testing::Instance;
using testing::InstanceOptions;
using testing::Uniform;

Instance Correlated(int n, uint64_t seed, bool noise) {
  InstanceOptions options;
  options.num_measurements = n;
  options.geometry = testing::Geometry::kWide;
  options.full_covariance = true;
  options.sigma = 0.1;
  options.sigma_spread = 3.0;
  options.add_noise = noise;
  return GenerateInstance(options, seed);
}

Eigen::VectorXd Ranges(const Instance& inst) {
  Eigen::VectorXd z(inst.measurements.size());
  for (size_t i = 0; i < inst.measurements.size(); ++i) {
    z(i) = inst.measurements[i].range;
  }
  return z;
}

// Robot pose blocks [u_i, heading] and [v_i, heading], arbitrary headings.
struct RobotPoses {
  RobotPoses(const Instance& inst, std::mt19937_64& rng) {
    for (const RangeMeasurement& m : inst.measurements) {
      pose1.push_back({m.u.x(), m.u.y(), Uniform(rng, -M_PI, M_PI)});
      pose2.push_back({m.v.x(), m.v.y(), Uniform(rng, -M_PI, M_PI)});
    }
  }
  // [relative, robot-1 poses, robot-2 poses], one per measurement.
  std::vector<const double*> Blocks(const double* relative) const {
    std::vector<const double*> blocks = {relative};
    for (const auto& p : pose1) blocks.push_back(p.data());
    for (const auto& p : pose2) blocks.push_back(p.data());
    return blocks;
  }
  std::vector<std::array<double, 3>> pose1, pose2;
};

Eigen::VectorXd EvaluateResiduals(const ceres::CostFunction& cost,
                                  const std::vector<const double*>& blocks) {
  Eigen::VectorXd r(cost.num_residuals());
  EXPECT_TRUE(cost.Evaluate(blocks.data(), r.data(), nullptr));
  return r;
}

// Independent truth: e_i = |p + C v_i - u_i| - z_i, e^T R^-1 e (eq. 5).
double Mahalanobis(const Instance& inst, const Pose2& pose) {
  const int n = static_cast<int>(inst.measurements.size());
  Eigen::VectorXd e(n);
  for (int i = 0; i < n; ++i) {
    const RangeMeasurement& m = inst.measurements[i];
    e(i) = (pose.Transform(m.v) - m.u).norm() - m.range;
  }
  return e.dot(inst.range_covariance.ldlt().solve(e));
}

TEST(CorrelatedRangeResidualTest, SquaredNormIsMahalanobisDistance) {
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    const Instance inst = Correlated(7, seed, /*noise=*/true);
    std::mt19937_64 rng(seed);
    const Pose2 pose{inst.truth.x + Uniform(rng, -1, 1),
                     inst.truth.y + Uniform(rng, -1, 1),
                     inst.truth.theta + Uniform(rng, -0.5, 0.5)};
    const double relative[3] = {pose.x, pose.y, pose.theta};
    const double expected = Mahalanobis(inst, pose);

    std::unique_ptr<ceres::CostFunction> fixed(CorrelatedRangeResidual::Create(
        inst.measurements, inst.range_covariance));
    ASSERT_NE(fixed, nullptr);
    EXPECT_NEAR(EvaluateResiduals(*fixed, {relative}).squaredNorm(), expected,
                1e-10 * expected);

    ceres::CostFunction* raw = nullptr;
    ASSERT_TRUE(CorrelatedRangeRobotPoseResidual::Create(
                    Ranges(inst), inst.range_covariance, &raw)
                    .ok());
    std::unique_ptr<ceres::CostFunction> dynamic(raw);
    const RobotPoses poses(inst, rng);
    EXPECT_EQ(dynamic->parameter_block_sizes().size(),
              1 + 2 * inst.measurements.size());
    EXPECT_NEAR(
        EvaluateResiduals(*dynamic, poses.Blocks(relative)).squaredNorm(),
        expected, 1e-10 * expected);
  }
}

TEST(CorrelatedRangeResidualTest, ZeroAtTruthForNoiseFreeData) {
  const Instance inst = Correlated(6, 3, /*noise=*/false);
  const double relative[3] = {inst.truth.x, inst.truth.y, inst.truth.theta};
  std::unique_ptr<ceres::CostFunction> fixed(CorrelatedRangeResidual::Create(
      inst.measurements, inst.range_covariance));
  ASSERT_NE(fixed, nullptr);
  EXPECT_LT(EvaluateResiduals(*fixed, {relative}).norm(), 1e-10);
}

TEST(CorrelatedRangeResidualTest, DiagonalCovarianceMatchesIndependentRanges) {
  InstanceOptions options;
  options.num_measurements = 5;
  options.sigma_spread = 4.0;
  const Instance inst = GenerateInstance(options, 9);
  std::unique_ptr<ceres::CostFunction> correlated(
      CorrelatedRangeResidual::Create(inst.measurements,
                                      inst.range_covariance));
  ASSERT_NE(correlated, nullptr);
  const double relative[3] = {0.4, -1.0, 2.0};
  const Eigen::VectorXd r = EvaluateResiduals(*correlated, {relative});
  for (size_t i = 0; i < inst.measurements.size(); ++i) {
    std::unique_ptr<ceres::CostFunction> single(
        FixedPositionRangeResidual::Create(inst.measurements[i]));
    EXPECT_NEAR(r(i), EvaluateResiduals(*single, {relative})(0), 1e-12);
  }
}

// Reference r = L^-1 e by forward substitution with L from Eigen's LLT.
class ReferenceFunctor {
 public:
  ReferenceFunctor(const Instance& inst, bool fixed_positions,
                   std::vector<int> robot1_index, std::vector<int> robot2_index)
      : inst_(inst),
        L_(inst.range_covariance.llt().matrixL()),
        fixed_(fixed_positions),
        index1_(std::move(robot1_index)),
        index2_(std::move(robot2_index)) {
    num1_ = 0;
    for (int k : index1_) num1_ = std::max(num1_, k + 1);
  }

  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    const int n = static_cast<int>(inst_.measurements.size());
    const T c = cos(p[0][2]), s = sin(p[0][2]);
    for (int i = 0; i < n; ++i) {
      const RangeMeasurement& m = inst_.measurements[i];
      T u[2] = {T(m.u.x()), T(m.u.y())};
      T v[2] = {T(m.v.x()), T(m.v.y())};
      if (!fixed_) {
        for (int k = 0; k < 2; ++k) {
          u[k] = p[1 + index1_[i]][k];
          v[k] = p[1 + num1_ + index2_[i]][k];
        }
      }
      const T wx = p[0][0] + c * v[0] - s * v[1] - u[0];
      const T wy = p[0][1] + s * v[0] + c * v[1] - u[1];
      T e = sqrt(wx * wx + wy * wy) - m.range;
      for (int j = 0; j < i; ++j) e -= L_(i, j) * r[j];
      r[i] = e / L_(i, i);
    }
    return true;
  }

 private:
  const Instance& inst_;
  Eigen::MatrixXd L_;
  bool fixed_;
  std::vector<int> index1_, index2_;
  int num1_;
};

// Stacks residuals and every block's Jacobian (row-major).
Eigen::VectorXd EvaluateAll(const ceres::CostFunction& cost,
                            const std::vector<const double*>& blocks) {
  const int n = cost.num_residuals();
  Eigen::VectorXd out(n * (1 + 3 * blocks.size()));
  std::vector<double*> jacobians;
  for (size_t k = 0; k < blocks.size(); ++k) {
    jacobians.push_back(out.data() + n * (1 + 3 * k));
  }
  EXPECT_TRUE(cost.Evaluate(blocks.data(), out.data(), jacobians.data()));
  return out;
}

void ExpectPassesGradientCheck(const ceres::CostFunction& cost,
                               const std::vector<const double*>& blocks) {
  Pose2Manifold manifold;
  std::vector<const ceres::Manifold*> manifolds(blocks.size(), &manifold);
  // Ridders' default first step (1e-2 |x|, 0.1 m at 10 m) is too coarse
  // for a 1e-7 check of these curved residuals.
  ceres::NumericDiffOptions options;
  options.ridders_relative_initial_step_size = 1e-4;
  // Probe's ProbeResults would hold Eigen heap objects allocated inside
  // libceres; with different vectorisation flags this code could free them
  // with another alignment scheme (crash), so only the verdict is read.
  ceres::GradientChecker checker(&cost, &manifolds, options);
  EXPECT_TRUE(checker.Probe(blocks.data(), 1e-7, nullptr));
}

struct Layout {
  std::vector<int> index1, index2;
};

// Shared robot poses: robot 1 is still for ranges 0-1 and 3-4, robot 2 for
// ranges 1-2.
Layout SharedLayout() { return {{0, 0, 1, 2, 2, 3}, {0, 1, 1, 2, 3, 4}}; }

// `num` random robot pose blocks.
std::vector<std::array<double, 3>> RandomPoses(int num, std::mt19937_64& rng) {
  std::vector<std::array<double, 3>> poses(num);
  for (auto& p : poses) {
    p = {Uniform(rng, -10, 10), Uniform(rng, -10, 10),
         Uniform(rng, -M_PI, M_PI)};
  }
  return poses;
}

TEST(CorrelatedRangeResidualTest, GradientCheckerAndAutodiff) {
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    const Instance inst = Correlated(6, seed, /*noise=*/true);
    std::mt19937_64 rng(100 + seed);
    const int n = 6;
    const Layout layout = SharedLayout();
    // |w_i| = 0 is a kink of the cost; finite differences need |w_i| well
    // above their step, so draw points with every |w_i| >= 0.5 m.
    double relative[3];
    std::vector<std::array<double, 3>> poses1, poses2;
    double min_distance = 0.0;
    while (min_distance < 0.5) {
      relative[0] = Uniform(rng, -10, 10);
      relative[1] = Uniform(rng, -10, 10);
      relative[2] = Uniform(rng, -M_PI, M_PI);
      poses1 = RandomPoses(4, rng);
      poses2 = RandomPoses(5, rng);
      const Pose2 rel{relative[0], relative[1], relative[2]};
      min_distance = INFINITY;
      for (int i = 0; i < n; ++i) {
        const RangeMeasurement& m = inst.measurements[i];
        const Eigen::Vector2d u(poses1[layout.index1[i]][0],
                                poses1[layout.index1[i]][1]);
        const Eigen::Vector2d v(poses2[layout.index2[i]][0],
                                poses2[layout.index2[i]][1]);
        min_distance =
            std::min({min_distance, (rel.Transform(m.v) - m.u).norm(),
                      (rel.Transform(v) - u).norm()});
      }
    }

    // Fixed positions.
    std::unique_ptr<ceres::CostFunction> fixed(CorrelatedRangeResidual::Create(
        inst.measurements, inst.range_covariance));
    ASSERT_NE(fixed, nullptr);
    ExpectPassesGradientCheck(*fixed, {relative});
    ceres::DynamicAutoDiffCostFunction<ReferenceFunctor> fixed_ref(
        new ReferenceFunctor(inst, true, {}, {}));
    fixed_ref.AddParameterBlock(3);
    fixed_ref.SetNumResiduals(n);
    EXPECT_LT(
        (EvaluateAll(*fixed, {relative}) - EvaluateAll(fixed_ref, {relative}))
            .cwiseAbs()
            .maxCoeff(),
        1e-9);

    // Robot pose blocks, shared between ranges.
    ceres::CostFunction* raw = nullptr;
    const Status status = CorrelatedRangeRobotPoseResidual::Create(
        Ranges(inst), inst.range_covariance, layout.index1, layout.index2,
        &raw);
    ASSERT_TRUE(status.ok()) << status.ToString();
    std::unique_ptr<ceres::CostFunction> dynamic(raw);
    auto* typed = static_cast<CorrelatedRangeRobotPoseResidual*>(raw);
    EXPECT_EQ(typed->num_robot1_poses(), 4);
    EXPECT_EQ(typed->num_robot2_poses(), 5);
    std::vector<const double*> blocks = {relative};
    for (const auto& p : poses1) blocks.push_back(p.data());
    for (const auto& p : poses2) blocks.push_back(p.data());
    ASSERT_EQ(dynamic->parameter_block_sizes().size(), blocks.size());
    ExpectPassesGradientCheck(*dynamic, blocks);

    ceres::DynamicAutoDiffCostFunction<ReferenceFunctor> dynamic_ref(
        new ReferenceFunctor(inst, false, layout.index1, layout.index2));
    for (size_t b = 0; b < blocks.size(); ++b) dynamic_ref.AddParameterBlock(3);
    dynamic_ref.SetNumResiduals(n);
    EXPECT_LT((EvaluateAll(*dynamic, blocks) - EvaluateAll(dynamic_ref, blocks))
                  .cwiseAbs()
                  .maxCoeff(),
              1e-9);
  }
}

TEST(CorrelatedRangeResidualTest, NullJacobiansForConstantBlocksAreSkipped) {
  const Instance inst = Correlated(4, 5, /*noise=*/true);
  ceres::CostFunction* raw = nullptr;
  ASSERT_TRUE(CorrelatedRangeRobotPoseResidual::Create(
                  Ranges(inst), inst.range_covariance, &raw)
                  .ok());
  std::unique_ptr<ceres::CostFunction> cost(raw);
  std::mt19937_64 rng(5);
  const RobotPoses poses(inst, rng);
  const double relative[3] = {0.1, 0.2, 0.3};
  const std::vector<const double*> blocks = poses.Blocks(relative);
  const Eigen::VectorXd all = EvaluateAll(*cost, blocks);
  // Only the relative pose and robot-2 pose 1.
  Eigen::VectorXd r(4), j0(12), j6(12);
  std::vector<double*> jacobians(blocks.size(), nullptr);
  jacobians[0] = j0.data();
  jacobians[6] = j6.data();
  ASSERT_TRUE(cost->Evaluate(blocks.data(), r.data(), jacobians.data()));
  EXPECT_EQ(r, all.head(4));
  EXPECT_EQ(j0, all.segment(4, 12));
  EXPECT_EQ(j6, all.segment(4 + 6 * 12, 12));
}

TEST(CorrelatedRangeResidualTest, BadInputFailsGracefully) {
  const Instance inst = Correlated(3, 1, /*noise=*/true);
  ceres::CostFunction* cost = nullptr;

  Eigen::MatrixXd not_spd(3, 3);
  not_spd << 1, 2, 0, 2, 1, 0, 0, 0, 1;
  Status status =
      CorrelatedRangeResidual::Create(inst.measurements, not_spd, &cost);
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(cost, nullptr);
  EXPECT_NE(status.message().find("range_covariance"), std::string::npos);

  EXPECT_EQ(CorrelatedRangeResidual::Create(inst.measurements,
                                            Eigen::MatrixXd::Identity(2, 2)),
            nullptr);
  Eigen::MatrixXd asymmetric = Eigen::MatrixXd::Identity(3, 3);
  asymmetric(0, 1) = 0.5;
  EXPECT_EQ(CorrelatedRangeResidual::Create(inst.measurements, asymmetric),
            nullptr);
  Eigen::MatrixXd singular = Eigen::MatrixXd::Ones(3, 3);
  EXPECT_EQ(CorrelatedRangeResidual::Create(inst.measurements, singular),
            nullptr);
  Eigen::MatrixXd with_nan = Eigen::MatrixXd::Identity(3, 3);
  with_nan(2, 2) = NAN;
  EXPECT_EQ(CorrelatedRangeResidual::Create(inst.measurements, with_nan),
            nullptr);
  std::vector<RangeMeasurement> bad = inst.measurements;
  bad[1].range = -1.0;
  status = CorrelatedRangeResidual::Create(bad, inst.range_covariance, &cost);
  EXPECT_NE(status.message().find("measurements[1].range"), std::string::npos)
      << status.message();
  EXPECT_EQ(CorrelatedRangeResidual::Create({}, Eigen::MatrixXd()), nullptr);

  const Eigen::VectorXd z = Ranges(inst);
  const Eigen::MatrixXd& R = inst.range_covariance;
  EXPECT_FALSE(
      CorrelatedRangeRobotPoseResidual::Create(z, not_spd, &cost).ok());
  EXPECT_EQ(CorrelatedRangeRobotPoseResidual::Create(z, R, {0, 1}, {0, 1, 2}),
            nullptr);  // Wrong length.
  EXPECT_EQ(
      CorrelatedRangeRobotPoseResidual::Create(z, R, {0, 1, -1}, {0, 1, 2}),
      nullptr);  // Negative.
  status = CorrelatedRangeRobotPoseResidual::Create(z, R, {0, 2, 2}, {0, 1, 2},
                                                    &cost);
  EXPECT_FALSE(status.ok());  // Pose 1 unused.
  EXPECT_NE(status.message().find("robot1_index"), std::string::npos);
  Eigen::VectorXd bad_z = z;
  bad_z(2) = NAN;
  status = CorrelatedRangeRobotPoseResidual::Create(bad_z, R, &cost);
  EXPECT_NE(status.message().find("ranges[2]"), std::string::npos);
  EXPECT_EQ(cost, nullptr);
}

// WLS with a full R (eq. 5) from a perturbed start converges to the truth.
TEST(CorrelatedRangeResidualTest, EndToEndConvergesToTruth) {
  for (uint64_t seed : {31u, 32u, 33u}) {
    InstanceOptions options;
    options.num_measurements = 6;
    options.full_covariance = true;
    options.add_noise = false;
    const Instance inst = GenerateInstance(options, seed);
    std::mt19937_64 rng(seed);
    for (bool robot_pose_form : {false, true}) {
      double relative[3] = {inst.truth.x + 0.3, inst.truth.y + 0.2,
                            inst.truth.theta - 0.2};
      RobotPoses poses(inst, rng);
      ceres::Problem problem;
      if (robot_pose_form) {
        std::vector<double*> blocks = {relative};
        for (auto& p : poses.pose1) blocks.push_back(p.data());
        for (auto& p : poses.pose2) blocks.push_back(p.data());
        problem.AddResidualBlock(CorrelatedRangeRobotPoseResidual::Create(
                                     Ranges(inst), inst.range_covariance,
                                     {0, 1, 2, 3, 4, 5}, {0, 1, 2, 3, 4, 5}),
                                 nullptr, blocks);
        for (size_t b = 1; b < blocks.size(); ++b) {
          problem.SetParameterBlockConstant(blocks[b]);
        }
      } else {
        problem.AddResidualBlock(CorrelatedRangeResidual::Create(
                                     inst.measurements, inst.range_covariance),
                                 nullptr, relative);
      }
      problem.SetManifold(relative, new Pose2Manifold);
      ceres::Solver::Options solver_options;
      solver_options.function_tolerance = 1e-14;
      solver_options.gradient_tolerance = 1e-14;
      solver_options.parameter_tolerance = 1e-14;
      ceres::Solver::Summary summary;
      ceres::Solve(solver_options, &problem, &summary);
      ASSERT_TRUE(summary.IsSolutionUsable()) << summary.BriefReport();
      EXPECT_NEAR(relative[0], inst.truth.x, 1e-7);
      EXPECT_NEAR(relative[1], inst.truth.y, 1e-7);
      EXPECT_NEAR(WrapAngle(relative[2] - inst.truth.theta), 0.0, 1e-8);
    }
  }
}

}  // namespace
}  // namespace rangepose
