// pyfg reader and writer (cli/pyfg_io.h).
#include "pyfg_io.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>

#include "rangepose/core/angle.h"
#include "rangepose/testing/team_simulation.h"

namespace rangepose {
namespace cli {
namespace {

// Two robots; B's nodes are listed out of time order; one landmark vertex.
const char kSample[] =
    "# a comment\n"
    "VERTEX_SE2 0.0 A0 5.0 5.0 0.5\n"
    "VERTEX_SE2 1.0 A1 6.0 5.0 0.5\n"
    "VERTEX_SE2 2.0 A2 7.0 5.0 0.5\n"
    "VERTEX_SE2 1.5 B7 1.0 1.0 0.0\n"
    "VERTEX_SE2 0.5 B3 0.0 1.0 0.0\n"
    "VERTEX_XY L0 3.0 4.0\n"
    "\n"
    "EDGE_SE2 0.0 A0 A1 1.0 0.0 0.0 0.01 0 0 0.01 0 0.001\n"
    "EDGE_SE2 1.0 A1 A2 0.0 1.0 1.5707963267948966 0.02 0.001 0 0.02 0 "
    "0.002\n"
    "EDGE_SE2 0.5 B3 B7 1.0 0.0 0.0 0.01 0 0 0.01 0 0.001\n"
    "EDGE_RANGE 0.5 A0 B3 5.5 0.01\n"
    "EDGE_RANGE 1.5 B7 A2 6.0 0.04\n"
    "EDGE_SE2_XY 1.0 A1 L0 1.0 2.0 0.1 0 0.1\n";

TEST(PyfgIoTest, ReadsRobotsChainsAndRanges) {
  PyfgFile f;
  const Status s = ParsePyfg(kSample, "sample.pyfg", {}, &f);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ASSERT_EQ(f.problem.robots.size(), 2u);
  EXPECT_EQ(f.problem.robots[0].id, "A");
  EXPECT_EQ(f.problem.robots[1].id, "B");
  const OdometryChain& a = f.problem.robots[0].odometry;
  ASSERT_EQ(a.poses.size(), 3u);
  // Composed from the identity: (0,0,0), (1,0,0), (1,1,pi/2); not the
  // vertex values.
  EXPECT_NEAR(a.poses[2].x, 1.0, 1e-12);
  EXPECT_NEAR(a.poses[2].y, 1.0, 1e-12);
  EXPECT_NEAR(a.poses[2].theta, M_PI / 2, 1e-12);
  EXPECT_NEAR(a.increment_covariances[1](0, 1), 0.001, 1e-15);
  EXPECT_NEAR(a.increment_covariances[1](1, 0), 0.001, 1e-15);
  EXPECT_NEAR(a.increment_covariances[1](2, 2), 0.002, 1e-15);
  // B sorted by time: B3 then B7.
  EXPECT_EQ(f.node_indices[1][0], 3);
  EXPECT_EQ(f.node_indices[1][1], 7);
  EXPECT_DOUBLE_EQ(f.vertex_poses[1][1].x, 1.0);
  ASSERT_EQ(f.problem.ranges.size(), 2u);
  const TeamRange& r = f.problem.ranges[1];
  EXPECT_EQ(r.robot_a, 1);
  EXPECT_EQ(r.node_a, 1);
  EXPECT_EQ(r.robot_b, 0);
  EXPECT_EQ(r.node_b, 2);
  EXPECT_DOUBLE_EQ(r.sigma, 0.2);
  EXPECT_EQ(f.skipped.at("VERTEX_XY"), 1);
  EXPECT_EQ(f.skipped.at("EDGE_SE2_XY"), 1);
  EXPECT_EQ(f.Warnings().size(), 2u);
  // Frames from the vertices: B's earliest node (B3) in A0's frame.
  const std::vector<Pose2> frames = FramesFromVertices(f, 0);
  const Pose2 expected =
      Pose2{5.0, 5.0, 0.5}.Inverse().Compose({0.0, 1.0, 0.0});
  EXPECT_NEAR(frames[1].x, expected.x, 1e-12);
  EXPECT_NEAR(frames[1].theta, expected.theta, 1e-12);
}

// Replaces line `n` (1-based) of the sample.
std::string WithLine(int n, const std::string& replacement) {
  std::string text = kSample;
  size_t begin = 0;
  for (int i = 1; i < n; ++i) begin = text.find('\n', begin) + 1;
  const size_t end = text.find('\n', begin);
  return text.substr(0, begin) + replacement + text.substr(end);
}

void ExpectError(const std::string& text, const std::string& where,
                 const std::string& what) {
  PyfgFile f;
  const Status s = ParsePyfg(text, "x.pyfg", {}, &f);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << where;
  EXPECT_NE(s.message().find(where), std::string::npos) << s.message();
  EXPECT_NE(s.message().find(what), std::string::npos) << s.message();
}

TEST(PyfgIoTest, BadLinesNameFileAndLine) {
  ExpectError(WithLine(2, "VERTEX_SE2 0.0 A0 5.0 5.0"),
              "x.pyfg:2:", "needs 5 fields");
  ExpectError(WithLine(3, "VERTEX_SE2 1.0 A1 6.0 nan 0.5"),
              "x.pyfg:3:", "not a finite number");
  ExpectError(WithLine(3, "VERTEX_SE2 1.0 a1 6.0 5.0 0.5"),
              "x.pyfg:3:", "not a node id");
  ExpectError(WithLine(3, "VERTEX_SE2 1.0 A0 6.0 5.0 0.5"),
              "x.pyfg:3:", "defined twice");
  ExpectError(WithLine(9, "EDGE_SE2 0.0 A0 A1 1.0 0.0 0.0 -1 0 0 0.01 0 1"),
              "x.pyfg:9:", "covariance");
  ExpectError(WithLine(12, "EDGE_RANGE 0.5 A0 B4 5.5 0.01"),
              "x.pyfg:12:", "B4 has no VERTEX_SE2");
  ExpectError(WithLine(12, "EDGE_RANGE 0.5 A0 B3 -5.5 0.01"),
              "x.pyfg:12:", "range must be > 0");
  ExpectError(WithLine(12, "EDGE_RANGE 0.5 A0 B3 5.5 0"),
              "x.pyfg:12:", "variance must be > 0");
  ExpectError(WithLine(12, "EDGE_RANGE 0.5 A0 L0 5.5 0.01"),
              "x.pyfg:12:", "landmark");
  ExpectError(WithLine(12, "EDGE_RANGE! 0.5 A0 B3 5.5 0.01"),
              "x.pyfg:12:", "not a record type");
  ExpectError(WithLine(10, "# no link A1 -> A2"), "robot A",
              "no EDGE_SE2 from node A1 to A2");
  ExpectError(WithLine(10, "VERTEX_SE2 2.0 L3 7.0 5.0 0.5"),
              "x.pyfg:10:", "reserved for landmarks");
}

TEST(PyfgIoTest, SkipsAndCountsWhatItDoesNotUse) {
  PyfgReadOptions options;
  options.skip_landmark_ranges = true;
  std::string text = WithLine(12, "EDGE_RANGE 0.5 A0 L0 5.5 0.01");
  text +=
      "EDGE_RANGE 0.5 A0 A2 1.0 0.01\nEDGE_SE2 0.0 A0 A2 1 1 0 1 0 0 1 0 1\n"
      "FOO 1 2 3\n";
  PyfgFile f;
  ASSERT_TRUE(ParsePyfg(text, "x", options, &f).ok());
  EXPECT_EQ(f.problem.ranges.size(), 1u);
  EXPECT_EQ(f.skipped.at("EDGE_RANGE (to a landmark)"), 1);
  EXPECT_EQ(f.skipped.at("EDGE_RANGE (within one robot)"), 1);
  EXPECT_EQ(f.skipped.at("EDGE_SE2 (not between consecutive nodes of a robot)"),
            1);
  EXPECT_EQ(f.skipped.at("FOO"), 1);
}

std::string TempPath(const std::string& name) {
  const char* dir = std::getenv("TMPDIR");
  return std::string(dir != nullptr ? dir : "/tmp") + "/rangepose_pyfg_" +
         std::to_string(::getpid()) + "_" + name;
}

// A simulated team written and read back gives the same problem.
TEST(PyfgIoTest, RoundTripsASimulatedTeam) {
  sim::TeamSimulationOptions options;
  options.num_robots = 4;
  options.num_nodes = 12;
  options.range_probability = 0.7;
  std::mt19937_64 rng(3);
  sim::TeamSimulation s;
  ASSERT_TRUE(sim::SimulateTeam(options, &rng, &s).ok());
  PyfgFile out;
  out.problem = s.problem;
  out.vertex_poses = s.world_poses;
  for (int r = 0; r < 4; ++r) {
    out.times.emplace_back();
    for (int k = 0; k < 12; ++k) out.times.back().push_back(3.0 * k);
  }
  for (const std::string name : {"team.pyfg", "team.pyfg.gz"}) {
    const std::string path = TempPath(name);
    ASSERT_TRUE(WritePyfgFile(out, path).ok());
    PyfgFile in;
    const Status st = ReadPyfgFile(path, {}, &in);
    std::remove(path.c_str());
    ASSERT_TRUE(st.ok()) << st.ToString();
    ASSERT_EQ(in.problem.robots.size(), 4u);
    for (int r = 0; r < 4; ++r) {
      const OdometryChain& a = s.problem.robots[r].odometry;
      const OdometryChain& b = in.problem.robots[r].odometry;
      ASSERT_EQ(a.poses.size(), b.poses.size());
      for (size_t k = 0; k < a.poses.size(); ++k) {
        EXPECT_NEAR(a.poses[k].x, b.poses[k].x, 1e-7);
        EXPECT_NEAR(a.poses[k].y, b.poses[k].y, 1e-7);
        EXPECT_NEAR(WrapAngle(a.poses[k].theta - b.poses[k].theta), 0.0, 1e-7);
        EXPECT_NEAR(in.vertex_poses[r][k].x, s.world_poses[r][k].x, 1e-8);
      }
      for (size_t k = 0; k < a.increment_covariances.size(); ++k) {
        EXPECT_TRUE(a.increment_covariances[k].isApprox(
            b.increment_covariances[k], 1e-10));
      }
    }
    ASSERT_EQ(in.problem.ranges.size(), s.problem.ranges.size());
    for (size_t i = 0; i < in.problem.ranges.size(); ++i) {
      const TeamRange& x = s.problem.ranges[i];
      const TeamRange& y = in.problem.ranges[i];
      EXPECT_EQ(x.robot_a, y.robot_a);
      EXPECT_EQ(x.node_a, y.node_a);
      EXPECT_EQ(x.robot_b, y.robot_b);
      EXPECT_EQ(x.node_b, y.node_b);
      EXPECT_NEAR(x.range, y.range, 1e-9);
      EXPECT_NEAR(x.sigma, y.sigma, 1e-12);
    }
  }
}

TEST(PyfgIoTest, BadFilesAreRefused) {
  PyfgFile f;
  EXPECT_EQ(ReadPyfgFile(TempPath("missing.pyfg"), {}, &f).code(),
            StatusCode::kInvalidArgument);
  // A truncated gzip stream.
  const std::string path = TempPath("truncated.pyfg.gz");
  {
    gzFile gz = gzopen(path.c_str(), "wb9");
    std::string big;
    for (int i = 0; i < 2000; ++i) big += kSample;
    gzwrite(gz, big.data(), static_cast<unsigned>(big.size()));
    gzclose(gz);
    std::ifstream in(path, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << bytes.substr(0, bytes.size() / 2);
  }
  const Status s = ReadPyfgFile(path, {}, &f);
  std::remove(path.c_str());
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find(path), std::string::npos) << s.message();
  // The writer refuses ids pyfg cannot hold.
  PyfgFile w;
  ASSERT_TRUE(ParsePyfg(kSample, "x", {}, &w).ok());
  w.problem.robots[1].id = "Bob";
  EXPECT_EQ(WritePyfgFile(w, TempPath("bad.pyfg")).code(),
            StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace cli
}  // namespace rangepose
