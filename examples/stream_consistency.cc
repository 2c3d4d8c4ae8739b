// examples/stream_consistency: the NEES of EstimateStream's frames over many
// seeded simulated logs (testing/stream_simulation.h): 50 Hz odometry,
// 10 Hz ranges between odometry samples. The large sweep behind the
// consistency figures of docs/streams.md; tests/solvers/stream_test.cc runs
// a small version.
//
//   build/bin/stream_consistency --runs=200 --robots=3 --duration=15
#include <gflags/gflags.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>
#include <vector>

#include "example_flags.h"
#include "rangepose/core/angle.h"
#include "rangepose/solvers/stream.h"
#include "rangepose/testing/stream_simulation.h"

DEFINE_int32(runs, 100, "simulated logs");
DEFINE_int32(robots, 3, "robots per log");
DEFINE_double(duration, 15.0, "seconds of odometry per log");
DEFINE_double(noise_scale, 1.0,
              "multiplies every variance of the simulator's default odometry "
              "noise model");
DEFINE_double(range_sigma, 0.05, "range noise standard deviation, m");
DEFINE_double(antenna_offset, 0.0,
              "every robot has one antenna this far ahead of its origin, m");
DEFINE_double(range_bias, 0.0, "every pair's constant range bias, m");
DEFINE_bool(estimate_range_bias, false, "estimate the pair biases");
DEFINE_bool(verbose, false, "print every frame's NEES and status");
DEFINE_int32(seed, 1000, "seed of the first run (run k uses seed + k)");

namespace {
const char kUsage[] = "the NEES of EstimateStream on simulated logs";
}

int main(int argc, char** argv) {
  bool help = false;
  if (!rangepose::examples::ParseFlags(argc, argv, __FILE__, &help)) return 2;
  if (help) {
    rangepose::examples::PrintHelp("stream_consistency", kUsage, __FILE__);
    return 0;
  }
  std::vector<double> nees;
  int unanswered = 0, not_ok = 0;
  for (int run = 0; run < FLAGS_runs; ++run) {
    rangepose::sim::StreamSimulationOptions options;
    options.num_robots = FLAGS_robots;
    options.duration = FLAGS_duration;
    options.range_sigma = FLAGS_range_sigma;
    options.odometry_noise.along_per_m *= FLAGS_noise_scale;
    options.odometry_noise.cross_per_m *= FLAGS_noise_scale;
    options.odometry_noise.heading_per_rad *= FLAGS_noise_scale;
    options.odometry_noise.heading_per_m *= FLAGS_noise_scale;
    options.range_bias = FLAGS_range_bias;
    options.estimate_range_bias = FLAGS_estimate_range_bias;
    if (FLAGS_antenna_offset != 0.0) {
      options.antennas.assign(
          FLAGS_robots, {{"tag", Eigen::Vector2d(FLAGS_antenna_offset, 0.0)}});
    }
    std::mt19937_64 rng(FLAGS_seed + run);
    rangepose::sim::StreamSimulation sim;
    const rangepose::Status s = SimulateStream(options, &rng, &sim);
    if (!s.ok()) {
      std::fprintf(stderr, "%s\n", s.ToString().c_str());
      return 2;
    }
    const rangepose::StreamResult r = rangepose::EstimateStream(sim.problem);
    if (r.team.robots.empty()) {
      std::fprintf(stderr, "run %d: %s\n", run, r.status.ToString().c_str());
      return 1;
    }
    for (int k = 1; k < FLAGS_robots; ++k) {
      const rangepose::TeamRobotResult& robot = r.team.robots[k];
      if (!robot.status.ok()) ++not_ok;
      if (!robot.has_covariance) {
        ++unanswered;
        continue;
      }
      const rangepose::Pose2 truth = sim.TrueFrame(0, k);
      const Eigen::Vector3d e(
          robot.frame.x - truth.x, robot.frame.y - truth.y,
          rangepose::WrapAngle(robot.frame.theta - truth.theta));
      nees.push_back(e.dot(robot.covariance.ldlt().solve(e)));
      if (FLAGS_verbose) {
        std::printf(
            "run %d robot %d: NEES %.2f, error (%.3f, %.3f, %.3f), "
            "sd (%.3f, %.3f, %.3f), %s\n",
            run, k, nees.back(), e(0), e(1), e(2),
            std::sqrt(robot.covariance(0, 0)),
            std::sqrt(robot.covariance(1, 1)),
            std::sqrt(robot.covariance(2, 2)), robot.status.ToString().c_str());
      }
    }
  }
  std::sort(nees.begin(), nees.end());
  if (nees.empty()) {
    std::printf("no frame with a covariance\n");
    return 1;
  }
  const double inside = std::count_if(nees.begin(), nees.end(),
                                      [](double x) { return x < 7.81; }) /
                        static_cast<double>(nees.size());
  std::printf(
      "%zu frames (%d without covariance, %d not ok): NEES median %.3f "
      "(chi2_3: 2.366), %.1f%% inside 7.81 (chi2_3: 95%%), mean %.3f\n",
      nees.size(), unanswered, not_ok, nees[nees.size() / 2], 100.0 * inside,
      std::accumulate(nees.begin(), nees.end(), 0.0) / nees.size());
  return 0;
}
