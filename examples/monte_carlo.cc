// rangepose example: the Monte Carlo simulation of the seed paper (Trawny &
// Roumeliotis, ICRA 2010, Sec. V, Fig. 3 and Fig. 4).
//
// Setting (Sec. V): N = 5 range measurements, R = sigma^2 I, `--trials`
// trials per noise level sigma, robot-to-robot distances 1-2 m, robot 1
// moving 3-6 m between measurements, both odometry frames attached at the
// first measurement (u_1 = v_1 = 0). The instances come from the random-walk
// generator of the tests (rangepose/testing/instances.h), so the
// examples, tests and benchmarks share one definition of the setting.
//
// Fig. 3: position and orientation error against the truth of
//   - the linear 5-distance method of Zhou & Roumeliotis
//     (rangepose::SolveLinearFiveDistance),
//   - SD-WLS, the global minimum of the squared-distance cost (13)
//     (rangepose::SolveSdWls),
//   - WLS, the maximum-likelihood estimate of cost (5), refined by Ceres from
//     every SD-WLS minimum (rangepose::Estimate),
// and the difference SD-WLS vs WLS: median and 25 / 75 % quantiles per sigma.
//
// Fig. 4: a plain Gauss-Newton i-WLS on cost (5) (positions fixed, at most
// `--max_gn_iterations` steps) seeded by the linear method, by SD-WLS and by
// the truth: iterations to converge, % diverged, % inconsistent (error
// outside 3 sigma of the Gauss-Newton covariance) and % of trials that end at
// a lower cost than from another seed.
//
// Trials run on `--threads` threads; each trial has its own seed derived
// from `--seed` and its index, so the results do not depend on the number of
// threads. The CSV files (and PNG plots drawn by gnuplot with
// examples/plot_monte_carlo.gp) go to `--output_dir`.
//
//   build/bin/monte_carlo                       # the paper's setting
//   build/bin/monte_carlo --trials=200 --sigmas=0.01,0.05,0.2 --check
//   build/bin/monte_carlo --help
//
// Exit status: 0 ok; 1 a step failed (or, with --check, an output check
// failed); 2 bad command line.
#include <gflags/gflags.h>
#include <sys/stat.h>
#include <unistd.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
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
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "example_flags.h"
#include "example_output.h"
#include "rangepose/core/types.h"
#include "rangepose/globalinit/linear_five_distance.h"
#include "rangepose/globalinit/sdwls_solver.h"
#include "rangepose/solvers/estimator.h"
#include "rangepose/testing/instances.h"

#ifndef RANGEPOSE_MONTE_CARLO_PLOT_SCRIPT
#define RANGEPOSE_MONTE_CARLO_PLOT_SCRIPT "plot_monte_carlo.gp"
#endif

DEFINE_int32(trials, 1000, "Number of Monte Carlo trials per noise level.");
DEFINE_string(sigmas, "0.001,0.002,0.005,0.01,0.02,0.05,0.1,0.2,0.5",
              "Comma-separated range noise standard deviations sigma_d, m "
              "(R = sigma_d^2 I). The default is log-spaced (1-2-5) over "
              "0.001-0.5 m.");
DEFINE_uint64(seed, 1,
              "Base seed. Trial k uses the seed SplitMix64(seed, k) at every "
              "sigma (the same geometry and standardised noise at every "
              "noise level), whatever the number of threads.");
DEFINE_int32(threads, 2, "Number of worker threads (1-256).");
DEFINE_int32(max_gn_iterations, 1000,
             "Maximum number of Gauss-Newton i-WLS steps (Fig. 4); a run "
             "that has not converged by then counts as diverged.");
DEFINE_double(gn_tolerance, 1e-6,
              "Gauss-Newton convergence: the step's length in standard "
              "deviations, sqrt(dx^T J^T J dx) with J the Jacobian of the "
              "whitened residuals, is below this.");
DEFINE_string(output_dir, "monte_carlo_out",
              "Directory for monte_carlo_fig3.csv, monte_carlo_fig4.csv and "
              "the PNG plots (created if missing).");
DEFINE_bool(no_plots, false, "Write the CSV files only, no PNG plots.");
DEFINE_string(gnuplot, "gnuplot", "The gnuplot program (gnuplot-nox).");
DEFINE_string(plot_script, RANGEPOSE_MONTE_CARLO_PLOT_SCRIPT,
              "The gnuplot script that draws the PNGs from the CSV files.");
