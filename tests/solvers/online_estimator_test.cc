// OnlineEstimator (solvers/online_estimator.h) on simulated logs
// (testing/stream_simulation.h): the final answer against EstimateStream on
// the same window built independently, the warm path against EstimateStream
// (Ceres) on the same window, the status progression and the truth, bounded
// memory, held and dropped ranges, and every bad input's message.
#include "rangepose/solvers/online_estimator.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "rangepose/core/angle.h"
#include "rangepose/globalinit/odometry.h"
#include "rangepose/solvers/online_replay.h"
#include "rangepose/solvers/stream.h"
#include "rangepose/testing/stream_simulation.h"

namespace rangepose {
namespace {

sim::StreamSimulation Simulate(int robots, double duration, uint64_t seed) {
  sim::StreamSimulationOptions options;
  options.num_robots = robots;
  options.duration = duration;
  std::mt19937_64 rng(seed);
  sim::StreamSimulation s;
  EXPECT_TRUE(sim::SimulateStream(options, &rng, &s).ok());
  return s;
}

std::unique_ptr<OnlineEstimator> MakeOnline(const StreamProblem& stream,
                                            const OnlineOptions& options) {
  std::unique_ptr<OnlineEstimator> online;
  const Status s =
      OnlineEstimator::Create(OnlineRobots(stream), options, &online);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return online;
}

// The window's data built from the whole log, independently of the
// estimator's bookkeeping: the last `window` ranges (all ranges of the
// simulated log are valid and covered) and all the odometry.
StreamProblem LastRanges(const StreamProblem& log, int window) {
  StreamProblem p = log;
  const int n = static_cast<int>(log.ranges.size());
  p.ranges.assign(log.ranges.begin() + std::max(0, n - window),
                  log.ranges.end());
  return p;
}

// The true pose of robot r at time t: the simulator's motion is a constant
// twist between samples, which SE(2) interpolation reproduces exactly.
Pose2 TrueWorldPose(const sim::StreamSimulation& s, int r, double t) {
  const std::vector<double>& ts = s.problem.robots[r].odometry.t;
  auto hi = std::lower_bound(ts.begin(), ts.end(), t);
  EXPECT_TRUE(hi != ts.end());
  const size_t k = hi - ts.begin();
  if (*hi == t || k == 0) return s.world_poses[r][k];
  return InterpolatePose(ts[k - 1], s.world_poses[r][k - 1], ts[k],
                         s.world_poses[r][k], t);
}

double Nees(const Pose2& estimate, const Pose2& truth,
            const Eigen::Matrix3d& covariance) {
  const Eigen::Vector3d e(estimate.x - truth.x, estimate.y - truth.y,
                          WrapAngle(estimate.theta - truth.theta));
  return e.dot(covariance.ldlt().solve(e));
}

TEST(OnlineEstimatorTest, FinalAnswerEqualsBatchOnTheWindow) {
  const sim::StreamSimulation s = Simulate(3, 30.0, 11);
  OnlineOptions options;
  options.window = 200;
  auto online = MakeOnline(s.problem, options);
  OnlineResult last;
  ASSERT_TRUE(ReplayStream(s.problem, online.get(), nullptr, &last).ok());
  ASSERT_TRUE(online->dropped_ranges().empty());
  EXPECT_EQ(last.path, OnlinePath::kFull);
  EXPECT_EQ(last.window_ranges, 200);
  const StreamResult batch =
      EstimateStream(LastRanges(s.problem, 200), online->WindowStreamOptions());
  ASSERT_EQ(batch.status.code(), last.status.code()) << batch.status.ToString();
  ASSERT_EQ(batch.team.robots.size(), last.team.robots.size());
  for (size_t r = 0; r < batch.team.robots.size(); ++r) {
    const TeamRobotResult& a = batch.team.robots[r];
    const TeamRobotResult& b = last.team.robots[r];
    EXPECT_EQ(a.status.code(), b.status.code()) << a.id;
    EXPECT_NEAR(a.frame.x, b.frame.x, 1e-9) << a.id;
    EXPECT_NEAR(a.frame.y, b.frame.y, 1e-9) << a.id;
    EXPECT_NEAR(WrapAngle(a.frame.theta - b.frame.theta), 0.0, 1e-9) << a.id;
    EXPECT_LT((a.covariance - b.covariance).norm(), 1e-9) << a.id;
  }
}

// Every answer along a simulated log: unobservable before enough data, ok
// later; the warm path's answer is the optimum Ceres finds on the same
// window (EstimateStream); at the end the truth is within 3 sigma.
TEST(OnlineEstimatorTest, StatusProgressesAndWarmPathMatchesBatch) {
  const sim::StreamSimulation s = Simulate(3, 40.0, 5);
  OnlineOptions options;
  options.window = 150;
  auto online = MakeOnline(s.problem, options);
  std::vector<OnlineResult> results;
  int warm = 0, full = 0, compared = 0, batch_ambiguous = 0, warm_lower = 0;
  ASSERT_TRUE(ReplayStream(
                  s.problem, online.get(),
                  [&](int i, const OnlineResult& r) {
                    results.push_back(r);
                    warm += r.path == OnlinePath::kWarm;
                    full += r.path == OnlinePath::kFull;
                    // Every 100th range on the warm path: the batch optimum.
                    if (r.path != OnlinePath::kWarm || i % 100 != 0) return;
                    ++compared;
                    const StreamResult batch = EstimateStream(
                        online->WindowProblem(), online->WindowStreamOptions());
                    // The warm path does not run the ambiguity check
                    // (docs/online.md, Limitations): the batch may find
                    // another minimum; its best must still be the warm one.
                    ASSERT_TRUE(batch.status.ok() ||
                                batch.status.code() == StatusCode::kAmbiguous)
                        << batch.status.ToString();
                    if (!batch.status.ok()) {
                      ++batch_ambiguous;
                      return;
                    }
                    // The same joint cost (online_warm_test checks it
                    // against EstimateTeam's): the warm answer is never
                    // worse than the batch's; when lower, the batch's joint
                    // solve stopped in a worse minimum, which the warm
                    // start from the previous window avoided.
                    const double tol = 1e-6 * (1.0 + batch.team.cost);
                    EXPECT_LE(r.team.cost, batch.team.cost + tol) << i;
                    if (r.team.cost < batch.team.cost - tol) {
                      ++warm_lower;
                      return;
                    }
                    for (size_t q = 0; q < r.team.robots.size(); ++q) {
                      if (static_cast<int>(q) == r.team.reference) continue;
                      const TeamRobotResult& a = batch.team.robots[q];
                      const TeamRobotResult& b = r.team.robots[q];
                      // Within 0.03 sigma (warm_tolerance: 0.05 sigma).
                      EXPECT_LT(Nees(b.frame, a.frame, a.covariance), 1e-3)
                          << i << " " << a.id;
                      EXPECT_LT((a.covariance - b.covariance).norm(),
                                1e-2 * a.covariance.norm())
                          << i << " " << a.id;
                    }
                  },
                  nullptr)
                  .ok());
  ASSERT_FALSE(results.empty());
  EXPECT_EQ(results.front().status.code(), StatusCode::kUnobservable);
  const OnlineResult& last = results.back();
  ASSERT_TRUE(last.status.ok()) << last.status.ToString();
  EXPECT_GT(compared, batch_ambiguous + warm_lower);
  EXPECT_GT(warm, 10 * full) << "warm " << warm << ", full " << full;
  // The truth of the window's frames (each robot's pose at its first range
  // in the window).
  const int ref = options.stream.team.reference;
  const Pose2 ref_anchor = TrueWorldPose(s, ref, last.anchor_times[ref]);
  for (size_t r = 0; r < last.team.robots.size(); ++r) {
    if (static_cast<int>(r) == ref) continue;
    const Pose2 truth = ref_anchor.Inverse().Compose(
        TrueWorldPose(s, static_cast<int>(r), last.anchor_times[r]));
    const TeamRobotResult& robot = last.team.robots[r];
    ASSERT_TRUE(robot.has_covariance);
    EXPECT_LT(Nees(robot.frame, truth, robot.covariance), 14.16) << robot.id;
  }
  std::printf(
      "updates %zu: warm %d, full %d (%.1f%%); warm answers compared with the "
      "batch: %d, of which the batch called %d ambiguous, and %d had a lower "
      "cost than the batch's\n",
      results.size(), warm, full, 100.0 * full / results.size(), compared,
      batch_ambiguous, warm_lower);
}

TEST(OnlineEstimatorTest, MemoryStaysBoundedOnALongLog) {
  const sim::StreamSimulation s = Simulate(2, 400.0, 3);
  OnlineOptions options;
  options.window = 50;
  auto online = MakeOnline(s.problem, options);
  const StreamProblem& p = s.problem;
  size_t k[2] = {0, 0};
  int max_window = 0, max_pending = 0, max_samples = 0, max_late = 0;
  for (size_t i = 0; i < p.ranges.size(); ++i) {
    for (int r = 0; r < 2; ++r) {
      const OdometryStream& o = p.robots[r].odometry;
      while (k[r] < o.t.size() &&
             (k[r] == 0 || o.t[k[r] - 1] < p.ranges[i].t)) {
        ASSERT_TRUE(online
                        ->AddOdometry(p.robots[r].id, o.t[k[r]],
                                      {o.x[k[r]], o.y[k[r]], o.theta[k[r]]})
                        .ok());
        ++k[r];
      }
    }
    ASSERT_TRUE(online->AddRange(p.ranges[i]).ok());
    max_window = std::max(max_window, online->num_window_ranges());
    max_pending = std::max(max_pending, online->num_pending_ranges());
    for (int r = 0; r < 2; ++r) {
      const int n = online->num_odometry_samples(r);
      max_samples = std::max(max_samples, n);
      if (i > p.ranges.size() / 2) max_late = std::max(max_late, n);
    }
  }
  EXPECT_GT(p.ranges.size(), 3000u);
  EXPECT_EQ(max_window, 50);
  EXPECT_LE(max_pending, 1);
  // 50 ranges at 10 Hz span 5 s, odometry_history_seconds is 5 s: at 50 Hz
  // about 250 samples, whatever the log's length (20000 samples per robot).
  EXPECT_LE(max_samples, 260);
  EXPECT_LE(max_late, max_samples);
  EXPECT_TRUE(online->dropped_ranges().empty());
}

// Two robots with a few odometry samples, for the input checks.
class OnlineInputTest : public ::testing::Test {
 protected:
  void SetUp() override {
    OnlineRobot a{"A", {}, {{"tag0", Eigen::Vector2d(0.2, 0.0)}}};
    OnlineRobot b{"B", {}, {}};
    robots_ = {a, b};
    ASSERT_TRUE(
        OnlineEstimator::Create(robots_, OnlineOptions(), &online_).ok());
    for (int k = 0; k <= 10; ++k) {
      ASSERT_TRUE(online_->AddOdometry("A", 0.1 * k, {0.05 * k, 0, 0}).ok());
      ASSERT_TRUE(online_->AddOdometry("B", 0.1 * k, {0, 0.05 * k, 0}).ok());
    }
  }
  void ExpectRefused(const Status& s, const std::string& text) {
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
    EXPECT_NE(s.message().find(text), std::string::npos) << s.message();
    EXPECT_EQ(online_->num_window_ranges(), window_);
    EXPECT_EQ(online_->num_pending_ranges(), 0);
    EXPECT_EQ(online_->num_odometry_samples(0), 11);
    EXPECT_EQ(online_->num_odometry_samples(1), 11);
  }
  StreamRange Range(double t) const { return {t, "A", "B", "", "", 2.0, 0.1}; }

