#include "mrclam.h"

#include <sys/stat.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <utility>

#include "rangepose/globalinit/odometry.h"
#include "stream_window.h"

namespace rangepose {
namespace mrclam {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Where(const std::string& path, int line) {
  return path + ":" + std::to_string(line) + ": ";
}

bool FileExists(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

// Reads every line of a plain or gzip file (zlib reads both).
Status ReadLines(const std::string& path, std::vector<std::string>* lines) {
  lines->clear();
  if (!FileExists(path)) {
    return Status::InvalidArgument(path + ": cannot open (no such file)");
  }
  gzFile file = gzopen(path.c_str(), "rb");
  if (file == nullptr) {
    return Status::InvalidArgument(path + ": cannot open");
  }
  std::string current;
  char buffer[4096];
  for (;;) {
    const int n = gzread(file, buffer, sizeof(buffer));
    if (n < 0) {
      int code = 0;
      const std::string message = gzerror(file, &code);
      gzclose(file);
      return Status::InvalidArgument(
          Where(path, static_cast<int>(lines->size()) + 1) +
          "read error (corrupt or truncated gzip?): " + message);
    }
    if (n == 0) break;
    for (int i = 0; i < n; ++i) {
      if (buffer[i] == '\n') {
        lines->push_back(current);
        current.clear();
      } else {
        current.push_back(buffer[i]);
      }
    }
  }
  // A truncated gzip stream ends without error from gzread on some zlib
  // versions; gzclose_r reports it.
  const int close_code = gzclose(file);
  if (close_code != Z_OK && close_code != Z_BUF_ERROR) {
    return Status::InvalidArgument(path +
                                   ": read error (corrupt or truncated gzip)");
  }
  if (close_code == Z_BUF_ERROR) {
    return Status::InvalidArgument(
        Where(path, static_cast<int>(lines->size()) + 1) +
        "truncated gzip stream");
  }
  if (!current.empty()) lines->push_back(current);
  return Status::Ok();
}

bool IsBlank(const std::string& line) {
  return line.find_first_not_of(" \t\r") == std::string::npos;
}

bool IsComment(const std::string& line) {
  const size_t first = line.find_first_not_of(" \t\r");
  return first != std::string::npos && line[first] == '#';
}

// Splits on any of `separators`; parses every field as a finite double.
Status ParseNumbers(const std::string& line, const char* separators,
                    const std::string& where, std::vector<double>* values) {
  values->clear();
  size_t pos = 0;
  const std::string seps = separators;
  for (;;) {
    pos = line.find_first_not_of(seps, pos);
    if (pos == std::string::npos) break;
    const size_t end = line.find_first_of(seps, pos);
    const std::string field = line.substr(pos, end - pos);
    char* stop = nullptr;
    errno = 0;
    const double value = std::strtod(field.c_str(), &stop);
    if (stop == field.c_str() || *stop != '\0') {
      return Status::InvalidArgument(where + "\"" + field +
                                     "\" is not a number");
    }
    if (errno == ERANGE || !std::isfinite(value)) {
      return Status::InvalidArgument(where + "\"" + field +
                                     "\" is not a finite number");
    }
    values->push_back(value);
    if (end == std::string::npos) break;
    pos = end;
  }
  return Status::Ok();
}

std::string Join(const std::string& dir, const std::string& name) {
  if (dir.empty()) return name;
  return dir.back() == '/' ? dir + name : dir + "/" + name;
}

Status CheckTimeOrder(const std::string& path, int line, double previous,
                      double current) {
  if (current < previous) {
    return Status::InvalidArgument(Where(path, line) + "time " +
                                   std::to_string(current) +
                                   " is before the previous line's");
  }
  return Status::Ok();
}

}  // namespace

Status ReadNumericTable(const std::string& path, int num_columns,
                        std::vector<std::vector<double>>* rows,
                        std::vector<int>* line_numbers) {
  rows->clear();
  if (line_numbers != nullptr) line_numbers->clear();
  std::vector<std::string> lines;
  Status s = ReadLines(path, &lines);
  if (!s.ok()) return s;
  std::vector<double> values;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string& line = lines[i];
    if (IsBlank(line) || IsComment(line)) continue;
    const int line_number = static_cast<int>(i) + 1;
    s = ParseNumbers(line, " \t\r", Where(path, line_number), &values);
    if (!s.ok()) return s;
    if (static_cast<int>(values.size()) != num_columns) {
      return Status::InvalidArgument(
          Where(path, line_number) + "expected " + std::to_string(num_columns) +
          " numbers, found " + std::to_string(values.size()) +
          (static_cast<int>(values.size()) < num_columns ? " (truncated line?)"
                                                         : ""));
    }
    rows->push_back(values);
    if (line_numbers != nullptr) line_numbers->push_back(line_number);
  }
  if (rows->empty()) {
    return Status::InvalidArgument(path + ": no data lines");
  }
  return Status::Ok();
}

Status ReadOdometry(const std::string& path,
                    std::vector<OdometrySample>* samples) {
  samples->clear();
  std::vector<std::vector<double>> rows;
  std::vector<int> lines;
  Status s = ReadNumericTable(path, 3, &rows, &lines);
  if (!s.ok()) return s;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (i > 0) {
      s = CheckTimeOrder(path, lines[i], rows[i - 1][0], rows[i][0]);
      if (!s.ok()) return s;
    }
    samples->push_back(OdometrySample{rows[i][0], rows[i][1], rows[i][2]});
  }
  return Status::Ok();
}