DEFINE_bool(progress, true,
            "Show a progress bar on stderr (only when stderr is a terminal).");
DEFINE_bool(check, false,
            "Check the outputs (used by the test): both CSV files exist and "
            "hold only finite numbers, the PNGs exist when plots were drawn, "
            "and the linear / SD-WLS median error ratio is above 1 in "
            "position and orientation at the sigma closest to 0.05 m; exit "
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
    R"(the Monte Carlo simulation of Trawny & Roumeliotis (ICRA 2010), Sec. V,
Fig. 3 and Fig. 4: the linear 5-distance method, SD-WLS and WLS on N = 5
ranges with R = sigma^2 I, and Gauss-Newton i-WLS seeded by each.

Usage: monte_carlo [--trials=T] [--sigmas=S1,S2,...] [--seed=S]
           [--threads=K] [--output_dir=DIR] [--no_plots] [--check]

Setting: robot-to-robot distances 1-2 m, robot 1 moves 3-6 m between
measurements, frames attached at the first measurement, heading uniform.

Fig. 3 (monte_carlo_fig3.csv, monte_carlo_fig3.png): median and 25/75 %
quantiles of the position error |p - p_true| (m) and orientation error
|wrap(theta - theta_true)| (rad) of the linear method, SD-WLS and WLS (the
Ceres-refined maximum-likelihood estimate, rangepose::Estimate), and of the
SD-WLS vs WLS differences. Prints the ratios linear / SD-WLS of the medians.

Fig. 4 (monte_carlo_fig4.csv, monte_carlo_fig4.png): Gauss-Newton i-WLS on
cost (5), 1/2 sum ((|p + C v_i - u_i| - z_i) / sigma)^2, positions fixed,
undamped steps dx = -(J^T J)^-1 J^T r, seeded by the linear method, SD-WLS
and the truth.
  converged:    the step length in standard deviations, sqrt(dx^T J^T J dx),
                fell below --gn_tolerance (1e-6) within --max_gn_iterations
                (1000) steps; "iterations" counts the steps taken, the
                last tiny one included.
  diverged:     not converged: 1000 steps without converging, or a
                non-finite or singular J^T J, or the estimate ran more than
                1e3 scene sizes away. Percent of the runs started (a linear
                seed is missing when the linear method fails).
  inconsistent: converged, and some component of the error (x, y, theta)
                exceeds 3 standard deviations of the Gauss-Newton covariance
                (J^T J)^-1 at the end point. Percent of the converged runs
                (about 0.8 % for a consistent Gaussian estimate).
  lower cost:   c(A) < c(B): both converged and the final cost (5) from seed
                A is below that from seed B by more than 1e-6 relative.
                Percent of the trials where both converged.

Exit status: 0 ok; 1 a step failed (or, with --check, an output check
failed); 2 bad command line.)";

// ---------------------------------------------------------------------------
// Command line (examples/common/example_flags.h: exit status 2 on a bad
// command line).

// "0.01,0.05" -> {0.01, 0.05}; every entry finite and > 0.
bool ParseSigmas(const std::string& text, std::vector<double>* sigmas) {
  sigmas->clear();
  std::stringstream stream(text);
  std::string item;
  while (std::getline(stream, item, ',')) {
    const char* begin = item.c_str();
    char* end = nullptr;
    errno = 0;
    const double value = std::strtod(begin, &end);
    while (end != nullptr && *end == ' ') ++end;
    if (item.empty() || end == begin || *end != '\0' || errno != 0 ||
        !std::isfinite(value) || value <= 0.0) {
      std::fprintf(stderr,
                   "--sigmas: \"%s\" is not a positive number (expected a "
                   "comma list such as 0.01,0.05,0.2)\n",
                   item.c_str());
      return false;
    }
    sigmas->push_back(value);
  }
  if (sigmas->empty()) {
    std::fprintf(stderr, "--sigmas: empty list\n");
    return false;
  }
  return true;
}

// ---------------------------------------------------------------------------
// Gauss-Newton i-WLS on cost (5) with fixed positions.

struct GaussNewtonResult {
  bool started = false;  // a seed was available
  bool converged = false;
  int iterations = 0;  // steps taken (the last, tiny one included)
  rangepose::Pose2 pose;
  double cost = 0.0;                                         // (5) at pose
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();  // (J^T J)^-1
};

