#include "rangepose/cost_functions/range_residual.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/gradient_checker.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "rangepose/cost_functions/pose2_manifold.h"
#include "rangepose/testing/instances.h"

namespace rangepose {
namespace {

using testing::GenerateInstance;
using testing::Instance;
using testing::InstanceOptions;
using testing::Uniform;

Instance NoiseFree(int n, uint64_t seed,
                   testing::Geometry geometry = testing::Geometry::kWide) {
  InstanceOptions options;
  options.num_measurements = n;
  options.geometry = geometry;
  options.add_noise = false;
  options.sigma = 0.05;
  options.sigma_spread = 3.0;
  return GenerateInstance(options, seed);
}

std::unique_ptr<ceres::CostFunction> MakeRange(double range, double sigma) {
  return std::unique_ptr<ceres::CostFunction>(
      RangeResidual::Create(range, sigma));
}

std::unique_ptr<ceres::CostFunction> MakeFixed(const RangeMeasurement& m) {
  return std::unique_ptr<ceres::CostFunction>(
      FixedPositionRangeResidual::Create(m));
}

double Evaluate(const ceres::CostFunction& cost,
                const std::vector<const double*>& blocks) {
  double r = NAN;
  EXPECT_TRUE(cost.Evaluate(blocks.data(), &r, nullptr));
  return r;
}

// Independent truth for eq. (1, 3, 5): (|p + C v - u| - z) / sigma.
double DirectResidual(const Pose2& relative, const Eigen::Vector2d& u,
                      const Eigen::Vector2d& v, double z, double sigma) {
  return ((relative.Transform(v) - u).norm() - z) / sigma;
}

TEST(RangeResidualTest, ZeroAtTruthForNoiseFreeData) {
  for (uint64_t seed : {1u, 2u, 3u}) {
    const Instance inst = NoiseFree(8, seed, testing::Geometry::kRandomWalk);
    const double relative[3] = {inst.truth.x, inst.truth.y, inst.truth.theta};
    std::mt19937_64 rng(seed);
    for (const RangeMeasurement& m : inst.measurements) {
      auto fixed = MakeFixed(m);
      ASSERT_NE(fixed, nullptr);
      EXPECT_NEAR(Evaluate(*fixed, {relative}), 0.0, 1e-12);
      auto full = MakeRange(m.range, m.sigma);
      ASSERT_NE(full, nullptr);
      // Headings are arbitrary: they do not enter the range model.
      const double pose1[3] = {m.u.x(), m.u.y(), Uniform(rng, -M_PI, M_PI)};
      const double pose2[3] = {m.v.x(), m.v.y(), Uniform(rng, -M_PI, M_PI)};
      EXPECT_NEAR(Evaluate(*full, {relative, pose1, pose2}), 0.0, 1e-12);
    }
  }
}

TEST(RangeResidualTest, MatchesDirectFormulaAwayFromTruth) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const Pose2 rel{Uniform(rng, -5, 5), Uniform(rng, -5, 5),
                    Uniform(rng, -M_PI, M_PI)};
    const Eigen::Vector2d u = testing::UniformVector2(rng, -5, 5);
    const Eigen::Vector2d v = testing::UniformVector2(rng, -5, 5);
    const double z = Uniform(rng, 0.5, 8.0), sigma = Uniform(rng, 0.01, 1.0);
    const double expected = DirectResidual(rel, u, v, z, sigma);
    const double relative[3] = {rel.x, rel.y, rel.theta};
    const double pose1[3] = {u.x(), u.y(), 0.3};
    const double pose2[3] = {v.x(), v.y(), -1.2};
    EXPECT_NEAR(Evaluate(*MakeRange(z, sigma), {relative, pose1, pose2}),
                expected, 1e-12 * (1.0 + std::abs(expected)));
    RangeMeasurement m;
    m.u = u;
    m.v = v;
    m.range = z;
    m.sigma = sigma;
    EXPECT_NEAR(Evaluate(*MakeFixed(m), {relative}), expected,
                1e-12 * (1.0 + std::abs(expected)));
  }
}

// Random blocks: relative pose, robot-1 pose, robot-2 pose.
struct RandomBlocks {
  // |w| = 0 is a kink; finite differences need |w| well above their step.
  explicit RandomBlocks(std::mt19937_64& rng) {
    do {
      for (double* b : {relative, pose1, pose2}) {
        b[0] = Uniform(rng, -10, 10);
        b[1] = Uniform(rng, -10, 10);
        b[2] = Uniform(rng, -M_PI, M_PI);
      }
    } while (Distance() < 0.5);
  }
  double Distance() const {
    const Pose2 rel{relative[0], relative[1], relative[2]};
    return (rel.Transform(Eigen::Vector2d(pose2[0], pose2[1])) -
            Eigen::Vector2d(pose1[0], pose1[1]))
        .norm();
  }
  double relative[3], pose1[3], pose2[3];
};

