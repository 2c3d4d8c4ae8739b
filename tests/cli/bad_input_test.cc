// Bad input: a table-driven test of what rangepose does with bad, extreme
// and adversarial input. Every case goes through the JSON
// reader (ParseProblemJson) and, when the reader accepts it, through the
// whole pipeline the CLI runs by default (ToEstimationProblem, Estimate with
// the CLI's default options, EstimateReport, ReportJson); a few go through
// the built executable. Each case is either
//   - an error (kInvalidArgument, exit status 2) whose message contains the
//     listed parts, which name the field and the measurement index, or
//   - valid input whose answer is checked against the known truth of a
//     noise-free synthetic instance, or
//   - valid input that does not determine the pose (kUnobservable).
// Nothing may crash, hang or allocate without bound: every case has a hang
// guard, and the 1e6-measurement case checks the peak memory.
// RANGEPOSE_BAD_INPUT_PRINT=1 prints every case's status and message;
// RANGEPOSE_BAD_INPUT_DUMP=DIR also writes each valid case's input to
// DIR/<n>.json (to run the CLI on: build/bin/rangepose --input=DIR/0.json).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "estimate_io.h"
#include "json_io.h"
#include "rangepose/core/validation.h"
#include "rangepose/solvers/estimator.h"
#include "rangepose/testing/instances.h"