// Whitened residuals r_i = (|w_i| - z_i) / sigma_i and their Jacobian with
// respect to (x, y, theta); false if some |w_i| = 0 (not differentiable).
bool Linearize(const std::vector<rangepose::RangeMeasurement>& ms,
               const rangepose::Pose2& pose, Eigen::VectorXd* r,
               Eigen::MatrixX3d* J) {
  const int n = static_cast<int>(ms.size());
  r->resize(n);
  J->resize(n, 3);
  const Eigen::Matrix2d C = rangepose::RotationMatrix(pose.theta);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d cv = C * ms[i].v;
    const Eigen::Vector2d w = pose.translation() + cv - ms[i].u;
    const double d = w.norm();
    if (!(d > 0.0) || !std::isfinite(d)) return false;
    const double inv = 1.0 / ms[i].sigma;
    (*r)(i) = (d - ms[i].range) * inv;
    // d|w|/dp = w^T / |w|;  d|w|/dtheta = w^T J C v / |w|, J C v = (-cv_y,
    // cv_x).
    (*J)(i, 0) = w.x() / d * inv;
    (*J)(i, 1) = w.y() / d * inv;
    (*J)(i, 2) = (-w.x() * cv.y() + w.y() * cv.x()) / d * inv;
  }
  return true;
}

GaussNewtonResult GaussNewton(
    const std::vector<rangepose::RangeMeasurement>& ms,
    const rangepose::Pose2& seed, double scene_scale, int max_iterations,
    double tolerance) {
  GaussNewtonResult result;
  result.started = true;
  rangepose::Pose2 pose = seed;
  Eigen::VectorXd r;
  Eigen::MatrixX3d J;
  const double max_distance = 1e3 * std::max(scene_scale, 1.0);
  for (int it = 1; it <= max_iterations; ++it) {
    if (!Linearize(ms, pose, &r, &J)) break;
    const Eigen::Matrix3d H = J.transpose() * J;
    const Eigen::Vector3d g = J.transpose() * r;
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(H);
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive() ||
        !(ldlt.vectorD().minCoeff() > 1e-14 * ldlt.vectorD().maxCoeff())) {
      break;  // singular normal equations
    }
    const Eigen::Vector3d step = -ldlt.solve(g);
    if (!step.allFinite()) break;
    pose.x += step(0);
    pose.y += step(1);
    pose.theta = rangepose::WrapAngle(pose.theta + step(2));
    result.iterations = it;
    if (pose.translation().norm() > max_distance) break;  // ran away
    if (std::sqrt(std::max(0.0, step.dot(H * step))) < tolerance) {
      result.converged = true;
      break;
    }
  }
  result.pose = pose;
  if (Linearize(ms, pose, &r, &J)) {
    result.cost = 0.5 * r.squaredNorm();
    const Eigen::Matrix3d H = J.transpose() * J;
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(H);
    if (ldlt.info() == Eigen::Success && ldlt.isPositive()) {
      result.covariance = ldlt.solve(Eigen::Matrix3d::Identity());
    } else {
      result.converged = false;
    }
  } else {
    result.converged = false;
  }
  if (!std::isfinite(result.cost) || !result.covariance.allFinite()) {
    result.converged = false;
  }
  return result;
}

// Some component of the error outside its 3-sigma bound.
bool IsInconsistent(const GaussNewtonResult& gn,
                    const rangepose::Pose2& truth) {
  const Eigen::Vector3d e(gn.pose.x - truth.x, gn.pose.y - truth.y,
                          rangepose::WrapAngle(gn.pose.theta - truth.theta));
  for (int k = 0; k < 3; ++k) {
    if (std::abs(e(k)) > 3.0 * std::sqrt(std::max(0.0, gn.covariance(k, k)))) {
      return true;
    }
  }
  return false;
}

// ---------------------------------------------------------------------------
// One trial.

enum Method { kLinear = 0, kSdWls = 1, kWls = 2, kNumMethods = 3 };
enum Seed { kSeedLinear = 0, kSeedSdWls = 1, kSeedTruth = 2, kNumSeeds = 3 };
const char* const kSeedNames[kNumSeeds] = {"linear", "sdwls", "truth"};

struct TrialResult {
  bool ok[kNumMethods] = {false, false, false};
  rangepose::Pose2 pose[kNumMethods];
  double position_error[kNumMethods] = {0.0, 0.0, 0.0};
  double orientation_error[kNumMethods] = {0.0, 0.0, 0.0};
  GaussNewtonResult gn[kNumSeeds];
  bool inconsistent[kNumSeeds] = {false, false, false};
};

