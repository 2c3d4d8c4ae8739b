// rangepose example: the two-robot experiment of the seed paper (Trawny &
// Roumeliotis, ICRA 2010, Sec. VI, Fig. 5), reproduced in simulation.
//
// Setting (Sec. VI): two differential-drive robots drive randomly in a
// 4 m x 5 m area; each dead-reckons from 10 Hz wheel odometry with 8 mm/s
// wheel-velocity noise; every 3 s they measure their distance with
// sigma_d = 0.05 m. Both odometry frames are the robots' poses at the first
// measurement. The runs come from the two-robot simulator
// (rangepose/testing/two_robot_simulation.h, rangepose::sim).
//
// Fig. 5b: each trial simulates one run of `--max_measurements` (7)
// measurements and estimates the relative pose from its first N of them,
// N = `--min_measurements` (4) .. 7, as the paper processes one run with more
// and more measurements. Errors against the truth of
//   - the linear 5-distance method (rangepose::SolveLinearFiveDistance,
//     N >= 5 only),
//   - SD-WLS pass 1, range noise only (Estimate's "sdwls" stage),
//   - two-pass SD-WLS, relinearised at pass 1 with the odometry uncertainty
//     folded in (Estimate's "sdwls_relinearized" stage, i.e.
//     SolveSdWlsSecondPass with the odometry chains),
//   - the Ceres refinement of the maximum-likelihood cost with odometry
//     residuals (rangepose::Estimate), with its 3-sigma bounds from the
//     marginal covariance and the fraction of trials whose truth is inside.
// Median and 25 / 75 % quantiles over `--trials` trials.
//
// Fig. 5a: trial 0 of the same run (its seed is derived from `--seed`)
// drawn in robot 1's odometry frame {1}: both true trajectories, the range
// measurements as segments between the robots' true positions, the true and
// estimated frame {2} and the 3-sigma ellipse of the estimated position.
//
// Trials run on `--threads` threads; trial k has its own seed derived from
// `--seed` and k, so the results do not depend on the number of threads.
// The CSV files (and PNG plots drawn by gnuplot with
// examples/plot_two_robot_experiment.gp) go to `--output_dir`.
//
//   build/bin/two_robot_experiment                 # the paper's setting
//   build/bin/two_robot_experiment --trials=60 --check
//   build/bin/two_robot_experiment --help
//
// Exit status: 0 ok; 1 a step failed (or, with --check, an output check
// failed); 2 bad command line.
#include <gflags/gflags.h>
#include <sys/stat.h>
#include <unistd.h>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "example_flags.h"
#include "example_output.h"
#include "rangepose/core/types.h"
#include "rangepose/globalinit/linear_five_distance.h"
#include "rangepose/solvers/estimator.h"
#include "rangepose/testing/two_robot_simulation.h"

#ifndef RANGEPOSE_TWO_ROBOT_EXPERIMENT_PLOT_SCRIPT
#define RANGEPOSE_TWO_ROBOT_EXPERIMENT_PLOT_SCRIPT \
  "plot_two_robot_experiment.gp"
#endif

DEFINE_int32(trials, 2000,
             "Number of simulated runs; each is solved with its first N "
             "measurements for every N.");
DEFINE_int32(min_measurements, 4, "Smallest number of measurements N (>= 3).");
DEFINE_int32(max_measurements, 7,
             "Largest number of measurements N (>= --min_measurements, "
             "<= 100).");
DEFINE_uint64(seed, 1,
              "Base seed. Run k uses the seed SplitMix64(seed, k), whatever "
              "the number of threads; Fig. 5a draws run 0.");
DEFINE_int32(threads, 2, "Number of worker threads (1-256).");
DEFINE_double(range_sigma, 0.05,
              "Standard deviation sigma_d of the range noise, m (> 0).");
DEFINE_double(wheel_velocity_sigma, 0.008,
              "Standard deviation of each wheel's measured velocity, m/s "
              "(>= 0).");
DEFINE_double(measurement_interval, 3.0,
              "Time between two range measurements, s (> 0).");
DEFINE_string(output_dir, "two_robot_experiment_out",
              "Directory for the CSV files and the PNG plots (created if "
              "missing).");
DEFINE_bool(no_plots, false, "Write the CSV files only, no PNG plots.");
DEFINE_string(gnuplot, "gnuplot", "The gnuplot program (gnuplot-nox).");
DEFINE_string(plot_script, RANGEPOSE_TWO_ROBOT_EXPERIMENT_PLOT_SCRIPT,
              "The gnuplot script that draws the PNGs from the CSV files.");
DEFINE_bool(progress, true,
            "Show a progress bar on stderr (only when stderr is a terminal).");
DEFINE_bool(check, false,
            "Check the outputs (used by the test): every CSV file exists and "
            "holds only finite numbers (the linear method's columns excepted "
            "for N < 5), the PNGs exist when plots were drawn, every method "
            "succeeded in at least 90 % of the runs, the refined median "
            "position and heading errors are at most 1.15 times SD-WLS pass "
            "1's at the largest N (the refinement gains only ~5 % here, "
            "less than a short run's spread), the linear method's are more "
            "than 1.3 times SD-WLS pass 1's at every N >= 5, and the truth "
            "is inside the refined 3-sigma heading bound and position "
            "ellipse in at least 85 % of the runs at every N >= 5; exit "
            "with status 1 otherwise.");

