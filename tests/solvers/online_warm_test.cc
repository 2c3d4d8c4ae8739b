// The online estimator's warm path (solvers/src/online_warm.h): Gauss-Newton
// on the team's joint problem against EstimateTeam's Ceres solution and
// covariance on simulated teams, and, with antenna lever arms (which
// EstimateTeam does not take yet), against the stationarity of the cost
// written out independently here (central differences).
#include "online_warm.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <random>
#include <vector>

#include "rangepose/core/angle.h"
#include "rangepose/cost_functions/odometry_residual.h"
#include "rangepose/globalinit/odometry.h"
#include "rangepose/solvers/team_estimator.h"
#include "rangepose/testing/team_simulation.h"

namespace rangepose {
namespace {

sim::TeamSimulation Team(int robots, uint64_t seed) {
  sim::TeamSimulationOptions options;
  options.num_robots = robots;
  options.num_nodes = 20;
  std::mt19937_64 rng(seed);
  sim::TeamSimulation s;
  EXPECT_TRUE(sim::SimulateTeam(options, &rng, &s).ok());
  return s;
}

std::vector<std::vector<double>> NodeTimes(const TeamProblem& team) {
  std::vector<std::vector<double>> times;
  for (const TeamRobot& r : team.robots) {
    std::vector<double> t;
    for (size_t k = 0; k < r.odometry.poses.size(); ++k) t.push_back(k);
    times.push_back(t);
  }
  return times;
}

// The joint cost, written from the definitions (team_joint.cc, with the
// lever arm rotating with the node pose).
double JointCost(const TeamProblem& team, const internal::WarmSolution& s) {
  double cost = 0.0;
  for (const TeamRange& r : team.ranges) {
    const Pose2& fa = s.frames[r.robot_a];
    const Pose2& fb = s.frames[r.robot_b];
    const Pose2& xa = s.poses[r.robot_a][r.node_a];
    const Pose2& xb = s.poses[r.robot_b][r.node_b];
    const Eigen::Vector2d qa = fa.Transform(xa.Transform(r.antenna_a));
    const Eigen::Vector2d qb = fb.Transform(xb.Transform(r.antenna_b));
    const double e = ((qa - qb).norm() - r.range) / r.sigma;
    cost += 0.5 * e * e;
  }
  for (size_t q = 0; q < team.robots.size(); ++q) {
    const OdometryChain& c = team.robots[q].odometry;
    for (size_t k = 1; k < c.poses.size(); ++k) {
      const Pose2 m = Between(c.poses[k - 1], c.poses[k]);
      const Pose2 d = Between(s.poses[q][k - 1], s.poses[q][k]);
      const Eigen::Vector3d e(d.x - m.x, d.y - m.y,
                              WrapAngle(d.theta - m.theta));
      cost += 0.5 * e.dot(c.increment_covariances[k - 1].ldlt().solve(e));
    }
  }
  return cost;
}

internal::WarmSolution Start(const TeamProblem& team,
                             const std::vector<Pose2>& frames) {
  internal::WarmSolution s;
  s.frames = frames;
  for (const TeamRobot& r : team.robots) s.poses.push_back(r.odometry.poses);
  return s;
}

TEST(OnlineWarmTest, FindsEstimateTeamsOptimumAndCovariance) {
  for (int robots : {2, 3, 5}) {
    const sim::TeamSimulation sim = Team(robots, 700 + robots);
    const TeamResult team = EstimateTeam(sim.problem);
    ASSERT_TRUE(team.status.ok()) << team.status.ToString();
    // Start from the dead-reckoned chains and frames 0.2 m, 0.1 rad off.
    std::vector<Pose2> frames;
    for (const TeamRobotResult& r : team.robots) {
      Pose2 f = r.frame;
      if (frames.empty()) {
        f = Pose2();
      } else {
        f.x += 0.2;
        f.y -= 0.2;
        f.theta += 0.1;
      }
      frames.push_back(f);
    }
    internal::WarmSolution s = Start(sim.problem, frames);
    const std::vector<bool> use(sim.problem.ranges.size(), true);
    ASSERT_TRUE(internal::SolveWarm(sim.problem, 0, use, NodeTimes(sim.problem),
                                    30, 1e-10, &s)
                    .ok());
    EXPECT_TRUE(s.converged);
    EXPECT_NEAR(s.cost, team.cost, 1e-6 * (1.0 + team.cost));
    EXPECT_NEAR(s.cost, JointCost(sim.problem, s), 1e-9 * (1.0 + s.cost));
    for (int r = 1; r < robots; ++r) {
      const TeamRobotResult& want = team.robots[r];
      EXPECT_NEAR(s.frames[r].x, want.frame.x, 1e-6) << robots << " " << r;
      EXPECT_NEAR(s.frames[r].y, want.frame.y, 1e-6);
      EXPECT_NEAR(WrapAngle(s.frames[r].theta - want.frame.theta), 0.0, 1e-6);
      const Eigen::Matrix3d c = s.frame_covariance.block<3, 3>(3 * r, 3 * r);
      EXPECT_LT((c - want.covariance).norm(), 1e-4 * want.covariance.norm());
      for (int q = 1; q < robots; ++q) {
        EXPECT_LT((s.frame_covariance.block<3, 3>(3 * r, 3 * q) -
                   team.CrossCovariance(r, q))
                      .norm(),
                  1e-4 * want.covariance.norm());
      }
    }
  }
}

TEST(OnlineWarmTest, LeverArmsRotateWithThePoseAtTheOptimum) {
  sim::TeamSimulation sim = Team(3, 42);
  // Antennas 0.2 m off centre; the ranges are the simulated ones (the
  // optimum moves, the test only asks that it is one).
  for (TeamRange& r : sim.problem.ranges) {
    r.antenna_a = Eigen::Vector2d(0.2, 0.0);
    r.antenna_b = Eigen::Vector2d(-0.1, 0.15);
  }
  std::vector<Pose2> frames;
  for (int r = 0; r < 3; ++r) frames.push_back(sim.TrueFrame(0, r));
  internal::WarmSolution s = Start(sim.problem, frames);
  const std::vector<bool> use(sim.problem.ranges.size(), true);
  ASSERT_TRUE(internal::SolveWarm(sim.problem, 0, use, NodeTimes(sim.problem),
                                  30, 1e-10, &s)
                  .ok());
  ASSERT_TRUE(s.converged);
  EXPECT_NEAR(s.cost, JointCost(sim.problem, s), 1e-9 * (1.0 + s.cost));
  // Central differences of the independent cost: zero gradient in every
  // free frame and node coordinate.
  const double h = 1e-6;
  auto perturbed = [&](Pose2* p, int i, double d) {
    double* v[3] = {&p->x, &p->y, &p->theta};
    *v[i] += d;
    const double c = JointCost(sim.problem, s);
    *v[i] -= d;
    return c;
  };
  double worst = 0.0;
  for (int r = 0; r < 3; ++r) {
    for (int i = 0; i < 3; ++i) {
      if (r > 0) {
        const double g =
            (perturbed(&s.frames[r], i, h) - perturbed(&s.frames[r], i, -h)) /
            (2 * h);
        worst = std::max(worst, std::abs(g));
      }
      for (size_t k = 1; k < s.poses[r].size(); ++k) {
        const double g = (perturbed(&s.poses[r][k], i, h) -
                          perturbed(&s.poses[r][k], i, -h)) /
                         (2 * h);
        worst = std::max(worst, std::abs(g));
      }
    }
  }
  EXPECT_LT(worst, 1e-3);
  // And the optimum differs from the one without lever arms by more than
  // that tolerance (the arms are used).
  sim::TeamSimulation plain = Team(3, 42);
  internal::WarmSolution p = Start(plain.problem, frames);
  ASSERT_TRUE(internal::SolveWarm(plain.problem, 0, use,
                                  NodeTimes(plain.problem), 30, 1e-10, &p)
                  .ok());
  EXPECT_GT(std::abs(p.frames[1].x - s.frames[1].x) +
                std::abs(p.frames[1].y - s.frames[1].y),
            1e-3);
}

TEST(OnlineWarmTest, UndeterminedFrameIsASolverFailure) {
  sim::TeamSimulation sim = Team(3, 9);
  // Robot C loses every range: its frame is not determined.
  std::vector<TeamRange> kept;
  for (const TeamRange& r : sim.problem.ranges) {
    if (r.robot_a != 2 && r.robot_b != 2) kept.push_back(r);
  }
  sim.problem.ranges = kept;
  std::vector<Pose2> frames(3);
  internal::WarmSolution s = Start(sim.problem, frames);
  const std::vector<bool> use(kept.size(), true);
  const Status st = internal::SolveWarm(sim.problem, 0, use,
                                        NodeTimes(sim.problem), 10, 1e-10, &s);
  EXPECT_EQ(st.code(), StatusCode::kSolverFailure);
  EXPECT_FALSE(s.has_covariance);
}

}  // namespace
}  // namespace rangepose