Status ReadMeasurements(const std::string& path,
                        std::vector<Observation>* observations) {
  observations->clear();
  std::vector<std::vector<double>> rows;
  std::vector<int> lines;
  Status s = ReadNumericTable(path, 4, &rows, &lines);
  if (!s.ok()) return s;
  for (size_t i = 0; i < rows.size(); ++i) {
    const double barcode = rows[i][1];
    if (barcode != std::floor(barcode)) {
      return Status::InvalidArgument(Where(path, lines[i]) +
                                     "barcode is not an integer");
    }
    observations->push_back(Observation{rows[i][0], static_cast<int>(barcode),
                                        rows[i][2], rows[i][3]});
  }
  return Status::Ok();
}

Status ReadGroundTruth(const std::string& path,
                       std::vector<GroundTruthSample>* samples) {
  samples->clear();
  std::vector<std::vector<double>> rows;
  std::vector<int> lines;
  Status s = ReadNumericTable(path, 4, &rows, &lines);
  if (!s.ok()) return s;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (i > 0) {
      s = CheckTimeOrder(path, lines[i], rows[i - 1][0], rows[i][0]);
      if (!s.ok()) return s;
    }
    GroundTruthSample g;
    g.time = rows[i][0];
    g.pose = Pose2{rows[i][1], rows[i][2], rows[i][3]};
    samples->push_back(g);
  }
  return Status::Ok();
}

Status ReadBarcodes(const std::string& path, std::map<int, int>* to_subject) {
  to_subject->clear();
  std::vector<std::vector<double>> rows;
  std::vector<int> lines;
  Status s = ReadNumericTable(path, 2, &rows, &lines);
  if (!s.ok()) return s;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (rows[i][0] != std::floor(rows[i][0]) ||
        rows[i][1] != std::floor(rows[i][1])) {
      return Status::InvalidArgument(Where(path, lines[i]) +
                                     "subject and barcode must be integers");
    }
    (*to_subject)[static_cast<int>(rows[i][1])] = static_cast<int>(rows[i][0]);
  }
  return Status::Ok();
}

Status FindDataFile(const std::string& dir, const std::string& name,
                    std::string* path) {
  const std::string plain = Join(dir, name);
  if (FileExists(plain)) {
    *path = plain;
    return Status::Ok();
  }
  if (FileExists(plain + ".gz")) {
    *path = plain + ".gz";
    return Status::Ok();
  }
  return Status::InvalidArgument(plain + ": cannot open (neither it nor " +
                                 name + ".gz exists)");
}

