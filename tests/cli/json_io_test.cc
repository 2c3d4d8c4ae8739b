// Tests of the rangepose CLI's JSON reader and writer (cli/json_io.h).
#include "json_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace rangepose {
namespace cli {
namespace {

using nlohmann::json;

// Four measurements (the first four of examples/data/two_robots.json).
json Base() {
  return json::parse(R"({"measurements": [
    {"u": [0, 0], "v": [0, 0], "range": 1.546461, "sigma": 0.05},
    {"u": [1.749049, -3.052973], "v": [-3.484699, 1.832358],
     "range": 1.877252, "sigma": 0.05},
    {"u": [0.314766, -8.546135], "v": [-7.573429, 3.232324],
     "range": 2.021695, "sigma": 0.04},
    {"u": [4.526627, -9.079363], "v": [-9.553213, 0.531195],
     "range": 1.070564, "sigma": 0.05}]})");
}

json Diagonal(int n, double var) {
  json rows = json::array();
  for (int i = 0; i < n; ++i) {
    json row = json::array();
    for (int j = 0; j < n; ++j) row.push_back(i == j ? var : 0.0);
    rows.push_back(row);
  }
  return rows;
}

// The message is valid UTF-8 iff nlohmann can dump it with the strict handler.
bool IsValidUtf8(const std::string& s) {
  try {
    (void)json(s).dump();
    return true;
  } catch (const json::exception&) {
    return false;
  }
}

// Expects kInvalidArgument, a message containing every part, valid UTF-8,
// and the problem reset.
void ExpectError(const std::string& text,
                 const std::vector<std::string>& parts) {
  Problem problem;
  problem.measurements.resize(2);
  problem.has_range_covariance = true;
  const Status status = ParseProblemJson(text, &problem);
  ASSERT_EQ(status.code(), StatusCode::kInvalidArgument) << status.ToString();
  for (const std::string& part : parts) {
    EXPECT_NE(status.message().find(part), std::string::npos)
        << "message: " << status.message() << "\nmissing: " << part;
  }
  EXPECT_TRUE(IsValidUtf8(status.message())) << status.message();
  EXPECT_LE(status.message().size(), 600u);
  EXPECT_TRUE(problem.measurements.empty());
  EXPECT_FALSE(problem.has_range_covariance);
}

