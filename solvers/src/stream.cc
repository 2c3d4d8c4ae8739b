#include "rangepose/solvers/stream.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

#include "rangepose/core/angle.h"
#include "rangepose/globalinit/odometry.h"
#include "stream_checks.h"
#include "stream_internal.h"

namespace rangepose {
namespace {

// V(theta) of SE(2): Exp(rho, theta) has translation V rho.
Eigen::Matrix2d LeftJacobian(double theta) {
  double a, b;  // sin(theta) / theta, (1 - cos(theta)) / theta
  if (std::abs(theta) < 1e-6) {
    a = 1.0 - theta * theta / 6.0;
    b = 0.5 * theta;
  } else {
    a = std::sin(theta) / theta;
    b = (1.0 - std::cos(theta)) / theta;
  }
  Eigen::Matrix2d v;
  v << a, -b, b, a;
  return v;
}

Pose2 Exp(const Eigen::Vector3d& xi) {
  const Eigen::Vector2d t = LeftJacobian(xi(2)) * xi.head<2>();
  return Pose2{t.x(), t.y(), WrapAngle(xi(2))};
}

Eigen::Vector3d Log(const Pose2& p) {
  const double theta = WrapAngle(p.theta);
  Eigen::Vector3d xi;
  xi.head<2>() = LeftJacobian(theta).inverse() * p.translation();
  xi(2) = theta;
  return xi;
}

std::string Num(double x) { return internal::StreamNumber(x); }

// Where time t falls in an odometry stream whose span contains it: the
// sample interval [t[i], t[i + 1]] (i + 1 == i when t is the last sample)
// and the fraction s in it.
struct Place {
  size_t i = 0;
  double s = 0.0;
};

Place Locate(const std::vector<double>& t, double time) {
  const size_t n = t.size();
  size_t i = std::upper_bound(t.begin(), t.end(), time) - t.begin();
  i = i == 0 ? 0 : i - 1;  // t[i] <= time
  if (i + 1 >= n) return Place{n - 1, 0.0};
  return Place{i, (time - t[i]) / (t[i + 1] - t[i])};
}

Pose2 Sample(const OdometryStream& o, size_t i) {
  return Pose2{o.x[i], o.y[i], o.theta[i]};
}

Pose2 PoseAt(const OdometryStream& o, const Place& p) {
  if (p.s == 0.0) return Sample(o, p.i);
  return InterpolatePose(0.0, Sample(o, p.i), 1.0, Sample(o, p.i + 1), p.s);
}

// The first-order covariance of the increment from the pose at `from` to the
// pose at `to` (from <= to), propagated through every odometry sample
// between them: e_k = F_k e_{k-1} + G_k n_k (globalinit/odometry.h) over the
// pieces, each piece's n_k with IncrementCovariance of its own motion.
Eigen::Matrix3d PropagatedCovariance(const OdometryStream& o,
                                     const OdometryNoiseModel& noise,
                                     const Place& from, const Place& to) {
  const Pose2 start = PoseAt(o, from);
  Pose2 previous;  // relative to start
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  auto add = [&](const Pose2& world) {
    const Pose2 current = Between(start, world);
    const Pose2 step = Between(previous, current);
    const Eigen::Matrix3d f = OdometryErrorTransition(previous, current);
    const Eigen::Matrix3d g = OdometryNoiseInput(previous);
    covariance = f * covariance * f.transpose() +
                 g * IncrementCovariance(step, noise) * g.transpose();
    previous = current;
  };
  for (size_t k = from.i + 1; k <= to.i; ++k) add(Sample(o, k));
  if (to.s > 0.0 && !(to.i == from.i && to.s == from.s)) add(PoseAt(o, to));
  return covariance;
}

}  // namespace

namespace internal {

Pose2 StreamPoseAt(const OdometryStream& o, double t) {
  return PoseAt(o, Locate(o.t, t));
}

Eigen::Matrix3d StreamIncrementCovariance(const OdometryStream& o,
                                          const OdometryNoiseModel& noise,
                                          double t0, double t1) {
  return PropagatedCovariance(o, noise, Locate(o.t, t0), Locate(o.t, t1));
}

}  // namespace internal

Pose2 InterpolatePose(double t0, const Pose2& a, double t1, const Pose2& b,
                      double t) {
  if (!(t1 != t0)) return a;
  const double s = (t - t0) / (t1 - t0);
  const Pose2 step = Exp(s * Log(Between(a, b)));
  return a.Compose(step);
}

Eigen::Matrix3d IncrementCovariance(const Pose2& increment,
                                    const OdometryNoiseModel& noise) {
  const double ds = std::hypot(increment.x, increment.y);
  const double dtheta = std::abs(WrapAngle(increment.theta));
  Eigen::Matrix3d q = Eigen::Matrix3d::Zero();
  if (ds > 0.0) {
    const double phi = std::atan2(increment.y, increment.x);
    const Eigen::Matrix2d c = RotationMatrix(phi);
    const Eigen::Vector2d d(noise.along_per_m * ds, noise.cross_per_m * ds);
    q.topLeftCorner<2, 2>() = c * d.asDiagonal() * c.transpose();
  }
  q(2, 2) = noise.heading_per_rad * dtheta + noise.heading_per_m * ds;
  return q;
}

Status BuildTeamProblem(const StreamProblem& stream,
                        const StreamOptions& options, StreamTeamProblem* out) {
  if (out == nullptr) return Status::InvalidArgument("out must not be null");
  *out = StreamTeamProblem();
  std::vector<int> robot_a, robot_b;
  Status s = internal::CheckStream(stream, options, &robot_a, &robot_b);
  if (!s.ok()) return s;
  const int m = static_cast<int>(stream.robots.size());
  const size_t n = stream.ranges.size();

  // Keep the ranges inside both robots' spans; check the gaps around them.
  std::vector<bool> kept(n, false);
  for (size_t i = 0; i < n; ++i) {
    const StreamRange& range = stream.ranges[i];
    std::string reason;
    for (const int r : {robot_a[i], robot_b[i]}) {
      const std::vector<double>& t = stream.robots[r].odometry.t;
      if (range.t < t.front() || range.t > t.back()) {
        reason = "t = " + Num(range.t) + " is outside the odometry span [" +
                 Num(t.front()) + ", " + Num(t.back()) + "] of robot '" +
                 stream.robots[r].id + "'";
        break;
      }
    }
    if (!reason.empty()) {
      out->dropped_ranges.push_back({static_cast<int>(i), reason});
      continue;
    }
    for (const int r : {robot_a[i], robot_b[i]}) {
      const std::vector<double>& t = stream.robots[r].odometry.t;
      const Place p = Locate(t, range.t);
      if (p.s == 0.0) continue;  // at a sample
      const double gap = t[p.i + 1] - t[p.i];
      if (gap > options.max_odometry_gap) {
        return Status::InvalidArgument(
            "ranges[" + std::to_string(i) + "] at t = " + Num(range.t) +
            " falls in a " + Num(gap) + " s gap of " +
            internal::StreamRobotName(stream, r) + "'s odometry (t[" +
            std::to_string(p.i) + "] = " + Num(t[p.i]) + " to t[" +
            std::to_string(p.i + 1) + "] = " + Num(t[p.i + 1]) +
            "), longer than max_odometry_gap = " +
            Num(options.max_odometry_gap) +
            " s: its pose there cannot be interpolated; drop the range or "
            "raise max_odometry_gap");
      }
    }
    kept[i] = true;
  }
  if (out->dropped_ranges.size() == n) {
    return Status::InvalidArgument(
        "every one of the " + std::to_string(n) +
        " ranges was dropped: none lies inside both of its robots' odometry "
        "time spans (see dropped_ranges); check that the odometry and range "
        "times use the same clock");
  }

  // Nodes: the distinct times of each robot's kept ranges.
  out->node_times.assign(m, {});
  for (size_t i = 0; i < n; ++i) {
    if (!kept[i]) continue;
    out->node_times[robot_a[i]].push_back(stream.ranges[i].t);
    out->node_times[robot_b[i]].push_back(stream.ranges[i].t);
  }
  out->team.robots.resize(m);
  out->team.estimate_range_bias = stream.estimate_range_bias;
  for (int r = 0; r < m; ++r) {
    const StreamRobot& robot = stream.robots[r];
    std::vector<double>& times = out->node_times[r];
    std::sort(times.begin(), times.end());
    times.erase(std::unique(times.begin(), times.end()), times.end());
    if (times.empty()) {
      out->robots_without_ranges.push_back(r);
      times.push_back(robot.odometry.t.front());
    }
    TeamRobot& team_robot = out->team.robots[r];
    team_robot.id = robot.id;
    std::vector<Place> places;
    places.reserve(times.size());
    for (const double t : times) places.push_back(Locate(robot.odometry.t, t));
    const Pose2 origin = PoseAt(robot.odometry, places[0]);
    const Eigen::Matrix3d floor =
        options.increment_variance_floor * Eigen::Matrix3d::Identity();
    for (size_t k = 0; k < places.size(); ++k) {
      Pose2 pose = Between(origin, PoseAt(robot.odometry, places[k]));
      if (k == 0) pose = Pose2();  // exactly the identity
      team_robot.odometry.poses.push_back(pose);
      if (k > 0) {
        team_robot.odometry.increment_covariances.push_back(
            PropagatedCovariance(robot.odometry, robot.noise, places[k - 1],
                                 places[k]) +
            floor);
      }
    }
  }

  for (size_t i = 0; i < n; ++i) {
    if (!kept[i]) continue;
    const StreamRange& range = stream.ranges[i];
    TeamRange team_range;
    auto node = [&](int r) {
      const std::vector<double>& times = out->node_times[r];
      return static_cast<int>(
          std::lower_bound(times.begin(), times.end(), range.t) -
          times.begin());
    };
    auto antenna = [&](int r, const std::string& name) -> Eigen::Vector2d {
      if (name.empty()) return Eigen::Vector2d::Zero();
      return stream.robots[r].antennas.at(name);
    };
    team_range.robot_a = robot_a[i];
    team_range.node_a = node(robot_a[i]);
    team_range.robot_b = robot_b[i];
    team_range.node_b = node(robot_b[i]);
    team_range.range = range.range;
    team_range.sigma = range.sigma;
    team_range.antenna_a = antenna(robot_a[i], range.from_antenna);
    team_range.antenna_b = antenna(robot_b[i], range.to_antenna);
    out->team.ranges.push_back(team_range);
    out->stream_range_index.push_back(static_cast<int>(i));
  }
  return Status::Ok();
}

StreamResult EstimateStream(const StreamProblem& stream,
                            const StreamOptions& options) {
  StreamResult result;
  StreamTeamProblem problem;
  result.status = BuildTeamProblem(stream, options, &problem);
  result.dropped_ranges = problem.dropped_ranges;
  if (!result.status.ok()) return result;
  result.node_times = problem.node_times;
  result.team = EstimateTeam(problem.team, options.team);
  result.status = result.team.status;
  if (result.status.code() == StatusCode::kInvalidArgument) {
    // Name the stream's range, not the built problem's.
    std::string message = result.status.message();
    int team_index = -1;
    if (std::sscanf(message.c_str(), "ranges[%d]", &team_index) == 1 &&
        team_index >= 0 &&
        team_index < static_cast<int>(problem.stream_range_index.size())) {
      message = "ranges[" +
                std::to_string(problem.stream_range_index[team_index]) +
                message.substr(message.find(']'));
    }
    result.status = Status::InvalidArgument(message);
    result.team.status = result.status;
  }
  if (result.team.robots.empty()) return result;
  for (const int r : problem.robots_without_ranges) {
    TeamRobotResult& robot = result.team.robots[r];
    if (r == result.team.reference) continue;
    robot.status = Status::Unobservable(
        "robot '" + robot.id +
        "' has no range inside its and the other robot's odometry time "
        "spans (none given, or all dropped: see dropped_ranges)");
    robot.minima.clear();
    robot.has_covariance = false;
  }
  if (!problem.robots_without_ranges.empty() &&
      (result.status.ok() || result.status.code() == StatusCode::kAmbiguous)) {
    result.status = Status::Unobservable(
        std::to_string(problem.robots_without_ranges.size()) +
        " robot(s) have no range");
  }
  return result;
}

}  // namespace rangepose