namespace rangepose {
namespace cli {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// CPU time of this process (all threads), s: on a shared machine this is
// what a phase costs, whatever the load.
double CpuSeconds() {
  return static_cast<double>(std::clock()) / CLOCKS_PER_SEC;
}

// ---------------------------------------------------------------------------
// Noise-free synthetic instances with a known truth.

struct Spec {
  int n = 8;
  double sigma = 0.05;  // m (before `scale`).
  // Every length (positions, truth translation, sigma) is multiplied by it.
  double scale = 1.0;
  // The origins of frames {1} and {2} are moved this far from the data:
  // u_i = u0_i + offset1, v_i = v0_i + offset2 (the ranges do not change).
  Eigen::Vector2d offset1 = Eigen::Vector2d::Zero();
  Eigen::Vector2d offset2 = Eigen::Vector2d::Zero();
  // Poses ("pose1", "pose2") and increment covariances instead of u, v.
  bool odometry = false;
  // A range_covariance (sigma^2 on the diagonal, 0.3 sigma^2 between
  // consecutive ranges) instead of the sigmas.
  bool covariance = false;
  // Each measurement given this many times in a row.
  int repeat = 1;
  unsigned seed = 5;
};

struct Instance {
  json doc;
  Pose2 truth;
  // A point in frame {2} near robot 2's positions: answers are compared by
  // where they put it, which is what the ranges determine (far from the
  // origin, a heading error of e moves the origin by e * |offset2|).
  Eigen::Vector2d anchor = Eigen::Vector2d::Zero();
};

const Pose2 kTruth{1.2, -0.9, 2.1};

Instance MakeInstance(const Spec& spec) {
  std::mt19937 rng(spec.seed);
  std::uniform_real_distribution<double> box(-5.0, 5.0);
  const double k = spec.scale;
  const Pose2 local{k * kTruth.x, k * kTruth.y, kTruth.theta};
  Instance inst;
  const Eigen::Vector2d p =
      local.translation() + spec.offset1 - local.rotation() * spec.offset2;
  inst.truth = Pose2{p.x(), p.y(), kTruth.theta};
  std::vector<Eigen::Vector2d> us, vs;
  std::vector<double> ranges;
  for (int i = 0; i < spec.n; ++i) {
    const Eigen::Vector2d u0 = k * testing::DrawVector2(box, rng);
    const Eigen::Vector2d v0 = k * testing::DrawVector2(box, rng);
    const double d = (local.Transform(v0) - u0).norm();
    for (int r = 0; r < spec.repeat; ++r) {
      us.push_back(u0 + spec.offset1);
      vs.push_back(v0 + spec.offset2);
      ranges.push_back(d);
      inst.anchor += v0 + spec.offset2;
    }
  }
  const std::size_t n = us.size();
  inst.anchor /= static_cast<double>(n);
  const double sigma = k * spec.sigma;
  json ms = json::array();
  double heading1 = 0.0, heading2 = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    json m = {{"range", ranges[i]}};
    if (!spec.covariance) m["sigma"] = sigma;
    if (!spec.odometry) {
      m["u"] = {us[i].x(), us[i].y()};
      m["v"] = {vs[i].x(), vs[i].y()};
    } else {
      // Headings along the motion (kept when a measurement repeats).
      if (i > 0 && (us[i] - us[i - 1]).norm() > 0.0) {
        heading1 =
            std::atan2(us[i].y() - us[i - 1].y(), us[i].x() - us[i - 1].x());
      }
      if (i > 0 && (vs[i] - vs[i - 1]).norm() > 0.0) {
        heading2 =
            std::atan2(vs[i].y() - vs[i - 1].y(), vs[i].x() - vs[i - 1].x());
      }
      m["pose1"] = {us[i].x(), us[i].y(), heading1};
      m["pose2"] = {vs[i].x(), vs[i].y(), heading2};
      if (i > 0) {
        const double var = 0.004 * k * k;
        const json cov = {{var, 0.0, 0.0}, {0.0, var, 0.0}, {0.0, 0.0, 0.001}};
        m["odom1_cov"] = cov;
        m["odom2_cov"] = cov;
      }
    }
    ms.push_back(m);
  }
  inst.doc = {{"measurements", ms}};
  if (spec.covariance) {
    json rows = json::array();
    for (std::size_t i = 0; i < n; ++i) {
      json row = json::array();
      for (std::size_t j = 0; j < n; ++j) {
        const std::size_t gap = i > j ? i - j : j - i;
        row.push_back(gap == 0   ? sigma * sigma
                      : gap == 1 ? 0.3 * sigma * sigma
                                 : 0.0);
      }
      rows.push_back(row);
    }
    inst.doc["range_covariance"] = rows;
  }
  return inst;
}

json Plain() { return MakeInstance(Spec()).doc; }
json WithOdometry() {
  Spec spec;
  spec.odometry = true;
  return MakeInstance(spec).doc;
}
json WithCovariance() {
  Spec spec;
  spec.covariance = true;
  return MakeInstance(spec).doc;
}

// ---------------------------------------------------------------------------
// Editing documents.

// "/measurements/2/u/1" -> "measurements[2].u[1]".
std::string FieldPath(const std::string& pointer) {
  std::string out;
  std::stringstream in(pointer.substr(1));
  std::string token;
  while (std::getline(in, token, '/')) {
    const bool index =
        !token.empty() && token.find_first_not_of("0123456789") == token.npos;
    if (index) {
      out += "[" + token + "]";
    } else {
      out += (out.empty() ? "" : ".") + token;
    }
  }
  return out;
}

// The document with the value at `pointer` replaced by `value`.
std::string With(json doc, const std::string& pointer, const json& value) {
  doc[json::json_pointer(pointer)] = value;
  return doc.dump();
}

// The document with the raw text `token` (which need not be JSON, e.g.
// "NaN") at `pointer`.
std::string WithToken(json doc, const std::string& pointer,
                      const std::string& token) {
  const std::string sentinel = "123456789.125";
  doc[json::json_pointer(pointer)] = 123456789.125;
  std::string text = doc.dump();
  const std::size_t at = text.find(sentinel);
  EXPECT_NE(at, std::string::npos);
  EXPECT_EQ(text.find(sentinel, at + 1), std::string::npos);
  return text.replace(at, sentinel.size(), token);
}

std::string Without(json doc, const std::string& pointer) {
  const json::json_pointer ptr(pointer);
  doc[ptr.parent_pointer()].erase(ptr.back());
  return doc.dump();
}

// Inserts `text` right after the opening brace of measurements[i] (raw, so
// duplicate keys can be made).
std::string InsertInMeasurement(const json& doc, int i,
                                const std::string& text) {
  std::string s = doc.dump();
  std::size_t at = s.find("\"measurements\":[") + 16;
  for (int k = 0; k <= i; ++k) at = s.find('{', at) + 1;
  return s.insert(at, text);
}

// ---------------------------------------------------------------------------
// The table.

enum class Expect { kError, kAnswer, kUnobservable };

struct Case {
  std::string name;
  std::string input;
  Expect expect = Expect::kError;
  // kError and kUnobservable: every part must be in the message.
  std::vector<std::string> parts;
  // kError: the reader finds it (else ToEstimationProblem or Estimate does).
  bool by_reader = true;
  // kAnswer: the truth and the tolerances of the comparison at the anchor.
  Pose2 truth;
  Eigen::Vector2d anchor = Eigen::Vector2d::Zero();
  double tol_xy = 1e-6;
  double tol_theta = 1e-7;
  // kAnswer: the ranges' weights span more than a double's precision (one
  // sigma = 1e-12 among 0.05), so the covariance is checked against the
  // inverse of J^T W J computed here by an SVD of the whitened Jacobian at
  // the truth, and it is positive semidefinite only to rounding (its
  // smallest eigenvalue, the precise range's 1e-25 m^2, is below the 3 x 3
  // matrix's rounding of 1e-19).
  bool precise_range = false;
};

Case Error(const std::string& name, const std::string& input,
           std::vector<std::string> parts, bool by_reader = true) {
  Case c;
  c.name = name;
  c.input = input;
  c.parts = std::move(parts);
  c.by_reader = by_reader;
  return c;
}

Case Answer(const std::string& name, const Instance& inst, double tol_xy = 1e-6,
            double tol_theta = 1e-7) {
  Case c;
  c.name = name;
  c.input = inst.doc.dump();
  c.expect = Expect::kAnswer;
  c.truth = inst.truth;
  c.anchor = inst.anchor;
  c.tol_xy = tol_xy;
  c.tol_theta = tol_theta;
  return c;
}

Case Unobservable(const std::string& name, const std::string& input,
                  std::vector<std::string> parts) {
  Case c = Error(name, input, std::move(parts), /*by_reader=*/false);
  c.expect = Expect::kUnobservable;
  return c;
}

const char* const kNonFinite[] = {"NaN",       "nan",   "-NaN",  "Infinity",
                                  "-Infinity", "inf",   "1e999", "-1e999",
                                  "1e309",     "1E+400"};

// "1e999", "-1e999", ...: JSON numbers out of range of a double.
bool IsOverflow(const std::string& token) {
  const std::size_t digit = token[0] == '-' ? 1 : 0;
  return std::isdigit(static_cast<unsigned char>(token[digit])) != 0;
}

// NaN / Inf (not JSON: the reader rejects the token) and numbers that
// overflow a double, in every numeric field.
void AddNonFinite(std::vector<Case>* cases) {
  struct Target {
    json doc;
    std::string pointer;
  };
  std::vector<Target> targets;
  for (const char* p : {"/measurements/2/u/0", "/measurements/3/u/1",
                        "/measurements/0/v/0", "/measurements/7/v/1",
                        "/measurements/4/range", "/measurements/5/sigma"}) {
    targets.push_back({Plain(), p});
  }
  for (const char* p :
       {"/measurements/0/pose1/0", "/measurements/2/pose1/2",
        "/measurements/3/pose2/1", "/measurements/6/pose2/2",
        "/measurements/1/odom1_cov/0/0", "/measurements/4/odom1_cov/1/2",
        "/measurements/7/odom2_cov/2/2", "/measurements/5/odom2_cov/2/0"}) {
    targets.push_back({WithOdometry(), p});
  }
  for (const char* p : {"/range_covariance/0/0", "/range_covariance/3/4",
                        "/range_covariance/7/7"}) {
    targets.push_back({WithCovariance(), p});
  }
  for (const Target& t : targets) {
    for (const char* token : kNonFinite) {
      std::vector<std::string> parts = {"invalid JSON",
                                        "near " + FieldPath(t.pointer)};
      parts.push_back(IsOverflow(token) ? "overflow" : "JSON has no NaN");
      cases->push_back(Error(FieldPath(t.pointer) + " = " + token,
                             WithToken(t.doc, t.pointer, token), parts));
    }
  }
}

// Zero, negative, tiny and huge ranges and sigmas; huge coordinates.
void AddOutOfRange(std::vector<Case>* cases) {
  const json doc = Plain();
  struct Value {
    const char* pointer;
    const char* token;
    std::vector<std::string> parts;  // the first names the field.
  };
  const std::string finite = "must be finite and > 0";
  const std::string bounds = "must be between 1e-15 and 1e+15 m";
  const std::string range = "measurements[2].range: ";
  const std::string sigma = "measurements[6].sigma: ";
  const std::vector<Value> values = {
      {"/measurements/2/range", "0", {range + finite, "(got 0)"}},
      {"/measurements/2/range", "-0.0", {range + finite, "(got -0)"}},
      {"/measurements/2/range", "-1.5", {range + finite, "(got -1.5)"}},
      // Underflows to 0.
      {"/measurements/2/range", "1e-400", {range + finite, "(got 0)"}},
      {"/measurements/2/range",
       "1e-16",
       {range + bounds, "(got 1e-16)", "check the units"}},
      {"/measurements/2/range", "2e15", {range + bounds, "(got 2e+15)"}},
      {"/measurements/2/range",
       "1.7976931348623157e308",
       {range + bounds, "(got 1.7976931348623157e+308)"}},
      {"/measurements/6/sigma", "0", {sigma + finite, "(got 0)"}},
      {"/measurements/6/sigma", "-0.1", {sigma + finite, "(got -0.1)"}},
      {"/measurements/6/sigma", "-1e-12", {sigma + finite, "(got -1e-12)"}},
      {"/measurements/6/sigma", "1e-16", {sigma + bounds, "(got 1e-16)"}},
      {"/measurements/6/sigma", "1e-200", {sigma + bounds, "(got 1e-200)"}},
      {"/measurements/6/sigma", "1e-320", {sigma + bounds, "e-321)"}},
      {"/measurements/6/sigma", "1e16", {sigma + bounds, "(got 1e+16)"}},
      {"/measurements/1/u/0",
       "1e16",
       {"measurements[1].u: each coordinate must be at most 1e+15 m",
        "(got [1e+16, "}},
      {"/measurements/1/v/1",
       "-3e300",
       {"measurements[1].v: each coordinate must be at most 1e+15 m",
        ", -3e+300])"}},
  };
  for (const Value& v : values) {
    cases->push_back(Error(FieldPath(v.pointer) + " = " + v.token,
                           WithToken(doc, v.pointer, v.token), v.parts));
  }
}

// Too few measurements.
void AddTooFew(std::vector<Case>* cases) {
  for (int n = 0; n < 3; ++n) {
    json doc = Plain();
    doc["measurements"].erase(doc["measurements"].begin() + n,
                              doc["measurements"].end());
    cases->push_back(Error("N = " + std::to_string(n), doc.dump(),
                           {"measurements: got " + std::to_string(n) +
                            " measurements, need at least 3"}));
    // The same with a matching range_covariance.
    json cov = WithCovariance();
    cov["measurements"].erase(cov["measurements"].begin() + n,
                              cov["measurements"].end());
    cov["range_covariance"] = json::array();
    for (int i = 0; i < n; ++i) {
      json row = json::array();
      for (int j = 0; j < n; ++j) row.push_back(i == j ? 0.0025 : 0.0);
      cov["range_covariance"].push_back(row);
    }
    cases->push_back(Error("N = " + std::to_string(n) + " with covariance",
                           cov.dump(), {"measurements: got", "at least 3"}));
  }
}

// A range covariance of the wrong size or type, not symmetric, indefinite,
// too large.
void AddBadRangeCovariance(std::vector<Case>* cases) {
  const json doc = WithCovariance();  // N = 8.
  auto diagonal = [](int n, double var) {
    json rows = json::array();
    for (int i = 0; i < n; ++i) {
      json row = json::array();
      for (int j = 0; j < n; ++j) row.push_back(i == j ? var : 0.0);
      rows.push_back(row);
    }
    return rows;
  };
  const std::string rc = "/range_covariance";
  cases->push_back(Error("range_covariance 7 x 7",
                         With(doc, rc, diagonal(7, 1)),
                         {"range_covariance is 7 x 7, expected 8 x 8"}));
  cases->push_back(Error("range_covariance 9 x 9",
                         With(doc, rc, diagonal(9, 1)),
                         {"range_covariance is 9 x 9, expected 8 x 8"}));
  cases->push_back(Error("range_covariance empty", With(doc, rc, json::array()),
                         {"range_covariance is 0 x 0, expected 8 x 8"}));
  cases->push_back(Error("range_covariance [[]]",
                         With(doc, rc, json::array({json::array()})),
                         {"range_covariance is 1 x 0, expected 8 x 8"}));
  json ragged = diagonal(8, 0.0025);
  ragged[5].erase(7);
  cases->push_back(Error(
      "range_covariance ragged", With(doc, rc, ragged),
      {"range_covariance[5]: has 7 entries", "range_covariance[0] has 8"}));
  cases->push_back(Error("range_covariance 8 x 9",
                         With(doc, rc,
                              [&] {
                                json r = diagonal(8, 0.0025);
                                for (json& row : r) row.push_back(0.0);
                                return r;
                              }()),
                         {"range_covariance is 8 x 9, expected 8 x 8"}));
  cases->push_back(
      Error("range_covariance not symmetric", With(doc, rc + "/2/5", 0.001),
            {"range_covariance is not symmetric", "[2][5]", "[5][2]"}));
  json indefinite = diagonal(8, 0.0025);
  indefinite[1][2] = indefinite[2][1] = 0.005;
  cases->push_back(Error("range_covariance indefinite",
                         With(doc, rc, indefinite),
                         {"range_covariance is not positive definite"}));
  cases->push_back(Error("range_covariance zero variance",
                         With(doc, rc + "/4/4", 0.0),
                         {"range_covariance is not positive definite"}));
  cases->push_back(Error("range_covariance negative variance",
                         With(doc, rc + "/4/4", -0.0025),
                         {"range_covariance is not positive definite"}));
  cases->push_back(Error("range_covariance negative definite",
                         With(doc, rc, diagonal(8, -1.0)),
                         {"range_covariance is not positive definite"}));
  cases->push_back(Error(
      "range_covariance variance 1e-40", With(doc, rc, diagonal(8, 1e-40)),
      {"range_covariance[0][0]: a variance must be between", "(got 1e-40)"}));
  cases->push_back(Error("range_covariance variance 1e40",
                         With(doc, rc + "/6/6", 1e40),
                         {"range_covariance[6][6]", "(got 1e+40)"}));
  // Types.
  cases->push_back(
      Error("range_covariance number", With(doc, rc, 0.0025),
            {"range_covariance: expected an N x N array", "got number"}));
  cases->push_back(Error("range_covariance object",
                         With(doc, rc, json::object()),
                         {"range_covariance: expected", "got object"}));
  cases->push_back(Error("range_covariance null", With(doc, rc, nullptr),
                         {"range_covariance: expected", "got null"}));
  cases->push_back(Error("range_covariance string", With(doc, rc, "diag"),
                         {"range_covariance: expected", "got string"}));
  cases->push_back(Error(
      "range_covariance row number", With(doc, rc + "/3", 0.0025),
      {"range_covariance[3]: expected an array of numbers", "got number"}));
  cases->push_back(Error("range_covariance row object",
                         With(doc, rc + "/3", json::object()),
                         {"range_covariance[3]", "got object"}));
  cases->push_back(
      Error("range_covariance entry string", With(doc, rc + "/3/1", "0"),
            {"range_covariance[3][1]: expected a number", "got string"}));
  cases->push_back(
      Error("range_covariance entry null", With(doc, rc + "/0/0", nullptr),
            {"range_covariance[0][0]: expected a number", "got null"}));
  cases->push_back(
      Error("range_covariance entry array",
            With(doc, rc + "/2/2", json::array({0.0025})),
            {"range_covariance[2][2]: expected a number", "got array"}));
  cases->push_back(Error("range_covariance entry bool",
                         With(doc, rc + "/2/2", true),
                         {"range_covariance[2][2]", "got boolean"}));
  // Too large to solve with (dense, O(N^3)): refused as soon as it is seen.
  std::string many_rows = "{\"range_covariance\": [";
  for (std::size_t r = 0; r <= kMaxRangeCovarianceSize; ++r) {
    many_rows += r == 0 ? "[0]" : ",[0]";
  }
  many_rows += "], \"measurements\": []}";
  cases->push_back(
      Error("range_covariance 2001 rows", many_rows,
            {"range_covariance: more than 2000 rows", "\"sigma\""}));
  std::string long_row = "{\"range_covariance\": [[0";
  for (std::size_t c = 0; c < kMaxRangeCovarianceSize; ++c) long_row += ",0";
  long_row += "]], \"measurements\": []}";
  cases->push_back(Error("range_covariance row of 2001", long_row,
                         {"range_covariance[0]: more than 2000 entries"}));
}

// Odometry poses and increment covariances.
void AddBadOdometry(std::vector<Case>* cases) {
  const json doc = WithOdometry();
  const json good_cov = doc["measurements"][1]["odom1_cov"];
  auto cov_with = [&](int r, int c, double value, bool symmetric) {
    json cov = good_cov;
    cov[r][c] = value;
    if (symmetric) cov[c][r] = value;
    return cov;
  };
  const std::string m3 = "/measurements/3";
  cases->push_back(
      Error("odom1_cov not symmetric",
            With(doc, m3 + "/odom1_cov", cov_with(0, 2, 1e-3, false)),
            {"measurements[3].odom1_cov is not symmetric", "[0][2]"}));
  cases->push_back(
      Error("odom2_cov indefinite",
            With(doc, m3 + "/odom2_cov", cov_with(0, 1, 0.01, true)),
            {"measurements[3].odom2_cov is not positive "
             "semi-definite"}));
  cases->push_back(
      Error("odom1_cov negative variance",
            With(doc, m3 + "/odom1_cov", cov_with(2, 2, -1e-3, true)),
            {"measurements[3].odom1_cov is not positive "
             "semi-definite"}));
  cases->push_back(
      Error("odom1_cov variance 1e-300",
            With(doc, m3 + "/odom1_cov", cov_with(1, 1, 1e-300, true)),
            {"measurements[3].odom1_cov[1][1]: a variance must be "
             "between",
             "(got 1e-300)", "give no odom1_cov or odom2_cov"}));
  cases->push_back(
      Error("odom2_cov variance 1e300",
            With(doc, m3 + "/odom2_cov", cov_with(2, 2, 1e300, true)),
            {"measurements[3].odom2_cov[2][2]", "(got 1e+300)"}));
  // Positive semi-definite is read, but the refinement needs it definite.
  cases->push_back(
      Error("odom2_cov singular",
            With(doc, m3 + "/odom2_cov", cov_with(2, 2, 0.0, true)),
            {"measurements[3].odom2_cov", "positive definite"},
            /*by_reader=*/false));
  cases->push_back(Error(
      "odom1_cov 2 x 3",
      With(doc, m3 + "/odom1_cov", json::array({good_cov[0], good_cov[1]})),
      {"measurements[3].odom1_cov: expected a 3 x 3", "got 2 rows"}));
  cases->push_back(Error(
      "odom1_cov 3 x 2", With(doc, m3 + "/odom1_cov/1", json::array({0, 0})),
      {"measurements[3].odom1_cov[1]: expected 3 numbers", "got 2"}));
  cases->push_back(
      Error("odom1_cov 4 x 4",
            With(doc, m3 + "/odom1_cov",
                 json::array(
                     {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}})),
            {"measurements[3].odom1_cov", "got 4 rows"}));
  cases->push_back(Error(
      "odom2_cov flat",
      With(doc, m3 + "/odom2_cov", json::array({1, 0, 0, 0, 1, 0, 0, 0, 1})),
      {"measurements[3].odom2_cov", "got 9 rows"}));
  cases->push_back(Error("odom1_cov string", With(doc, m3 + "/odom1_cov", "I"),
                         {"measurements[3].odom1_cov", "got string"}));
  cases->push_back(Error("odom1_cov on the first measurement",
                         With(doc, "/measurements/0/odom1_cov", good_cov),
                         {"measurements[0].odom1_cov", "first measurement"}));
  cases->push_back(Error("no pose2 and no v",
                         Without(doc, "/measurements/4/pose2"),
                         {"measurements[4]: missing field \"v\"", "pose2"}));
  {
    // measurements[3] has v but no pose2: the increment to it is undefined.
    json d = doc;
    d["measurements"][3]["v"] = {d["measurements"][3]["pose2"][0],
                                 d["measurements"][3]["pose2"][1]};
    d["measurements"][3].erase("pose2");
    cases->push_back(Error("odom2_cov without pose2", d.dump(),
                           {"measurements[3].odom2_cov needs \"pose2\" on "
                            "measurements[3]"}));
  }
  cases->push_back(
      Error("pose1 with 2 numbers",
            With(doc, "/measurements/5/pose1", json::array({1, 2})),
            {"measurements[5].pose1: expected 3 numbers", "got 2"}));
  cases->push_back(
      Error("pose2 theta string", With(doc, "/measurements/5/pose2/2", "0"),
            {"measurements[5].pose2[2]: expected a number", "got string"}));
  {
    json d = doc;
    d["measurements"][2]["u"] = {0.0, 0.0};
    cases->push_back(Error("pose1 disagrees with u", d.dump(),
                           {"measurements[2].pose1", "disagrees with u"}));
  }
  // Partial odometry: found when the estimation problem is made.
  cases->push_back(Error("odom2_cov missing", Without(doc, m3 + "/odom2_cov"),
                         {"measurements[3].odom2_cov: missing",
                          "measurements[1].odom1_cov was given"},
                         /*by_reader=*/false));
  {
    json d = Plain();
    d["measurements"][3]["pose2"] = {d["measurements"][3]["v"][0],
                                     d["measurements"][3]["v"][1], 0.0};
    d["measurements"][2]["pose2"] = {d["measurements"][2]["v"][0],
                                     d["measurements"][2]["v"][1], 0.0};
    d["measurements"][3]["odom2_cov"] = good_cov;
    cases->push_back(Error("a single odom2_cov", d.dump(),
                           {"measurements[0].pose1: missing",
                            "measurements[3].odom2_cov was given"},
                           /*by_reader=*/false));
  }
}