namespace {

using rangepose::examples::ComputeQuartiles;
using rangepose::examples::GnuplotAvailable;
using rangepose::examples::HasQuote;
using rangepose::examples::IsNonEmptyFile;
using rangepose::examples::MakeDirectories;
using rangepose::examples::Percent;
using rangepose::examples::Quantile;
using rangepose::examples::Quartiles;
using rangepose::examples::TrialSeed;

constexpr const char* kUsage =
    R"(the two-robot experiment of Trawny & Roumeliotis (ICRA 2010), Sec. VI,
Fig. 5, in simulation: relative pose from 4 to 7 ranges and wheel odometry.

Usage: two_robot_experiment [--trials=T] [--seed=S] [--threads=K]
           [--min_measurements=4] [--max_measurements=7]
           [--output_dir=DIR] [--no_plots] [--check]

Setting: two differential-drive robots drive randomly in a 4 m x 5 m area,
10 Hz wheel odometry with --wheel_velocity_sigma (8 mm/s) per wheel, a range
every --measurement_interval (3 s) with --range_sigma (0.05 m). Frames {1},
{2}: the robots' poses at the first measurement.

Fig. 5b (two_robot_fig5b.csv, two_robot_fig5b.png): each run is solved with
its first N measurements, N = 4..7. Median and 25/75 % quantiles of the
position error |p - p_true| (m) and heading error |wrap(theta - theta_true)|
(rad) of
  linear:   the linear 5-distance method (N >= 5 only),
  sdwls:    SD-WLS pass 1, range noise only,
  sdwls2:   two-pass SD-WLS, relinearised with the odometry uncertainty,
  refined:  the Ceres refinement with odometry (rangepose::Estimate),
and of the refined estimate's 3-sigma bounds (position: 3 sqrt of the largest
eigenvalue of its 2 x 2 covariance, the 3-sigma ellipse's semi-major axis;
heading: 3 sigma_theta) with the percentage of runs whose truth is inside
(position: inside the 3-sigma ellipse; heading: within 3 sigma; all: x, y
and theta each within 3 sigma).

Fig. 5a (two_robot_fig5a_*.csv, two_robot_fig5a.png): run 0 with 7
measurements, drawn in robot 1's odometry frame {1}.

Exit status: 0 ok; 1 a step failed (or, with --check, an output check
failed); 2 bad command line.)";

// ---------------------------------------------------------------------------
// One trial.

enum Method {
  kLinear = 0,
  kSdWls = 1,
  kSdWls2 = 2,
  kRefined = 3,
  kNumMethods = 4
};
const char* const kMethodNames[kNumMethods] = {"linear", "sdwls", "sdwls2",
                                               "refined"};

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The estimates of one run with its first N measurements.
struct NResult {
  bool attempted[kNumMethods] = {false, false, false, false};
  bool ok[kNumMethods] = {false, false, false, false};
  rangepose::Pose2 pose[kNumMethods];
  double position_error[kNumMethods] = {0.0, 0.0, 0.0, 0.0};
  double heading_error[kNumMethods] = {0.0, 0.0, 0.0, 0.0};
  // The refined estimate's covariance (has_covariance) and its truth checks.
  bool has_covariance = false;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double bound_position = kNaN;  // 3 sqrt(lambda_max(P_xy))
  double bound_heading = kNaN;   // 3 sigma_theta
  bool inside_position = false;  // e_xy^T P_xy^-1 e_xy <= 9
  bool inside_heading = false;   // |e_theta| <= 3 sigma_theta
  bool inside_all = false;       // x, y, theta each within 3 sigma
};

rangepose::sim::TwoRobotSimulationOptions SimulationOptions(
    bool record_trajectories) {
  rangepose::sim::TwoRobotSimulationOptions options;
  options.num_measurements = FLAGS_max_measurements;
  options.measurement_interval = FLAGS_measurement_interval;
  options.range_sigma = FLAGS_range_sigma;
  options.odometry_period = 0.1;  // 10 Hz
  options.wheel_velocity_sigma = FLAGS_wheel_velocity_sigma;
  options.area_width = 4.0;
  options.area_height = 5.0;
  options.record_trajectories = record_trajectories;
  return options;
}

// The first n measurements of `full` with their odometry.
rangepose::EstimationProblem FirstMeasurements(
    const rangepose::EstimationProblem& full, int n) {
  rangepose::EstimationProblem p;
  p.measurements.assign(full.measurements.begin(),
                        full.measurements.begin() + n);
  if (full.odometry) {
    const rangepose::OdometryData& o = *full.odometry;
    p.odometry.emplace();
    p.odometry->chains[0].poses.assign(o.chains[0].poses.begin(),
                                       o.chains[0].poses.begin() + n);
    p.odometry->chains[1].poses.assign(o.chains[1].poses.begin(),
                                       o.chains[1].poses.begin() + n);
    p.odometry->chains[0].increment_covariances.assign(
        o.chains[0].increment_covariances.begin(),
        o.chains[0].increment_covariances.begin() + (n - 1));
    p.odometry->chains[1].increment_covariances.assign(
        o.chains[1].increment_covariances.begin(),
        o.chains[1].increment_covariances.begin() + (n - 1));
  }
  return p;
}

