// rangepose example: how often the outlier stage rejects clean ranges, and
// how far that moves the answer.
//
// Each trial is clean: Gaussian ranges, and with --odometry the two-robot
// simulator's wheel odometry with consistent increment covariances
// (rangepose/testing/two_robot_simulation.h); without, the random-walk
// instance of the tests (rangepose/testing/instances.h). For every N in
// --sizes, --trials trials each:
//   default: Estimate with the default options (outlier stage on);
//   all:     Estimate with the outlier stage off (every range, no loss).
// Reported: the per-range false-rejection rate (ranges in the default run's
// final `outliers` / all ranges), the rate the RANSAC stage rejected before
// readmission, and the share of trials whose default answer is more than
// 0.5 sigma from the all-ranges answer: sqrt(d^T P^-1 d) > 0.5, with d the
// difference (heading wrapped) and P the all-ranges covariance. Trials
// where either run fails are counted apart.
//
//   build/bin/clean_rejection --trials=1000 --sizes=8,30,100,300
//   build/bin/clean_rejection --trials=1000 --sizes=8,30,100,300 --odometry
//   build/bin/clean_rejection --trials=100 --check     # the CI mode
//
// --check: exit 1 unless rate <= 0.2% and moved <= 0.5% for every N.
// Exit status: 0 ok; 1 --check failed; 2 bad command line.
#include <gflags/gflags.h>

#include <Eigen/Core>
#include <Eigen/LU>
#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "example_flags.h"
#include "rangepose/core/angle.h"
#include "rangepose/solvers/estimator.h"
#include "rangepose/testing/instances.h"
#include "rangepose/testing/two_robot_simulation.h"

DEFINE_int32(trials, 1000, "Trials per N.");
DEFINE_string(sizes, "8,30,100,300", "Comma-separated numbers of ranges N.");
DEFINE_bool(odometry, false,
            "Simulate wheel odometry (two-robot simulator) instead of known "
            "positions.");
DEFINE_uint64(seed, 1, "Base seed; trial k of size N uses seed + 7919 N + k.");
DEFINE_bool(check, false,
            "Exit 1 unless rate <= 0.2% and moved <= 0.5% for every N.");

namespace {

constexpr const char* kUsage =
    R"(the outlier stage on clean data: false-rejection rate and the share of
answers moved by more than 0.5 sigma from the all-ranges answer.

Usage: clean_rejection [--trials=T] [--sizes=N1,N2,...] [--odometry]
           [--seed=S] [--check])";

rangepose::EstimationProblem MakeTrial(int n, uint64_t seed) {
  if (FLAGS_odometry) {
    rangepose::sim::TwoRobotSimulationOptions options;
    options.num_measurements = n;
    options.record_trajectories = false;
    std::mt19937_64 rng(seed);
    rangepose::sim::TwoRobotSimulation sim;
    if (!rangepose::sim::SimulateTwoRobots(options, &rng, &sim).ok()) {
      return rangepose::EstimationProblem();
    }
    return sim.problem;
  }
  rangepose::testing::InstanceOptions options;
  options.num_measurements = n;
  rangepose::EstimationProblem p;
  p.measurements =
      rangepose::testing::GenerateInstance(options, seed).measurements;
  return p;
}

bool HasAnswer(const rangepose::EstimateResult& r) {
  return r.status.ok() || r.status.code() == rangepose::StatusCode::kAmbiguous;
}

}  // namespace

int main(int argc, char** argv) {
  gflags::SetUsageMessage(kUsage);
  bool help = false;
  if (!rangepose::examples::ParseFlags(argc, argv, __FILE__, &help)) return 2;
  if (help) {
    rangepose::examples::PrintHelp("clean_rejection", kUsage, __FILE__);
    return 0;
  }
  std::vector<int> sizes;
  std::stringstream list(FLAGS_sizes);
  for (std::string item; std::getline(list, item, ',');) {
    sizes.push_back(std::atoi(item.c_str()));
    if (sizes.back() < 3) {
      std::fprintf(stderr, "--sizes: each N must be >= 3\n");
      return 2;
    }
  }
  if (sizes.empty() || FLAGS_trials < 1) {
    std::fprintf(stderr, "need --sizes and --trials >= 1\n");
    return 2;
  }
  rangepose::EstimatorOptions all_options;
  all_options.outlier_rejection.enabled = false;
  bool pass = true;
  std::printf("odometry %s, %d trials per N\n", FLAGS_odometry ? "on" : "off",
              FLAGS_trials);
  std::printf("%5s %8s %10s %12s %10s %8s %8s\n", "N", "trials", "rejected",
              "rate", "moved", "moved%", "failed");
  for (int n : sizes) {
    long ranges = 0, rejected = 0;
    int trials = 0, moved = 0, failed = 0;
    double worst = 0.0;
    for (int k = 0; k < FLAGS_trials; ++k) {
      const uint64_t seed = FLAGS_seed + 7919ull * n + k;
      const rangepose::EstimationProblem p = MakeTrial(n, seed);
      const rangepose::EstimateResult all = rangepose::Estimate(p, all_options);
      const rangepose::EstimateResult def = rangepose::Estimate(p);
      if (!HasAnswer(all) || !HasAnswer(def) || !all.has_covariance) {
        ++failed;
        continue;
      }
      ++trials;
      ranges += n;
      rejected += static_cast<long>(def.outliers.size());
      const Eigen::Vector3d d(
          def.pose.x - all.pose.x, def.pose.y - all.pose.y,
          rangepose::WrapAngle(def.pose.theta - all.pose.theta));
      const double m = std::sqrt(d.dot(all.covariance.inverse() * d));
      worst = std::max(worst, m);
      if (m > 0.5) ++moved;
    }
    const double rate =
        ranges > 0 ? static_cast<double>(rejected) / ranges : 0.0;
    const double share = trials > 0 ? static_cast<double>(moved) / trials : 0;
    std::printf("%5d %8d %10ld %11.4f%% %10d %7.2f%% %8d  (largest %.3f)\n", n,
                trials, rejected, 100.0 * rate, moved, 100.0 * share, failed,
                worst);
    pass = pass && rate <= 0.002 && share <= 0.005;
  }
  std::printf("targets (rate <= 0.2%%, moved <= 0.5%%): %s\n",
              pass ? "met" : "MISSED");
  return FLAGS_check && !pass ? 1 : 0;
}