void ExpectDocError(const json& doc, const std::vector<std::string>& parts) {
  ExpectError(doc.dump(), parts);
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(ParseProblemJson, ReadsMeasurements) {
  Problem problem;
  const Status status = ParseProblemJson(Base().dump(), &problem);
  ASSERT_TRUE(status.ok()) << status.ToString();
  ASSERT_EQ(problem.measurements.size(), 4u);
  ASSERT_EQ(problem.odometry.size(), 4u);
  EXPECT_FALSE(problem.has_range_covariance);
  EXPECT_FALSE(problem.HasOdometry());
  const RangeMeasurement& m = problem.measurements[2];
  EXPECT_EQ(m.u.x(), 0.314766);
  EXPECT_EQ(m.u.y(), -8.546135);
  EXPECT_EQ(m.v.x(), -7.573429);
  EXPECT_EQ(m.v.y(), 3.232324);
  EXPECT_EQ(m.range, 2.021695);
  EXPECT_EQ(m.sigma, 0.04);
  EXPECT_EQ(problem.measurements[0].u, Eigen::Vector2d::Zero());
}

TEST(ParseProblemJson, KeepsFullDoublePrecision) {
  json doc = Base();
  doc["measurements"][1]["range"] = 1.2345678901234567;
  doc["measurements"][1]["u"][0] = -0.1;
  Problem problem;
  ASSERT_TRUE(ParseProblemJson(doc.dump(), &problem).ok());
  EXPECT_EQ(problem.measurements[1].range, 1.2345678901234567);
  EXPECT_EQ(problem.measurements[1].u.x(), -0.1);
}

TEST(ParseProblemJson, AcceptsWhitespaceAndByteOrderMark) {
  Problem problem;
  EXPECT_TRUE(
      ParseProblemJson("\n\t " + Base().dump(2) + "\n\n", &problem).ok());
  EXPECT_TRUE(ParseProblemJson("\xEF\xBB\xBF" + Base().dump(), &problem).ok());
  EXPECT_EQ(problem.measurements.size(), 4u);
}

TEST(ParseProblemJson, RangeCovarianceReplacesSigmas) {
  json doc = Base();
  for (json& m : doc["measurements"]) m.erase("sigma");
  json cov = Diagonal(4, 0.0025);
  cov[0][1] = cov[1][0] = 0.001;
  doc["range_covariance"] = cov;
  Problem problem;
  const Status status = ParseProblemJson(doc.dump(), &problem);
  ASSERT_TRUE(status.ok()) << status.ToString();
  ASSERT_TRUE(problem.has_range_covariance);
  ASSERT_EQ(problem.range_covariance.rows(), 4);
  ASSERT_EQ(problem.range_covariance.cols(), 4);
  EXPECT_EQ(problem.range_covariance(0, 1), 0.001);
  EXPECT_EQ(problem.range_covariance(3, 3), 0.0025);
  EXPECT_EQ(problem.range_covariance(2, 3), 0.0);

  // With a covariance, a sigma is allowed but not used (not validated).
  doc["measurements"][1]["sigma"] = -1.0;
  EXPECT_TRUE(ParseProblemJson(doc.dump(), &problem).ok());
  // ... but it must still be a number.
  doc["measurements"][1]["sigma"] = "0.05";
  ExpectDocError(doc,
                 {"measurements[1].sigma", "expected a number, got string"});
}

TEST(ParseProblemJson, ReadsPosesAndOdometryCovariances) {
  json doc = Base();
  for (int i = 0; i < 4; ++i) {
    json& m = doc["measurements"][i];
    m["pose1"] = {m["u"][0], m["u"][1], 0.1 * i};
    m["pose2"] = {m["v"][0], m["v"][1], -0.2 * i};
    m.erase("v");  // v now comes from pose2 alone.
  }
  doc["measurements"][2]["odom1_cov"] = {
      {0.01, 0.002, 0.0}, {0.002, 0.02, 0.0}, {0.0, 0.0, 0.001}};
  doc["measurements"][3]["odom2_cov"] = {
      {0.03, 0.0, 0.0}, {0.0, 0.03, 0.0}, {0.0, 0.0, 0.0}};  // PSD, singular.
  Problem problem;
  const Status status = ParseProblemJson(doc.dump(), &problem);
  ASSERT_TRUE(status.ok()) << status.ToString();
  EXPECT_TRUE(problem.HasOdometry());
  const MeasurementOdometry& o2 = problem.odometry[2];
  EXPECT_TRUE(o2.has_pose1);
  EXPECT_TRUE(o2.has_pose2);
  EXPECT_EQ(o2.pose1.theta, 0.2);
  EXPECT_EQ(o2.pose2.theta, -0.4);
  EXPECT_EQ(o2.pose2.x, -7.573429);
  EXPECT_TRUE(o2.has_odom1_cov);
  EXPECT_FALSE(o2.has_odom2_cov);
  EXPECT_EQ(o2.odom1_cov(0, 1), 0.002);
  EXPECT_EQ(o2.odom1_cov(1, 1), 0.02);
  EXPECT_TRUE(problem.odometry[3].has_odom2_cov);
  EXPECT_FALSE(problem.odometry[1].has_odom1_cov);
  // v filled from pose2.
  EXPECT_EQ(problem.measurements[2].v, Eigen::Vector2d(-7.573429, 3.232324));
}

TEST(ParseProblemJson, PoseMustAgreeWithPosition) {
  json doc = Base();
  doc["measurements"][1]["pose1"] = {1.749049, -3.052973, 0.5};
  Problem problem;
  EXPECT_TRUE(ParseProblemJson(doc.dump(), &problem).ok());
  doc["measurements"][1]["pose1"] = {1.749049, -3.0, 0.5};
  ExpectDocError(doc, {"measurements[1].pose1", "disagrees with u"});
  doc = Base();
  doc["measurements"][3]["pose2"] = {0.0, 0.0, 0.0};
  ExpectDocError(doc, {"measurements[3].pose2", "disagrees with v"});
}

TEST(ParseProblemJson, OdometryCovarianceRules) {
  json doc = Base();
  for (json& m : doc["measurements"]) {
    m["pose1"] = {m["u"][0], m["u"][1], 0.0};
  }
  const json good = {{0.01, 0.0, 0.0}, {0.0, 0.01, 0.0}, {0.0, 0.0, 0.001}};

  json d = doc;
  d["measurements"][0]["odom1_cov"] = good;  // no previous pose.
  ExpectDocError(d, {"measurements[0].odom1_cov", "first measurement"});

  d = doc;
  d["measurements"][2]["odom2_cov"] = good;  // no pose2 anywhere.
  ExpectDocError(d, {"measurements[2].odom2_cov", "pose2"});

  d = doc;
  d["measurements"][1].erase("pose1");  // previous pose missing.
  d["measurements"][2]["odom1_cov"] = good;
  ExpectDocError(d, {"measurements[2].odom1_cov", "measurements[1]", "pose1"});

  d = doc;
  d["measurements"][2]["odom1_cov"] = {
      {0.01, 0.005, 0.0}, {0.0, 0.01, 0.0}, {0.0, 0.0, 0.001}};
  ExpectDocError(d, {"measurements[2].odom1_cov", "not symmetric"});

  d = doc;
  d["measurements"][2]["odom1_cov"] = {
      {0.01, 0.02, 0.0}, {0.02, 0.01, 0.0}, {0.0, 0.0, 0.001}};  // eig -0.01.
  ExpectDocError(d, {"measurements[2].odom1_cov", "positive semi-definite"});

  d = doc;
  d["measurements"][2]["odom1_cov"] = {{0.01, 0.0}, {0.0, 0.01}};
  ExpectDocError(d, {"measurements[2].odom1_cov", "3 x 3", "got 2 rows"});

  d = doc;
  d["measurements"][2]["odom1_cov"] = {{0.01, 0.0}, {0.0, 0.01}, {0.0, 0.0}};
  ExpectDocError(d, {"measurements[2].odom1_cov[0]", "expected 3 numbers"});

  d = doc;
  d["measurements"][2]["odom1_cov"] = good;
  d["measurements"][2]["odom1_cov"][2][2] = nullptr;
  ExpectDocError(d, {"measurements[2].odom1_cov[2][2]", "got null"});

  d = doc;
  d["measurements"][2]["odom1_cov"] = "diag";
  ExpectDocError(d, {"measurements[2].odom1_cov", "got string"});

  d = doc;
  d["measurements"][2]["pose1"] = {0.314766, -8.546135};
  ExpectDocError(d, {"measurements[2].pose1", "expected 3 numbers", "got 2"});
}

TEST(ParseProblemJson, RejectsEmptyAndMalformedText) {
  ExpectError("", {"empty"});
  ExpectError("  \n\t\r\n", {"empty"});
  const std::string good = Base().dump();
  // Truncated at many points: never accepted, never crashes.
  for (std::size_t len = 1; len < good.size(); len += 7) {
    SCOPED_TRACE(len);
    ExpectError(good.substr(0, len), {"invalid JSON"});
  }
  ExpectError(good + " x", {"invalid JSON"});
  ExpectError(good + good, {"invalid JSON"});
  ExpectError("{\"measurements\": [], }", {"invalid JSON"});
  ExpectError("{'measurements': []}", {"invalid JSON"});
  ExpectError("{\"measurements\": [] /* comment */}", {"invalid JSON"});
  ExpectError("{\"measurements\": [{\"u\": [0, 0], \"range\": NaN}]}",
              {"invalid JSON", "measurements[0].range"});
  ExpectError("{\"measurements\": [{\"range\": Infinity}]}", {"invalid JSON"});
}

TEST(ParseProblemJson, RejectsNonUtf8) {
  const std::string good = Base().dump();
  // Invalid bytes in a string, in a key, outside strings; overlong '/';
  // a UTF-16 surrogate; a lone continuation byte.
  for (const std::string& bad :
       {std::string("{\"measurements\": \"\xff\"}"),
        std::string("{\"measurem\xe9nts\": []}"),
        std::string("{\"measurements\": [\xff]}"),
        std::string("{\"a\": \"\xc0\xaf\"}"),
        std::string("{\"a\": \"\xed\xa0\x80\"}"), std::string("\x80") + good}) {
    SCOPED_TRACE(bad);
    ExpectError(bad, {"invalid JSON"});
  }
  ExpectError(std::string("{\"measurements\": [{\"u\": [0, 0], \"v\": [0, 0],"
                          " \"range\": \"1\xe2\x82\"}]}"),
              {"invalid JSON", "measurements[0].range"});
}

TEST(ParseProblemJson, RejectsNumbersThatOverflowADouble) {
  // nlohmann::json treats 1e400 as a parse error (number overflow); it must
  // become an error naming the field, not an infinite range.
  for (const char* big : {"1e400", "-1e400", "1.7976931348623159e308"}) {
    SCOPED_TRACE(big);
    std::string text = Base().dump();
    const std::string from = "1.877252";
    text.replace(text.find(from), from.size(), big);
    ExpectError(text, {"measurements[1].range", "overflow"});
  }
  std::string text = Base().dump();
  text.replace(text.find("-9.553213"), 9, "1e999");
  ExpectError(text, {"measurements[3].v[0]", "overflow"});
  // Underflow gives 0, which validation rejects as a range.
  text = Base().dump();
  text.replace(text.find("1.070564"), 8, "1e-400");
  ExpectError(text, {"measurements[3].range", "must be finite and > 0"});
  // The largest double is read, and refused as a length the solvers cannot
  // square (validation's kMaxLength).
  text = Base().dump();
  text.replace(text.find("1.070564"), 8, "1.7976931348623157e308");
  ExpectError(text, {"measurements[3].range", "between 1e-15 and 1e+15 m",
                     "1.7976931348623157e+308", "check the units"});
}

TEST(ParseProblemJson, RejectsWrongTypesAndNulls) {
  struct Case {
    const char* field;
    json value;
    std::vector<std::string> parts;
  };
  const std::vector<Case> cases = {
      {"range",
       nullptr,
       {"measurements[2].range: expected a number, got null"}},
      {"range",
       "2.0",
       {"measurements[2].range: expected a number, got string"}},
      {"range", true, {"measurements[2].range", "got boolean"}},
      {"range", json::array({2.0}), {"measurements[2].range", "got array"}},
      {"sigma", nullptr, {"measurements[2].sigma", "got null"}},
      {"sigma", json::object(), {"measurements[2].sigma", "got object"}},
      {"u", nullptr, {"measurements[2].u", "expected an array of 2", "null"}},
      {"u", 3.0, {"measurements[2].u", "got number"}},
      {"u", json::array({1.0}), {"measurements[2].u", "expected 2", "got 1"}},
      {"u", json::array({1.0, 2.0, 3.0}), {"measurements[2].u", "got 3"}},
      {"u", json::array({1.0, "2"}), {"measurements[2].u[1]", "got string"}},
      {"v", json::array({nullptr, 1.0}), {"measurements[2].v[0]", "got null"}},
      {"v", "0,0", {"measurements[2].v", "got string"}},
      {"pose1",
       json::array({0.3, -8.5, "0"}),
       {"measurements[2].pose1[2]", "got string"}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(std::string(c.field) + " = " + c.value.dump());
    json doc = Base();
    doc["measurements"][2][c.field] = c.value;
    ExpectDocError(doc, c.parts);
  }

  json doc = Base();
  doc["measurements"][1] = 5;
  ExpectDocError(doc, {"measurements[1]: expected an object", "got number"});
  doc["measurements"][1] = nullptr;
  ExpectDocError(doc, {"measurements[1]", "got null"});
  doc = Base();
  doc["measurements"] = json::object();
  ExpectDocError(doc, {"measurements: expected an array", "got object"});
  doc["measurements"] = nullptr;
  ExpectDocError(doc, {"measurements", "got null"});
  ExpectDocError(json::array({Base()}), {"top level", "got array"});
  ExpectError("1.5", {"top level", "got number"});
  ExpectError("null", {"top level", "got null"});
  ExpectError("\"measurements\"", {"top level", "got string"});
}

TEST(ParseProblemJson, RejectsMissingFields) {
  for (const char* field : {"range", "sigma"}) {
    json doc = Base();
    doc["measurements"][3].erase(field);
    ExpectDocError(doc, {"measurements[3]", std::string("\"") + field + "\""});
  }
  json doc = Base();
  doc["measurements"][1].erase("u");
  ExpectDocError(doc, {"measurements[1]", "\"u\"", "pose1"});
  doc = Base();
  doc["measurements"][0].erase("v");
  ExpectDocError(doc, {"measurements[0]", "\"v\"", "pose2"});
  ExpectError("{}", {"missing field \"measurements\""});
  ExpectDocError(json{{"range_covariance", Diagonal(3, 1.0)}},
                 {"missing field \"measurements\""});
  doc = Base();
  doc["measurements"][2] = json::object();
  ExpectDocError(doc, {"measurements[2]", "missing"});
}

TEST(ParseProblemJson, RejectsUnknownAndDuplicateFields) {
  json doc = Base();
  doc["measurement"] = json::array();  // typo at the top level.
  ExpectDocError(doc, {"unknown top-level field \"measurement\""});

  doc = Base();
  doc["measurements"][2]["sigmaa"] = 0.05;  // typo in a measurement.
  ExpectDocError(doc, {"measurements[2]: unknown field \"sigmaa\"", "allowed"});

  doc = Base();
  doc["measurements"][0]["odom_cov"] = Diagonal(3, 0.01);
  ExpectDocError(doc, {"measurements[0]: unknown field \"odom_cov\""});

  doc = Base();
  doc["Range_Covariance"] = Diagonal(4, 0.01);
  ExpectDocError(doc, {"unknown top-level field \"Range_Covariance\""});

  // A very long unknown key is quoted truncated.
  doc = Base();
  doc["measurements"][1][std::string(10000, 'k')] = 1;
  ExpectDocError(doc, {"measurements[1]: unknown field \"kkkk", "...\""});

  // Duplicate keys: nlohmann::json would silently keep the last one.
  std::string text = Base().dump();
  text.replace(text.find("\"range\":1.877252"), 16,
               "\"range\":1.877252,\"range\":3.0");
  ExpectError(text, {"measurements[1]: duplicate field \"range\""});
  ExpectError("{\"measurements\": [], \"measurements\": []}",
              {"top level: duplicate field \"measurements\""});
}

TEST(ParseProblemJson, RejectsBadRangeCovariance) {
  json doc = Base();
  for (json& m : doc["measurements"]) m.erase("sigma");

  json d = doc;
  d["range_covariance"] = Diagonal(3, 0.0025);  // N = 4.
  ExpectDocError(d, {"range_covariance is 3 x 3, expected 4 x 4"});

  d["range_covariance"] = Diagonal(5, 0.0025);
  ExpectDocError(d, {"range_covariance is 5 x 5, expected 4 x 4"});

  d["range_covariance"] = Diagonal(4, 0.0025);
  d["range_covariance"][2].erase(3);  // ragged.
  ExpectDocError(d, {"range_covariance[2]", "3 entries"});

  d["range_covariance"] = Diagonal(4, 0.0025);
  d["range_covariance"][0][2] = 0.001;  // [2][0] stays 0.
  ExpectDocError(d, {"range_covariance is not symmetric", "[0][2]"});

  d["range_covariance"] = Diagonal(4, 0.0025);
  d["range_covariance"][1][2] = d["range_covariance"][2][1] = 0.005;
  ExpectDocError(d, {"range_covariance is not positive definite"});

  d["range_covariance"] = Diagonal(4, 0.0025);
  d["range_covariance"][3][3] = 0.0;  // PSD but singular.
  ExpectDocError(d, {"range_covariance is not positive definite"});

  d["range_covariance"] = Diagonal(4, 0.0025);
  d["range_covariance"][1][1] = nullptr;
  ExpectDocError(d, {"range_covariance[1][1]: expected a number, got null"});

  d["range_covariance"] = Diagonal(4, 0.0025);
  d["range_covariance"][3] = 0.0025;
  ExpectDocError(d, {"range_covariance[3]", "got number"});

  d["range_covariance"] = nullptr;
  ExpectDocError(d, {"range_covariance", "got null"});

  d["range_covariance"] = json::array();
  ExpectDocError(d, {"range_covariance is 0 x 0, expected 4 x 4"});

  std::string text = doc.dump();
  text.insert(text.size() - 1,
              ",\"range_covariance\":[[1e400,0,0,0],[0,1,0,0],[0,0,1,0],"
              "[0,0,0,1]]");
  ExpectError(text, {"range_covariance[0][0]", "overflow"});
}

TEST(ParseProblemJson, RejectsTooFewMeasurementsAndBadValues) {
  json doc = Base();
  doc["measurements"].erase(3);
  doc["measurements"].erase(2);
  ExpectDocError(doc, {"got 2 measurements, need at least 3"});
  ExpectError("{\"measurements\": []}", {"got 0 measurements"});

  doc = Base();
  doc["measurements"][2]["range"] = 0.0;
  ExpectDocError(doc, {"measurements[2].range", "> 0"});
  doc = Base();
  doc["measurements"][1]["range"] = -1.0;
  ExpectDocError(doc, {"measurements[1].range", "> 0"});
  doc = Base();
  doc["measurements"][3]["sigma"] = 0;
  ExpectDocError(doc, {"measurements[3].sigma", "> 0"});
  doc = Base();
  doc["measurements"][0]["sigma"] = -0.05;
  ExpectDocError(doc, {"measurements[0].sigma", "> 0"});
}

TEST(ParseProblemJson, RejectsDeepNestingAndHugeInput) {
  std::string deep = "{\"measurements\": ";
  deep += std::string(100000, '[') + std::string(100000, ']') + "}";
  ExpectError(deep, {"nested deeper than"});
  ExpectError(std::string(200000, '['), {"top level", "got array"});
  ExpectError("{\"measurements\": [{\"u\": " + std::string(100000, '['),
              {"nested deeper than"});

  const std::string huge(kMaxInputBytes + 1, ' ');
  ExpectError(huge, {"bytes", "256 MiB"});
}

TEST(ParseProblemJson, NullProblemIsAnError) {
  EXPECT_FALSE(ParseProblemJson(Base().dump(), nullptr).ok());
}

TEST(ParseProblemJson, ParsesTheBundledExamples) {
  const std::string dir = RANGEPOSE_EXAMPLES_DIR;
  Problem problem;
  Status status =
      ParseProblemJson(ReadFile(dir + "/two_robots.json"), &problem);
  ASSERT_TRUE(status.ok()) << status.ToString();
  EXPECT_EQ(problem.measurements.size(), 8u);
  EXPECT_EQ(problem.measurements[0].u, Eigen::Vector2d::Zero());
  EXPECT_EQ(problem.measurements[0].v, Eigen::Vector2d::Zero());
  EXPECT_EQ(problem.measurements[7].sigma, 0.05);

  status =
      ParseProblemJson(ReadFile(dir + "/two_robots_correlated.json"), &problem);
  ASSERT_TRUE(status.ok()) << status.ToString();
  EXPECT_TRUE(problem.has_range_covariance);
  EXPECT_EQ(problem.range_covariance.rows(), 8);
  EXPECT_EQ(problem.range_covariance(0, 1), 0.00125);

  const std::vector<RangeMeasurement> plain = [&] {
    Problem p;
    ParseProblemJson(ReadFile(dir + "/two_robots.json"), &p);
    return p.measurements;
  }();
  status =
      ParseProblemJson(ReadFile(dir + "/two_robots_odometry.json"), &problem);
  ASSERT_TRUE(status.ok()) << status.ToString();
  ASSERT_EQ(problem.measurements.size(), plain.size());
  for (std::size_t i = 0; i < plain.size(); ++i) {
    EXPECT_EQ(problem.measurements[i].u, plain[i].u);
    EXPECT_EQ(problem.measurements[i].v, plain[i].v);
    EXPECT_EQ(problem.measurements[i].range, plain[i].range);
    EXPECT_EQ(problem.odometry[i].has_odom1_cov, i > 0);
    EXPECT_EQ(problem.odometry[i].has_odom2_cov, i > 0);
  }
}

// Seeded mutations of a valid document: the parser never throws or aborts,
// and every failure is an InvalidArgument with a short valid-UTF-8 message.
TEST(ParseProblemJson, SurvivesRandomMutations) {
  const std::string good = Base().dump();
  std::mt19937 rng(12345);
  int accepted = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string text = good;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t pos = rng() % (text.size() + 1);
      const char byte = static_cast<char>(rng() % 256);
      switch (rng() % 3) {
        case 0:
          if (pos < text.size()) text[pos] = byte;
          break;
        case 1:
          text.insert(pos, 1, byte);
          break;
        default:
          if (pos < text.size()) text.erase(pos, 1 + rng() % 8);
      }
    }
    Problem problem;
    Status status;
    ASSERT_NO_THROW(status = ParseProblemJson(text, &problem)) << text;
    if (status.ok()) {
      ++accepted;
      EXPECT_GE(problem.measurements.size(), 3u);
      continue;
    }
    EXPECT_EQ(status.code(), StatusCode::kInvalidArgument) << text;
    EXPECT_FALSE(status.message().empty());
    EXPECT_TRUE(IsValidUtf8(status.message())) << status.message();
    EXPECT_LE(status.message().size(), 600u);
    EXPECT_TRUE(problem.measurements.empty());
  }
  EXPECT_GT(accepted, 0);  // some edits hit digits or whitespace.
}