double PositionError(const rangepose::Pose2& a, const rangepose::Pose2& b) {
  return (a.translation() - b.translation()).norm();
}

double HeadingError(const rangepose::Pose2& a, const rangepose::Pose2& b) {
  return std::abs(rangepose::WrapAngle(a.theta - b.theta));
}

// The estimates from the first n measurements; `estimate` (may be null)
// receives the full Estimate result.
NResult SolveFirst(const rangepose::sim::TwoRobotSimulation& sim, int n,
                   rangepose::EstimateResult* estimate) {
  const rangepose::EstimationProblem problem =
      FirstMeasurements(sim.problem, n);
  const rangepose::Pose2& truth = sim.relative_pose;
  NResult r;
  if (n >= 5) {
    r.attempted[kLinear] = true;
    const rangepose::LinearFiveDistanceResult lin =
        rangepose::SolveLinearFiveDistance(problem.measurements);
    r.ok[kLinear] = lin.status.ok();
    r.pose[kLinear] = lin.pose;
  }
  r.attempted[kSdWls] = r.attempted[kSdWls2] = r.attempted[kRefined] = true;
  const rangepose::EstimateResult est = rangepose::Estimate(problem);
  for (const rangepose::EstimateStage& stage : est.stages) {
    if (stage.name == "sdwls") {
      r.ok[kSdWls] = true;
      r.pose[kSdWls] = stage.pose;
    } else if (stage.name == "sdwls_relinearized") {
      r.ok[kSdWls2] = true;
      r.pose[kSdWls2] = stage.pose;
    }
  }
  // Ambiguous results count with their best minimum (the paper reports one
  // answer per run).
  r.ok[kRefined] =
      est.status.ok() || est.status.code() == rangepose::StatusCode::kAmbiguous;
  r.pose[kRefined] = est.pose;
  for (int m = 0; m < kNumMethods; ++m) {
    if (!r.ok[m]) continue;
    r.position_error[m] = PositionError(r.pose[m], truth);
    r.heading_error[m] = HeadingError(r.pose[m], truth);
    if (!std::isfinite(r.position_error[m]) ||
        !std::isfinite(r.heading_error[m])) {
      r.ok[m] = false;
    }
  }
  if (r.ok[kRefined] && est.has_covariance && est.covariance.allFinite()) {
    const Eigen::Matrix3d& P = est.covariance;
    const Eigen::Matrix2d Pxy = P.topLeftCorner<2, 2>();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(Pxy);
    const Eigen::Vector3d e(
        r.pose[kRefined].x - truth.x, r.pose[kRefined].y - truth.y,
        rangepose::WrapAngle(r.pose[kRefined].theta - truth.theta));
    if (eig.info() == Eigen::Success && eig.eigenvalues()(0) > 0.0 &&
        P(2, 2) > 0.0) {
      r.has_covariance = true;
      r.covariance = P;
      r.bound_position = 3.0 * std::sqrt(eig.eigenvalues()(1));
      r.bound_heading = 3.0 * std::sqrt(P(2, 2));
      const Eigen::Vector2d exy = e.head<2>();
      r.inside_position = exy.dot(Pxy.ldlt().solve(exy)) <= 9.0;
      r.inside_heading = std::abs(e(2)) <= r.bound_heading;
      r.inside_all = r.inside_heading &&
                     std::abs(e(0)) <= 3.0 * std::sqrt(P(0, 0)) &&
                     std::abs(e(1)) <= 3.0 * std::sqrt(P(1, 1));
    }
  }
  if (estimate != nullptr) *estimate = est;
  return r;
}

// Run `trial` solved for every N (index N - min_measurements); false when
// the simulation failed.
bool RunTrial(int trial, std::vector<NResult>* results) {
  std::mt19937_64 rng(TrialSeed(FLAGS_seed, trial));
  rangepose::sim::TwoRobotSimulation sim;
  if (!rangepose::sim::SimulateTwoRobots(SimulationOptions(false), &rng, &sim)
           .ok()) {
    return false;
  }
  results->clear();
  for (int n = FLAGS_min_measurements; n <= FLAGS_max_measurements; ++n) {
    results->push_back(SolveFirst(sim, n, nullptr));
  }
  return true;
}

// ---------------------------------------------------------------------------
// Statistics.

// The Fig. 5b row of one N.
struct NSummary {
  int n = 0;
  int trials = 0;
  int failures[kNumMethods] = {0, 0, 0, 0};  // attempted, status not ok
  Quartiles position[kNumMethods];
  Quartiles heading[kNumMethods];
  int with_covariance = 0;
  Quartiles bound_position, bound_heading;
  double pct_inside_position = kNaN, pct_inside_heading = kNaN,
         pct_inside_all = kNaN;
};