Status LoadDataset(const std::string& dir, const std::vector<int>& robot_ids,
                   Dataset* dataset) {
  *dataset = Dataset();
  dataset->dir = dir;
  std::string path;
  Status s = FindDataFile(dir, "Barcodes.dat", &path);
  if (s.ok()) s = ReadBarcodes(path, &dataset->barcode_to_subject);
  if (!s.ok()) return s;
  for (int id : robot_ids) {
    if (dataset->robots.count(id)) continue;
    RobotData& robot = dataset->robots[id];
    const std::string prefix = "Robot" + std::to_string(id) + "_";
    s = FindDataFile(dir, prefix + "Odometry.dat", &path);
    if (s.ok()) s = ReadOdometry(path, &robot.odometry);
    if (s.ok()) s = FindDataFile(dir, prefix + "Measurement.dat", &path);
    if (s.ok()) s = ReadMeasurements(path, &robot.observations);
    if (s.ok()) s = FindDataFile(dir, prefix + "Groundtruth.dat", &path);
    if (s.ok()) s = ReadGroundTruth(path, &robot.ground_truth);
    if (!s.ok()) return s;
  }
  return Status::Ok();
}

Status GroundTruthAt(const std::vector<GroundTruthSample>& samples, double t,
                     double max_gap, Pose2* pose) {
  if (samples.empty() || t < samples.front().time || t > samples.back().time) {
    return Status::InvalidArgument("no ground truth at time " +
                                   std::to_string(t));
  }
  auto it = std::upper_bound(
      samples.begin(), samples.end(), t,
      [](double value, const GroundTruthSample& g) { return value < g.time; });
  if (it == samples.end()) {
    *pose = samples.back().pose;
    return Status::Ok();
  }
  const GroundTruthSample& b = *it;
  const GroundTruthSample& a = *(it - 1);
  if (b.time - a.time > max_gap) {
    return Status::InvalidArgument("ground truth has a " +
                                   std::to_string(b.time - a.time) +
                                   " s gap at time " + std::to_string(t));
  }
  const double f = b.time > a.time ? (t - a.time) / (b.time - a.time) : 0.0;
  pose->x = a.pose.x + f * (b.pose.x - a.pose.x);
  pose->y = a.pose.y + f * (b.pose.y - a.pose.y);
  pose->theta =
      WrapAngle(a.pose.theta + f * WrapAngle(b.pose.theta - a.pose.theta));
  return Status::Ok();
}

