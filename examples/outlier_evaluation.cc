// rangepose example: the outlier rejection stage in the seed paper's
// simulation setting (Trawny & Roumeliotis, ICRA 2010, Sec. V; RANSAC over
// minimal solutions, footnote 2), against the issue-5 target: "the estimate
// is within 3 sigma of the outlier-free estimate in at least 99 % of 1000
// trials (20 % outliers), at least 90 % (40 %)".
//
// Each trial (seed TrialSeed(--seed, k)): the random-walk instance of the
// tests (rangepose/testing/instances.h: robot-to-robot distances 1-2 m,
// robot 1 moving 3-6 m between measurements), N = --num_measurements ranges
// with noise sigma = --sigma.
//   clean:     rangepose::Estimate on the uncorrupted ranges (SD-WLS, Ceres
//              refinement of cost (5), covariance P from ceres::Covariance),
//              with Estimate's own outlier rejection off (as in every path
//              below except "pipeline": each does what it says).
//   corrupted: a fraction of the ranges gets an NLOS error z_i += e_i, e_i
//              uniform in [--min_error, --max_error] (default +0.5..+3 m;
//              rangepose/testing/outlier_instances.h), then
//              rangepose::RejectOutliers, then Estimate on the inliers only
//              with a Huber loss of scale --loss_scale (2 sigma).
//   baseline:  Estimate on all corrupted ranges with the same Huber loss and
//              no rejection (what the stage buys).
//   oracle:    Estimate with the same loss on exactly the uncorrupted ranges
//              (a perfect rejection): how far dropping the corrupted ranges
//              alone moves the estimate, whatever the stage does.
//   pipeline:  Estimate on all corrupted ranges with its built-in outlier
//              rejection (EstimatorOptions::outlier_rejection set to the
//              options below, loss left to the pipeline).
// "Within 3 sigma": d = corrupted - clean (heading wrapped),
//   Mahalanobis: d^T P^-1 d <= 14.16 (the chi-square 3-dof quantile of
//                0.9973, the 3-sigma probability of one dimension);
//   per axis:    |d_j| <= 3 sqrt(P_jj) for x, y and theta.
// A trial where the stage reports inconsistent data, or an estimate fails
// (e.g. "ambiguous" with few inliers), counts as not within; a trial whose
// clean estimate fails is skipped (both are counted in the output). Detection:
// TPR = corrupted ranges flagged / all corrupted, FPR = clean ranges flagged /
// all clean. Time: the outlier stage's wall time
// (OutlierRejectionResult::seconds) and thread CPU time.
//
//   build/bin/outlier_evaluation                  # 1000 trials, 0/20/40 %
//   build/bin/outlier_evaluation --inlier_probability=0.9999 --nlos_aware
//   build/bin/outlier_evaluation --trials=100 --check     # the CI mode
//
// Exit status: 0 ok; 1 no trial could be evaluated (or, with --check, a
// target was missed); 2 bad command line.
#include <gflags/gflags.h>
#include <time.h>

#include <Eigen/Core>
#include <Eigen/LU>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "example_flags.h"
#include "example_output.h"
#include "rangepose/core/types.h"
#include "rangepose/globalinit/outlier_rejection.h"
#include "rangepose/solvers/estimator.h"
#include "rangepose/testing/instances.h"
#include "rangepose/testing/outlier_instances.h"

DEFINE_int32(trials, 1000, "Number of trials (each at every fraction).");
DEFINE_uint64(seed, 1,
              "Base seed; trial k uses TrialSeed(seed, k) for the instance "
              "and the NLOS corruption.");
DEFINE_int32(num_measurements, 20, "Ranges per trial, N (>= 4).");
DEFINE_double(sigma, 0.05, "Range noise standard deviation, m.");
DEFINE_string(fractions, "0,0.2,0.4",
              "Comma-separated fractions of NLOS ranges, each in [0, 1).");
DEFINE_double(min_error, 0.5, "Smallest NLOS error added to a range, m.");
DEFINE_double(max_error, 3.0, "Largest NLOS error added to a range, m.");
DEFINE_double(inlier_probability, 0.999,
              "OutlierRejectionOptions::inlier_probability (chi-square 1 "
              "dof on the whitened range residual).");