  std::vector<OnlineRobot> robots_;
  std::unique_ptr<OnlineEstimator> online_;
  int window_ = 0;
};

TEST_F(OnlineInputTest, BadOdometryIsRefusedAndChangesNothing) {
  const double nan = std::nan("");
  ExpectRefused(online_->AddOdometry("C", 2.0, {}), "unknown robot 'C'");
  ExpectRefused(online_->AddOdometry("A", nan, {}), "t is not finite");
  ExpectRefused(online_->AddOdometry("A", 2.0, {nan, 0, 0}), "not finite");
  ExpectRefused(online_->AddOdometry("A", 2.0, {0, 0, INFINITY}), "not finite");
  // Out of order and repeated times.
  ExpectRefused(online_->AddOdometry("A", 0.5, {}), "strictly increasing");
  ExpectRefused(online_->AddOdometry("B", 1.0, {}), "strictly increasing");
  EXPECT_TRUE(online_->AddOdometry("A", 1.1, {0.55, 0, 0}).ok());
}

TEST_F(OnlineInputTest, BadRangesAreRefusedAndChangeNothing) {
  ASSERT_TRUE(online_->AddRange(Range(0.55)).ok());
  window_ = 1;
  StreamRange r = Range(0.6);
  r.from = "Z";
  ExpectRefused(online_->AddRange(r), "unknown robot from = 'Z'");
  r = Range(0.6);
  r.to = "Z";
  ExpectRefused(online_->AddRange(r), "unknown robot to = 'Z'");
  r = Range(0.6);
  r.to = "A";
  ExpectRefused(online_->AddRange(r), "same robot");
  r = Range(0.6);
  r.from_antenna = "tag9";
  ExpectRefused(online_->AddRange(r), "no antenna from_antenna = 'tag9'");
  r = Range(0.6);
  r.to_antenna = "tag0";  // B has no antennas
  ExpectRefused(online_->AddRange(r), "no antenna to_antenna = 'tag0'");
  r = Range(0.6);
  r.range = -1.0;
  ExpectRefused(online_->AddRange(r), "range must be finite and > 0");
  r.range = std::nan("");
  ExpectRefused(online_->AddRange(r), "range must be finite and > 0");
  r = Range(0.6);
  r.sigma = 0.0;
  ExpectRefused(online_->AddRange(r), "sigma must be finite and > 0");
  r = Range(std::nan(""));
  ExpectRefused(online_->AddRange(r), "t is not finite");
  ExpectRefused(online_->AddRange(Range(0.5)), "non-decreasing time");
  // The refused ranges took no sequence number: the next valid one is 1.
  r = Range(0.6);
  r.from_antenna = "tag0";
  EXPECT_TRUE(online_->AddRange(r).ok());
  EXPECT_EQ(online_->num_window_ranges(), 2);
}

TEST(OnlineCreateTest, BadConfigurationIsRefused) {
  std::unique_ptr<OnlineEstimator> online;
  auto refused = [&](const std::vector<OnlineRobot>& robots,
                     const OnlineOptions& options, const std::string& text) {
    const Status s = OnlineEstimator::Create(robots, options, &online);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << text;
    EXPECT_NE(s.message().find(text), std::string::npos) << s.message();
    EXPECT_EQ(online, nullptr);
  };
  const OnlineRobot a{"A", {}, {}}, b{"B", {}, {}};
  refused({a}, OnlineOptions(), "at least 2 robots");
  refused({a, a}, OnlineOptions(), "robots[1].id 'A' repeats robots[0].id");
  refused({a, OnlineRobot{"", {}, {}}}, OnlineOptions(),
          "robots[1].id is empty");
  OnlineRobot bad = b;
  bad.noise.cross_per_m = -1.0;
  refused({a, bad}, OnlineOptions(), "robots[1] ('B').noise.cross_per_m");
  bad = b;
  bad.antennas["tag"] = Eigen::Vector2d(std::nan(""), 0.0);
  refused({a, bad}, OnlineOptions(), "antennas['tag'] is not finite");
  OnlineOptions options;
  options.window = 2;
  refused({a, b}, options, "OnlineOptions.window must be >= 3");
  options = OnlineOptions();
  options.refit_probability = 1.0;
  refused({a, b}, options, "refit_probability");
  options = OnlineOptions();
  options.stream.team.reference = 2;
  refused({a, b}, options, "reference = 2 is not a robot index");
  options = OnlineOptions();
  options.stream.max_odometry_gap = 0.0;
  refused({a, b}, options, "max_odometry_gap");
}

TEST_F(OnlineInputTest, RangesWaitForOdometryOrAreDroppedWithAReason) {
  // Beyond the odometry (last sample at 1.0 s): held, then admitted.
  ASSERT_TRUE(online_->AddRange(Range(1.05)).ok());
  EXPECT_EQ(online_->num_pending_ranges(), 1);
  EXPECT_EQ(online_->num_window_ranges(), 0);
  ASSERT_TRUE(online_->AddOdometry("A", 1.1, {0.55, 0, 0}).ok());
  EXPECT_EQ(online_->num_pending_ranges(), 1);  // B not there yet
  ASSERT_TRUE(online_->AddOdometry("B", 1.1, {0, 0.55, 0}).ok());
  EXPECT_EQ(online_->num_pending_ranges(), 0);
  EXPECT_EQ(online_->num_window_ranges(), 1);
  // In a gap longer than max_odometry_gap (1 s): dropped.
  ASSERT_TRUE(online_->AddRange(Range(1.5)).ok());
  ASSERT_TRUE(online_->AddOdometry("A", 2.5, {1.0, 0, 0}).ok());
  ASSERT_TRUE(online_->AddOdometry("B", 1.6, {0, 0.6, 0}).ok());
  ASSERT_EQ(online_->dropped_ranges().size(), 1u);
  EXPECT_EQ(online_->dropped_ranges()[0].index, 1);
  EXPECT_NE(online_->dropped_ranges()[0].reason.find("gap of 1.4 s"),
            std::string::npos)
      << online_->dropped_ranges()[0].reason;
  // Never covered: dropped by Finish.
  ASSERT_TRUE(online_->AddRange(Range(3.0)).ok());
  EXPECT_EQ(online_->num_pending_ranges(), 1);
  online_->Finish();
  ASSERT_EQ(online_->dropped_ranges().size(), 2u);
  EXPECT_EQ(online_->dropped_ranges()[1].index, 2);
  EXPECT_NE(online_->dropped_ranges()[1].reason.find("never reached"),
            std::string::npos);
  EXPECT_EQ(online_->num_pending_ranges(), 0);
}

TEST(OnlineEstimatorTest, RangesOlderThanTheKeptOdometryAreDropped) {
  std::unique_ptr<OnlineEstimator> online;
  OnlineOptions options;
  options.odometry_history_seconds = 1.0;
  ASSERT_TRUE(
      OnlineEstimator::Create({{"A", {}, {}}, {"B", {}, {}}}, options, &online)
          .ok());
  for (int k = 0; k <= 50; ++k) {
    ASSERT_TRUE(online->AddOdometry("A", 0.1 * k, {0.05 * k, 0, 0}).ok());
    ASSERT_TRUE(online->AddOdometry("B", 0.1 * k, {0, 0.05 * k, 0}).ok());
  }
  // No range yet: only the last second of odometry is kept.
  EXPECT_LE(online->num_odometry_samples(0), 12);
  ASSERT_TRUE(online->AddRange({1.0, "A", "B", "", "", 2.0, 0.1}).ok());
  ASSERT_EQ(online->dropped_ranges().size(), 1u);
  EXPECT_NE(online->dropped_ranges()[0].reason.find("oldest kept odometry"),
            std::string::npos);
  EXPECT_EQ(online->num_window_ranges(), 0);
  const OnlineResult r = online->Update();
  EXPECT_EQ(r.path, OnlinePath::kNone);
  EXPECT_EQ(r.status.code(), StatusCode::kUnobservable);
}

}  // namespace
}  // namespace rangepose
