// Runs the built `rangepose` executable and checks exit codes and output.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "json_io.h"
#include "rangepose/globalinit/squared_distance_model.h"
#include "rangepose/globalinit/types.h"

namespace rangepose {
namespace cli {
namespace {

using nlohmann::json;

const std::string kCli = RANGEPOSE_CLI_PATH;
const std::string kExamples = RANGEPOSE_EXAMPLES_DIR;

// Truth and SD-WLS (13) global minima of the bundled examples, computed by
// examples/data/generate_two_robots.py (multi-start Gauss-Newton in python,
// independent of the C++ solver); see examples/data/README.md.
const Pose2 kTruth{1.2, -0.9, 2.1};
const Pose2 kSdWlsTwoRobots{1.2689425938492067, -0.91384301513798227,
                            2.0928949353373536};
const double kSdWlsTwoRobotsCost = 1.6408417608661243;
const Pose2 kSdWlsCorrelated{1.1605948357014866, -0.88339301451309404,
                             2.1092949601363462};
const double kSdWlsCorrelatedCost = 1.6165455834180071;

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

std::string Quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

struct RunResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = ::testing::TempDir() + "rangepose_cli_XXXXXX";
    std::vector<char> buf(tmpl.begin(), tmpl.end());
    buf.push_back('\0');
    ASSERT_NE(mkdtemp(buf.data()), nullptr);
    dir_ = buf.data();
  }
  void TearDown() override { std::system(("rm -rf " + Quote(dir_)).c_str()); }

  std::string Path(const std::string& name) const { return dir_ + "/" + name; }

  std::string Temp(const std::string& name, const std::string& text) const {
    WriteFile(Path(name), text);
    return Path(name);
  }

  // Runs the CLI with `args` (already shell-quoted as needed) and optional
  // standard input from a file.
  RunResult Run(const std::string& args,
                const std::string& stdin_path = "") const {
    const std::string out = Path("stdout.txt"), err = Path("stderr.txt");
    std::string cmd =
        Quote(kCli) + " " + args + " >" + Quote(out) + " 2>" + Quote(err);
    if (!stdin_path.empty()) cmd += " <" + Quote(stdin_path);
    const int status = std::system(cmd.c_str());
    RunResult r;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = ReadFile(out);
    r.err = ReadFile(err);
    return r;
  }

  // Expects exit code `code` and a status document with a message that is
  // also on stderr.
  json ExpectStatus(const RunResult& r, int code, const std::string& status,
                    const std::string& message_part = "") const {
    EXPECT_EQ(r.exit_code, code) << r.out << r.err;
    json doc = json::parse(r.out, nullptr, false);
    EXPECT_FALSE(doc.is_discarded()) << "not JSON: " << r.out;
    if (doc.is_discarded()) return doc;
    EXPECT_EQ(doc.value("status", ""), status) << r.out;
    const std::string message = doc.value("message", "");
    EXPECT_FALSE(message.empty()) << r.out;
    EXPECT_NE(r.err.find(message), std::string::npos)
        << "stderr: " << r.err << "\nmessage: " << message;
    if (!message_part.empty()) {
      EXPECT_NE(message.find(message_part), std::string::npos) << message;
    }
    return doc;
  }

