// Estimate's inputs and outputs for a backend: positions from the odometry
// poses, optional data that cannot be silently ignored, each range's
// whitened residual and inlier flag (checked by direct evaluation), the
// refined chains, and, on clean data, the answer of all the ranges.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <random>
#include <vector>

#include "rangepose/solvers/estimator.h"
#include "rangepose/testing/instances.h"
#include "rangepose/testing/two_robot_simulation.h"

namespace rangepose {
namespace {

EstimationProblem Simulated(int n, uint64_t seed) {
  sim::TwoRobotSimulationOptions options;
  options.num_measurements = n;
  options.record_trajectories = false;
  std::mt19937_64 rng(seed);
  sim::TwoRobotSimulation s;
  EXPECT_TRUE(sim::SimulateTwoRobots(options, &rng, &s).ok());
  return s.problem;
}

EstimationProblem RangesOnly(int n, uint64_t seed) {
  testing::InstanceOptions options;
  options.num_measurements = n;
  EstimationProblem p;
  p.measurements = testing::GenerateInstance(options, seed).measurements;
  return p;
}

// (|p + C v - u| - z) / sigma, written out.
double Whitened(const Pose2& pose, const Eigen::Vector2d& u,
                const Eigen::Vector2d& v, double range, double sigma) {
  return ((pose.translation() + RotationMatrix(pose.theta) * v - u).norm() -
          range) /
         sigma;
}

TEST(EstimateOutputsTest, PositionsComeFromTheOdometryPoses) {
  const EstimationProblem given = Simulated(20, 5);
  EstimationProblem zero = given;
  for (RangeMeasurement& m : zero.measurements) {
    m.u.setZero();
    m.v.setZero();
  }
  const EstimateResult a = Estimate(given);
  const EstimateResult b = Estimate(zero);
  ASSERT_TRUE(a.status.ok()) << a.status.ToString();
  ASSERT_TRUE(b.status.ok()) << b.status.ToString();
  EXPECT_EQ(a.pose.x, b.pose.x);
  EXPECT_EQ(a.pose.y, b.pose.y);
  EXPECT_EQ(a.pose.theta, b.pose.theta);

  // Positions given that disagree with the poses are an error, not ignored.
  EstimationProblem bad = zero;
  bad.measurements[3].u = Eigen::Vector2d(0.5, 0.5);
  EstimateResult r = Estimate(bad);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("measurements[3].u"), std::string::npos)
      << r.status.message();
  bad = given;
  bad.measurements[7].v.x() += 0.01;
  r = Estimate(bad);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("measurements[7].v"), std::string::npos);
}

TEST(EstimateOutputsTest, SigmasMustAgreeWithTheRangeCovariance) {
  EstimationProblem p = RangesOnly(10, 3);
  const int n = static_cast<int>(p.measurements.size());
  const double sigma = p.measurements[0].sigma;
  p.range_covariance = sigma * sigma * Eigen::MatrixXd::Identity(n, n);
  EXPECT_TRUE(Estimate(p).status.ok());  // equal: fine
  for (RangeMeasurement& m : p.measurements) m.sigma = 0.0;
  EXPECT_TRUE(Estimate(p).status.ok());  // left 0: fine
  p.measurements[4].sigma = 2.0 * sigma;
  const EstimateResult r = Estimate(p);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("measurements[4].sigma"), std::string::npos)
      << r.status.message();
}

TEST(EstimateOutputsTest, RangesAndChainsWithOdometry) {
  for (uint64_t seed : {1u, 2u, 9u}) {
    const EstimationProblem p = Simulated(40, seed);
    const EstimateResult r = Estimate(p);
    ASSERT_TRUE(r.status.ok()) << r.status.ToString();
    const size_t n = p.measurements.size();
    ASSERT_EQ(r.ranges.size(), n);
    ASSERT_TRUE(r.refined_chains.has_value());
    double range_cost = 0.0;
    for (int robot = 0; robot < 2; ++robot) {
      const std::vector<Pose2>& chain = (*r.refined_chains)[robot];
      ASSERT_EQ(chain.size(), n);
      // The first pose is the frame's origin (held constant).
      const Pose2& first = p.odometry->chains[robot].poses[0];
      EXPECT_NEAR(chain[0].x, first.x, 1e-12);
      EXPECT_NEAR(chain[0].y, first.y, 1e-12);
    }
    for (size_t i = 0; i < n; ++i) {
      const RangeMeasurement& m = p.measurements[i];
      const double w =
          Whitened(r.pose, (*r.refined_chains)[0][i].translation(),
                   (*r.refined_chains)[1][i].translation(), m.range, m.sigma);
      EXPECT_NEAR(r.ranges[i].whitened_residual, w, 1e-9) << i;
      EXPECT_TRUE(r.ranges[i].inlier);
      range_cost += 0.5 * w * w;
    }
    // The refined cost is the ranges' plus the odometry's (>= 0).
    EXPECT_LE(range_cost, r.cost + 1e-9);
  }
}

