#include "rangepose/testing/team_simulation.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "rangepose/core/angle.h"

namespace rangepose {
namespace sim {

bool TeamSimulationOptions::IsValid(std::string* error) const {
  std::string message;
  std::string model_error;
  if (num_robots < 2 || num_robots > 26) {
    message = "num_robots must be in 2..26";
  } else if (num_nodes < 1) {
    message = "num_nodes must be >= 1";
  } else if (!(range_probability > 0.0 && range_probability <= 1.0)) {
    message = "range_probability must be in (0, 1]";
  } else if (!model.IsValid(&model_error)) {
    message = "model: " + model_error;
  }
  if (message.empty()) return true;
  if (error != nullptr) *error = "TeamSimulationOptions." + message;
  return false;
}

Pose2 TeamSimulation::TrueFrame(int reference, int r) const {
  return world_frames[reference].Inverse().Compose(world_frames[r]);
}

Status SimulateTeam(const TeamSimulationOptions& options, std::mt19937_64* rng,
                    TeamSimulation* simulation) {
  if (rng == nullptr || simulation == nullptr) {
    return Status::InvalidArgument("rng and simulation must not be null");
  }
  std::string error;
  if (!options.IsValid(&error)) return Status::InvalidArgument(error);
  const TwoRobotSimulationOptions& o = options.model;
  const int m = options.num_robots;
  const int n = options.num_nodes;
  const long long steps =
      std::llround(o.measurement_interval / o.odometry_period);
  const double dt = o.odometry_period;
  const Eigen::Matrix3d step_covariance = WheelOdometryStepCovariance(o);
  const Eigen::Vector2d center(0.5 * o.area_width, 0.5 * o.area_height);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> wheel_noise(0.0, 1.0);
  std::normal_distribution<double> range_noise(0.0, 1.0);
  const double wheel_sigma =
      o.add_odometry_noise ? o.wheel_velocity_sigma : 0.0;
  const double range_sigma = o.add_range_noise ? o.range_sigma : 0.0;

  TeamSimulation out;
  std::vector<Pose2> world(m), odometry(m);
  for (int r = 0; r < m; ++r) {
    const double g = o.start_margin;
    world[r].x = g + (o.area_width - 2.0 * g) * uniform(*rng);
    world[r].y = g + (o.area_height - 2.0 * g) * uniform(*rng);
    world[r].theta = M_PI * (2.0 * uniform(*rng) - 1.0);
  }
  out.world_frames = world;
  out.world_poses.assign(m, {});
  out.true_poses.assign(m, {});
  out.problem.robots.resize(m);
  for (int r = 0; r < m; ++r) {
    out.problem.robots[r].id = std::string(1, static_cast<char>('A' + r));
  }
  for (int i = 0; i < n; ++i) {
    if (i > 0) {
      for (int r = 0; r < m; ++r) {
        const double v =
            o.min_speed + (o.max_speed - o.min_speed) * uniform(*rng);
        double omega = o.max_turn_rate * (2.0 * uniform(*rng) - 1.0);
        IncrementCovariance interval;
        interval.Reset();
        for (long long s = 0; s < steps; ++s) {
          const Eigen::Vector2d to_center = center - world[r].translation();
          if (to_center.norm() > o.steer_radius) {
            const double bearing = WrapAngle(
                std::atan2(to_center.y(), to_center.x()) - world[r].theta);
            omega = o.steer_gain * bearing;
          }
          world[r] = world[r].Compose(Pose2{v * dt, 0.0, omega * dt});
          const double left = v - 0.5 * o.wheel_base * omega;
          const double right = v + 0.5 * o.wheel_base * omega;
          const double ml = left + wheel_sigma * wheel_noise(*rng);
          const double mr = right + wheel_sigma * wheel_noise(*rng);
          const Pose2 step{0.5 * (ml + mr) * dt, 0.0,
                           (mr - ml) / o.wheel_base * dt};
          odometry[r] = odometry[r].Compose(step);
          interval.AddStep(step, step_covariance);
        }
        out.problem.robots[r].odometry.increment_covariances.push_back(
            interval.covariance());
      }
    }
    for (int r = 0; r < m; ++r) {
      out.world_poses[r].push_back(world[r]);
      out.true_poses[r].push_back(
          out.world_frames[r].Inverse().Compose(world[r]));
      out.problem.robots[r].odometry.poses.push_back(odometry[r]);
    }
    for (int a = 0; a < m; ++a) {
      for (int b = a + 1; b < m; ++b) {
        const double draw = uniform(*rng);
        const double noise = range_noise(*rng);
        if (draw >= options.range_probability) continue;
        const double d =
            (world[a].translation() - world[b].translation()).norm();
        TeamRange range;
        range.robot_a = a;
        range.node_a = i;
        range.robot_b = b;
        range.node_b = i;
        range.range = std::max(d + range_sigma * noise, o.min_range);
        range.sigma = o.range_sigma;
        out.problem.ranges.push_back(range);
      }
    }
  }
  *simulation = std::move(out);
  return Status::Ok();
}

}  // namespace sim
}  // namespace rangepose