Status IntegrateOdometry(const std::vector<OdometrySample>& odometry, double t0,
                         const std::vector<double>& times,
                         const OdometryNoiseModel& model,
                         std::vector<Pose2>* poses,
                         std::vector<Eigen::Matrix3d>* increment_covariances) {
  poses->clear();
  increment_covariances->clear();
  if (odometry.empty()) return Status::InvalidArgument("no odometry samples");
  for (size_t k = 0; k < times.size(); ++k) {
    if (!(times[k] >= t0) || (k > 0 && times[k] < times[k - 1])) {
      return Status::InvalidArgument(
          "IntegrateOdometry: times must be sorted and >= t0");
    }
  }
  if (!(model.along_variance_per_m >= 0 && model.cross_variance_per_m >= 0 &&
        model.heading_variance_per_rad >= 0 &&
        model.heading_variance_per_m >= 0 && model.floor_variance > 0 &&
        std::isfinite(model.lag))) {
    return Status::InvalidArgument(
        "odometry noise model: variances must be >= 0 (floor > 0), lag "
        "finite");
  }
  // Sample i holds on [odometry[i].time + lag, odometry[i + 1].time + lag).
  auto sample_start = [&](size_t i) { return odometry[i].time + model.lag; };
  // Index of the sample holding at time t (or -1 before the first).
  auto index_at = [&](double t) -> long {
    long lo = -1, hi = static_cast<long>(odometry.size());
    while (hi - lo > 1) {
      const long mid = (lo + hi) / 2;
      if (sample_start(static_cast<size_t>(mid)) <= t) {
        lo = mid;
      } else {
        hi = mid;
      }
    }
    return lo;
  };

  Pose2 anchor;  // pose at the previous measurement time
  Pose2 local;   // pose since the anchor, in the anchor's frame
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // of `local`
  double t = t0;
  long i = index_at(t0);
  for (size_t k = 0; k < times.size(); ++k) {
    const double target = times[k];
    while (t < target) {
      const double next =
          i + 1 < static_cast<long>(odometry.size())
              ? std::min(target, sample_start(static_cast<size_t>(i + 1)))
              : target;
      const double dt = next - t;
      if (dt > 0.0 && i >= 0 && i + 1 < static_cast<long>(odometry.size())) {
        const double v = odometry[static_cast<size_t>(i)].v;
        const double w = odometry[static_cast<size_t>(i)].w;
        const double ds = std::abs(v * dt);
        const double dtheta = w * dt;
        // Step in the current body frame (arc, midpoint heading).
        // The exact chord of the arc, at the midpoint heading.
        const double chord = std::abs(dtheta) > 1e-9
                                 ? 2.0 * v / w * std::sin(0.5 * dtheta)
                                 : v * dt;
        const double sx = chord * std::cos(0.5 * dtheta);
        const double sy = chord * std::sin(0.5 * dtheta);
        const double c = std::cos(local.theta), s = std::sin(local.theta);
        Eigen::Matrix3d f = Eigen::Matrix3d::Identity();
        f(0, 2) = -s * sx - c * sy;
        f(1, 2) = c * sx - s * sy;
        Eigen::Matrix3d g = Eigen::Matrix3d::Identity();
        g.topLeftCorner<2, 2>() = RotationMatrix(local.theta);
        const Eigen::Vector3d q(
            model.along_variance_per_m * ds, model.cross_variance_per_m * ds,
            model.heading_variance_per_rad * std::abs(dtheta) +
                model.heading_variance_per_m * ds);
        covariance =
            f * covariance * f.transpose() + g * q.asDiagonal() * g.transpose();
        local = local.Compose(Pose2{sx, sy, dtheta});
      }
      t = next;
      if (i + 1 < static_cast<long>(odometry.size()) &&
          t >= sample_start(static_cast<size_t>(i + 1))) {
        ++i;
      }
    }
    if (k == 0) {
      // The odometry frame is the body frame at the first time.
      anchor = Pose2();
    } else {
      anchor = anchor.Compose(local);
      Eigen::Matrix3d c = 0.5 * (covariance + covariance.transpose());
      c.diagonal().array() += model.floor_variance;
      increment_covariances->push_back(c);
    }
    anchor.theta = WrapAngle(anchor.theta);
    poses->push_back(anchor);
    local = Pose2();
    covariance.setZero();
  }
  return Status::Ok();
}

