#include "pyfg_io.h"

#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <utility>

#include "rangepose/core/angle.h"
#include "rangepose/cost_functions/odometry_residual.h"
#include "rangepose/globalinit/odometry.h"

namespace rangepose {
namespace cli {
namespace {

// Files larger than this (1 GiB uncompressed) are refused.
constexpr size_t kMaxPyfgBytes = size_t{1} << 30;

struct NodeId {
  char robot = 0;  // 'A'..'Z'; 'L' is a landmark
  int index = 0;
};

bool ParseNodeId(const std::string& token, NodeId* id) {
  if (token.size() < 2 || token.size() > 10) return false;
  if (!std::isupper(static_cast<unsigned char>(token[0]))) return false;
  long value = 0;
  for (size_t i = 1; i < token.size(); ++i) {
    if (!std::isdigit(static_cast<unsigned char>(token[i]))) return false;
    value = 10 * value + (token[i] - '0');
  }
  if (value > 1000000000L) return false;
  id->robot = token[0];
  id->index = static_cast<int>(value);
  return true;
}

bool ParseNumber(const std::string& token, double* value) {
  if (token.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(token.c_str(), &end);
  if (end != token.c_str() + token.size() || errno == ERANGE) return false;
  if (!std::isfinite(v)) return false;
  *value = v;
  return true;
}

struct Vertex {
  NodeId id;
  double time = 0.0;
  Pose2 pose;
  int line = 0;
};

struct Edge {
  NodeId from, to;
  Pose2 increment;
  Eigen::Matrix3d covariance;
  int line = 0;
};

struct Range {
  NodeId a, b;
  double range = 0.0;
  double variance = 0.0;
  int line = 0;
};

long long Key(const NodeId& id) {
  return static_cast<long long>(id.robot) * 2000000000LL + id.index;
}

std::string Where(const std::string& name, int line) {
  return name + ":" + std::to_string(line) + ": ";
}

}  // namespace

std::vector<std::string> PyfgFile::Warnings() const {
  std::vector<std::string> out;
  for (const auto& [kind, count] : skipped) {
    out.push_back("skipped " + std::to_string(count) + " " + kind + " record" +
                  (count == 1 ? "" : "s"));
  }
  return out;
}

Status ParsePyfg(const std::string& text, const std::string& name,
                 const PyfgReadOptions& options, PyfgFile* file) {
  if (file == nullptr) return Status::InvalidArgument("file must not be null");
  PyfgFile out;
  std::map<long long, Vertex> vertices;
  std::vector<Edge> edges;
  std::vector<Range> ranges;
  std::istringstream in(text);
  std::string line_text;
  int line = 0;
  auto node = [&](const std::string& token, NodeId* id) -> Status {
    if (!ParseNodeId(token, id)) {
      return Status::InvalidArgument(
          Where(name, line) + "'" + token.substr(0, 40) +
          "' is not a node id (an upper-case robot letter and an index, "
          "e.g. A0)");
    }
    return Status::Ok();
  };
  while (std::getline(in, line_text)) {
    ++line;
    std::istringstream fields(line_text);
    std::vector<std::string> t;
    std::string token;
    while (fields >> token) t.push_back(token);
    if (t.empty() || t[0][0] == '#') continue;
    const std::string& type = t[0];
    auto expect = [&](size_t n) -> Status {
      if (t.size() != n + 1) {
        return Status::InvalidArgument(Where(name, line) + type + " needs " +
                                       std::to_string(n) +
                                       " fields after the record type, got " +
                                       std::to_string(t.size() - 1));
      }
      return Status::Ok();
    };
    std::vector<double> numbers;
    auto numbers_from = [&](size_t first, const char* what) -> Status {
      numbers.clear();
      for (size_t i = first; i < t.size(); ++i) {
        double v = 0.0;
        if (!ParseNumber(t[i], &v)) {
          return Status::InvalidArgument(
              Where(name, line) + type + " field " + std::to_string(i) + " ('" +
              t[i].substr(0, 40) + "') is not a finite number (" + what + ")");
        }
        numbers.push_back(v);
      }
      return Status::Ok();
    };
    Status s;
    if (type == "VERTEX_SE2") {
      if (!(s = expect(5)).ok()) return s;
      Vertex v;
      v.line = line;
      if (!(s = node(t[2], &v.id)).ok()) return s;
      if (v.id.robot == 'L') {
        return Status::InvalidArgument(
            Where(name, line) + "VERTEX_SE2 " + t[2] +
            ": 'L' is reserved for landmarks; name robots by other letters");
      }
      double time = 0.0;
      if (!ParseNumber(t[1], &time)) {
        return Status::InvalidArgument(Where(name, line) +
                                       "VERTEX_SE2 timestamp is not a number");
      }
      if (!(s = numbers_from(3, "x y theta")).ok()) return s;
      v.time = time;
      v.pose = Pose2{numbers[0], numbers[1], numbers[2]};
      if (!vertices.emplace(Key(v.id), v).second) {
        return Status::InvalidArgument(
            Where(name, line) + "node " + t[2] +
            " is defined twice (first at "
            "line " +
            std::to_string(vertices[Key(v.id)].line) + ")");
      }
    } else if (type == "EDGE_SE2") {
      if (!(s = expect(12)).ok()) return s;
      Edge e;
      e.line = line;
      if (!(s = node(t[2], &e.from)).ok()) return s;
      if (!(s = node(t[3], &e.to)).ok()) return s;
      if (!(s = numbers_from(4, "dx dy dtheta and the covariance")).ok()) {
        return s;
      }
      double time = 0.0;
      if (!ParseNumber(t[1], &time)) {
        return Status::InvalidArgument(Where(name, line) +
                                       "EDGE_SE2 timestamp is not a number");
      }
      e.increment = Pose2{numbers[0], numbers[1], numbers[2]};
      const double* c = &numbers[3];
      e.covariance << c[0], c[1], c[2], c[1], c[3], c[4], c[2], c[4], c[5];
      edges.push_back(e);
    } else if (type == "EDGE_RANGE") {
      if (!(s = expect(5)).ok()) return s;
      Range r;
      r.line = line;
      if (!(s = node(t[2], &r.a)).ok()) return s;
      if (!(s = node(t[3], &r.b)).ok()) return s;
      double time = 0.0;
      if (!ParseNumber(t[1], &time)) {
        return Status::InvalidArgument(Where(name, line) +
                                       "EDGE_RANGE timestamp is not a number");
      }
      if (!(s = numbers_from(4, "range variance")).ok()) return s;
      r.range = numbers[0];
      r.variance = numbers[1];
      if (r.a.robot == 'L' || r.b.robot == 'L') {
        if (options.skip_landmark_ranges) {
          ++out.skipped["EDGE_RANGE (to a landmark)"];
          continue;
        }
        return Status::InvalidArgument(
            Where(name, line) + "a range to landmark " +
            (r.a.robot == 'L' ? t[2] : t[3]) +
            ": ranges to landmarks are not supported (rangepose estimates "
            "robots' frames only); drop them with --skip_landmark_ranges");
      }
      if (r.a.robot == r.b.robot) {
        ++out.skipped["EDGE_RANGE (within one robot)"];
        continue;
      }
      if (!(r.range > 0.0)) {
        return Status::InvalidArgument(Where(name, line) +
                                       "EDGE_RANGE range must be > 0");
      }
      if (!(r.variance > 0.0)) {
        return Status::InvalidArgument(Where(name, line) +
                                       "EDGE_RANGE variance must be > 0");
      }
      ranges.push_back(r);
    } else {
      bool word = true;
      for (char ch : type) {
        if (!(std::isupper(static_cast<unsigned char>(ch)) ||
              std::isdigit(static_cast<unsigned char>(ch)) || ch == '_')) {
          word = false;
        }
      }
      if (!word || type.size() > 40) {
        return Status::InvalidArgument(
            Where(name, line) + "'" + type.substr(0, 40) +
            "' is not a record type (VERTEX_SE2, EDGE_SE2, EDGE_RANGE, ...)");
      }
      ++out.skipped[type];
    }
  }

  // Robots in letter order; nodes by time, then index.
  std::map<char, std::vector<const Vertex*>> robots;
  for (const auto& [key, v] : vertices) robots[v.id.robot].push_back(&v);
  std::map<char, int> robot_index;
  std::map<long long, int> node_position;
  for (auto& [letter, nodes] : robots) {
    std::stable_sort(nodes.begin(), nodes.end(),
                     [](const Vertex* x, const Vertex* y) {
                       if (x->time != y->time) return x->time < y->time;
                       return x->id.index < y->id.index;
                     });
    robot_index[letter] = static_cast<int>(out.problem.robots.size());
    TeamRobot robot;
    robot.id = std::string(1, letter);
    out.problem.robots.push_back(robot);
    out.times.emplace_back();
    out.node_indices.emplace_back();
    out.vertex_poses.emplace_back();
    for (size_t k = 0; k < nodes.size(); ++k) {
      node_position[Key(nodes[k]->id)] = static_cast<int>(k);
      out.times.back().push_back(nodes[k]->time);
      out.node_indices.back().push_back(nodes[k]->id.index);
      out.vertex_poses.back().push_back(nodes[k]->pose);
    }
  }
  auto id_name = [](const NodeId& id) {
    return std::string(1, id.robot) + std::to_string(id.index);
  };
  // Chains: one edge per consecutive pair.
  std::vector<std::vector<const Edge*>> links(out.problem.robots.size());
  for (size_t r = 0; r < links.size(); ++r) {
    const size_t n = out.times[r].size();
    links[r].assign(n > 0 ? n - 1 : 0, nullptr);
  }
  for (const Edge& e : edges) {
    for (const NodeId* id : {&e.from, &e.to}) {
      if (node_position.count(Key(*id)) == 0) {
        return Status::InvalidArgument(Where(name, e.line) + "node " +
                                       id_name(*id) +
                                       " has no VERTEX_SE2 record");
      }
    }
    const int from = node_position[Key(e.from)];
    const int to = node_position[Key(e.to)];
    if (e.from.robot != e.to.robot || to != from + 1) {
      ++out.skipped["EDGE_SE2 (not between consecutive nodes of a robot)"];
      continue;
    }
    const int r = robot_index[e.from.robot];
    if (links[r][from] != nullptr) {
      return Status::InvalidArgument(
          Where(name, e.line) + "a second EDGE_SE2 from " + id_name(e.from) +
          " to " + id_name(e.to) + " (the first is at line " +
          std::to_string(links[r][from]->line) + ")");
    }
    Eigen::Matrix3d sqrt_information;
    const Status spd = OdometrySqrtInformation(e.covariance, &sqrt_information);
    if (!spd.ok()) {
      return Status::InvalidArgument(Where(name, e.line) + "EDGE_SE2 " +
                                     id_name(e.from) + " " + id_name(e.to) +
                                     " covariance: " + spd.message());
    }
    links[r][from] = &e;
  }
  for (size_t r = 0; r < links.size(); ++r) {
    OdometryChain& chain = out.problem.robots[r].odometry;
    chain.poses.push_back(Pose2());
    for (size_t k = 0; k < links[r].size(); ++k) {
      const Edge* e = links[r][k];
      if (e == nullptr) {
        return Status::InvalidArgument(
            name + ": robot " + out.problem.robots[r].id +
            " has no EDGE_SE2 "
            "from node " +
            out.problem.robots[r].id + std::to_string(out.node_indices[r][k]) +
            " to " + out.problem.robots[r].id +
            std::to_string(out.node_indices[r][k + 1]) +
            " (the next by time); every robot's nodes must form one "
            "odometry chain");
      }
      Pose2 next = chain.poses.back().Compose(e->increment);
      next.theta = WrapAngle(next.theta);
      chain.poses.push_back(next);
      chain.increment_covariances.push_back(e->covariance);
    }
  }
  for (const Range& r : ranges) {
    for (const NodeId* id : {&r.a, &r.b}) {
      if (node_position.count(Key(*id)) == 0) {
        return Status::InvalidArgument(Where(name, r.line) + "node " +
                                       id_name(*id) +
                                       " has no VERTEX_SE2 record");
      }
    }
    TeamRange range;
    range.robot_a = robot_index[r.a.robot];
    range.node_a = node_position[Key(r.a)];
    range.robot_b = robot_index[r.b.robot];
    range.node_b = node_position[Key(r.b)];
    range.range = r.range;
    range.sigma = std::sqrt(r.variance);
    out.problem.ranges.push_back(range);
  }
  *file = std::move(out);
  return Status::Ok();
}

Status ReadPyfgFile(const std::string& path, const PyfgReadOptions& options,
                    PyfgFile* file) {
  gzFile gz = gzopen(path.c_str(), "rb");
  if (gz == nullptr) {
    return Status::InvalidArgument(path + ": cannot open the file");
  }
  std::string text;
  char buffer[1 << 16];
  while (true) {
    const int n = gzread(gz, buffer, sizeof(buffer));
    if (n < 0) {
      int code = 0;
      const std::string message = gzerror(gz, &code);
      gzclose(gz);
      return Status::InvalidArgument(path + ": cannot read the file (" +
                                     message + ")");
    }
    if (n == 0) break;
    text.append(buffer, static_cast<size_t>(n));
    if (text.size() > kMaxPyfgBytes) {
      gzclose(gz);
      return Status::InvalidArgument(path + ": larger than 1 GiB uncompressed");
    }
  }
  // A truncated gzip stream: gzread stops without an error on some zlib
  // versions; gzclose_r reports it.
  const int closed = gzclose(gz);
  if (closed != Z_OK && closed != Z_BUF_ERROR) {
    return Status::InvalidArgument(path + ": the gzip stream is damaged");
  }
  if (closed == Z_BUF_ERROR) {
    return Status::InvalidArgument(path + ": the gzip stream is truncated");
  }
  return ParsePyfg(text, path, options, file);
}

std::string FormatPyfg(const PyfgFile& file, Status* status) {
  *status = Status::Ok();
  const TeamProblem& p = file.problem;
  for (const TeamRobot& robot : p.robots) {
    if (robot.id.size() != 1 ||
        !std::isupper(static_cast<unsigned char>(robot.id[0])) ||
        robot.id == "L") {
      *status = Status::InvalidArgument(
          "robot id '" + robot.id +
          "': pyfg robot ids are single upper-case letters other than L");
      return "";
    }
  }
  std::string out;
  char line[512];
  auto time_of = [&](size_t r, size_t k) {
    return r < file.times.size() && k < file.times[r].size()
               ? file.times[r][k]
               : static_cast<double>(k);
  };
  auto index_of = [&](size_t r, size_t k) {
    return r < file.node_indices.size() && k < file.node_indices[r].size()
               ? file.node_indices[r][k]
               : static_cast<int>(k);
  };
  auto id = [&](size_t r, size_t k) {
    return p.robots[r].id + std::to_string(index_of(r, k));
  };
  for (size_t r = 0; r < p.robots.size(); ++r) {
    const std::vector<Pose2>& poses = p.robots[r].odometry.poses;
    for (size_t k = 0; k < poses.size(); ++k) {
      const Pose2 v =
          r < file.vertex_poses.size() && k < file.vertex_poses[r].size()
              ? file.vertex_poses[r][k]
              : poses[k];
      std::snprintf(line, sizeof(line), "VERTEX_SE2 %.9f %s %.9f %.9f %.9f\n",
                    time_of(r, k), id(r, k).c_str(), v.x, v.y, v.theta);
      out += line;
    }
  }
  for (size_t r = 0; r < p.robots.size(); ++r) {
    const OdometryChain& chain = p.robots[r].odometry;
    for (size_t k = 1; k < chain.poses.size(); ++k) {
      const Pose2 d = Between(chain.poses[k - 1], chain.poses[k]);
      const Eigen::Matrix3d& c = chain.increment_covariances[k - 1];
      std::snprintf(line, sizeof(line),
                    "EDGE_SE2 %.9f %s %s %.9f %.9f %.9f %.12g %.12g %.12g "
                    "%.12g %.12g %.12g\n",
                    time_of(r, k - 1), id(r, k - 1).c_str(), id(r, k).c_str(),
                    d.x, d.y, WrapAngle(d.theta), c(0, 0), c(0, 1), c(0, 2),
                    c(1, 1), c(1, 2), c(2, 2));
      out += line;
    }
  }
  for (const TeamRange& g : p.ranges) {
    std::snprintf(line, sizeof(line), "EDGE_RANGE %.9f %s %s %.9f %.12g\n",
                  time_of(g.robot_a, g.node_a), id(g.robot_a, g.node_a).c_str(),
                  id(g.robot_b, g.node_b).c_str(), g.range, g.sigma * g.sigma);
    out += line;
  }
  return out;
}

Status WritePyfgFile(const PyfgFile& file, const std::string& path) {
  Status status;
  const std::string text = FormatPyfg(file, &status);
  if (!status.ok()) return status;
  const bool gzip =
      path.size() >= 3 && path.compare(path.size() - 3, 3, ".gz") == 0;
  if (gzip) {
    gzFile gz = gzopen(path.c_str(), "wb9");
    if (gz == nullptr) return Status::InvalidArgument(path + ": cannot write");
    const int n = text.empty() ? 0
                               : gzwrite(gz, text.data(),
                                         static_cast<unsigned>(text.size()));
    if (gzclose(gz) != Z_OK || n != static_cast<int>(text.size())) {
      return Status::InvalidArgument(path + ": write failed");
    }
    return Status::Ok();
  }
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) return Status::InvalidArgument(path + ": write failed");
  return Status::Ok();
}

std::vector<Pose2> FramesFromVertices(const PyfgFile& file, int reference) {
  const size_t m = file.vertex_poses.size();
  std::vector<Pose2> frames(m);
  if (reference < 0 || static_cast<size_t>(reference) >= m ||
      file.vertex_poses[reference].empty()) {
    return frames;
  }
  const Pose2 ref_inverse = file.vertex_poses[reference][0].Inverse();
  for (size_t r = 0; r < m; ++r) {
    if (file.vertex_poses[r].empty()) continue;
    frames[r] = ref_inverse.Compose(file.vertex_poses[r][0]);
    frames[r].theta = WrapAngle(frames[r].theta);
  }
  return frames;
}

}  // namespace cli
}  // namespace rangepose
