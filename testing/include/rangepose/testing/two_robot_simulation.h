// rangepose::sim: a simulated encounter of two differential-drive robots with
// wheel odometry and robot-to-robot ranges, the setting of Trawny &
// Roumeliotis (ICRA 2010, Sec. V-VI). Shared by the examples, the tests and
// the benchmarks (CMake target rangepose::testing).
//
// Two robots drive randomly in a rectangular area (default 4 m x 5 m) and
// steer back towards its centre when they stray from it. Each integrates its
// own 10 Hz wheel odometry from noisy wheel velocities, starting at the
// identity: robot r's odometry frame {r} is its true pose at the first
// measurement. Every `measurement_interval` seconds the robots measure their
// distance (true distance + Gaussian noise). The result is a ready-to-solve
// rangepose::EstimationProblem (u_i, v_i = dead-reckoned positions, odometry
// poses and the first-order covariance of each odometry increment between
// measurements), the true relative pose (frame {2} in frame {1}), and the
// true world trajectories for plotting or checking.
//
// Usage:
//   rangepose::sim::TwoRobotSimulationOptions options;
//   options.num_measurements = 50;
//   std::mt19937_64 rng(seed);
//   rangepose::sim::TwoRobotSimulation sim;
//   rangepose::Status s = rangepose::sim::SimulateTwoRobots(options, &rng,
//                                                            &sim);
//   if (s.ok()) r = rangepose::Estimate(sim.problem);  // compare with
//                                                      // sim.relative_pose
//
// Determinism: the result depends only on the options and the RNG's state.
// Every random draw is made in a fixed order whatever the noise settings
// (the noises are standard normal draws scaled by their sigmas), so with the
// same seed the true motion is the same whether or not noise is added and
// whatever its size; only the motion options change it.
#ifndef RANGEPOSE_TESTING_TWO_ROBOT_SIMULATION_H_
#define RANGEPOSE_TESTING_TWO_ROBOT_SIMULATION_H_

#include <Eigen/Core>
#include <random>
#include <string>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"
#include "rangepose/solvers/estimator.h"

namespace rangepose {
namespace sim {

struct TwoRobotSimulationOptions {
  // --- measurements ---
  // Number of range measurements N (>= 1). Default 10. Large N (10^4 and
  // more) is fine: time and memory are O(N * odometry steps per interval).
  int num_measurements = 10;
  // Time between consecutive measurements, s (> 0). Rounded to a whole
  // number (>= 1) of odometry periods; the times actually used are in
  // TwoRobotSimulation::measurement_times. Default 3.0 (30 odometry steps).
  double measurement_interval = 3.0;
  // Standard deviation of the range noise, m (>= 0). Also written into every
  // measurement's sigma (so 0 gives measurements the estimator rejects; use
  // add_range_noise = false for exact ranges with a valid sigma).
  // Default 0.05.
  double range_sigma = 0.05;
  // Add the range noise. When false the ranges are the true distances but
  // sigma is still range_sigma. Default true.
  bool add_range_noise = true;
  // A noisy range below this is replaced by it, so that every range is a
  // valid (> 0) input; it only matters when the robots come within a few
  // sigma of each other. m, > 0. Default 1e-3.
  double min_range = 1e-3;

  // --- wheel odometry ---
  // Odometry sampling period, s (> 0). Default 0.1 (10 Hz).
  double odometry_period = 0.1;
  // Distance between the two wheels, m (> 0). Default 0.35.
  double wheel_base = 0.35;
  // Standard deviation of each wheel's measured velocity in each odometry
  // sample (independent between wheels and samples), m/s (>= 0). Default
  // 0.008.
  double wheel_velocity_sigma = 0.008;
  // Add the wheel-velocity noise. When false the odometry is exact, but the
  // increment covariances still describe wheel_velocity_sigma. Default true.
  bool add_odometry_noise = true;
  // Sideways variance of one odometry step as a fraction of its forward
  // variance. A differential drive has none to first order; this only keeps
  // the increment covariances positive definite, as OdometryResidual needs.
  // >= 0. Default 1e-3.
  double lateral_variance_ratio = 1e-3;

  // --- motion ---
  // The area [0, area_width] x [0, area_height] in the world frame, m (> 0).
  // Defaults 4 x 5.
  double area_width = 4.0;
  double area_height = 5.0;
  // The robots start uniformly at random at least this far inside the
  // area's border, with uniform headings. m, >= 0 and less than half of
  // each side. Default 1.0.
  double start_margin = 1.0;
  // Between two measurements each robot drives with a commanded speed drawn
  // uniformly from [min_speed, max_speed] (m/s, 0 <= min <= max; defaults
  // 0.3, 0.6) and a turn rate drawn uniformly from
  // [-max_turn_rate, max_turn_rate] (rad/s, >= 0; default 0.8).
  double min_speed = 0.3;
  double max_speed = 0.6;
  double max_turn_rate = 0.8;
  // When a robot is farther than steer_radius (m, > 0; default 2.0) from the
  // area's centre, its turn rate becomes steer_gain (1/s, >= 0; default 0.8)
  // times the bearing of the centre, for the rest of that interval.
  double steer_radius = 2.0;
  double steer_gain = 0.8;