NSummary Summarize(int n, int index, const std::vector<std::vector<NResult>>& t,
                   const std::vector<char>& simulated) {
  NSummary s;
  s.n = n;
  std::vector<double> pos[kNumMethods], ori[kNumMethods], bp, bh;
  int inside_p = 0, inside_h = 0, inside_a = 0;
  for (size_t k = 0; k < t.size(); ++k) {
    if (!simulated[k]) continue;
    ++s.trials;
    const NResult& r = t[k][index];
    for (int m = 0; m < kNumMethods; ++m) {
      if (!r.attempted[m]) continue;
      if (!r.ok[m]) {
        ++s.failures[m];
        continue;
      }
      pos[m].push_back(r.position_error[m]);
      ori[m].push_back(r.heading_error[m]);
    }
    if (r.has_covariance) {
      ++s.with_covariance;
      bp.push_back(r.bound_position);
      bh.push_back(r.bound_heading);
      inside_p += r.inside_position;
      inside_h += r.inside_heading;
      inside_a += r.inside_all;
    }
  }
  for (int m = 0; m < kNumMethods; ++m) {
    s.position[m] = ComputeQuartiles(pos[m]);
    s.heading[m] = ComputeQuartiles(ori[m]);
  }
  s.bound_position = ComputeQuartiles(bp);
  s.bound_heading = ComputeQuartiles(bh);
  s.pct_inside_position = Percent(inside_p, s.with_covariance);
  s.pct_inside_heading = Percent(inside_h, s.with_covariance);
  s.pct_inside_all = Percent(inside_a, s.with_covariance);
  return s;
}

// ---------------------------------------------------------------------------
// Output.

std::string Fmt(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.9g", value);
  return buffer;
}

std::string SettingComment() {
  std::ostringstream out;
  out << "# setting: 4 m x 5 m area, 10 Hz wheel odometry, wheel velocity "
         "sigma "
      << Fmt(FLAGS_wheel_velocity_sigma) << " m/s, range sigma "
      << Fmt(FLAGS_range_sigma) << " m, a range every "
      << Fmt(FLAGS_measurement_interval) << " s; seed " << FLAGS_seed << "\n";
  return out.str();
}

const char kFig5bHeader[] =
    R"(# rangepose two_robot_experiment: Fig. 5b of Trawny & Roumeliotis (ICRA
# 2010), in simulation. Each run is solved with its first N measurements.
# Per N: runs, failures of each method (status not ok; linear only N >= 5),
# then q25, median, q75 over the runs where the method succeeded of
#   pos_*: position error |p - p_true| (m), ori_*: heading error
#   |wrap(theta - theta_true)| (rad), of linear (SolveLinearFiveDistance; nan
#   for N < 5), sdwls (SD-WLS pass 1, range noise only), sdwls2 (two-pass
#   SD-WLS with the odometry uncertainty), refined (rangepose::Estimate:
#   Ceres with odometry residuals);
#   bound_pos: 3 sqrt(largest eigenvalue of the refined position
#   covariance), bound_ori: 3 sigma_theta of the refined estimate;
# and the percentage of runs (with a covariance) whose truth is inside the
# refined 3-sigma position ellipse (pct_inside_pos), within 3 sigma_theta
# (pct_inside_ori), and within 3 sigma in each of x, y, theta
# (pct_inside_all).
)";

bool WriteFig5b(const std::string& path,
                const std::vector<NSummary>& summaries) {
  std::ofstream out(path);
  if (!out) return false;
  out << kFig5bHeader << SettingComment() << "# runs: " << FLAGS_trials << "\n";
  out << "# N,trials";
  for (const char* name : kMethodNames) out << ",fail_" << name;
  for (const char* kind : {"pos", "ori"}) {
    for (const char* name : kMethodNames) {
      out << "," << kind << "_" << name << "_q25," << kind << "_" << name
          << "_median," << kind << "_" << name << "_q75";
    }
  }
  out << ",bound_pos_q25,bound_pos_median,bound_pos_q75,bound_ori_q25,"
         "bound_ori_median,bound_ori_q75,with_covariance,pct_inside_pos,"
         "pct_inside_ori,pct_inside_all\n";
  for (const NSummary& s : summaries) {
    out << s.n << "," << s.trials;
    for (int m = 0; m < kNumMethods; ++m) out << "," << s.failures[m];
    for (const Quartiles* q : {s.position, s.heading}) {
      for (int m = 0; m < kNumMethods; ++m) {
        out << "," << Fmt(q[m].q25) << "," << Fmt(q[m].median) << ","
            << Fmt(q[m].q75);
      }
    }
    for (const Quartiles& q : {s.bound_position, s.bound_heading}) {
      out << "," << Fmt(q.q25) << "," << Fmt(q.median) << "," << Fmt(q.q75);
    }
    out << "," << s.with_covariance << "," << Fmt(s.pct_inside_position) << ","
        << Fmt(s.pct_inside_heading) << "," << Fmt(s.pct_inside_all) << "\n";
  }
  return static_cast<bool>(out);
}

// World coordinates -> robot 1's odometry frame {1}.
struct ToFrame1 {
  rangepose::Pose2 inverse;  // {world} in {1}
  Eigen::Vector2d Point(const Eigen::Vector2d& w) const {
    return inverse.Transform(w);
  }
  rangepose::Pose2 Pose(const rangepose::Pose2& w) const {
    return inverse.Compose(w);
  }
};

