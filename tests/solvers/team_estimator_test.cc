// EstimateTeam on simulated teams with known truth (team_simulation.h).
#include "rangepose/solvers/team_estimator.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "rangepose/core/angle.h"
#include "rangepose/testing/team_simulation.h"

namespace rangepose {
namespace {

sim::TeamSimulation Simulate(int robots, int nodes, uint64_t seed,
                             bool noise = true) {
  sim::TeamSimulationOptions options;
  options.num_robots = robots;
  options.num_nodes = nodes;
  options.model.add_range_noise = noise;
  options.model.add_odometry_noise = noise;
  std::mt19937_64 rng(seed);
  sim::TeamSimulation s;
  EXPECT_TRUE(sim::SimulateTeam(options, &rng, &s).ok());
  return s;
}

Eigen::Vector3d Difference(const Pose2& a, const Pose2& b) {
  return Eigen::Vector3d(a.x - b.x, a.y - b.y, WrapAngle(a.theta - b.theta));
}

double Mahalanobis2(const Pose2& a, const Pose2& b,
                    const Eigen::Matrix3d& covariance) {
  const Eigen::Vector3d d = Difference(a, b);
  return d.dot(covariance.ldlt().solve(d));
}

TEST(TeamEstimatorTest, RecoversNoiseFreeTeams) {
  for (int robots : {3, 5, 8}) {
    for (uint64_t seed : {1u, 2u}) {
      const sim::TeamSimulation s = Simulate(robots, 20, 100 * robots + seed,
                                             /*noise=*/false);
      const TeamResult r = EstimateTeam(s.problem);
      ASSERT_TRUE(r.status.ok()) << r.status.ToString();
      ASSERT_EQ(r.robots.size(), static_cast<size_t>(robots));
      for (int k = 1; k < robots; ++k) {
        const Eigen::Vector3d d =
            Difference(r.robots[k].frame, s.TrueFrame(0, k));
        EXPECT_LT(d.norm(), 1e-6)
            << robots << " robots, seed " << seed << ", robot " << k;
        EXPECT_TRUE(r.robots[k].status.ok());
      }
    }
  }
}

TEST(TeamEstimatorTest, AnswersInTheNamedReferenceFrame) {
  const sim::TeamSimulation s = Simulate(4, 20, 7, /*noise=*/false);
  TeamOptions options;
  options.reference = 2;
  const TeamResult r = EstimateTeam(s.problem, options);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  EXPECT_EQ(r.reference, 2);
  for (int k = 0; k < 4; ++k) {
    EXPECT_LT(Difference(r.robots[k].frame, s.TrueFrame(2, k)).norm(), 1e-6);
  }
  EXPECT_TRUE(r.robots[2].covariance.isZero());
}

// Per robot NEES of the frame against the truth: chi-square with 3 dof
// when the estimate is consistent (median 2.37, 95% below 7.81).
TEST(TeamEstimatorTest, CovarianceIsConsistent) {
  std::vector<double> nees;
  int trial = 0;
  for (int robots : {3, 4, 5}) {
    for (int i = 0; i < 30; ++i, ++trial) {
      const sim::TeamSimulation s = Simulate(robots, 20, 5000 + trial);
      const TeamResult r = EstimateTeam(s.problem);
      for (int k = 1; k < robots; ++k) {
        const TeamRobotResult& robot = r.robots[k];
        if (!robot.status.ok() || !robot.has_covariance) continue;
        nees.push_back(
            Mahalanobis2(robot.frame, s.TrueFrame(0, k), robot.covariance));
      }
    }
  }
  ASSERT_GE(nees.size(), 200u);
  std::sort(nees.begin(), nees.end());
  const double median = nees[nees.size() / 2];
  const double inside =
      static_cast<double>(std::count_if(nees.begin(), nees.end(),
                                        [](double x) { return x < 7.81; })) /
      nees.size();
  std::printf("team NEES: %zu samples, median %.3f, %.1f%% inside 7.81\n",
              nees.size(), median, 100.0 * inside);
  EXPECT_GE(median, 1.9);
  EXPECT_LE(median, 3.3);
  EXPECT_GE(inside, 0.85);
}

TEST(TeamEstimatorTest, DisconnectedRobotIsUnobservableOthersAnswered) {
  sim::TeamSimulation s = Simulate(4, 20, 11);
  // Robot 3 keeps only two ranges, to robot 0.
  std::vector<TeamRange> kept;
  int to_zero = 0;
  for (const TeamRange& range : s.problem.ranges) {
    const bool touches = range.robot_a == 3 || range.robot_b == 3;
    if (!touches) {
      kept.push_back(range);
    } else if (range.robot_a == 0 && to_zero < 2) {
      kept.push_back(range);
      ++to_zero;
    }
  }
  s.problem.ranges = kept;
  const TeamResult r = EstimateTeam(s.problem);
  EXPECT_EQ(r.status.code(), StatusCode::kUnobservable);
  EXPECT_EQ(r.robots[3].status.code(), StatusCode::kUnobservable);
  EXPECT_NE(r.robots[3].status.message().find("not connected"),
            std::string::npos);
  for (int k = 1; k < 3; ++k) {
    ASSERT_TRUE(r.robots[k].status.ok()) << r.robots[k].status.ToString();
    EXPECT_LT(Mahalanobis2(r.robots[k].frame, s.TrueFrame(0, k),
                           r.robots[k].covariance),
              14.16);
  }
}

// Robot 2 keeps 4 ranges to each of robots 0, 1 and 3, below
// min_pair_ranges (6), so no pair answers it; together its 12 ranges
// determine its frame.
sim::TeamSimulation FewRangesToEach(uint64_t seed, bool noise) {
  sim::TeamSimulation s = Simulate(4, 20, seed, noise);
  std::vector<TeamRange> kept;
  for (const TeamRange& range : s.problem.ranges) {
    const bool touches = range.robot_a == 2 || range.robot_b == 2;
    const int other = range.robot_a == 2 ? range.robot_b : range.robot_a;
    const int node = range.robot_a == 2 ? range.node_a : range.node_b;
    // Nodes other, other + 5, ...: spread over the run, different per robot.
    if (!touches || (node >= other && (node - other) % 5 == 0)) {
      kept.push_back(range);
    }
  }
  s.problem.ranges = kept;
  return s;
}

TEST(TeamEstimatorTest, RobotNoPairAnswersIsPlacedByAllItsRanges) {
  // Noise-free: exact.
  for (uint64_t seed : {31u, 32u}) {
    const sim::TeamSimulation s = FewRangesToEach(seed, /*noise=*/false);
    const TeamResult r = EstimateTeam(s.problem);
    for (const TeamPairResult& pair : r.pairs) {
      if (pair.robot_a == 2 || pair.robot_b == 2) {
        ASSERT_EQ(pair.num_ranges, 4);
        EXPECT_FALSE(pair.pairwise_ran);
      }
    }
    bool multilateration = false;
    for (const TeamStage& stage : r.stages) {
      multilateration = multilateration || stage.name == "multilateration";
    }
    EXPECT_TRUE(multilateration);
    ASSERT_TRUE(r.status.ok())
        << r.status.ToString() << " " << r.robots[2].status.ToString();
    for (int k = 1; k < 4; ++k) {
      EXPECT_LT(Difference(r.robots[k].frame, s.TrueFrame(0, k)).norm(), 1e-6)
          << "seed " << seed << ", robot " << k;
    }
    EXPECT_EQ(r.robots[2].num_ranges, 12);
  }
  // Noisy: ok with the truth inside 3 sigma whenever its covariance is
  // small enough to be ok; most seeds are.
  int ok = 0;
  for (uint64_t seed = 40; seed < 50; ++seed) {
    const sim::TeamSimulation s = FewRangesToEach(seed, /*noise=*/true);
    const TeamResult r = EstimateTeam(s.problem);
    const TeamRobotResult& c = r.robots[2];
    ASSERT_TRUE(c.status.ok() || c.status.code() == StatusCode::kUnobservable ||
                c.status.code() == StatusCode::kAmbiguous)
        << c.status.ToString();
    if (!c.status.ok()) continue;
    ++ok;
    ASSERT_TRUE(c.has_covariance);
    EXPECT_LT(Mahalanobis2(c.frame, s.TrueFrame(0, 2), c.covariance), 14.16)
        << "seed " << seed;
  }
  std::printf("robot placed by all its ranges: ok in %d of 10 noisy teams\n",
              ok);
  EXPECT_GE(ok, 7);
}

// Ranges of one pair biased by a metre (e.g. a miscalibrated radio): the
// other robots stay within 3 sigma of the clean answer, and of the truth.
TEST(TeamEstimatorTest, CorruptedPairDoesNotMoveTheOthers) {
  for (uint64_t seed : {21u, 22u, 23u}) {
    const sim::TeamSimulation clean = Simulate(5, 20, seed);
    sim::TeamSimulation bad = clean;
    for (TeamRange& range : bad.problem.ranges) {
      if (range.robot_a == 1 && range.robot_b == 2) range.range += 1.0;
    }
    const TeamResult a = EstimateTeam(clean.problem);
    const TeamResult b = EstimateTeam(bad.problem);
    ASSERT_TRUE(a.status.ok()) << a.status.ToString();
    ASSERT_TRUE(b.status.ok()) << b.status.ToString();
    for (int k = 1; k < 5; ++k) {
      EXPECT_LT(Mahalanobis2(b.robots[k].frame, a.robots[k].frame,
                             a.robots[k].covariance),
                14.16)
          << "seed " << seed << " robot " << k;
      EXPECT_LT(Mahalanobis2(b.robots[k].frame, clean.TrueFrame(0, k),
                             b.robots[k].covariance),
                14.16)
          << "seed " << seed << " robot " << k;
    }
    bool dropped = false;
    for (const TeamPairResult& p : b.pairs) {
      if (p.dropped) {
        EXPECT_EQ(p.robot_a, 1);
        EXPECT_EQ(p.robot_b, 2);
        dropped = true;
      }
    }
    EXPECT_TRUE(dropped) << "seed " << seed;
  }
}

TEST(TeamEstimatorTest, JointCovarianceHoldsTheMarginals) {
  const sim::TeamSimulation s = Simulate(4, 20, 31);
  const TeamResult r = EstimateTeam(s.problem);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  ASSERT_TRUE(r.has_joint_covariance);
  for (int a = 1; a < 4; ++a) {
    EXPECT_TRUE(r.CrossCovariance(a, a).isApprox(r.robots[a].covariance));
    for (int b = 1; b < 4; ++b) {
      EXPECT_TRUE(r.CrossCovariance(a, b).isApprox(
          r.CrossCovariance(b, a).transpose()));
    }
  }
  // Positive definite over all free frames.
  Eigen::LLT<Eigen::MatrixXd> llt(r.joint_covariance.bottomRightCorner(9, 9));
  EXPECT_EQ(llt.info(), Eigen::Success);
  EXPECT_TRUE(r.CrossCovariance(0, 1).isZero());
}

// The joint cost, written here independently of the library: ranges
// between the nodes' positions mapped by their robots' frames, and odometry
// increments whitened by their covariances.
struct TestRange {
  double z, sigma;
  template <typename T>
  bool operator()(const T* fa, const T* xa, const T* fb, const T* xb,
                  T* r) const {
    T pa[2], pb[2];
    pa[0] = fa[0] + cos(fa[2]) * xa[0] - sin(fa[2]) * xa[1];
    pa[1] = fa[1] + sin(fa[2]) * xa[0] + cos(fa[2]) * xa[1];
    pb[0] = fb[0] + cos(fb[2]) * xb[0] - sin(fb[2]) * xb[1];
    pb[1] = fb[1] + sin(fb[2]) * xb[0] + cos(fb[2]) * xb[1];
    const T d = sqrt((pa[0] - pb[0]) * (pa[0] - pb[0]) +
                     (pa[1] - pb[1]) * (pa[1] - pb[1]) + T(1e-30));
    r[0] = (d - z) / sigma;
    return true;
  }
};

struct TestOdometry {
  Pose2 measured;
  Eigen::Matrix3d whitening;  // L^-1 with covariance = L L^T
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    const T dx = b[0] - a[0], dy = b[1] - a[1];
    T e[3];
    e[0] = cos(a[2]) * dx + sin(a[2]) * dy - measured.x;
    e[1] = -sin(a[2]) * dx + cos(a[2]) * dy - measured.y;
    e[2] = b[2] - a[2] - measured.theta;
    e[2] = atan2(sin(e[2]), cos(e[2]));
    for (int i = 0; i < 3; ++i) {
      r[i] = whitening(i, 0) * e[0] + whitening(i, 1) * e[1] +
             whitening(i, 2) * e[2];
    }
    return true;
  }
};

struct TestState {
  std::vector<std::array<double, 3>> frames;
  std::vector<std::vector<std::array<double, 3>>> poses;
};

// Builds the joint problem over `state`; returns the cost at `state` when
// solve is false, the optimum's (written to state) otherwise.
double TestJointCost(const TeamProblem& team, TestState* state, bool solve) {
  ceres::Problem problem;
  const size_t m = team.robots.size();
  for (size_t r = 0; r < m; ++r) {
    problem.AddParameterBlock(state->frames[r].data(), 3);
    const OdometryChain& chain = team.robots[r].odometry;
    for (size_t k = 0; k < chain.poses.size(); ++k) {
      problem.AddParameterBlock(state->poses[r][k].data(), 3);
    }
    problem.SetParameterBlockConstant(state->poses[r][0].data());
    for (size_t k = 1; k < chain.poses.size(); ++k) {
      TestOdometry f;
      f.measured = chain.poses[k - 1].Inverse().Compose(chain.poses[k]);
      const Eigen::Matrix3d L =
          chain.increment_covariances[k - 1].llt().matrixL();
      f.whitening = L.inverse();
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<TestOdometry, 3, 3, 3>(
              new TestOdometry(f)),
          nullptr, state->poses[r][k - 1].data(), state->poses[r][k].data());
    }
  }
  problem.SetParameterBlockConstant(state->frames[0].data());
  for (const TeamRange& g : team.ranges) {
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<TestRange, 1, 3, 3, 3, 3>(
            new TestRange{g.range, g.sigma}),
        nullptr, state->frames[g.robot_a].data(),
        state->poses[g.robot_a][g.node_a].data(),
        state->frames[g.robot_b].data(),
        state->poses[g.robot_b][g.node_b].data());
  }
  if (!solve) {
    double cost = 0.0;
    problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr,
                     nullptr);
    return cost;
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.max_num_iterations = 200;
  options.function_tolerance = 1e-12;
  options.gradient_tolerance = 1e-12;
  options.parameter_tolerance = 1e-12;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  return summary.final_cost;
}