SdWlsResult MakeSdWlsResult() {
  SdWlsResult result;
  result.pose = {1.2689425938492067, -0.91384301513798227, 2.0928949353373536};
  result.cost = 1.6408417608661243;
  SdWlsStationaryPoint p1, p2, p3;
  p1.pose = result.pose;
  p1.cost = result.cost;
  p1.is_minimum = true;
  p2.pose = {0.1, -13.6, -0.9};
  p2.cost = 1.6e6;
  p3.pose = {3.0, 2.0, 1.0};
  p3.cost = 50.0;
  p3.is_minimum = true;
  result.stationary_points = {p1, p2, p3};  // deliberately unsorted.
  result.num_complex_solutions = 28;
  result.num_real_solutions = 3;
  return result;
}

TEST(ResultJson, WritesSdWlsStageWithSortedCandidates) {
  const SdWlsResult result = MakeSdWlsResult();
  std::string text;
  ASSERT_TRUE(ResultJson(8, {SdWlsStage(result)}, &text).ok());
  const json out = json::parse(text);
  EXPECT_EQ(out["status"], "ok");
  EXPECT_EQ(out["num_measurements"], 8);
  // Full double precision: exact round trip.
  EXPECT_EQ(out["pose"]["x"].get<double>(), result.pose.x);
  EXPECT_EQ(out["pose"]["y"].get<double>(), result.pose.y);
  EXPECT_EQ(out["pose"]["theta"].get<double>(), result.pose.theta);
  EXPECT_EQ(out["cost"].get<double>(), result.cost);
  ASSERT_EQ(out["stages"].size(), 1u);
  const json& stage = out["stages"][0];
  EXPECT_EQ(stage["name"], "sdwls");
  EXPECT_EQ(stage["pose"], out["pose"]);
  EXPECT_EQ(stage["num_complex_solutions"], 28);
  const json& c = stage["candidates"];
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c[0]["cost"].get<double>(), result.cost);
  EXPECT_EQ(c[1]["cost"].get<double>(), 50.0);
  EXPECT_EQ(c[2]["cost"].get<double>(), 1.6e6);
  EXPECT_EQ(c[2]["x"].get<double>(), 0.1);
  EXPECT_EQ(c[2]["is_minimum"], false);
  EXPECT_EQ(c[1]["is_minimum"], true);
  // Keys in the documented order.
  EXPECT_LT(text.find("\"status\""), text.find("\"pose\""));
  EXPECT_LT(text.find("\"pose\""), text.find("\"stages\""));
}