TrialResult RunTrial(double sigma, int trial) {
  rangepose::testing::InstanceOptions options;
  options.num_measurements = 5;
  options.geometry = rangepose::testing::Geometry::kRandomWalk;
  options.min_step = 3.0;
  options.max_step = 6.0;
  options.min_distance = 1.0;
  options.max_distance = 2.0;
  options.attach_frames_at_first = true;
  options.sigma = sigma;
  const rangepose::testing::Instance inst =
      rangepose::testing::GenerateInstance(options,
                                           TrialSeed(FLAGS_seed, trial));
  const std::vector<rangepose::RangeMeasurement>& ms = inst.measurements;

  TrialResult t;
  const rangepose::LinearFiveDistanceResult lin =
      rangepose::SolveLinearFiveDistance(ms);
  t.ok[kLinear] = lin.status.ok();
  t.pose[kLinear] = lin.pose;
  const rangepose::SdWlsResult sd = rangepose::SolveSdWls(ms);
  t.ok[kSdWls] = sd.status.ok();
  t.pose[kSdWls] = sd.pose;
  rangepose::EstimationProblem problem;
  problem.measurements = ms;
  rangepose::EstimatorOptions estimator_options;
  estimator_options.compute_covariance = false;
  const rangepose::EstimateResult wls =
      rangepose::Estimate(problem, estimator_options);
  t.ok[kWls] = wls.status.ok();
  t.pose[kWls] = wls.pose;
  for (int m = 0; m < kNumMethods; ++m) {
    if (!t.ok[m]) continue;
    t.position_error[m] =
        rangepose::testing::PositionError(t.pose[m], inst.truth);
    t.orientation_error[m] =
        rangepose::testing::HeadingError(t.pose[m], inst.truth);
    if (!std::isfinite(t.position_error[m]) ||
        !std::isfinite(t.orientation_error[m])) {
      t.ok[m] = false;
    }
  }

  const double scale = rangepose::testing::SceneScale(ms);
  const bool seed_ok[kNumSeeds] = {t.ok[kLinear], t.ok[kSdWls], true};
  const rangepose::Pose2 seeds[kNumSeeds] = {t.pose[kLinear], t.pose[kSdWls],
                                             inst.truth};
  for (int s = 0; s < kNumSeeds; ++s) {
    if (!seed_ok[s]) continue;
    t.gn[s] = GaussNewton(ms, seeds[s], scale, FLAGS_max_gn_iterations,
                          FLAGS_gn_tolerance);
    t.inconsistent[s] =
        t.gn[s].converged && IsInconsistent(t.gn[s], inst.truth);
  }
  return t;
}

// ---------------------------------------------------------------------------
// Statistics.

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// c(A) < c(B) by more than a relative 1e-6 (the same minimum reached from
// two seeds agrees to ~1e-12).
bool LowerCost(double a, double b) {
  return a < b - 1e-6 * std::abs(b) - 1e-12;
}

// The Fig. 3 and Fig. 4 rows of one sigma.
struct SigmaSummary {
  double sigma = 0.0;
  int trials = 0;
  int failures[kNumMethods] = {0, 0, 0};
  // 0-2: position error of linear, SD-WLS, WLS; 3: |p_sd - p_wls|;
  // 4-6: orientation error; 7: |wrap(theta_sd - theta_wls)|.
  Quartiles fig3[8];
  double ratio_position = kNaN, ratio_orientation = kNaN;
  int gn_started[kNumSeeds] = {0, 0, 0};
  int gn_converged[kNumSeeds] = {0, 0, 0};
  Quartiles iterations[kNumSeeds];
  double pct_diverged[kNumSeeds] = {kNaN, kNaN, kNaN};
  double pct_inconsistent[kNumSeeds] = {kNaN, kNaN, kNaN};
  // c(lin) < c(sd), c(sd) < c(lin), c(sd) < c(truth), c(truth) < c(sd),
  // c(lin) < c(truth), c(truth) < c(lin).
  double pct_lower[6] = {kNaN, kNaN, kNaN, kNaN, kNaN, kNaN};
};
const int kLowerPairs[6][2] = {
    {kSeedLinear, kSeedSdWls}, {kSeedSdWls, kSeedLinear},
    {kSeedSdWls, kSeedTruth},  {kSeedTruth, kSeedSdWls},
    {kSeedLinear, kSeedTruth}, {kSeedTruth, kSeedLinear}};

