// The stream mode: the JSON reader and writer (stream_io.h) and the
// rangepose executable on stream documents (exit codes, the team output,
// dropped ranges, bad documents named by their path).
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>

#include "cli_runner.h"
#include "rangepose/core/angle.h"
#include "rangepose/testing/stream_simulation.h"
#include "stream_io.h"

namespace rangepose {
namespace cli {
namespace {

using nlohmann::json;

using cli_test::CliRun;
using cli_test::Dir;
using cli_test::RunCli;

class StreamCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(std::system(("mkdir -p " + Dir()).c_str()), 0);
  }
  void TearDown() override {
    ASSERT_EQ(std::system(("rm -rf " + Dir()).c_str()), 0);
  }
  std::string WriteFile(const std::string& name, const std::string& text) {
    const std::string path = Dir() + "/" + name;
    std::ofstream(path) << text;
    return path;
  }
};

std::string SmallDocument() {
  return R"({"robots": [
    {"id": "A", "odometry": {"t": [0, 1, 2], "x": [0, 0.5, 1.0],
                             "y": [0, 0, 0.1], "theta": [0, 0.1, 0.2]},
     "odometry_noise": {"along_per_m": 0.02},
     "antennas": {"tag0": [0.2, 0.0], "tag1": [-0.2, 0.0]}},
    {"id": "B", "odometry": {"t": [0, 1, 2], "x": [0, 0, 0],
                             "y": [0, 0.5, 1.0], "theta": [0, 0, 0]}}],
   "ranges": [{"t": 0.5, "from": "A", "to": "B", "range": 2.0, "sigma": 0.1},
              {"t": 2.5, "from": "B", "to": "A", "range": 2.0, "sigma": 0.1}],
   "estimate_range_bias": false, "max_odometry_gap": 1.5, "reference": "B"})";
}

TEST(StreamIoTest, ReadsTheSchemaAndItsOptionalFields) {
  StreamProblem p;
  StreamDocumentOptions o;
  const Status s = ParseStreamJson(SmallDocument(), &p, &o);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(p.robots.size(), 2u);
  EXPECT_EQ(p.robots[0].odometry.y[2], 0.1);
  EXPECT_EQ(p.robots[0].noise.along_per_m, 0.02);
  EXPECT_EQ(p.robots[0].noise.cross_per_m, OdometryNoiseModel().cross_per_m);
  EXPECT_EQ(p.robots[0].antennas.at("tag1"), Eigen::Vector2d(-0.2, 0.0));
  EXPECT_TRUE(p.robots[1].antennas.empty());
  ASSERT_EQ(p.ranges.size(), 2u);
  EXPECT_EQ(p.ranges[0].from_antenna, "");
  EXPECT_EQ(p.ranges[0].to_antenna, "");
  EXPECT_EQ(p.ranges[1].from, "B");
  EXPECT_EQ(o.stream.max_odometry_gap, 1.5);
  EXPECT_EQ(o.reference, "B");
  EXPECT_TRUE(IsStreamDocument(SmallDocument()));
  // Other JSON inputs are not streams: the two-robot input, a team whose
  // robots have poses.
  EXPECT_FALSE(IsStreamDocument(R"({"measurements": []})"));
  EXPECT_FALSE(IsStreamDocument(R"({"robots": [{"id": "A", "poses": []}]})"));
  EXPECT_FALSE(IsStreamDocument("not json"));
}

TEST(StreamIoTest, WriterRoundTrip) {
  sim::StreamSimulationOptions options;
  options.duration = 3.0;
  options.antennas = {{{"t0", Eigen::Vector2d(0.1, 0.2)}}};
  std::mt19937_64 rng(5);
  sim::StreamSimulation sim;
  ASSERT_TRUE(sim::SimulateStream(options, &rng, &sim).ok());
  StreamDocumentOptions written;
  written.stream.max_odometry_gap = 0.5;
  written.reference = "B";
  StreamProblem p;
  StreamDocumentOptions o;
  ASSERT_TRUE(
      ParseStreamJson(StreamDocumentJson(sim.problem, &written), &p, &o).ok());
  EXPECT_EQ(o.stream.max_odometry_gap, 0.5);
  EXPECT_EQ(o.reference, "B");
  ASSERT_EQ(p.robots.size(), sim.problem.robots.size());
  for (size_t r = 0; r < p.robots.size(); ++r) {
    const OdometryStream& a = p.robots[r].odometry;
    const OdometryStream& b = sim.problem.robots[r].odometry;
    ASSERT_EQ(a.t.size(), b.t.size());
    for (size_t k = 0; k < a.t.size(); ++k) {
      EXPECT_NEAR(a.t[k], b.t[k], 1e-9);
      EXPECT_NEAR(a.theta[k], b.theta[k], 1e-9);
    }
    EXPECT_EQ(p.robots[r].antennas.size(),
              sim.problem.robots[r].antennas.size());
  }
  ASSERT_EQ(p.ranges.size(), sim.problem.ranges.size());
  EXPECT_EQ(p.ranges[3].from_antenna, "t0");
  EXPECT_NEAR(p.ranges[3].range, sim.problem.ranges[3].range, 1e-9);
}

