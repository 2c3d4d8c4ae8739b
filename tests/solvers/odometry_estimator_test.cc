// The pipeline with simulated wheel odometry (the seed paper's Sec. VI):
// two differential-drive robots, 10 Hz wheel odometry with 8 mm/s
// wheel-velocity noise, range noise 0.05 m, 4 to 7 measurements a few seconds
// apart. Checks the covariance consistency (NEES) and that modelling the
// odometry uncertainty does not make the errors worse.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "rangepose/globalinit/odometry.h"
#include "rangepose/solvers/estimator.h"

namespace rangepose {
namespace {

constexpr double kDt = 0.1;            // s, 10 Hz odometry
constexpr double kWheelNoise = 0.008;  // m/s per wheel
constexpr double kWheelBase = 0.35;    // m
constexpr double kRangeSigma = 0.05;   // m
constexpr int kStepsBetween = 30;      // 3 s between measurements

struct Robot {
  Pose2 world;     // true pose in the world
  Pose2 odometry;  // integrated odometry in the robot's own frame
};

struct Trial {
  EstimationProblem problem;
  Pose2 truth;
};

// One 0.1 s step: true motion from commanded wheel speeds, odometry from
// noisy ones; returns the increment covariance of the step (body frame).
Eigen::Matrix3d Step(double v, double omega, std::mt19937_64& rng,
                     Robot* robot) {
  std::normal_distribution<double> noise(0.0, kWheelNoise);
  const double vl = v - 0.5 * kWheelBase * omega;
  const double vr = v + 0.5 * kWheelBase * omega;
  robot->world = robot->world.Compose(Pose2{v * kDt, 0.0, omega * kDt});
  const double ml = vl + noise(rng), mr = vr + noise(rng);
  const double mv = 0.5 * (ml + mr), mw = (mr - ml) / kWheelBase;
  robot->odometry = robot->odometry.Compose(Pose2{mv * kDt, 0.0, mw * kDt});
  Eigen::Matrix3d Q = Eigen::Matrix3d::Zero();
  Q(0, 0) = 0.5 * kWheelNoise * kWheelNoise * kDt * kDt;
  Q(2, 2) =
      2.0 * kWheelNoise * kWheelNoise / (kWheelBase * kWheelBase) * kDt * kDt;
  Q(1, 1) = 1e-3 * Q(0, 0);  // keep it positive definite
  return Q;
}

Trial MakeTrial(int seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> range_noise(0.0, kRangeSigma);
  Robot robots[2];
  robots[0].world = Pose2{1.0 + 2.0 * uniform(rng), 1.0 + 3.0 * uniform(rng),
                          M_PI * (2.0 * uniform(rng) - 1.0)};
  robots[1].world = Pose2{1.0 + 2.0 * uniform(rng), 1.0 + 3.0 * uniform(rng),
                          M_PI * (2.0 * uniform(rng) - 1.0)};
  const int n = 4 + seed % 4;
  Trial trial;
  trial.truth = robots[0].world.Inverse().Compose(robots[1].world);
  trial.problem.has_odometry = true;
  OdometryData& odo = trial.problem.odometry;
  for (int i = 0; i < n; ++i) {
    if (i > 0) {
      // Drive between measurements; steer back towards the 4 m x 5 m area.
      std::vector<Pose2> chain[2] = {{Pose2{}}, {Pose2{}}};
      std::vector<Eigen::Matrix3d> q[2];
      const Pose2 start[2] = {robots[0].odometry, robots[1].odometry};
      for (int r = 0; r < 2; ++r) {
        const double v = 0.3 + 0.3 * uniform(rng);
        double omega = 0.8 * (2.0 * uniform(rng) - 1.0);
        for (int s = 0; s < kStepsBetween; ++s) {
          const Eigen::Vector2d to_center =
              Eigen::Vector2d(2.0, 2.5) - robots[r].world.translation();
          const double bearing = WrapAngle(
              std::atan2(to_center.y(), to_center.x()) - robots[r].world.theta);
          if (to_center.norm() > 2.0) omega = 0.8 * bearing;
          q[r].push_back(Step(v, omega, rng, &robots[r]));
          chain[r].push_back(Between(start[r], robots[r].odometry));
        }
      }
      for (int r = 0; r < 2; ++r) {
        Eigen::MatrixXd S;
        EXPECT_TRUE(
            PropagateOdometryCovariance(chain[r], q[r], &S, nullptr).ok());
        const Eigen::Matrix3d increment =
            S.bottomRightCorner<3, 3>();  // covariance of the whole interval
        (r == 0 ? odo.robot1_increment_covariances
                : odo.robot2_increment_covariances)
            .push_back(increment);
      }
    }
    odo.robot1_poses.push_back(robots[0].odometry);
    odo.robot2_poses.push_back(robots[1].odometry);
    RangeMeasurement m;
    m.u = robots[0].odometry.translation();
    m.v = robots[1].odometry.translation();
    m.range =
        (robots[0].world.translation() - robots[1].world.translation()).norm() +
        range_noise(rng);
    m.sigma = kRangeSigma;
    trial.problem.measurements.push_back(m);
  }
  return trial;
}

double Nees(const EstimateResult& r, const Pose2& truth) {
  const Eigen::Vector3d e(r.pose.x - truth.x, r.pose.y - truth.y,
                          WrapAngle(r.pose.theta - truth.theta));
  return e.dot(r.covariance.ldlt().solve(e));
}

TEST(OdometryEstimatorTest, ConsistentAndNoWorseThanIgnoringOdometry) {
  std::vector<double> nees, nees_ignored, error, error_ignored;
  int relinearized = 0;
  for (int seed = 0; seed < 400; ++seed) {
    const Trial trial = MakeTrial(1000 + seed);
    const EstimateResult with = Estimate(trial.problem);
    EstimationProblem ignored = trial.problem;
    ignored.has_odometry = false;
    const EstimateResult without = Estimate(ignored);
    if (!with.status.ok() || !without.status.ok() || !with.has_covariance ||
        !without.has_covariance) {
      continue;
    }
    for (const EstimateStage& s : with.stages) {
      if (s.name == "sdwls_relinearized") ++relinearized;
    }
    nees.push_back(Nees(with, trial.truth));
    nees_ignored.push_back(Nees(without, trial.truth));
    error.push_back(
        (with.pose.translation() - trial.truth.translation()).norm());
    error_ignored.push_back(
        (without.pose.translation() - trial.truth.translation()).norm());
  }
  ASSERT_GE(nees.size(), 360u);
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  auto inside = [](const std::vector<double>& v) {
    return std::count_if(v.begin(), v.end(),
                         [](double x) { return x < 7.81; }) /
           static_cast<double>(v.size());
  };
  std::printf(
      "[ odometry ] %zu trials (%d relinearized): NEES median %.2f, inside "
      "7.81 %.1f%%, median position error %.3f m; ignoring odometry "
      "uncertainty: NEES median %.2f, inside %.1f%%, error %.3f m\n",
      nees.size(), relinearized, median(nees), 100 * inside(nees),
      median(error), median(nees_ignored), 100 * inside(nees_ignored),
      median(error_ignored));
  EXPECT_EQ(relinearized, static_cast<int>(nees.size()));
  EXPECT_GE(median(nees), 1.9);
  EXPECT_LE(median(nees), 3.3);
  EXPECT_GE(inside(nees), 0.85);
  EXPECT_LE(median(error), 1.05 * median(error_ignored));
}

}  // namespace
}  // namespace rangepose
