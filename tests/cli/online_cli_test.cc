// The online mode (cli/online_cli.h): `rangepose --online` on the bundled
// stream document writes one JSON line per range and a final line equal to
// the stream mode's batch answer on the same data (with a window that holds
// the whole document); bad documents exit 2 with a message.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_runner.h"

namespace {

using nlohmann::json;

using rangepose::cli_test::CliRun;
using rangepose::cli_test::Dir;
using rangepose::cli_test::RunCli;

std::vector<json> Lines(const std::string& text) {
  std::vector<json> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    lines.push_back(json::parse(line, nullptr, false));
  }
  return lines;
}

class OnlineCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(std::system(("mkdir -p " + Dir()).c_str()), 0);
  }
  void TearDown() override {
    ASSERT_EQ(std::system(("rm -rf " + Dir()).c_str()), 0);
  }
};

TEST_F(OnlineCliTest, OneLinePerRangeAndTheFinalLineIsTheBatchAnswer) {
  const std::string input =
      std::string(RANGEPOSE_EXAMPLES_DIR) + "/stream_three_robots.json";
  std::ifstream in(input);
  const json document = json::parse(in);
  const size_t num_ranges = document["ranges"].size();
  // A window that holds them all: then the final answer is the batch one.
  const CliRun online = RunCli(
      "--online --window=" + std::to_string(num_ranges) + " --input=" + input);
  const CliRun batch = RunCli("--input=" + input);
  EXPECT_EQ(online.exit_code, batch.exit_code);
  const std::vector<json> lines = Lines(online.output);
  ASSERT_EQ(lines.size(), num_ranges + 1);
  double t = -1e300;
  for (size_t i = 0; i < num_ranges; ++i) {
    ASSERT_FALSE(lines[i].is_discarded()) << i;
    for (const char* key : {"t", "index", "status", "path", "robots"}) {
      EXPECT_TRUE(lines[i].contains(key)) << i << " " << key;
    }
    EXPECT_GE(lines[i]["t"].get<double>(), t);
    t = lines[i]["t"].get<double>();
  }
  // The first answer is not ok (one range), the last is.
  EXPECT_NE(lines.front()["status"], "ok");
  const json& last = lines.back();
  ASSERT_TRUE(last.value("final", false));
  const json want = json::parse(batch.output);
  EXPECT_EQ(last["status"], want["status"]);
  ASSERT_EQ(last["robots"].size(), want["robots"].size());
  for (size_t r = 0; r < want["robots"].size(); ++r) {
    const json& a = last["robots"][r];
    const json& b = want["robots"][r];
    EXPECT_EQ(a["id"], b["id"]);
    EXPECT_EQ(a["status"], b["status"]);
    if (!b.contains("pose")) continue;
    for (const char* c : {"x", "y", "theta"}) {
      EXPECT_NEAR(a["pose"][c].get<double>(), b["pose"][c].get<double>(), 1e-9)
          << b["id"] << " " << c;
    }
  }
}

// With "estimate_range_bias": every answered line has each pair's bias, and
// the final line's equal the stream mode's on the same document.
TEST_F(OnlineCliTest, RangeBiasOnEveryLineAndTheFinalOneIsTheBatchAnswer) {
  std::ifstream in(std::string(RANGEPOSE_EXAMPLES_DIR) +
                   "/stream_three_robots.json");
  json document = json::parse(in);
  document["estimate_range_bias"] = true;
  const std::string input = Dir() + "/biased.json";
  {
    std::ofstream out(input);
    out << document.dump();
  }
  const size_t num_ranges = document["ranges"].size();
  const CliRun online = RunCli(
      "--online --window=" + std::to_string(num_ranges) + " --input=" + input);
  const CliRun batch = RunCli("--input=" + input);
  EXPECT_EQ(online.exit_code, batch.exit_code);
  const std::vector<json> lines = Lines(online.output);
  ASSERT_EQ(lines.size(), num_ranges + 1);
  int warm_with_bias = 0;
  for (size_t i = 0; i < num_ranges; ++i) {
    ASSERT_FALSE(lines[i].is_discarded()) << i;
    if (lines[i]["path"] == "warm") {
      ASSERT_TRUE(lines[i].contains("range_bias")) << i;
      EXPECT_EQ(lines[i]["range_bias"].size(), 3u) << i;
      ++warm_with_bias;
    }
  }
  EXPECT_GT(warm_with_bias, 0);
  const json want = json::parse(batch.output);
  const json& last = lines.back();
  ASSERT_TRUE(want.contains("range_bias"));
  ASSERT_TRUE(last.contains("range_bias"));
  ASSERT_EQ(last["range_bias"].size(), want["range_bias"].size());
  for (size_t p = 0; p < want["range_bias"].size(); ++p) {
    const json& a = last["range_bias"][p];
    const json& b = want["range_bias"][p];
    EXPECT_EQ(a["from"], b["from"]);
    EXPECT_EQ(a["to"], b["to"]);
    EXPECT_EQ(a["observable"], b["observable"]);
    // The same fields as the stream mode's, warm or full.
    for (const char* key :
         {"value", "sigma", "known_geometry_sigma", "motion_inflation"}) {
      ASSERT_TRUE(a.contains(key)) << p << " " << key;
      if (b[key].is_null()) {
        EXPECT_TRUE(a[key].is_null()) << p << " " << key;
        continue;
      }
      EXPECT_NEAR(a[key].get<double>(), b[key].get<double>(), 1e-9)
          << p << " " << key;
    }
  }
}