TEST(ResultJson, WritesLinearStage) {
  LinearFiveDistanceResult result;
  result.pose = {1.0, 2.0, -3.0};
  result.condition_number = 42.5;
  std::string text;
  ASSERT_TRUE(ResultJson(6, {LinearStage(result, 7.25)}, &text).ok());
  const json out = json::parse(text);
  EXPECT_EQ(out["num_measurements"], 6);
  EXPECT_EQ(out["cost"].get<double>(), 7.25);
  const json& stage = out["stages"][0];
  EXPECT_EQ(stage["name"], "linear");
  EXPECT_EQ(stage["condition_number"].get<double>(), 42.5);
  ASSERT_EQ(stage["candidates"].size(), 1u);
  EXPECT_EQ(stage["candidates"][0]["theta"].get<double>(), -3.0);
  EXPECT_EQ(stage["candidates"][0]["cost"].get<double>(), 7.25);
}

TEST(ResultJson, LastStageIsTheAnswer) {
  Stage a, b;
  a.name = "sdwls";
  a.pose = {1, 1, 1};
  a.cost = 3;
  b.name = "refined";
  b.pose = {2, 2, 2};
  b.cost = 1;
  std::string text;
  ASSERT_TRUE(ResultJson(3, {a, b}, &text).ok());
  const json out = json::parse(text);
  EXPECT_EQ(out["pose"]["x"].get<double>(), 2.0);
  EXPECT_EQ(out["cost"].get<double>(), 1.0);
  EXPECT_EQ(out["stages"].size(), 2u);
}