TestState DeadReckoned(const TeamProblem& team) {
  TestState s;
  s.frames.assign(team.robots.size(), {0.0, 0.0, 0.0});
  for (const TeamRobot& robot : team.robots) {
    s.poses.emplace_back();
    for (const Pose2& p : robot.odometry.poses) {
      s.poses.back().push_back({p.x, p.y, p.theta});
    }
  }
  return s;
}

// The team answer is the best of 60 random starts of the joint problem
// (frames uniform over 12 m x 12 m and all headings, chains dead-reckoned).
TEST(TeamEstimatorTest, ReachesTheOptimumOfAMultiStartSearch) {
  for (int robots : {3, 5}) {
    for (uint64_t seed : {61u, 62u}) {
      const sim::TeamSimulation s = Simulate(robots, 20, seed);
      const TeamResult r = EstimateTeam(s.problem);
      ASSERT_TRUE(r.status.ok()) << r.status.ToString();
      TestState answer = DeadReckoned(s.problem);
      for (int k = 0; k < robots; ++k) {
        answer.frames[k] = {r.robots[k].frame.x, r.robots[k].frame.y,
                            r.robots[k].frame.theta};
        for (size_t n = 0; n < answer.poses[k].size(); ++n) {
          const Pose2& p = r.robots[k].poses[n];
          answer.poses[k][n] = {p.x, p.y, p.theta};
        }
      }
      const double team_cost = TestJointCost(s.problem, &answer, false);
      EXPECT_NEAR(team_cost, r.cost, 1e-6 * (1.0 + r.cost));
      std::mt19937_64 rng(seed);
      std::uniform_real_distribution<double> position(-6.0, 6.0);
      std::uniform_real_distribution<double> heading(-M_PI, M_PI);
      double best = INFINITY;
      for (int start = 0; start < 60; ++start) {
        TestState state = DeadReckoned(s.problem);
        for (int k = 1; k < robots; ++k) {
          state.frames[k] = {position(rng), position(rng), heading(rng)};
        }
        best = std::min(best, TestJointCost(s.problem, &state, true));
      }
      EXPECT_LE(team_cost, best + 1e-6 * (1.0 + best))
          << robots << " robots, seed " << seed;
    }
  }
}

