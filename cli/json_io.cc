#include "json_io.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <exception>
#include <new>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "rangepose/globalinit/validation.h"

namespace rangepose {
namespace cli {
namespace {

using nlohmann::json;

constexpr std::size_t kMaxDepth = 32;          // ours needs 5.
constexpr std::size_t kMaxMessageBytes = 480;  // messages are truncated.
constexpr std::size_t kMaxQuotedBytes = 64;    // quoted field names.

// Replaces ill-formed UTF-8 (RFC 3629) by '?' and control characters by ' ',
// and truncates to kMaxMessageBytes on a character boundary.
std::string Sanitize(const std::string& in) {
  std::string out;
  const std::size_t n = in.size();
  std::size_t i = 0;
  while (i < n) {
    const unsigned char c = static_cast<unsigned char>(in[i]);
    std::size_t len = 0;
    unsigned int lo = 0x80, hi = 0xBF;  // bounds of the second byte.
    if (c < 0x80) {
      len = 1;
    } else if (c >= 0xC2 && c <= 0xDF) {
      len = 2;
    } else if (c >= 0xE0 && c <= 0xEF) {
      len = 3;
      if (c == 0xE0) lo = 0xA0;  // overlong.
      if (c == 0xED) hi = 0x9F;  // surrogates.
    } else if (c >= 0xF0 && c <= 0xF4) {
      len = 4;
      if (c == 0xF0) lo = 0x90;  // overlong.
      if (c == 0xF4) hi = 0x8F;  // > U+10FFFF.
    }
    bool valid = len > 0 && i + len <= n;
    for (std::size_t k = 1; valid && k < len; ++k) {
      const unsigned char b = static_cast<unsigned char>(in[i + k]);
      const unsigned int min = k == 1 ? lo : 0x80;
      const unsigned int max = k == 1 ? hi : 0xBF;
      valid = b >= min && b <= max;
    }
    if (!valid) len = 1;
    if (out.size() + len > kMaxMessageBytes) {
      out += "...";
      break;
    }
    if (!valid) {
      out += '?';
    } else if (len == 1 && (c < 0x20 || c == 0x7F)) {
      out += ' ';
    } else {
      out.append(in, i, len);
    }
    i += len;
  }
  return out;
}

Status Invalid(const std::string& message) {
  return Status::InvalidArgument(Sanitize(message));
}

// "\"name\"", truncated (Sanitize repairs a cut character).
std::string Quote(const std::string& name) {
  if (name.size() <= kMaxQuotedBytes) return "\"" + name + "\"";
  return "\"" + name.substr(0, kMaxQuotedBytes) + "...\"";
}

std::string Num(double value) {
  std::ostringstream out;
  out.precision(17);
  out << value;
  return out.str();
}

std::string Index(const std::string& field, std::size_t i) {
  return field + "[" + std::to_string(i) + "]";
}

// First pass over the text: reports syntax errors, number overflow (which
// nlohmann::json reports as a parse error), duplicate keys and deep nesting,
// with the path of the offending value. Builds no document.
class CheckingSax {
 public:
  bool null() { return Value(); }
  bool boolean(bool) { return Value(); }
  bool number_integer(json::number_integer_t) { return Value(); }
  bool number_unsigned(json::number_unsigned_t) { return Value(); }
  bool number_float(json::number_float_t, const json::string_t&) {
    return Value();
  }
  bool string(json::string_t&) { return Value(); }
  bool binary(json::binary_t&) { return Value(); }
  bool start_object(std::size_t) { return Value() && Push(true); }
  bool key(json::string_t& key) {
    Frame& frame = frames_.back();
    if (!frame.keys.insert(key).second) {
      error_ = Path(frames_.size() - 1) + ": duplicate field " + Quote(key) +
               ": give each field once";
      return false;
    }
    frame.key = key;
    return true;
  }
  bool end_object() {
    frames_.pop_back();
    return true;
  }
  bool start_array(std::size_t) { return Value() && Push(false); }
  bool end_array() {
    frames_.pop_back();
    return true;
  }
  bool parse_error(std::size_t, const std::string&, const json::exception& ex) {
    std::string what = ex.what();
    // Drop the "[json.exception.parse_error.101] " prefix.
    const std::size_t close = what.find("] ");
    if (what.rfind("[json.exception.", 0) == 0 && close != std::string::npos) {
      what = what.substr(close + 2);
    }
    if (what.find("number overflow") != std::string::npos) {
      what += " (out of range for a double)";
    }
    std::string where;
    if (!frames_.empty()) {
      // In an array, the element being read is the next one.
      Frame& top = frames_.back();
      if (!top.is_object) top.index = top.count;
      where = " near " + Path(frames_.size());
    }
    error_ = "invalid JSON" + where + ": " + what;
    return false;
  }