// Wrong JSON types in every field, and wrong shapes.
void AddWrongTypes(std::vector<Case>* cases) {
  const json doc = Plain();
  struct Value {
    json value;
    const char* got;
  };
  const std::vector<Value> scalars = {{"1.5", "got string"},
                                      {nullptr, "got null"},
                                      {true, "got boolean"},
                                      {json::object(), "got object"}};
  for (const char* p : {"/measurements/2/range", "/measurements/2/sigma",
                        "/measurements/2/u/0", "/measurements/2/v/1"}) {
    for (const Value& v : scalars) {
      cases->push_back(Error(FieldPath(p) + " = " + v.value.dump(),
                             With(doc, p, v.value),
                             {FieldPath(p) + ": expected a number", v.got}));
    }
    if (std::string(p).find("/u/") == std::string::npos &&
        std::string(p).find("/v/") == std::string::npos) {
      cases->push_back(
          Error(FieldPath(p) + " = [2.0]", With(doc, p, json::array({2.0})),
                {FieldPath(p) + ": expected a number", "got array"}));
    }
  }
  for (const char* p : {"/measurements/4/u", "/measurements/4/v"}) {
    const std::string f = FieldPath(p);
    cases->push_back(
        Error(f + " = 3", With(doc, p, 3.0),
              {f + ": expected an array of 2 numbers", "got number"}));
    cases->push_back(Error(f + " = \"0,0\"", With(doc, p, "0,0"),
                           {f + ": expected an array", "got string"}));
    cases->push_back(Error(f + " = null", With(doc, p, nullptr),
                           {f + ": expected an array", "got null"}));
    cases->push_back(Error(f + " = {}", With(doc, p, json::object()),
                           {f + ": expected an array", "got object"}));
    cases->push_back(Error(f + " = []", With(doc, p, json::array()),
                           {f + ": expected 2 numbers", "got 0"}));
    cases->push_back(Error(f + " = [1]", With(doc, p, json::array({1.0})),
                           {f + ": expected 2 numbers", "got 1"}));
    cases->push_back(Error(f + " = [1, 2, 3]",
                           With(doc, p, json::array({1.0, 2.0, 3.0})),
                           {f + ": expected 2 numbers", "got 3"}));
    cases->push_back(Error(f + " = [[1, 2]]",
                           With(doc, p, json::array({json::array({1, 2})})),
                           {f + ": expected 2 numbers", "got 1"}));
    cases->push_back(
        Error(f + " = [[1], [2]]",
              With(doc, p, json::array({json::array({1}), json::array({2})})),
              {f + "[0]: expected a number", "got array"}));
    cases->push_back(Error(f + " = {x, y}",
                           With(doc, p, json{{"x", 1.0}, {"y", 2.0}}),
                           {f + ": expected an array", "got object"}));
  }
  json d = doc;
  d["measurements"][3] = 5;
  cases->push_back(
      Error("measurements[3] = 5", d.dump(),
            {"measurements[3]: expected an object", "got number"}));
  d["measurements"][3] = json::array({0, 0, 0, 0, 1.5, 0.05});
  cases->push_back(Error("measurements[3] = array", d.dump(),
                         {"measurements[3]: expected an object", "got array"}));
  d["measurements"][3] = nullptr;
  cases->push_back(Error("measurements[3] = null", d.dump(),
                         {"measurements[3]: expected an object", "got null"}));
  d["measurements"][3] = "m";
  cases->push_back(
      Error("measurements[3] = string", d.dump(),
            {"measurements[3]: expected an object", "got string"}));
  cases->push_back(Error("measurements = {}",
                         With(doc, "/measurements", json::object()),
                         {"measurements: expected an array", "got object"}));
  cases->push_back(Error("measurements = 8", With(doc, "/measurements", 8),
                         {"measurements: expected an array", "got number"}));
  cases->push_back(Error("measurements = null",
                         With(doc, "/measurements", nullptr),
                         {"measurements: expected an array", "got null"}));
  cases->push_back(Error("top level array", json::array({doc}).dump(),
                         {"top level: expected an object", "got array"}));
  cases->push_back(Error("top level number", "3.5",
                         {"top level: expected an object", "got number"}));
  cases->push_back(Error("top level string", "\"measurements\"",
                         {"top level: expected an object", "got string"}));
  cases->push_back(Error("top level null", "null",
                         {"top level: expected an object", "got null"}));
  cases->push_back(Error("top level true", "true",
                         {"top level: expected an object", "got boolean"}));
  cases->push_back(
      Error("no measurements", "{}", {"missing field \"measurements\""}));
  for (const char* field : {"u", "v", "range", "sigma"}) {
    const std::string p = std::string("/measurements/6/") + field;
    cases->push_back(Error(
        std::string("missing ") + field, Without(doc, p),
        {"measurements[6]: missing field \"" + std::string(field) + "\""}));
  }
}