SigmaSummary Summarize(double sigma, const TrialResult* trials, int n) {
  SigmaSummary s;
  s.sigma = sigma;
  s.trials = n;
  std::vector<double> values[8];
  for (int k = 0; k < n; ++k) {
    const TrialResult& t = trials[k];
    for (int m = 0; m < kNumMethods; ++m) {
      if (!t.ok[m]) {
        ++s.failures[m];
        continue;
      }
      values[m].push_back(t.position_error[m]);
      values[4 + m].push_back(t.orientation_error[m]);
    }
    if (t.ok[kSdWls] && t.ok[kWls]) {
      values[3].push_back(
          rangepose::testing::PositionError(t.pose[kSdWls], t.pose[kWls]));
      values[7].push_back(
          rangepose::testing::HeadingError(t.pose[kSdWls], t.pose[kWls]));
    }
  }
  for (int k = 0; k < 8; ++k) s.fig3[k] = ComputeQuartiles(values[k]);
  s.ratio_position = s.fig3[kLinear].median / s.fig3[kSdWls].median;
  s.ratio_orientation = s.fig3[4 + kLinear].median / s.fig3[4 + kSdWls].median;

  for (int seed = 0; seed < kNumSeeds; ++seed) {
    std::vector<double> iterations;
    int inconsistent = 0;
    for (int k = 0; k < n; ++k) {
      const GaussNewtonResult& gn = trials[k].gn[seed];
      if (!gn.started) continue;
      ++s.gn_started[seed];
      if (!gn.converged) continue;
      ++s.gn_converged[seed];
      iterations.push_back(gn.iterations);
      if (trials[k].inconsistent[seed]) ++inconsistent;
    }
    s.iterations[seed] = ComputeQuartiles(iterations);
    s.pct_diverged[seed] =
        Percent(s.gn_started[seed] - s.gn_converged[seed], s.gn_started[seed]);
    s.pct_inconsistent[seed] = Percent(inconsistent, s.gn_converged[seed]);
  }
  for (int p = 0; p < 6; ++p) {
    const int a = kLowerPairs[p][0], b = kLowerPairs[p][1];
    int both = 0, lower = 0;
    for (int k = 0; k < n; ++k) {
      const GaussNewtonResult& ga = trials[k].gn[a];
      const GaussNewtonResult& gb = trials[k].gn[b];
      if (!ga.converged || !gb.converged) continue;
      ++both;
      if (LowerCost(ga.cost, gb.cost)) ++lower;
    }
    s.pct_lower[p] = Percent(lower, both);
  }
  return s;
}

// ---------------------------------------------------------------------------
// Output.

const char kFig3Header[] =
    R"(# rangepose monte_carlo: Fig. 3 of Trawny & Roumeliotis (ICRA 2010).
# N = 5, R = sigma^2 I, robot-to-robot distances 1-2 m, robot 1 moves 3-6 m
# between measurements, frames attached at the first measurement.
# Per sigma (m): number of trials, failures of each method (status not ok),
# then q25, median, q75 over the trials where the method succeeded of:
#   pos_*: position error |p - p_true| (m) of linear (SolveLinearFiveDistance),
#          sdwls (SolveSdWls), wls (rangepose::Estimate: Ceres on cost (5)
#          from every SD-WLS minimum); pos_sdwls_vs_wls: |p_sdwls - p_wls|;
#   ori_*: orientation error |wrap(theta - theta_true)| (rad), same methods;
#          ori_sdwls_vs_wls: |wrap(theta_sdwls - theta_wls)|;
# and the ratios linear / SD-WLS of the median position and orientation
# errors.
)";

const char kFig4Header[] =
    R"(# rangepose monte_carlo: Fig. 4 of Trawny & Roumeliotis (ICRA 2010).
# Gauss-Newton i-WLS on cost (5), 1/2 sum ((|p + C v_i - u_i| - z_i)/sigma)^2
# with the positions fixed, undamped steps dx = -(J^T J)^-1 J^T r, seeded by
# the linear method (linear), SD-WLS (sdwls) and the truth (truth).
# converged: sqrt(dx^T J^T J dx) < gn_tolerance within max_gn_iterations steps
#   (values below); iterations counts the steps taken, the last one included.
# diverged: not converged (max steps reached, non-finite or singular J^T J, or
#   the estimate ran more than 1e3 scene sizes away); percent of the runs
#   started (*_started: trials where the seed was available).
# it_*: q25, median, q75 of the iterations over the converged runs.
# inconsistent: a converged run with some component of the error (x, y,
#   theta) beyond 3 standard deviations of (J^T J)^-1 at the end point;
#   percent of the converged runs.
# lower_A_B: percent of the trials where both converged and c(A) < c(B) by
#   more than 1e-6 relative (c = final cost (5)).
)";

