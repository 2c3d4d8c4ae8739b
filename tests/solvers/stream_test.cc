// Tests of the stream input (solvers/stream.h) and the stream simulator.
#include "rangepose/solvers/stream.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "rangepose/core/angle.h"
#include "rangepose/globalinit/odometry.h"
#include "rangepose/testing/stream_simulation.h"

namespace rangepose {
namespace {

// A constant-twist arc of speed v and turn rate w for time t, closed form.
Pose2 Arc(double v, double w, double t) {
  if (w == 0.0) return Pose2{v * t, 0.0, 0.0};
  const double a = w * t;
  return Pose2{v / w * std::sin(a), v / w * (1.0 - std::cos(a)), a};
}

void ExpectPoseNear(const Pose2& a, const Pose2& b, double tol) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(WrapAngle(a.theta - b.theta), 0.0, tol);
}

TEST(InterpolatePoseTest, EndpointsAndConstantTwistArc) {
  const Pose2 a{1.0, -2.0, 0.7};
  for (const double w : {0.0, 0.4, -1.3, 2.9}) {
    const Pose2 b = a.Compose(Arc(0.8, w, 1.0));
    ExpectPoseNear(InterpolatePose(3.0, a, 5.0, b, 3.0), a, 1e-12);
    ExpectPoseNear(InterpolatePose(3.0, a, 5.0, b, 5.0), b, 1e-12);
    for (const double s : {0.1, 0.25, 0.5, 0.9}) {
      // The arc through a and b, at the fraction s of the way.
      ExpectPoseNear(InterpolatePose(3.0, a, 5.0, b, 3.0 + 2.0 * s),
                     a.Compose(Arc(0.8, w, s)), 1e-12);
    }
  }
  // Heading wrap: from 3.1 to -3.1 rad the short way (through pi).
  const Pose2 c{0.0, 0.0, 3.1}, d{0.0, 0.0, -3.1};
  EXPECT_NEAR(WrapAngle(InterpolatePose(0.0, c, 1.0, d, 0.5).theta - M_PI), 0.0,
              1e-12);
}

TEST(IncrementCovarianceTest, ClosedForm) {
  OdometryNoiseModel noise;
  noise.along_per_m = 0.04;
  noise.cross_per_m = 0.01;
  noise.heading_per_rad = 0.03;
  noise.heading_per_m = 0.02;
  // Straight ahead, 2 m: diag(along, cross, heading) * 2.
  Eigen::Matrix3d q = IncrementCovariance(Pose2{2.0, 0.0, 0.0}, noise);
  EXPECT_NEAR(q(0, 0), 0.08, 1e-15);
  EXPECT_NEAR(q(1, 1), 0.02, 1e-15);
  EXPECT_NEAR(q(2, 2), 0.04, 1e-15);
  EXPECT_NEAR(q(0, 1), 0.0, 1e-15);
  // Sideways chord (along y), turning -0.5 rad: along/cross swap axes.
  q = IncrementCovariance(Pose2{0.0, -3.0, -0.5}, noise);
  EXPECT_NEAR(q(0, 0), 0.03, 1e-15);
  EXPECT_NEAR(q(1, 1), 0.12, 1e-15);
  EXPECT_NEAR(q(2, 2), 0.03 * 0.5 + 0.02 * 3.0, 1e-15);
  // 45 degree chord of length sqrt(2): off-diagonal (along - cross) / 2 * ds.
  q = IncrementCovariance(Pose2{1.0, 1.0, 0.0}, noise);
  EXPECT_NEAR(q(0, 1), 0.5 * (0.04 - 0.01) * std::sqrt(2.0), 1e-15);
  EXPECT_NEAR(q(0, 2), 0.0, 1e-15);
  // Turning on the spot: heading variance only.
  q = IncrementCovariance(Pose2{0.0, 0.0, 1.0}, noise);
  EXPECT_NEAR((q.topLeftCorner<2, 2>().norm()), 0.0, 1e-15);
  EXPECT_NEAR(q(2, 2), 0.03, 1e-15);
}

// One robot driving arcs at 50 Hz: the propagated covariance of the
// increment between two nodes against a Monte Carlo of the noise model as a
// continuous process (every sample step cut into 10 sub-steps, each with
// its own independent error of the model's covariance; the nodes lie on
// sub-step boundaries between samples).
TEST(StreamCovarianceTest, NodeIncrementMatchesMonteCarlo) {
  const double dt = 0.02;
  const int steps = 40, sub = 10;
  std::vector<Pose2> truth(1);  // at sub-step boundaries
  std::vector<Pose2> sub_steps;
  for (int k = 0; k < steps * sub; ++k) {
    const double w = k < steps * sub / 2 ? 0.9 : -0.5;
    sub_steps.push_back(Arc(0.5, w, dt / sub));
    truth.push_back(truth.back().Compose(sub_steps.back()));
  }
  StreamProblem stream;
  stream.robots.resize(2);
  for (int r = 0; r < 2; ++r) {
    stream.robots[r].id = r == 0 ? "A" : "B";
    for (int k = 0; k <= steps; ++k) {
      const Pose2& p = truth[k * sub];
      stream.robots[r].odometry.t.push_back(k * dt);
      stream.robots[r].odometry.x.push_back(p.x);
      stream.robots[r].odometry.y.push_back(p.y);
      stream.robots[r].odometry.theta.push_back(p.theta);
    }
  }
  // Nodes at sub-step boundaries: 3 -> 7 (one sample interval), 7 -> 263
  // (across 25 samples), 263 -> 300 (ends on a sample).
  const std::vector<int> nodes = {3, 7, 263, 300};
  for (const int n : nodes) {
    stream.ranges.push_back({n * dt / sub, "A", "B", "", "", 1.0, 0.1});
  }
  StreamOptions options;
  options.increment_variance_floor = 0.0;
  StreamTeamProblem built;
  ASSERT_TRUE(BuildTeamProblem(stream, options, &built).ok());
  const OdometryChain& chain = built.team.robots[0].odometry;
  ASSERT_EQ(chain.poses.size(), nodes.size());
  for (size_t k = 0; k < nodes.size(); ++k) {
    ExpectPoseNear(chain.poses[k], Between(truth[nodes[0]], truth[nodes[k]]),
                   1e-12);
  }

  const OdometryNoiseModel noise = stream.robots[0].noise;
  std::vector<Eigen::Matrix3d> sqrt_q;
  for (const Pose2& s : sub_steps) {
    // The model's covariance of one sub-step, built here from its
    // definition (chord frame), with a tiny jitter for the Cholesky.
    const double ds = std::hypot(s.x, s.y);
    const Eigen::Matrix2d c = RotationMatrix(std::atan2(s.y, s.x));
    Eigen::Matrix3d q = Eigen::Matrix3d::Zero();
    q.topLeftCorner<2, 2>() =
        c *
        Eigen::Vector2d(noise.along_per_m * ds, noise.cross_per_m * ds)
            .asDiagonal() *
        c.transpose();
    q(2, 2) =
        noise.heading_per_rad * std::abs(s.theta) + noise.heading_per_m * ds;
    sqrt_q.push_back(Eigen::LLT<Eigen::Matrix3d>(q).matrixL());
  }
  const int trials = 20000;
  std::mt19937_64 rng(16);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<Eigen::Matrix3d> sample(nodes.size() - 1,
                                      Eigen::Matrix3d::Zero());
  for (int trial = 0; trial < trials; ++trial) {
    Pose2 noisy;
    std::vector<Pose2> at(nodes.size());
    size_t next = 0;
    for (int k = 0; k <= steps * sub && next < nodes.size(); ++k) {
      if (k == nodes[next]) at[next++] = noisy;
      if (k == steps * sub) break;
      const Eigen::Vector3d e =
          sqrt_q[k] * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
      const Pose2& s = sub_steps[k];
      noisy = noisy.Compose(Pose2{s.x + e(0), s.y + e(1), s.theta + e(2)});
    }
    for (size_t k = 0; k + 1 < nodes.size(); ++k) {
      const Pose2 measured = Between(at[k], at[k + 1]);
      const Pose2 exact = Between(truth[nodes[k]], truth[nodes[k + 1]]);
      const Eigen::Vector3d d(measured.x - exact.x, measured.y - exact.y,
                              WrapAngle(measured.theta - exact.theta));
      sample[k] += d * d.transpose() / trials;
    }
  }
  // 20000 draws: the sample variances have a relative standard error of
  // sqrt(2 / 20000) = 1%, the correlations one of 0.007; the first-order
  // model's error at these noise levels (heading errors of a few 0.01 rad)
  // is below 1%. Tolerance: 5% of the variances, 0.04 in correlation.
  for (size_t k = 0; k + 1 < nodes.size(); ++k) {
    const Eigen::Matrix3d& p = chain.increment_covariances[k];
    SCOPED_TRACE("increment " + std::to_string(k));
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(sample[k](i, i) / p(i, i), 1.0, 0.05) << "entry " << i;
      for (int j = i + 1; j < 3; ++j) {
        const double scale = std::sqrt(p(i, i) * p(j, j));
        EXPECT_NEAR((sample[k](i, j) - p(i, j)) / scale, 0.0, 0.04)
            << "entry " << i << ", " << j;
      }
    }
  }
}

