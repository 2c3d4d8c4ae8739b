// Estimate() with odometry and antenna lever arms (OdometryData::antennas):
// the two-robot pipeline with the antennas rotating with the pose chains.
// Truth from simulated world poses; the ranges are computed here between
// the antennas' world positions.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "rangepose/core/angle.h"
#include "rangepose/solvers/estimator.h"
#include "rangepose/testing/team_simulation.h"

namespace rangepose {
namespace {

struct Case {
  EstimationProblem problem;
  Pose2 truth;
};

// Two robots of SimulateTeam (20 nodes), one range per node time between
// antennas 0.2 m off centre (one of two per robot, picked at random).
Case Simulate(uint64_t seed, bool noise, bool antennas = true) {
  sim::TeamSimulationOptions options;
  options.num_robots = 2;
  options.num_nodes = 20;
  options.model.add_range_noise = noise;
  options.model.add_odometry_noise = noise;
  std::mt19937_64 rng(seed);
  sim::TeamSimulation s;
  EXPECT_TRUE(sim::SimulateTeam(options, &rng, &s).ok());
  const std::vector<Eigen::Vector2d> arms = {Eigen::Vector2d(0.2, 0.0),
                                             Eigen::Vector2d(-0.1, 0.17)};
  std::uniform_int_distribution<int> pick(0, 1);
  std::normal_distribution<double> normal(0.0, 1.0);
  Case c;
  c.truth = s.TrueFrame(0, 1);
  c.problem.odometry.emplace();
  for (int r = 0; r < 2; ++r) {
    c.problem.odometry->chains[r] = s.problem.robots[r].odometry;
  }
  for (int k = 0; k < options.num_nodes; ++k) {
    const Eigen::Vector2d a1 = antennas ? arms[pick(rng)] : Eigen::Vector2d();
    const Eigen::Vector2d a2 = antennas ? arms[pick(rng)] : Eigen::Vector2d();
    RangeMeasurement m;
    m.sigma = 0.05;
    m.range =
        (s.world_poses[0][k].Transform(a1) - s.world_poses[1][k].Transform(a2))
            .norm() +
        (noise ? m.sigma * normal(rng) : 0.0);
    c.problem.measurements.push_back(m);
    if (antennas) {
      c.problem.odometry->antennas[0].push_back(a1);
      c.problem.odometry->antennas[1].push_back(a2);
    }
  }
  return c;
}

Eigen::Vector3d Difference(const Pose2& a, const Pose2& b) {
  return Eigen::Vector3d(a.x - b.x, a.y - b.y, WrapAngle(a.theta - b.theta));
}

TEST(AntennaEstimatorTest, RecoversNoiseFreePoseWithLeverArms) {
  for (uint64_t seed : {1u, 2u, 3u}) {
    const Case c = Simulate(40 + seed, /*noise=*/false);
    const EstimateResult r = Estimate(c.problem);
    ASSERT_TRUE(r.status.ok()) << r.status.ToString();
    EXPECT_LT(Difference(r.pose, c.truth).norm(), 1e-6) << "seed " << seed;
    bool relinearized = false;
    for (const EstimateStage& s : r.stages) {
      relinearized = relinearized || s.name == "sdwls_relinearized";
    }
    EXPECT_TRUE(relinearized);
    for (const EstimateRange& range : r.ranges) {
      EXPECT_LT(std::abs(range.whitened_residual), 1e-5);
    }
  }
}

// The same data with the lever arms dropped from the model do not fit: the
// arms are used, not ignored.
TEST(AntennaEstimatorTest, IgnoringTheLeverArmsMissesTheTruth) {
  Case c = Simulate(41, /*noise=*/false);
  c.problem.odometry->antennas[0].clear();
  c.problem.odometry->antennas[1].clear();
  const EstimateResult r = Estimate(c.problem);
  ASSERT_FALSE(r.minima.empty());
  EXPECT_GT(r.cost, 1.0);
  EXPECT_GT(Difference(r.pose, c.truth).norm(), 1e-3);
}

// Zero lever arms given explicitly: the same code path as none (the pose
// and cost bit-identical).
TEST(AntennaEstimatorTest, ZeroLeverArmsAreBitIdenticalToNone) {
  const Case none = Simulate(42, /*noise=*/true, /*antennas=*/false);
  Case zero = none;
  zero.problem.odometry->antennas[0].assign(20, Eigen::Vector2d::Zero());
  zero.problem.odometry->antennas[1].assign(20, Eigen::Vector2d::Zero());
  const EstimateResult a = Estimate(none.problem);
  const EstimateResult b = Estimate(zero.problem);
  ASSERT_TRUE(a.status.ok()) << a.status.ToString();
  EXPECT_EQ(a.pose.x, b.pose.x);
  EXPECT_EQ(a.pose.y, b.pose.y);
  EXPECT_EQ(a.pose.theta, b.pose.theta);
  EXPECT_EQ(a.cost, b.cost);
  // The covariance to rounding: ceres::Covariance orders the blocks by
  // address, which the extra allocations change (the same call repeated is
  // bit-identical).
  EXPECT_TRUE(a.covariance.isApprox(b.covariance, 1e-12));
}

// NEES of the relative pose over seeded runs: chi-square with 3 dof.
TEST(AntennaEstimatorTest, CovarianceIsConsistentWithLeverArms) {
  std::vector<double> nees;
  for (int seed = 0; seed < 60; ++seed) {
    const Case c = Simulate(600 + seed, /*noise=*/true);
    const EstimateResult r = Estimate(c.problem);
    if (!r.status.ok() || !r.has_covariance) continue;
    const Eigen::Vector3d d = Difference(r.pose, c.truth);
    nees.push_back(d.dot(r.covariance.ldlt().solve(d)));
  }
  ASSERT_GE(nees.size(), 50u);
  std::sort(nees.begin(), nees.end());
  const double median = nees[nees.size() / 2];
  const double inside =
      static_cast<double>(std::count_if(nees.begin(), nees.end(),
                                        [](double x) { return x < 7.81; })) /
      nees.size();
  std::printf(
      "two robots, antennas: %zu ok of 60, NEES median %.3f, %.1f%% "
      "inside 7.81\n",
      nees.size(), median, 100.0 * inside);
  EXPECT_GE(median, 1.9);
  EXPECT_LE(median, 3.3);
  EXPECT_GE(inside, 0.85);
}

TEST(AntennaEstimatorTest, BadLeverArmsAreInvalidArgument) {
  Case c = Simulate(43, /*noise=*/true);
  EstimationProblem wrong_size = c.problem;
  wrong_size.odometry->antennas[1].pop_back();
  EstimateResult r = Estimate(wrong_size);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("odometry.antennas[1]"), std::string::npos)
      << r.status.message();
  EstimationProblem not_finite = c.problem;
  not_finite.odometry->antennas[0][3] = Eigen::Vector2d(INFINITY, 0.0);
  r = Estimate(not_finite);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("antennas[0][3]"), std::string::npos);
  EstimationProblem correlated = c.problem;
  correlated.range_covariance = 0.0025 * Eigen::MatrixXd::Identity(20, 20);
  for (RangeMeasurement& m : correlated.measurements) m.sigma = 0.0;
  r = Estimate(correlated);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("range_covariance"), std::string::npos);
  // u given as the pose's position instead of the antenna's.
  EstimationProblem wrong_u = c.problem;
  wrong_u.measurements[2].u = Eigen::Vector2d(1.0, 1.0);
  r = Estimate(wrong_u);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("measurements[2].u"), std::string::npos);
}

}  // namespace
}  // namespace rangepose
