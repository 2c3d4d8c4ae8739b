// The rangepose executable in team mode (.pyfg inputs): exit codes and the
// team JSON, on simulated teams with known truth written as pyfg files.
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
#include "pyfg_io.h"
#include "rangepose/core/angle.h"
#include "rangepose/testing/team_simulation.h"
#include "team_json_io.h"

namespace rangepose {
namespace cli {
namespace {

using cli_test::CliRun;
using cli_test::Dir;
using cli_test::RunCli;

class TeamCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(std::system(("mkdir -p " + Dir()).c_str()), 0);
  }
  void TearDown() override { std::system(("rm -rf " + Dir()).c_str()); }

  // A simulated team written as pyfg; returns the path.
  std::string Write(const sim::TeamSimulation& s, const std::string& name) {
    PyfgFile f;
    f.problem = s.problem;
    f.vertex_poses = s.world_poses;
    const std::string path = Dir() + "/" + name;
    EXPECT_TRUE(WritePyfgFile(f, path).ok());
    return path;
  }
};

sim::TeamSimulation Simulate(int robots, uint64_t seed) {
  sim::TeamSimulationOptions options;
  options.num_robots = robots;
  options.num_nodes = 20;
  std::mt19937_64 rng(seed);
  sim::TeamSimulation s;
  EXPECT_TRUE(sim::SimulateTeam(options, &rng, &s).ok());
  return s;
}

TEST_F(TeamCliTest, AnswersEveryRobotInTheReferenceFrame) {
  const sim::TeamSimulation s = Simulate(4, 5);
  const std::string path = Write(s, "team.pyfg.gz");
  const CliRun r = RunCli("--input=" + path + " --reference=B");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["status"], "ok");
  EXPECT_EQ(j["reference"], "B");
  ASSERT_EQ(j["robots"].size(), 3u);
  for (const auto& robot : j["robots"]) {
    const std::string id = robot["id"];
    const int k = id[0] - 'A';
    EXPECT_EQ(robot["status"], "ok");
    const Pose2 truth = s.TrueFrame(1, k);
    const Eigen::Vector3d d(
        robot["pose"]["x"].get<double>() - truth.x,
        robot["pose"]["y"].get<double>() - truth.y,
        WrapAngle(robot["pose"]["theta"].get<double>() - truth.theta));
    Eigen::Matrix3d c;
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) c(a, b) = robot["covariance"][a][b];
    }
    EXPECT_LT(d.dot(c.ldlt().solve(d)), 14.16) << id;
    EXPECT_EQ(robot["minima"].size(), 1u);
  }
  EXPECT_FALSE(j["stages"].empty());
}

TEST_F(TeamCliTest, UnconnectedRobotExitsThreeWithTheOthersAnswered) {
  sim::TeamSimulation s = Simulate(3, 6);
  std::vector<TeamRange> kept;
  for (const TeamRange& g : s.problem.ranges) {
    if (g.robot_a != 2 && g.robot_b != 2) kept.push_back(g);
  }
  s.problem.ranges = kept;
  const CliRun r = RunCli("--input=" + Write(s, "lost.pyfg"));
  EXPECT_EQ(r.exit_code, 3) << r.output;
  const nlohmann::json j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["status"], "unobservable");
  EXPECT_EQ(j["robots"][0]["status"], "ok");
  EXPECT_EQ(j["robots"][1]["status"], "unobservable");
}

TEST_F(TeamCliTest, BadInputExitsTwoWithFileAndLine) {
  const std::string path = Dir() + "/bad.pyfg";
  {
    std::ofstream out(path);
    out << "VERTEX_SE2 0 A0 0 0 0\nVERTEX_SE2 0 B0 1 0 0\nEDGE_RANGE 0 A0 B0 "
           "x 0.1\n";
  }
  CliRun r = RunCli("--input=" + path);
  EXPECT_EQ(r.exit_code, 2);
  const nlohmann::json j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["status"], "error");
  EXPECT_NE(j["message"].get<std::string>().find(path + ":3:"),
            std::string::npos);
  r = RunCli("--input=" + Write(Simulate(3, 7), "t.pyfg") + " --reference=Z");
  EXPECT_EQ(r.exit_code, 2);
  r = RunCli("--input=" + Dir() + "/missing.pyfg");
  EXPECT_EQ(r.exit_code, 2);
  r = RunCli("--input=" + path + " --init=linear");
  EXPECT_EQ(r.exit_code, 2);  // a two-robot flag in team mode
}