// --- bad input -----------------------------------------------------------

StreamProblem GoodStream() {
  StreamProblem s;
  s.robots.resize(2);
  for (int r = 0; r < 2; ++r) {
    StreamRobot& robot = s.robots[r];
    robot.id = r == 0 ? "A" : "B";
    for (int k = 0; k < 11; ++k) {
      robot.odometry.t.push_back(0.1 * k);
      robot.odometry.x.push_back(0.05 * k);
      robot.odometry.y.push_back(r * 0.01 * k);
      robot.odometry.theta.push_back(0.02 * k);
    }
    robot.antennas["tag0"] = Eigen::Vector2d(0.2, 0.0);
  }
  for (int i = 0; i < 8; ++i) {
    s.ranges.push_back({0.05 + 0.1 * i, "A", "B", "tag0", "", 2.0, 0.1});
  }
  return s;
}

struct BadCase {
  const char* name;
  std::function<void(StreamProblem*, StreamOptions*)> corrupt;
  const char* message;  // a substring of the expected message
};

TEST(BuildTeamProblemTest, EveryBadStreamIsNamed) {
  const double nan = std::nan("");
  const std::vector<BadCase> cases = {
      {"one robot",
       [](StreamProblem* s, StreamOptions*) { s->robots.pop_back(); },
       "at least 2 robots"},
      {"empty id",
       [](StreamProblem* s, StreamOptions*) { s->robots[1].id = ""; },
       "robots[1].id is empty"},
      {"duplicate id",
       [](StreamProblem* s, StreamOptions*) { s->robots[1].id = "A"; },
       "robots[1].id = 'A' is also robots[0].id"},
      {"no odometry",
       [](StreamProblem* s, StreamOptions*) {
         s->robots[0].odometry = OdometryStream();
       },
       "robots[0] ('A').odometry.t is empty"},
      {"length mismatch",
       [](StreamProblem* s, StreamOptions*) {
         s->robots[1].odometry.theta.pop_back();
       },
       "robots[1] ('B').odometry.theta has 10 entries but odometry.t has 11"},
      {"non-finite t",
       [nan](StreamProblem* s, StreamOptions*) {
         s->robots[1].odometry.t[7] = nan;
       },
       "robots[1] ('B').odometry.t[7] = nan is not finite"},
      {"non-finite x",
       [](StreamProblem* s, StreamOptions*) {
         s->robots[0].odometry.x[3] = INFINITY;
       },
       "robots[0] ('A').odometry.x[3] = inf is not finite"},
      {"unsorted t",
       [](StreamProblem* s, StreamOptions*) {
         s->robots[0].odometry.t[4] = 0.25;
       },
       "robots[0] ('A').odometry.t[4] = 0.25 is before t[3] = 0.3"},
      {"repeated t",
       [](StreamProblem* s, StreamOptions*) {
         s->robots[0].odometry.t[4] = s->robots[0].odometry.t[3];
       },
       "robots[0] ('A').odometry.t[4] = 0.3 repeats t[3]"},
      {"negative noise",
       [](StreamProblem* s, StreamOptions*) {
         s->robots[1].noise.heading_per_m = -0.1;
       },
       "robots[1] ('B').odometry_noise.heading_per_m = -0.1 must be finite "
       "and >= 0"},
      {"non-finite noise",
       [nan](StreamProblem* s, StreamOptions*) {
         s->robots[0].noise.along_per_m = nan;
       },
       "robots[0] ('A').odometry_noise.along_per_m = nan"},
      {"non-finite antenna",
       [nan](StreamProblem* s, StreamOptions*) {
         s->robots[1].antennas["tag0"].y() = nan;
       },
       "robots[1] ('B').antennas.tag0 is not finite"},
      {"no ranges", [](StreamProblem* s, StreamOptions*) { s->ranges.clear(); },
       "no ranges"},
      {"unknown from",
       [](StreamProblem* s, StreamOptions*) { s->ranges[2].from = "Z"; },
       "ranges[2].from = 'Z' is not a robot id"},
      {"unknown to",
       [](StreamProblem* s, StreamOptions*) { s->ranges[5].to = "C"; },
       "ranges[5].to = 'C' is not a robot id"},
      {"to itself",
       [](StreamProblem* s, StreamOptions*) { s->ranges[3].to = "A"; },
       "ranges[3] is from robot 'A' to itself"},
      {"unknown antenna",
       [](StreamProblem* s, StreamOptions*) {
         s->ranges[4].to_antenna = "tag9";
       },
       "ranges[4].to_antenna = 'tag9' is not an antenna of robot 'B' (it "
       "has: tag0)"},
      {"non-finite range time",
       [nan](StreamProblem* s, StreamOptions*) { s->ranges[6].t = nan; },
       "ranges[6].t = nan is not finite"},
      {"zero range",
       [](StreamProblem* s, StreamOptions*) { s->ranges[1].range = 0.0; },
       "ranges[1].range = 0 must be finite and > 0"},
      {"non-finite range",
       [](StreamProblem* s, StreamOptions*) { s->ranges[1].range = INFINITY; },
       "ranges[1].range = inf must be finite and > 0"},
      {"zero sigma",
       [](StreamProblem* s, StreamOptions*) { s->ranges[7].sigma = 0.0; },
       "ranges[7].sigma = 0 must be finite and > 0"},
      {"negative sigma",
       [](StreamProblem* s, StreamOptions*) { s->ranges[7].sigma = -1.0; },
       "ranges[7].sigma = -1 must be finite and > 0"},
      {"gap around a range",
       [](StreamProblem*, StreamOptions* o) { o->max_odometry_gap = 0.05; },
       "ranges[0] at t = 0.05 falls in a 0.1 s gap of robots[0] ('A')'s "
       "odometry (t[0] = 0 to t[1] = 0.1), longer than max_odometry_gap = "
       "0.05 s"},
      {"bad max gap",
       [](StreamProblem*, StreamOptions* o) { o->max_odometry_gap = 0.0; },
       "StreamOptions.max_odometry_gap = 0 must be finite and > 0"},
      {"bad floor",
       [](StreamProblem*, StreamOptions* o) {
         o->increment_variance_floor = -1.0;
       },
       "StreamOptions.increment_variance_floor = -1"},
      {"every range dropped",
       [](StreamProblem* s, StreamOptions*) {
         for (StreamRange& r : s->ranges) r.t += 100.0;
       },
       "every one of the 8 ranges was dropped"},
  };
  {
    StreamTeamProblem out;
    ASSERT_TRUE(BuildTeamProblem(GoodStream(), StreamOptions(), &out).ok());
  }
  for (const BadCase& c : cases) {
    SCOPED_TRACE(c.name);
    StreamProblem stream = GoodStream();
    StreamOptions options;
    c.corrupt(&stream, &options);
    StreamTeamProblem out;
    const Status s = BuildTeamProblem(stream, options, &out);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(s.message().find(c.message), std::string::npos) << s.message();
    const StreamResult r = EstimateStream(stream, options);
    EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(r.status.message(), s.message());
  }
}