  const std::string& error() const { return error_; }

 private:
  struct Frame {
    bool is_object = false;
    std::size_t count = 0;  // array: elements started so far.
    std::size_t index = 0;  // array: index of the current element.
    std::string key;        // object: current key.
    std::set<std::string> keys;
  };

  bool Value() {
    if (!frames_.empty() && !frames_.back().is_object) {
      frames_.back().index = frames_.back().count++;
    }
    return true;
  }

  bool Push(bool is_object) {
    if (frames_.size() >= kMaxDepth) {
      error_ = Path(frames_.size()) + ": nested deeper than " +
               std::to_string(kMaxDepth) + " levels";
      return false;
    }
    frames_.emplace_back();
    frames_.back().is_object = is_object;
    return true;
  }

  // Path of the current child of the first `depth` containers.
  std::string Path(std::size_t depth) const {
    std::string path;
    for (std::size_t d = 0; d < depth; ++d) {
      const Frame& f = frames_[d];
      if (f.is_object) {
        if (!path.empty()) path += '.';
        path += f.key.size() <= kMaxQuotedBytes
                    ? f.key
                    : f.key.substr(0, kMaxQuotedBytes) + "...";
      } else {
        path += "[" + std::to_string(f.index) + "]";
      }
    }
    return path.empty() ? "top level" : path;
  }