DEFINE_double(confidence, 0.9999, "OutlierRejectionOptions::confidence.");
DEFINE_bool(nlos_aware, false,
            "OutlierRejectionOptions::nlos_aware_scoring (ranges too short "
            "count fully against a hypothesis).");
DEFINE_string(refit, "sdwls",
              "OutlierRejectionOptions::refit: sdwls or gauss_newton.");
DEFINE_int32(min_measurements, 8, "OutlierRejectionOptions::min_measurements.");
DEFINE_string(loss, "huber",
              "Robust loss of the estimate on the inliers: none, huber or "
              "cauchy.");
DEFINE_double(loss_scale, 2.0, "Loss scale, in sigmas.");
DEFINE_bool(baseline, true,
            "Also estimate from all corrupted ranges with the robust loss "
            "and no rejection, and from exactly the uncorrupted ranges (the "
            "oracle).");
DEFINE_bool(pipeline, true,
            "Also run rangepose::Estimate with its built-in outlier "
            "rejection (the options above) on the corrupted ranges.");
DEFINE_int32(threads, 1,
             "Worker threads (timings are cleanest with 1; the other numbers "
             "do not depend on it).");
DEFINE_bool(check, false,
            "Exit with status 1 unless the within-3-sigma (Mahalanobis) "
            "fraction is >= 99 % at fractions <= 0.2 and >= 90 % at "
            "fractions <= 0.4.");

namespace {

using rangepose::Pose2;
using rangepose::RangeMeasurement;

constexpr const char* kUsage =
    R"(the outlier rejection stage (RANSAC over three-range minimal solutions,
MSAC, SD-WLS refit) on the seed paper's simulation setting with NLOS ranges.

Usage: outlier_evaluation [--trials=T] [--fractions=F1,F2,...] [--seed=S]
           [--inlier_probability=P] [--nlos_aware] [--refit=sdwls|gauss_newton]
           [--loss=huber|cauchy|none] [--check]

Per fraction it prints: the share of trials whose estimate (RejectOutliers,
then Estimate on the inliers with a robust loss) is within 3 sigma of the
outlier-free estimate (Mahalanobis d^T P^-1 d <= 14.16 and per axis), the
same (Mahalanobis) for Estimate with its built-in rejection (pipe3s), for a
perfect rejection (oracle3s) and for the baseline without rejection (base3s,
base-axis), the detection rates TPR and FPR, the
share of trials with every outlier found, the number of trials reported
inconsistent, and the median and 90 % wall and CPU times (microseconds) and
the mean number of triples of the outlier stage.

Exit status: 0 ok; 1 no trial could be evaluated (or, with --check, a target
was missed); 2 bad command line.)";

bool ParseFractions(const std::string& text, std::vector<double>* fractions) {
  fractions->clear();
  std::stringstream stream(text);
  std::string item;
  while (std::getline(stream, item, ',')) {
    const char* begin = item.c_str();
    char* end = nullptr;
    errno = 0;
    const double value = std::strtod(begin, &end);
    if (item.empty() || end == begin || *end != '\0' || errno != 0 ||
        !(value >= 0.0 && value < 1.0)) {
      std::fprintf(stderr,
                   "--fractions: \"%s\" is not a number in [0, 1) (expected "
                   "a comma list such as 0,0.2,0.4)\n",
                   item.c_str());
      return false;
    }
    fractions->push_back(value);
  }
  if (fractions->empty()) {
    std::fprintf(stderr, "--fractions: empty list\n");
    return false;
  }
  return true;
}

double ThreadCpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

// The outcome of one trial at one fraction.
struct Outcome {
  bool clean_ok = false;
  bool rejection_ok = false;  // RejectOutliers ok (not inconsistent).
  bool inconsistent = false;
  bool estimate_ok = false;
  bool within_mahalanobis = false;
  bool within_axes = false;
  bool baseline_ok = false;
  bool baseline_within_mahalanobis = false;
  bool baseline_within_axes = false;
  bool oracle_within_mahalanobis = false;
  bool pipeline_within_mahalanobis = false;
  bool pipeline_failed = false;
  int corrupted = 0, detected = 0, clean = 0, false_rejections = 0;
  double wall_seconds = 0.0, cpu_seconds = 0.0;
  int hypotheses = 0;
  std::string failure;  // why an estimate failed (empty when none did).
};