TEST(ResultJson, RejectsNonFiniteAndEmpty) {
  std::string text = "untouched";
  EXPECT_EQ(ResultJson(3, {}, &text).code(), StatusCode::kInternal);
  SdWlsResult result = MakeSdWlsResult();
  result.pose.theta = std::nan("");
  EXPECT_EQ(ResultJson(3, {SdWlsStage(result)}, &text).code(),
            StatusCode::kInternal);
  result = MakeSdWlsResult();
  result.stationary_points[1].cost = HUGE_VAL;
  EXPECT_EQ(ResultJson(3, {SdWlsStage(result)}, &text).code(),
            StatusCode::kInternal);
  EXPECT_EQ(text, "untouched");
  EXPECT_FALSE(ResultJson(3, {SdWlsStage(MakeSdWlsResult())}, nullptr).ok());
}

Stage RefineStage() {
  Stage stage;
  stage.name = "refine";
  stage.pose = {1.27, -0.915, 2.0926};
  stage.cost = 1.6049765473811340;
  stage.has_candidates = false;
  stage.extras.emplace_back("seconds", 0.0125);
  stage.extras.emplace_back("iterations", 5);
  stage.labels.emplace_back("termination", "CONVERGENCE");
  return stage;
}

Eigen::Matrix3d SomeCovariance() {
  Eigen::Matrix3d c;
  c << 0.0021145111980810003, -0.0001975630682872916, -0.00023871256990725136,
      -0.0001975630682872916, 0.0008025950639882664, 7.397255379821307e-05,
      -0.00023871256990725136, 7.397255379821307e-05, 4.1275253418916637e-05;
  return c;
}