  std::vector<Frame> frames_;
  std::string error_;
};

std::string Got(const json& j) { return std::string("got ") + j.type_name(); }

Status ReadNumber(const json& j, const std::string& field, double* out) {
  if (!j.is_number()) {
    return Invalid(field + ": expected a number, " + Got(j));
  }
  *out = j.get<double>();
  if (!std::isfinite(*out)) return Invalid(field + ": is not finite");
  return Status::Ok();
}

// A JSON array of exactly n numbers; `what` says what they mean.
Status ReadNumbers(const json& j, const std::string& field, std::size_t n,
                   const char* what, double* out) {
  if (!j.is_array()) {
    return Invalid(field + ": expected an array of " + std::to_string(n) +
                   " numbers (" + what + "), " + Got(j));
  }
  if (j.size() != n) {
    return Invalid(field + ": expected " + std::to_string(n) + " numbers (" +
                   what + "), got " + std::to_string(j.size()));
  }
  for (std::size_t k = 0; k < n; ++k) {
    Status s = ReadNumber(j[k], Index(field, k), &out[k]);
    if (!s.ok()) return s;
  }
  return Status::Ok();
}

Status ReadPose(const json& j, const std::string& field, const char* what,
                Pose2* pose) {
  double xyt[3];
  Status s = ReadNumbers(j, field, 3, what, xyt);
  if (!s.ok()) return s;
  pose->x = xyt[0];
  pose->y = xyt[1];
  pose->theta = xyt[2];
  return Status::Ok();
}

// A 3 x 3 covariance: finite, symmetric (relative 1e-9), PSD.
Status ReadCovariance3(const json& j, const std::string& field,
                       Eigen::Matrix3d* cov) {
  static const char* kWhat =
      "a row of the 3 x 3 odometry covariance, order x, y, theta";
  if (!j.is_array() || j.size() != 3) {
    return Invalid(
        field +
        ": expected a 3 x 3 array of arrays (covariance of the "
        "odometry increment, order x, y, theta), " +
        (j.is_array() ? "got " + std::to_string(j.size()) + " rows" : Got(j)));
  }
  for (std::size_t r = 0; r < 3; ++r) {
    double row[3];
    Status s = ReadNumbers(j[r], Index(field, r), 3, kWhat, row);
    if (!s.ok()) return s;
    for (int c = 0; c < 3; ++c) (*cov)(r, c) = row[c];
  }
  const double scale = cov->cwiseAbs().maxCoeff();
  for (int r = 0; r < 3; ++r) {
    for (int c = r + 1; c < 3; ++c) {
      if (std::abs((*cov)(r, c) - (*cov)(c, r)) > 1e-9 * scale) {
        return Invalid(field + " is not symmetric: [" + std::to_string(r) +
                       "][" + std::to_string(c) + "] = " + Num((*cov)(r, c)) +
                       " but [" + std::to_string(c) + "][" + std::to_string(r) +
                       "] = " + Num((*cov)(c, r)));
      }
    }
  }
  const Eigen::Matrix3d sym = 0.5 * (*cov + cov->transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(sym,
                                                     Eigen::EigenvaluesOnly);
  if (eig.info() != Eigen::Success ||
      eig.eigenvalues().minCoeff() < -1e-9 * scale) {
    return Invalid(field +
                   " is not positive semi-definite: it must be a valid "
                   "covariance (m^2, rad^2) of the odometry increment");
  }
  *cov = sym;
  return Status::Ok();
}

const char* const kMeasurementFields[] = {
    "u", "v", "range", "sigma", "pose1", "pose2", "odom1_cov", "odom2_cov"};
const char* const kTopFields[] = {"measurements", "range_covariance"};

template <std::size_t N>
bool IsOneOf(const std::string& key, const char* const (&names)[N]) {
  for (const char* name : names) {
    if (key == name) return true;
  }
  return false;
}

template <std::size_t N>
std::string List(const char* const (&names)[N]) {
  std::string out;
  for (const char* name : names) {
    if (!out.empty()) out += ", ";
    out += name;
  }
  return out;
}

const json* Find(const json& object, const char* key) {
  auto it = object.find(key);
  return it == object.end() ? nullptr : &*it;
}

// u from "u" and/or "pose1" (k = 1), v from "v" and/or "pose2" (k = 2).
Status ReadPosition(const json& m, const std::string& at, int k,
                    Eigen::Vector2d* position, bool* has_pose, Pose2* pose) {
  const char* pos_name = k == 1 ? "u" : "v";
  const char* pose_name = k == 1 ? "pose1" : "pose2";
  const char* pos_what = k == 1 ? "robot 1's position x, y in frame {1}, m"
                                : "robot 2's position x, y in frame {2}, m";
  const char* pose_what = k == 1 ? "robot 1's pose x, y, theta in frame {1}, "
                                   "m and rad"
                                 : "robot 2's pose x, y, theta in frame {2}, "
                                   "m and rad";
  const json* jpos = Find(m, pos_name);
  const json* jpose = Find(m, pose_name);
  if (jpos == nullptr && jpose == nullptr) {
    return Invalid(at + ": missing field \"" + pos_name + "\" (" + pos_what +
                   ") or \"" + pose_name + "\"");
  }
  if (jpose != nullptr) {
    Status s = ReadPose(*jpose, at + "." + pose_name, pose_what, pose);
    if (!s.ok()) return s;
    *has_pose = true;
  }
  if (jpos != nullptr) {
    double xy[2];
    Status s = ReadNumbers(*jpos, at + "." + pos_name, 2, pos_what, xy);
    if (!s.ok()) return s;
    *position = Eigen::Vector2d(xy[0], xy[1]);
    if (*has_pose) {
      const Eigen::Vector2d t = pose->translation();
      const double tol = 1e-9 * std::max(1.0, t.cwiseAbs().maxCoeff());
      if ((t - *position).cwiseAbs().maxCoeff() > tol) {
        return Invalid(at + "." + pose_name + " = [" + Num(pose->x) + ", " +
                       Num(pose->y) + ", " + Num(pose->theta) +
                       "] disagrees with " + pos_name + " = [" + Num(xy[0]) +
                       ", " + Num(xy[1]) + "]: " + pose_name +
                       "'s x, y is the position " + pos_name +
                       "; give one of them or make them equal");
      }
    }
  } else {
    *position = pose->translation();
  }
  return Status::Ok();
}

Status ReadMeasurement(const json& m, std::size_t i, bool has_covariance,
                       RangeMeasurement* out, MeasurementOdometry* odom) {
  const std::string at = Index("measurements", i);
  if (!m.is_object()) {
    return Invalid(at +
                   ": expected an object {\"u\", \"v\", \"range\", "
                   "\"sigma\"}, " +
                   Got(m));
  }
  for (auto it = m.begin(); it != m.end(); ++it) {
    if (!IsOneOf(it.key(), kMeasurementFields)) {
      return Invalid(at + ": unknown field " + Quote(it.key()) +
                     " (allowed: " + List(kMeasurementFields) + ")");
    }
  }
  Status s = ReadPosition(m, at, 1, &out->u, &odom->has_pose1, &odom->pose1);
  if (!s.ok()) return s;
  s = ReadPosition(m, at, 2, &out->v, &odom->has_pose2, &odom->pose2);
  if (!s.ok()) return s;

  const json* range = Find(m, "range");
  if (range == nullptr) {
    return Invalid(at + ": missing field \"range\" (measured distance, m)");
  }
  s = ReadNumber(*range, at + ".range", &out->range);
  if (!s.ok()) return s;

  const json* sigma = Find(m, "sigma");
  if (sigma == nullptr) {
    if (!has_covariance) {
      return Invalid(at +
                     ": missing field \"sigma\" (standard deviation of the "
                     "range noise, m; required unless range_covariance is "
                     "given)");
    }
    out->sigma = 0.0;
  } else {
    s = ReadNumber(*sigma, at + ".sigma", &out->sigma);
    if (!s.ok()) return s;
  }

  if (const json* c = Find(m, "odom1_cov")) {
    s = ReadCovariance3(*c, at + ".odom1_cov", &odom->odom1_cov);
    if (!s.ok()) return s;
    odom->has_odom1_cov = true;
  }
  if (const json* c = Find(m, "odom2_cov")) {
    s = ReadCovariance3(*c, at + ".odom2_cov", &odom->odom2_cov);
    if (!s.ok()) return s;
    odom->has_odom2_cov = true;
  }
  return Status::Ok();
}

// odomK_cov describes the increment from pose K at i - 1 to pose K at i.
Status CheckOdometryLinks(const std::vector<MeasurementOdometry>& odometry) {
  for (std::size_t i = 0; i < odometry.size(); ++i) {
    for (int k = 1; k <= 2; ++k) {
      const bool has_cov =
          k == 1 ? odometry[i].has_odom1_cov : odometry[i].has_odom2_cov;
      if (!has_cov) continue;
      const std::string field =
          Index("measurements", i) + ".odom" + std::to_string(k) + "_cov";
      const std::string pose = "pose" + std::to_string(k);
      if (i == 0) {
        return Invalid(field +
                       ": the first measurement has no previous pose, so it "
                       "has no odometry increment; remove this field");
      }
      const bool has_here =
          k == 1 ? odometry[i].has_pose1 : odometry[i].has_pose2;
      const bool has_prev =
          k == 1 ? odometry[i - 1].has_pose1 : odometry[i - 1].has_pose2;
      if (!has_here || !has_prev) {
        return Invalid(field + " needs \"" + pose + "\" on measurements[" +
                       std::to_string(has_here ? i - 1 : i) +
                       "] too: the increment is between the poses of "
                       "consecutive measurements");
      }
    }
  }
  return Status::Ok();
}

Status ReadRangeCovariance(const json& j, Eigen::MatrixXd* cov) {
  const std::string field = "range_covariance";
  if (!j.is_array()) {
    return Invalid(field +
                   ": expected an N x N array of arrays (covariance of the "
                   "ranges, m^2), " +
                   Got(j));
  }
  const std::size_t rows = j.size();
  std::size_t cols = 0;
  for (std::size_t r = 0; r < rows; ++r) {
    const json& row = j[r];
    const std::string at = Index(field, r);
    if (!row.is_array()) {
      return Invalid(at +
                     ": expected an array of numbers (a row of the "
                     "range covariance), " +
                     Got(row));
    }
    if (r == 0) {
      cols = row.size();
    } else if (row.size() != cols) {
      return Invalid(at + ": has " + std::to_string(row.size()) +
                     " entries but range_covariance[0] has " +
                     std::to_string(cols) + " (every row needs N entries)");
    }
  }
  cov->resize(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < cols; ++c) {
      Status s = ReadNumber(
          j[r][c], Index(Index(field, r), c),
          &(*cov)(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)));
      if (!s.ok()) return s;
    }
  }
  return Status::Ok();
}

bool IsBlank(const std::string& text) {
  return text.find_first_not_of(" \t\r\n") == std::string::npos;
}

Status ParseProblemJsonImpl(const std::string& text, Problem* problem) {
  if (text.size() > kMaxInputBytes) {
    return Invalid("input is " + std::to_string(text.size()) +
                   " bytes, more than the limit of " +
                   std::to_string(kMaxInputBytes) + " bytes (256 MiB)");
  }
  if (IsBlank(text)) {
    return Invalid(
        "input is empty: expected a JSON object {\"measurements\": [...]}");
  }
  {
    CheckingSax sax;
    if (!json::sax_parse(text, &sax, json::input_format_t::json,
                         /*strict=*/true, /*ignore_comments=*/false)) {
      return Invalid(sax.error().empty() ? "invalid JSON" : sax.error());
    }
  }
  const json doc = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return Invalid("invalid JSON");

  if (!doc.is_object()) {
    return Invalid("top level: expected an object {\"measurements\": [...]}, " +
                   Got(doc));
  }
  for (auto it = doc.begin(); it != doc.end(); ++it) {
    if (!IsOneOf(it.key(), kTopFields)) {
      return Invalid("unknown top-level field " + Quote(it.key()) +
                     " (allowed: " + List(kTopFields) + ")");
    }
  }
  const json* measurements = Find(doc, "measurements");
  if (measurements == nullptr) {
    return Invalid(
        "missing field \"measurements\" (array of {\"u\", \"v\", \"range\", "
        "\"sigma\"})");
  }
  if (!measurements->is_array()) {
    return Invalid("measurements: expected an array of objects, " +
                   Got(*measurements));
  }
  const json* covariance = Find(doc, "range_covariance");
  const bool has_covariance = covariance != nullptr;

  const std::size_t n = measurements->size();
  problem->measurements.resize(n);
  problem->odometry.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    Status s =
        ReadMeasurement((*measurements)[i], i, has_covariance,
                        &problem->measurements[i], &problem->odometry[i]);
    if (!s.ok()) return s;
  }
  Status s = CheckOdometryLinks(problem->odometry);
  if (!s.ok()) return s;

