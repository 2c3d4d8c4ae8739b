// rangepose example: embedding rangepose in your own SLAM backend.
//
// A multi-robot SLAM backend already owns a ceres::Problem with each robot's
// pose chain (one pose block per keyframe, odometry factors between
// consecutive ones). When the two robots meet and range to each other,
// rangepose
//   1. seeds the relative pose of robot 2's frame in robot 1's frame with its
//      globally optimal SD-WLS initializer or the whole rangepose::Estimate
//      pipeline (the joint cost has local minima), and
//   2. adds one range factor per range to *your* problem with
//      rangepose::AddRangeFactors, with Estimate's outlier decision
//      (RangeFactorsFromEstimate),
// then Ceres solves everything together: the relative pose and both
// trajectories. Finally the 3 x 3 marginal covariance of the relative pose
// is computed with ceres::Covariance and printed with 3-sigma bounds next to
// the truth.
//
// Self-contained: it uses only the installed headers (tests/consumer builds
// it against an installed package) and simulates its own data: two robots on
// Lissajous paths, odometry increments with Gaussian noise of a known
// covariance, Gaussian ranges.
//
//   build/bin/embed_in_slam_backend --seed=3 --num_measurements=40
//   build/bin/embed_in_slam_backend --help
//
// Exit status: 0 ok; 1 a step failed (or, with --check, the truth is outside
// the 3-sigma bounds); 2 bad command line.
#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "rangepose/cost_functions/odometry_residual.h"
#include "rangepose/cost_functions/pose2_manifold.h"
#include "rangepose/globalinit/odometry.h"
#include "rangepose/globalinit/sdwls_solver.h"
#include "rangepose/solvers/estimator.h"
#include "rangepose/solvers/slam_factors.h"

namespace {

constexpr const char* kUsage =
    R"(embed_in_slam_backend: a user's own ceres::Problem with two robots'
odometry pose chains, plus rangepose's range factors and seed for their
relative pose.

Usage: embed_in_slam_backend [--seed=S] [--num_measurements=N]
           [--range_sigma=M] [--init=sdwls|estimate] [--max_iterations=K]
           [--check] [--help]

  --seed=S              random seed of the simulation (default 1)
  --num_measurements=N  ranges, one pose block per robot each (>= 3,
                        default 20)
  --range_sigma=M       range noise standard deviation, m (default 0.05)
  --init=sdwls|estimate seed: SolveSdWls on the dead-reckoned positions, or
                        Estimate with the odometry (default sdwls)
  --max_iterations=K    Ceres iterations (default 500)
  --check               exit 1 when the truth is outside the 3-sigma bounds

Prints the relative pose of robot 2's odometry frame in robot 1's (x, y,
theta) with 3-sigma bounds from its marginal covariance, next to the truth.
Exit status: 0 ok; 1 a step failed (or, with --check, the truth is outside
the 3-sigma bounds); 2 bad command line.
)";

struct Flags {
  unsigned long long seed = 1;
  int num_measurements = 20;
  double range_sigma = 0.05;
  std::string init = "sdwls";
  int max_iterations = 500;
  bool check = false;
  bool help = false;
};

// --name=value flags; false on anything else.
bool ParseFlags(int argc, char** argv, Flags* flags) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const size_t eq = arg.find('=');
    const std::string name = arg.substr(0, eq);
    const std::string value = eq == std::string::npos ? "" : arg.substr(eq + 1);
    char* end = nullptr;
    if (name == "--help" || name == "-h") {
      flags->help = true;
    } else if (name == "--check" && eq == std::string::npos) {
      flags->check = true;
    } else if (name == "--init" && !value.empty()) {
      flags->init = value;
    } else if (name == "--seed" && !value.empty()) {
      flags->seed = std::strtoull(value.c_str(), &end, 10);
    } else if (name == "--num_measurements" && !value.empty()) {
      flags->num_measurements =
          static_cast<int>(std::strtol(value.c_str(), &end, 10));
    } else if (name == "--max_iterations" && !value.empty()) {
      flags->max_iterations =
          static_cast<int>(std::strtol(value.c_str(), &end, 10));
    } else if (name == "--range_sigma" && !value.empty()) {
      flags->range_sigma = std::strtod(value.c_str(), &end);
    } else {
      std::fprintf(stderr, "embed_in_slam_backend: unknown flag '%s'\n",
                   arg.c_str());
      return false;
    }
    if (end != nullptr && *end != '\0') {
      std::fprintf(stderr, "embed_in_slam_backend: bad value in '%s'\n",
                   arg.c_str());
      return false;
    }
  }
  return true;
}

