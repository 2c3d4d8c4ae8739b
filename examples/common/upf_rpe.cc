#include "upf_rpe.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <utility>

#include "stream_window.h"

namespace rangepose {
namespace upf_rpe {
namespace {

// Splits on ',' keeping empty fields (also a trailing one); drops a '\r'.
std::vector<std::string> SplitCsv(std::string line) {
  if (!line.empty() && line.back() == '\r') line.pop_back();
  std::vector<std::string> fields;
  size_t pos = 0;
  for (;;) {
    const size_t comma = line.find(',', pos);
    if (comma == std::string::npos) {
      fields.push_back(line.substr(pos));
      break;
    }
    fields.push_back(line.substr(pos, comma - pos));
    pos = comma + 1;
  }
  return fields;
}

std::string Trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return std::string();
  const size_t e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

bool IsBlank(const std::string& line) {
  return line.find_first_not_of(" \t\r") == std::string::npos;
}

// "path:line:column (name): "
std::string Where(const std::string& path, int line, int column,
                  const std::string& name) {
  return path + ":" + std::to_string(line) + ":" + std::to_string(column) +
         " (" + name + "): ";
}

Status ParseCell(const std::string& cell, const std::string& where,
                 double* value) {
  const std::string field = Trim(cell);
  if (field.empty()) return Status::InvalidArgument(where + "empty cell");
  char* stop = nullptr;
  errno = 0;
  const double v = std::strtod(field.c_str(), &stop);
  if (stop == field.c_str() || *stop != '\0') {
    return Status::InvalidArgument(where + "\"" + field + "\" is not a number");
  }
  if (errno == ERANGE || !std::isfinite(v)) {
    return Status::InvalidArgument(where + "\"" + field +
                                   "\" is not a finite number");
  }
  *value = v;
  return Status::Ok();
}

// The columns read, in the order of Column below.
enum Column {
  kTime,
  kRange,
  kVioX,
  kVioY,
  kVioYaw,
  kVioValid,
  kViconX,
  kViconY,
  kViconYaw,
};
constexpr int kNumRobotColumns = 7;  // kVioX .. kViconYaw
const char* const kRobotSuffixes[kNumRobotColumns] = {
    "_vio_x",   "_vio_y",   "_vio_yaw",  "_vio_valid",
    "_vicon_x", "_vicon_y", "_vicon_yaw"};

}  // namespace

const char* RobotName(int robot) {
  if (robot == 0) return "tb2";
  if (robot == 1) return "tb3";
  return "";
}

int RobotIndex(const std::string& name) {
  if (name == "tb2") return 0;
  if (name == "tb3") return 1;
  return -1;
}

Status ReadCsv(const std::string& path, Recording* recording) {
  recording->path = path;
  recording->rows.clear();
  std::ifstream in(path);
  if (!in) return Status::InvalidArgument(path + ": cannot open");
  std::string line;
  int line_number = 0;
  // Header: the first non-blank line.
  std::vector<std::string> header;
  while (std::getline(in, line)) {
    ++line_number;
    if (IsBlank(line)) continue;
    header = SplitCsv(line);
    break;
  }
  if (header.empty()) {
    return Status::InvalidArgument(path + ": empty file (no header row)");
  }
  std::map<std::string, int> by_name;
  for (size_t i = 0; i < header.size(); ++i) {
    const std::string name = Trim(header[i]);
    if (by_name.count(name) != 0) {
      return Status::InvalidArgument(
          Where(path, line_number, static_cast<int>(i) + 1, name) +
          "duplicate column name");
    }
    by_name[name] = static_cast<int>(i);
  }
  // Wanted columns: t_s, uwb_range_m, then 7 per robot.
  std::vector<std::string> names = {"t_s", "uwb_range_m"};
  for (int r = 0; r < kNumRobots; ++r) {
    for (const char* suffix : kRobotSuffixes) {
      names.push_back(std::string(RobotName(r)) + suffix);
    }
  }
  std::vector<int> index;
  for (const std::string& name : names) {
    const auto it = by_name.find(name);
    if (it == by_name.end()) {
      return Status::InvalidArgument(path + ":" + std::to_string(line_number) +
                                     ": header has no column \"" + name + "\"");
    }
    index.push_back(it->second);
  }
  const int header_line = line_number;
  std::vector<double> values(names.size());
  while (std::getline(in, line)) {
    ++line_number;
    if (IsBlank(line)) continue;
    const std::vector<std::string> fields = SplitCsv(line);
    if (fields.size() != header.size()) {
      return Status::InvalidArgument(
          path + ":" + std::to_string(line_number) + ": expected " +
          std::to_string(header.size()) + " fields (as in the header), found " +
          std::to_string(fields.size()));
    }
    for (size_t k = 0; k < names.size(); ++k) {
      const Status s = ParseCell(
          fields[index[k]], Where(path, line_number, index[k] + 1, names[k]),
          &values[k]);
      if (!s.ok()) return s;
    }
    Row row;
    row.line = line_number;
    row.time = values[0];
    row.range = values[1];
    if (!recording->rows.empty() && row.time <= recording->rows.back().time) {
      return Status::InvalidArgument(
          Where(path, line_number, index[0] + 1, names[0]) + "time " +
          Trim(fields[index[0]]) + " is not after the previous row's");
    }
    for (int r = 0; r < kNumRobots; ++r) {
      const double* v = &values[2 + r * kNumRobotColumns];
      RobotSample& sample = row.robots[r];
      sample.vio =
          Pose2{v[kVioX - kVioX], v[kVioY - kVioX], v[kVioYaw - kVioX]};
      const double flag = v[kVioValid - kVioX];
      if (flag != 0.0 && flag != 1.0) {
        const size_t k = 2 + r * kNumRobotColumns + (kVioValid - kVioX);
        return Status::InvalidArgument(
            Where(path, line_number, index[k] + 1, names[k]) +
            "validity flag must be 0 or 1, found " + Trim(fields[index[k]]));
      }
      sample.vio_valid = flag == 1.0;
      sample.vicon =
          Pose2{v[kViconX - kVioX], v[kViconY - kVioX], v[kViconYaw - kVioX]};
    }
    recording->rows.push_back(row);
  }
  if (recording->rows.empty()) {
    return Status::InvalidArgument(path + ":" + std::to_string(header_line) +
                                   ": no data rows after the header");
  }
  return Status::Ok();
}

Eigen::Matrix3d IncrementCovariance(const Pose2& increment,
                                    const VioNoiseModel& model) {
  const double d = increment.translation().norm();
  const double a = std::abs(WrapAngle(increment.theta));
  // Along/cross-track axes of the chord, in the earlier pose's frame.
  const double phi = d > 1e-9 ? std::atan2(increment.y, increment.x) : 0.0;
  const Eigen::Matrix2d r = RotationMatrix(phi);
  Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
  c.topLeftCorner<2, 2>() = r *
                            Eigen::Vector2d(model.along_variance_per_m * d,
                                            model.cross_variance_per_m * d)
                                .asDiagonal() *
                            r.transpose();
  c(2, 2) =
      model.heading_variance_per_rad * a + model.heading_variance_per_m * d;
  c.diagonal().array() += model.floor_variance;
  return c;
}

Status BuildWindow(const Recording& recording, const WindowOptions& options,
                   Window* window) {
  *window = Window();
  const int a = RobotIndex(options.robot_a);
  const int b = RobotIndex(options.robot_b);
  if (a < 0 || b < 0 || a == b) {
    return Status::InvalidArgument("robots must be tb2 and tb3 (got \"" +
                                   options.robot_a + "\", \"" +
                                   options.robot_b + "\")");
  }
  if (options.stride < 1) {
    return Status::InvalidArgument("stride must be at least 1");
  }
  if (!(options.duration >= 0.0) || !(options.range_sigma > 0.0)) {
    return Status::InvalidArgument("duration must be >= 0 and range_sigma > 0");
  }
  if (recording.rows.empty()) {
    return Status::InvalidArgument(recording.path + ": no rows");
  }
  const std::vector<Row>& rows = recording.rows;
  const double first = rows.front().time;
  // Half a 10 Hz period of slack against the rounding of the time stamps.
  const double slack = 0.05;
  size_t begin = 0;
  while (begin < rows.size() &&
         rows[begin].time - first < options.start - slack) {
    ++begin;
  }
  for (size_t i = begin; i < rows.size(); i += options.stride) {
    if (rows[i].time - first > options.start + options.duration + slack) {
      break;
    }
    window->rows.push_back(static_cast<int>(i));
  }
  if (window->rows.empty()) {
    return Status::InvalidArgument(
        recording.path + ": no rows between " + std::to_string(options.start) +
        " and " + std::to_string(options.start + options.duration) +
        " s after the first row (the file lasts " +
        std::to_string(rows.back().time - first) + " s)");
  }
  // Every 10 Hz row of the window must have valid VIO for both robots (a
  // (re)initialisation in between breaks the increments).
  for (int i = window->rows.front(); i <= window->rows.back(); ++i) {
    for (int r : {a, b}) {
      if (!rows[i].robots[r].vio_valid) {
        return Status::InvalidArgument(
            "invalid VIO: " + std::string(RobotName(r)) + " at " +
            recording.path + ":" + std::to_string(rows[i].line) + " (" +
            std::to_string(rows[i].time - first) + " s)");
      }
    }
  }
  const Row& r0 = rows[window->rows.front()];
  window->t0 = r0.time;
  window->vicon_a_t0 = r0.robots[a].vicon;
  window->vicon_b_t0 = r0.robots[b].vicon;
  window->truth = window->vicon_a_t0.Inverse().Compose(window->vicon_b_t0);
  window->truth.theta = WrapAngle(window->truth.theta);
  const Pose2 vicon_a0 = window->vicon_a_t0.Inverse();
  const Pose2 vicon_b0 = window->vicon_b_t0.Inverse();
  for (int i : window->rows) {
    const Row& row = rows[i];
    window->times.push_back(row.time);
    window->raw_ranges.push_back(row.range);
    window->true_ranges.push_back(
        (row.robots[a].vicon.translation() - row.robots[b].vicon.translation())
            .norm());
    window->robot_a_true_poses.push_back(vicon_a0.Compose(row.robots[a].vicon));
    window->robot_b_true_poses.push_back(vicon_b0.Compose(row.robots[b].vicon));
  }
  // Odometry through the stream API (rangepose/solvers/stream.h): every
  // 10 Hz VIO pose of the window, the ranges at the measurement rows; the
  // library propagates the increment covariances through all the 10 Hz
  // samples between two measurements and puts both odometry frames at the
  // VIO body frames of the first measurement.
  StreamProblem stream;
  stream.robots.resize(2);
  for (int side = 0; side < 2; ++side) {
    const int r = side == 0 ? a : b;
    StreamRobot& robot = stream.robots[side];
    robot.id = RobotName(r);
    for (int i = window->rows.front(); i <= window->rows.back(); ++i) {
      robot.odometry.t.push_back(rows[i].time);
      robot.odometry.x.push_back(rows[i].robots[r].vio.x);
      robot.odometry.y.push_back(rows[i].robots[r].vio.y);
      robot.odometry.theta.push_back(rows[i].robots[r].vio.theta);
    }
    robot.noise.along_per_m = options.vio.along_variance_per_m;
    robot.noise.cross_per_m = options.vio.cross_variance_per_m;
    robot.noise.heading_per_rad = options.vio.heading_variance_per_rad;
    robot.noise.heading_per_m = options.vio.heading_variance_per_m;
  }
  for (int i : window->rows) {
    StreamRange range;
    range.t = rows[i].time;
    range.from = stream.robots[0].id;
    range.to = stream.robots[1].id;
    range.range = rows[i].range - options.range_bias;
    range.sigma = options.range_sigma;
    stream.ranges.push_back(range);
  }
  StreamOptions stream_options;
  stream_options.increment_variance_floor = options.vio.floor_variance;
  examples::StreamWindow built;
  const Status s = examples::BuildStreamWindow(stream, stream_options, &built);
  if (!s.ok()) return s;
  if (built.problem.measurements.size() != window->rows.size()) {
    return Status::Internal("upf_rpe window: a range was dropped");
  }
  window->problem = std::move(built.problem);
  return Status::Ok();
}

}  // namespace upf_rpe
}  // namespace rangepose
