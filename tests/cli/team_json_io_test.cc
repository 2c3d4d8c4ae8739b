// The team JSON reader and writer (cli/team_json_io.h): the problem it
// reads against the one it came from (a simulated team and its pyfg file),
// and bad inputs, each with the path of the field at fault.
#include "team_json_io.h"

#include <gtest/gtest.h>

#include <random>
#include <string>

#include "pyfg_io.h"
#include "rangepose/testing/team_simulation.h"

namespace rangepose {
namespace cli {
namespace {

TeamProblem SimulatedTeam() {
  sim::TeamSimulationOptions options;
  options.num_robots = 3;
  options.num_nodes = 8;
  options.range_probability = 0.7;
  std::mt19937_64 rng(77);
  sim::TeamSimulation s;
  EXPECT_TRUE(sim::SimulateTeam(options, &rng, &s).ok());
  return s.problem;
}

void ExpectSameProblem(const TeamProblem& a, const TeamProblem& b) {
  ASSERT_EQ(a.robots.size(), b.robots.size());
  for (size_t r = 0; r < a.robots.size(); ++r) {
    EXPECT_EQ(a.robots[r].id, b.robots[r].id);
    const OdometryChain& ca = a.robots[r].odometry;
    const OdometryChain& cb = b.robots[r].odometry;
    ASSERT_EQ(ca.poses.size(), cb.poses.size());
    ASSERT_EQ(ca.increment_covariances.size(), cb.increment_covariances.size());
    for (size_t k = 0; k < ca.poses.size(); ++k) {
      EXPECT_EQ(ca.poses[k].x, cb.poses[k].x);
      EXPECT_EQ(ca.poses[k].y, cb.poses[k].y);
      EXPECT_EQ(ca.poses[k].theta, cb.poses[k].theta);
    }
    for (size_t k = 0; k < ca.increment_covariances.size(); ++k) {
      EXPECT_EQ(ca.increment_covariances[k], cb.increment_covariances[k]);
    }
  }
  ASSERT_EQ(a.ranges.size(), b.ranges.size());
  for (size_t i = 0; i < a.ranges.size(); ++i) {
    EXPECT_EQ(a.ranges[i].robot_a, b.ranges[i].robot_a);
    EXPECT_EQ(a.ranges[i].robot_b, b.ranges[i].robot_b);
    EXPECT_EQ(a.ranges[i].node_a, b.ranges[i].node_a);
    EXPECT_EQ(a.ranges[i].node_b, b.ranges[i].node_b);
    EXPECT_EQ(a.ranges[i].range, b.ranges[i].range);
    EXPECT_EQ(a.ranges[i].sigma, b.ranges[i].sigma);
  }
}

TEST(TeamJsonIoTest, RoundTripsAProblemExactly) {
  const TeamProblem team = SimulatedTeam();
  const std::string text = TeamProblemJson(team, "B");
  EXPECT_TRUE(IsTeamJson(text));
  TeamProblem back;
  std::string reference;
  ASSERT_TRUE(ParseTeamJson(text, &back, &reference).ok());
  EXPECT_EQ(reference, "B");
  ExpectSameProblem(team, back);
}

// pyfg -> TeamProblem -> team JSON -> TeamProblem: the same problem as the
// pyfg reader gives (the pyfg's values have 9 decimals, the JSON keeps
// them exactly).
TEST(TeamJsonIoTest, PyfgToTeamJsonRoundTrip) {
  PyfgFile file;
  file.problem = SimulatedTeam();
  Status status;
  const std::string pyfg = FormatPyfg(file, &status);
  ASSERT_TRUE(status.ok()) << status.ToString();
  PyfgFile read;
  ASSERT_TRUE(ParsePyfg(pyfg, "team.pyfg", PyfgReadOptions(), &read).ok());
  TeamProblem back;
  ASSERT_TRUE(
      ParseTeamJson(TeamProblemJson(read.problem, ""), &back, nullptr).ok());
  ExpectSameProblem(read.problem, back);
}

TEST(TeamJsonIoTest, AcceptsFlatCovariancesAndOmittedOnes) {
  const std::string text = R"({"robots": [
      {"id": "A", "poses": [[0, 0, 0], [1, 0, 0.1]],
       "increment_covariances": [[1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 1e-5]]},
      {"id": "B", "poses": [[0, 0, 0]]}],
    "ranges": [{"from": "B", "from_node": 0, "to": "A", "to_node": 1,
                "range": 2.5, "sigma": 0.1}]})";
  TeamProblem p;
  std::string reference = "unchanged";
  ASSERT_TRUE(ParseTeamJson(text, &p, &reference).ok());
  EXPECT_TRUE(reference.empty());
  ASSERT_EQ(p.robots[0].odometry.increment_covariances.size(), 1u);
  EXPECT_EQ(p.robots[0].odometry.increment_covariances[0](2, 2), 1e-5);
  EXPECT_EQ(p.robots[0].odometry.increment_covariances[0](0, 1), 0.0);
  ASSERT_EQ(p.ranges.size(), 1u);
  EXPECT_EQ(p.ranges[0].robot_a, 1);
  EXPECT_EQ(p.ranges[0].node_b, 1);
}

