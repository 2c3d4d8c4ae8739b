// rangepose::sim: a simulated sensor log of M differential-drive robots, as
// robots record it (solvers/stream.h): each robot's odometry at its own
// sampling instants (default 50 Hz), and ranges between the robots'
// antennas at other instants (default 10 Hz, between odometry samples),
// with optional antenna lever arms and a constant range bias per pair.
//
// Motion: each robot drives in a rectangular area (the two-robot
// simulator's defaults, 4 m x 5 m) with a commanded speed and turn rate
// redrawn every `command_interval` seconds, steering back towards the
// centre when it strays; within one odometry period the motion is a
// constant-twist arc, so the true pose at any instant is known exactly.
// Odometry: every sample step's measured increment is the true one plus a
// Gaussian error of covariance IncrementCovariance(true step, noise), the
// model the stream estimator assumes; the samples are the composition of
// the measured steps, starting at the identity at the robot's first sample.
// Ranges: at every range instant every pair (a < b) measures, with
// probability range_probability, |antenna of a - antenna of b| + the pair's
// bias + Gaussian noise of range_sigma; the antennas are used in turn.
//
// Usage:
//   rangepose::sim::StreamSimulationOptions options;
//   options.num_robots = 3;
//   std::mt19937_64 rng(seed);
//   rangepose::sim::StreamSimulation sim;
//   if (rangepose::sim::SimulateStream(options, &rng, &sim).ok())
//     r = rangepose::EstimateStream(sim.problem);  // vs sim.TrueFrame(0, k)
//
// Determinism: the result depends only on the options and the RNG's state;
// every noise is a standard normal draw scaled afterwards, drawn whatever
// the noise settings, so the motion does not depend on them.
#ifndef RANGEPOSE_TESTING_STREAM_SIMULATION_H_
#define RANGEPOSE_TESTING_STREAM_SIMULATION_H_

#include <Eigen/Core>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"
#include "rangepose/solvers/stream.h"

namespace rangepose {
namespace sim {

// See StreamSimulationOptions::odometry_noise.
OdometryNoiseModel DefaultSimulatedOdometryNoise();

struct StreamSimulationOptions {
  int num_robots = 2;      // M in 2..26; ids "A", "B", ...
  double duration = 20.0;  // s of odometry per robot, > 0
  // Odometry rate, Hz (> 0). Robot r's samples are at
  // r * odometry_clock_offset + k / odometry_rate, k = 0, 1, ...
  // Defaults 50 Hz and 0.0031 s (the robots' clocks are not aligned).
  double odometry_rate = 50.0;
  double odometry_clock_offset = 0.0031;
  // Range instants: first_range_time + k / range_rate (s) while before
  // duration - first_range_time. Defaults 10 Hz, 0.5107 s (instants that
  // fall between odometry samples). > 0 each.
  double range_rate = 10.0;
  double first_range_time = 0.5107;
  // Probability that a pair measures at a range instant, (0, 1]. Default 1.
  double range_probability = 1.0;
  // Range noise standard deviation, m (> 0, also written as each range's
  // sigma). Default 0.05. add_range_noise = false: exact ranges, same sigma.
  double range_sigma = 0.05;
  bool add_range_noise = true;
  // Every robot's odometry noise model, also written into each
  // StreamRobot::noise. Default: a tenth of every variance of the library's
  // default OdometryNoiseModel (along 1e-3 m^2/m, cross 2.5e-4 m^2/m,
  // heading 2.5e-3 rad^2/rad + 1e-3 rad^2/m: about 3% of the distance
  // along-track and 2 degrees of heading per metre, one sigma, after 1 m),
  // decent wheel odometry. add_odometry_noise = false: exact odometry, same
  // model.
  OdometryNoiseModel odometry_noise = DefaultSimulatedOdometryNoise();
  bool add_odometry_noise = true;
  // Per robot, named antennas in its body frame (m); empty or shorter than
  // num_robots: the missing robots have none (ranges between origins).
  std::vector<std::map<std::string, Eigen::Vector2d>> antennas;
  // Each pair's constant bias: range_bias + range_bias_sigma * N(0, 1), m.
  // Defaults 0 and 0 (no bias).
  double range_bias = 0.0;
  double range_bias_sigma = 0.0;
  bool estimate_range_bias = false;  // copied into the problem
  // Motion (as TwoRobotSimulationOptions): area, start margin, speeds
  // (m/s), turn rate (rad/s), steering; commands redrawn every
  // command_interval s (default 3).
  double area_width = 4.0;
  double area_height = 5.0;
  double start_margin = 1.0;
  double min_speed = 0.3;
  double max_speed = 0.6;
  double max_turn_rate = 0.8;
  double steer_radius = 2.0;
  double steer_gain = 0.8;
  double command_interval = 3.0;
  // Ranges below this are clamped to it (valid input). Default 1e-3 m.
  double min_range = 1e-3;

  bool IsValid(std::string* error) const;
};

// The true constant bias of one pair (robot_a < robot_b).
struct TruePairBias {
  int robot_a = 0;
  int robot_b = 1;
  double value = 0.0;  // m
};

struct StreamSimulation {
  StreamProblem problem;
  // Per robot: its true world pose at every odometry sample, and at its
  // first range (which defines its frame in the answer, stream.h).
  std::vector<std::vector<Pose2>> world_poses;
  std::vector<Pose2> world_frames;
  std::vector<TruePairBias> biases;  // one per pair a < b
  // Frame of robot r in robot `reference`'s frame (the answer's truth).
  Pose2 TrueFrame(int reference, int r) const;
  // The bias of the pair {a, b} (either order).
  double TrueBias(int a, int b) const;
};

// Fails, leaving `simulation` untouched, on invalid options or null
// pointers.
Status SimulateStream(const StreamSimulationOptions& options,
                      std::mt19937_64* rng, StreamSimulation* simulation);

}  // namespace sim
}  // namespace rangepose

#endif  // RANGEPOSE_TESTING_STREAM_SIMULATION_H_