TEST(TeamEstimatorTest, RejectsBadInputWithAMessage) {
  const sim::TeamSimulation s = Simulate(3, 10, 41);
  {
    TeamProblem p = s.problem;
    p.robots.resize(1);
    EXPECT_EQ(EstimateTeam(p).status.code(), StatusCode::kInvalidArgument);
  }
  {
    TeamProblem p = s.problem;
    p.robots[1].id = p.robots[0].id;
    const TeamResult r = EstimateTeam(p);
    EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(r.status.message().find("twice"), std::string::npos);
  }
  {
    TeamProblem p = s.problem;
    p.ranges[3].node_b = 99;
    const TeamResult r = EstimateTeam(p);
    EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(r.status.message().find("ranges[3]"), std::string::npos);
  }
  {
    TeamProblem p = s.problem;
    p.ranges[0].sigma = -1.0;
    EXPECT_EQ(EstimateTeam(p).status.code(), StatusCode::kInvalidArgument);
  }
  {
    TeamProblem p = s.problem;
    p.ranges[0].robot_b = p.ranges[0].robot_a;
    EXPECT_EQ(EstimateTeam(p).status.code(), StatusCode::kInvalidArgument);
  }
  {
    TeamProblem p = s.problem;
    p.robots[2].odometry.increment_covariances[0].setZero();
    const TeamResult r = EstimateTeam(p);
    EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(r.status.message().find("robots[2]"), std::string::npos);
  }
  {
    TeamOptions o;
    o.reference = 5;
    EXPECT_EQ(EstimateTeam(s.problem, o).status.code(),
              StatusCode::kInvalidArgument);
  }
}

}  // namespace
}  // namespace rangepose