  if (has_covariance) {
    s = ReadRangeCovariance(*covariance, &problem->range_covariance);
    if (!s.ok()) return s;
    problem->has_range_covariance = true;
  }

  s = ValidateMeasurements(problem->measurements, /*min_measurements=*/3,
                           /*check_sigma=*/!has_covariance);
  if (!s.ok()) return Invalid(s.message());
  if (has_covariance) {
    s = ValidateRangeCovariance(problem->range_covariance, static_cast<int>(n));
    if (!s.ok()) return Invalid(s.message());
  }
  return Status::Ok();
}

using ordered_json = nlohmann::ordered_json;

ordered_json PoseJson(const Pose2& pose) {
  ordered_json j = ordered_json::object();
  j["x"] = pose.x;
  j["y"] = pose.y;
  j["theta"] = pose.theta;
  return j;
}

bool IsFinitePose(const Pose2& pose) {
  return std::isfinite(pose.x) && std::isfinite(pose.y) &&
         std::isfinite(pose.theta);
}

std::string Dump(const ordered_json& j) {
  return j.dump(2, ' ', /*ensure_ascii=*/false,
                ordered_json::error_handler_t::replace);
}

}  // namespace

bool Problem::HasOdometry() const {
  for (const MeasurementOdometry& o : odometry) {
    if (o.has_pose1 || o.has_pose2 || o.has_odom1_cov || o.has_odom2_cov) {
      return true;
    }
  }
  return false;
}