TEST(StreamIoTest, BadDocumentsNameThePath) {
  struct Case {
    std::string from, to, message;
  };
  const std::vector<Case> cases = {
      {"\"t\": [0, 1, 2], \"x\"", "\"t\": [0, 1, \"2\"], \"x\"",
       "robots[0].odometry.t[2]: expected a number, got string"},
      {"\"y\": [0, 0.5, 1.0]", "\"y\": 7",
       "robots[1].odometry.y: expected an array of numbers, got number"},
      {"\"along_per_m\"", "\"along_per_mm\"",
       "robots[0].odometry_noise.along_per_mm: unknown field"},
      {"\"tag0\": [0.2, 0.0]", "\"tag0\": [0.2]",
       "robots[0].antennas.tag0: expected [x, y]"},
      {"\"from\": \"B\"", "\"from\": 2", "ranges[1].from: expected a string"},
      {"\"range\": 2.0, \"sigma\": 0.1}]", "\"sigma\": 0.1}]",
       "ranges[1].range: missing"},
      {"\"id\": \"B\", ", "", "robots[1].id: missing"},
      {"\"estimate_range_bias\": false", "\"estimate_range_bias\": 0",
       "estimate_range_bias: expected true or false"},
      {"\"reference\": \"B\"", "\"referense\": \"B\"",
       "referense: unknown field"},
      {"\"max_odometry_gap\": 1.5", "\"max_odometry_gap\": \"1\"",
       "max_odometry_gap: expected a number"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.message);
    std::string text = SmallDocument();
    const size_t at = text.find(c.from);
    ASSERT_NE(at, std::string::npos);
    text.replace(at, c.from.size(), c.to);
    StreamProblem p;
    StreamDocumentOptions o;
    const Status s = ParseStreamJson(text, &p, &o);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(s.message().find(c.message), std::string::npos) << s.message();
  }
}

// Random byte mutations of a valid document never crash the reader or
// BuildTeamProblem; every failure is kInvalidArgument with a message.
TEST(StreamIoTest, MutatedDocumentsNeverCrash) {
  std::mt19937_64 rng(16);
  const std::string good = SmallDocument();
  const std::string alphabet = "0123456789.-e,:[]{}\"ABtxy ";
  int parsed = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string text = good;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const size_t at = rng() % text.size();
      switch (rng() % 3) {
        case 0:
          text[at] = alphabet[rng() % alphabet.size()];
          break;
        case 1:
          text.erase(at, 1);
          break;
        default:
          text.insert(at, 1, alphabet[rng() % alphabet.size()]);
      }
    }
    StreamProblem p;
    StreamDocumentOptions o;
    const Status s = ParseStreamJson(text, &p, &o);
    if (!s.ok()) {
      EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
      EXPECT_FALSE(s.message().empty());
      continue;
    }
    ++parsed;
    StreamTeamProblem built;
    const Status b = BuildTeamProblem(p, o.stream, &built);
    if (!b.ok()) {
      EXPECT_EQ(b.code(), StatusCode::kInvalidArgument);
      EXPECT_FALSE(b.message().empty());
    }
  }
  EXPECT_GT(parsed, 100);  // the mutations also reach BuildTeamProblem
}