TEST(TeamJsonIoTest, TellsTeamJsonFromOtherDocuments) {
  EXPECT_FALSE(IsTeamJson(R"({"measurements": []})"));
  EXPECT_FALSE(IsTeamJson(R"({"robots": [{"id": "A", "odometry": {}}]})"));
  EXPECT_FALSE(IsTeamJson("not json"));
  EXPECT_FALSE(IsTeamJson(R"({"robots": []})"));
  EXPECT_TRUE(IsTeamJson(R"({"robots": [{"poses": []}]})"));
}

TEST(TeamJsonIoTest, BadInputNamesTheField) {
  const std::string chain_a =
      R"({"id": "A", "poses": [[0, 0, 0], [1, 0, 0]],
          "increment_covariances": [[[1e-4, 0, 0], [0, 1e-4, 0], [0, 0, 1e-5]]]})";
  const std::string robot_b = R"({"id": "B", "poses": [[0, 0, 0], [1, 1, 0]],
          "increment_covariances": [[1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 1e-5]]})";
  const std::string range =
      R"({"from": "A", "from_node": 0, "to": "B", "to_node": 1, "range": 2, "sigma": 0.1})";
  auto doc = [&](const std::string& a, const std::string& b,
                 const std::string& r, const std::string& extra = "") {
    return R"({"robots": [)" + a + ", " + b + R"(], "ranges": [)" + r + "]" +
           extra + "}";
  };
  TeamProblem p;
  ASSERT_TRUE(ParseTeamJson(doc(chain_a, robot_b, range), &p, nullptr).ok());
  const struct {
    std::string text;
    std::string expected;  // in the message
  } cases[] = {
      {"{", "not valid JSON"},
      {"[1]", "top level: expected an object"},
      {doc(chain_a, robot_b, range, R"(, "frames": 1)"),
       "top level: unknown field \"frames\""},
      {R"({"robots": [)" + chain_a + "]}", "at least 2 robots"},
      {doc(chain_a, R"({"id": "A", "poses": [[0, 0, 0]]})", range),
       "robots[1].id: \"A\" is used twice"},
      {doc(chain_a, R"({"poses": [[0, 0, 0]]})", range), "robots[1].id"},
      {doc(chain_a, R"({"id": "B", "poses": [[0, 0]]})", range),
       "robots[1].poses[0]: expected [x, y, theta]"},
      {doc(chain_a, R"({"id": "B", "poses": [[0, 0, "x"]]})", range),
       "robots[1].poses[0][2]: expected a number, got a string"},
      {doc(chain_a, R"({"id": "B", "poses": [[0, 0, 0], [1, 0, 0]]})", range),
       "robots[1].increment_covariances: missing"},
      {doc(chain_a,
           R"({"id": "B", "poses": [[0, 0, 0], [1, 0, 0]],
               "increment_covariances": [[1, 0, 0]]})",
           range),
       "robots[1].increment_covariances[0][0]: expected a row of 3 numbers"},
      {doc(chain_a,
           R"({"id": "B", "poses": [[0, 0, 0], [1, 0, 0]],
               "increment_covariances": []})",
           range),
       "robots[1].increment_covariances: expected an array of 1"},
      {doc(chain_a, R"({"id": "B", "poses": [[0, 0, 0]], "odometry": {}})",
           range),
       "robots[1]: unknown field \"odometry\""},
      {doc(chain_a, robot_b,
           R"({"from": "A", "from_node": 0, "to": "C", "to_node": 1, "range": 2, "sigma": 0.1})"),
       "ranges[0].to: no robot has the id \"C\""},
      {doc(chain_a, robot_b,
           R"({"from": "A", "from_node": 2, "to": "B", "to_node": 1, "range": 2, "sigma": 0.1})"),
       "ranges[0].from_node: must be a node index, an integer in 0..1"},
      {doc(chain_a, robot_b,
           R"({"from": "A", "from_node": 0.5, "to": "B", "to_node": 1, "range": 2, "sigma": 0.1})"),
       "ranges[0].from_node"},
      {doc(chain_a, robot_b,
           R"({"from": "A", "from_node": 0, "to": "B", "to_node": 1, "range": 2})"),
       "ranges[0]: missing \"sigma\""},
      {doc(chain_a, robot_b,
           R"({"from": "A", "from_node": 0, "to": "B", "to_node": 1, "range": null, "sigma": 0.1})"),
       "ranges[0].range: expected a number, got null"},
      {doc(chain_a, robot_b, range, R"(, "reference": "Q")"),
       "reference: expected the id of one of the robots"},
  };
  for (const auto& c : cases) {
    const Status s = ParseTeamJson(c.text, &p, nullptr);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << c.text;
    EXPECT_NE(s.message().find(c.expected), std::string::npos)
        << "message: " << s.message() << "\nexpected: " << c.expected;
  }
}

}  // namespace
}  // namespace cli
}  // namespace rangepose
