// The O(N) chain refinement (solvers/src/chain_smoother.h) against Ceres on
// the same objective: the same cost at the same point, the same optimum, and
// its Schur complement against ceres::Covariance.
#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <array>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "chain_smoother.h"
#include "rangepose/cost_functions/odometry_residual.h"
#include "rangepose/cost_functions/pose2_manifold.h"
#include "rangepose/cost_functions/range_residual.h"
#include "rangepose/testing/two_robot_simulation.h"

namespace rangepose {
namespace {

struct Instance {
  EstimationProblem problem;
  Pose2 truth;
  std::vector<double> sigmas, variances;
};

Instance Simulate(int n, int seed) {
  sim::TwoRobotSimulationOptions options;
  options.num_measurements = n;
  options.record_trajectories = false;
  std::mt19937_64 rng(seed);
  sim::TwoRobotSimulation simulation;
  EXPECT_TRUE(sim::SimulateTwoRobots(options, &rng, &simulation).ok());
  Instance instance{simulation.problem, simulation.relative_pose, {}, {}};
  for (const RangeMeasurement& m : instance.problem.measurements) {
    instance.sigmas.push_back(m.sigma);
    instance.variances.push_back(m.sigma * m.sigma);
  }
  return instance;
}

// The objective built independently with Ceres from rangepose's residuals.
struct CeresObjective {
  double relative[3];
  std::vector<std::array<double, 3>> robot1, robot2;
  ceres::Problem problem;

