#include "team_json_io.h"

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <utility>
#include <vector>

namespace rangepose {
namespace cli {
namespace {

using nlohmann::json;

const char* const kTopFields[] = {"robots", "ranges", "reference"};
const char* const kRobotFields[] = {"id", "poses", "increment_covariances"};
const char* const kRangeFields[] = {"from",    "from_node", "to",
                                    "to_node", "range",     "sigma"};

template <size_t N>
std::string List(const char* const (&fields)[N]) {
  std::string s;
  for (size_t i = 0; i < N; ++i) {
    if (i > 0) s += ", ";
    s += std::string("\"") + fields[i] + "\"";
  }
  return s;
}

template <size_t N>
Status CheckFields(const json& object, const std::string& path,
                   const char* const (&fields)[N]) {
  for (auto it = object.begin(); it != object.end(); ++it) {
    bool known = false;
    for (const char* f : fields) known = known || it.key() == f;
    if (!known) {
      return Status::InvalidArgument(
          (path.empty() ? std::string("top level") : path) +
          ": unknown field \"" + it.key() + "\" (allowed: " + List(fields) +
          ")");
    }
  }
  return Status::Ok();
}

std::string TypeName(const json& v) {
  if (v.is_null()) return "null";
  if (v.is_boolean()) return "a boolean";
  if (v.is_number()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_array()) return "an array";
  return "an object";
}

Status Number(const json& v, const std::string& path, double* out) {
  if (!v.is_number()) {
    return Status::InvalidArgument(path + ": expected a number, got " +
                                   TypeName(v));
  }
  *out = v.get<double>();
  if (!std::isfinite(*out)) {
    return Status::InvalidArgument(path + ": must be finite");
  }
  return Status::Ok();
}

Status Index(const json& v, const std::string& path, int size, int* out) {
  double x = 0.0;
  Status s = Number(v, path, &x);
  if (!s.ok()) return s;
  if (x != std::floor(x) || x < 0.0 || x >= size) {
    return Status::InvalidArgument(
        path + ": must be a node index, an integer in 0.." +
        std::to_string(size - 1) + " (the robot's poses); got " + v.dump());
  }
  *out = static_cast<int>(x);
  return Status::Ok();
}

// [x, y, theta]
Status PoseFrom(const json& v, const std::string& path, Pose2* pose) {
  if (!v.is_array() || v.size() != 3) {
    return Status::InvalidArgument(
        path + ": expected [x, y, theta] (3 numbers), got " +
        (v.is_array() ? "an array of " + std::to_string(v.size())
                      : TypeName(v)));
  }
  double p[3];
  for (int i = 0; i < 3; ++i) {
    Status s = Number(v[i], path + "[" + std::to_string(i) + "]", &p[i]);
    if (!s.ok()) return s;
  }
  *pose = Pose2{p[0], p[1], p[2]};
  return Status::Ok();
}

// 9 numbers (row-major) or 3 rows of 3.
Status MatrixFrom(const json& v, const std::string& path, Eigen::Matrix3d* m) {
  const char* what =
      ": expected a 3 x 3 matrix: 9 numbers (row by row) or 3 "
      "rows of 3 numbers";
  if (!v.is_array()) {
    return Status::InvalidArgument(path + what + ", got " + TypeName(v));
  }
  if (v.size() == 9) {
    for (int i = 0; i < 9; ++i) {
      Status s = Number(v[i], path + "[" + std::to_string(i) + "]",
                        &(*m)(i / 3, i % 3));
      if (!s.ok()) return s;
    }
    return Status::Ok();
  }
  if (v.size() != 3) {
    return Status::InvalidArgument(path + what + ", got an array of " +
                                   std::to_string(v.size()));
  }
  for (int i = 0; i < 3; ++i) {
    const std::string row = path + "[" + std::to_string(i) + "]";
    if (!v[i].is_array() || v[i].size() != 3) {
      return Status::InvalidArgument(row +
                                     ": expected a row of 3 numbers (a 3 x 3 "
                                     "matrix is 9 numbers or 3 rows of 3)");
    }
    for (int j = 0; j < 3; ++j) {
      Status s =
          Number(v[i][j], row + "[" + std::to_string(j) + "]", &(*m)(i, j));
      if (!s.ok()) return s;
    }
  }
  return Status::Ok();
}

Status RobotFrom(const json& v, const std::string& path, TeamRobot* robot) {
  if (!v.is_object()) {
    return Status::InvalidArgument(path + ": expected an object, got " +
                                   TypeName(v));
  }
  Status s = CheckFields(v, path, kRobotFields);
  if (!s.ok()) return s;
  if (!v.contains("id") || !v["id"].is_string() ||
      v["id"].get<std::string>().empty()) {
    return Status::InvalidArgument(path +
                                   ".id: expected a non-empty string (the "
                                   "robot's name)");
  }
  robot->id = v["id"].get<std::string>();
  if (!v.contains("poses") || !v["poses"].is_array() || v["poses"].empty()) {
    return Status::InvalidArgument(
        path + ".poses: expected a non-empty array of [x, y, theta]");
  }
  const json& poses = v["poses"];
  for (size_t k = 0; k < poses.size(); ++k) {
    Pose2 p;
    s = PoseFrom(poses[k], path + ".poses[" + std::to_string(k) + "]", &p);
    if (!s.ok()) return s;
    robot->odometry.poses.push_back(p);
  }
  const size_t increments = poses.size() - 1;
  if (!v.contains("increment_covariances")) {
    if (increments == 0) return Status::Ok();
    return Status::InvalidArgument(
        path +
        ".increment_covariances: missing; give one 3 x 3 covariance "
        "per increment (" +
        std::to_string(increments) + ")");
  }
  const json& covs = v["increment_covariances"];
  if (!covs.is_array() || covs.size() != increments) {
    return Status::InvalidArgument(
        path + ".increment_covariances: expected an array of " +
        std::to_string(increments) +
        " covariances (one per increment between consecutive poses), got " +
        (covs.is_array() ? std::to_string(covs.size()) : TypeName(covs)));
  }
  for (size_t k = 0; k < increments; ++k) {
    Eigen::Matrix3d m;
    s = MatrixFrom(covs[k],
                   path + ".increment_covariances[" + std::to_string(k) + "]",
                   &m);
    if (!s.ok()) return s;
    robot->odometry.increment_covariances.push_back(m);
  }
  return Status::Ok();
}

}  // namespace

bool IsTeamJson(const std::string& text) {
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object() || !j.contains("robots")) {
    return false;
  }
  const json& robots = j["robots"];
  if (!robots.is_array() || robots.empty()) return false;
  for (const json& r : robots) {
    if (!r.is_object() || !r.contains("poses")) return false;
  }
  return true;
}

Status ParseTeamJson(const std::string& text, TeamProblem* problem,
                     std::string* reference) {
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    return Status::InvalidArgument(
        "the team input is not valid JSON (check brackets, commas and "
        "quotes)");
  }
  if (!j.is_object()) {
    return Status::InvalidArgument("top level: expected an object, got " +
                                   TypeName(j));
  }
  Status s = CheckFields(j, "", kTopFields);
  if (!s.ok()) return s;
  TeamProblem out;
  if (!j.contains("robots") || !j["robots"].is_array()) {
    return Status::InvalidArgument(
        "robots: expected an array of robots ({\"id\", \"poses\", "
        "\"increment_covariances\"})");
  }
  std::map<std::string, int> ids;
  for (size_t r = 0; r < j["robots"].size(); ++r) {
    const std::string path = "robots[" + std::to_string(r) + "]";
    TeamRobot robot;
    s = RobotFrom(j["robots"][r], path, &robot);
    if (!s.ok()) return s;
    if (!ids.emplace(robot.id, static_cast<int>(r)).second) {
      return Status::InvalidArgument(path + ".id: \"" + robot.id +
                                     "\" is used twice; ids must be unique");
    }
    out.robots.push_back(std::move(robot));
  }
  if (out.robots.size() < 2) {
    return Status::InvalidArgument(
        "robots: a team needs at least 2 robots; got " +
        std::to_string(out.robots.size()));
  }
  if (j.contains("ranges")) {
    const json& ranges = j["ranges"];
    if (!ranges.is_array()) {
      return Status::InvalidArgument("ranges: expected an array, got " +
                                     TypeName(ranges));
    }
    for (size_t i = 0; i < ranges.size(); ++i) {
      const std::string path = "ranges[" + std::to_string(i) + "]";
      const json& v = ranges[i];
      if (!v.is_object()) {
        return Status::InvalidArgument(path + ": expected an object, got " +
                                       TypeName(v));
      }
      s = CheckFields(v, path, kRangeFields);
      if (!s.ok()) return s;
      for (const char* f : kRangeFields) {
        if (!v.contains(f)) {
          return Status::InvalidArgument(path + ": missing \"" + f +
                                         "\" (give " + List(kRangeFields) +
                                         ")");
        }
      }
      TeamRange range;
      int* robot_fields[2] = {&range.robot_a, &range.robot_b};
      int* node_fields[2] = {&range.node_a, &range.node_b};
      const char* robot_keys[2] = {"from", "to"};
      const char* node_keys[2] = {"from_node", "to_node"};
      for (int side = 0; side < 2; ++side) {
        const json& id = v[robot_keys[side]];
        const std::string id_path = path + "." + robot_keys[side];
        if (!id.is_string()) {
          return Status::InvalidArgument(id_path +
                                         ": expected a robot id (a string)");
        }
        auto it = ids.find(id.get<std::string>());
        if (it == ids.end()) {
          return Status::InvalidArgument(id_path + ": no robot has the id \"" +
                                         id.get<std::string>() + "\"");
        }
        *robot_fields[side] = it->second;
        s = Index(
            v[node_keys[side]], path + "." + node_keys[side],
            static_cast<int>(out.robots[it->second].odometry.poses.size()),
            node_fields[side]);
        if (!s.ok()) return s;
      }
      s = Number(v["range"], path + ".range", &range.range);
      if (!s.ok()) return s;
      s = Number(v["sigma"], path + ".sigma", &range.sigma);
      if (!s.ok()) return s;
      out.ranges.push_back(range);
    }
  }
  std::string ref;
  if (j.contains("reference")) {
    if (!j["reference"].is_string() ||
        ids.count(j["reference"].get<std::string>()) == 0) {
      return Status::InvalidArgument(
          "reference: expected the id of one of the robots, got " +
          j["reference"].dump());
    }
    ref = j["reference"].get<std::string>();
  }
  *problem = std::move(out);
  if (reference != nullptr) *reference = ref;
  return Status::Ok();
}