TEST(ReportJson, WritesCovarianceAndRefineStage) {
  Report report;
  report.num_measurements = 8;
  report.stages = {SdWlsStage(MakeSdWlsResult()), RefineStage()};
  report.has_covariance = true;
  report.covariance = SomeCovariance();
  std::string text;
  const Status status = ReportJson(report, &text);
  ASSERT_TRUE(status.ok()) << status.ToString();
  const json out = json::parse(text);
  EXPECT_EQ(out["status"], "ok");
  EXPECT_FALSE(out.contains("message"));
  // The answer is the last stage.
  EXPECT_EQ(out["pose"]["x"].get<double>(), 1.27);
  EXPECT_EQ(out["cost"].get<double>(), 1.6049765473811340);
  // 3 x 3, row-major, full precision.
  const json& cov = out["covariance"];
  ASSERT_TRUE(cov.is_array());
  ASSERT_EQ(cov.size(), 3u);
  for (int r = 0; r < 3; ++r) {
    ASSERT_TRUE(cov[r].is_array());
    ASSERT_EQ(cov[r].size(), 3u);
    for (int c = 0; c < 3; ++c) {
      EXPECT_EQ(cov[r][c].get<double>(), report.covariance(r, c)) << r << c;
    }
  }
  EXPECT_LT(text.find("\"cost\""), text.find("\"covariance\""));
  EXPECT_LT(text.find("\"covariance\""), text.find("\"stages\""));
  ASSERT_EQ(out["stages"].size(), 2u);
  const json& refine = out["stages"][1];
  EXPECT_EQ(refine["name"], "refine");
  EXPECT_FALSE(refine.contains("candidates"));
  EXPECT_EQ(refine["termination"], "CONVERGENCE");
  EXPECT_EQ(refine["iterations"], 5);
  EXPECT_TRUE(refine["iterations"].is_number_integer());
  EXPECT_EQ(refine["seconds"].get<double>(), 0.0125);
  EXPECT_TRUE(out["stages"][0].contains("candidates"));
}