Status VelocityPoses(const std::vector<OdometrySample>& odometry, double lag,
                     double from, double to, OdometryStream* poses) {
  *poses = OdometryStream();
  if (odometry.empty()) return Status::InvalidArgument("no odometry samples");
  if (!std::isfinite(lag) || !(from <= to)) {
    return Status::InvalidArgument("VelocityPoses: lag finite, from <= to");
  }
  auto push = [poses](double t, const Pose2& p) {
    if (!poses->t.empty() && !(t > poses->t.back())) {
      // A later sample at the same time: same pose (zero duration).
      return;
    }
    poses->t.push_back(t);
    poses->x.push_back(p.x);
    poses->y.push_back(p.y);
    poses->theta.push_back(p.theta);
  };
  // Sample i holds on [time_i + lag, time_{i+1} + lag); zero speed before
  // the first and after the last.
  const size_t n = odometry.size();
  size_t first = 0;
  while (first + 1 < n && odometry[first + 1].time + lag <= from) ++first;
  Pose2 pose;
  double t = std::min(from, odometry[first].time + lag);
  push(t, pose);
  for (size_t i = first; i < n; ++i) {
    const double start = odometry[i].time + lag;
    if (start > t) {  // before the first sample: standing still
      t = start;
      push(t, pose);
    }
    if (t >= to && t > from) break;
    if (i + 1 == n) break;  // the last sample: standing still from here
    const double end = odometry[i + 1].time + lag;
    if (end <= t) continue;
    const double dt = end - t;
    const double v = odometry[i].v, w = odometry[i].w;
    const double a = w * dt;
    const Pose2 arc =
        std::abs(a) > 1e-12
            ? Pose2{v / w * std::sin(a), v / w * (1.0 - std::cos(a)), a}
            : Pose2{v * dt, 0.0, a};
    pose = pose.Compose(arc);
    pose.theta = WrapAngle(pose.theta);
    t = end;
    push(t, pose);
  }
  if (poses->t.back() < to) push(to, pose);
  return Status::Ok();
}