// Unknown and duplicate fields.
void AddUnknownFields(std::vector<Case>* cases) {
  const json doc = Plain();
  for (const char* key : {"sigm", "sigma ", "Sigma", "U", "rnage", "odom_cov",
                          "pose", "pose3", "", "range_covariance"}) {
    json d = doc;
    d["measurements"][5][key] = 0.05;
    cases->push_back(
        Error(std::string("unknown field \"") + key + "\"", d.dump(),
              {std::string("measurements[5]: unknown field \"") + key + "\"",
               "allowed: u, v, range, sigma"}));
  }
  for (const char* key :
       {"measurement", "options", "Range_Covariance", "sigma", "version"}) {
    json d = doc;
    d[key] = json::object();
    cases->push_back(
        Error(std::string("unknown top-level \"") + key + "\"", d.dump(),
              {std::string("unknown top-level field \"") + key + "\"",
               "allowed: measurements, range_covariance"}));
  }
  // An unknown field with a large value is refused at its name, before the
  // value is read (nothing is stored).
  std::string big = "{\"optionz\": [" + std::string(1, '0');
  for (int i = 0; i < 2000000; ++i) big += ",0";
  big += "], \"measurements\": []}";
  cases->push_back(Error("unknown field with 2e6 values", big,
                         {"unknown top-level field \"optionz\""}));
  // A field name that is not valid UTF-8 is reported as such.
  cases->push_back(
      Error("unknown field, Latin-1",
            InsertInMeasurement(doc, 2, "\"sigm\xe4\": 1, "),
            {"not valid UTF-8", "byte 0xE4", "near measurements[2]"}));
  // Duplicates (nlohmann::json would keep the last one silently).
  cases->push_back(Error("duplicate range",
                         InsertInMeasurement(doc, 4, "\"range\": 9.0, "),
                         {"measurements[4]: duplicate field \"range\""}));
  cases->push_back(Error("duplicate u",
                         InsertInMeasurement(doc, 0, "\"u\": [1, 1], "),
                         {"measurements[0]: duplicate field \"u\""}));
  std::string twice = doc.dump();
  twice.insert(1, "\"measurements\": [], ");
  cases->push_back(Error("duplicate measurements", twice,
                         {"top level: duplicate field \"measurements\""}));
}

