// The online estimator's window problem, kept between updates
// (online_window.h, OnlineEstimator::WindowTeamProblem): after every range
// of a long replay it must equal, to the bit, the team problem that
// BuildTeamProblem builds from scratch on the same window
// (OnlineEstimator::WindowProblem()), through window slides (by count and
// by time), a robot that joins late, a robot whose ranges all leave the
// window, ranges at shared instants and antenna lever arms.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <memory>
#include <random>
#include <vector>

#include "rangepose/solvers/online_estimator.h"
#include "rangepose/solvers/online_replay.h"
#include "rangepose/solvers/stream.h"
#include "rangepose/testing/stream_simulation.h"

namespace rangepose {
namespace {

void ExpectSamePose(const Pose2& a, const Pose2& b, const std::string& where) {
  EXPECT_EQ(a.x, b.x) << where;
  EXPECT_EQ(a.y, b.y) << where;
  EXPECT_EQ(a.theta, b.theta) << where;
}

// Bit-for-bit equality of two built team problems; false at the first
// difference (reported).
bool ExpectSameProblem(const StreamTeamProblem& kept,
                       const StreamTeamProblem& fresh, int step) {
  const std::string at = "after range " + std::to_string(step);
  EXPECT_EQ(kept.node_times, fresh.node_times) << at;
  EXPECT_EQ(kept.stream_range_index, fresh.stream_range_index) << at;
  EXPECT_EQ(kept.robots_without_ranges, fresh.robots_without_ranges) << at;
  EXPECT_TRUE(fresh.dropped_ranges.empty()) << at;
  EXPECT_EQ(kept.team.estimate_range_bias, fresh.team.estimate_range_bias);
  EXPECT_EQ(kept.team.robots.size(), fresh.team.robots.size()) << at;
  EXPECT_EQ(kept.team.ranges.size(), fresh.team.ranges.size()) << at;
  if (testing::Test::HasFailure()) return false;
  for (size_t r = 0; r < fresh.team.robots.size(); ++r) {
    const OdometryChain& a = kept.team.robots[r].odometry;
    const OdometryChain& b = fresh.team.robots[r].odometry;
    EXPECT_EQ(kept.team.robots[r].id, fresh.team.robots[r].id);
    EXPECT_EQ(a.poses.size(), b.poses.size()) << at;
    EXPECT_EQ(a.increment_covariances.size(), b.increment_covariances.size())
        << at;
    if (testing::Test::HasFailure()) return false;
    for (size_t k = 0; k < b.poses.size(); ++k) {
      ExpectSamePose(
          a.poses[k], b.poses[k],
          at + ", robot " + std::to_string(r) + " node " + std::to_string(k));
    }
    for (size_t k = 0; k < b.increment_covariances.size(); ++k) {
      EXPECT_TRUE(a.increment_covariances[k] == b.increment_covariances[k])
          << at << ", robot " << r << " increment " << k << "\n"
          << a.increment_covariances[k] << "\nvs\n"
          << b.increment_covariances[k];
    }
  }
  for (size_t i = 0; i < fresh.team.ranges.size(); ++i) {
    const TeamRange& a = kept.team.ranges[i];
    const TeamRange& b = fresh.team.ranges[i];
    EXPECT_EQ(a.robot_a, b.robot_a) << at << ", range " << i;
    EXPECT_EQ(a.node_a, b.node_a) << at << ", range " << i;
    EXPECT_EQ(a.robot_b, b.robot_b) << at << ", range " << i;
    EXPECT_EQ(a.node_b, b.node_b) << at << ", range " << i;
    EXPECT_EQ(a.range, b.range) << at << ", range " << i;
    EXPECT_EQ(a.sigma, b.sigma) << at << ", range " << i;
    EXPECT_TRUE(a.antenna_a == b.antenna_a) << at << ", range " << i;
    EXPECT_TRUE(a.antenna_b == b.antenna_b) << at << ", range " << i;
  }
  return !testing::Test::HasFailure();
}

TEST(OnlineWindowTest, KeptProblemEqualsAFreshBuildThroughALongReplay) {
  sim::StreamSimulationOptions options;
  options.num_robots = 4;
  options.duration = 90.0;
  options.range_probability = 0.7;  // irregular nodes
  options.antennas = {{{"tag0", {0.2, 0.0}}, {"tag1", {-0.2, 0.0}}},
                      {{"tag0", {0.0, 0.15}}},
                      {},
                      {{"tag0", {0.1, -0.1}}}};
  std::mt19937_64 rng(1618);
  sim::StreamSimulation s;
  ASSERT_TRUE(sim::SimulateStream(options, &rng, &s).ok());
  StreamProblem log = s.problem;
  // D (robot 3) joins at t = 20 s; C (robot 2) stops ranging from 40 to
  // 55 s, long enough for all its ranges to leave the window.
  std::vector<StreamRange> ranges;
  for (const StreamRange& r : log.ranges) {
    const bool d = r.from == "D" || r.to == "D";
    const bool c = r.from == "C" || r.to == "C";
    if (d && r.t < 20.0) continue;
    if (c && r.t > 40.0 && r.t < 55.0) continue;
    ranges.push_back(r);
  }
  log.ranges = ranges;

  OnlineOptions online_options;
  online_options.window = 60;
  // The time limit slides it too (60 ranges span about 1.4 s with every
  // pair ranging, 3 s while C is silent or before D joins).
  online_options.window_seconds = 2.0;
  std::unique_ptr<OnlineEstimator> online;
  ASSERT_TRUE(
      OnlineEstimator::Create(OnlineRobots(log), online_options, &online).ok());
  std::vector<size_t> next(log.robots.size(), 0);
  int compared = 0, kept_path = 0, robot_missing = 0, full_windows = 0,
      time_limited = 0;
  for (size_t i = 0; i < log.ranges.size(); ++i) {
    const StreamRange& range = log.ranges[i];
    // Odometry up to the first sample at or after the range.
    for (size_t q = 0; q < log.robots.size(); ++q) {
      const OdometryStream& o = log.robots[q].odometry;
      size_t& k = next[q];
      while (k < o.t.size() && (k == 0 || o.t[k - 1] < range.t)) {
        ASSERT_TRUE(online
                        ->AddOdometry(log.robots[q].id, o.t[k],
                                      {o.x[k], o.y[k], o.theta[k]})
                        .ok());
        ++k;
      }
    }
    ASSERT_TRUE(online->AddRange(range).ok());
    ASSERT_EQ(online->num_pending_ranges(), 0);
    StreamTeamProblem kept, fresh;
    ASSERT_TRUE(online->WindowTeamProblem(&kept).ok());
    const Status built = BuildTeamProblem(
        online->WindowProblem(), online->WindowStreamOptions(), &fresh);
    ASSERT_TRUE(built.ok()) << built.ToString();
    if (!ExpectSameProblem(kept, fresh, static_cast<int>(i))) break;
    ++compared;
    if (fresh.robots_without_ranges.empty()) {
      ++kept_path;
    } else {
      ++robot_missing;
    }
    full_windows += online->num_window_ranges() == online_options.window;
    time_limited +=
        i >= 200 && online->num_window_ranges() < online_options.window;
  }
  std::printf(
      "ranges %d: kept nodes %d, a robot without ranges %d, full window "
      "%d, shorter by the time limit %d\n",
      compared, kept_path, robot_missing, full_windows, time_limited);
  EXPECT_EQ(compared, static_cast<int>(log.ranges.size()));
  // The kept nodes were used (not only the rebuild for a missing robot),
  // and every situation of the replay occurred.
  EXPECT_GT(kept_path, 2000);
  EXPECT_GT(robot_missing, 100);
  EXPECT_GT(full_windows, 500);
  EXPECT_GT(time_limited, 200);
}

}  // namespace
}  // namespace rangepose