// The bundled example: every robot ok, the truth (the simulator with the
// seed and options the file was written with) inside 3 sigma.
TEST_F(StreamCliTest, BundledExample) {
  const CliRun run = RunCli(std::string("--input=") + RANGEPOSE_EXAMPLES_DIR +
                            "/stream_three_robots.json");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const json out = json::parse(run.output);
  EXPECT_EQ(out["status"], "ok");
  EXPECT_EQ(out["reference"], "A");
  EXPECT_EQ(out["dropped_ranges"].size(), 0u);
  EXPECT_FALSE(out.contains("range_bias"));
  sim::StreamSimulationOptions options;  // as examples/simulate_stream
  options.num_robots = 3;
  options.duration = 8.0;
  std::mt19937_64 rng(16);
  sim::StreamSimulation sim;
  ASSERT_TRUE(sim::SimulateStream(options, &rng, &sim).ok());
  ASSERT_EQ(out["robots"].size(), 2u);
  for (int k = 0; k < 2; ++k) {
    const json& robot = out["robots"][k];
    const Pose2 truth = sim.TrueFrame(0, k + 1);
    EXPECT_EQ(robot["id"], sim.problem.robots[k + 1].id);
    EXPECT_EQ(robot["status"], "ok");
    Eigen::Matrix3d c;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) c(i, j) = robot["covariance"][i][j];
    }
    const Eigen::Vector3d e(
        robot["pose"]["x"].get<double>() - truth.x,
        robot["pose"]["y"].get<double>() - truth.y,
        WrapAngle(robot["pose"]["theta"].get<double>() - truth.theta));
    EXPECT_LT(e.dot(c.ldlt().solve(e)), 14.16);  // chi2_3, 99.7%
  }
}

TEST_F(StreamCliTest, ReferenceDroppedRangesAndExitCodes) {
  // --reference and the document's "reference".
  std::string path = WriteFile("small.json", SmallDocument());
  CliRun run = RunCli("--input=" + path);
  ASSERT_FALSE(run.output.empty());
  json out = json::parse(run.output);
  EXPECT_EQ(out["reference"], "B");
  // Range 1 at t = 2.5 is outside both spans: dropped and listed.
  ASSERT_EQ(out["dropped_ranges"].size(), 1u);
  EXPECT_EQ(out["dropped_ranges"][0]["index"], 1);
  EXPECT_NE(out["dropped_ranges"][0]["reason"].get<std::string>().find(
                "outside the odometry span"),
            std::string::npos);
  // One range cannot determine a frame.
  EXPECT_EQ(run.exit_code, 3) << run.output;
  run = RunCli("--input=" + path + " --reference=A");
  EXPECT_EQ(json::parse(run.output)["reference"], "A");
  run = RunCli("--input=" + path + " --reference=Z");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find("--reference=Z: no robot"), std::string::npos);
  // A gap: --max_odometry_gap overrides the document's 1.5 s.
  run = RunCli("--input=" + path + " --max_odometry_gap=0.5");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find("ranges[0] at t = 0.5 falls in a 1 s gap"),
            std::string::npos)
      << run.output;
  // Every range dropped: bad input, listed.
  std::string text = SmallDocument();
  text.replace(text.find("\"t\": 0.5"), 8, "\"t\": 9.5");
  run = RunCli("--input=" + WriteFile("dropped.json", text));
  EXPECT_EQ(run.exit_code, 2);
  out = json::parse(run.output);
  EXPECT_EQ(out["status"], "error");
  EXPECT_EQ(out["dropped_ranges"].size(), 2u);
  // A bad document: exit 2 with the path.
  text = SmallDocument();
  text.replace(text.find("\"t\": [0, 1, 2]"), 14, "\"t\": [0, 1, null]");
  run = RunCli("--input=" + WriteFile("bad.json", text));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find("robots[0].odometry.t[2]: expected a number, got "
                            "null"),
            std::string::npos)
      << run.output;
  // A syntax error in a stream document is reported by the stream reader.
  text = SmallDocument();
  text.replace(text.find("\"reference\""), 1, "");
  run = RunCli("--input=" + WriteFile("syntax.json", text));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find("not valid JSON"), std::string::npos) << run.output;
  // A flag of the pyfg mode is not a stream flag.
  run = RunCli("--input=" + path + " --skip_landmark_ranges");
  EXPECT_EQ(run.exit_code, 2);
}

// Odometry from CSV files (a robot's "odometry_csv"): a header naming t, x,
// y, theta in any order, extra columns ignored, CRLF and blank lines
// accepted; read back exactly.
TEST_F(StreamCliTest, ReadsOdometryCsv) {
  const std::string path = WriteFile(
      "good.csv",
      "theta, t,x,y,v\r\n0.1,0,1.5,-2,9\r\n\r\n0.2,0.02,1.5e0,-2.25,9\n"
      "-3.1,0.04,1.75,-2.5,x\n");
  OdometryStream odometry;
  const Status s = ReadOdometryCsv(path, &odometry);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(odometry.t, (std::vector<double>{0.0, 0.02, 0.04}));
  EXPECT_EQ(odometry.x, (std::vector<double>{1.5, 1.5, 1.75}));
  EXPECT_EQ(odometry.y, (std::vector<double>{-2.0, -2.25, -2.5}));
  EXPECT_EQ(odometry.theta, (std::vector<double>{0.1, 0.2, -3.1}));
}