  // --- output ---
  // Record every odometry sample in TwoRobotSimulation::robot*_trajectory.
  // Default true (about 50 bytes per sample per robot).
  bool record_trajectories = true;

  // True when every field is in range; otherwise says which one is not.
  bool IsValid(std::string* error) const;
};

// One robot's motion at every odometry sample (sample 0 is the first
// measurement time).
struct RobotTrajectory {
  std::vector<double> times;          // s, from the first measurement
  std::vector<Pose2> world_poses;     // true pose in the world frame
  std::vector<Pose2> odometry_poses;  // dead-reckoned pose in its own frame
};

struct TwoRobotSimulation {
  // Truth: frame {2} in frame {1}, i.e. robot 1's first world pose inverted,
  // composed with robot 2's first world pose.
  Pose2 relative_pose;
  // The estimation input: measurements[i].u / .v are the robots'
  // dead-reckoned positions (in {1} / {2}), .range the noisy distance,
  // .sigma = range_sigma; odometry set, odometry->chains[robot].poses
  // (robot 0: robot 1, robot 1: robot 2) are the dead-reckoned poses at the
  // measurement times and odometry.chains[robot].increment_covariances the
  // first-order covariances of the N - 1 increments between them (see
  // IncrementCovariance).
  EstimationProblem problem;
  // Time of each measurement, s (N).
  std::vector<double> measurement_times;
  // True world poses at the measurement times (N each).
  std::vector<Pose2> robot1_world_poses;
  std::vector<Pose2> robot2_world_poses;
  // True poses in each robot's own odometry frame at the measurement times:
  // what exact odometry would report (N each).
  std::vector<Pose2> robot1_true_poses;
  std::vector<Pose2> robot2_true_poses;
  // Noise-free distances at the measurement times (N).
  std::vector<double> true_ranges;
  // Every odometry sample; empty unless options.record_trajectories.
  RobotTrajectory robot1_trajectory;
  RobotTrajectory robot2_trajectory;
};

// Runs the simulation. `rng` is the caller's (seed it for reproducible
// runs) and is advanced. Fails, leaving `simulation` untouched, when the
// options are invalid or a pointer is null.
Status SimulateTwoRobots(const TwoRobotSimulationOptions& options,
                         std::mt19937_64* rng, TwoRobotSimulation* simulation);

// The covariance of one odometry step (body frame, order x, y, theta) for
// the options' wheel noise: with forward speed (l + r) / 2 and turn rate
// (r - l) / wheel_base, each wheel velocity carrying noise of standard
// deviation s over a period dt:
//   diag(s^2 dt^2 / 2,  lateral_variance_ratio * s^2 dt^2 / 2,
//        2 s^2 dt^2 / wheel_base^2).
Eigen::Matrix3d WheelOdometryStepCovariance(
    const TwoRobotSimulationOptions& options);

// First-order covariance of an odometry increment made of many steps,
// composed one step at a time in O(1) per step: with e the increment's error
// (in the interval's start frame, order x, y, theta) and x_k the increment
// after k steps,
//   e_k = F_k e_{k-1} + G_k n_k,  F_k = [I, J (t_k - t_{k-1}); 0, 1],
//   G_k = diag(C(theta_{k-1}), 1),  n_k ~ N(0, Q_k),
// the model of PropagateOdometryCovariance (globalinit/odometry.h), whose
// last 3 x 3 block it equals, without that function's 3N x 3N matrix.
class IncrementCovariance {
 public:
  // Starts a new interval: identity increment, zero covariance.
  void Reset();
  // Appends one step: `step` is the step's motion in the previous pose's
  // frame, `step_covariance` its covariance (order x, y, theta).
  void AddStep(const Pose2& step, const Eigen::Matrix3d& step_covariance);
  // The increment since Reset (in the interval's start frame).
  const Pose2& increment() const { return increment_; }
  // Its covariance (3 x 3, order x, y, theta).
  const Eigen::Matrix3d& covariance() const { return covariance_; }

 private:
  Pose2 increment_;
  Eigen::Matrix3d covariance_ = Eigen::Matrix3d::Zero();
};

}  // namespace sim
}  // namespace rangepose

#endif  // RANGEPOSE_TESTING_TWO_ROBOT_SIMULATION_H_