void ExpectPassesGradientCheck(const ceres::CostFunction& cost,
                               const std::vector<const double*>& blocks) {
  Pose2Manifold manifold;
  for (bool with_manifold : {false, true}) {
    std::vector<const ceres::Manifold*> manifolds(blocks.size(), &manifold);
    // Ridders' default first step (1e-2 |x|, 0.1 m at 10 m) is too coarse
    // for a 1e-7 check of these curved residuals.
    ceres::NumericDiffOptions options;
    options.ridders_relative_initial_step_size = 1e-4;
    // Probe's ProbeResults would hold Eigen heap objects allocated inside
    // libceres; with different vectorisation flags this code could free them
    // with another alignment scheme (crash), so only the verdict is read.
    ceres::GradientChecker checker(&cost, with_manifold ? &manifolds : nullptr,
                                   options);
    EXPECT_TRUE(checker.Probe(blocks.data(), 1e-7, nullptr));
  }
}

TEST(RangeResidualTest, PassesGradientChecker) {
  for (uint64_t seed = 1; seed <= 10; ++seed) {
    std::mt19937_64 rng(seed);
    const RandomBlocks b(rng);
    const double z = Uniform(rng, 0.5, 10.0), sigma = Uniform(rng, 0.01, 1.0);
    auto full = MakeRange(z, sigma);
    ExpectPassesGradientCheck(*full, {b.relative, b.pose1, b.pose2});
    RangeMeasurement m;
    m.u = Eigen::Vector2d(b.pose1[0], b.pose1[1]);
    m.v = Eigen::Vector2d(b.pose2[0], b.pose2[1]);
    m.range = z;
    m.sigma = sigma;
    ExpectPassesGradientCheck(*MakeFixed(m), {b.relative});
  }
}

// Evaluates residuals and all Jacobians (row-major, 3 columns per block).
std::vector<double> EvaluateAll(const ceres::CostFunction& cost,
                                const std::vector<const double*>& blocks) {
  const int n = cost.num_residuals();
  std::vector<double> out(n * (1 + 3 * blocks.size()));
  std::vector<double*> jacobians;
  for (size_t k = 0; k < blocks.size(); ++k) {
    jacobians.push_back(out.data() + n * (1 + 3 * k));
  }
  EXPECT_TRUE(cost.Evaluate(blocks.data(), out.data(), jacobians.data()));
  return out;
}

TEST(RangeResidualTest, AnalyticJacobiansEqualAutodiff) {
  for (uint64_t seed = 11; seed <= 20; ++seed) {
    std::mt19937_64 rng(seed);
    const RandomBlocks b(rng);
    const double z = Uniform(rng, 0.5, 10.0), sigma = Uniform(rng, 0.01, 1.0);
    ceres::AutoDiffCostFunction<RangeFunctor, 1, 3, 3, 3> autodiff(
        new RangeFunctor(z, sigma));
    const std::vector<const double*> blocks = {b.relative, b.pose1, b.pose2};
    const std::vector<double> analytic =
        EvaluateAll(*MakeRange(z, sigma), blocks);
    const std::vector<double> reference = EvaluateAll(autodiff, blocks);
    ASSERT_EQ(analytic.size(), reference.size());
    for (size_t i = 0; i < analytic.size(); ++i) {
      EXPECT_NEAR(analytic[i], reference[i], 1e-12) << "entry " << i;
    }

    RangeMeasurement m;
    m.u = Eigen::Vector2d(b.pose1[0], b.pose1[1]);
    m.v = Eigen::Vector2d(b.pose2[0], b.pose2[1]);
    m.range = z;
    m.sigma = sigma;
    ceres::AutoDiffCostFunction<FixedPositionRangeFunctor, 1, 3> fixed_autodiff(
        new FixedPositionRangeFunctor(m));
    const std::vector<double> fixed = EvaluateAll(*MakeFixed(m), {b.relative});
    const std::vector<double> fixed_ref =
        EvaluateAll(fixed_autodiff, {b.relative});
    for (size_t i = 0; i < fixed.size(); ++i) {
      EXPECT_NEAR(fixed[i], fixed_ref[i], 1e-12) << "entry " << i;
    }
  }
}