// The user's own pose block layout: [x, y, theta], a robot in its own
// odometry frame.
using PoseBlock = std::array<double, 3>;

PoseBlock ToBlock(const rangepose::Pose2& pose) {
  return PoseBlock{pose.x, pose.y, pose.theta};
}

rangepose::Pose2 ToPose(const double* block) {
  return rangepose::Pose2{block[0], block[1], block[2]};
}

// What a backend has: odometry (dead reckoning and increment covariances)
// and ranges; plus the truth, to check against.
struct Simulation {
  rangepose::Pose2 relative;  // truth: frame {2} in frame {1}
  std::array<std::vector<rangepose::Pose2>, 2> truth;     // each in its frame
  std::array<std::vector<rangepose::Pose2>, 2> odometry;  // dead reckoning
  std::array<std::vector<Eigen::Matrix3d>, 2> increment_covariances;
  std::vector<double> ranges;
};

// A Lissajous path in the robot's own frame, heading along the path, first
// pose at the origin.
std::vector<rangepose::Pose2> Path(int n, double a, double b, double phase) {
  std::vector<rangepose::Pose2> path;
  for (int k = 0; k < n; ++k) {
    const double t = 0.35 * k;
    const double x = 4.0 * std::sin(a * t + phase), y = 3.0 * std::sin(b * t);
    const double dx = 4.0 * a * std::cos(a * t + phase),
                 dy = 3.0 * b * std::cos(b * t);
    path.push_back(rangepose::Pose2{x, y, std::atan2(dy, dx)});
  }
  const rangepose::Pose2 first_inverse = path[0].Inverse();
  for (rangepose::Pose2& p : path) p = first_inverse.Compose(p);
  return path;
}

