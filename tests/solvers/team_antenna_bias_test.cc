// EstimateTeam with antenna lever arms and range biases (issue 16): the
// lever arms rotate with their pose blocks, one bias per pair is estimated
// jointly. Truth from the simulated world poses; the ranges are recomputed
// here, independently of the library, between the antennas' world
// positions, plus the bias and the noise.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "rangepose/core/angle.h"
#include "rangepose/solvers/team_estimator.h"
#include "rangepose/testing/team_simulation.h"

namespace rangepose {
namespace {

Eigen::Vector3d Difference(const Pose2& a, const Pose2& b) {
  return Eigen::Vector3d(a.x - b.x, a.y - b.y, WrapAngle(a.theta - b.theta));
}

double Mahalanobis2(const Pose2& a, const Pose2& b, const Eigen::Matrix3d& c) {
  const Eigen::Vector3d d = Difference(a, b);
  return d.dot(c.ldlt().solve(d));
}

struct Stats {
  double median = 0.0;
  double inside = 0.0;  // fraction below 7.81 (chi2_3, 95%)
};

Stats Summarise(std::vector<double> nees) {
  Stats s;
  if (nees.empty()) return s;
  std::sort(nees.begin(), nees.end());
  s.median = nees[nees.size() / 2];
  s.inside = static_cast<double>(std::count_if(
                 nees.begin(), nees.end(), [](double x) { return x < 7.81; })) /
             nees.size();
  return s;
}

// Two antennas per robot, 0.2 m off centre, one of each robot's chosen at
// random for every range.
const std::vector<Eigen::Vector2d> kAntennas = {Eigen::Vector2d(0.2, 0.0),
                                                Eigen::Vector2d(-0.1, 0.17)};

// SimulateTeam's motion and odometry; the ranges between antennas, each
// with `bias` added, noise when `noise`.
sim::TeamSimulation SimulateWithAntennas(int robots, int nodes, uint64_t seed,
                                         double bias, bool noise) {
  sim::TeamSimulationOptions options;
  options.num_robots = robots;
  options.num_nodes = nodes;
  options.model.add_range_noise = noise;
  options.model.add_odometry_noise = noise;
  std::mt19937_64 rng(seed);
  sim::TeamSimulation s;
  EXPECT_TRUE(sim::SimulateTeam(options, &rng, &s).ok());
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_int_distribution<int> pick(0, 1);
  for (TeamRange& r : s.problem.ranges) {
    r.antenna_a = kAntennas[pick(rng)];
    r.antenna_b = kAntennas[pick(rng)];
    const Eigen::Vector2d qa =
        s.world_poses[r.robot_a][r.node_a].Transform(r.antenna_a);
    const Eigen::Vector2d qb =
        s.world_poses[r.robot_b][r.node_b].Transform(r.antenna_b);
    r.range = (qa - qb).norm() + bias + (noise ? r.sigma * normal(rng) : 0.0);
    r.range = std::max(r.range, 1e-3);
  }
  return s;
}

TEST(TeamAntennaBiasTest, RecoversNoiseFreeTeamsWithAntennasAndBias) {
  for (bool estimate_bias : {false, true}) {
    for (uint64_t seed : {1u, 2u}) {
      sim::TeamSimulation s = SimulateWithAntennas(
          3, 20, 300 + seed, estimate_bias ? 0.15 : 0.0, /*noise=*/false);
      s.problem.estimate_range_bias = estimate_bias;
      const TeamResult r = EstimateTeam(s.problem);
      ASSERT_TRUE(r.status.ok()) << r.status.ToString();
      for (int k = 1; k < 3; ++k) {
        EXPECT_LT(Difference(r.robots[k].frame, s.TrueFrame(0, k)).norm(), 1e-6)
            << "bias " << estimate_bias << " seed " << seed << " robot " << k;
      }
      ASSERT_EQ(r.range_biases.size(), estimate_bias ? 3u : 0u);
      for (const TeamRangeBias& b : r.range_biases) {
        EXPECT_NEAR(b.value, 0.15, 1e-6);
        EXPECT_TRUE(b.observable) << b.message;
        EXPECT_GT(b.sigma, 0.0);
      }
    }
  }
}

// Without the lever arms in the model the same data are fitted worse: the
// antennas are not a no-op (guards against the arms being ignored).
TEST(TeamAntennaBiasTest, IgnoringTheLeverArmsMissesTheTruth) {
  sim::TeamSimulation s = SimulateWithAntennas(3, 20, 305, 0.0, false);
  for (TeamRange& r : s.problem.ranges) {
    r.antenna_a.setZero();
    r.antenna_b.setZero();
  }
  const TeamResult r = EstimateTeam(s.problem);
  ASSERT_FALSE(r.robots[1].minima.empty());
  EXPECT_GT(r.cost, 1.0);
  EXPECT_GT(Difference(r.robots[1].frame, s.TrueFrame(0, 1)).norm(), 1e-3);
}

// NEES of every frame on simulated logs with antennas 0.2 m off centre:
// chi-square with 3 dof when consistent. With bias 0 and no bias estimated,
// and with bias 0.15 m estimated (then also the bias within 3 sigma).
void RunConsistency(double bias, bool estimate, uint64_t first_seed) {
  std::vector<double> nees;
  int biases = 0, biases_inside = 0, trials = 0, all_biases = 0;
  double max_motion = 0.0;
  for (int t = 0; t < 40; ++t) {
    const int robots = t % 2 == 0 ? 3 : 4;
    sim::TeamSimulation s =
        SimulateWithAntennas(robots, 20, first_seed + t, bias, true);
    s.problem.estimate_range_bias = estimate;
    const TeamResult r = EstimateTeam(s.problem);
    ++trials;
    for (int k = 1; k < robots; ++k) {
      const TeamRobotResult& robot = r.robots[k];
      if (!robot.status.ok() || !robot.has_covariance) continue;
      nees.push_back(
          Mahalanobis2(robot.frame, s.TrueFrame(0, k), robot.covariance));
    }
    for (const TeamRangeBias& b : r.range_biases) {
      ++all_biases;
      max_motion = std::max(max_motion, b.motion_inflation);
      if (!b.observable) continue;
      ++biases;
      if (std::abs(b.value - bias) <= 3.0 * b.sigma) ++biases_inside;
    }
  }
  const Stats st = Summarise(nees);
  std::printf(
      "antennas, bias %.2f %s: %zu frames of %d teams, NEES median %.3f, "
      "%.1f%% inside 7.81",
      bias, estimate ? "estimated" : "not estimated", nees.size(), trials,
      st.median, 100.0 * st.inside);
  if (estimate) {
    std::printf(
        "; bias within 3 sigma: %d of %d (%.1f%%); separable %d of %d "
        "(largest motion inflation %.3g)",
        biases_inside, biases, 100.0 * biases_inside / std::max(1, biases),
        biases, all_biases, max_motion);
  }
  std::printf("\n");
  EXPECT_GE(nees.size(), 90u);
  EXPECT_GE(st.median, 1.9);
  EXPECT_LE(st.median, 3.3);
  EXPECT_GE(st.inside, 0.85);
  if (estimate) {
    EXPECT_GE(biases, 90);
    EXPECT_GE(biases_inside, 0.95 * biases);
  }
}

TEST(TeamAntennaBiasTest, ConsistentWithAntennasWithoutBias) {
  RunConsistency(0.0, false, 7000);
}

TEST(TeamAntennaBiasTest, ConsistentWithAntennasAndEstimatedBias) {
  RunConsistency(0.15, true, 8000);
}

// Estimating a bias that is not there costs a little precision, not
// consistency.
TEST(TeamAntennaBiasTest, ConsistentWhenEstimatingAZeroBias) {
  RunConsistency(0.0, true, 9000);
}

// Robots that never move: chains of `instants` nodes at the origin with
// small increment covariances, ranges between every antenna pair at every
// instant.
TeamProblem StaticRobots(const std::vector<Eigen::Vector2d>& antennas_a,
                         const std::vector<Eigen::Vector2d>& antennas_b,
                         const Pose2& frame_b, int instants, double sigma,
                         std::mt19937_64* rng) {
  TeamProblem p;
  for (const char* id : {"A", "B"}) {
    TeamRobot robot;
    robot.id = id;
    robot.odometry.poses.assign(instants, Pose2());
    robot.odometry.increment_covariances.assign(
        instants - 1, 1e-8 * Eigen::Matrix3d::Identity());
    p.robots.push_back(robot);
  }
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int k = 0; k < instants; ++k) {
    for (const Eigen::Vector2d& a : antennas_a) {
      for (const Eigen::Vector2d& b : antennas_b) {
        TeamRange r;
        r.robot_a = 0;
        r.node_a = k;
        r.robot_b = 1;
        r.node_b = k;
        r.antenna_a = a;
        r.antenna_b = b;
        r.sigma = sigma;
        r.range = (a - frame_b.Transform(b)).norm() + sigma * normal(*rng);
        p.ranges.push_back(r);
      }
    }
  }
  return p;
}

// Two antennas on each robot at a single place: four distances determine B
// up to the mirror image across A's antenna line. Ambiguous, the truth
// among the minima, each with its covariance, consistent over seeds.
TEST(TeamAntennaBiasTest, NeverMovingTwoAntennasEachIsAmbiguous) {
  const std::vector<Eigen::Vector2d> a = {Eigen::Vector2d(0.25, 0.0),
                                          Eigen::Vector2d(-0.25, 0.0)};
  const std::vector<Eigen::Vector2d> b = {Eigen::Vector2d(0.0, 0.25),
                                          Eigen::Vector2d(0.0, -0.25)};
  const Pose2 truth{2.0, 1.5, 0.6};
  std::vector<double> nees;
  int ambiguous = 0;
  const int seeds = 30;
  for (int seed = 0; seed < seeds; ++seed) {
    std::mt19937_64 rng(900 + seed);
    const TeamProblem p = StaticRobots(a, b, truth, 3, 0.01, &rng);
    const TeamResult r = EstimateTeam(p);
    const TeamRobotResult& robot = r.robots[1];
    if (robot.status.code() != StatusCode::kAmbiguous) {
      ADD_FAILURE() << "seed " << seed << ": " << robot.status.ToString();
      continue;
    }
    ++ambiguous;
    ASSERT_GE(robot.minima.size(), 2u);
    double best = INFINITY;
    bool mirror = false;
    for (const TeamMinimum& m : robot.minima) {
      ASSERT_TRUE(m.has_covariance);
      const double d2 = Mahalanobis2(m.frame, truth, m.covariance);
      best = std::min(best, d2);
      // The mirror image of the truth across A's antenna line (y = 0).
      mirror = mirror || (std::abs(m.frame.y + truth.y) < 0.2 &&
                          std::abs(m.frame.x - truth.x) < 0.2);
    }
    EXPECT_TRUE(mirror) << "seed " << seed;
    nees.push_back(best);
  }
  const Stats st = Summarise(nees);
  std::printf(
      "never moving, 2 + 2 antennas: %d of %d ambiguous; NEES of the minimum "
      "nearest the truth: median %.3f, %.1f%% inside 7.81\n",
      ambiguous, seeds, st.median, 100.0 * st.inside);
  EXPECT_GE(st.inside, 0.85);
  EXPECT_LE(st.median, 3.3);
  // A single instant: four ranges, below the default min_pair_ranges (6),
  // which counts ranges; with min_pair_ranges 4 the pair is solved.
  std::mt19937_64 rng(899);
  const TeamProblem once = StaticRobots(a, b, truth, 1, 0.01, &rng);
  EXPECT_EQ(EstimateTeam(once).robots[1].status.code(),
            StatusCode::kUnobservable);
  TeamOptions options;
  options.min_pair_ranges = 4;
  const TeamResult r = EstimateTeam(once, options);
  ASSERT_EQ(r.robots[1].status.code(), StatusCode::kAmbiguous)
      << r.robots[1].status.ToString();
  double best = INFINITY;
  for (const TeamMinimum& m : r.robots[1].minima) {
    ASSERT_TRUE(m.has_covariance);
    best = std::min(best, Mahalanobis2(m.frame, truth, m.covariance));
  }
  EXPECT_LT(best, 14.16);
}

// Three non-collinear antennas on A, two on B: unique, ok, consistent.
TEST(TeamAntennaBiasTest, NeverMovingThreeAntennasIsOk) {
  const std::vector<Eigen::Vector2d> a = {Eigen::Vector2d(0.25, 0.0),
                                          Eigen::Vector2d(-0.25, 0.0),
                                          Eigen::Vector2d(0.0, 0.3)};
  const std::vector<Eigen::Vector2d> b = {Eigen::Vector2d(0.0, 0.25),
                                          Eigen::Vector2d(0.0, -0.25)};
  const Pose2 truth{2.0, 1.5, 0.6};
  std::vector<double> nees;
  const int seeds = 30;
  for (int seed = 0; seed < seeds; ++seed) {
    std::mt19937_64 rng(950 + seed);
    const TeamProblem p = StaticRobots(a, b, truth, 3, 0.01, &rng);
    const TeamResult r = EstimateTeam(p);
    const TeamRobotResult& robot = r.robots[1];
    EXPECT_TRUE(robot.status.ok())
        << "seed " << seed << ": " << robot.status.ToString();
    if (!robot.has_covariance) continue;
    nees.push_back(Mahalanobis2(robot.frame, truth, robot.covariance));
  }
  const Stats st = Summarise(nees);
  std::printf(
      "never moving, 3 + 2 antennas: %zu answers; NEES median %.3f, %.1f%% "
      "inside 7.81\n",
      nees.size(), st.median, 100.0 * st.inside);
  EXPECT_EQ(nees.size(), static_cast<size_t>(seeds));
  EXPECT_GE(st.inside, 0.85);
  EXPECT_LE(st.median, 3.3);
}

// Bias not separable from the geometry: B at 12 m, one antenna each, both
// moving within a metre. The ranges then all change like the distance
// along one line of sight, so a bias is matched by moving B along it: the
// bias is reported not separable (its motion inflation, the variance with
// exact odometry over the known-geometry variance, above
// TeamOptions::max_bias_variance_inflation), with a message naming its
// sigma. With B at 2 m and A circling 1.5 m the distances span 0.6-3.6 m
// and separate it. The motion inflation is checked against an independent
// computation: the 4 x 4 information of (B's frame, bias) from numerical
// derivatives of the ranges with the node poses at the truth.
TEST(TeamAntennaBiasTest, BiasNotSeparableWhenTheRangesBarelyVary) {
  for (double distance : {12.0, 2.0}) {
    const double radius = distance > 10.0 ? 0.5 : 1.5;
    TeamProblem p;
    TeamRobot a, b;
    a.id = "A";
    b.id = "B";
    std::mt19937_64 rng(77);
    std::normal_distribution<double> normal(0.0, 1.0);
    const int n = 30;
    for (int k = 0; k < n; ++k) {
      const double t = 2.0 * M_PI * k / n;
      a.odometry.poses.push_back(
          Pose2{radius * std::sin(t), radius * (1.0 - std::cos(t)), t});
      b.odometry.poses.push_back(
          Pose2{0.4 * std::sin(2 * t), -0.4 * (1.0 - std::cos(2 * t)), 2 * t});
      if (k > 0) {
        a.odometry.increment_covariances.push_back(1e-6 *
                                                   Eigen::Matrix3d::Identity());
        b.odometry.increment_covariances.push_back(1e-6 *
                                                   Eigen::Matrix3d::Identity());
      }
    }
    p.robots = {a, b};
    const Pose2 truth{distance, 0.3, 0.4};
    const Eigen::Vector2d antenna(0.2, 0.0);
    for (int k = 0; k < n; ++k) {
      TeamRange r;
      r.node_a = r.node_b = k;
      r.antenna_a = r.antenna_b = antenna;
      r.sigma = 0.02;
      r.range = (a.odometry.poses[k].Transform(antenna) -
                 truth.Compose(b.odometry.poses[k]).Transform(antenna))
                    .norm() +
                0.15 + r.sigma * normal(rng);
      p.ranges.push_back(r);
    }
    p.estimate_range_bias = true;
    const TeamResult r = EstimateTeam(p);
    ASSERT_EQ(r.range_biases.size(), 1u) << r.status.ToString();
    const TeamRangeBias& bias = r.range_biases[0];
    std::printf(
        "B at %.1f m: bias %.3f sigma %.4f (%.1f times the known-"
        "geometry sigma), motion inflation %.4g, marginal variance ratio "
        "%.4g, observable %d\n",
        distance, bias.value, bias.sigma, bias.sigma / (0.02 / std::sqrt(n)),
        bias.motion_inflation, bias.variance_inflation, bias.observable);
    EXPECT_NEAR(bias.known_geometry_sigma, 0.02 / std::sqrt(n), 1e-12);
    // Independent: the information of (t_x, t_y, theta of B's frame, bias)
    // from central differences of the range model, at the estimate (the
    // frame and both robots' refined node poses).
    ASSERT_EQ(r.robots[0].poses.size(), static_cast<size_t>(n));
    ASSERT_EQ(r.robots[1].poses.size(), static_cast<size_t>(n));
    Eigen::MatrixXd jac(n, 4);
    for (int k = 0; k < n; ++k) {
      auto range = [&](const Eigen::Vector4d& x) {
        const Pose2 frame{x[0], x[1], x[2]};
        return (r.robots[0].poses[k].Transform(antenna) -
                frame.Compose(r.robots[1].poses[k]).Transform(antenna))
                   .norm() +
               x[3];
      };
      const Pose2& f = r.robots[1].frame;
      const Eigen::Vector4d x0(f.x, f.y, f.theta, bias.value);
      for (int c = 0; c < 4; ++c) {
        const Eigen::Vector4d h = 1e-6 * Eigen::Vector4d::Unit(c);
        jac(k, c) = (range(x0 + h) - range(x0 - h)) / (2e-6 * 0.02);
      }
    }
    const Eigen::Matrix4d info = jac.transpose() * jac;
    const double independent = info(3, 3) * info.inverse()(3, 3);
    EXPECT_NEAR(std::log(bias.motion_inflation), std::log(independent), 1e-3)
        << independent;
    EXPECT_LE(bias.motion_inflation, bias.variance_inflation * (1 + 1e-6));
    if (distance > 10.0) {
      EXPECT_FALSE(bias.observable);
      EXPECT_NE(bias.message.find("not separable"), std::string::npos)
          << bias.message;
      EXPECT_NE(bias.message.find("sigma "), std::string::npos) << bias.message;
      EXPECT_GT(bias.motion_inflation, 100.0);
      // The flag and the sigma agree: wider than 10 known-geometry sigmas.
      EXPECT_GT(bias.sigma, 10.0 * bias.known_geometry_sigma);
    } else {
      EXPECT_TRUE(bias.observable) << bias.message;
      EXPECT_LT(std::abs(bias.value - 0.15), 3.0 * bias.sigma);
    }
  }
}

// Exactly not separable: A never moves (one node) and has two antennas
// 0.6 m apart; B's antenna (at its centre) is only ever ranged on four rays
// from A's antennas in the two directions (cos a, +-sin a). Every range's
// derivative with respect to B's position is one of those two directions,
// so moving B's frame by (1 / cos a, 0) lengthens every range by exactly 1,
// as a bias does. Without a bias the same ranges determine B (their frame
// Jacobian has rank 3); with one, the bias is flagged with an infinite
// motion inflation and, the joint problem being rank deficient, no sigma.
TeamProblem RaysProblem(double bias) {
  const double a = 0.5;
  const Pose2 frame_b{5.0, 0.5, 0.7};
  const std::vector<Eigen::Vector2d> antennas = {Eigen::Vector2d(0.0, 0.3),
                                                 Eigen::Vector2d(0.0, -0.3)};
  TeamProblem p;
  TeamRobot ra, rb;
  ra.id = "A";
  rb.id = "B";
  ra.odometry.poses = {Pose2()};
  for (int dir = 0; dir < 2; ++dir) {
    const Eigen::Vector2d n(std::cos(a), dir == 0 ? std::sin(a) : -std::sin(a));
    for (int k = 0; k < 2; ++k) {
      for (double rho : {3.0, 4.0, 5.0, 6.0}) {
        const Eigen::Vector2d q = antennas[k] + rho * n;
        const double heading = 0.3 * rb.odometry.poses.size();
        const Pose2 world{q.x(), q.y(), heading};
        rb.odometry.poses.push_back(frame_b.Inverse().Compose(world));
        if (rb.odometry.poses.size() > 1) {
          rb.odometry.increment_covariances.push_back(
              1e-6 * Eigen::Matrix3d::Identity());
        }
        TeamRange r;
        r.robot_a = 0;
        r.node_a = 0;
        r.robot_b = 1;
        r.node_b = static_cast<int>(rb.odometry.poses.size()) - 1;
        r.antenna_a = antennas[k];
        r.sigma = 0.02;
        r.range = rho + bias;
        p.ranges.push_back(r);
      }
    }
  }
  p.robots = {ra, rb};
  return p;
}

TEST(TeamAntennaBiasTest, BiasExactlyNotSeparableOnRaysIsFlagged) {
  const TeamResult plain = EstimateTeam(RaysProblem(0.0));
  EXPECT_TRUE(plain.robots[1].status.ok()) << plain.robots[1].status.ToString();
  TeamProblem p = RaysProblem(0.15);
  p.estimate_range_bias = true;
  const TeamResult r = EstimateTeam(p);
  ASSERT_EQ(r.range_biases.size(), 1u) << r.status.ToString();
  const TeamRangeBias& bias = r.range_biases[0];
  std::printf("rays: motion inflation %.4g, sigma %.4g, B %s\n",
              bias.motion_inflation, bias.sigma,
              r.robots[1].status.ToString().c_str());
  EXPECT_FALSE(bias.observable);
  EXPECT_GT(bias.motion_inflation, 1e8);
  EXPECT_NE(bias.message.find("not separable"), std::string::npos)
      << bias.message;
  // Consistent with the sigma: none, or one far wider than the ranges'.
  if (std::isfinite(bias.sigma)) {
    EXPECT_GT(bias.sigma, 100.0 * bias.known_geometry_sigma);
  } else {
    EXPECT_NE(bias.message.find("no sigma"), std::string::npos) << bias.message;
  }
  // And so is B's frame: it trades with the bias along (1 / cos a, 0).
  EXPECT_FALSE(r.robots[1].status.ok()) << r.robots[1].status.ToString();
}

// A pair with two ranges in the joint problem (its robots connected
// through the others): no bias block for it (it would trade exactly with
// its ranges); the others are estimated and the frames still answered.
TEST(TeamAntennaBiasTest, PairWithFewRangesKeepsBiasZero) {
  sim::TeamSimulation s = SimulateWithAntennas(3, 20, 41, 0.15, true);
  std::vector<TeamRange> kept;
  int few = 0;
  for (const TeamRange& range : s.problem.ranges) {
    const bool pair12 = range.robot_a == 1 && range.robot_b == 2;
    if (!pair12 || few++ < 2) kept.push_back(range);
  }
  s.problem.ranges = kept;
  s.problem.estimate_range_bias = true;
  const TeamResult r = EstimateTeam(s.problem);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  ASSERT_EQ(r.range_biases.size(), 3u);
  for (const TeamRangeBias& b : r.range_biases) {
    if (b.robot_a == 1 && b.robot_b == 2) {
      EXPECT_FALSE(b.observable);
      EXPECT_EQ(b.value, 0.0);
      EXPECT_NE(b.message.find("min_pair_ranges"), std::string::npos);
    } else {
      EXPECT_TRUE(b.observable) << b.message;
      EXPECT_LT(std::abs(b.value - 0.15), 3.0 * b.sigma);
    }
  }
  for (int k = 1; k < 3; ++k) {
    EXPECT_LT(Mahalanobis2(r.robots[k].frame, s.TrueFrame(0, k),
                           r.robots[k].covariance),
              14.16);
  }
}

TEST(TeamAntennaBiasTest, NonFiniteAntennaIsInvalidArgument) {
  sim::TeamSimulation s = SimulateWithAntennas(3, 10, 5, 0.0, false);
  s.problem.ranges[4].antenna_b = Eigen::Vector2d(NAN, 0.0);
  const TeamResult r = EstimateTeam(s.problem);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("ranges[4]"), std::string::npos);
  EXPECT_NE(r.status.message().find("antenna"), std::string::npos);
  TeamOptions options;
  options.max_bias_variance_inflation = 0.5;
  EXPECT_EQ(EstimateTeam(s.problem, options).status.code(),
            StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rangepose