// Empty, truncated, not UTF-8, not JSON, nested too deep, too large.
void AddBadText(std::vector<Case>* cases) {
  const std::string good = Plain().dump();
  cases->push_back(Error("empty", "", {"input is empty"}));
  cases->push_back(Error("blank", " \n\t\r\n ", {"input is empty"}));
  cases->push_back(Error("NUL bytes", std::string(4, '\0'), {"invalid JSON"}));
  cases->push_back(
      Error("binary", std::string("\x01\x02\x7f\x00", 4), {"invalid JSON"}));
  struct Cut {
    const char* after;  // truncate right after the first occurrence.
    const char* where;  // the path in the message.
  };
  for (const Cut& cut :
       {Cut{"{", ""}, Cut{"\"measurem", ""},
        Cut{"\"measurements\":", "measurements"},
        Cut{"\"measurements\":[", "measurements[0]"},
        Cut{"\"range\":", "measurements[0].range"},
        Cut{"\"range\":", "measurements[0].range"},
        Cut{"\"u\":[", "measurements[0].u[0]"}, Cut{"\"u\":[-", "].u[0]"},
        Cut{"},{", "measurements[1]"},
        // The first "]}" closes measurements[0].v.
        Cut{"]}", "measurements[1]"}}) {
    const std::size_t at = good.find(cut.after);
    ASSERT_NE(at, std::string::npos) << cut.after;
    std::vector<std::string> parts = {"invalid JSON"};
    if (*cut.where) parts.push_back(cut.where);
    cases->push_back(Error(std::string("truncated after ") + cut.after,
                           good.substr(0, at + std::strlen(cut.after)), parts));
  }
  {
    const std::size_t at = good.find("\"range\":") + 9;  // one digit in.
    cases->push_back(Error("truncated in a number", good.substr(0, at),
                           {"invalid JSON", "near measurements[0].range"}));
  }
  cases->push_back(Error("truncated last brace",
                         good.substr(0, good.size() - 1),
                         {"invalid JSON", "near measurements"}));
  cases->push_back(Error("trailing garbage", good + "x", {"invalid JSON"}));
  cases->push_back(Error("two documents", good + good, {"invalid JSON"}));
  cases->push_back(
      Error("trailing comma", "{\"measurements\": [], }", {"invalid JSON"}));
  cases->push_back(
      Error("comment", "{\"measurements\": [] // none\n}", {"invalid JSON"}));
  cases->push_back(
      Error("single quotes", "{'measurements': []}", {"invalid JSON"}));
  // Not UTF-8: the message gives the byte offset of the first bad byte.
  struct Bytes {
    const char* name;
    std::string text;
    std::string where;
  };
  auto insert = [&](const char* after, const std::string& bytes) {
    std::string s = good;
    return s.insert(s.find(after) + std::strlen(after), bytes);
  };
  const std::vector<Bytes> bad = {
      {"0xFF in a string", "{\"measurements\": \"\xff\"}", "measurements"},
      {"0xFF between values", insert("\"range\":", "\xff"),
       "measurements[0].range"},
      {"Latin-1 in a key", "{\"measurem\xe9nts\": []}", ""},
      {"overlong '/'", "{\"a\xc0\xaf\": 1}", ""},
      {"UTF-16 surrogate", "{\"\xed\xa0\x80\": 1}", ""},
      {"cut 3-byte character", insert("\"range\":", "\"1\xe2\x82\""),
       "measurements[0].range"},
      {"lone continuation byte", "\x80" + good, ""},
      {"UTF-16LE byte order mark", std::string("\xff\xfe{\0}\0", 6), ""},
      {"0xF5", insert("\"u\":[", "\xf5"), "measurements[0].u[0]"},
      {"at the very end", good + "\xc3", ""},
  };
  for (const Bytes& b : bad) {
    const std::size_t offset = [&] {
      for (std::size_t i = 0; i < b.text.size(); ++i) {
        const unsigned char c = static_cast<unsigned char>(b.text[i]);
        if (c >= 0x80) {
          // The first non-ASCII byte is the bad one in every case here.
          return i;
        }
      }
      return std::string::npos;
    }();
    ASSERT_NE(offset, std::string::npos) << b.name;
    std::vector<std::string> parts = {
        "not valid UTF-8", "at byte offset " + std::to_string(offset) + " "};
    if (!b.where.empty()) parts.push_back("near " + b.where);
    cases->push_back(Error(std::string("not UTF-8: ") + b.name, b.text, parts));
  }
  // Valid UTF-8 that is not ASCII is fine in strings (here a bad type).
  cases->push_back(
      Error("UTF-8 in a string value",
            With(Plain(), "/measurements/1/range", "1,5\xc2\xa0m"),
            {"measurements[1].range: expected a number", "got string"}));
  // Deep nesting never overflows the stack.
  const std::string deep(100000, '[');
  cases->push_back(Error("deep top level", deep, {"top level", "got array"}));
  cases->push_back(Error("deep in measurements", "{\"measurements\": " + deep,
                         {"nested deeper than"}));
  cases->push_back(Error("deep in a field",
                         "{\"measurements\": [{\"u\": " + deep,
                         {"nested deeper than", "measurements[0].u"}));
  cases->push_back(Error("deep objects",
                         "{\"measurements\": [{\"u\": " +
                             [] {
                               std::string s;
                               for (int i = 0; i < 100000; ++i) s += "{\"a\":";
                               return s;
                             }(),
                         {"nested deeper than", "measurements[0].u"}));
  cases->push_back(
      Error("deep in range_covariance", "{\"range_covariance\": [[" + deep,
            {"range_covariance[0][0]: expected a number", "got array"}));
  cases->push_back(Error("deep in an unknown field", "{\"x\": " + deep,
                         {"unknown top-level field \"x\""}));
  // Wide values inside a measurement are refused early, not stored.
  std::string wide = "{\"measurements\": [{\"u\": [0";
  for (int i = 0; i < 1000000; ++i) wide += ",0";
  wide += "]}]}";
  cases->push_back(
      Error("u with 1e6 numbers", wide, {"measurements[0].u: too large"}));
  cases->push_back(
      Error("range as a 1 MB string",
            With(Plain(), "/measurements/0/range", std::string(1 << 20, '7')),
            {"measurements[0].range: expected a number", "got string"}));
}