// Every bad CSV is bad input naming the file and line.
TEST_F(StreamCliTest, BadOdometryCsvIsNamedWithFileAndLine) {
  const std::string header = "t,x,y,theta\n";
  const std::pair<std::string, std::string> cases[] = {
      {"t,x,theta\n0,0,0\n", "bad.csv:1: the header has no column 'y'"},
      {"t,x,y,theta,x\n0,0,0,0,0\n",
       "bad.csv:1: the header names column 'x' twice"},
      {header + "0,0,0,0\n0.1,0,abc,0\n",
       "bad.csv:3: y = 'abc' is not a number"},
      {header + "0,0,0,0\n0.1,0,0\n",
       "bad.csv:3: 3 cells, but the header has 4"},
      {header + "0,0,0,0\n0.1,0,0,0,5\n",
       "bad.csv:3: 5 cells, but the header has 4"},
      {header + "0,0,,0\n", "bad.csv:2: y = '' is not a number"},
      {header + "0,nan,0,0\n", "bad.csv:2: x = 'nan' is not finite"},
      {header + "0,0,0,1e999\n", "bad.csv:2: theta = '1e999' is not finite"},
      {header + "0,0,0,0\n\n0,1,0,0\n",
       "bad.csv:4: t = 0 is not after the previous row's t = 0"},
      {header + "0,0,0,0 rad\n", "bad.csv:2: theta = '0 rad' is not a number"},
      {header, "bad.csv: no rows after the header"},
      {"", "bad.csv: empty"},
  };
  for (const auto& [text, message] : cases) {
    const std::string path = WriteFile("bad.csv", text);
    OdometryStream odometry;
    const Status s = ReadOdometryCsv(path, &odometry);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << text;
    EXPECT_NE(s.message().find(message), std::string::npos)
        << s.message() << "\n  expected: " << message;
  }
  OdometryStream odometry;
  const Status missing = ReadOdometryCsv(Dir() + "/none.csv", &odometry);
  EXPECT_EQ(missing.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(missing.message().find("cannot open"), std::string::npos);
}

// The csv form of the robots' odometry (paths relative to the document's
// folder) gives the same answer as the inline arrays; a bad CSV or both
// forms at once exit 2 with the robot, the file and the line.
TEST_F(StreamCliTest, OdometryCsvThroughTheCommandLine) {
  sim::StreamSimulationOptions options;
  options.num_robots = 3;
  options.duration = 6.0;
  std::mt19937_64 rng(23);
  sim::StreamSimulation sim;
  ASSERT_TRUE(sim::SimulateStream(options, &rng, &sim).ok());
  const std::string inline_path =
      WriteFile("inline.json", StreamDocumentJson(sim.problem, nullptr, 17));
  json doc = json::parse(StreamDocumentJson(sim.problem, nullptr, 17));
  ASSERT_EQ(std::system(("mkdir -p " + Dir() + "/logs").c_str()), 0);
  for (size_t r = 0; r < sim.problem.robots.size(); ++r) {
    const OdometryStream& o = sim.problem.robots[r].odometry;
    std::ostringstream csv;
    csv.precision(17);
    csv << "t,x,y,theta\n";
    for (size_t k = 0; k < o.t.size(); ++k) {
      csv << o.t[k] << "," << o.x[k] << "," << o.y[k] << "," << o.theta[k]
          << "\n";
    }
    const std::string name = "odometry_" + std::to_string(r) + ".csv";
    WriteFile("logs/" + name, csv.str());
    doc["robots"][r].erase("odometry");
    doc["robots"][r]["odometry_csv"] = "logs/" + name;
  }
  const std::string csv_path = WriteFile("csv.json", doc.dump());
  const CliRun a = RunCli("--input=" + inline_path);
  ASSERT_EQ(a.exit_code, 0) << a.output;
  // The test runs in the build folder: the csv paths are the document's.
  const CliRun b = RunCli("--input=" + csv_path);
  ASSERT_EQ(b.exit_code, 0) << b.output;
  const json ja = json::parse(a.output), jb = json::parse(b.output);
  // Equal up to rounding: two runs of the same input may differ in the
  // last bits (ceres::Covariance orders its blocks by address).
  ASSERT_EQ(ja["robots"].size(), jb["robots"].size());
  for (size_t k = 0; k < ja["robots"].size(); ++k) {
    for (const char* c : {"x", "y", "theta"}) {
      EXPECT_NEAR(ja["robots"][k]["pose"][c].get<double>(),
                  jb["robots"][k]["pose"][c].get<double>(), 1e-9)
          << c;
    }
  }
  // A bad cell in robot 1's file.
  WriteFile("logs/odometry_1.csv", "t,x,y,theta\n0,0,0,0\n0.02,0,zero,0\n");
  CliRun run = RunCli("--input=" + csv_path);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find("robots[1].odometry_csv: " + Dir() +
                            "/logs/odometry_1.csv:3: y = 'zero' is not a "
                            "number"),
            std::string::npos)
      << run.output;
  // A missing file, and both forms at once.
  doc["robots"][1]["odometry_csv"] = "logs/none.csv";
  run = RunCli("--input=" + WriteFile("missing.json", doc.dump()));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find("robots[1].odometry_csv: cannot open"),
            std::string::npos)
      << run.output;
  json both = json::parse(StreamDocumentJson(sim.problem, nullptr, 17));
  both["robots"][0]["odometry_csv"] = "logs/odometry_0.csv";
  run = RunCli("--input=" + WriteFile("both.json", both.dump()));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find("robots[0]: has both odometry and odometry_csv"),
            std::string::npos)
      << run.output;
}