TEST(BuildTeamProblemTest, RangesOutsideASpanAreDroppedAndListed) {
  StreamProblem stream = GoodStream();
  stream.ranges[0].t = -0.5;                                   // before both
  stream.robots[1].odometry.t.back() = 1.5;                    // B ends later
  stream.ranges.push_back({1.2, "A", "B", "", "", 2.0, 0.1});  // after A
  stream.ranges.push_back({1.0, "B", "A", "", "", 2.0, 0.1});  // at A's end
  StreamTeamProblem out;
  StreamOptions options;
  ASSERT_TRUE(BuildTeamProblem(stream, options, &out).ok());
  ASSERT_EQ(out.dropped_ranges.size(), 2u);
  EXPECT_EQ(out.dropped_ranges[0].index, 0);
  EXPECT_NE(out.dropped_ranges[0].reason.find(
                "t = -0.5 is outside the odometry span [0, 1] of robot 'A'"),
            std::string::npos)
      << out.dropped_ranges[0].reason;
  EXPECT_EQ(out.dropped_ranges[1].index, 8);
  EXPECT_EQ(out.team.ranges.size(), 8u);
  EXPECT_EQ(out.stream_range_index.front(), 1);
  EXPECT_EQ(out.stream_range_index.back(), 9);
  // The first kept range defines the frames: node 0 is at t = 0.15, the
  // identity; nodes at every kept time.
  for (int r = 0; r < 2; ++r) {
    EXPECT_DOUBLE_EQ(out.node_times[r].front(), 0.15);
    EXPECT_DOUBLE_EQ(out.node_times[r].back(), 1.0);
    EXPECT_EQ(out.team.robots[r].odometry.poses.size(), 8u);
    ExpectPoseNear(out.team.robots[r].odometry.poses[0], Pose2(), 0.0);
  }
  // Lever arms go into the team ranges, untouched.
  EXPECT_EQ(out.team.ranges[0].antenna_a, Eigen::Vector2d(0.2, 0.0));
  EXPECT_EQ(out.team.ranges[0].antenna_b, Eigen::Vector2d::Zero());
  EXPECT_EQ(out.team.ranges.back().robot_a, 1);  // from B
}

