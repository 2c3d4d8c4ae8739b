// rangepose example: embedding rangepose in your own SLAM backend.
//
// A multi-robot SLAM backend already owns a ceres::Problem with each robot's
// pose chain (one pose block per keyframe, odometry factors between
// consecutive ones). When the two robots meet and range to each other,
// rangepose
//   1. seeds the relative pose of robot 2's frame in robot 1's frame with its
//      globally optimal SD-WLS initializer (or the whole rangepose::Estimate
//      pipeline), because the joint cost has local minima, and
//   2. adds one range factor per measurement to *your* problem with
//      rangepose::AddRangeFactors,
// then Ceres solves everything together: the relative pose and both
// trajectories. Finally the 3 x 3 marginal covariance of the relative pose
// is computed with ceres::Covariance and printed with 3-sigma bounds next to
// the truth.
//
// The data come from the two-robot simulator (rangepose/testing): two
// differential-drive robots with 10 Hz wheel odometry and noisy ranges.
// The pose chains start from dead reckoning and everything is solved in one
// batch. That works for up to a few thousand measurements (N = 3000 is 2.5
// hours of driving); with many hours of odometry drift the batch problem has
// local minima, and a real backend adds the measurements incrementally.
//
//   build/bin/embed_in_slam_backend --seed=3 --num_measurements=40
//   build/bin/embed_in_slam_backend --help
//
// Exit status: 0 ok; 1 a step failed (or, with --check, the truth is outside
// the 3-sigma bounds); 2 bad command line.
#include <ceres/ceres.h>
#include <gflags/gflags.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "example_flags.h"
#include "rangepose/cost_functions/odometry_residual.h"
#include "rangepose/cost_functions/pose2_manifold.h"
#include "rangepose/globalinit/odometry.h"
#include "rangepose/globalinit/sdwls_solver.h"
#include "rangepose/solvers/estimator.h"
#include "rangepose/solvers/slam_factors.h"
#include "rangepose/testing/two_robot_simulation.h"

DEFINE_uint64(seed, 1, "Seed of the simulation's random number generator.");
DEFINE_int32(num_measurements, 20,
             "Number of range measurements N (>= 3), one pose block per "
             "robot per measurement.");
DEFINE_double(measurement_interval, 3.0,
              "Time between measurements, s (the robots drive at 0.3-0.6 "
              "m/s).");
DEFINE_double(range_sigma, 0.05, "Range noise standard deviation, m.");
DEFINE_double(wheel_velocity_sigma, 0.008,
              "Wheel-velocity noise standard deviation, m/s.");
DEFINE_string(init, "sdwls",
              "How rangepose seeds the relative pose: sdwls (SolveSdWls on "
              "the odometry positions) or estimate (the whole "
              "rangepose::Estimate pipeline with odometry; its dense "
              "odometry covariances make it slow for N in the thousands).");
DEFINE_int32(max_iterations, 500,
             "Maximum number of Ceres iterations (N = 3000 needs about 130).");
DEFINE_bool(check, false,
            "Also exit with status 1 when the truth is outside the 3-sigma "
            "bounds (used by the test).");

namespace {

constexpr const char* kUsage =
    R"(a user's own ceres::Problem with two robots' odometry pose chains, plus
rangepose's range factors and SD-WLS seed for their relative pose.

Usage: embed_in_slam_backend [--seed=S] [--num_measurements=N]
           [--measurement_interval=T] [--range_sigma=M]
           [--wheel_velocity_sigma=M] [--init=sdwls|estimate] [--check]

Prints the relative pose of robot 2's odometry frame in robot 1's (x, y,
theta) with 3-sigma bounds from its marginal covariance, next to the truth.
Exit status: 0 ok; 1 a step failed (or, with --check, the truth is outside
the 3-sigma bounds); 2 bad command line.)";

// The user's own pose block layout: [x, y, theta], a robot in its own
// odometry frame.
using PoseBlock = std::array<double, 3>;