  std::string dir_;
};

void ExpectPoseNear(const json& pose, const Pose2& expected, double tol_xy,
                    double tol_theta) {
  EXPECT_NEAR(pose.at("x").get<double>(), expected.x, tol_xy);
  EXPECT_NEAR(pose.at("y").get<double>(), expected.y, tol_xy);
  EXPECT_NEAR(WrapAngle(pose.at("theta").get<double>() - expected.theta), 0.0,
              tol_theta);
}

// A noise-free problem in the paper's setting (N = 6).
std::string NoiseFreeInput(const Pose2& truth) {
  const std::vector<Eigen::Vector2d> u = {
      {0, 0}, {3.1, -1.2}, {5.0, 2.5}, {1.5, 6.0}, {-2.5, 4.0}, {-1.0, -1.5}};
  const std::vector<Eigen::Vector2d> v = {{0, 0},     {-2.0, 3.5}, {1.0, 7.2},
                                          {5.5, 4.0}, {6.0, -1.0}, {2.0, -3.0}};
  json ms = json::array();
  for (std::size_t i = 0; i < u.size(); ++i) {
    const double d = (truth.Transform(v[i]) - u[i]).norm();
    ms.push_back({{"u", {u[i].x(), u[i].y()}},
                  {"v", {v[i].x(), v[i].y()}},
                  {"range", d},
                  {"sigma", 0.05}});
  }
  return json{{"measurements", ms}}.dump();
}

TEST_F(CliTest, SolvesTheBundledExample) {
  const RunResult r = Run("--input=" + Quote(kExamples + "/two_robots.json"));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const json out = json::parse(r.out);
  EXPECT_EQ(out["status"], "ok");
  EXPECT_EQ(out["num_measurements"], 8);
  ExpectPoseNear(out["pose"], kSdWlsTwoRobots, 1e-6, 1e-6);
  ExpectPoseNear(out["pose"], kTruth, 0.15, 0.05);
  EXPECT_NEAR(out["cost"].get<double>(), kSdWlsTwoRobotsCost,
              1e-6 * kSdWlsTwoRobotsCost);
  ASSERT_EQ(out["stages"].size(), 1u);
  const json& stage = out["stages"][0];
  EXPECT_EQ(stage["name"], "sdwls");
  EXPECT_EQ(stage["pose"], out["pose"]);
  EXPECT_EQ(stage["cost"], out["cost"]);
  const json& candidates = stage["candidates"];
  ASSERT_GE(candidates.size(), 1u);
  for (std::size_t i = 1; i < candidates.size(); ++i) {
    EXPECT_LE(candidates[i - 1]["cost"].get<double>(),
              candidates[i]["cost"].get<double>());
  }
  EXPECT_EQ(candidates[0]["x"], out["pose"]["x"]);
  EXPECT_EQ(candidates[0]["cost"], out["cost"]);

  // The reported cost is (13) at the reported pose.
  Problem problem;
  ASSERT_TRUE(
      ParseProblemJson(ReadFile(kExamples + "/two_robots.json"), &problem)
          .ok());
  const Matrix8d M = SdWlsDataMatrix(problem.measurements);
  for (const json& c : candidates) {
    const Pose2 p{c["x"].get<double>(), c["y"].get<double>(),
                  c["theta"].get<double>()};
    EXPECT_NEAR(c["cost"].get<double>(), SdWlsCost(M, p),
                1e-9 * (1.0 + SdWlsCost(M, p)));
  }
}

TEST_F(CliTest, SolvesTheCorrelatedExample) {
  const RunResult r =
      Run("--input=" + Quote(kExamples + "/two_robots_correlated.json"));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const json out = json::parse(r.out);
  ExpectPoseNear(out["pose"], kSdWlsCorrelated, 1e-6, 1e-6);
  ExpectPoseNear(out["pose"], kTruth, 0.15, 0.05);
  EXPECT_NEAR(out["cost"].get<double>(), kSdWlsCorrelatedCost,
              1e-6 * kSdWlsCorrelatedCost);
}

TEST_F(CliTest, OdometryExampleGivesTheSameAnswer) {
  // Same u, v, ranges as two_robots.json, given as poses with covariances.
  const RunResult r =
      Run("--input=" + Quote(kExamples + "/two_robots_odometry.json"));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  ExpectPoseNear(json::parse(r.out)["pose"], kSdWlsTwoRobots, 1e-6, 1e-6);
}

TEST_F(CliTest, LinearInitializer) {
  const RunResult r =
      Run("--init=linear --input=" + Quote(kExamples + "/two_robots.json"));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const json out = json::parse(r.out);
  const json& stage = out["stages"][0];
  EXPECT_EQ(stage["name"], "linear");
  ASSERT_EQ(stage["candidates"].size(), 1u);
  ExpectPoseNear(out["pose"], kTruth, 0.3, 0.1);
  // Its cost is (13) at its pose, so never below the SD-WLS global minimum.
  Problem problem;
  ASSERT_TRUE(
      ParseProblemJson(ReadFile(kExamples + "/two_robots.json"), &problem)
          .ok());
  const Pose2 pose{out["pose"]["x"].get<double>(),
                   out["pose"]["y"].get<double>(),
                   out["pose"]["theta"].get<double>()};
  const double cost = SdWlsCost(SdWlsDataMatrix(problem.measurements), pose);
  EXPECT_NEAR(out["cost"].get<double>(), cost, 1e-9 * cost);
  EXPECT_GE(cost, kSdWlsTwoRobotsCost * (1 - 1e-9));
}

TEST_F(CliTest, NoiseFreeInputRecoversTheTruth) {
  const Pose2 truth{-0.8, 1.1, -2.6};
  const std::string input = Temp("exact.json", NoiseFreeInput(truth));
  for (const char* init : {"sdwls", "linear"}) {
    SCOPED_TRACE(init);
    const RunResult r =
        Run(std::string("--init=") + init + " --input=" + Quote(input));
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    // SD-WLS subtracts sigma^2 from z^2 (eq. 21), so it is not exactly the
    // truth on noise-free ranges; the linear method is.
    const double tol = std::string(init) == "linear" ? 1e-6 : 5e-3;
    ExpectPoseNear(json::parse(r.out)["pose"], truth, tol, tol);
  }
}

TEST_F(CliTest, ReadsStandardInputAndWritesFiles) {
  const std::string example = kExamples + "/two_robots.json";
  RunResult r = Run("--input=-", example);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ExpectPoseNear(json::parse(r.out)["pose"], kSdWlsTwoRobots, 1e-6, 1e-6);

  r = Run("--input - --output " + Quote(Path("out.json")), example);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.out.empty());
  ExpectPoseNear(json::parse(ReadFile(Path("out.json")))["pose"],
                 kSdWlsTwoRobots, 1e-6, 1e-6);