std::string TeamProblemJson(const TeamProblem& problem,
                            const std::string& reference) {
  json j;
  json robots = json::array();
  for (const TeamRobot& robot : problem.robots) {
    json poses = json::array();
    for (const Pose2& p : robot.odometry.poses) {
      poses.push_back(json::array({p.x, p.y, p.theta}));
    }
    json covs = json::array();
    for (const Eigen::Matrix3d& c : robot.odometry.increment_covariances) {
      json rows = json::array();
      for (int i = 0; i < 3; ++i) {
        rows.push_back(json::array({c(i, 0), c(i, 1), c(i, 2)}));
      }
      covs.push_back(rows);
    }
    robots.push_back(json{
        {"id", robot.id}, {"poses", poses}, {"increment_covariances", covs}});
  }
  j["robots"] = robots;
  json ranges = json::array();
  const int m = static_cast<int>(problem.robots.size());
  auto id = [&](int r) {
    return r >= 0 && r < m ? problem.robots[r].id : std::to_string(r);
  };
  for (const TeamRange& r : problem.ranges) {
    ranges.push_back(json{{"from", id(r.robot_a)},
                          {"from_node", r.node_a},
                          {"to", id(r.robot_b)},
                          {"to_node", r.node_b},
                          {"range", r.range},
                          {"sigma", r.sigma}});
  }
  j["ranges"] = ranges;
  if (!reference.empty()) j["reference"] = reference;
  return j.dump(1, ' ', false, json::error_handler_t::replace) + "\n";
}

}  // namespace cli
}  // namespace rangepose