PoseBlock ToBlock(const rangepose::Pose2& pose) {
  return PoseBlock{pose.x, pose.y, pose.theta};
}

rangepose::Pose2 ToPose(const double* block) {
  return rangepose::Pose2{block[0], block[1], block[2]};
}

// RMS position error of a pose chain against the truth.
double RmsPositionError(const std::vector<PoseBlock>& blocks,
                        const std::vector<rangepose::Pose2>& truth) {
  double sum = 0.0;
  for (size_t k = 0; k < blocks.size(); ++k) {
    sum += (ToPose(blocks[k].data()).translation() - truth[k].translation())
               .squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(blocks.size()));
}

// Seeds the relative pose with rangepose (pass 1 of the paper: the global
// minimum of the SD-WLS cost; or the whole pipeline).
bool SeedRelativePose(const rangepose::EstimationProblem& input,
                      rangepose::Pose2* seed) {
  if (FLAGS_init == "sdwls") {
    const rangepose::SdWlsResult r = rangepose::SolveSdWls(input.measurements);
    if (!r.status.ok()) {
      std::fprintf(stderr, "SolveSdWls failed: %s\n",
                   r.status.ToString().c_str());
      return false;
    }
    *seed = r.pose;
    std::printf(
        "rangepose seed (SD-WLS global minimum of %zu real stationary "
        "points): x %.4f  y %.4f  theta %.4f  cost %.4g\n",
        r.stationary_points.size(), seed->x, seed->y, seed->theta, r.cost);
    return true;
  }
  rangepose::EstimatorOptions options;
  options.compute_covariance = false;  // ceres::Covariance does it below
  const rangepose::EstimateResult r = rangepose::Estimate(input, options);
  if (!r.status.ok()) {
    std::fprintf(stderr, "Estimate failed: %s\n", r.status.ToString().c_str());
    return false;
  }
  *seed = r.pose;
  std::printf(
      "rangepose seed (Estimate, %zu stages): x %.4f  y %.4f  theta %.4f\n",
      r.stages.size(), seed->x, seed->y, seed->theta);
  return true;
}