// Fig. 5a: run 0 with every measurement, drawn in frame {1}.
// Files: two_robot_fig5a_trajectories.csv, _measurements.csv, _frames.csv,
// _ellipse.csv, _area.csv. Returns false on a failed step.
bool WriteFig5a(const std::string& dir, std::string* summary) {
  std::mt19937_64 rng(TrialSeed(FLAGS_seed, 0));
  rangepose::sim::TwoRobotSimulation sim;
  const rangepose::Status status =
      rangepose::sim::SimulateTwoRobots(SimulationOptions(true), &rng, &sim);
  if (!status.ok()) {
    std::fprintf(stderr, "simulation failed: %s\n", status.ToString().c_str());
    return false;
  }
  rangepose::EstimateResult est;
  const NResult r = SolveFirst(sim, FLAGS_max_measurements, &est);
  if (!r.ok[kRefined] || !r.has_covariance) {
    std::fprintf(stderr, "Fig. 5a: the estimate of run 0 failed: %s\n",
                 est.status.ToString().c_str());
    return false;
  }
  const ToFrame1 to1{sim.robot1_world_poses[0].Inverse()};
  const std::string prefix = dir + "/two_robot_fig5a_";
  const std::string comment =
      "# rangepose two_robot_experiment: Fig. 5a, run 0 (seed " +
      std::to_string(FLAGS_seed) + "), " +
      std::to_string(FLAGS_max_measurements) +
      " measurements; coordinates in robot 1's odometry frame {1}, m, rad.\n";

  {
    std::ofstream out(prefix + "trajectories.csv");
    out << comment
        << "# true trajectories at every odometry sample\n"
           "# t,robot1_x,robot1_y,robot2_x,robot2_y\n";
    const auto& t1 = sim.robot1_trajectory;
    const auto& t2 = sim.robot2_trajectory;
    const size_t n = std::min(t1.world_poses.size(), t2.world_poses.size());
    for (size_t k = 0; k < n; ++k) {
      const Eigen::Vector2d a = to1.Point(t1.world_poses[k].translation());
      const Eigen::Vector2d b = to1.Point(t2.world_poses[k].translation());
      out << Fmt(t1.times[k]) << "," << Fmt(a.x()) << "," << Fmt(a.y()) << ","
          << Fmt(b.x()) << "," << Fmt(b.y()) << "\n";
    }
    if (!out) return false;
  }
  {
    std::ofstream out(prefix + "measurements.csv");
    out << comment
        << "# range measurement i: time, the robots' true positions, the "
           "measured and true distance\n"
           "# i,t,robot1_x,robot1_y,robot2_x,robot2_y,range,true_range\n";
    for (int i = 0; i < FLAGS_max_measurements; ++i) {
      const Eigen::Vector2d a =
          to1.Point(sim.robot1_world_poses[i].translation());
      const Eigen::Vector2d b =
          to1.Point(sim.robot2_world_poses[i].translation());
      out << i + 1 << "," << Fmt(sim.measurement_times[i]) << "," << Fmt(a.x())
          << "," << Fmt(a.y()) << "," << Fmt(b.x()) << "," << Fmt(b.y()) << ","
          << Fmt(sim.problem.measurements[i].range) << ","
          << Fmt(sim.true_ranges[i]) << "\n";
    }
    if (!out) return false;
  }
  const double axis = 0.5;  // drawn length of a frame's axes, m
  {
    std::ofstream out(prefix + "frames.csv");
    out << comment
        << "# frames: 0 = {1}, 1 = true {2}, 2 = estimated {2} (refined); "
           "origin, heading and the ends of its x and y axes ("
        << Fmt(axis)
        << " m long)\n# frame,x,y,theta,xaxis_dx,xaxis_dy,yaxis_dx,yaxis_dy\n";
    const rangepose::Pose2 frames[3] = {rangepose::Pose2(), sim.relative_pose,
                                        r.pose[kRefined]};
    for (int f = 0; f < 3; ++f) {
      const double c = std::cos(frames[f].theta), s = std::sin(frames[f].theta);
      out << f << "," << Fmt(frames[f].x) << "," << Fmt(frames[f].y) << ","
          << Fmt(frames[f].theta) << "," << Fmt(axis * c) << ","
          << Fmt(axis * s) << "," << Fmt(-axis * s) << "," << Fmt(axis * c)
          << "\n";
    }
    if (!out) return false;
  }
  {
    // 3-sigma ellipse of the estimated position: p + 3 L [cos a; sin a],
    // L L^T = P_xy.
    std::ofstream out(prefix + "ellipse.csv");
    out << comment
        << "# 3-sigma ellipse of the estimated position of frame {2}\n# x,y\n";
    const Eigen::Matrix2d Pxy = r.covariance.topLeftCorner<2, 2>();
    const Eigen::Matrix2d L = Pxy.llt().matrixL();
    for (int k = 0; k <= 120; ++k) {
      const double a = 2.0 * M_PI * k / 120.0;
      const Eigen::Vector2d q =
          r.pose[kRefined].translation() +
          3.0 * L * Eigen::Vector2d(std::cos(a), std::sin(a));
      out << Fmt(q.x()) << "," << Fmt(q.y()) << "\n";
    }
    if (!out) return false;
  }
  {
    std::ofstream out(prefix + "area.csv");
    out << comment << "# corners of the 4 m x 5 m area (closed)\n# x,y\n";
    const double w = 4.0, h = 5.0;
    const double corners[5][2] = {{0, 0}, {w, 0}, {w, h}, {0, h}, {0, 0}};
    for (const auto& c : corners) {
      const Eigen::Vector2d q = to1.Point(Eigen::Vector2d(c[0], c[1]));
      out << Fmt(q.x()) << "," << Fmt(q.y()) << "\n";
    }
    if (!out) return false;
  }
  const Eigen::Matrix3d& P = r.covariance;
  const rangepose::Pose2& e = r.pose[kRefined];
  const rangepose::Pose2& t = sim.relative_pose;
  char buffer[512];
  std::snprintf(
      buffer, sizeof(buffer),
      "Fig. 5a (run 0, N = %d): truth x=%.3f y=%.3f theta=%.3f; refined "
      "x=%.3f y=%.3f theta=%.3f (3 sigma: %.3f m, %.3f m, %.3f rad); "
      "position error %.3f m, heading error %.3f rad",
      FLAGS_max_measurements, t.x, t.y, t.theta, e.x, e.y, e.theta,
      3 * std::sqrt(P(0, 0)), 3 * std::sqrt(P(1, 1)), 3 * std::sqrt(P(2, 2)),
      r.position_error[kRefined], r.heading_error[kRefined]);
  *summary = buffer;
  return true;
}