std::string Fmt(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.9g", value);
  return buffer;
}

bool WriteFig3(const std::string& path,
               const std::vector<SigmaSummary>& summaries) {
  std::ofstream out(path);
  if (!out) return false;
  out << kFig3Header << "# trials per sigma: " << FLAGS_trials
      << ", seed: " << FLAGS_seed << "\n";
  const char* names[8] = {"pos_linear",       "pos_sdwls",       "pos_wls",
                          "pos_sdwls_vs_wls", "ori_linear",      "ori_sdwls",
                          "ori_wls",          "ori_sdwls_vs_wls"};
  out << "# sigma,trials,fail_linear,fail_sdwls,fail_wls";
  for (const char* name : names) {
    out << "," << name << "_q25," << name << "_median," << name << "_q75";
  }
  out << ",ratio_pos_linear_sdwls,ratio_ori_linear_sdwls\n";
  for (const SigmaSummary& s : summaries) {
    out << Fmt(s.sigma) << "," << s.trials;
    for (int m = 0; m < kNumMethods; ++m) out << "," << s.failures[m];
    for (int k = 0; k < 8; ++k) {
      out << "," << Fmt(s.fig3[k].q25) << "," << Fmt(s.fig3[k].median) << ","
          << Fmt(s.fig3[k].q75);
    }
    out << "," << Fmt(s.ratio_position) << "," << Fmt(s.ratio_orientation)
        << "\n";
  }
  return static_cast<bool>(out);
}

bool WriteFig4(const std::string& path,
               const std::vector<SigmaSummary>& summaries) {
  std::ofstream out(path);
  if (!out) return false;
  out << kFig4Header << "# trials per sigma: " << FLAGS_trials
      << ", seed: " << FLAGS_seed
      << ", max_gn_iterations: " << FLAGS_max_gn_iterations
      << ", gn_tolerance: " << Fmt(FLAGS_gn_tolerance) << "\n";
  out << "# sigma,trials";
  for (const char* name : kSeedNames) {
    out << "," << name << "_started," << name << "_it_q25," << name
        << "_it_median," << name << "_it_q75," << name << "_pct_diverged,"
        << name << "_pct_inconsistent";
  }
  for (const auto& pair : kLowerPairs) {
    out << ",pct_lower_" << kSeedNames[pair[0]] << "_" << kSeedNames[pair[1]];
  }
  out << "\n";
  for (const SigmaSummary& s : summaries) {
    out << Fmt(s.sigma) << "," << s.trials;
    for (int k = 0; k < kNumSeeds; ++k) {
      out << "," << s.gn_started[k] << "," << Fmt(s.iterations[k].q25) << ","
          << Fmt(s.iterations[k].median) << "," << Fmt(s.iterations[k].q75)
          << "," << Fmt(s.pct_diverged[k]) << "," << Fmt(s.pct_inconsistent[k]);
    }
    for (double pct : s.pct_lower) out << "," << Fmt(pct);
    out << "\n";
  }
  return static_cast<bool>(out);
}