// The same team as pyfg and as team JSON (written by the pyfg mode's
// --write_team_json, and by TeamProblemJson): the same answers.
TEST_F(TeamCliTest, TeamJsonGivesThePyfgAnswers) {
  const sim::TeamSimulation s = Simulate(3, 8);
  const std::string pyfg = Write(s, "team.pyfg");
  const std::string converted = Dir() + "/converted.json";
  const CliRun from_pyfg =
      RunCli("--input=" + pyfg + " --write_team_json=" + converted);
  ASSERT_EQ(from_pyfg.exit_code, 0) << from_pyfg.output;
  const CliRun from_json = RunCli("--input=" + converted);
  ASSERT_EQ(from_json.exit_code, 0) << from_json.output;
  const nlohmann::json a = nlohmann::json::parse(from_pyfg.output);
  const nlohmann::json b = nlohmann::json::parse(from_json.output);
  ASSERT_EQ(a["robots"].size(), b["robots"].size());
  for (size_t r = 0; r < a["robots"].size(); ++r) {
    EXPECT_EQ(a["robots"][r]["id"], b["robots"][r]["id"]);
    for (const char* f : {"x", "y", "theta"}) {
      EXPECT_NEAR(a["robots"][r]["pose"][f].get<double>(),
                  b["robots"][r]["pose"][f].get<double>(), 1e-9);
    }
  }
  // The simulated problem itself (exact values), its reference in the
  // document, and from standard input with --team.
  const std::string direct = Dir() + "/direct.json";
  {
    std::ofstream out(direct);
    out << TeamProblemJson(s.problem, "C");
  }
  const CliRun c = RunCli("--input=" + direct);
  ASSERT_EQ(c.exit_code, 0) << c.output;
  const nlohmann::json j = nlohmann::json::parse(c.output);
  EXPECT_EQ(j["reference"], "C");
  const CliRun piped = RunCli("--team --input=- < " + direct);
  ASSERT_EQ(piped.exit_code, 0) << piped.output;
  const nlohmann::json pj = nlohmann::json::parse(piped.output);
  ASSERT_EQ(pj["robots"].size(), j["robots"].size());
  for (size_t r = 0; r < j["robots"].size(); ++r) {
    for (const char* f : {"x", "y", "theta"}) {
      EXPECT_NEAR(pj["robots"][r]["pose"][f].get<double>(),
                  j["robots"][r]["pose"][f].get<double>(), 1e-9);
    }
  }
  const CliRun b_ref = RunCli("--input=" + direct + " --reference=A");
  ASSERT_EQ(b_ref.exit_code, 0);
  EXPECT_EQ(nlohmann::json::parse(b_ref.output)["reference"], "A");
  for (const auto& robot : j["robots"]) {
    const int k = robot["id"].get<std::string>()[0] - 'A';
    const Pose2 truth = s.TrueFrame(2, k);
    EXPECT_LT(std::abs(robot["pose"]["x"].get<double>() - truth.x), 0.5);
    EXPECT_LT(std::abs(robot["pose"]["y"].get<double>() - truth.y), 0.5);
  }
}

TEST_F(TeamCliTest, BadTeamJsonExitsTwoWithTheFieldPath) {
  const std::string path = Dir() + "/bad.json";
  {
    std::ofstream out(path);
    out << R"({"robots": [{"id": "A", "poses": [[0, 0, 0]]},
                          {"id": "B", "poses": [[0, 0, 0]]}],
               "ranges": [{"from": "A", "from_node": 3, "to": "B",
                           "to_node": 0, "range": 1, "sigma": 0.1}]})";
  }
  CliRun r = RunCli("--input=" + path);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  nlohmann::json j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["status"], "error");
  EXPECT_NE(
      j["message"].get<std::string>().find(path + ": ranges[0].from_node"),
      std::string::npos)
      << j["message"];
  // A value EstimateTeam refuses (sigma <= 0), with the range's index.
  {
    std::ofstream out(path);
    out << R"({"robots": [{"id": "A", "poses": [[0, 0, 0]]},
                          {"id": "B", "poses": [[0, 0, 0]]}],
               "ranges": [{"from": "A", "from_node": 0, "to": "B",
                           "to_node": 0, "range": 1, "sigma": -1}]})";
  }
  r = RunCli("--input=" + path);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  j = nlohmann::json::parse(r.output);
  EXPECT_NE(j["message"].get<std::string>().find("ranges[0].sigma"),
            std::string::npos)
      << j["message"];
  r = RunCli("--input=" + path + " --vertices_as_initial_guess");
  EXPECT_EQ(r.exit_code, 2);  // a pyfg-only flag
  r = RunCli("--team --input=" + Dir() + "/missing.json");
  EXPECT_EQ(r.exit_code, 2);
}

}  // namespace
}  // namespace cli
}  // namespace rangepose
