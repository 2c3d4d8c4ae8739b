// EstimateTeam on simulated teams with known truth (team_simulation.h).
#include "rangepose/solvers/team_estimator.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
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