// Duplicate measurements and extreme but valid values: correct answers.
void AddValidExtremes(std::vector<Case>* cases) {
  cases->push_back(Answer("plain", MakeInstance(Spec())));
  {
    Spec spec;
    spec.covariance = true;
    cases->push_back(Answer("range_covariance", MakeInstance(spec)));
  }
  {
    Spec spec;
    spec.odometry = true;
    cases->push_back(Answer("odometry", MakeInstance(spec), 1e-5, 1e-6));
  }
  {
    Spec spec;
    spec.repeat = 2;
    cases->push_back(Answer("every measurement twice", MakeInstance(spec)));
  }
  {
    Spec spec;
    spec.repeat = 3;
    spec.covariance = true;
    cases->push_back(Answer("every measurement 3 times, range_covariance",
                            MakeInstance(spec)));
  }
  {
    Spec spec;
    spec.repeat = 2;
    spec.odometry = true;
    cases->push_back(
        Answer("every measurement twice, odometry (zero "
               "increments)",
               MakeInstance(spec), 1e-5, 1e-6));
  }
  {
    // The same measurement many times plus enough distinct ones.
    Instance inst = MakeInstance(Spec());
    json& ms = inst.doc["measurements"];
    for (int k = 0; k < 20; ++k) ms.push_back(ms[2]);
    cases->push_back(Answer("one measurement 21 times", inst));
  }
  {
    // Only copies of one measurement: the rotation is undetermined.
    json d = Plain();
    json& ms = d["measurements"];
    ms = json::array({ms[1], ms[1], ms[1], ms[1]});
    cases->push_back(Unobservable("four copies of one measurement", d.dump(),
                                  {"all u coincide"}));
  }
  {
    // sigma = 1e-12 m: the weights are 1e24, far from overflowing (that
    // needs sigma < 1e-154, where sigma^2 is no longer a normal double;
    // validation refuses anything below kMinLength = 1e-15). Noise-free
    // ranges are exact to ~1e-16 m, i.e. 1e-4 sigma, so the answer is the
    // truth to ~1e-15.
    Spec spec;
    spec.sigma = 1e-12;
    cases->push_back(Answer("sigma = 1e-12", MakeInstance(spec), 1e-9, 1e-9));
    spec.sigma = 1e-15;
    cases->push_back(Answer("sigma = 1e-15 (the smallest allowed)",
                            MakeInstance(spec), 1e-9, 1e-9));
    spec.sigma = 1e-12;
    spec.covariance = true;
    cases->push_back(
        Answer("range_covariance 1e-24", MakeInstance(spec), 1e-9, 1e-9));
  }
  {
    // One very precise range among ordinary ones.
    Instance inst = MakeInstance(Spec());
    inst.doc["measurements"][3]["sigma"] = 1e-4;
    cases->push_back(Answer("one sigma = 1e-4, the others 0.05", inst));
    inst.doc["measurements"][3]["sigma"] = 1e-12;
    Case c = Answer("one sigma = 1e-12, the others 0.05", inst);
    // Weights spanning 2.5e21: the SD-WLS data matrix, the classification
    // of its stationary points and the observability check use the relative
    // sigma floor (core/sigma_floor.h); the refinement and the covariance
    // keep the true sigmas (docs/pipeline.md, "Precise ranges").
    c.precise_range = true;
    cases->push_back(c);
  }
  {
    Spec spec;
    spec.scale = 1e-3;  // a 1 cm scene, sigma 50 um.
    cases->push_back(
        Answer("millimetre scene", MakeInstance(spec), 1e-9, 1e-7));
    spec.scale = 1e4;  // a 100 km scene, sigma 500 m.
    cases->push_back(Answer("100 km scene", MakeInstance(spec), 1e-2, 1e-7));
  }
  // Frames far from the data: coordinates of 1e3 ... 1e7 m with a
  // consistent pose (e.g. UTM coordinates), frames at the data otherwise.
  for (double far : {1e3, 1e5, 1e7}) {
    for (bool odometry : {false, true}) {
      Spec spec;
      spec.offset1 = Eigen::Vector2d(far, -0.6 * far);
      spec.offset2 = Eigen::Vector2d(-0.8 * far, 0.5 * far);
      spec.odometry = odometry;
      char name[64];
      std::snprintf(name, sizeof(name), "coordinates of %g m%s", far,
                    odometry ? ", odometry" : "");
      // The inputs are rounded to a double's resolution at `far` (1.9e-9 m
      // at 1e7), so the positions are only that exact.
      // The observability check and the fallback covariance are computed
      // about robot 2's mean position, so the lever arm |offset2| does not
      // make them ill-conditioned.
      cases->push_back(
          Answer(name, MakeInstance(spec), 1e-6 + 1e-14 * far, 1e-9));
    }
  }
}

std::vector<Case> AllCases() {
  std::vector<Case> cases;
  AddNonFinite(&cases);
  AddOutOfRange(&cases);
  AddTooFew(&cases);
  AddBadRangeCovariance(&cases);
  AddBadOdometry(&cases);
  AddWrongTypes(&cases);
  AddUnknownFields(&cases);
  AddBadText(&cases);
  AddValidExtremes(&cases);
  return cases;
}

// ---------------------------------------------------------------------------
// Running a case.

// The message is valid UTF-8 iff nlohmann can dump it with the strict handler.
bool IsValidUtf8(const std::string& s) {
  try {
    (void)json(s).dump();
    return true;
  } catch (const json::exception&) {
    return false;
  }
}

// What the CLI does by default (rangepose_main.cc, --refine=ceres): read,
// make the estimation problem, Estimate with the default options, write.
struct Outcome {
  Status status;
  bool parsed = false;
  Problem problem;
  EstimateResult result;
  std::string json;  // the written report (ok or unobservable).
};

Outcome RunPipeline(const std::string& text) {
  Outcome out;
  out.status = ParseProblemJson(text, &out.problem);
  if (!out.status.ok()) return out;
  out.parsed = true;
  EstimationProblem estimation;
  out.status = ToEstimationProblem(out.problem, &estimation);
  if (!out.status.ok()) return out;
  out.result = Estimate(estimation, EstimatorOptions());
  out.status = out.result.status;
  const bool partial = out.status.code() == StatusCode::kUnobservable &&
                       !out.result.stages.empty();
  if (!out.status.ok() && !partial) return out;
  const Report report = EstimateReport(
      out.result, static_cast<int>(out.problem.measurements.size()));
  const Status written = ReportJson(report, &out.json);
  if (!written.ok()) out.status = written;
  return out;
}

void ExpectMessage(const Status& status,
                   const std::vector<std::string>& parts) {
  for (const std::string& part : parts) {
    EXPECT_NE(status.message().find(part), std::string::npos)
        << "message: " << status.message() << "\nmissing: " << part;
  }
  EXPECT_TRUE(IsValidUtf8(status.message())) << status.message();
  EXPECT_LE(status.message().size(), 600u);
}

// Where `pose` puts the point `anchor` of frame {2}, and its heading, against
// the truth.
void ExpectPose(const Case& c, const Pose2& pose) {
  const double position_error =
      (pose.Transform(c.anchor) - c.truth.Transform(c.anchor)).norm();
  const double heading_error = std::abs(WrapAngle(pose.theta - c.truth.theta));
  EXPECT_LE(position_error, c.tol_xy)
      << "pose " << pose.x << " " << pose.y << " " << pose.theta << " truth "
      << c.truth.x << " " << c.truth.y << " " << c.truth.theta;
  EXPECT_LE(heading_error, c.tol_theta);
  // The origin of {2} is then right up to the lever arm.
  EXPECT_LE((pose.translation() - c.truth.translation()).norm(),
            c.tol_xy + c.anchor.norm() * (heading_error + c.tol_theta));
}