TEST(BuildTeamProblemTest, RobotWithoutRangesIsUnobservable) {
  sim::StreamSimulationOptions options;
  options.num_robots = 3;
  options.duration = 10.0;
  std::mt19937_64 rng(3);
  sim::StreamSimulation sim;
  ASSERT_TRUE(sim::SimulateStream(options, &rng, &sim).ok());
  StreamProblem stream = sim.problem;
  // Keep only A-B ranges.
  stream.ranges.erase(
      std::remove_if(stream.ranges.begin(), stream.ranges.end(),
                     [](const StreamRange& r) { return r.to == "C"; }),
      stream.ranges.end());
  const StreamResult r = EstimateStream(stream);
  ASSERT_EQ(r.team.robots.size(), 3u);
  EXPECT_EQ(r.status.code(), StatusCode::kUnobservable);
  EXPECT_EQ(r.team.robots[2].status.code(), StatusCode::kUnobservable);
  EXPECT_NE(r.team.robots[2].status.message().find("robot 'C' has no range"),
            std::string::npos)
      << r.team.robots[2].status.message();
  // B is still answered (ok or ambiguous, with its minima).
  EXPECT_NE(r.team.robots[1].status.code(), StatusCode::kUnobservable)
      << r.team.robots[1].status.message();
  EXPECT_FALSE(r.team.robots[1].minima.empty());
}