TEST(ReportJson, NoCovarianceFieldWithoutOne) {
  Report report;
  report.num_measurements = 3;
  report.stages = {RefineStage()};
  report.covariance = SomeCovariance();  // ignored: has_covariance is false.
  std::string text;
  ASSERT_TRUE(ReportJson(report, &text).ok());
  EXPECT_FALSE(json::parse(text).contains("covariance"));
  // ResultJson is the same without covariance.
  std::string text2;
  ASSERT_TRUE(ResultJson(3, {RefineStage()}, &text2).ok());
  EXPECT_EQ(text, text2);
}

TEST(ReportJson, RejectsNonFiniteCovariance) {
  for (const double bad : {std::nan(""), HUGE_VAL, -HUGE_VAL}) {
    for (int k = 0; k < 9; ++k) {
      SCOPED_TRACE(std::to_string(bad) + " at " + std::to_string(k));
      Report report;
      report.num_measurements = 8;
      report.stages = {RefineStage()};
      report.has_covariance = true;
      report.covariance = SomeCovariance();
      report.covariance(k / 3, k % 3) = bad;
      std::string text = "untouched";
      const Status status = ReportJson(report, &text);
      EXPECT_EQ(status.code(), StatusCode::kInternal);
      EXPECT_NE(status.message().find("covariance"), std::string::npos);
      EXPECT_EQ(text, "untouched");
    }
  }
}

TEST(ReportJson, RejectsNonFinitePosesAndCosts) {
  for (int field = 0; field < 4; ++field) {
    SCOPED_TRACE(field);
    Report report;
    report.num_measurements = 8;
    report.stages = {SdWlsStage(MakeSdWlsResult()), RefineStage()};
    Stage& refine = report.stages[1];
    const double bad = field % 2 ? std::nan("") : -HUGE_VAL;
    switch (field) {
      case 0:
        refine.pose.x = bad;
        break;
      case 1:
        refine.pose.y = bad;
        break;
      case 2:
        refine.pose.theta = bad;
        break;
      default:
        refine.cost = bad;
    }
    std::string text = "untouched";
    EXPECT_EQ(ReportJson(report, &text).code(), StatusCode::kInternal);
    EXPECT_EQ(text, "untouched");
  }
  // A candidate of a stage is checked too.
  Report report;
  report.stages = {SdWlsStage(MakeSdWlsResult())};
  report.stages[0].candidates[2].pose.y = std::nan("");
  std::string text = "untouched";
  EXPECT_EQ(ReportJson(report, &text).code(), StatusCode::kInternal);
  EXPECT_EQ(text, "untouched");
  // ... but not when candidates are not written.
  report.stages[0].has_candidates = false;
  EXPECT_TRUE(ReportJson(report, &text).ok());
  EXPECT_EQ(text.find("NaN"), std::string::npos);
  EXPECT_FALSE(json::parse(text)["stages"][0].contains("candidates"));
}

