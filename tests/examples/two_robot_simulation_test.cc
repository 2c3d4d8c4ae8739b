// The two-robot simulator (rangepose/testing/two_robot_simulation.h): sizes and
// defaults, noise-free runs, consistency of the truth with the world
// trajectories, the O(steps) increment covariance against
// PropagateOdometryCovariance, statistical consistency of the odometry
// covariances, determinism, large N and option validation.
#include "rangepose/testing/two_robot_simulation.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "rangepose/globalinit/odometry.h"

namespace rangepose {
namespace sim {
namespace {

double PoseDistance(const Pose2& a, const Pose2& b) {
  return std::max({std::abs(a.x - b.x), std::abs(a.y - b.y),
                   std::abs(WrapAngle(a.theta - b.theta))});
}

TwoRobotSimulation Simulate(const TwoRobotSimulationOptions& options,
                            uint64_t seed) {
  std::mt19937_64 rng(seed);
  TwoRobotSimulation simulation;
  const Status status = SimulateTwoRobots(options, &rng, &simulation);
  EXPECT_TRUE(status.ok()) << status.ToString();
  return simulation;
}

TEST(TwoRobotSimulationTest, DefaultsAndSizes) {
  TwoRobotSimulationOptions options;
  EXPECT_EQ(options.num_measurements, 10);
  EXPECT_EQ(options.measurement_interval, 3.0);
  EXPECT_EQ(options.odometry_period, 0.1);
  EXPECT_EQ(options.wheel_velocity_sigma, 0.008);
  EXPECT_EQ(options.range_sigma, 0.05);
  EXPECT_EQ(options.area_width, 4.0);
  EXPECT_EQ(options.area_height, 5.0);
  std::string error;
  EXPECT_TRUE(options.IsValid(&error)) << error;

  const TwoRobotSimulation s = Simulate(options, 1);
  const size_t n = 10, samples = 9 * 30 + 1;
  const EstimationProblem& p = s.problem;
  ASSERT_EQ(p.measurements.size(), n);
  EXPECT_TRUE(p.odometry.has_value());
  EXPECT_FALSE(p.range_covariance.has_value());
  ASSERT_EQ(p.odometry->chains[0].poses.size(), n);
  ASSERT_EQ(p.odometry->chains[1].poses.size(), n);
  ASSERT_EQ(p.odometry->chains[0].increment_covariances.size(), n - 1);
  ASSERT_EQ(p.odometry->chains[1].increment_covariances.size(), n - 1);
  ASSERT_EQ(s.measurement_times.size(), n);
  ASSERT_EQ(s.robot1_world_poses.size(), n);
  ASSERT_EQ(s.robot2_true_poses.size(), n);
  ASSERT_EQ(s.true_ranges.size(), n);
  for (const RobotTrajectory* t :
       {&s.robot1_trajectory, &s.robot2_trajectory}) {
    ASSERT_EQ(t->times.size(), samples);
    ASSERT_EQ(t->world_poses.size(), samples);
    ASSERT_EQ(t->odometry_poses.size(), samples);
    EXPECT_NEAR(t->times.back(), 27.0, 1e-12);
  }
  // Both odometry frames start at the identity.
  EXPECT_EQ(PoseDistance(p.odometry->chains[0].poses[0], Pose2()), 0.0);
  EXPECT_EQ(PoseDistance(p.odometry->chains[1].poses[0], Pose2()), 0.0);
  for (size_t i = 0; i < n; ++i) {
    EXPECT_NEAR(s.measurement_times[i], 3.0 * i, 1e-12);
    const RangeMeasurement& m = p.measurements[i];
    EXPECT_EQ(m.u, p.odometry->chains[0].poses[i].translation());
    EXPECT_EQ(m.v, p.odometry->chains[1].poses[i].translation());
    EXPECT_EQ(m.sigma, 0.05);
    EXPECT_GT(m.range, 0.0);
    // The measurement times are odometry samples.
    EXPECT_EQ(PoseDistance(s.robot1_trajectory.world_poses[30 * i],
                           s.robot1_world_poses[i]),
              0.0);
    EXPECT_EQ(PoseDistance(s.robot2_trajectory.odometry_poses[30 * i],
                           p.odometry->chains[1].poses[i]),
              0.0);
  }
  for (size_t k = 0; k + 1 < n; ++k) {
    for (const Eigen::Matrix3d& q :
         {p.odometry->chains[0].increment_covariances[k],
          p.odometry->chains[1].increment_covariances[k]}) {
      EXPECT_TRUE(q.isApprox(q.transpose(), 1e-12));
      EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(q)
                    .eigenvalues()
                    .minCoeff(),
                0.0);
    }
  }
}

TEST(TwoRobotSimulationTest, NoiseFreeOdometryIsTruthAndRangesAreExact) {
  TwoRobotSimulationOptions options;
  options.num_measurements = 40;
  options.add_odometry_noise = false;
  options.add_range_noise = false;
  const TwoRobotSimulation s = Simulate(options, 7);
  const OdometryData& odo = *s.problem.odometry;
  for (int i = 0; i < 40; ++i) {
    EXPECT_LT(PoseDistance(odo.chains[0].poses[i], s.robot1_true_poses[i]),
              1e-9)
        << i;
    EXPECT_LT(PoseDistance(odo.chains[1].poses[i], s.robot2_true_poses[i]),
              1e-9)
        << i;
    const RangeMeasurement& m = s.problem.measurements[i];
    EXPECT_EQ(m.range, s.true_ranges[i]);
    EXPECT_EQ(m.sigma, 0.05);  // still a valid input
    EXPECT_NEAR((s.relative_pose.Transform(m.v) - m.u).norm(), m.range, 1e-9);
  }
  // The increment covariances still describe the nominal wheel noise.
  EXPECT_GT(odo.chains[0].increment_covariances[0](0, 0), 0.0);
}

TEST(TwoRobotSimulationTest, ZeroSigmasGiveZeroCovariances) {
  TwoRobotSimulationOptions options;
  options.num_measurements = 5;
  options.wheel_velocity_sigma = 0.0;
  options.range_sigma = 0.0;
  const TwoRobotSimulation s = Simulate(options, 3);
  for (int i = 0; i < 5; ++i) {
    EXPECT_LT(PoseDistance(s.problem.odometry->chains[0].poses[i],
                           s.robot1_true_poses[i]),
              1e-9);
    EXPECT_EQ(s.problem.measurements[i].range, s.true_ranges[i]);
    EXPECT_EQ(s.problem.measurements[i].sigma, 0.0);
  }
  EXPECT_EQ(s.problem.odometry->chains[1].increment_covariances[0].norm(), 0.0);
}

TEST(TwoRobotSimulationTest, TruthIsConsistentWithTheWorldTrajectories) {
  TwoRobotSimulationOptions options;
  options.num_measurements = 30;
  const TwoRobotSimulation s = Simulate(options, 11);
  const Pose2 frame1 = s.robot1_world_poses[0];
  const Pose2 frame2 = s.robot2_world_poses[0];
  EXPECT_LT(PoseDistance(s.relative_pose, Between(frame1, frame2)), 1e-12);
  EXPECT_LT(PoseDistance(s.robot1_trajectory.world_poses[0], frame1), 1e-15);
  for (int i = 0; i < 30; ++i) {
    const Pose2& w1 = s.robot1_world_poses[i];
    const Pose2& w2 = s.robot2_world_poses[i];
    EXPECT_NEAR(s.true_ranges[i], (w1.translation() - w2.translation()).norm(),
                1e-12);
    EXPECT_LT(PoseDistance(frame1.Compose(s.robot1_true_poses[i]), w1), 1e-9);
    EXPECT_LT(PoseDistance(frame2.Compose(s.robot2_true_poses[i]), w2), 1e-9);
    // Robot 2 in {1} via the relative pose: the true range again.
    const Eigen::Vector2d u = s.robot1_true_poses[i].translation();
    const Eigen::Vector2d v = s.robot2_true_poses[i].translation();
    EXPECT_NEAR((s.relative_pose.Transform(v) - u).norm(), s.true_ranges[i],
                1e-9);
    // The noisy range is close to the true one (0.05 m noise).
    EXPECT_NEAR(s.problem.measurements[i].range, s.true_ranges[i], 0.3);
  }
}

TEST(TwoRobotSimulationTest, TrueMotionDoesNotDependOnTheNoise) {
  TwoRobotSimulationOptions options;
  options.num_measurements = 12;
  const TwoRobotSimulation noisy = Simulate(options, 5);
  options.add_odometry_noise = false;
  options.add_range_noise = false;
  const TwoRobotSimulation exact = Simulate(options, 5);
  options.wheel_velocity_sigma = 0.05;
  options.range_sigma = 0.2;
  const TwoRobotSimulation exact_other_sigma = Simulate(options, 5);
  ASSERT_EQ(noisy.robot2_trajectory.world_poses.size(),
            exact.robot2_trajectory.world_poses.size());
  for (size_t k = 0; k < noisy.robot2_trajectory.world_poses.size(); ++k) {
    EXPECT_EQ(PoseDistance(noisy.robot2_trajectory.world_poses[k],
                           exact.robot2_trajectory.world_poses[k]),
              0.0);
    EXPECT_EQ(PoseDistance(noisy.robot1_trajectory.world_poses[k],
                           exact_other_sigma.robot1_trajectory.world_poses[k]),
              0.0);
  }
  EXPECT_EQ(noisy.true_ranges, exact.true_ranges);
  // The same seed gives the same data; another seed does not.
  const TwoRobotSimulation again = Simulate(TwoRobotSimulationOptions(), 5);
  const TwoRobotSimulation first = Simulate(TwoRobotSimulationOptions(), 5);
  const TwoRobotSimulation other = Simulate(TwoRobotSimulationOptions(), 6);
  for (size_t i = 0; i < first.problem.measurements.size(); ++i) {
    EXPECT_EQ(first.problem.measurements[i].range,
              again.problem.measurements[i].range);
    EXPECT_EQ(first.problem.measurements[i].u, again.problem.measurements[i].u);
  }
  EXPECT_NE(first.problem.measurements[0].range,
            other.problem.measurements[0].range);
}

Eigen::Matrix3d RandomCovariance(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  Eigen::Matrix3d a;
  for (int i = 0; i < 9; ++i) a(i / 3, i % 3) = g(rng);
  return 1e-4 * (a * a.transpose() + 0.1 * Eigen::Matrix3d::Identity());
}

TEST(IncrementCovarianceTest, MatchesPropagateOdometryCovariance) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> forward(0.0, 0.5), side(-0.1, 0.1),
      turn(-0.6, 0.6);
  for (int trial = 0; trial < 20; ++trial) {
    const int steps = 1 + trial;
    IncrementCovariance accumulator;
    accumulator.AddStep(Pose2{1.0, 2.0, 3.0}, Eigen::Matrix3d::Identity());
    accumulator.Reset();  // forgets everything
    EXPECT_EQ(accumulator.covariance().norm(), 0.0);
    EXPECT_EQ(PoseDistance(accumulator.increment(), Pose2()), 0.0);
    // A chain starting away from the origin: the increment is relative.
    const Pose2 start{0.7, -1.3, 2.5};
    std::vector<Pose2> chain = {start};
    std::vector<Pose2> relative_chain = {Pose2()};
    std::vector<Eigen::Matrix3d> covariances;
    for (int k = 0; k < steps; ++k) {
      const Pose2 step{forward(rng), side(rng), turn(rng)};
      covariances.push_back(RandomCovariance(rng));
      accumulator.AddStep(step, covariances.back());
      chain.push_back(chain.back().Compose(step));
      relative_chain.push_back(Between(start, chain.back()));
    }
    Eigen::MatrixXd joint;
    ASSERT_TRUE(PropagateOdometryCovariance(relative_chain, covariances, &joint,
                                            nullptr)
                    .ok());
    const Eigen::Matrix3d expected = joint.bottomRightCorner<3, 3>();
    EXPECT_LT((accumulator.covariance() - expected).norm(),
              1e-12 * expected.norm())
        << "steps " << steps;
    EXPECT_LT(PoseDistance(accumulator.increment(), relative_chain.back()),
              1e-12);
  }
}

TEST(TwoRobotSimulationTest, IncrementCovariancesFollowTheOdometryModel) {
  // Recompute interval 3 of each robot from the recorded odometry samples
  // with PropagateOdometryCovariance.
  TwoRobotSimulationOptions options;
  options.num_measurements = 6;
  const TwoRobotSimulation s = Simulate(options, 21);
  const Eigen::Matrix3d q = WheelOdometryStepCovariance(options);
  EXPECT_NEAR(q(0, 0), 0.5 * 0.008 * 0.008 * 0.01, 1e-20);
  EXPECT_NEAR(q(1, 1), 1e-3 * q(0, 0), 1e-24);
  EXPECT_NEAR(q(2, 2), 2.0 * 0.008 * 0.008 / (0.35 * 0.35) * 0.01, 1e-18);
  EXPECT_EQ(q(0, 2), 0.0);
  for (int r = 0; r < 2; ++r) {
    const RobotTrajectory& t =
        r == 0 ? s.robot1_trajectory : s.robot2_trajectory;
    const std::vector<Eigen::Matrix3d>& covariances =
        r == 0 ? s.problem.odometry->chains[0].increment_covariances
               : s.problem.odometry->chains[1].increment_covariances;
    const int interval = 3;  // from measurement 3 to measurement 4
    std::vector<Pose2> chain;
    for (int k = 30 * interval; k <= 30 * (interval + 1); ++k) {
      chain.push_back(
          Between(t.odometry_poses[30 * interval], t.odometry_poses[k]));
    }
    Eigen::MatrixXd joint;
    ASSERT_TRUE(PropagateOdometryCovariance(
                    chain, std::vector<Eigen::Matrix3d>(30, q), &joint, nullptr)
                    .ok());
    const Eigen::Matrix3d expected = joint.bottomRightCorner<3, 3>();
    EXPECT_LT((covariances[interval] - expected).norm(),
              1e-10 * expected.norm());
  }
}

TEST(TwoRobotSimulationTest, IncrementCovariancesAreConsistent) {
  // Over many intervals the odometry increments' errors, whitened by their
  // covariances, are chi-square with 3 degrees of freedom (mean 3).
  TwoRobotSimulationOptions options;
  options.num_measurements = 401;
  options.record_trajectories = false;
  const TwoRobotSimulation s = Simulate(options, 99);
  const OdometryData& odo = *s.problem.odometry;
  double sum = 0.0;
  int count = 0, inside = 0;
  for (int r = 0; r < 2; ++r) {
    const std::vector<Pose2>& measured =
        r == 0 ? odo.chains[0].poses : odo.chains[1].poses;
    const std::vector<Pose2>& truth =
        r == 0 ? s.robot1_true_poses : s.robot2_true_poses;
    const std::vector<Eigen::Matrix3d>& covariances =
        r == 0 ? odo.chains[0].increment_covariances
               : odo.chains[1].increment_covariances;
    for (size_t k = 1; k < measured.size(); ++k) {
      const Pose2 m = Between(measured[k - 1], measured[k]);
      const Pose2 t = Between(truth[k - 1], truth[k]);
      const Eigen::Vector3d e(m.x - t.x, m.y - t.y,
                              WrapAngle(m.theta - t.theta));
      const double nees = e.dot(covariances[k - 1].ldlt().solve(e));
      sum += nees;
      inside += nees < 7.81 ? 1 : 0;
      ++count;
    }
  }
  const double mean = sum / count;
  std::printf(
      "[ odometry ] %d increments: mean NEES %.3f (3 expected), %.1f%% "
      "below 7.81 (95%% expected)\n",
      count, mean, 100.0 * inside / count);
  EXPECT_GT(mean, 2.6);
  EXPECT_LT(mean, 3.3);
  EXPECT_GT(inside / static_cast<double>(count), 0.92);
}

TEST(TwoRobotSimulationTest, LargeNStaysNearTheArea) {
  TwoRobotSimulationOptions options;
  options.num_measurements = 10000;
  const TwoRobotSimulation s = Simulate(options, 2024);
  ASSERT_EQ(s.problem.measurements.size(), 10000u);
  ASSERT_EQ(s.robot1_trajectory.world_poses.size(), 9999u * 30u + 1u);
  for (const RangeMeasurement& m : s.problem.measurements) {
    ASSERT_GE(m.range, options.min_range);
  }
  double max_distance = 0.0;
  const Eigen::Vector2d center(2.0, 2.5);
  for (const RobotTrajectory* t :
       {&s.robot1_trajectory, &s.robot2_trajectory}) {
    for (const Pose2& p : t->world_poses) {
      max_distance = std::max(max_distance, (p.translation() - center).norm());
    }
  }
  std::printf("[ area ] farthest from the centre: %.3f m\n", max_distance);
  // Steering starts 2 m from the centre; the robots overshoot a little.
  EXPECT_LT(max_distance, 3.5);
}

TEST(TwoRobotSimulationTest, RejectsInvalidOptions) {
  std::mt19937_64 rng(1);
  TwoRobotSimulation s;
  auto expect_invalid = [&](const TwoRobotSimulationOptions& o,
                            const std::string& field) {
    std::string error;
    EXPECT_FALSE(o.IsValid(&error));
    EXPECT_NE(error.find(field), std::string::npos) << error;
    const Status status = SimulateTwoRobots(o, &rng, &s);
    EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(status.message().find(field), std::string::npos)
        << status.message();
  };
  TwoRobotSimulationOptions o;
  o.num_measurements = 0;
  expect_invalid(o, "num_measurements");
  o = TwoRobotSimulationOptions();
  o.measurement_interval = 0.01;  // rounds to zero odometry steps
  expect_invalid(o, "measurement_interval");
  o = TwoRobotSimulationOptions();
  o.wheel_base = 0.0;
  expect_invalid(o, "wheel_base");
  o = TwoRobotSimulationOptions();
  o.range_sigma = -1.0;
  expect_invalid(o, "range_sigma");
  o = TwoRobotSimulationOptions();
  o.wheel_velocity_sigma = std::nan("");
  expect_invalid(o, "wheel_velocity_sigma");
  o = TwoRobotSimulationOptions();
  o.start_margin = 2.0;  // half of the 4 m side
  expect_invalid(o, "start_margin");
  o = TwoRobotSimulationOptions();
  o.min_speed = 0.7;  // above max_speed
  expect_invalid(o, "speed");
  EXPECT_EQ(SimulateTwoRobots(TwoRobotSimulationOptions(), nullptr, &s).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(
      SimulateTwoRobots(TwoRobotSimulationOptions(), &rng, nullptr).code(),
      StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace sim
}  // namespace rangepose
