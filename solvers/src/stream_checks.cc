#include "stream_checks.h"

#include <cmath>
#include <cstdio>
#include <map>

namespace rangepose {
namespace internal {
namespace {

std::string Num(double x) { return StreamNumber(x); }

std::string Index(const std::string& field, size_t i) {
  return field + "[" + std::to_string(i) + "]";
}

Status CheckOdometry(const std::string& name, const OdometryStream& o) {
  const size_t n = o.t.size();
  if (n == 0) {
    return Status::InvalidArgument(name +
                                   ".odometry.t is empty: give at least one "
                                   "odometry sample");
  }
  const std::pair<const char*, const std::vector<double>*> arrays[] = {
      {"x", &o.x}, {"y", &o.y}, {"theta", &o.theta}};
  for (const auto& [field, values] : arrays) {
    if (values->size() != n) {
      return Status::InvalidArgument(
          name + ".odometry." + field + " has " +
          std::to_string(values->size()) + " entries but odometry.t has " +
          std::to_string(n) + ": give one x, y, theta per time");
    }
  }
  const std::pair<const char*, const std::vector<double>*> all[] = {
      {"t", &o.t}, {"x", &o.x}, {"y", &o.y}, {"theta", &o.theta}};
  for (const auto& [field, values] : all) {
    for (size_t k = 0; k < n; ++k) {
      if (!std::isfinite((*values)[k])) {
        return Status::InvalidArgument(Index(name + ".odometry." + field, k) +
                                       " = " + Num((*values)[k]) +
                                       " is not finite");
      }
    }
  }
  for (size_t k = 1; k < n; ++k) {
    if (!(o.t[k] > o.t[k - 1])) {
      return Status::InvalidArgument(
          Index(name + ".odometry.t", k) + " = " + Num(o.t[k]) +
          (o.t[k] == o.t[k - 1] ? " repeats " : " is before ") + "t[" +
          std::to_string(k - 1) + "] = " + Num(o.t[k - 1]) +
          ": odometry times must be strictly increasing (sort the samples "
          "and drop duplicates)");
    }
  }
  return Status::Ok();
}

Status CheckNoise(const std::string& name, const OdometryNoiseModel& noise) {
  const std::pair<const char*, double> fields[] = {
      {"along_per_m", noise.along_per_m},
      {"cross_per_m", noise.cross_per_m},
      {"heading_per_rad", noise.heading_per_rad},
      {"heading_per_m", noise.heading_per_m}};
  for (const auto& [field, value] : fields) {
    if (!(std::isfinite(value) && value >= 0.0)) {
      return Status::InvalidArgument(name + ".odometry_noise." + field + " = " +
                                     Num(value) +
                                     " must be finite and >= 0 (a variance "
                                     "per metre or per radian)");
    }
  }
  return Status::Ok();
}

// The antenna named `antenna` of robot r: ok when empty (the origin) or
// known.
Status CheckAntenna(const StreamProblem& stream, int r,
                    const std::string& field, const std::string& antenna) {
  if (antenna.empty()) return Status::Ok();
  const StreamRobot& robot = stream.robots[r];
  if (robot.antennas.count(antenna) > 0) return Status::Ok();
  std::string known;
  for (const auto& [n, p] : robot.antennas) {
    known += (known.empty() ? "" : ", ") + n;
  }
  return Status::InvalidArgument(
      field + " = '" + antenna + "' is not an antenna of robot '" + robot.id +
      "' (" + (known.empty() ? "it has none" : "it has: " + known) +
      "); leave it empty for the robot's odometry origin");
}

}  // namespace

std::string StreamNumber(double x) {
  if (!std::isfinite(x)) {
    return std::isnan(x) ? "nan" : (x > 0 ? "inf" : "-inf");
  }
  char buffer[64];
  if (std::abs(x) >= 1e5 && std::abs(x) < 1e15) {
    std::snprintf(buffer, sizeof(buffer), "%.6f", x);
    std::string s = buffer;
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
    return s;
  }
  std::snprintf(buffer, sizeof(buffer), "%.9g", x);
  return buffer;
}

std::string StreamRobotName(const StreamProblem& stream, int r) {
  return "robots[" + std::to_string(r) + "] ('" + stream.robots[r].id + "')";
}

Status CheckStream(const StreamProblem& stream, const StreamOptions& options,
                   std::vector<int>* robot_a, std::vector<int>* robot_b) {
  if (!(std::isfinite(options.max_odometry_gap) &&
        options.max_odometry_gap > 0.0)) {
    return Status::InvalidArgument(
        "StreamOptions.max_odometry_gap = " + Num(options.max_odometry_gap) +
        " must be finite and > 0 (seconds)");
  }
  if (!(std::isfinite(options.increment_variance_floor) &&
        options.increment_variance_floor >= 0.0)) {
    return Status::InvalidArgument("StreamOptions.increment_variance_floor = " +
                                   Num(options.increment_variance_floor) +
                                   " must be finite and >= 0");
  }
  const int m = static_cast<int>(stream.robots.size());
  if (m < 2) {
    return Status::InvalidArgument("a stream needs at least 2 robots; got " +
                                   std::to_string(m));
  }
  std::map<std::string, int> index;
  for (int r = 0; r < m; ++r) {
    const StreamRobot& robot = stream.robots[r];
    if (robot.id.empty()) {
      return Status::InvalidArgument(Index("robots", r) +
                                     ".id is empty; give every robot a name");
    }
    if (!index.emplace(robot.id, r).second) {
      return Status::InvalidArgument(
          Index("robots", r) + ".id = '" + robot.id + "' is also robots[" +
          std::to_string(index[robot.id]) + "].id; ids must be unique");
    }
    const std::string name = StreamRobotName(stream, r);
    Status s = CheckOdometry(name, robot.odometry);
    if (!s.ok()) return s;
    s = CheckNoise(name, robot.noise);
    if (!s.ok()) return s;
    for (const auto& [antenna, position] : robot.antennas) {
      if (antenna.empty()) {
        return Status::InvalidArgument(
            name + ".antennas has an antenna with an empty name");
      }
      if (!position.allFinite()) {
        return Status::InvalidArgument(name + ".antennas." + antenna +
                                       " is not finite");
      }
    }
  }
  const size_t n = stream.ranges.size();
  if (n == 0) {
    return Status::InvalidArgument("the stream has no ranges");
  }
  robot_a->assign(n, -1);
  robot_b->assign(n, -1);
  for (size_t i = 0; i < n; ++i) {
    const StreamRange& range = stream.ranges[i];
    const std::string name = Index("ranges", i);
    const auto from = index.find(range.from);
    if (from == index.end()) {
      return Status::InvalidArgument(name + ".from = '" + range.from +
                                     "' is not a robot id");
    }
    const auto to = index.find(range.to);
    if (to == index.end()) {
      return Status::InvalidArgument(name + ".to = '" + range.to +
                                     "' is not a robot id");
    }
    if (from->second == to->second) {
      return Status::InvalidArgument(name + " is from robot '" + range.from +
                                     "' to itself; ranges are between two "
                                     "different robots");
    }
    Status s = CheckAntenna(stream, from->second, name + ".from_antenna",
                            range.from_antenna);
    if (!s.ok()) return s;
    s = CheckAntenna(stream, to->second, name + ".to_antenna",
                     range.to_antenna);
    if (!s.ok()) return s;
    if (!std::isfinite(range.t)) {
      return Status::InvalidArgument(name + ".t = " + Num(range.t) +
                                     " is not finite");
    }
    if (!(std::isfinite(range.range) && range.range > 0.0)) {
      return Status::InvalidArgument(name + ".range = " + Num(range.range) +
                                     " must be finite and > 0 (metres)");
    }
    if (!(std::isfinite(range.sigma) && range.sigma > 0.0)) {
      return Status::InvalidArgument(name + ".sigma = " + Num(range.sigma) +
                                     " must be finite and > 0 (metres)");
    }
    (*robot_a)[i] = from->second;
    (*robot_b)[i] = to->second;
  }
  return Status::Ok();
}

}  // namespace internal
}  // namespace rangepose
