#include "rangepose/testing/stream_simulation.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "rangepose/core/angle.h"

namespace rangepose {
namespace sim {

OdometryNoiseModel DefaultSimulatedOdometryNoise() {
  OdometryNoiseModel noise;
  noise.along_per_m *= 0.1;
  noise.cross_per_m *= 0.1;
  noise.heading_per_rad *= 0.1;
  noise.heading_per_m *= 0.1;
  return noise;
}

bool StreamSimulationOptions::IsValid(std::string* error) const {
  std::string message;
  auto positive = [](double x) { return std::isfinite(x) && x > 0.0; };
  auto nonnegative = [](double x) { return std::isfinite(x) && x >= 0.0; };
  if (num_robots < 2 || num_robots > 26) {
    message = "num_robots must be in 2..26";
  } else if (!positive(duration)) {
    message = "duration must be > 0";
  } else if (!positive(odometry_rate) || !nonnegative(odometry_clock_offset)) {
    message = "odometry_rate must be > 0 and odometry_clock_offset >= 0";
  } else if (!positive(range_rate) || !positive(first_range_time)) {
    message = "range_rate and first_range_time must be > 0";
  } else if ((num_robots - 1) * odometry_clock_offset >= first_range_time ||
             2.0 * first_range_time >= duration) {
    message =
        "first_range_time must be after every robot's first odometry sample "
        "and before duration / 2";
  } else if (!(range_probability > 0.0 && range_probability <= 1.0)) {
    message = "range_probability must be in (0, 1]";
  } else if (!positive(range_sigma) || !positive(min_range)) {
    message = "range_sigma and min_range must be > 0";
  } else if (!nonnegative(odometry_noise.along_per_m) ||
             !nonnegative(odometry_noise.cross_per_m) ||
             !nonnegative(odometry_noise.heading_per_rad) ||
             !nonnegative(odometry_noise.heading_per_m)) {
    message = "odometry_noise must be finite and >= 0";
  } else if (static_cast<int>(antennas.size()) > num_robots) {
    message = "antennas has more entries than robots";
  } else if (!std::isfinite(range_bias) || !nonnegative(range_bias_sigma)) {
    message = "range_bias must be finite and range_bias_sigma >= 0";
  } else if (!positive(area_width) || !positive(area_height) ||
             !nonnegative(start_margin) ||
             2.0 * start_margin >= std::min(area_width, area_height)) {
    message = "the area must be positive and larger than twice start_margin";
  } else if (!nonnegative(min_speed) || !(max_speed >= min_speed) ||
             !std::isfinite(max_speed) || !nonnegative(max_turn_rate) ||
             !positive(steer_radius) || !nonnegative(steer_gain) ||
             !positive(command_interval)) {
    message = "motion options out of range";
  }
  for (const auto& robot : antennas) {
    for (const auto& [name, p] : robot) {
      if (name.empty() || !p.allFinite()) message = "antennas: bad antenna";
    }
  }
  if (message.empty()) return true;
  if (error != nullptr) *error = "StreamSimulationOptions." + message;
  return false;
}

Pose2 StreamSimulation::TrueFrame(int reference, int r) const {
  return world_frames[reference].Inverse().Compose(world_frames[r]);
}

double StreamSimulation::TrueBias(int a, int b) const {
  if (a > b) std::swap(a, b);
  for (const TruePairBias& p : biases) {
    if (p.robot_a == a && p.robot_b == b) return p.value;
  }
  return 0.0;
}

Status SimulateStream(const StreamSimulationOptions& o, std::mt19937_64* rng,
                      StreamSimulation* simulation) {
  if (rng == nullptr || simulation == nullptr) {
    return Status::InvalidArgument("rng and simulation must not be null");
  }
  std::string error;
  if (!o.IsValid(&error)) return Status::InvalidArgument(error);
  const int m = o.num_robots;
  const double dt = 1.0 / o.odometry_rate;
  const long long samples =
      static_cast<long long>(std::floor(o.duration / dt + 1e-9)) + 1;
  const long long command_steps =
      std::max(1LL, std::llround(o.command_interval / dt));
  const Eigen::Vector2d center(0.5 * o.area_width, 0.5 * o.area_height);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);