void PrintTable(const std::vector<NSummary>& summaries) {
  std::printf(
      "\nFig. 5b: median [q25, q75] errors against the truth; refined 3-sigma "
      "bound (median) and %% of runs with the truth inside\n");
  std::printf("position error, m\n%3s | %-22s %-22s %-22s %-22s | %7s %6s\n",
              "N", "linear", "SD-WLS pass 1", "two-pass SD-WLS", "refined",
              "3sigma", "inside");
  char cell[kNumMethods][64];
  for (const NSummary& s : summaries) {
    for (int m = 0; m < kNumMethods; ++m) {
      std::snprintf(cell[m], sizeof(cell[m]), "%.3f [%.3f, %.3f]",
                    s.position[m].median, s.position[m].q25, s.position[m].q75);
    }
    std::printf("%3d | %-22s %-22s %-22s %-22s | %7.3f %5.1f%%\n", s.n, cell[0],
                cell[1], cell[2], cell[3], s.bound_position.median,
                s.pct_inside_position);
  }
  std::printf("heading error, rad\n%3s | %-22s %-22s %-22s %-22s | %7s %6s\n",
              "N", "linear", "SD-WLS pass 1", "two-pass SD-WLS", "refined",
              "3sigma", "inside");
  for (const NSummary& s : summaries) {
    for (int m = 0; m < kNumMethods; ++m) {
      std::snprintf(cell[m], sizeof(cell[m]), "%.4f [%.4f, %.4f]",
                    s.heading[m].median, s.heading[m].q25, s.heading[m].q75);
    }
    std::printf("%3d | %-22s %-22s %-22s %-22s | %7.4f %5.1f%%\n", s.n, cell[0],
                cell[1], cell[2], cell[3], s.bound_heading.median,
                s.pct_inside_heading);
  }
  std::printf("truth inside the refined 3-sigma bounds in x, y and theta:");
  for (const NSummary& s : summaries) {
    std::printf("  N=%d %.1f%%", s.n, s.pct_inside_all);
  }
  std::printf("\nfailed solves (status not ok, left out of the statistics):");
  for (const NSummary& s : summaries) {
    std::printf("  N=%d: %d/%d/%d/%d", s.n, s.failures[0], s.failures[1],
                s.failures[2], s.failures[3]);
  }
  std::printf(" (linear/sdwls/sdwls2/refined)\n");
}

// 0 drawn; 1 gnuplot failed; -1 gnuplot or the script is missing.
int DrawPlots(const std::string& dir) {
  if (!GnuplotAvailable(FLAGS_gnuplot)) {
    std::fprintf(stderr,
                 "two_robot_experiment: gnuplot (\"%s\") not found, so no "
                 "PNG plots were drawn; the CSV files are written. Install "
                 "gnuplot-nox (apt-get install gnuplot-nox) or pass "
                 "--no_plots.\n",
                 FLAGS_gnuplot.c_str());
    return -1;
  }
  if (!IsNonEmptyFile(FLAGS_plot_script)) {
    std::fprintf(stderr,
                 "two_robot_experiment: the plot script %s is missing (pass "
                 "--plot_script=examples/plot_two_robot_experiment.gp); the "
                 "CSV files are written.\n",
                 FLAGS_plot_script.c_str());
    return -1;
  }
  const std::string command = "'" + FLAGS_gnuplot + "' -e \"dir='" + dir +
                              "'\" '" + FLAGS_plot_script + "'";
  if (std::system(command.c_str()) != 0) {
    std::fprintf(stderr, "two_robot_experiment: gnuplot failed: %s\n",
                 command.c_str());
    return 1;
  }
  return 0;
}