  CeresObjective(const Instance& instance, const Pose2& r,
                 const std::vector<Pose2>& p1, const std::vector<Pose2>& p2,
                 ceres::LossFunction* loss) {
    relative[0] = r.x;
    relative[1] = r.y;
    relative[2] = r.theta;
    const int n = static_cast<int>(p1.size());
    for (int k = 0; k < n; ++k) {
      robot1.push_back({p1[k].x, p1[k].y, p1[k].theta});
      robot2.push_back({p2[k].x, p2[k].y, p2[k].theta});
    }
    auto* manifold = new Pose2Manifold;
    problem.AddParameterBlock(relative, 3, manifold);
    for (int k = 0; k < n; ++k) {
      problem.AddParameterBlock(robot1[k].data(), 3, manifold);
      problem.AddParameterBlock(robot2[k].data(), 3, manifold);
      problem.AddResidualBlock(
          RangeResidual::Create(instance.problem.measurements[k].range,
                                instance.sigmas[k]),
          loss, relative, robot1[k].data(), robot2[k].data());
    }
    problem.SetParameterBlockConstant(robot1[0].data());
    problem.SetParameterBlockConstant(robot2[0].data());
    const OdometryData& odo = *instance.problem.odometry;
    for (int k = 1; k < n; ++k) {
      problem.AddResidualBlock(
          OdometryResidual::Create(
              Between(odo.chains[0].poses[k - 1], odo.chains[0].poses[k]),
              odo.chains[0].increment_covariances[k - 1]),
          nullptr, robot1[k - 1].data(), robot1[k].data());
      problem.AddResidualBlock(
          OdometryResidual::Create(
              Between(odo.chains[1].poses[k - 1], odo.chains[1].poses[k]),
              odo.chains[1].increment_covariances[k - 1]),
          nullptr, robot2[k - 1].data(), robot2[k].data());
    }
  }
  double Cost() {
    double cost = 0.0;
    EXPECT_TRUE(problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost,
                                 nullptr, nullptr, nullptr));
    return cost;
  }
  void Solve() {
    ceres::Solver::Options options;
    options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    options.max_num_iterations = 1000;
    options.function_tolerance = 1e-14;
    options.gradient_tolerance = 1e-14;
    options.parameter_tolerance = 1e-14;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    EXPECT_TRUE(summary.IsSolutionUsable()) << summary.BriefReport();
  }
  Eigen::Matrix3d RelativeCovariance() {
    ceres::Covariance::Options options;
    options.algorithm_type = ceres::DENSE_SVD;
    ceres::Covariance covariance(options);
    std::vector<std::pair<const double*, const double*>> pairs = {
        {relative, relative}};
    EXPECT_TRUE(covariance.Compute(pairs, &problem));
    Eigen::Matrix<double, 3, 3, Eigen::RowMajor> c;
    covariance.GetCovarianceBlock(relative, relative, c.data());
    return c;
  }
};

// A start near the truth: the smoothed chains at a perturbed relative pose.
void Start(const Instance& instance, std::mt19937_64* rng, Pose2* relative,
           std::vector<Pose2>* robot1, std::vector<Pose2>* robot2) {
  std::normal_distribution<double> noise(0.0, 0.05);
  const double dx = noise(*rng);
  const double dy = noise(*rng);
  const double dtheta = noise(*rng);
  *relative = Pose2{instance.truth.x + dx, instance.truth.y + dy,
                    WrapAngle(instance.truth.theta + dtheta)};
  internal::SmoothOdometryChains(instance.problem, instance.variances,
                                 *relative, robot1, robot2);
}

double RelativeDistance(const Pose2& a, const Pose2& b,
                        const Eigen::Matrix3d& covariance) {
  const Eigen::Vector3d d(a.x - b.x, a.y - b.y, WrapAngle(a.theta - b.theta));
  return std::sqrt(d.dot(covariance.ldlt().solve(d)));
}

TEST(ChainRefinementTest, CostsAreCeresCostsAtTheSamePoints) {
  std::mt19937_64 rng(71);
  for (const bool robust : {false, true}) {
    const Instance instance = Simulate(60, 500 + robust);
    Pose2 relative;
    std::vector<Pose2> robot1, robot2;
    Start(instance, &rng, &relative, &robot1, &robot2);
    const std::vector<Pose2> first = {robot1[0], robot2[0]};
    ceres::HuberLoss huber(1.0);
    const ceres::LossFunction* loss = robust ? &huber : nullptr;
    CeresObjective before(instance, relative, robot1, robot2,
                          robust ? new ceres::HuberLoss(1.0) : nullptr);
    internal::ChainRefinementOptions options;
    options.max_steps = 2;
    const internal::ChainRefinementSummary summary =
        internal::RefineOdometryChains(instance.problem, instance.sigmas, loss,
                                       options, &relative, &robot1, &robot2);
    ASSERT_TRUE(summary.ok);
    EXPECT_EQ(summary.steps, 2);
    EXPECT_LT(summary.final_cost, summary.initial_cost);
    EXPECT_NEAR(summary.initial_cost, before.Cost(),
                1e-10 * summary.initial_cost);
    CeresObjective after(instance, relative, robot1, robot2,
                         robust ? new ceres::HuberLoss(1.0) : nullptr);
    EXPECT_NEAR(summary.final_cost, after.Cost(), 1e-10 * summary.final_cost);
    EXPECT_EQ(robot1[0].x, first[0].x);
    EXPECT_EQ(robot2[0].theta, first[1].theta);
  }
}

TEST(ChainRefinementTest, ReachesTheCeresOptimumWithItsMarginalInformation) {
  std::mt19937_64 rng(72);
  for (int trial = 0; trial < 10; ++trial) {
    SCOPED_TRACE(trial);
    const Instance instance = Simulate(40, 600 + trial);
    Pose2 relative;
    std::vector<Pose2> robot1, robot2;
    Start(instance, &rng, &relative, &robot1, &robot2);
    CeresObjective reference(instance, relative, robot1, robot2, nullptr);
    reference.Solve();
    const double optimum = reference.Cost();
    const Eigen::Matrix3d covariance = reference.RelativeCovariance();

    internal::ChainRefinementOptions options;
    options.max_steps = 200;
    options.function_tolerance = 0.0;
    options.relative_pose_tolerance = 0.0;
    options.relative_pose_mahalanobis_tolerance = 0.0;
    const internal::ChainRefinementSummary summary =
        internal::RefineOdometryChains(instance.problem, instance.sigmas,
                                       nullptr, options, &relative, &robot1,
                                       &robot2);
    ASSERT_TRUE(summary.ok);
    EXPECT_LE(summary.final_cost, optimum * (1.0 + 1e-9) + 1e-9);
    const Pose2 ceres_relative{reference.relative[0], reference.relative[1],
                               reference.relative[2]};
    EXPECT_LT(RelativeDistance(relative, ceres_relative, covariance), 1e-4);
    // The Schur complement is the inverse of Ceres' marginal covariance.
    const Eigen::Matrix3d product = summary.relative_information * covariance;
    EXPECT_LT((product - Eigen::Matrix3d::Identity()).norm(), 1e-4) << product;
  }
}

TEST(ChainRefinementTest, FixedRelativePoseReachesTheConditionalOptimum) {
  std::mt19937_64 rng(73);
  const Instance instance = Simulate(40, 700);
  Pose2 relative;
  std::vector<Pose2> robot1, robot2;
  Start(instance, &rng, &relative, &robot1, &robot2);
  const Pose2 start = relative;
  CeresObjective reference(instance, relative, robot1, robot2, nullptr);
  reference.problem.SetParameterBlockConstant(reference.relative);
  reference.Solve();
  internal::ChainRefinementOptions options;
  options.vary_relative = false;
  options.max_steps = 200;
  options.function_tolerance = 0.0;
  const internal::ChainRefinementSummary summary =
      internal::RefineOdometryChains(instance.problem, instance.sigmas, nullptr,
                                     options, &relative, &robot1, &robot2);
  ASSERT_TRUE(summary.ok);
  EXPECT_EQ(relative.x, start.x);
  EXPECT_EQ(relative.theta, start.theta);
  EXPECT_NEAR(summary.final_cost, reference.Cost(), 1e-9 * reference.Cost());
}

TEST(ChainRefinementTest, InvalidSigmaChangesNothing) {
  std::mt19937_64 rng(74);
  Instance instance = Simulate(20, 800);
  Pose2 relative;
  std::vector<Pose2> robot1, robot2;
  Start(instance, &rng, &relative, &robot1, &robot2);
  const Pose2 start = relative, pose = robot1[5];
  instance.sigmas[3] = 0.0;
  const internal::ChainRefinementSummary summary =
      internal::RefineOdometryChains(instance.problem, instance.sigmas, nullptr,
                                     {}, &relative, &robot1, &robot2);
  EXPECT_FALSE(summary.ok);
  EXPECT_EQ(relative.x, start.x);
  EXPECT_EQ(robot1[5].y, pose.y);
}

}  // namespace
}  // namespace rangepose