void ExpectAnswer(const Case& c, const Outcome& out) {
  ASSERT_TRUE(out.status.ok()) << out.status.ToString();
  ExpectPose(c, out.result.pose);
  // The report is strict JSON with the same pose and a covariance that is
  // symmetric positive definite.
  const json doc = json::parse(out.json, nullptr, /*allow_exceptions=*/false);
  ASSERT_FALSE(doc.is_discarded()) << out.json;
  EXPECT_EQ(doc["status"], "ok");
  EXPECT_EQ(doc["pose"]["x"].get<double>(), out.result.pose.x);
  ASSERT_TRUE(out.result.has_covariance);
  const Eigen::Matrix3d& cov = out.result.covariance;
  EXPECT_TRUE(cov.allFinite());
  const Eigen::Vector3d eigenvalues =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvalues();
  if (!c.precise_range) {
    EXPECT_GT(eigenvalues(0), 0.0) << cov;
    return;
  }
  // (J^T W J)^-1 at the truth from an SVD of the whitened Jacobian (eq. 5:
  // dr/dp = n^T, dr/dtheta = n^T J C v, n = w / (|w| sigma)).
  const json doc_in = json::parse(c.input);
  const json& ms = doc_in["measurements"];
  Eigen::MatrixXd J(ms.size(), 3);
  Eigen::Index precise = 0;
  for (size_t i = 0; i < ms.size(); ++i) {
    const Eigen::Vector2d u(ms[i]["u"][0].get<double>(),
                            ms[i]["u"][1].get<double>());
    const Eigen::Vector2d v(ms[i]["v"][0].get<double>(),
                            ms[i]["v"][1].get<double>());
    const double sigma = ms[i]["sigma"].get<double>();
    if (sigma < ms[precise]["sigma"].get<double>()) precise = i;
    const Eigen::Vector2d Cv = c.truth.rotation() * v;
    const Eigen::Vector2d w = c.truth.translation() + Cv - u;
    const Eigen::Vector2d n = w / (w.norm() * sigma);
    J.row(i) << n.x(), n.y(), n.y() * Cv.x() - n.x() * Cv.y();
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(
      J, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::Matrix3d expected =
      svd.matrixV() *
      svd.singularValues().cwiseAbs2().cwiseInverse().asDiagonal() *
      svd.matrixV().transpose();
  EXPECT_LT((cov - expected).norm(), 1e-4 * expected.norm())
      << cov << "\nexpected\n"
      << expected;
  // Positive semidefinite to rounding, and the precise range's direction
  // known to about its sigma: with the floor's weights instead its variance
  // would be (5e-5)^2 / |g|^2, about 1e-6 of the largest.
  EXPECT_GT(eigenvalues(0), -1e-14 * eigenvalues(2)) << cov;
  const Eigen::Vector3d g = J.row(precise).transpose().normalized();
  EXPECT_LT(std::abs(g.dot(cov * g)), 1e-12 * eigenvalues(2)) << cov;
}

void RunCase(const Case& c) {
  const auto start = Clock::now();
  const Outcome out = RunPipeline(c.input);
  const double seconds = SecondsSince(start);
  if (std::getenv("RANGEPOSE_BAD_INPUT_PRINT") != nullptr) {
    std::printf("%-45s %s\n", c.name.c_str(), out.status.ToString().c_str());
  }
  // A hang guard, not a speed check (ctest's timeout would also catch it).
  EXPECT_LT(seconds, 60.0) << "took " << seconds << " s";
  switch (c.expect) {
    case Expect::kError:
      ASSERT_EQ(out.status.code(), StatusCode::kInvalidArgument)
          << out.status.ToString();
      EXPECT_EQ(out.parsed, !c.by_reader)
          << (out.parsed ? "found after the reader" : "found by the reader")
          << ": " << out.status.ToString();
      EXPECT_TRUE(out.parsed || out.problem.measurements.empty());
      ExpectMessage(out.status, c.parts);
      break;
    case Expect::kUnobservable:
      ASSERT_EQ(out.status.code(), StatusCode::kUnobservable)
          << out.status.ToString();
      ExpectMessage(out.status, c.parts);
      break;
    case Expect::kAnswer:
      ExpectAnswer(c, out);
      break;
  }
}

TEST(BadInput, EveryCase) {
  const std::vector<Case> cases = AllCases();
  const char* dump = std::getenv("RANGEPOSE_BAD_INPUT_DUMP");
  int errors = 0, answers = 0, dumped = 0;
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    if (dump != nullptr && c.expect != Expect::kError) {
      const std::string path =
          std::string(dump) + "/" + std::to_string(dumped++) + ".json";
      std::ofstream(path, std::ios::binary) << c.input;
      std::printf("%s: %s\n", path.c_str(), c.name.c_str());
    }
    RunCase(c);
    errors += c.expect == Expect::kError;
    answers += c.expect == Expect::kAnswer;
  }
  std::printf("[ bad input ] %zu cases: %d errors, %d answers\n", cases.size(),
              errors, answers);
}

// The library entry point sees values JSON cannot carry (NaN, Inf): the
// same validation names the field and the index.
TEST(BadInput, NonFiniteThroughTheLibrary) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  Spec spec;
  spec.odometry = true;
  Problem parsed;
  ASSERT_TRUE(ParseProblemJson(MakeInstance(spec).doc.dump(), &parsed).ok());
  EstimationProblem base;
  ASSERT_TRUE(ToEstimationProblem(parsed, &base).ok());
  ASSERT_TRUE(base.odometry.has_value());
  struct LibraryCase {
    const char* name;
    void (*corrupt)(EstimationProblem*, double);
    std::vector<std::string> parts;
  };
  const std::vector<LibraryCase> cases = {
      {"u.x",
       [](EstimationProblem* p, double x) { p->measurements[2].u.x() = x; },
       {"measurements[2].u: must be finite"}},
      {"v.y",
       [](EstimationProblem* p, double x) { p->measurements[5].v.y() = x; },
       {"measurements[5].v: must be finite"}},
      {"range",
       [](EstimationProblem* p, double x) { p->measurements[1].range = x; },
       {"measurements[1].range: must be finite and > 0"}},
      {"sigma",
       [](EstimationProblem* p, double x) { p->measurements[7].sigma = x; },
       {"measurements[7].sigma: must be finite and > 0"}},
      {"range_covariance",
       [](EstimationProblem* p, double x) {
         const Eigen::Index n =
             static_cast<Eigen::Index>(p->measurements.size());
         p->range_covariance = 0.0025 * Eigen::MatrixXd::Identity(n, n);
         (*p->range_covariance)(3, 4) = (*p->range_covariance)(4, 3) = x;
       },
       {"range_covariance[3][4] is not finite"}},
      // Odometry is validated by globalinit/odometry.cc (ValidateOdometryChain)
      // with its own wording: pose k of robot K is measurement k's poseK.
      {"pose1 theta",
       [](EstimationProblem* p, double x) {
         p->odometry->chains[0].poses[3].theta = x;
       },
       {"robot 1", "pose 3", "not finite"}},
      {"pose2 theta",
       [](EstimationProblem* p, double x) {
         p->odometry->chains[1].poses[6].theta = x;
       },
       {"robot 2", "pose 6", "not finite"}},
      {"odom1_cov",
       [](EstimationProblem* p, double x) {
         p->odometry->chains[0].increment_covariances[2](1, 1) = x;
       },
       {"robot 1", "covariance 3"}},
      {"odom2_cov",
       [](EstimationProblem* p, double x) {
         p->odometry->chains[1].increment_covariances[0](0, 2) = x;
         p->odometry->chains[1].increment_covariances[0](2, 0) = x;
       },
       {"robot 2", "covariance 1"}},
  };
  for (const LibraryCase& c : cases) {
    for (double bad : {nan, inf, -inf}) {
      SCOPED_TRACE(std::string(c.name) + " = " + std::to_string(bad));
      EstimationProblem problem = base;
      c.corrupt(&problem, bad);
      const EstimateResult r = Estimate(problem);
      ASSERT_EQ(r.status.code(), StatusCode::kInvalidArgument)
          << r.status.ToString();
      ExpectMessage(r.status, c.parts);
    }
  }
}

// ---------------------------------------------------------------------------
// 1e6 measurements: linear time and memory.