void PrintTables(const std::vector<SigmaSummary>& summaries) {
  std::printf(
      "\nFig. 3: median errors against the truth (position m, orientation "
      "rad) and the ratios linear / SD-WLS\n");
  std::printf("%8s | %10s %10s %10s %6s | %10s %10s %10s %6s | %9s %9s\n",
              "sigma", "pos lin", "pos sdwls", "pos wls", "ratio", "ori lin",
              "ori sdwls", "ori wls", "ratio", "sd-wls p", "sd-wls th");
  for (const SigmaSummary& s : summaries) {
    std::printf(
        "%8.4g | %10.3g %10.3g %10.3g %6.2f | %10.3g %10.3g %10.3g %6.2f | "
        "%9.2g %9.2g\n",
        s.sigma, s.fig3[0].median, s.fig3[1].median, s.fig3[2].median,
        s.ratio_position, s.fig3[4].median, s.fig3[5].median, s.fig3[6].median,
        s.ratio_orientation, s.fig3[3].median, s.fig3[7].median);
  }
  std::printf(
      "\nFig. 4: Gauss-Newton i-WLS seeded by linear / SD-WLS / truth: "
      "median iterations [q25, q75], %% diverged, %% inconsistent, %% lower "
      "cost\n");
  std::printf("%8s | %-38s | %-20s | %-20s | %s\n", "sigma",
              "iterations lin / sdwls / truth", "% diverged l/s/t",
              "% inconsist. l/s/t",
              "% c(l)<c(s) c(s)<c(l) c(s)<c(t) c(t)<c(s)");
  for (const SigmaSummary& s : summaries) {
    char iters[3][64];
    for (int k = 0; k < kNumSeeds; ++k) {
      std::snprintf(iters[k], sizeof(iters[k]), "%.4g [%.4g,%.4g]",
                    s.iterations[k].median, s.iterations[k].q25,
                    s.iterations[k].q75);
    }
    std::printf(
        "%8.4g | %-12s %-12s %-12s | %5.1f %5.1f %5.1f    | %5.1f %5.1f "
        "%5.1f    | %5.1f %5.1f %5.1f %5.1f\n",
        s.sigma, iters[0], iters[1], iters[2], s.pct_diverged[0],
        s.pct_diverged[1], s.pct_diverged[2], s.pct_inconsistent[0],
        s.pct_inconsistent[1], s.pct_inconsistent[2], s.pct_lower[0],
        s.pct_lower[1], s.pct_lower[2], s.pct_lower[3]);
  }
  int failures[kNumMethods] = {0, 0, 0};
  for (const SigmaSummary& s : summaries) {
    for (int m = 0; m < kNumMethods; ++m) failures[m] += s.failures[m];
  }
  std::printf(
      "failed solves (status not ok, left out of the statistics): linear %d, "
      "SD-WLS %d, WLS %d\n",
      failures[0], failures[1], failures[2]);
}

// 0 drawn; 1 gnuplot failed; -1 gnuplot or the script is missing.
int DrawPlots(const std::string& fig3_csv, const std::string& fig4_csv,
              const std::string& dir) {
  if (!GnuplotAvailable(FLAGS_gnuplot)) {
    std::fprintf(stderr,
                 "monte_carlo: gnuplot (\"%s\") not found, so no PNG plots "
                 "were drawn; the CSV files are written. Install gnuplot-nox "
                 "(apt-get install gnuplot-nox) or pass --no_plots.\n",
                 FLAGS_gnuplot.c_str());
    return -1;
  }
  if (!IsNonEmptyFile(FLAGS_plot_script)) {
    std::fprintf(stderr,
                 "monte_carlo: the plot script %s is missing (pass "
                 "--plot_script=examples/plot_monte_carlo.gp); the CSV files "
                 "are written.\n",
                 FLAGS_plot_script.c_str());
    return -1;
  }
  const std::string command = "'" + FLAGS_gnuplot + "' -e \"fig3='" + fig3_csv +
                              "'; fig4='" + fig4_csv + "'; outdir='" + dir +
                              "'\" '" + FLAGS_plot_script + "'";
  if (std::system(command.c_str()) != 0) {
    std::fprintf(stderr, "monte_carlo: gnuplot failed: %s\n", command.c_str());
    return 1;
  }
  return 0;
}