Status BuildWindow(const Dataset& dataset, const WindowOptions& options,
                   Window* window) {
  *window = Window();
  if (options.robot_a == options.robot_b) {
    return Status::InvalidArgument("the two robots must differ");
  }
  if (!(options.duration > 0) || !std::isfinite(options.start) ||
      !(options.range_sigma > 0) || !std::isfinite(options.range_bias)) {
    return Status::InvalidArgument(
        "window: need duration > 0, finite start, range_sigma > 0");
  }
  const auto a_it = dataset.robots.find(options.robot_a);
  const auto b_it = dataset.robots.find(options.robot_b);
  if (a_it == dataset.robots.end() || b_it == dataset.robots.end()) {
    return Status::InvalidArgument("robot not loaded");
  }
  const RobotData& a = a_it->second;
  const RobotData& b = b_it->second;

  struct Entry {
    double time;
    int observer;
    double range;
  };
  std::vector<Entry> entries;
  const double end = options.start + options.duration;
  for (int side = 0; side < 2; ++side) {
    const RobotData& observer = side == 0 ? a : b;
    const int observer_id = side == 0 ? options.robot_a : options.robot_b;
    const int target_id = side == 0 ? options.robot_b : options.robot_a;
    for (const Observation& o : observer.observations) {
      if (o.time < options.start || o.time > end) continue;
      const auto subject = dataset.barcode_to_subject.find(o.barcode);
      if (subject == dataset.barcode_to_subject.end() ||
          subject->second != target_id) {
        continue;
      }
      const double range = o.range - options.range_bias;
      if (range < options.min_range || range > options.max_range) continue;
      entries.push_back(Entry{o.time, observer_id, o.range});
    }
  }
  std::stable_sort(
      entries.begin(), entries.end(),
      [](const Entry& x, const Entry& y) { return x.time < y.time; });
  if (entries.empty()) {
    return Status::InvalidArgument("no range measurements between robots " +
                                   std::to_string(options.robot_a) + " and " +
                                   std::to_string(options.robot_b) +
                                   " in the window");
  }
  for (const Entry& e : entries) {
    window->times.push_back(e.time);
    window->observers.push_back(e.observer);
    window->raw_ranges.push_back(e.range);
  }
  window->t0 = window->times.front();

  // Truth: both odometry frames are the body frames at t0.
  Status s =
      GroundTruthAt(a.ground_truth, window->t0, options.max_ground_truth_gap,
                    &window->ground_truth_a_t0);
  if (s.ok()) {
    s = GroundTruthAt(b.ground_truth, window->t0, options.max_ground_truth_gap,
                      &window->ground_truth_b_t0);
  }
  if (!s.ok()) {
    return Status::InvalidArgument("truth at the first measurement: " +
                                   s.message());
  }
  window->truth = Between(window->ground_truth_a_t0, window->ground_truth_b_t0);
  window->truth.theta = WrapAngle(window->truth.theta);
  const Pose2 nan_pose{kNaN, kNaN, kNaN};
  for (double t : window->times) {
    Pose2 pa, pb;
    const bool ok_a =
        GroundTruthAt(a.ground_truth, t, options.max_ground_truth_gap, &pa)
            .ok();
    const bool ok_b =
        GroundTruthAt(b.ground_truth, t, options.max_ground_truth_gap, &pb)
            .ok();
    window->true_ranges.push_back(
        ok_a && ok_b ? (pa.translation() - pb.translation()).norm() : kNaN);
    window->robot_a_true_poses.push_back(
        ok_a ? Between(window->ground_truth_a_t0, pa) : nan_pose);
    window->robot_b_true_poses.push_back(
        ok_b ? Between(window->ground_truth_b_t0, pb) : nan_pose);
  }

  // Odometry through the stream API (rangepose/solvers/stream.h): the
  // (v, w) samples as poses, the ranges from observer to target; the
  // library interpolates the poses at the range times, propagates the
  // increment covariances and anchors both frames at the first range.
  StreamProblem stream;
  stream.robots.resize(2);
  for (int r = 0; r < 2; ++r) {
    StreamRobot& robot = stream.robots[r];
    robot.id = std::to_string(r == 0 ? options.robot_a : options.robot_b);
    s = VelocityPoses((r == 0 ? a : b).odometry, options.odometry.lag,
                      window->t0, window->times.back(), &robot.odometry);
    if (!s.ok()) return s;
    robot.noise.along_per_m = options.odometry.along_variance_per_m;
    robot.noise.cross_per_m = options.odometry.cross_variance_per_m;
    robot.noise.heading_per_rad = options.odometry.heading_variance_per_rad;
    robot.noise.heading_per_m = options.odometry.heading_variance_per_m;
  }
  for (size_t k = 0; k < window->times.size(); ++k) {
    StreamRange range;
    range.t = window->times[k];
    const bool from_a = window->observers[k] == options.robot_a;
    range.from = stream.robots[from_a ? 0 : 1].id;
    range.to = stream.robots[from_a ? 1 : 0].id;
    range.range = window->raw_ranges[k] - options.range_bias;
    range.sigma = options.range_sigma;
    stream.ranges.push_back(range);
  }
  StreamOptions stream_options;
  stream_options.max_odometry_gap = options.max_odometry_gap;
  stream_options.increment_variance_floor = options.odometry.floor_variance;
  examples::StreamWindow built;
  s = examples::BuildStreamWindow(stream, stream_options, &built);
  if (!s.ok()) return s;
  if (!built.dropped_ranges.empty()) {
    // The odometry spans cover [t0, last range] by construction.
    return Status::Internal("mrclam window: " +
                            built.dropped_ranges.front().reason);
  }
  // A measurement of A on B: u is A's position (frame {1}), v B's; the
  // stream's robot 0 is A whichever robot observed.
  window->problem = std::move(built.problem);
  return Status::Ok();
}