TEST(ReportJson, NonFiniteExtrasAreNullAndTheOutputIsStrictJson) {
  Report report;
  report.stages = {RefineStage()};
  report.stages[0].extras.emplace_back("huge", HUGE_VAL);
  report.stages[0].extras.emplace_back("nan", std::nan(""));
  std::string text;
  ASSERT_TRUE(ReportJson(report, &text).ok());
  // "nan" only as the key.
  ASSERT_NE(text.find("\"nan\""), std::string::npos);
  EXPECT_EQ(text.find("nan"), text.find("\"nan\"") + 1);
  EXPECT_EQ(text.find("nan", text.find("nan") + 1), std::string::npos);
  EXPECT_EQ(text.find("inf"), std::string::npos);
  EXPECT_EQ(text.find("NaN"), std::string::npos);
  const json out = json::parse(text);  // strict parser.
  EXPECT_TRUE(out["stages"][0]["huge"].is_null());
  EXPECT_TRUE(out["stages"][0]["nan"].is_null());
}

TEST(ReportJson, WritesUnobservableWithStagesAndMessage) {
  Report report;
  report.status = Status::Unobservable("the translation is undetermined");
  report.num_measurements = 6;
  report.stages = {SdWlsStage(MakeSdWlsResult()), RefineStage()};
  std::string text;
  ASSERT_TRUE(ReportJson(report, &text).ok());
  const json out = json::parse(text);
  EXPECT_EQ(out["status"], "unobservable");
  EXPECT_EQ(out["message"], "the translation is undetermined");
  EXPECT_EQ(out["num_measurements"], 6);
  EXPECT_EQ(out["pose"]["x"].get<double>(), 1.27);
  EXPECT_FALSE(out.contains("covariance"));
  EXPECT_EQ(out["stages"].size(), 2u);
  EXPECT_EQ(out["stages"][0]["candidates"].size(), 3u);
  EXPECT_LT(text.find("\"status\""), text.find("\"message\""));
  EXPECT_LT(text.find("\"message\""), text.find("\"pose\""));
  // Messages are repaired to valid UTF-8.
  report.status = Status::Unobservable("bad \xff byte");
  ASSERT_TRUE(ReportJson(report, &text).ok());
  EXPECT_TRUE(IsValidUtf8(json::parse(text)["message"].get<std::string>()));
}

TEST(ReportJson, RejectsOtherStatusesAndEmptyStages) {
  Report report;
  report.stages = {RefineStage()};
  std::string text = "untouched";
  for (const Status& s : {Status::InvalidArgument("x"),
                          Status::SolverFailure("x"), Status::Internal("x")}) {
    report.status = s;
    EXPECT_EQ(ReportJson(report, &text).code(), StatusCode::kInternal);
  }
  report.status = Status::Unobservable("x");
  report.stages.clear();
  EXPECT_EQ(ReportJson(report, &text).code(), StatusCode::kInternal);
  EXPECT_EQ(text, "untouched");
  EXPECT_FALSE(ReportJson(report, nullptr).ok());
}

TEST(StatusJson, WritesStatusAndMessage) {
  json out = json::parse(StatusJson(Status::InvalidArgument("bad \"x\"")));
  EXPECT_EQ(out["status"], "error");
  EXPECT_EQ(out["message"], "bad \"x\"");
  EXPECT_EQ(out.size(), 2u);
  out = json::parse(StatusJson(Status::Unobservable("no rotation")));
  EXPECT_EQ(out["status"], "unobservable");
  EXPECT_EQ(out["message"], "no rotation");
  out = json::parse(StatusJson(Status::SolverFailure("x")));
  EXPECT_EQ(out["status"], "solver_failure");
  // Invalid UTF-8 in a message is repaired, so the output is valid JSON.
  out = json::parse(StatusJson(Status::Internal("bad \xff byte")));
  EXPECT_EQ(out["status"], "internal_error");
  EXPECT_TRUE(IsValidUtf8(out["message"].get<std::string>()));
}

TEST(ExitCode, MapsStatusCodes) {
  EXPECT_EQ(ExitCode(Status::Ok()), 0);
  EXPECT_EQ(ExitCode(Status::InvalidArgument("")), 2);
  EXPECT_EQ(ExitCode(Status::Unobservable("")), 3);
  EXPECT_EQ(ExitCode(Status::SolverFailure("")), 1);
  EXPECT_EQ(ExitCode(Status::Internal("")), 1);
}

}  // namespace
}  // namespace cli
}  // namespace rangepose