// Every data field of a CSV file (lines not starting with '#') is a finite
// number, except "nan" in the linear method's columns (named *_linear_*
// in the last "# " header line) of rows whose first field is below 5; at
// least one data line.
bool CsvAllFinite(const std::string& path, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    *error = path + ": cannot be read";
    return false;
  }
  std::string line;
  std::vector<std::string> names;
  int rows = 0;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    if (line[0] == '#') {
      names.clear();
      std::stringstream header(line.substr(line.size() > 2 ? 2 : 0));
      std::string name;
      while (std::getline(header, name, ',')) names.push_back(name);
      continue;
    }
    ++rows;
    std::stringstream stream(line);
    std::string field;
    double first = kNaN;
    for (size_t column = 0; std::getline(stream, field, ','); ++column) {
      char* end = nullptr;
      const double value = std::strtod(field.c_str(), &end);
      if (column == 0) first = value;
      const bool linear_column =
          column < names.size() &&
          names[column].find("_linear_") != std::string::npos;
      const bool allowed_nan = linear_column && first < 5.0 && field == "nan";
      if (field.empty() || *end != '\0' ||
          (!std::isfinite(value) && !allowed_nan)) {
        *error = path + ": non-finite or malformed field \"" + field +
                 "\" in line \"" + line + "\"";
        return false;
      }
    }
  }
  if (rows == 0) {
    *error = path + ": no data lines";
    return false;
  }
  return true;
}

// ---------------------------------------------------------------------------

