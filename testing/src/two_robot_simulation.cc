#include "rangepose/testing/two_robot_simulation.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "rangepose/globalinit/odometry.h"

namespace rangepose {
namespace sim {
namespace {

// One robot during the simulation.
struct Robot {
  Pose2 world;     // true pose in the world frame
  Pose2 odometry;  // dead-reckoned pose in its own odometry frame
  IncrementCovariance interval;
};

bool Finite(double x) { return std::isfinite(x); }

}  // namespace

bool TwoRobotSimulationOptions::IsValid(std::string* error) const {
  std::string message;
  if (num_measurements < 1) {
    message = "num_measurements must be >= 1";
  } else if (!(Finite(measurement_interval) && measurement_interval > 0.0)) {
    message = "measurement_interval must be finite and > 0";
  } else if (!(Finite(range_sigma) && range_sigma >= 0.0)) {
    message = "range_sigma must be finite and >= 0";
  } else if (!(Finite(min_range) && min_range > 0.0)) {
    message = "min_range must be finite and > 0";
  } else if (!(Finite(odometry_period) && odometry_period > 0.0)) {
    message = "odometry_period must be finite and > 0";
  } else if (!(Finite(wheel_base) && wheel_base > 0.0)) {
    message = "wheel_base must be finite and > 0";
  } else if (!(Finite(wheel_velocity_sigma) && wheel_velocity_sigma >= 0.0)) {
    message = "wheel_velocity_sigma must be finite and >= 0";
  } else if (!(Finite(lateral_variance_ratio) &&
               lateral_variance_ratio >= 0.0)) {
    message = "lateral_variance_ratio must be finite and >= 0";
  } else if (!(Finite(area_width) && area_width > 0.0 && Finite(area_height) &&
               area_height > 0.0)) {
    message = "area_width and area_height must be finite and > 0";
  } else if (!(Finite(start_margin) && start_margin >= 0.0 &&
               2.0 * start_margin < std::min(area_width, area_height))) {
    message =
        "start_margin must be >= 0 and less than half of each side of the "
        "area";
  } else if (!(Finite(min_speed) && Finite(max_speed) && min_speed >= 0.0 &&
               min_speed <= max_speed)) {
    message = "need finite speeds with 0 <= min_speed <= max_speed";
  } else if (!(Finite(max_turn_rate) && max_turn_rate >= 0.0)) {
    message = "max_turn_rate must be finite and >= 0";
  } else if (!(Finite(steer_radius) && steer_radius > 0.0)) {
    message = "steer_radius must be finite and > 0";
  } else if (!(Finite(steer_gain) && steer_gain >= 0.0)) {
    message = "steer_gain must be finite and >= 0";
  } else {
    const double steps = std::round(measurement_interval / odometry_period);
    if (!(steps >= 1.0 && steps <= 1e9)) {
      message =
          "measurement_interval / odometry_period must round to 1 ... 1e9 "
          "odometry steps";
    } else if (static_cast<double>(num_measurements - 1) * steps > 1e10) {
      message = "too many odometry steps (num_measurements * steps > 1e10)";
    }
  }
  if (message.empty()) return true;
  if (error != nullptr) *error = "TwoRobotSimulationOptions." + message;
  return false;
}

Eigen::Matrix3d WheelOdometryStepCovariance(
    const TwoRobotSimulationOptions& options) {
  const double s = options.wheel_velocity_sigma;
  const double dt = options.odometry_period;
  const double b = options.wheel_base;
  Eigen::Matrix3d q = Eigen::Matrix3d::Zero();
  q(0, 0) = 0.5 * s * s * dt * dt;                     // (l + r) / 2
  q(1, 1) = options.lateral_variance_ratio * q(0, 0);  // positive definite
  q(2, 2) = 2.0 * s * s / (b * b) * dt * dt;           // (r - l) / b
  return q;
}

void IncrementCovariance::Reset() {
  increment_ = Pose2();
  covariance_.setZero();
}

void IncrementCovariance::AddStep(const Pose2& step,
                                  const Eigen::Matrix3d& step_covariance) {
  const Pose2 previous = increment_;
  increment_ = previous.Compose(step);
  Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
  F(0, 2) = -(increment_.y - previous.y);
  F(1, 2) = increment_.x - previous.x;
  Eigen::Matrix3d G = Eigen::Matrix3d::Identity();
  G.topLeftCorner<2, 2>() = previous.rotation();
  const Eigen::Matrix3d propagated = F * covariance_ * F.transpose();
  covariance_ = propagated + G * step_covariance * G.transpose();
}

Status SimulateTwoRobots(const TwoRobotSimulationOptions& options,
                         std::mt19937_64* rng, TwoRobotSimulation* simulation) {
  if (rng == nullptr || simulation == nullptr) {
    return Status::InvalidArgument("rng and simulation must not be null");
  }
  std::string error;
  if (!options.IsValid(&error)) return Status::InvalidArgument(error);

  const int n = options.num_measurements;
  const long long steps_per_interval =
      std::llround(options.measurement_interval / options.odometry_period);
  const double dt = options.odometry_period;
  const Eigen::Matrix3d step_covariance = WheelOdometryStepCovariance(options);
  const Eigen::Vector2d center(0.5 * options.area_width,
                               0.5 * options.area_height);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  // Standard normals, scaled below; one generator for the wheels and one for
  // the ranges, so each keeps its own cached second value.
  std::normal_distribution<double> wheel_noise(0.0, 1.0);
  std::normal_distribution<double> range_noise(0.0, 1.0);
  const double wheel_sigma =
      options.add_odometry_noise ? options.wheel_velocity_sigma : 0.0;
  const double range_sigma =
      options.add_range_noise ? options.range_sigma : 0.0;

  TwoRobotSimulation out;
  Robot robots[2];
  for (Robot& robot : robots) {
    const double m = options.start_margin;
    robot.world.x = m + (options.area_width - 2.0 * m) * uniform(*rng);
    robot.world.y = m + (options.area_height - 2.0 * m) * uniform(*rng);
    robot.world.theta = M_PI * (2.0 * uniform(*rng) - 1.0);
  }
  const Pose2 frames[2] = {robots[0].world, robots[1].world};
  const Pose2 frame_inverses[2] = {frames[0].Inverse(), frames[1].Inverse()};
  out.relative_pose = frame_inverses[0].Compose(frames[1]);

  RobotTrajectory* trajectories[2] = {&out.robot1_trajectory,
                                      &out.robot2_trajectory};
  auto record = [&](int r, long long tick) {
    if (!options.record_trajectories) return;
    trajectories[r]->times.push_back(static_cast<double>(tick) * dt);
    trajectories[r]->world_poses.push_back(robots[r].world);
    trajectories[r]->odometry_poses.push_back(robots[r].odometry);
  };
  if (options.record_trajectories) {
    const size_t samples =
        static_cast<size_t>((n - 1) * steps_per_interval + 1);
    for (RobotTrajectory* t : trajectories) {
      t->times.reserve(samples);
      t->world_poses.reserve(samples);
      t->odometry_poses.reserve(samples);
    }
  }
  for (int r = 0; r < 2; ++r) record(r, 0);

  EstimationProblem& problem = out.problem;
  OdometryData& odometry = problem.odometry.emplace();
  problem.measurements.reserve(n);
  odometry.chains[0].poses.reserve(n);
  odometry.chains[1].poses.reserve(n);
  odometry.chains[0].increment_covariances.reserve(n - 1);
  odometry.chains[1].increment_covariances.reserve(n - 1);
  std::vector<Pose2>* world_poses[2] = {&out.robot1_world_poses,
                                        &out.robot2_world_poses};
  std::vector<Pose2>* true_poses[2] = {&out.robot1_true_poses,
                                       &out.robot2_true_poses};
  std::vector<Pose2>* odometry_poses[2] = {&odometry.chains[0].poses,
                                           &odometry.chains[1].poses};
  std::vector<Eigen::Matrix3d>* increment_covariances[2] = {
      &odometry.chains[0].increment_covariances,
      &odometry.chains[1].increment_covariances};

  for (int i = 0; i < n; ++i) {
    if (i > 0) {
      // Drive between measurements: robot 1's whole interval, then robot
      // 2's.
      for (int r = 0; r < 2; ++r) {
        Robot& robot = robots[r];
        const double v =
            options.min_speed +
            (options.max_speed - options.min_speed) * uniform(*rng);
        double omega = options.max_turn_rate * (2.0 * uniform(*rng) - 1.0);
        robot.interval.Reset();
        for (long long s = 0; s < steps_per_interval; ++s) {
          const Eigen::Vector2d to_center = center - robot.world.translation();
          if (to_center.norm() > options.steer_radius) {
            const double bearing = WrapAngle(
                std::atan2(to_center.y(), to_center.x()) - robot.world.theta);
            omega = options.steer_gain * bearing;
          }
          // True motion from the commanded wheel speeds; odometry from the
          // measured (noisy) ones.
          robot.world = robot.world.Compose(Pose2{v * dt, 0.0, omega * dt});
          const double left = v - 0.5 * options.wheel_base * omega;
          const double right = v + 0.5 * options.wheel_base * omega;
          const double measured_left = left + wheel_sigma * wheel_noise(*rng);
          const double measured_right = right + wheel_sigma * wheel_noise(*rng);
          const double measured_v = 0.5 * (measured_left + measured_right);
          const double measured_omega =
              (measured_right - measured_left) / options.wheel_base;
          const Pose2 step{measured_v * dt, 0.0, measured_omega * dt};
          robot.odometry = robot.odometry.Compose(step);
          robot.interval.AddStep(step, step_covariance);
          record(r, (i - 1) * steps_per_interval + s + 1);
        }
        increment_covariances[r]->push_back(robot.interval.covariance());
      }
    }
    out.measurement_times.push_back(
        static_cast<double>(i) * static_cast<double>(steps_per_interval) * dt);
    for (int r = 0; r < 2; ++r) {
      world_poses[r]->push_back(robots[r].world);
      true_poses[r]->push_back(frame_inverses[r].Compose(robots[r].world));
      odometry_poses[r]->push_back(robots[r].odometry);
    }
    const double distance =
        (robots[0].world.translation() - robots[1].world.translation()).norm();
    out.true_ranges.push_back(distance);
    RangeMeasurement m;
    m.u = robots[0].odometry.translation();
    m.v = robots[1].odometry.translation();
    m.range =
        std::max(distance + range_sigma * range_noise(*rng), options.min_range);
    m.sigma = options.range_sigma;
    problem.measurements.push_back(m);
  }
  *simulation = std::move(out);
  return Status::Ok();
}

}  // namespace sim
}  // namespace rangepose