// Every data field of a CSV file (lines not starting with '#') is a finite
// number; at least one data line.
bool CsvAllFinite(const std::string& path, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    *error = path + ": cannot be read";
    return false;
  }
  std::string line;
  int rows = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    ++rows;
    std::stringstream stream(line);
    std::string field;
    while (std::getline(stream, field, ',')) {
      char* end = nullptr;
      const double value = std::strtod(field.c_str(), &end);
      if (field.empty() || *end != '\0' || !std::isfinite(value)) {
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
  std::vector<double> sigmas;
  if (!ParseSigmas(FLAGS_sigmas, &sigmas)) return 2;
  if (FLAGS_trials < 1) {
    std::fprintf(stderr, "--trials must be >= 1\n");
    return 2;
  }
  if (FLAGS_threads < 1 || FLAGS_threads > 256) {
    std::fprintf(stderr, "--threads must be in 1-256\n");
    return 2;
  }
  if (FLAGS_max_gn_iterations < 1) {
    std::fprintf(stderr, "--max_gn_iterations must be >= 1\n");
    return 2;
  }
  if (!(FLAGS_gn_tolerance > 0.0) || !std::isfinite(FLAGS_gn_tolerance)) {
    std::fprintf(stderr, "--gn_tolerance must be > 0\n");
    return 2;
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

  const int num_sigmas = static_cast<int>(sigmas.size());
  const int trials = FLAGS_trials;
  const size_t total = static_cast<size_t>(num_sigmas) * trials;
  std::printf(
      "monte_carlo: N = 5, %d trials at each of %d noise levels (sigma %g to "
      "%g m), seed %llu, %d threads\n",
      trials, num_sigmas, *std::min_element(sigmas.begin(), sigmas.end()),
      *std::max_element(sigmas.begin(), sigmas.end()),
      static_cast<unsigned long long>(FLAGS_seed), FLAGS_threads);
  std::fflush(stdout);

  // Job j = (sigma j / trials, trial j % trials); each worker takes the next
  // job and writes its own slot, so the results are independent of the
  // thread count and schedule.
  std::vector<TrialResult> results(total);
  const double seconds = rangepose::examples::RunInParallel(
      total, FLAGS_threads, FLAGS_progress, "trials", [&](size_t j) {
        results[j] = RunTrial(sigmas[j / trials], static_cast<int>(j % trials));
      });

  std::printf("%zu trials in %.1f s (%.2f ms per trial per thread)\n", total,
              seconds, 1e3 * seconds * FLAGS_threads / total);

  std::vector<SigmaSummary> summaries;
  for (int i = 0; i < num_sigmas; ++i) {
    summaries.push_back(Summarize(
        sigmas[i], &results[static_cast<size_t>(i) * trials], trials));
  }
  PrintTables(summaries);

  const std::string dir = FLAGS_output_dir;
  const std::string fig3_csv = dir + "/monte_carlo_fig3.csv";
  const std::string fig4_csv = dir + "/monte_carlo_fig4.csv";
  if (!WriteFig3(fig3_csv, summaries) || !WriteFig4(fig4_csv, summaries)) {
    std::fprintf(stderr, "cannot write the CSV files in %s\n", dir.c_str());
    return 1;
  }
  std::printf("\nwrote %s\nwrote %s\n", fig3_csv.c_str(), fig4_csv.c_str());
  const std::string fig3_png = dir + "/monte_carlo_fig3.png";
  const std::string fig4_png = dir + "/monte_carlo_fig4.png";
  bool plotted = false;
  if (!FLAGS_no_plots) {
    const int plot = DrawPlots(fig3_csv, fig4_csv, dir);
    if (plot == 1) return 1;
    plotted = plot == 0;
    if (plotted) {
      std::printf("wrote %s\nwrote %s\n", fig3_png.c_str(), fig4_png.c_str());
    }
  }

  if (FLAGS_check) {
    bool ok = true;
    std::string error;
    for (const std::string& csv : {fig3_csv, fig4_csv}) {
      if (!CsvAllFinite(csv, &error)) {
        std::fprintf(stderr, "--check: %s\n", error.c_str());
        ok = false;
      }
    }
    if (plotted) {
      for (const std::string& png : {fig3_png, fig4_png}) {
        if (!IsNonEmptyFile(png)) {
          std::fprintf(stderr, "--check: %s is missing\n", png.c_str());
          ok = false;
        }
      }
    }
    const SigmaSummary* closest = &summaries[0];
    for (const SigmaSummary& s : summaries) {
      if (std::abs(std::log(s.sigma / 0.05)) <
          std::abs(std::log(closest->sigma / 0.05))) {
        closest = &s;
      }
    }
    if (!(closest->ratio_position > 1.0) ||
        !(closest->ratio_orientation > 1.0)) {
      std::fprintf(stderr,
                   "--check: at sigma = %g the linear / SD-WLS median error "
                   "ratios are %g (position) and %g (orientation), expected "
                   "> 1\n",
                   closest->sigma, closest->ratio_position,
                   closest->ratio_orientation);
      ok = false;
    }
    std::printf(
        "--check: %s (ratios linear / SD-WLS at sigma = %g: position %.2f, "
        "orientation %.2f)\n",
        ok ? "passed" : "FAILED", closest->sigma, closest->ratio_position,
        closest->ratio_orientation);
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
    rangepose::examples::PrintHelp("monte_carlo", kUsage, __FILE__);
    return 0;
  }
  return Run();
}