// --- simulated logs --------------------------------------------------------

TEST(StreamSimulationTest, NoiseFreeLogRecoversTheTrueFrames) {
  sim::StreamSimulationOptions options;
  options.num_robots = 3;
  options.duration = 12.0;
  options.add_odometry_noise = false;
  options.add_range_noise = false;
  std::mt19937_64 rng(7);
  sim::StreamSimulation sim;
  ASSERT_TRUE(sim::SimulateStream(options, &rng, &sim).ok());
  // Odometry at 50 Hz, ranges at 10 Hz between samples; one node per
  // range instant (the pairs at one instant share it).
  const StreamRobot& a = sim.problem.robots[0];
  EXPECT_NEAR(a.odometry.t[1] - a.odometry.t[0], 0.02, 1e-12);
  StreamTeamProblem built;
  ASSERT_TRUE(BuildTeamProblem(sim.problem, StreamOptions(), &built).ok());
  const size_t instants = sim.problem.ranges.size() / 3;
  for (int r = 0; r < 3; ++r) {
    EXPECT_EQ(built.node_times[r].size(), instants);
    for (const double t : built.node_times[r]) {
      const std::vector<double>& ts = sim.problem.robots[r].odometry.t;
      EXPECT_FALSE(std::binary_search(ts.begin(), ts.end(), t));
    }
  }
  const StreamResult result = EstimateStream(sim.problem);
  ASSERT_EQ(result.team.robots.size(), 3u);
  for (int r = 1; r < 3; ++r) {
    SCOPED_TRACE(r);
    EXPECT_TRUE(result.team.robots[r].status.ok())
        << result.team.robots[r].status.message();
    ExpectPoseNear(result.team.robots[r].frame, sim.TrueFrame(0, r), 1e-6);
  }
}