TEST(RangeResidualTest, ZeroDistanceGivesFiniteValues) {
  // w = p + C v - u = 0: residual -z / sigma, zero Jacobian, no NaN.
  auto cost = MakeRange(2.0, 0.5);
  const double relative[3] = {1.0, 2.0, 0.0};
  const double pose1[3] = {1.0, 2.0, 0.0};
  const double pose2[3] = {0.0, 0.0, 0.0};
  const std::vector<const double*> blocks = {relative, pose1, pose2};
  const std::vector<double> all = EvaluateAll(*cost, blocks);
  EXPECT_DOUBLE_EQ(all[0], -4.0);
  for (size_t i = 1; i < all.size(); ++i) EXPECT_EQ(all[i], 0.0);
}

TEST(RangeResidualTest, InvalidInputFailsGracefully) {
  ceres::CostFunction* cost = reinterpret_cast<ceres::CostFunction*>(0x1);
  Status status = RangeResidual::Create(1.0, 0.0, &cost);
  EXPECT_FALSE(status.ok());
  EXPECT_EQ(cost, nullptr);
  EXPECT_NE(status.message().find("sigma"), std::string::npos);
  EXPECT_EQ(RangeResidual::Create(NAN, 0.1), nullptr);
  EXPECT_EQ(RangeResidual::Create(-1.0, 0.1), nullptr);
  EXPECT_EQ(RangeResidual::Create(1.0, INFINITY), nullptr);

  RangeMeasurement m;
  m.u = Eigen::Vector2d(1.0, NAN);
  m.range = 1.0;
  m.sigma = 0.1;
  status = FixedPositionRangeResidual::Create(m, &cost);
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(cost, nullptr);
  EXPECT_NE(status.message().find("u "), std::string::npos);
  m.u.setZero();
  m.range = 0.0;
  status = FixedPositionRangeResidual::Create(m, &cost);
  EXPECT_NE(status.message().find("range"), std::string::npos);
  m.range = 1.0;
  m.sigma = -0.1;
  EXPECT_EQ(FixedPositionRangeResidual::Create(m), nullptr);
}

// i-WLS (eq. 5) on noise-free ranges from a perturbed start lands on the
// truth; the robot-pose form with constant robot blocks agrees.
TEST(RangeResidualTest, EndToEndConvergesToTruth) {
  for (uint64_t seed = 21; seed <= 30; ++seed) {
    const Instance inst = NoiseFree(6, seed, testing::Geometry::kRandomWalk);
    for (bool robot_pose_form : {false, true}) {
      // i-WLS has local minima (Fig. 4); start near the truth, as from
      // SD-WLS.
      double relative[3] = {inst.truth.x + 0.1, inst.truth.y - 0.1,
                            inst.truth.theta + 0.05};
      std::vector<std::array<double, 3>> poses1, poses2;
      poses1.reserve(inst.measurements.size());
      poses2.reserve(inst.measurements.size());
      ceres::Problem problem;
      for (const RangeMeasurement& m : inst.measurements) {
        if (robot_pose_form) {
          poses1.push_back({m.u.x(), m.u.y(), 0.0});
          poses2.push_back({m.v.x(), m.v.y(), 0.0});
          problem.AddResidualBlock(RangeResidual::Create(m.range, m.sigma),
                                   nullptr, relative, poses1.back().data(),
                                   poses2.back().data());
          problem.SetParameterBlockConstant(poses1.back().data());
          problem.SetParameterBlockConstant(poses2.back().data());
        } else {
          problem.AddResidualBlock(FixedPositionRangeResidual::Create(m),
                                   nullptr, relative);
        }
      }
      problem.SetManifold(relative, new Pose2Manifold);
      ceres::Solver::Options options;
      options.function_tolerance = 1e-14;
      options.gradient_tolerance = 1e-14;
      options.parameter_tolerance = 1e-14;
      ceres::Solver::Summary summary;
      ceres::Solve(options, &problem, &summary);
      ASSERT_TRUE(summary.IsSolutionUsable()) << summary.BriefReport();
      EXPECT_NEAR(relative[0], inst.truth.x, 1e-7) << "seed " << seed;
      EXPECT_NEAR(relative[1], inst.truth.y, 1e-7) << "seed " << seed;
      EXPECT_NEAR(WrapAngle(relative[2] - inst.truth.theta), 0.0, 1e-8)
          << "seed " << seed;
      EXPECT_LT(summary.final_cost, 1e-16) << summary.FullReport();
    }
  }
}

}  // namespace
}  // namespace rangepose
