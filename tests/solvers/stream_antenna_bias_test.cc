// End-to-end tests of sensor streams with antenna lever arms and a range
// bias (issue 16, items 2, 3 and 6): simulated logs (differential drive,
// odometry at 50 Hz, ranges at 10 Hz between odometry samples, two antennas
// per robot 0.2 m off centre, a bias of 0.15 m per pair) go through
// EstimateStream (stream.h: interpolation, noise propagation, the team
// estimator with lever arms inside the residuals) and the online estimator.
// The truth is the simulator's; the NEES of each frame is chi-square with 3
// degrees of freedom when the covariance is right (median 2.37, 95% below
// 7.81).
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "rangepose/core/angle.h"
#include "rangepose/solvers/online_estimator.h"
#include "rangepose/solvers/online_replay.h"
#include "rangepose/solvers/stream.h"
#include "rangepose/testing/stream_simulation.h"

namespace rangepose {
namespace {

double Nees(const Pose2& estimate, const Pose2& truth,
            const Eigen::Matrix3d& covariance) {
  const Eigen::Vector3d e(estimate.x - truth.x, estimate.y - truth.y,
                          WrapAngle(estimate.theta - truth.theta));
  return e.dot(covariance.ldlt().solve(e));
}

// Two antennas per robot, 0.2 m off centre, on either side.
sim::StreamSimulationOptions LogWithAntennas(int robots, double bias,
                                             bool estimate_bias) {
  sim::StreamSimulationOptions options;
  options.num_robots = robots;
  options.duration = 10.0;
  options.antennas.assign(robots, {{"left", Eigen::Vector2d(0.0, 0.2)},
                                   {"right", Eigen::Vector2d(0.0, -0.2)}});
  options.range_bias = bias;
  options.estimate_range_bias = estimate_bias;
  return options;
}

// Runs per sweep: `fallback`, or RANGEPOSE_STREAM_BIAS_RUNS for a larger
// sweep by hand.
int Runs(int fallback) {
  const char* env = std::getenv("RANGEPOSE_STREAM_BIAS_RUNS");
  const int runs = env != nullptr ? std::atoi(env) : 0;
  return runs > 0 ? runs : fallback;
}

// The flag, its message and the sigma tell one story: the separability
// test (the variance with exact odometry) is a lower bound of the marginal
// variance the sigma reports (conditioning on the node poses can only
// shrink it), so a bias flagged not separable has a sigma at least
// sqrt(max_bias_variance_inflation) = 10 times the known-geometry one; the
// message of a flagged bias names that sigma.
void ExpectFlagConsistentWithSigma(const TeamRangeBias& b) {
  ASSERT_TRUE(std::isfinite(b.sigma)) << b.message;
  EXPECT_GT(b.known_geometry_sigma, 0.0);
  EXPECT_GE(b.motion_inflation, 1.0 - 1e-9);
  EXPECT_LE(b.motion_inflation, b.variance_inflation * (1.0 + 1e-6))
      << b.message;
  EXPECT_NEAR(
      b.variance_inflation,
      b.sigma * b.sigma / (b.known_geometry_sigma * b.known_geometry_sigma),
      1e-9 * b.variance_inflation);
  const double max_inflation = TeamOptions().max_bias_variance_inflation;
  EXPECT_EQ(b.observable, b.motion_inflation <= max_inflation) << b.message;
  if (!b.observable) {
    EXPECT_GE(b.sigma, 10.0 * b.known_geometry_sigma * (1.0 - 1e-6));
    EXPECT_NE(b.message.find("not separable"), std::string::npos);
    EXPECT_NE(b.message.find("sigma "), std::string::npos) << b.message;
  } else {
    EXPECT_TRUE(b.message.empty()) << b.message;
  }
}

struct Figures {
  std::vector<double> nees;
  int bias_inside = 0;
  int bias_total = 0;
  int bias_observable = 0;
  // Flagged by the criterion before issue 16f: the marginal variance over
  // the known-geometry variance (TeamRangeBias::variance_inflation) above
  // 100.
  int bias_old_flag = 0;
  std::vector<double> motion_inflation;
  std::vector<double> sigma_flagged, sigma_separable;
  int without_answer = 0;
};

Figures RunSweep(double bias, bool estimate_bias, int runs, uint64_t seed) {
  Figures f;
  for (int run = 0; run < runs; ++run) {
    std::mt19937_64 rng(seed + run);
    sim::StreamSimulation sim;
    EXPECT_TRUE(
        sim::SimulateStream(LogWithAntennas(3, bias, estimate_bias), &rng, &sim)
            .ok());
    const StreamResult r = EstimateStream(sim.problem);
    EXPECT_NE(r.status.code(), StatusCode::kInvalidArgument)
        << r.status.message();
    for (int k = 1; k < 3; ++k) {
      // Answers only: an ok frame; of an ambiguous one, the listed minimum
      // nearest the truth (the answer is the set). An unobservable frame is
      // no answer.
      const TeamRobotResult& robot = r.team.robots[k];
      const Pose2 truth = sim.TrueFrame(0, k);
      double nees = -1.0;
      if (robot.status.ok() && robot.has_covariance) {
        nees = Nees(robot.frame, truth, robot.covariance);
      } else if (robot.status.code() == StatusCode::kAmbiguous) {
        for (const TeamMinimum& m : robot.minima) {
          if (!m.has_covariance) continue;
          const double e = Nees(m.frame, truth, m.covariance);
          if (nees < 0.0 || e < nees) nees = e;
        }
      }
      if (nees < 0.0) {
        ++f.without_answer;
        continue;
      }
      f.nees.push_back(nees);
    }
    if (estimate_bias) {
      // One per pair in the joint problem (a pair the fit test drops has
      // none).
      EXPECT_GE(r.team.range_biases.size(), 1u);
      EXPECT_LE(r.team.range_biases.size(), 3u);
      for (const TeamRangeBias& b : r.team.range_biases) {
        // Every estimate is judged by its own sigma, also those flagged
        // not separable from the geometry (wide, but still honest).
        if (b.observable) ++f.bias_observable;
        (b.observable ? f.sigma_separable : f.sigma_flagged).push_back(b.sigma);
        if (!(b.variance_inflation <= 100.0)) ++f.bias_old_flag;
        f.motion_inflation.push_back(b.motion_inflation);
        if (std::getenv("RANGEPOSE_STREAM_BIAS_VERBOSE") != nullptr) {
          std::printf(
              "run %d pair %d-%d: bias %.4f sigma %.4f known %.4f motion "
              "inflation %.4g marginal %.4g\n",
              run, b.robot_a, b.robot_b, b.value, b.sigma,
              b.known_geometry_sigma, b.motion_inflation, b.variance_inflation);
        }
        ++f.bias_total;
        ExpectFlagConsistentWithSigma(b);
        const double truth = sim.TrueBias(b.robot_a, b.robot_b);
        if (std::abs(b.value - truth) <= 3.0 * b.sigma) ++f.bias_inside;
      }
    } else {
      EXPECT_TRUE(r.team.range_biases.empty());
    }
  }
  return f;
}

void ExpectConsistent(Figures f, const char* label) {
  ASSERT_GE(f.nees.size(), static_cast<size_t>(1.75 * Runs(80)))
      << f.without_answer << " without an answer";
  std::sort(f.nees.begin(), f.nees.end());
  const double median = f.nees[f.nees.size() / 2];
  const double inside = std::count_if(f.nees.begin(), f.nees.end(),
                                      [](double x) { return x < 7.81; }) /
                        static_cast<double>(f.nees.size());
  std::printf("%s: %zu frames, NEES median %.3f, %.1f%% inside 7.81", label,
              f.nees.size(), median, 100.0 * inside);
  if (f.bias_total > 0) {
    std::sort(f.motion_inflation.begin(), f.motion_inflation.end());
    std::printf(
        "; bias within 3 sigma %d of %d; flagged not separable %d of %d "
        "(%.1f%%; motion inflation median %.2f, max %.3g); by the old "
        "criterion (marginal variance ratio > 100) %d (%.1f%%)",
        f.bias_inside, f.bias_total, f.bias_total - f.bias_observable,
        f.bias_total, 100.0 * (f.bias_total - f.bias_observable) / f.bias_total,
        f.motion_inflation[f.motion_inflation.size() / 2],
        f.motion_inflation.back(), f.bias_old_flag,
        100.0 * f.bias_old_flag / f.bias_total);
  }
  std::printf("\n");
  EXPECT_GE(median, 1.9);
  EXPECT_LE(median, 3.3);
  EXPECT_GE(inside, 0.85);
}

TEST(StreamAntennaBiasTest, ConsistentWithAntennasWithoutBias) {
  ExpectConsistent(RunSweep(0.0, false, Runs(80), 5000), "antennas, no bias");
}

TEST(StreamAntennaBiasTest, ConsistentWithAntennasAndEstimatedBias) {
  const Figures f = RunSweep(0.15, true, Runs(80), 6000);
  ASSERT_GE(f.bias_total, 2 * Runs(80));
  EXPECT_GE(f.bias_inside, 0.95 * f.bias_total);
  // Ordinary logs (robots driving 3-6 m within a 4 m x 5 m area): most
  // biases are separable (the marginal ratio of the old test flagged 56%
  // of them). Those flagged are the poorly determined ones: their median
  // sigma is wider than that of the others.
  EXPECT_LE(f.bias_total - f.bias_observable, 0.2 * f.bias_total);
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? NAN : v[v.size() / 2];
  };
  if (!f.sigma_flagged.empty()) {
    std::printf("median bias sigma: flagged %.3f m, separable %.3f m\n",
                median(f.sigma_flagged), median(f.sigma_separable));
    EXPECT_GT(median(f.sigma_flagged), 1.5 * median(f.sigma_separable));
  }
  ExpectConsistent(f, "antennas, bias 0.15 m estimated");
}

// A bias that is not modelled is visible: the same logs without bias
// estimation are not consistent (guards the test above against a bias that
// does not reach the ranges).
TEST(StreamAntennaBiasTest, UnmodelledBiasIsInconsistent) {
  Figures f = RunSweep(0.15, false, 10, 6000);
  ASSERT_FALSE(f.nees.empty());
  std::sort(f.nees.begin(), f.nees.end());
  EXPECT_GT(f.nees[f.nees.size() / 2], 7.81);
}

// The online estimator on a log with antennas: its final answer is the batch
// answer on the same window.
TEST(StreamAntennaBiasTest, OnlineFinalAnswerEqualsBatchWithAntennas) {
  std::mt19937_64 rng(77);
  sim::StreamSimulationOptions options = LogWithAntennas(3, 0.0, false);
  options.duration = 15.0;
  sim::StreamSimulation sim;
  ASSERT_TRUE(sim::SimulateStream(options, &rng, &sim).ok());
  std::vector<OnlineRobot> robots;
  for (const StreamRobot& r : sim.problem.robots) {
    robots.push_back({r.id, r.noise, r.antennas});
  }
  std::unique_ptr<OnlineEstimator> online;
  ASSERT_TRUE(OnlineEstimator::Create(robots, OnlineOptions(), &online).ok());
  OnlineResult last;
  ASSERT_TRUE(ReplayStream(sim.problem, online.get(), nullptr, &last).ok());
  const StreamResult batch =
      EstimateStream(online->WindowProblem(), online->WindowStreamOptions());
  ASSERT_EQ(batch.status.code(), last.status.code()) << batch.status.ToString();
  for (size_t r = 1; r < batch.team.robots.size(); ++r) {
    const TeamRobotResult& a = batch.team.robots[r];
    const TeamRobotResult& b = last.team.robots[r];
    EXPECT_EQ(a.status.code(), b.status.code()) << a.id;
    EXPECT_NEAR(a.frame.x, b.frame.x, 1e-9) << a.id;
    EXPECT_NEAR(a.frame.y, b.frame.y, 1e-9) << a.id;
    EXPECT_NEAR(WrapAngle(a.frame.theta - b.frame.theta), 0.0, 1e-9) << a.id;
  }
  // Not a vacuous comparison: with antennas and motion the robots are
  // answered.
  EXPECT_TRUE(last.status.ok()) << last.status.ToString();
}

}  // namespace
}  // namespace rangepose