Simulation Simulate(int n, double range_sigma, unsigned long long seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Simulation sim;
  sim.relative = rangepose::Pose2{2.5, -1.5, 0.8};
  sim.truth[0] = Path(n, 0.9, 1.3, 0.3);
  sim.truth[1] = Path(n, 1.1, 0.7, 1.1);
  const Eigen::Vector3d sd(0.01, 0.01, 0.003);  // per increment
  const Eigen::Matrix3d covariance = sd.array().square().matrix().asDiagonal();
  for (int r = 0; r < 2; ++r) {
    sim.odometry[r].push_back(sim.truth[r][0]);
    for (int k = 1; k < n; ++k) {
      const rangepose::Pose2 d =
          rangepose::Between(sim.truth[r][k - 1], sim.truth[r][k]);
      const rangepose::Pose2 noisy{d.x + sd(0) * normal(rng),
                                   d.y + sd(1) * normal(rng),
                                   d.theta + sd(2) * normal(rng)};
      sim.odometry[r].push_back(sim.odometry[r].back().Compose(noisy));
      sim.increment_covariances[r].push_back(covariance);
    }
  }
  for (int k = 0; k < n; ++k) {
    const double distance =
        (sim.relative.Transform(sim.truth[1][k].translation()) -
         sim.truth[0][k].translation())
            .norm();
    sim.ranges.push_back(distance + range_sigma * normal(rng));
  }
  return sim;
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

int Run(const Flags& flags) {
  if (flags.num_measurements < 3 || flags.max_iterations < 1 ||
      !(flags.range_sigma > 0.0) ||
      (flags.init != "sdwls" && flags.init != "estimate")) {
    std::fprintf(stderr,
                 "need --num_measurements >= 3, --max_iterations >= 1, "
                 "--range_sigma > 0, --init=sdwls|estimate\n");
    return 2;
  }
  const Simulation sim =
      Simulate(flags.num_measurements, flags.range_sigma, flags.seed);
  const size_t n = sim.ranges.size();
  std::printf(
      "embed_in_slam_backend: seed %llu, N = %zu ranges, range sigma %.3f "
      "m\n",
      flags.seed, n, flags.range_sigma);

  // --- The user's SLAM backend: two pose chains from odometry. ---
  // The parameter blocks are plain arrays owned by the user. Ceres only
  // keeps pointers to them, so they must outlive `problem` (they are
  // declared before it) and must not move: sized once, never resized.
  std::vector<PoseBlock> robot1(n), robot2(n);
  double relative_pose[3] = {0.0, 0.0, 0.0};  // [x, y, phi], {2} in {1}
  for (size_t k = 0; k < n; ++k) {            // initial values: dead reckoning
    robot1[k] = ToBlock(sim.odometry[0][k]);
    robot2[k] = ToBlock(sim.odometry[1][k]);
  }
  const double rms_before[2] = {RmsPositionError(robot1, sim.truth[0]),
                                RmsPositionError(robot2, sim.truth[1])};

  // Problem::Options defaults to TAKE_OWNERSHIP of cost functions, loss
  // functions and manifolds (AddRangeFactors needs that default).
  ceres::Problem problem;
  ceres::Manifold* pose_manifold = new rangepose::Pose2Manifold;  // shared
  std::vector<double*> robot1_blocks(n), robot2_blocks(n);
  for (size_t k = 0; k < n; ++k) {
    robot1_blocks[k] = robot1[k].data();
    robot2_blocks[k] = robot2[k].data();
    problem.AddParameterBlock(robot1_blocks[k], 3, pose_manifold);
    problem.AddParameterBlock(robot2_blocks[k], 3, pose_manifold);
  }
  for (int r = 0; r < 2; ++r) {
    const std::vector<double*>& blocks = r == 0 ? robot1_blocks : robot2_blocks;
    for (size_t k = 1; k < n; ++k) {
      ceres::CostFunction* cost = nullptr;  // ours until AddResidualBlock
      const rangepose::Status s = rangepose::OdometryResidual::Create(
          rangepose::Between(sim.odometry[r][k - 1], sim.odometry[r][k]),
          sim.increment_covariances[r][k - 1], &cost);
      if (!s.ok()) {
        std::fprintf(stderr, "odometry factor: %s\n", s.ToString().c_str());
        return 1;
      }
      problem.AddResidualBlock(cost, nullptr, blocks[k - 1], blocks[k]);
    }
  }
  // Each robot's first pose defines its odometry frame (gauge).
  problem.SetParameterBlockConstant(robot1_blocks[0]);
  problem.SetParameterBlockConstant(robot2_blocks[0]);

  // --- rangepose: seed the relative pose, then the range factors. ---
  // Estimate takes what the backend has: ranges with sigmas, and the
  // odometry poses (u, v left zero: taken from the poses).
  rangepose::EstimationProblem input;
  input.measurements.resize(n);
  for (size_t k = 0; k < n; ++k) {
    input.measurements[k].range = sim.ranges[k];
    input.measurements[k].sigma = flags.range_sigma;
  }
  rangepose::OdometryData& odometry = input.odometry.emplace();
  for (int r = 0; r < 2; ++r) {
    odometry.chains[r].poses = sim.odometry[r];
    odometry.chains[r].increment_covariances = sim.increment_covariances[r];
  }
  std::vector<rangepose::RangeFactor> factors;
  if (flags.init == "sdwls") {
    std::vector<rangepose::RangeMeasurement> ms = input.measurements;
    for (size_t k = 0; k < n; ++k) {
      ms[k].u = sim.odometry[0][k].translation();
      ms[k].v = sim.odometry[1][k].translation();
    }
    const rangepose::SdWlsResult seed = rangepose::SolveSdWls(ms);
    if (!seed.status.ok()) {
      std::fprintf(stderr, "SolveSdWls: %s\n", seed.status.ToString().c_str());
      return 1;
    }
    relative_pose[0] = seed.pose.x;
    relative_pose[1] = seed.pose.y;
    relative_pose[2] = seed.pose.theta;
    for (size_t k = 0; k < n; ++k) {
      rangepose::RangeFactor f;
      f.range = sim.ranges[k];
      f.sigma = flags.range_sigma;
      f.robot1_pose = robot1_blocks[k];
      f.robot2_pose = robot2_blocks[k];
      factors.push_back(f);
    }
    std::printf("rangepose seed (SD-WLS): x %.4f  y %.4f  theta %.4f\n",
                seed.pose.x, seed.pose.y, seed.pose.theta);
  } else {
    rangepose::EstimatorOptions options;
    options.compute_covariance = false;  // ceres::Covariance does it below
    const rangepose::EstimateResult r = rangepose::Estimate(input, options);
    if (!r.status.ok()) {
      std::fprintf(stderr, "Estimate: %s\n", r.status.ToString().c_str());
      return 1;
    }
    relative_pose[0] = r.pose.x;
    relative_pose[1] = r.pose.y;
    relative_pose[2] = r.pose.theta;
    // Estimate's refined chains are a better start than dead reckoning.
    for (size_t k = 0; k < n && r.refined_chains; ++k) {
      robot1[k] = ToBlock((*r.refined_chains)[0][k]);
      robot2[k] = ToBlock((*r.refined_chains)[1][k]);
    }
    // The same ranges and loss as Estimate: its outliers get weight 0.
    const rangepose::Status s = rangepose::RangeFactorsFromEstimate(
        input, r, robot1_blocks, robot2_blocks, &factors);
    if (!s.ok()) {
      std::fprintf(stderr, "RangeFactorsFromEstimate: %s\n",
                   s.ToString().c_str());
      return 1;
    }
    std::printf(
        "rangepose seed (Estimate): x %.4f  y %.4f  theta %.4f, %zu "
        "outliers\n",
        r.pose.x, r.pose.y, r.pose.theta, r.outliers.size());
  }
  const rangepose::Status range_status =
      rangepose::AddRangeFactors(factors, relative_pose, &problem);
  if (!range_status.ok()) {
    std::fprintf(stderr, "AddRangeFactors: %s\n",
                 range_status.ToString().c_str());
    return 1;
  }
  std::printf("ceres::Problem: %d parameter blocks, %d residual blocks\n",
              problem.NumParameterBlocks(), problem.NumResidualBlocks());

  // --- Ceres solves it all. ---
  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type =
      solver_options.sparse_linear_algebra_library_type != ceres::NO_SPARSE
          ? ceres::SPARSE_NORMAL_CHOLESKY
          : ceres::DENSE_QR;
  solver_options.max_num_iterations = flags.max_iterations;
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
    std::fprintf(stderr, "ceres::Covariance failed\n");
    return 1;
  }

  // --- Report. ---
  const rangepose::Pose2 estimate = ToPose(relative_pose);
  const rangepose::Pose2& truth = sim.relative;
  const Eigen::Vector3d error(
      estimate.x - truth.x, estimate.y - truth.y,
      rangepose::WrapAngle(estimate.theta - truth.theta));
  const char* names[3] = {"x", "y", "theta"};
  const double values[3] = {estimate.x, estimate.y, estimate.theta};
  const double truths[3] = {truth.x, truth.y, truth.theta};
  bool all_inside = true;
  std::printf("\nrelative pose, frame {2} in frame {1} (+- 3 sigma, truth):\n");
  for (int i = 0; i < 3; ++i) {
    const double bound = 3.0 * std::sqrt(sigma(i, i));
    const bool inside = std::abs(error(i)) <= bound;
    all_inside = all_inside && inside;
    std::printf("  %-5s %9.4f +- %.4f  truth %9.4f  %s\n", names[i], values[i],
                bound, truths[i], inside ? "inside" : "OUTSIDE");
  }
  std::printf("  NEES (chi-square, 3 dof): %.2f\n",
              error.dot(sigma.ldlt().solve(error)));
  std::printf(
      "  position RMS error, odometry -> joint solution: robot 1 %.4f -> "
      "%.4f m, robot 2 %.4f -> %.4f m\n",
      rms_before[0], RmsPositionError(robot1, sim.truth[0]), rms_before[1],
      RmsPositionError(robot2, sim.truth[1]));
  std::printf("truth inside all 3-sigma bounds: %s\n",
              all_inside ? "yes" : "no");
  if (flags.check && !all_inside) {
    std::fprintf(stderr, "--check: the truth is outside the 3-sigma bounds\n");
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Flags flags;
  if (!ParseFlags(argc, argv, &flags)) {
    std::fputs(kUsage, stderr);
    return 2;
  }
  if (flags.help) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  return Run(flags);
}
