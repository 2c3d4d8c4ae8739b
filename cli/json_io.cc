#include "json_io.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <new>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "rangepose/core/format.h"
#include "rangepose/core/validation.h"

namespace rangepose {
namespace cli {
namespace {

using nlohmann::json;

constexpr std::size_t kMaxDepth = 32;          // ours needs 5.
constexpr std::size_t kMaxMessageBytes = 480;  // messages are truncated.
constexpr std::size_t kMaxQuotedBytes = 64;    // quoted field names.
// Values in one measurement, containers included; a valid one has <= 43.
constexpr std::size_t kMaxMeasurementValues = 64;

// Length of the well-formed UTF-8 (RFC 3629) sequence that starts at in[i],
// or 0 if there is none.
std::size_t Utf8Length(const std::string& in, std::size_t i) {
  const unsigned char c = static_cast<unsigned char>(in[i]);
  std::size_t len = 0;
  unsigned int lo = 0x80, hi = 0xBF;  // bounds of the second byte.
  if (c < 0x80) {
    return 1;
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
  if (len == 0 || i + len > in.size()) return 0;
  for (std::size_t k = 1; k < len; ++k) {
    const unsigned char b = static_cast<unsigned char>(in[i + k]);
    if (b < (k == 1 ? lo : 0x80) || b > (k == 1 ? hi : 0xBF)) return 0;
  }
  return len;
}

// Byte offset of the first byte that is not part of well-formed UTF-8, or
// npos.
std::size_t FirstInvalidUtf8(const std::string& in) {
  for (std::size_t i = 0; i < in.size();) {
    const std::size_t len = Utf8Length(in, i);
    if (len == 0) return i;
    i += len;
  }
  return std::string::npos;
}

// Replaces ill-formed UTF-8 by '?' and control characters by ' ', and
// truncates to kMaxMessageBytes on a character boundary.
std::string Sanitize(const std::string& in) {
  std::string out;
  const std::size_t n = in.size();
  std::size_t i = 0;
  while (i < n) {
    std::size_t len = Utf8Length(in, i);
    const bool valid = len > 0;
    if (!valid) len = 1;
    if (out.size() + len > kMaxMessageBytes) {
      out += "...";
      break;
    }
    const unsigned char c = static_cast<unsigned char>(in[i]);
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

std::string Index(const std::string& field, std::size_t i) {
  return field + "[" + std::to_string(i) + "]";
}

std::string Got(const json& j) { return std::string("got ") + j.type_name(); }

// A finite number, without building a message (the common case: up to
// millions of measurements).
bool TryNumber(const json& j, double* out) {
  if (!j.is_number()) return false;
  *out = j.get<double>();
  return std::isfinite(*out);
}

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
    if (TryNumber(j[k], &out[k])) continue;  // no message to build.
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

// A 3 x 3 covariance: finite, variances within [kMinLength^2,
// kMaxLength^2] or 0, symmetric (relative 1e-9), PSD.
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
  // As for range variances (validation.h): beyond these the whitening
  // overflows or underflows. Variances <= 0 are reported below.
  const double min_variance = kMinLength * kMinLength;
  const double max_variance = kMaxLength * kMaxLength;
  for (int r = 0; r < 3; ++r) {
    const double variance = (*cov)(r, r);
    if (variance > 0.0 &&
        (variance < min_variance || variance > max_variance)) {
      return Invalid(
          Index(Index(field, r), r) + ": a variance must be between " +
          FormatNumber(min_variance) + " and " + FormatNumber(max_variance) +
          " m^2 or rad^2 (got " + FormatNumber(variance) +
          "): check the units; to take the poses as exact, give no "
          "odom1_cov or odom2_cov at all");
    }
  }
  const double scale = cov->cwiseAbs().maxCoeff();
  for (int r = 0; r < 3; ++r) {
    for (int c = r + 1; c < 3; ++c) {
      if (std::abs((*cov)(r, c) - (*cov)(c, r)) > 1e-9 * scale) {
        return Invalid(field + " is not symmetric: [" + std::to_string(r) +
                       "][" + std::to_string(c) +
                       "] = " + FormatNumber((*cov)(r, c)) + " but [" +
                       std::to_string(c) + "][" + std::to_string(r) +
                       "] = " + FormatNumber((*cov)(c, r)));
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
        return Invalid(at + "." + pose_name + " = [" + FormatNumber(pose->x) +
                       ", " + FormatNumber(pose->y) + ", " +
                       FormatNumber(pose->theta) + "] disagrees with " +
                       pos_name + " = [" + FormatNumber(xy[0]) + ", " +
                       FormatNumber(xy[1]) + "]: " + pose_name +
                       "'s x, y is the position " + pos_name +
                       "; give one of them or make them equal");
      }
    }
  } else {
    *position = pose->translation();
  }
  return Status::Ok();
}

// Reads measurement i. A missing "sigma" is not an error here (it is when
// there is no range_covariance, which may come later in the document):
// *has_sigma says whether it was given.
Status ReadMeasurement(const json& m, std::size_t i, RangeMeasurement* out,
                       MeasurementOdometry* odom, bool* has_sigma) {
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
  if (!TryNumber(*range, &out->range)) {
    s = ReadNumber(*range, at + ".range", &out->range);
    if (!s.ok()) return s;
  }

  const json* sigma = Find(m, "sigma");
  *has_sigma = sigma != nullptr;
  if (sigma == nullptr) {
    out->sigma = 0.0;
  } else if (!TryNumber(*sigma, &out->sigma)) {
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

// Reads the document in one pass without building it: each measurement is
// built as a small json value and read (ReadMeasurement) as soon as it ends,
// and the range covariance goes straight into a vector of doubles, so the
// memory needed is the Problem plus one measurement. Reports syntax errors,
// number overflow (which nlohmann::json reports as a parse error), invalid
// UTF-8 (with its byte offset), duplicate and unknown fields, wrong types,
// oversized measurements and covariances and deep nesting, with the path of
// the offending value, and stops at the first.
class ProblemSax {
 public:
  ProblemSax(const std::string& text, Problem* problem)
      : invalid_utf8_(FirstInvalidUtf8(text)), problem_(problem) {
    if (invalid_utf8_ != std::string::npos) {
      invalid_byte_ = static_cast<unsigned char>(text[invalid_utf8_]);
    }
  }

  bool null() { return Scalar(json(nullptr)); }
  bool boolean(bool value) { return Scalar(json(value)); }
  bool number_integer(json::number_integer_t value) {
    return Scalar(json(value));
  }
  bool number_unsigned(json::number_unsigned_t value) {
    return Scalar(json(value));
  }
  bool number_float(json::number_float_t value, const json::string_t&) {
    return Scalar(json(value));
  }
  bool string(json::string_t& value) { return Scalar(json(std::move(value))); }
  bool binary(json::binary_t& value) {
    return Scalar(json::binary(std::move(value)));
  }
  bool start_object(std::size_t) { return Start(true); }
  bool start_array(std::size_t) { return Start(false); }
  bool end_object() { return End(); }
  bool end_array() { return End(); }

  bool key(json::string_t& key) {
    Frame& frame = frames_.back();
    if (std::find(frame.keys.begin(), frame.keys.end(), key) !=
        frame.keys.end()) {
      return Fail(Path(frames_.size() - 1) + ": duplicate field " + Quote(key) +
                  ": give each field once");
    }
    if (frame.role == Role::kTop && !IsOneOf(key, kTopFields)) {
      return Fail("unknown top-level field " + Quote(key) +
                  " (allowed: " + List(kTopFields) + ")");
    }
    if (frame.role == Role::kMeasurement && frames_.size() == 3 &&
        !IsOneOf(key, kMeasurementFields)) {
      return Fail(Index("measurements", frames_[1].index) + ": unknown field " +
                  Quote(key) + " (allowed: " + List(kMeasurementFields) + ")");
    }
    frame.keys.push_back(key);
    frame.key = std::move(key);
    return true;
  }

  bool parse_error(std::size_t position, const std::string&,
                   const json::exception& ex) {
    std::string what = ex.what();
    // Drop the "[json.exception.parse_error.101] " prefix.
    const std::size_t close = what.find("] ");
    if (what.rfind("[json.exception.", 0) == 0 && close != std::string::npos) {
      what = what.substr(close + 2);
    }
    if (what.find("number overflow") != std::string::npos) {
      what += " (out of range for a double)";
    }
    if (what.find("invalid literal") != std::string::npos ||
        what.find("invalid number") != std::string::npos) {
      what +=
          " (JSON has no NaN or Infinity: give a finite number, or drop "
          "the measurement)";
    }
    std::string where;
    if (!frames_.empty()) {
      // In an array, the element being read is the next one.
      Frame& top = frames_.back();
      if (!top.is_object) top.index = top.count;
      where = " near " + Path(frames_.size());
    }
    if (invalid_utf8_ < position) {
      // The parser stopped at or after the first ill-formed byte.
      return Fail(Utf8Error(where));
    }
    return Fail("invalid JSON" + where + ": " + what);
  }

  // Ill-formed UTF-8 anywhere is reported first, even when a field before it
  // was wrong: "near <path>" when the parser stopped on it.
  bool utf8_ok() const { return invalid_utf8_ == std::string::npos; }
  std::string Utf8Error(const std::string& where = "") const {
    char byte[8];
    std::snprintf(byte, sizeof(byte), "0x%02X", invalid_byte_);
    return "invalid JSON" + where + ": not valid UTF-8: byte " + byte +
           " at byte offset " + std::to_string(invalid_utf8_) +
           " (0-based) does not start a well-formed UTF-8 character; the "
           "input must be UTF-8 text (convert it, e.g. with iconv)";
  }

  const Status& status() const { return status_; }
  bool has_measurements() const { return has_measurements_; }
  bool has_covariance() const { return has_covariance_; }
  // Index of the first measurement without "sigma", or npos.
  std::size_t first_missing_sigma() const { return first_missing_sigma_; }

  void TakeCovariance(Eigen::MatrixXd* cov) const {
    const auto rows = static_cast<Eigen::Index>(rows_);
    const auto cols = static_cast<Eigen::Index>(cols_);
    cov->resize(rows, cols);
    for (Eigen::Index r = 0; r < rows; ++r) {
      for (Eigen::Index c = 0; c < cols; ++c) {
        (*cov)(r, c) = covariance_[static_cast<std::size_t>(r * cols + c)];
      }
    }
  }

 private:
  // What a container is: the top-level object, the "measurements" array, a
  // measurement or anything inside one, the "range_covariance" array, one
  // of its rows.
  enum class Role { kTop, kMeasurements, kMeasurement, kCovariance, kRow };
  struct Frame {
    bool is_object = false;
    Role role = Role::kTop;
    std::size_t count = 0;  // array: elements started so far.
    std::size_t index = 0;  // array: index of the current element.
    std::string key;        // object: current key.
    std::vector<std::string> keys;
  };

  // A stack of frames that keeps their storage when popped (one frame per
  // measurement would otherwise allocate and free for every measurement).
  class Frames {
   public:
    bool empty() const { return size_ == 0; }
    std::size_t size() const { return size_; }
    Frame& back() { return frames_[size_ - 1]; }
    Frame& operator[](std::size_t i) { return frames_[i]; }
    const Frame& operator[](std::size_t i) const { return frames_[i]; }
    Frame& Push() {
      if (size_ == frames_.size()) frames_.emplace_back();
      Frame& frame = frames_[size_++];
      frame.count = frame.index = 0;
      frame.key.clear();
      frame.keys.clear();
      return frame;
    }
    void pop_back() { --size_; }

   private:
    std::vector<Frame> frames_;
    std::size_t size_ = 0;
  };

  bool Fail(const std::string& message) {
    status_ = Invalid(message);
    return false;
  }

  // A new value in the current container: in an array, the next element.
  void Advance() {
    if (!frames_.empty() && !frames_.back().is_object) {
      frames_.back().index = frames_.back().count++;
    }
  }

  // The type error for a top-level field's value.
  bool TopFieldTypeError(const char* got) {
    if (frames_.back().key == "measurements") {
      return Fail(std::string("measurements: expected an array of objects, ") +
                  got);
    }
    return Fail(std::string("range_covariance: expected an N x N array of "
                            "arrays (covariance of the ranges, m^2), ") +
                got);
  }

  bool RowTypeError(const char* got) {
    return Fail(Index("range_covariance", frames_.back().index) +
                ": expected an array of numbers (a row of the range "
                "covariance), " +
                got);
  }

  bool TooLarge(const std::string& field, const char* what) {
    return Fail(field + ": more than " +
                std::to_string(kMaxRangeCovarianceSize) + " " + what +
                ": a full range covariance is limited to " +
                std::to_string(kMaxRangeCovarianceSize) +
                " measurements (the work grows as N^3); for more, give each "
                "measurement its \"sigma\" instead");
  }

  bool Scalar(json value) {
    Advance();
    if (frames_.empty()) {
      return Fail("top level: expected an object {\"measurements\": [...]}, " +
                  Got(value));
    }
    switch (frames_.back().role) {
      case Role::kTop:
        return TopFieldTypeError(Got(value).c_str());
      case Role::kMeasurements:
        return ReadElement(value);  // not an object: ReadMeasurement says so.
      case Role::kMeasurement:
        return Add(std::move(value)) != nullptr;
      case Role::kCovariance:
        return RowTypeError(Got(value).c_str());
      case Role::kRow:
        return Entry(value);
    }
    return Fail("internal: unknown container");
  }

  bool Start(bool is_object) {
    Advance();
    if (frames_.size() >= kMaxDepth) {
      return Fail(Path(frames_.size()) + ": nested deeper than " +
                  std::to_string(kMaxDepth) + " levels");
    }
    const char* got = is_object ? "got object" : "got array";
    Role role = Role::kMeasurement;
    if (frames_.empty()) {
      if (!is_object) {
        return Fail(
            std::string(
                "top level: expected an object {\"measurements\": [...]}, ") +
            got);
      }
      role = Role::kTop;
    } else {
      switch (frames_.back().role) {
        case Role::kTop:
          if (is_object) return TopFieldTypeError(got);
          if (frames_.back().key == "measurements") {
            has_measurements_ = true;
            role = Role::kMeasurements;
          } else {
            has_covariance_ = true;
            role = Role::kCovariance;
          }
          break;
        case Role::kMeasurements:
          element_ = is_object ? json::object() : json::array();
          build_.assign(1, &element_);
          element_values_ = 1;
          break;
        case Role::kMeasurement: {
          json* slot = Add(is_object ? json::object() : json::array());
          if (slot == nullptr) return false;
          build_.push_back(slot);
          break;
        }
        case Role::kCovariance:
          if (is_object) return RowTypeError(got);
          if (frames_.back().index >= kMaxRangeCovarianceSize) {
            return TooLarge("range_covariance", "rows");
          }
          row_length_ = 0;
          role = Role::kRow;
          break;
        case Role::kRow:
          return Fail(Index(Index("range_covariance",
                                  frames_[frames_.size() - 2].index),
                            frames_.back().index) +
                      ": expected a number, " + got);
      }
    }
    Frame& frame = frames_.Push();
    frame.is_object = is_object;
    frame.role = role;
    return true;
  }

  bool End() {
    const Role role = frames_.back().role;
    frames_.pop_back();
    if (role == Role::kMeasurement) {
      build_.pop_back();
      if (build_.empty()) {
        const bool ok = ReadElement(element_);
        element_ = json();
        return ok;
      }
    } else if (role == Role::kRow) {
      const std::size_t r = frames_.back().index;
      if (r == 0) {
        cols_ = row_length_;
      } else if (row_length_ != cols_) {
        return Fail(Index("range_covariance", r) + ": has " +
                    std::to_string(row_length_) +
                    " entries but range_covariance[0] has " +
                    std::to_string(cols_) + " (every row needs N entries)");
      }
      ++rows_;
    }
    return true;
  }

  // Adds `value` to the measurement being built; returns where it is, or
  // null (and fails) when the measurement is too large to be valid.
  json* Add(json value) {
    if (++element_values_ > kMaxMeasurementValues) {
      std::string field = Index("measurements", frames_[1].index);
      if (frames_[2].is_object) field += "." + frames_[2].key;
      Fail(field + ": too large: more than " +
           std::to_string(kMaxMeasurementValues) +
           " values in one measurement, which has only the fields " +
           List(kMeasurementFields) +
           ", each a number or at most 3 x 3 numbers");
      return nullptr;
    }
    json* parent = build_.back();
    if (parent->is_array()) {
      parent->push_back(std::move(value));
      return &parent->back();
    }
    json& slot = (*parent)[frames_.back().key];
    slot = std::move(value);
    return &slot;
  }

  // Measurement frames_.back().index is complete.
  bool ReadElement(const json& m) {
    const std::size_t i = frames_.back().index;
    problem_->measurements.emplace_back();
    problem_->odometry.emplace_back();
    bool has_sigma = false;
    const Status s = ReadMeasurement(m, i, &problem_->measurements.back(),
                                     &problem_->odometry.back(), &has_sigma);
    if (!s.ok()) {
      status_ = s;
      return false;
    }
    if (!has_sigma && first_missing_sigma_ == std::string::npos) {
      first_missing_sigma_ = i;
    }
    return true;
  }

  // Entry [r][c] of the range covariance.
  bool Entry(const json& value) {
    const std::size_t r = frames_[frames_.size() - 2].index;
    const std::size_t c = frames_.back().index;
    if (c >= kMaxRangeCovarianceSize) {
      return TooLarge(Index("range_covariance", r), "entries");
    }
    if (!value.is_number()) {
      return Fail(Index(Index("range_covariance", r), c) +
                  ": expected a number, " + Got(value));
    }
    covariance_.push_back(value.get<double>());
    ++row_length_;
    return true;
  }

  // Path of the current child of the first `depth` containers.
  std::string Path(std::size_t depth) const {
    std::string path;
    for (std::size_t d = 0; d < depth; ++d) {
      const Frame& f = frames_[d];
      if (f.is_object) {
        if (f.keys.empty()) break;  // before the object's first key.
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

  const std::size_t invalid_utf8_;
  unsigned int invalid_byte_ = 0;
  Problem* const problem_;
  Status status_;
  Frames frames_;
  bool has_measurements_ = false;
  bool has_covariance_ = false;
  std::size_t first_missing_sigma_ = std::string::npos;
  // The measurement being built and its open containers.
  json element_;
  std::vector<json*> build_;
  std::size_t element_values_ = 0;
  // The range covariance, row-major.
  std::vector<double> covariance_;
  std::size_t rows_ = 0, cols_ = 0, row_length_ = 0;
};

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
  ProblemSax sax(text, problem);
  const bool parsed =
      json::sax_parse(text, &sax, json::input_format_t::json,
                      /*strict=*/true, /*ignore_comments=*/false);
  if (!sax.utf8_ok() &&
      sax.status().message().find("not valid UTF-8") == std::string::npos) {
    return Invalid(sax.Utf8Error());
  }
  if (!parsed) {
    return sax.status().ok() ? Invalid("invalid JSON") : sax.status();
  }
  if (!sax.has_measurements()) {
    return Invalid(
        "missing field \"measurements\" (array of {\"u\", \"v\", \"range\", "
        "\"sigma\"})");
  }
  const bool has_covariance = sax.has_covariance();
  if (!has_covariance && sax.first_missing_sigma() != std::string::npos) {
    return Invalid(Index("measurements", sax.first_missing_sigma()) +
                   ": missing field \"sigma\" (standard deviation of the "
                   "range noise, m; required unless range_covariance is "
                   "given)");
  }
  Status s = CheckOdometryLinks(problem->odometry);
  if (!s.ok()) return s;
  if (has_covariance) {
    sax.TakeCovariance(&problem->range_covariance);
    problem->has_range_covariance = true;
  }

  const std::size_t n = problem->measurements.size();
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
      report.status.code() != StatusCode::kUnobservable &&
      report.status.code() != StatusCode::kAmbiguous) {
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
    auto matrix = [](const Eigen::Matrix3d& m) {
      ordered_json rows = ordered_json::array();
      for (int r = 0; r < 3; ++r) {
        ordered_json row = ordered_json::array();
        for (int c = 0; c < 3; ++c) row.push_back(m(r, c));
        rows.push_back(std::move(row));
      }
      return rows;
    };
    if (report.has_covariance) out["covariance"] = matrix(report.covariance);
    if (report.has_outliers) out["outliers"] = report.outliers;
    if (!report.minima.empty()) {
      ordered_json minima = ordered_json::array();
      for (const Minimum& m : report.minima) {
        if (!IsFinitePose(m.pose) || !std::isfinite(m.cost) ||
            (m.has_covariance && !m.covariance.allFinite())) {
          return Status::Internal("a listed minimum is not finite");
        }
        ordered_json jm = PoseJson(m.pose);
        jm["cost"] = m.cost;
        if (m.has_covariance) jm["covariance"] = matrix(m.covariance);
        minima.push_back(std::move(jm));
      }
      out["minima"] = std::move(minima);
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
    case StatusCode::kAmbiguous:
      return 4;
    case StatusCode::kSolverFailure:
    case StatusCode::kInternal:
      return 1;
  }
  return 1;
}

}  // namespace cli
}  // namespace rangepose