Status ParseProblemJson(const std::string& text, Problem* problem) {
  if (problem == nullptr) return Status::Internal("problem is null");
  *problem = Problem();
  Status status;
  try {
    status = ParseProblemJsonImpl(text, problem);
  } catch (const std::bad_alloc&) {
    status = Status::InvalidArgument("out of memory while reading the input");
  } catch (const std::exception& e) {
    status = Status::Internal(
        Sanitize(std::string("reading the input: ") + e.what()));
  } catch (...) {
    status = Status::Internal("reading the input: unknown exception");
  }
  if (!status.ok()) *problem = Problem();
  return status;
}

Stage SdWlsStage(const SdWlsResult& result) {
  Stage stage;
  stage.name = "sdwls";
  stage.pose = result.pose;
  stage.cost = result.cost;
  for (const SdWlsStationaryPoint& p : result.stationary_points) {
    stage.candidates.push_back({p.pose, p.cost, p.is_minimum});
  }
  std::stable_sort(
      stage.candidates.begin(), stage.candidates.end(),
      [](const Candidate& a, const Candidate& b) { return a.cost < b.cost; });
  stage.extras.emplace_back("num_complex_solutions",
                            result.num_complex_solutions);
  return stage;
}

Stage LinearStage(const LinearFiveDistanceResult& result, double sdwls_cost) {
  Stage stage;
  stage.name = "linear";
  stage.pose = result.pose;
  stage.cost = sdwls_cost;
  stage.candidates.push_back({result.pose, sdwls_cost, true});
  stage.extras.emplace_back("condition_number", result.condition_number);
  return stage;
}