TEST_F(OnlineCliTest, BadDocumentsExitTwoWithAMessage) {
  const std::string bad = Dir() + "/bad.json";
  {
    std::ofstream out(bad);
    out << R"({"robots": [{"id": "A", "odometry": {"t": [0, 1], "x": [0, 1],
      "y": [0, 0], "theta": [0, 0]}}, {"id": "B", "odometry": {"t": [0, 1],
      "x": [0, 0], "y": [0, 1], "theta": [0, 0]}}],
      "ranges": [{"t": 0.5, "from": "A", "to": "Z", "range": 1.0,
                  "sigma": 0.1}]})";
  }
  const CliRun r = RunCli("--online --input=" + bad);
  EXPECT_EQ(r.exit_code, 2);
  const std::vector<json> lines = Lines(r.output);
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.back()["status"], "error");
  EXPECT_NE(lines.back()["message"].get<std::string>().find("'Z'"),
            std::string::npos)
      << lines.back()["message"];
  const CliRun missing = RunCli("--online --input=" + Dir() + "/none.json");
  EXPECT_EQ(missing.exit_code, 2);
  const CliRun flag = RunCli("--online --bogus --input=" + bad);
  EXPECT_EQ(flag.exit_code, 2);
  const CliRun window = RunCli("--online --window=2 --input=" + bad);
  EXPECT_EQ(window.exit_code, 2);
  EXPECT_NE(window.output.find("--window=2"), std::string::npos);
}

// The same replay from standard input (--input=-) and from a document whose
// robots give their odometry as CSV files (paths relative to the
// document's folder, not to the current one): as many lines, each range's
// status the same, the final answer equal to the file's.
TEST_F(OnlineCliTest, StandardInputAndOdometryCsvGiveTheSameReplay) {
  const std::string input =
      std::string(RANGEPOSE_EXAMPLES_DIR) + "/stream_three_robots.json";
  json doc;
  {
    std::ifstream in(input);
    doc = json::parse(in);
  }
  ASSERT_EQ(std::system(("mkdir -p " + Dir() + "/sub/logs").c_str()), 0);
  for (size_t r = 0; r < doc["robots"].size(); ++r) {
    const json& o = doc["robots"][r]["odometry"];
    const std::string name = "logs/odometry_" + std::to_string(r) + ".csv";
    std::ofstream csv(Dir() + "/sub/" + name);
    csv.precision(17);
    csv << "t,x,y,theta\n";
    for (size_t k = 0; k < o["t"].size(); ++k) {
      csv << o["t"][k].get<double>() << "," << o["x"][k].get<double>() << ","
          << o["y"][k].get<double>() << "," << o["theta"][k].get<double>()
          << "\n";
    }
    doc["robots"][r].erase("odometry");
    doc["robots"][r]["odometry_csv"] = name;
  }
  const std::string csv_doc = Dir() + "/sub/csv.json";
  {
    std::ofstream out(csv_doc);
    out << doc.dump();
  }
  const CliRun file = RunCli("--online --input=" + input);
  ASSERT_EQ(file.exit_code, 0) << file.output;
  const std::vector<json> want = Lines(file.output);
  for (const CliRun& run : {RunCli("--online --input=-", input),
                            RunCli("--online --input=" + csv_doc)}) {
    ASSERT_EQ(run.exit_code, 0) << run.output;
    const std::vector<json> got = Lines(run.output);
    ASSERT_EQ(got.size(), want.size());
    for (size_t i = 0; i < want.size(); ++i) {
      ASSERT_FALSE(got[i].is_discarded()) << i;
      EXPECT_EQ(got[i]["status"], want[i]["status"]) << i;
    }
    const json& a = got.back();
    const json& b = want.back();
    ASSERT_EQ(a["robots"].size(), b["robots"].size());
    for (size_t r = 0; r < b["robots"].size(); ++r) {
      if (!b["robots"][r].contains("pose")) continue;
      for (const char* c : {"x", "y", "theta"}) {
        EXPECT_NEAR(a["robots"][r]["pose"][c].get<double>(),
                    b["robots"][r]["pose"][c].get<double>(), 1e-9)
            << r << " " << c;
      }
    }
  }
  // Bad input on standard input is named so.
  const std::string bad = Dir() + "/bad.json";
  {
    std::ofstream out(bad);
    out << R"({"robots": [{"id": "A"}], "ranges": []})";
  }
  const CliRun r = RunCli("--online --input=-", bad);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("standard input: "), std::string::npos) << r.output;
}

}  // namespace