  StreamSimulation out;
  out.problem.robots.resize(m);
  out.problem.estimate_range_bias = o.estimate_range_bias;
  out.world_poses.assign(m, {});
  // Motion and odometry, robot by robot.
  for (int r = 0; r < m; ++r) {
    StreamRobot& robot = out.problem.robots[r];
    robot.id = std::string(1, static_cast<char>('A' + r));
    robot.noise = o.odometry_noise;
    if (r < static_cast<int>(o.antennas.size())) robot.antennas = o.antennas[r];
    Pose2 world;
    const double g = o.start_margin;
    world.x = g + (o.area_width - 2.0 * g) * uniform(*rng);
    world.y = g + (o.area_height - 2.0 * g) * uniform(*rng);
    world.theta = M_PI * (2.0 * uniform(*rng) - 1.0);
    Pose2 odometry;
    double v = 0.0, omega = 0.0;
    for (long long k = 0; k < samples; ++k) {
      robot.odometry.t.push_back(r * o.odometry_clock_offset + k * dt);
      robot.odometry.x.push_back(odometry.x);
      robot.odometry.y.push_back(odometry.y);
      robot.odometry.theta.push_back(odometry.theta);
      out.world_poses[r].push_back(world);
      if (k % command_steps == 0) {
        v = o.min_speed + (o.max_speed - o.min_speed) * uniform(*rng);
        omega = o.max_turn_rate * (2.0 * uniform(*rng) - 1.0);
      }
      const Eigen::Vector2d to_center = center - world.translation();
      double turn = omega;
      if (to_center.norm() > o.steer_radius) {
        turn =
            o.steer_gain *
            WrapAngle(std::atan2(to_center.y(), to_center.x()) - world.theta);
      }
      // The true step: a constant-twist arc over dt.
      Pose2 arc{v * dt, 0.0, 0.0};
      if (turn != 0.0) {
        const double a = turn * dt;
        const double radius = v / turn;
        arc = Pose2{radius * std::sin(a), radius * (1.0 - std::cos(a)), a};
      }
      world = world.Compose(arc);
      // Its measurement: + N(0, IncrementCovariance(arc)), drawn in the
      // chord's frame where that covariance is diagonal.
      const double z1 = normal(*rng), z2 = normal(*rng), z3 = normal(*rng);
      Pose2 measured = arc;
      if (o.add_odometry_noise) {
        const double ds = std::hypot(arc.x, arc.y);
        const Eigen::Matrix2d c = RotationMatrix(std::atan2(arc.y, arc.x));
        const Eigen::Vector2d e =
            c *
            Eigen::Vector2d(std::sqrt(o.odometry_noise.along_per_m * ds) * z1,
                            std::sqrt(o.odometry_noise.cross_per_m * ds) * z2);
        measured.x += e.x();
        measured.y += e.y();
        measured.theta +=
            std::sqrt(o.odometry_noise.heading_per_rad * std::abs(arc.theta) +
                      o.odometry_noise.heading_per_m * ds) *
            z3;
      }
      odometry = odometry.Compose(measured);
      odometry.theta = WrapAngle(odometry.theta);
    }
  }
  // The true world pose of robot r at time t (inside its span).
  auto world_at = [&](int r, double t) {
    const std::vector<double>& times = out.problem.robots[r].odometry.t;
    const double u = (t - times.front()) / dt;
    long long k =
        std::min<long long>(static_cast<long long>(std::floor(u)), samples - 2);
    k = std::max(0LL, k);
    return InterpolatePose(times[k], out.world_poses[r][k], times[k + 1],
                           out.world_poses[r][k + 1], t);
  };
  // Pair biases.
  for (int a = 0; a < m; ++a) {
    for (int b = a + 1; b < m; ++b) {
      out.biases.push_back(
          {a, b, o.range_bias + o.range_bias_sigma * normal(*rng)});
    }
  }
  // Ranges.
  std::vector<std::vector<std::string>> names(m);
  for (int r = 0; r < m; ++r) {
    for (const auto& [name, p] : out.problem.robots[r].antennas) {
      names[r].push_back(name);
    }
  }
  std::vector<int> count(m, 0);
  out.world_frames.assign(m, Pose2());
  std::vector<bool> framed(m, false);
  const double last = o.duration - o.first_range_time;
  for (long long k = 0;; ++k) {
    const double t = o.first_range_time + k / o.range_rate;
    if (t > last) break;
    int pair = 0;
    for (int a = 0; a < m; ++a) {
      for (int b = a + 1; b < m; ++b, ++pair) {
        const double draw = uniform(*rng);
        const double noise = normal(*rng);
        if (draw >= o.range_probability) continue;
        StreamRange range;
        range.t = t;
        range.from = out.problem.robots[a].id;
        range.to = out.problem.robots[b].id;
        Eigen::Vector2d lever_a = Eigen::Vector2d::Zero();
        Eigen::Vector2d lever_b = Eigen::Vector2d::Zero();
        if (!names[a].empty()) {
          range.from_antenna = names[a][count[a] % names[a].size()];
          lever_a = out.problem.robots[a].antennas.at(range.from_antenna);
        }
        if (!names[b].empty()) {
          range.to_antenna = names[b][count[b] % names[b].size()];
          lever_b = out.problem.robots[b].antennas.at(range.to_antenna);
        }
        ++count[a];
        ++count[b];
        const Pose2 wa = world_at(a, t), wb = world_at(b, t);
        for (const int r : {a, b}) {
          if (!framed[r]) {
            out.world_frames[r] = r == a ? wa : wb;
            framed[r] = true;
          }
        }
        const double d = (wa.Transform(lever_a) - wb.Transform(lever_b)).norm();
        range.range =
            std::max(d + out.biases[pair].value +
                         (o.add_range_noise ? o.range_sigma * noise : 0.0),
                     o.min_range);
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