Status ReportJson(const Report& report, std::string* json) {
  if (json == nullptr) return Status::Internal("output string is null");
  const std::vector<Stage>& stages = report.stages;
  if (stages.empty()) return Status::Internal("no stage to report");
  if (!report.status.ok() &&
      report.status.code() != StatusCode::kUnobservable) {
    return Status::Internal(
        std::string("a result with status \"") +
        StatusCodeName(report.status.code()) +
        "\" is written as a status document, not as a result");
  }
  if (report.has_covariance && !report.covariance.allFinite()) {
    return Status::Internal("the covariance of the pose is not finite");
  }
  try {
    ordered_json j_stages = ordered_json::array();
    for (const Stage& stage : stages) {
      if (!IsFinitePose(stage.pose) || !std::isfinite(stage.cost)) {
        return Status::Internal("stage \"" + Sanitize(stage.name) +
                                "\" returned a non-finite pose or cost");
      }
      ordered_json s = ordered_json::object();
      s["name"] = Sanitize(stage.name);
      s["pose"] = PoseJson(stage.pose);
      s["cost"] = stage.cost;
      for (const auto& extra : stage.extras) {
        // Whole numbers as integers; JSON has no inf / NaN: write null.
        const double value = extra.second;
        if (!std::isfinite(value)) {
          s[extra.first] = nullptr;
        } else if (value == std::floor(value) && std::abs(value) < 1e15) {
          s[extra.first] = static_cast<long long>(value);
        } else {
          s[extra.first] = value;
        }
      }
      for (const auto& label : stage.labels) {
        s[label.first] = Sanitize(label.second);
      }
      if (stage.has_candidates) {
        ordered_json candidates = ordered_json::array();
        for (const Candidate& c : stage.candidates) {
          if (!IsFinitePose(c.pose) || !std::isfinite(c.cost)) {
            return Status::Internal("stage \"" + Sanitize(stage.name) +
                                    "\" returned a non-finite candidate");
          }
          ordered_json jc = PoseJson(c.pose);
          jc["cost"] = c.cost;
          jc["is_minimum"] = c.is_minimum;
          candidates.push_back(std::move(jc));
        }
        s["candidates"] = std::move(candidates);
      }
      j_stages.push_back(std::move(s));
    }
    ordered_json out = ordered_json::object();
    out["status"] = StatusCodeName(report.status.code());
    if (!report.status.ok()) out["message"] = Sanitize(report.status.message());
    out["num_measurements"] = report.num_measurements;
    out["pose"] = PoseJson(stages.back().pose);
    out["cost"] = stages.back().cost;
    if (report.has_covariance) {
      ordered_json rows = ordered_json::array();
      for (int r = 0; r < 3; ++r) {
        ordered_json row = ordered_json::array();
        for (int c = 0; c < 3; ++c) row.push_back(report.covariance(r, c));
        rows.push_back(std::move(row));
      }
      out["covariance"] = std::move(rows);
    }
    out["stages"] = std::move(j_stages);
    *json = Dump(out);
  } catch (const std::exception& e) {
    return Status::Internal(Sanitize(std::string("writing JSON: ") + e.what()));
  }
  return Status::Ok();
}

Status ResultJson(int num_measurements, const std::vector<Stage>& stages,
                  std::string* json) {
  Report report;
  report.num_measurements = num_measurements;
  report.stages = stages;
  return ReportJson(report, json);
}

std::string StatusJson(const Status& status) {
  try {
    ordered_json out = ordered_json::object();
    out["status"] = StatusCodeName(status.code());
    out["message"] = Sanitize(status.message());
    return Dump(out);
  } catch (...) {
    return "{\"status\": \"internal_error\", \"message\": \"writing JSON\"}";
  }
}

int ExitCode(const Status& status) {
  switch (status.code()) {
    case StatusCode::kOk:
      return 0;
    case StatusCode::kInvalidArgument:
      return 2;
    case StatusCode::kUnobservable:
      return 3;
    case StatusCode::kSolverFailure:
    case StatusCode::kInternal:
      return 1;
  }
  return 1;
}

}  // namespace cli
}  // namespace rangepose