TEST(EstimateOutputsTest, RangesWithoutOdometryAndAnOutlier) {
  EstimationProblem p = RangesOnly(20, 11);
  EstimateResult r = Estimate(p);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  EXPECT_FALSE(r.refined_chains.has_value());
  ASSERT_EQ(r.ranges.size(), p.measurements.size());
  double cost = 0.0;
  for (size_t i = 0; i < p.measurements.size(); ++i) {
    const RangeMeasurement& m = p.measurements[i];
    const double w = Whitened(r.pose, m.u, m.v, m.range, m.sigma);
    EXPECT_NEAR(r.ranges[i].whitened_residual, w, 1e-9);
    cost += 0.5 * w * w;
  }
  EXPECT_NEAR(cost, r.cost, 1e-9 * (1.0 + cost));
  EXPECT_EQ(r.loss, RobustLossType::kNone);

  p.measurements[6].range += 1.0;  // NLOS: 20 sigma
  r = Estimate(p);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  ASSERT_EQ(r.outliers, std::vector<int>{6});
  EXPECT_FALSE(r.ranges[6].inlier);
  // Predicted minus measured: the range is 1 m too long.
  EXPECT_LT(r.ranges[6].whitened_residual, -10.0);
  for (size_t i = 0; i < p.measurements.size(); ++i) {
    if (i != 6) {
      EXPECT_TRUE(r.ranges[i].inlier) << i;
    }
  }
  EXPECT_EQ(r.loss, RobustLossType::kHuber);  // guards what was missed
}

TEST(EstimateOutputsTest, ReadmissionSigmasIsValidated) {
  EstimatorOptions options;
  for (double bad : {-1.0, std::nan(""), HUGE_VAL}) {
    options.readmission_sigmas = bad;
    const EstimateResult r = Estimate(RangesOnly(10, 1), options);
    EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(r.status.message().find("readmission_sigmas"), std::string::npos);
  }
}

// On clean data the default answer is the all-ranges answer: clean ranges
// rejected by RANSAC are readmitted (examples/clean_rejection measures it
// over 1000 trials per N).
TEST(EstimateOutputsTest, CleanDataGiveTheAllRangesAnswer) {
  EstimatorOptions all;
  all.outlier_rejection.enabled = false;
  for (bool odometry : {false, true}) {
    const int trials = testing::ScaledTrialCount(odometry ? 60 : 400, 20);
    int same = 0, compared = 0, readmitted = 0;
    for (int k = 0; k < trials; ++k) {
      const EstimationProblem p =
          odometry ? Simulated(30, 100 + k) : RangesOnly(30, 100 + k);
      const EstimateResult def = Estimate(p);
      const EstimateResult ref = Estimate(p, all);
      if (!def.status.ok() || !ref.status.ok()) continue;
      ++compared;
      const Eigen::Vector3d d(def.pose.x - ref.pose.x, def.pose.y - ref.pose.y,
                              WrapAngle(def.pose.theta - ref.pose.theta));
      if (std::sqrt(d.dot(ref.covariance.inverse() * d)) <= 0.5) ++same;
      readmitted += def.outliers.empty() ? 0 : 1;
    }
    SCOPED_TRACE(odometry ? "odometry" : "ranges only");
    EXPECT_GE(compared, trials * 9 / 10);
    EXPECT_GE(same, compared - compared / 200);  // >= 99.5%
    EXPECT_LE(readmitted, compared / 100);
  }
}

}  // namespace
}  // namespace rangepose