// A stream document on standard input (--input=-) is detected and answered
// as from a file; a bad one exits 2 naming standard input.
TEST_F(StreamCliTest, StreamFromStandardInput) {
  const std::string example =
      std::string(RANGEPOSE_EXAMPLES_DIR) + "/stream_three_robots.json";
  const CliRun file = RunCli("--input=" + example);
  const CliRun piped = RunCli("--input=-", example);
  ASSERT_EQ(file.exit_code, 0) << file.output;
  ASSERT_EQ(piped.exit_code, 0) << piped.output;
  const json a = json::parse(file.output), b = json::parse(piped.output);
  EXPECT_EQ(b["status"], "ok");
  EXPECT_TRUE(b.contains("dropped_ranges"));  // the stream mode's output
  ASSERT_EQ(a["robots"].size(), 2u);
  ASSERT_EQ(b["robots"].size(), 2u);
  for (size_t k = 0; k < 2; ++k) {  // equal up to rounding, as above
    EXPECT_EQ(a["robots"][k]["id"], b["robots"][k]["id"]);
    for (const char* c : {"x", "y", "theta"}) {
      EXPECT_NEAR(a["robots"][k]["pose"][c].get<double>(),
                  b["robots"][k]["pose"][c].get<double>(), 1e-9)
          << c;
    }
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        EXPECT_NEAR(a["robots"][k]["covariance"][i][j].get<double>(),
                    b["robots"][k]["covariance"][i][j].get<double>(), 1e-12);
      }
    }
  }
  std::string text = SmallDocument();
  text.replace(text.find("\"t\": [0, 1, 2]"), 14, "\"t\": [0, 1, null]");
  const CliRun bad = RunCli("--input=-", WriteFile("bad.json", text));
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.output.find("standard input: robots[0].odometry.t[2]: "
                            "expected a number"),
            std::string::npos)
      << bad.output;
}

// With estimate_range_bias: one range_bias entry per pair, its fields those
// of TeamRangeBias; observable exactly when the motion inflation is at most
// the default threshold, and then the truth within 3 sigma.
TEST_F(StreamCliTest, RangeBiasOutput) {
  sim::StreamSimulationOptions options;
  options.num_robots = 3;
  options.duration = 10.0;
  options.antennas.assign(3, {{"left", Eigen::Vector2d(0.0, 0.2)},
                              {"right", Eigen::Vector2d(0.0, -0.2)}});
  options.range_bias = 0.15;
  options.estimate_range_bias = true;
  std::mt19937_64 rng(6001);
  sim::StreamSimulation sim;
  ASSERT_TRUE(sim::SimulateStream(options, &rng, &sim).ok());
  const CliRun run = RunCli(
      "--input=" +
      WriteFile("bias.json", StreamDocumentJson(sim.problem, nullptr, 17)));
  ASSERT_NE(run.exit_code, 2) << run.output;
  const json out = json::parse(run.output);
  ASSERT_EQ(out["range_bias"].size(), 3u) << run.output;
  for (const json& b : out["range_bias"]) {
    const double sigma = b["sigma"], known = b["known_geometry_sigma"];
    const double motion = b["motion_inflation"];
    EXPECT_GT(known, 0.0);
    EXPECT_GE(sigma * sigma, motion * known * known * (1.0 - 1e-6));
    EXPECT_EQ(b["observable"].get<bool>(), motion <= 100.0);
    EXPECT_EQ(b.contains("message"), !b["observable"].get<bool>());
    EXPECT_LT(std::abs(b["value"].get<double>() - 0.15), 3.0 * sigma);
  }
}

}  // namespace
}  // namespace cli
}  // namespace rangepose