  // Errors go to the output file too.
  r = Run("--input=" + Quote(Temp("empty.json", "")) +
          " --output=" + Quote(Path("err.json")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.out.empty());
  const json err = json::parse(ReadFile(Path("err.json")));
  EXPECT_EQ(err["status"], "error");
  EXPECT_NE(r.err.find(err["message"].get<std::string>()), std::string::npos);
}

TEST_F(CliTest, BadInputExitsWithTwo) {
  const std::string good = ReadFile(kExamples + "/two_robots.json");
  ASSERT_FALSE(good.empty());
  struct Case {
    const char* name;
    std::string text;
    const char* message_part;
  };
  std::string typo = good;
  typo.replace(typo.find("\"sigma\""), 7, "\"sigmaa\"");
  std::string wrong_type = good;
  wrong_type.replace(wrong_type.find("1.607523"), 8, "\"1.6\"");
  const std::vector<Case> cases = {
      {"empty", "", "empty"},
      {"truncated", good.substr(0, good.size() / 2), "invalid JSON"},
      {"non-UTF-8", "{\"measurements\": [\"\xff\xfe\"]}", "invalid JSON"},
      {"binary", std::string("\0\x01\x02\x03", 4), "invalid JSON"},
      {"unknown field", typo, "measurements[0]: unknown field \"sigmaa\""},
      {"wrong type", wrong_type,
       "measurements[4].range: expected a number, got string"},
      {"too few", "{\"measurements\": []}", "need at least 3"},
      {"overflow", "{\"measurements\": [{\"range\": 1e400}]}", "overflow"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const RunResult r = Run("--input=" + Quote(Temp("bad.json", c.text)));
    ExpectStatus(r, 2, "error", c.message_part);
  }
  ExpectStatus(Run("--input=" + Quote(Path("does_not_exist.json"))), 2, "error",
               "cannot open input file");
  ExpectStatus(Run("--input=" + Quote(dir_)), 2, "error", "cannot read");
}

TEST_F(CliTest, UsageErrorsExitWithTwo) {
  const std::string input = "--input=" + Quote(kExamples + "/two_robots.json");
  ExpectStatus(Run(""), 2, "error", "missing --input");
  ExpectStatus(Run(input + " --bogus=1"), 2, "error", "unknown flag");
  ExpectStatus(Run(input + " --nohelp"), 2, "error", "unknown flag");
  ExpectStatus(Run(input + " --flagfile=/dev/null"), 2, "error",
               "unknown flag");
  ExpectStatus(Run(input + " extra.json"), 2, "error", "unexpected argument");
  ExpectStatus(Run(input + " -"), 2, "error", "unexpected argument");
  ExpectStatus(Run("--input"), 2, "error", "needs a value");
  ExpectStatus(Run(input + " --init=ransac"), 2, "error", "sdwls or linear");
  ExpectStatus(Run(input + " --refine=ceres"), 2, "error",
               "Ceres backend is not built yet");
  ExpectStatus(Run(input + " --refine=lm"), 2, "error", "none or ceres");
  ExpectStatus(Run(input + " --help=yes"), 2, "error", "takes no value");
  // --init=linear needs N >= 5.
  std::string four = ReadFile(kExamples + "/two_robots.json");
  json doc = json::parse(four);
  doc["measurements"].erase(doc["measurements"].begin() + 4,
                            doc["measurements"].end());
  ExpectStatus(
      Run("--init=linear --input=" + Quote(Temp("four.json", doc.dump()))), 2,
      "error", "need at least 5");
}

TEST_F(CliTest, HelpAndVersion) {
  for (const char* flag : {"--help", "-help", "--helpshort", "-h"}) {
    SCOPED_TRACE(flag);
    const RunResult r = Run(flag);
    EXPECT_EQ(r.exit_code, 0);
    EXPECT_NE(r.out.find("Usage: rangepose --input=FILE"), std::string::npos);
    EXPECT_NE(r.out.find("Exit status"), std::string::npos);
    EXPECT_NE(r.out.find("--refine"), std::string::npos);
  }
  const RunResult r = Run("--version");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.out.rfind("rangepose ", 0), 0u) << r.out;
}

TEST_F(CliTest, UnobservableExitsWithThree) {
  // Robot 2 never moves in its frame: the rotation is undetermined.
  const std::string text = R"({"measurements": [
      {"u": [0, 0], "v": [1, 1], "range": 1.5, "sigma": 0.05},
      {"u": [3, 1], "v": [1, 1], "range": 2.0, "sigma": 0.05},
      {"u": [1, 4], "v": [1, 1], "range": 3.0, "sigma": 0.05},
      {"u": [-2, 2], "v": [1, 1], "range": 2.5, "sigma": 0.05},
      {"u": [4, -3], "v": [1, 1], "range": 4.0, "sigma": 0.05}]})";
  const std::string input = Quote(Temp("still.json", text));
  for (const char* init : {"sdwls", "linear"}) {
    SCOPED_TRACE(init);
    ExpectStatus(Run(std::string("--init=") + init + " --input=" + input), 3,
                 "unobservable", "all v coincide");
  }
}

}  // namespace
}  // namespace cli
}  // namespace rangepose