// Peak resident set size of this process, bytes (Linux), or 0.
double PeakRssBytes() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmHWM:", 0) == 0)
      return 1024.0 * std::atof(line.c_str() + 6);
  }
  return 0.0;
}

TEST(BadInput, MillionMeasurements) {
  const int n = 1000000;
  auto start = Clock::now();
  double cpu = CpuSeconds();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> box(-5.0, 5.0);
  std::string text = "{\"measurements\": [";
  text.reserve(std::size_t{140} * n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d u = testing::DrawVector2(box, rng),
                          v = testing::DrawVector2(box, rng);
    const double d = (kTruth.Transform(v) - u).norm();
    char m[200];
    std::snprintf(m, sizeof(m),
                  "%s{\"u\": [%.17g, %.17g], \"v\": [%.17g, %.17g], "
                  "\"range\": %.17g, \"sigma\": 0.05}",
                  i > 0 ? ",\n" : "", u.x(), u.y(), v.x(), v.y(), d);
    text += m;
  }
  text += "]}";
  const double generate = SecondsSince(start);
  const double megabytes = 1e-6 * static_cast<double>(text.size());
  const double generate_cpu = CpuSeconds() - cpu;

  start = Clock::now();
  cpu = CpuSeconds();
  Problem problem;
  const Status parsed = ParseProblemJson(text, &problem);
  const double parse = SecondsSince(start);
  const double parse_cpu = CpuSeconds() - cpu;
  ASSERT_TRUE(parsed.ok()) << parsed.ToString();
  ASSERT_EQ(problem.measurements.size(), static_cast<std::size_t>(n));
  const double rss_parsed = PeakRssBytes();
  std::string().swap(text);

  start = Clock::now();
  cpu = CpuSeconds();
  const Outcome out = [&] {
    Outcome o;
    EstimationProblem estimation;
    o.status = ToEstimationProblem(problem, &estimation);
    if (!o.status.ok()) return o;
    std::vector<MeasurementOdometry>().swap(problem.odometry);  // unused.
    o.result = Estimate(estimation, EstimatorOptions());
    o.status = o.result.status;
    if (o.status.ok()) {
      o.status = ReportJson(EstimateReport(o.result, n), &o.json);
    }
    return o;
  }();
  const double estimate = SecondsSince(start);
  const double estimate_cpu = CpuSeconds() - cpu;
  const double rss = PeakRssBytes();
  std::printf(
      "[ 1e6 measurements ] %.1f MB of JSON; wall (CPU) seconds: generate "
      "%.2f (%.2f), parse %.2f (%.2f), estimate and report %.2f (%.2f); "
      "peak RSS %.0f MB after parsing, %.0f MB at the end\n",
      megabytes, generate, generate_cpu, parse, parse_cpu, estimate,
      estimate_cpu, 1e-6 * rss_parsed, 1e-6 * rss);
  ASSERT_TRUE(out.status.ok()) << out.status.ToString();
  Case truth;
  truth.truth = kTruth;
  truth.tol_xy = 1e-9;
  truth.tol_theta = 1e-9;
  ExpectPose(truth, out.result.pose);
  ASSERT_TRUE(out.result.has_covariance);
  // sigma / sqrt(N) scale: about 5e-5 m.
  EXPECT_LT(std::sqrt(out.result.covariance(0, 0)), 1e-3);
  // Linear, not quadratic: an N x N double matrix alone would be 8 TB.
  // Measured (Release, shared 2-core VM): parse ~5 s CPU, estimate ~4 s,
  // peak ~0.9 GB (1.6 GB under ASan). Time is printed, not asserted (shared
  // machines are noisy; ctest's timeout catches a hang); memory is bounded.
  if (rss > 0.0) {
    EXPECT_LT(rss, 2.5e9);
  }
}

// ---------------------------------------------------------------------------
// A few cases through the built executable: exit status 2 and the message on
// standard error and in the JSON status document.

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

struct CliRun {
  int exit_code = -1;
  std::string out, err;
};

// A fresh directory (other builds may run this test at the same time).
std::string TempDirectory() {
  std::string pattern = ::testing::TempDir() + "bad_input_XXXXXX";
  std::vector<char> buffer(pattern.begin(), pattern.end());
  buffer.push_back('\0');
  EXPECT_NE(mkdtemp(buffer.data()), nullptr);
  return buffer.data();
}

CliRun RunCli(const std::string& dir, const std::string& input,
              const std::string& flags = "") {
  const std::string in = dir + "/in.json";
  const std::string out = dir + "/out.txt";
  const std::string err = dir + "/err.txt";
  WriteFile(in, input);
  const std::string cmd = std::string("'") + RANGEPOSE_CLI_PATH +
                          "' --input='" + in + "' " + flags + " >'" + out +
                          "' 2>'" + err + "'";
  const int status = std::system(cmd.c_str());
  CliRun r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = ReadFile(out);
  r.err = ReadFile(err);
  return r;
}

TEST(BadInput, ThroughTheExecutable) {
  struct CliCase {
    std::string name;
    std::string input;
    std::string flags;
    int exit_code;
    std::vector<std::string> parts;
  };
  const json doc = Plain();
  std::string typo = doc.dump();
  typo.replace(typo.find("\"sigma\""), 7, "\"sigm\"");
  const std::vector<CliCase> cases = {
      {"empty", "", "", 2, {"input is empty"}},
      {"truncated", doc.dump().substr(0, 100), "", 2, {"invalid JSON"}},
      {"not UTF-8",
       "{\"measurements\": [\"\xff\"]}",
       "",
       2,
       {"not valid UTF-8", "byte 0xFF at byte offset 19 "}},
      {"NaN",
       WithToken(doc, "/measurements/3/sigma", "NaN"),
       "",
       2,
       {"invalid JSON near measurements[3].sigma"}},
      {"typo", typo, "", 2, {"measurements[0]: unknown field \"sigm\""}},
      {"sigma < 0",
       With(doc, "/measurements/4/sigma", -0.1),
       "",
       2,
       {"measurements[4].sigma: must be finite and > 0 (got -0.1)"}},
      {"N = 2",
       [&] {
         json d = doc;
         d["measurements"].erase(d["measurements"].begin() + 2,
                                 d["measurements"].end());
         return d.dump();
       }(),
       "",
       2,
       {"measurements: got 2 measurements, need at least 3"}},
      {"loss_scale nan",
       doc.dump(),
       "--loss=huber --loss_scale=nan",
       2,
       {"--loss_scale"}},
      {"loss_scale 1e999",
       doc.dump(),
       "--loss=cauchy --loss_scale=1e999",
       2,
       {"--loss_scale"}},
      {"sigma = 1e-12",
       MakeInstance([] {
         Spec s;
         s.sigma = 1e-12;
         return s;
       }())
           .doc.dump(),
       "",
       0,
       {}},
  };
  const std::string dir = TempDirectory();
  for (const CliCase& c : cases) {
    SCOPED_TRACE(c.name);
    const CliRun r = RunCli(dir, c.input, c.flags);
    EXPECT_EQ(r.exit_code, c.exit_code) << r.out << r.err;
    const json out = json::parse(r.out, nullptr, /*allow_exceptions=*/false);
    ASSERT_FALSE(out.is_discarded()) << r.out;
    if (c.exit_code == 0) {
      EXPECT_EQ(out["status"], "ok");
      EXPECT_NEAR(out["pose"]["x"].get<double>(), kTruth.x, 1e-9);
      EXPECT_NEAR(out["pose"]["y"].get<double>(), kTruth.y, 1e-9);
      EXPECT_NEAR(out["pose"]["theta"].get<double>(), kTruth.theta, 1e-9);
      continue;
    }
    EXPECT_EQ(out["status"], "error");
    const std::string message = out.value("message", "");
    for (const std::string& part : c.parts) {
      EXPECT_NE(message.find(part), std::string::npos) << message;
    }
    EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
  }
  std::system(("rm -rf '" + dir + "'").c_str());
}

}  // namespace
}  // namespace cli
}  // namespace rangepose