int Run() {
  if (FLAGS_trials < 1) {
    std::fprintf(stderr, "--trials must be >= 1\n");
    return 2;
  }
  if (FLAGS_threads < 1 || FLAGS_threads > 256) {
    std::fprintf(stderr, "--threads must be in 1-256\n");
    return 2;
  }
  if (FLAGS_min_measurements < 3 ||
      FLAGS_max_measurements < FLAGS_min_measurements ||
      FLAGS_max_measurements > 100) {
    std::fprintf(stderr,
                 "--min_measurements must be >= 3 and --max_measurements in "
                 "[--min_measurements, 100]\n");
    return 2;
  }
  if (!(FLAGS_range_sigma > 0.0) || !std::isfinite(FLAGS_range_sigma) ||
      !(FLAGS_wheel_velocity_sigma >= 0.0) ||
      !std::isfinite(FLAGS_wheel_velocity_sigma) ||
      !(FLAGS_measurement_interval > 0.0) ||
      !std::isfinite(FLAGS_measurement_interval)) {
    std::fprintf(stderr,
                 "--range_sigma and --measurement_interval must be > 0, "
                 "--wheel_velocity_sigma >= 0\n");
    return 2;
  }
  {
    std::string error;
    if (!SimulationOptions(false).IsValid(&error)) {
      std::fprintf(stderr, "invalid simulation settings: %s\n", error.c_str());
      return 2;
    }
  }
  if (FLAGS_output_dir.empty() || HasQuote(FLAGS_output_dir) ||
      HasQuote(FLAGS_plot_script) || HasQuote(FLAGS_gnuplot)) {
    std::fprintf(stderr,
                 "--output_dir must be non-empty, and --output_dir, "
                 "--plot_script and --gnuplot must not contain quotes\n");
    return 2;
  }
  if (!MakeDirectories(FLAGS_output_dir)) {
    std::fprintf(stderr, "cannot create --output_dir=%s\n",
                 FLAGS_output_dir.c_str());
    return 1;
  }

  const int trials = FLAGS_trials;
  const int num_n = FLAGS_max_measurements - FLAGS_min_measurements + 1;
  std::printf(
      "two_robot_experiment: %d runs, N = %d..%d measurements, range sigma "
      "%g m, wheel velocity sigma %g m/s, seed %llu, %d threads\n",
      trials, FLAGS_min_measurements, FLAGS_max_measurements, FLAGS_range_sigma,
      FLAGS_wheel_velocity_sigma, static_cast<unsigned long long>(FLAGS_seed),
      FLAGS_threads);
  std::fflush(stdout);

  // Job k = run k; each worker takes the next job and writes its own slot,
  // so the results are independent of the thread count and schedule.
  std::vector<std::vector<NResult>> results(trials);
  std::vector<char> simulated(trials, 0);
  const size_t total = static_cast<size_t>(trials);
  const double seconds = rangepose::examples::RunInParallel(
      total, FLAGS_threads, FLAGS_progress, "runs", [&](size_t j) {
        simulated[j] = RunTrial(static_cast<int>(j), &results[j]) ? 1 : 0;
      });

  const int failed_simulations = static_cast<int>(
      std::count(simulated.begin(), simulated.end(), static_cast<char>(0)));
  std::printf(
      "%zu runs x %d values of N in %.1f s (%.2f ms per solve per "
      "thread)\n",
      total, num_n, seconds, 1e3 * seconds * FLAGS_threads / (total * num_n));
  if (failed_simulations == trials) {
    std::fprintf(stderr, "every simulation failed\n");
    return 1;
  }

  std::vector<NSummary> summaries;
  for (int i = 0; i < num_n; ++i) {
    summaries.push_back(
        Summarize(FLAGS_min_measurements + i, i, results, simulated));
  }
  PrintTable(summaries);

  const std::string dir = FLAGS_output_dir;
  const std::string fig5b_csv = dir + "/two_robot_fig5b.csv";
  if (!WriteFig5b(fig5b_csv, summaries)) {
    std::fprintf(stderr, "cannot write %s\n", fig5b_csv.c_str());
    return 1;
  }
  std::string fig5a_summary;
  if (!WriteFig5a(dir, &fig5a_summary)) {
    std::fprintf(stderr, "cannot write the Fig. 5a files in %s\n", dir.c_str());
    return 1;
  }
  std::printf("\n%s\n", fig5a_summary.c_str());
  const std::vector<std::string> csvs = {
      fig5b_csv,
      dir + "/two_robot_fig5a_trajectories.csv",
      dir + "/two_robot_fig5a_measurements.csv",
      dir + "/two_robot_fig5a_frames.csv",
      dir + "/two_robot_fig5a_ellipse.csv",
      dir + "/two_robot_fig5a_area.csv"};
  std::printf("\n");
  for (const std::string& csv : csvs) std::printf("wrote %s\n", csv.c_str());
  const std::string fig5a_png = dir + "/two_robot_fig5a.png";
  const std::string fig5b_png = dir + "/two_robot_fig5b.png";
  bool plotted = false;
  if (!FLAGS_no_plots) {
    const int plot = DrawPlots(dir);
    if (plot == 1) return 1;
    plotted = plot == 0;
    if (plotted) {
      std::printf("wrote %s\nwrote %s\n", fig5a_png.c_str(), fig5b_png.c_str());
    }
  }

  if (FLAGS_check) {
    bool ok = true;
    std::string error;
    for (const std::string& csv : csvs) {
      if (!CsvAllFinite(csv, &error)) {
        std::fprintf(stderr, "--check: %s\n", error.c_str());
        ok = false;
      }
    }
    if (plotted) {
      for (const std::string& png : {fig5a_png, fig5b_png}) {
        if (!IsNonEmptyFile(png)) {
          std::fprintf(stderr, "--check: %s is missing\n", png.c_str());
          ok = false;
        }
      }
    }
    if (failed_simulations > 0) {
      std::fprintf(stderr, "--check: %d simulations failed\n",
                   failed_simulations);
      ok = false;
    }
    for (const NSummary& s : summaries) {
      for (int m = 0; m < kNumMethods; ++m) {
        if (m == kLinear && s.n < 5) continue;
        if (s.failures[m] > s.trials / 10) {
          std::fprintf(stderr, "--check: N = %d: %s failed in %d of %d runs\n",
                       s.n, kMethodNames[m], s.failures[m], s.trials);
          ok = false;
        }
      }
      if (s.n < 5) continue;  // N = 4: weakly determined, ~85-90 % inside
      if (!(s.pct_inside_position >= 85.0) || !(s.pct_inside_heading >= 85.0)) {
        std::fprintf(stderr,
                     "--check: N = %d: the truth is inside the refined "
                     "3-sigma bounds in %.1f %% (position) and %.1f %% "
                     "(heading) of the runs, expected >= 85 %%\n",
                     s.n, s.pct_inside_position, s.pct_inside_heading);
        ok = false;
      }
    }
    // The refined estimate gains only a few per cent over SD-WLS pass 1
    // here (about 5 % in the median with thousands of runs), less than the
    // spread of a short run's medians, so the check allows 15 %; the linear
    // method is 2-3 times worse and must be at least 1.3 times worse.
    const NSummary& last = summaries.back();
    const double ratio_position =
        last.position[kRefined].median / last.position[kSdWls].median;
    const double ratio_heading =
        last.heading[kRefined].median / last.heading[kSdWls].median;
    if (!(ratio_position <= 1.15) || !(ratio_heading <= 1.15)) {
      std::fprintf(stderr,
                   "--check: at N = %d the refined / SD-WLS pass 1 median "
                   "error ratios are %g (position) and %g (heading), "
                   "expected <= 1.15\n",
                   last.n, ratio_position, ratio_heading);
      ok = false;
    }
    for (const NSummary& s : summaries) {
      if (s.n < 5) continue;
      const double lp = s.position[kLinear].median / s.position[kSdWls].median;
      const double lh = s.heading[kLinear].median / s.heading[kSdWls].median;
      if (!(lp > 1.3) || !(lh > 1.3)) {
        std::fprintf(stderr,
                     "--check: N = %d: linear / SD-WLS pass 1 median error "
                     "ratios %g (position) and %g (heading), expected > "
                     "1.3\n",
                     s.n, lp, lh);
        ok = false;
      }
    }
    std::printf(
        "--check: %s (at N = %d, refined / SD-WLS pass 1 median errors: "
        "position %.2f, heading %.2f)\n",
        ok ? "passed" : "FAILED", last.n, ratio_position, ratio_heading);
    if (!ok) return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  gflags::SetUsageMessage(kUsage);
  bool help = false;
  if (!rangepose::examples::ParseFlags(argc, argv, __FILE__, &help)) return 2;
  if (help) {
    rangepose::examples::PrintHelp("two_robot_experiment", kUsage, __FILE__);
    return 0;
  }
  return Run();
}