// d^T P^-1 d <= 14.16 and |d_j| <= 3 sqrt(P_jj).
void Compare(const Pose2& estimate, const rangepose::EstimateResult& clean,
             bool* mahalanobis, bool* axes) {
  const Eigen::Vector3d d(
      estimate.x - clean.pose.x, estimate.y - clean.pose.y,
      rangepose::WrapAngle(estimate.theta - clean.pose.theta));
  const double m2 = d.dot(clean.covariance.fullPivLu().solve(d));
  *mahalanobis = std::isfinite(m2) && m2 <= 14.16;
  *axes = true;
  for (int j = 0; j < 3; ++j) {
    if (!(std::abs(d(j)) <= 3.0 * std::sqrt(clean.covariance(j, j)))) {
      *axes = false;
    }
  }
}

rangepose::EstimationProblem Problem(std::vector<RangeMeasurement> ms) {
  rangepose::EstimationProblem problem;
  problem.measurements = std::move(ms);
  return problem;
}

int Run() {
  std::vector<double> fractions;
  if (!ParseFractions(FLAGS_fractions, &fractions)) return 2;
  if (FLAGS_trials < 1 || FLAGS_num_measurements < 4 || !(FLAGS_sigma > 0.0) ||
      !(FLAGS_min_error <= FLAGS_max_error) || FLAGS_threads < 1 ||
      FLAGS_threads > 256 || !(FLAGS_loss_scale > 0.0)) {
    std::fprintf(stderr,
                 "bad flags: need --trials >= 1, --num_measurements >= 4, "
                 "--sigma > 0, --min_error <= --max_error, --threads in "
                 "1-256, --loss_scale > 0\n");
    return 2;
  }
  rangepose::OutlierRejectionOptions rejection;
  rejection.inlier_probability = FLAGS_inlier_probability;
  rejection.confidence = FLAGS_confidence;
  rejection.nlos_aware_scoring = FLAGS_nlos_aware;
  rejection.min_measurements = FLAGS_min_measurements;
  if (FLAGS_refit == "gauss_newton") {
    rejection.refit = rangepose::OutlierRefit::kGaussNewton;
  } else if (FLAGS_refit != "sdwls") {
    std::fprintf(stderr, "--refit: \"%s\": expected sdwls or gauss_newton\n",
                 FLAGS_refit.c_str());
    return 2;
  }
  std::string error;
  if (!rejection.IsValid(&error)) {
    std::fprintf(stderr, "bad outlier options: %s\n", error.c_str());
    return 2;
  }
  rangepose::EstimatorOptions robust;
  if (FLAGS_loss == "huber") {
    robust.loss = rangepose::RobustLossType::kHuber;
  } else if (FLAGS_loss == "cauchy") {
    robust.loss = rangepose::RobustLossType::kCauchy;
  } else if (FLAGS_loss == "none") {
    robust.loss = rangepose::RobustLossType::kNone;
  } else {
    std::fprintf(stderr, "--loss: \"%s\": expected none, huber or cauchy\n",
                 FLAGS_loss.c_str());
    return 2;
  }
  robust.loss_scale = FLAGS_loss_scale;
  robust.outlier_rejection.enabled = false;  // done explicitly below.
  rangepose::EstimatorOptions plain;
  plain.outlier_rejection.enabled = false;
  rangepose::EstimatorOptions pipeline;
  pipeline.outlier_rejection = rejection;
  pipeline.loss_scale = FLAGS_loss_scale;
  // The baseline always uses a robust loss (Huber unless --loss=cauchy).
  rangepose::EstimatorOptions baseline = robust;
  if (baseline.loss == rangepose::RobustLossType::kNone) {
    baseline.loss = rangepose::RobustLossType::kHuber;
  }

  const int nf = static_cast<int>(fractions.size());
  const int n = FLAGS_num_measurements;
  std::vector<Outcome> outcomes(static_cast<size_t>(FLAGS_trials) * nf);
  rangepose::examples::RunInParallel(
      FLAGS_trials, FLAGS_threads, true, "trials", [&](size_t k) {
        const uint64_t seed =
            rangepose::examples::TrialSeed(FLAGS_seed, static_cast<int>(k));
        rangepose::testing::InstanceOptions opt;
        opt.num_measurements = n;
        opt.sigma = FLAGS_sigma;
        const rangepose::testing::Instance inst =
            rangepose::testing::GenerateInstance(opt, seed);
        const rangepose::EstimateResult clean =
            rangepose::Estimate(Problem(inst.measurements), plain);
        const bool clean_ok = clean.status.ok() && clean.has_covariance;
        for (int f = 0; f < nf; ++f) {
          Outcome& o = outcomes[k * nf + f];
          o.clean_ok = clean_ok;
          if (!clean_ok) continue;
          std::vector<RangeMeasurement> ms = inst.measurements;
          rangepose::testing::NlosOptions nlos;
          nlos.fraction = fractions[f];
          nlos.min_error = FLAGS_min_error;
          nlos.max_error = FLAGS_max_error;
          const std::vector<int> bad =
              rangepose::testing::AddNlosOutliers(&ms, nlos, seed);
          const double cpu0 = ThreadCpuSeconds();
          const rangepose::OutlierRejectionResult r =
              rangepose::RejectOutliers(ms, rejection);
          o.cpu_seconds = ThreadCpuSeconds() - cpu0;
          o.wall_seconds = r.seconds;
          o.hypotheses = r.hypotheses_tried;
          o.inconsistent = r.inconsistent;
          o.rejection_ok = r.status.ok();
          if (o.rejection_ok) {
            std::vector<bool> flagged(n, false), corrupted(n, false);
            for (int i : r.outliers) flagged[i] = true;
            for (int i : bad) corrupted[i] = true;
            for (int i = 0; i < n; ++i) {
              if (corrupted[i]) {
                ++o.corrupted;
                if (flagged[i]) ++o.detected;
              } else {
                ++o.clean;
                if (flagged[i]) ++o.false_rejections;
              }
            }
            std::vector<RangeMeasurement> inliers;
            for (int i : r.inliers) inliers.push_back(ms[i]);
            const rangepose::EstimateResult e =
                rangepose::Estimate(Problem(inliers), robust);
            o.estimate_ok = e.status.ok();
            if (!o.estimate_ok) {
              o.failure = "estimate on " + std::to_string(inliers.size()) +
                          " inliers: " + e.status.ToString();
            }
            if (o.estimate_ok) {
              Compare(e.pose, clean, &o.within_mahalanobis, &o.within_axes);
            }
          }
          if (FLAGS_pipeline) {
            const rangepose::EstimateResult p =
                rangepose::Estimate(Problem(ms), pipeline);
            o.pipeline_failed = !p.status.ok();
            bool axes = false;
            if (p.status.ok()) {
              Compare(p.pose, clean, &o.pipeline_within_mahalanobis, &axes);
            }
          }
          if (FLAGS_baseline) {
            std::vector<RangeMeasurement> uncorrupted;
            size_t next_bad = 0;
            for (int i = 0; i < n; ++i) {
              if (next_bad < bad.size() && bad[next_bad] == i) {
                ++next_bad;
              } else {
                uncorrupted.push_back(ms[i]);
              }
            }
            const rangepose::EstimateResult oracle =
                rangepose::Estimate(Problem(uncorrupted), robust);
            bool oracle_axes = false;
            if (oracle.status.ok()) {
              Compare(oracle.pose, clean, &o.oracle_within_mahalanobis,
                      &oracle_axes);
            }
            const rangepose::EstimateResult b =
                rangepose::Estimate(Problem(ms), baseline);
            o.baseline_ok = b.status.ok();
            if (o.baseline_ok) {
              Compare(b.pose, clean, &o.baseline_within_mahalanobis,
                      &o.baseline_within_axes);
            }
          }
        }
      });

  std::printf(
      "outlier_evaluation: %d trials, N = %d, sigma = %g m, NLOS +%g..+%g m; "
      "inlier_probability %g (|r| <= %.3f sigma), confidence %g, refit %s, "
      "nlos_aware %s; estimate on inliers with loss %s (scale %g)\n",
      FLAGS_trials, n, FLAGS_sigma, FLAGS_min_error, FLAGS_max_error,
      FLAGS_inlier_probability,
      rangepose::InlierThresholdSigmas(FLAGS_inlier_probability),
      FLAGS_confidence, FLAGS_refit.c_str(), FLAGS_nlos_aware ? "on" : "off",
      FLAGS_loss.c_str(), FLAGS_loss_scale);
  std::printf(
      "%8s %7s %9s %9s %9s %9s %9s %9s %8s %9s %9s %6s %9s %9s %9s %9s "
      "%6s\n",
      "outliers", "trials", "within3s", "per-axis", "pipe3s", "oracle3s",
      "base3s", "base-axis", "TPR", "FPR", "allfound", "incons", "wall50us",
      "wall90us", "cpu50us", "cpu90us", "hyps");
  bool targets_met = true;
  bool any_trial = false;
  for (int f = 0; f < nf; ++f) {
    int trials = 0, within = 0, axes = 0, base = 0, base_axes = 0;
    int oracle = 0, pipe = 0, pipe_failed = 0;
    int all_found = 0, inconsistent = 0, clean_failed = 0, estimate_failed = 0;
    long corrupted = 0, detected = 0, clean = 0, false_rejections = 0;
    double hypotheses = 0.0;
    std::vector<double> wall, cpu;
    std::string first_failure;
    for (int k = 0; k < FLAGS_trials; ++k) {
      const Outcome& o = outcomes[static_cast<size_t>(k) * nf + f];
      if (!o.clean_ok) {
        ++clean_failed;
        continue;
      }
      ++trials;
      within += o.within_mahalanobis;
      axes += o.within_axes;
      base += o.baseline_within_mahalanobis;
      base_axes += o.baseline_within_axes;
      oracle += o.oracle_within_mahalanobis;
      pipe += o.pipeline_within_mahalanobis;
      pipe_failed += o.pipeline_failed;
      inconsistent += o.inconsistent;
      if (o.rejection_ok && o.detected == o.corrupted) ++all_found;
      if (o.rejection_ok && !o.estimate_ok) {
        if (estimate_failed++ == 0) {
          first_failure = "trial " + std::to_string(k) + ": " + o.failure;
        }
      }
      corrupted += o.corrupted;
      detected += o.detected;
      clean += o.clean;
      false_rejections += o.false_rejections;
      hypotheses += o.hypotheses;
      wall.push_back(1e6 * o.wall_seconds);
      cpu.push_back(1e6 * o.cpu_seconds);
    }
    any_trial = any_trial || trials > 0;
    using rangepose::examples::Percent;
    using rangepose::examples::Quantile;
    const double within_pct = Percent(within, trials);
    std::printf(
        "%7.0f%% %7d %8.1f%% %8.1f%% %8.1f%% %8.1f%% %8.1f%% %8.1f%% %8.4f "
        "%9.5f %8.1f%% %6d %9.0f %9.0f %9.0f %9.0f %6.1f\n",
        100.0 * fractions[f], trials, within_pct, Percent(axes, trials),
        FLAGS_pipeline ? Percent(pipe, trials) : NAN,
        FLAGS_baseline ? Percent(oracle, trials) : NAN,
        FLAGS_baseline ? Percent(base, trials) : NAN,
        FLAGS_baseline ? Percent(base_axes, trials) : NAN,
        corrupted > 0 ? double(detected) / corrupted : 1.0,
        clean > 0 ? double(false_rejections) / clean : 0.0,
        Percent(all_found, trials), inconsistent, Quantile(wall, 0.5),
        Quantile(wall, 0.9), Quantile(cpu, 0.5), Quantile(cpu, 0.9),
        trials > 0 ? hypotheses / trials : 0.0);
    if (clean_failed > 0) {
      std::printf("         %d trials skipped: the clean estimate failed\n",
                  clean_failed);
    }
    if (estimate_failed > 0) {
      std::printf(
          "         %d estimates on the inliers failed (not within), first: "
          "%s\n",
          estimate_failed, first_failure.c_str());
    }
    if (pipe_failed > 0) {
      std::printf("         pipeline: %d trials failed (not within)\n",
                  pipe_failed);
    }
    const double target = fractions[f] <= 0.2 + 1e-12
                              ? 99.0
                              : (fractions[f] <= 0.4 + 1e-12 ? 90.0 : 0.0);
    if (!(within_pct >= target)) targets_met = false;
  }
  if (!any_trial) {
    std::fprintf(stderr, "no trial could be evaluated\n");
    return 1;
  }
  if (FLAGS_check && !targets_met) {
    std::fprintf(stderr,
                 "--check: the within-3-sigma share is below the target "
                 "(99 %% at <= 20 %% outliers, 90 %% at <= 40 %%)\n");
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
    rangepose::examples::PrintHelp("outlier_evaluation", kUsage, __FILE__);
    return 0;
  }
  return Run();
}