double Nees(const Pose2& estimate, const Pose2& truth,
            const Eigen::Matrix3d& covariance) {
  const Eigen::Vector3d e(estimate.x - truth.x, estimate.y - truth.y,
                          WrapAngle(estimate.theta - truth.theta));
  return e.dot(covariance.ldlt().solve(e));
}

// Simulated logs (50 Hz odometry, 10 Hz ranges between samples, no
// antennas, no bias): the frames' NEES is chi-square with 3 degrees of
// freedom when the propagated covariances are right (median 2.37, 95%
// below 7.81).
TEST(StreamSimulationTest, NeesIsConsistent) {
  std::vector<double> nees;
  int failures = 0;
  for (int run = 0; run < 40; ++run) {
    sim::StreamSimulationOptions options;
    options.num_robots = 3;
    options.duration = 10.0;
    std::mt19937_64 rng(1000 + run);
    sim::StreamSimulation sim;
    ASSERT_TRUE(sim::SimulateStream(options, &rng, &sim).ok());
    const StreamResult r = EstimateStream(sim.problem);
    for (int k = 1; k < 3; ++k) {
      const TeamRobotResult& robot = r.team.robots[k];
      if (!robot.has_covariance) {
        ++failures;
        continue;
      }
      nees.push_back(Nees(robot.frame, sim.TrueFrame(0, k), robot.covariance));
    }
  }
  ASSERT_GE(nees.size(), 70u) << failures << " robots without covariance";
  std::sort(nees.begin(), nees.end());
  const double median = nees[nees.size() / 2];
  const double inside = std::count_if(nees.begin(), nees.end(),
                                      [](double x) { return x < 7.81; }) /
                        static_cast<double>(nees.size());
  std::printf("stream NEES: %zu frames, median %.3f, %.1f%% inside 7.81\n",
              nees.size(), median, 100.0 * inside);
  EXPECT_GE(median, 1.9);
  EXPECT_LE(median, 3.3);
  EXPECT_GE(inside, 0.85);
}

}  // namespace
}  // namespace rangepose
