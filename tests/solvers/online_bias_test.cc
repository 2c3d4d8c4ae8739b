// OnlineEstimator with the range bias estimated (OnlineOptions::
// estimate_range_bias) on simulated logs with a bias of 0.15 m on every
// pair (testing/stream_simulation.h): the warm path's answers (frames,
// covariances, each pair's bias and its sigma) against EstimateStream on
// the same window, the final answer against EstimateStream on a window
// built independently, and the bias against the truth over seeded runs.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <vector>

#include "rangepose/core/angle.h"
#include "rangepose/solvers/online_estimator.h"
#include "rangepose/solvers/online_replay.h"
#include "rangepose/solvers/stream.h"
#include "rangepose/testing/stream_simulation.h"

namespace rangepose {
namespace {

constexpr double kBias = 0.15;

sim::StreamSimulation SimulateBiased(double duration, uint64_t seed) {
  sim::StreamSimulationOptions options;
  options.num_robots = 3;
  options.duration = duration;
  options.range_bias = kBias;
  options.estimate_range_bias = true;
  std::mt19937_64 rng(seed);
  sim::StreamSimulation s;
  EXPECT_TRUE(sim::SimulateStream(options, &rng, &s).ok());
  return s;
}

std::unique_ptr<OnlineEstimator> MakeOnline(const StreamProblem& stream,
                                            int window) {
  OnlineOptions options;
  options.window = window;
  options.estimate_range_bias = true;
  std::unique_ptr<OnlineEstimator> online;
  EXPECT_TRUE(
      OnlineEstimator::Create(OnlineRobots(stream), options, &online).ok());
  return online;
}

double Nees(const Pose2& estimate, const Pose2& truth,
            const Eigen::Matrix3d& covariance) {
  const Eigen::Vector3d e(estimate.x - truth.x, estimate.y - truth.y,
                          WrapAngle(estimate.theta - truth.theta));
  return e.dot(covariance.ldlt().solve(e));
}

const TeamRangeBias* FindBias(const TeamResult& team, int a, int b) {
  for (const TeamRangeBias& bias : team.range_biases) {
    if (bias.robot_a == a && bias.robot_b == b) return &bias;
  }
  return nullptr;
}

TEST(OnlineBiasTest, WarmAndFinalAnswersEqualTheBatch) {
  const sim::StreamSimulation s = SimulateBiased(30.0, 7);
  auto online = MakeOnline(s.problem, 200);
  int warm = 0, compared = 0, warm_lower = 0, not_ok = 0;
  OnlineResult last;
  ASSERT_TRUE(
      ReplayStream(
          s.problem, online.get(),
          [&](int i, const OnlineResult& r) {
            if (r.path != OnlinePath::kWarm) return;
            ++warm;
            if (i % 60 != 0) return;
            const StreamResult batch = EstimateStream(
                online->WindowProblem(), online->WindowStreamOptions());
            if (!batch.status.ok()) {
              ++not_ok;  // e.g. ambiguous: the warm path has no such check
              return;
            }
            ++compared;
            const double tol = 1e-6 * (1.0 + batch.team.cost);
            EXPECT_LE(r.team.cost, batch.team.cost + tol) << i;
            if (r.team.cost < batch.team.cost - tol) {
              ++warm_lower;  // the batch stopped in a worse minimum
              return;
            }
            for (size_t q = 0; q < r.team.robots.size(); ++q) {
              if (static_cast<int>(q) == r.team.reference) continue;
              const TeamRobotResult& a = batch.team.robots[q];
              const TeamRobotResult& b = r.team.robots[q];
              // Within 0.03 sigma (warm_tolerance 0.05 sigma).
              EXPECT_LT(Nees(b.frame, a.frame, a.covariance), 1e-3)
                  << i << " " << a.id;
              EXPECT_LT((a.covariance - b.covariance).norm(),
                        1e-2 * a.covariance.norm())
                  << i << " " << a.id;
            }
            ASSERT_EQ(r.team.range_biases.size(),
                      batch.team.range_biases.size())
                << i;
            for (const TeamRangeBias& a : batch.team.range_biases) {
              const TeamRangeBias* b = FindBias(r.team, a.robot_a, a.robot_b);
              ASSERT_NE(b, nullptr) << i;
              EXPECT_LT(std::abs(a.value - b->value), 0.03 * a.sigma) << i;
              EXPECT_NEAR(a.sigma, b->sigma, 1e-2 * a.sigma) << i;
              EXPECT_EQ(a.observable, b->observable) << i << " " << b->message;
            }
          },
          &last)
          .ok());
  EXPECT_GT(warm, 300);
  EXPECT_GT(compared, warm_lower);
  std::printf(
      "warm %d; compared with the batch %d (batch not ok %d, warm "
      "lower %d)\n",
      warm, compared, not_ok, warm_lower);
  // Finish() against EstimateStream on the last 200 ranges and all the
  // odometry, built here.
  StreamProblem window = s.problem;
  window.ranges.assign(s.problem.ranges.end() - 200, s.problem.ranges.end());
  ASSERT_TRUE(window.estimate_range_bias);
  const StreamResult batch =
      EstimateStream(window, online->WindowStreamOptions());
  ASSERT_EQ(batch.status.code(), last.status.code()) << batch.status.ToString();
  for (size_t r = 0; r < batch.team.robots.size(); ++r) {
    const TeamRobotResult& a = batch.team.robots[r];
    const TeamRobotResult& b = last.team.robots[r];
    EXPECT_NEAR(a.frame.x, b.frame.x, 1e-9) << a.id;
    EXPECT_NEAR(a.frame.y, b.frame.y, 1e-9) << a.id;
    EXPECT_NEAR(WrapAngle(a.frame.theta - b.frame.theta), 0.0, 1e-9) << a.id;
    EXPECT_LT((a.covariance - b.covariance).norm(), 1e-9) << a.id;
  }
  ASSERT_EQ(batch.team.range_biases.size(), 3u);
  ASSERT_EQ(last.team.range_biases.size(), 3u);
  for (size_t p = 0; p < 3; ++p) {
    const TeamRangeBias& a = batch.team.range_biases[p];
    const TeamRangeBias& b = last.team.range_biases[p];
    EXPECT_EQ(a.robot_a, b.robot_a);
    EXPECT_EQ(a.robot_b, b.robot_b);
    EXPECT_NEAR(a.value, b.value, 1e-9);
    EXPECT_NEAR(a.sigma, b.sigma, 1e-9);
    EXPECT_EQ(a.observable, b.observable);
  }
}

// The last online answer's bias against the truth (0.15 m) over seeded
// runs: within 3 sigma for most pairs.
TEST(OnlineBiasTest, BiasIsWithinThreeSigmaOfTheTruth) {
  int pairs = 0, inside = 0, runs_ok = 0;
  const int runs = 8;
  for (int seed = 1; seed <= runs; ++seed) {
    const sim::StreamSimulation s = SimulateBiased(20.0, 100 + seed);
    auto online = MakeOnline(s.problem, 200);
    OnlineResult newest;
    ASSERT_TRUE(ReplayStream(
                    s.problem, online.get(),
                    [&](int, const OnlineResult& r) { newest = r; }, nullptr)
                    .ok());
    if (!newest.status.ok()) continue;
    ++runs_ok;
    for (const TeamRangeBias& b : newest.team.range_biases) {
      ++pairs;
      const double error = b.value - s.TrueBias(b.robot_a, b.robot_b);
      if (std::isfinite(b.sigma) && std::abs(error) <= 3.0 * b.sigma) ++inside;
    }
  }
  std::printf("runs ok %d of %d; biases within 3 sigma: %d of %d\n", runs_ok,
              runs, inside, pairs);
  EXPECT_GE(runs_ok, runs - 2);
  EXPECT_GE(inside, 0.85 * pairs);
  EXPECT_GT(pairs, 0);
}

}  // namespace
}  // namespace rangepose