int Run() {
  if (FLAGS_num_measurements < 3) {
    std::fprintf(stderr, "--num_measurements must be >= 3\n");
    return 2;
  }
  if (FLAGS_max_iterations < 1) {
    std::fprintf(stderr, "--max_iterations must be >= 1\n");
    return 2;
  }
  if (FLAGS_init != "sdwls" && FLAGS_init != "estimate") {
    std::fprintf(stderr, "--init must be sdwls or estimate\n");
    return 2;
  }

  // --- Simulated data: two robots' odometry and their ranges. ---
  rangepose::sim::TwoRobotSimulationOptions sim_options;
  sim_options.num_measurements = FLAGS_num_measurements;
  sim_options.measurement_interval = FLAGS_measurement_interval;
  sim_options.range_sigma = FLAGS_range_sigma;
  sim_options.wheel_velocity_sigma = FLAGS_wheel_velocity_sigma;
  sim_options.record_trajectories = false;
  std::mt19937_64 rng(FLAGS_seed);
  rangepose::sim::TwoRobotSimulation sim;
  const rangepose::Status sim_status =
      rangepose::sim::SimulateTwoRobots(sim_options, &rng, &sim);
  if (!sim_status.ok()) {
    std::fprintf(stderr, "simulation: %s\n", sim_status.ToString().c_str());
    return 2;
  }
  const rangepose::EstimationProblem& input = sim.problem;
  const rangepose::OdometryData& odometry = input.odometry;
  const size_t n = input.measurements.size();
  std::printf(
      "embed_in_slam_backend: seed %llu, N = %zu range measurements %.1f s "
      "apart, range sigma %.3f m, wheel-velocity sigma %.4f m/s\n",
      static_cast<unsigned long long>(FLAGS_seed), n,
      sim.measurement_times.size() > 1 ? sim.measurement_times[1] : 0.0,
      sim_options.range_sigma, sim_options.wheel_velocity_sigma);

  // --- The user's SLAM backend: two pose chains from odometry. ---
  // The parameter blocks are plain arrays owned by the user. Ceres only
  // keeps pointers to them, so they must outlive `problem` (they are
  // declared before it) and must not move: these vectors are sized once and
  // never resized afterwards.
  std::vector<PoseBlock> robot1(n), robot2(n);
  // The relative pose block, frame {2} in frame {1}: [x, y, phi], set from
  // rangepose's seed below.
  double relative_pose[3] = {0.0, 0.0, 0.0};
  for (size_t k = 0; k < n; ++k) {  // initial values: dead reckoning
    robot1[k] = ToBlock(odometry.chains[0].poses[k]);
    robot2[k] = ToBlock(odometry.chains[1].poses[k]);
  }
  const double rms_before[2] = {
      RmsPositionError(robot1, sim.robot1_true_poses),
      RmsPositionError(robot2, sim.robot2_true_poses)};

  // Problem::Options defaults to TAKE_OWNERSHIP of cost functions, loss
  // functions and manifolds: everything allocated with `new` below and
  // handed to `problem` is deleted by the problem's destructor, exactly
  // once even when shared (AddRangeFactors relies on this default too).
  // Parameter blocks are never owned by the problem.
  ceres::Problem problem;
  // One manifold instance, shared by every pose block of this problem.
  ceres::Manifold* pose_manifold = new rangepose::Pose2Manifold;
  std::vector<double*> robot1_blocks(n), robot2_blocks(n);
  for (size_t k = 0; k < n; ++k) {
    robot1_blocks[k] = robot1[k].data();
    robot2_blocks[k] = robot2[k].data();
    problem.AddParameterBlock(robot1_blocks[k], 3, pose_manifold);
    problem.AddParameterBlock(robot2_blocks[k], 3, pose_manifold);
  }
  // Odometry factors between consecutive poses, with rangepose's public
  // OdometryResidual: the measured increment a^-1 b and its covariance.
  int num_odometry_factors = 0;
  for (int r = 0; r < 2; ++r) {
    const std::vector<rangepose::Pose2>& poses = odometry.chains[r].poses;
    const std::vector<Eigen::Matrix3d>& covariances =
        odometry.chains[r].increment_covariances;
    const std::vector<double*>& blocks = r == 0 ? robot1_blocks : robot2_blocks;
    for (size_t k = 1; k < n; ++k) {
      // Create returns a new cost function that we own until
      // AddResidualBlock hands it to the problem.
      ceres::CostFunction* cost = nullptr;
      const rangepose::Status s = rangepose::OdometryResidual::Create(
          rangepose::Between(poses[k - 1], poses[k]), covariances[k - 1],
          &cost);
      if (!s.ok()) {
        std::fprintf(stderr, "robot %d odometry factor %zu: %s\n", r + 1, k,
                     s.ToString().c_str());
        return 1;  // nothing was created; the problem frees what it owns
      }
      problem.AddResidualBlock(cost, /*loss_function=*/nullptr, blocks[k - 1],
                               blocks[k]);
      ++num_odometry_factors;
    }
  }
  // Each robot's first pose defines its odometry frame: hold it constant.
  // Otherwise the relative pose would be unobservable (gauge freedom).
  problem.SetParameterBlockConstant(robot1_blocks[0]);
  problem.SetParameterBlockConstant(robot2_blocks[0]);

  // --- rangepose: seed the relative pose and add the range factors. ---
  rangepose::Pose2 seed;
  if (!SeedRelativePose(input, &seed)) return 1;
  relative_pose[0] = seed.x;
  relative_pose[1] = seed.y;
  relative_pose[2] = seed.theta;
  // AddRangeFactors adds the block with a Pose2Manifold (owned by the
  // problem), one RangeResidual per measurement (owned by the problem), and
  // uses measurements[i].range and .sigma; u, v come from the pose blocks.
  const rangepose::Status range_status =
      rangepose::AddRangeFactors(input.measurements, relative_pose,
                                 robot1_blocks, robot2_blocks, &problem);
  if (!range_status.ok()) {
    std::fprintf(stderr, "AddRangeFactors: %s\n",
                 range_status.ToString().c_str());
    return 1;
  }
  std::printf(
      "ceres::Problem: %d parameter blocks (2 constant), %d odometry "
      "factors, %zu range factors\n",
      problem.NumParameterBlocks(), num_odometry_factors, n);

  // --- Ceres solves it all. ---
  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type =
      solver_options.sparse_linear_algebra_library_type != ceres::NO_SPARSE
          ? ceres::SPARSE_NORMAL_CHOLESKY
          : ceres::DENSE_QR;
  solver_options.max_num_iterations = FLAGS_max_iterations;
  solver_options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  std::printf("ceres: %s\n", summary.BriefReport().c_str());
  if (summary.termination_type != ceres::CONVERGENCE) {
    std::fprintf(stderr, "ceres did not converge: %s\n",
                 summary.message.c_str());
    return 1;
  }

  // --- Marginal covariance of the relative pose. ---
  ceres::Covariance::Options covariance_options;
  ceres::Covariance covariance(covariance_options);
  const std::vector<std::pair<const double*, const double*>> blocks = {
      {relative_pose, relative_pose}};
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> sigma;
  if (!covariance.Compute(blocks, &problem) ||
      !covariance.GetCovarianceBlockInTangentSpace(relative_pose, relative_pose,
                                                   sigma.data())) {
    std::fprintf(stderr,
                 "ceres::Covariance failed: the relative pose is not "
                 "determined by these measurements\n");
    return 1;
  }

  // --- Report. ---
  const rangepose::Pose2 estimate = ToPose(relative_pose);
  const rangepose::Pose2& truth = sim.relative_pose;
  const Eigen::Vector3d error(
      estimate.x - truth.x, estimate.y - truth.y,
      rangepose::WrapAngle(estimate.theta - truth.theta));
  const char* names[3] = {"x", "y", "theta"};
  const char* units[3] = {"m", "m", "rad"};
  const double values[3] = {estimate.x, estimate.y, estimate.theta};
  const double truths[3] = {truth.x, truth.y, truth.theta};
  bool all_inside = true;
  std::printf(
      "\nrelative pose, frame {2} in frame {1} (estimate +- 3 sigma, "
      "truth):\n");
  for (int i = 0; i < 3; ++i) {
    const double bound = 3.0 * std::sqrt(sigma(i, i));
    const bool inside = std::abs(error(i)) <= bound;
    all_inside = all_inside && inside;
    std::printf("  %-5s %9.4f +- %.4f %-3s  truth %9.4f  %s\n", names[i],
                values[i], bound, units[i], truths[i],
                inside ? "inside" : "OUTSIDE");
  }
  const double nees = error.dot(sigma.ldlt().solve(error));
  std::printf(
      "  NEES (squared Mahalanobis error, chi-square with 3 dof, 95%% below "
      "7.81): %.2f\n",
      nees);
  std::printf(
      "  robot position RMS error vs truth, odometry -> joint solution: "
      "robot 1 %.4f -> %.4f m, robot 2 %.4f -> %.4f m\n",
      rms_before[0], RmsPositionError(robot1, sim.robot1_true_poses),
      rms_before[1], RmsPositionError(robot2, sim.robot2_true_poses));
  std::printf("truth inside all 3-sigma bounds: %s\n",
              all_inside ? "yes" : "no");
  if (FLAGS_check && !all_inside) {
    std::fprintf(stderr, "--check: the truth is outside the 3-sigma bounds\n");
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  gflags::SetUsageMessage(kUsage);
  bool help = false;
  if (!rangepose::examples::ParseFlags(argc, argv, __FILE__, &help)) return 2;
  if (help) {
    rangepose::examples::PrintHelp("embed_in_slam_backend", kUsage, __FILE__);
    return 0;
  }
  return Run();
}