Status ReadScenarios(const std::string& path,
                     std::vector<ScenarioInfo>* scenarios) {
  scenarios->clear();
  std::ifstream in(path);
  if (!in) return Status::InvalidArgument(path + ": cannot open");
  nlohmann::json json = nlohmann::json::parse(in, nullptr,
                                              /*allow_exceptions=*/false);
  if (json.is_discarded() || !json.is_array()) {
    return Status::InvalidArgument(path + ": not a JSON array");
  }
  auto as_string = [](const nlohmann::json& j) -> std::string {
    if (j.is_string()) return j.get<std::string>();
    if (j.is_number_integer()) return std::to_string(j.get<long long>());
    return std::string();
  };
  for (size_t i = 0; i < json.size(); ++i) {
    const nlohmann::json& e = json[i];
    const std::string where = path + ": entry " + std::to_string(i) + ": ";
    if (!e.is_object()) return Status::InvalidArgument(where + "not object");
    ScenarioInfo info;
    const char* required[] = {"id",      "dataset", "file",       "robot_A",
                              "robot_B", "t0_abs",  "duration_s", "T_oA_oB_gt"};
    for (const char* key : required) {
      if (!e.contains(key)) {
        return Status::InvalidArgument(where + "missing \"" + key + "\"");
      }
    }
    const nlohmann::json& t = e["T_oA_oB_gt"];
    if (!e["id"].is_string() || !e["dataset"].is_string() ||
        !e["file"].is_string() || !e["t0_abs"].is_number() ||
        !e["duration_s"].is_number() || !t.is_object() || !t.contains("x") ||
        !t.contains("y") || !t.contains("theta") || !t["x"].is_number() ||
        !t["y"].is_number() || !t["theta"].is_number()) {
      return Status::InvalidArgument(where + "a field has the wrong type");
    }
    info.id = e["id"].get<std::string>();
    info.dataset = e["dataset"].get<std::string>();
    info.file = e["file"].get<std::string>();
    info.robot_a = as_string(e["robot_A"]);
    info.robot_b = as_string(e["robot_B"]);
    info.t0 = e["t0_abs"].get<double>();
    info.duration = e["duration_s"].get<double>();
    if (e.contains("n_measurements") && e["n_measurements"].is_number()) {
      info.num_measurements = e["n_measurements"].get<int>();
    }
    info.truth = Pose2{t["x"].get<double>(), t["y"].get<double>(),
                       t["theta"].get<double>()};
    scenarios->push_back(info);
  }
  return Status::Ok();
}

Status ReadScenarioCsv(const std::string& path,
                       std::vector<ScenarioRow>* rows) {
  rows->clear();
  std::vector<std::string> lines;
  Status s = ReadLines(path, &lines);
  if (!s.ok()) return s;
  bool header_seen = false;
  std::vector<double> values;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string& line = lines[i];
    const int line_number = static_cast<int>(i) + 1;
    if (IsBlank(line) || IsComment(line)) continue;
    if (!header_seen) {
      if (line.rfind("t_rel_s,", 0) != 0) {
        return Status::InvalidArgument(Where(path, line_number) +
                                       "expected the header t_rel_s,...");
      }
      header_seen = true;
      continue;
    }
    // measured_by (column 3) may be text ("both"): parse it apart.
    std::vector<std::string> fields;
    std::stringstream stream(line);
    std::string field;
    while (std::getline(stream, field, ',')) fields.push_back(field);
    if (fields.size() != 19) {
      return Status::InvalidArgument(Where(path, line_number) +
                                     "expected 19 fields, found " +
                                     std::to_string(fields.size()));
    }
    ScenarioRow row;
    row.measured_by = fields[2];
    std::string numeric;
    for (size_t f = 0; f < fields.size(); ++f) {
      if (f == 2 || f == 4) continue;  // measured_by, bearing (may be nan)
      numeric += fields[f] + " ";
    }
    s = ParseNumbers(numeric, " ", Where(path, line_number), &values);
    if (!s.ok()) return s;
    if (values.size() != 17) {
      return Status::InvalidArgument(Where(path, line_number) +
                                     "empty numeric field");
    }
    // values: t_rel, t_abs, range, 6 odo, 6 gtodo, range_gt, range_minus_gt
    row.t_abs = values[1];
    row.range = values[2];
    row.a_odometry = Pose2{values[3], values[4], values[5]};
    row.b_odometry = Pose2{values[6], values[7], values[8]};
    row.a_true = Pose2{values[9], values[10], values[11]};
    row.b_true = Pose2{values[12], values[13], values[14]};
    row.true_range = values[15];
    rows->push_back(row);
  }
  if (rows->empty()) return Status::InvalidArgument(path + ": no data rows");
  return Status::Ok();
}

}  // namespace mrclam
}  // namespace rangepose
