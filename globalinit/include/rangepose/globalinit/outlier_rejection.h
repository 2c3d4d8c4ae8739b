// rangepose: outlier rejection for range measurements, RANSAC over the
// solutions of the minimal problem (Trawny & Roumeliotis, ICRA 2010, Sec. V,
// footnote 2), scored with MSAC and refined with SD-WLS (eq. 13).
//
// Algorithm:
//  1. Hypotheses: random triples of measurements (a deterministic generator
//     seeded by `seed`), each solved exactly by SolveThreeRanges
//     (three_range_solver.h): up to 6 poses per triple. Triples whose
//     geometry is degenerate for the solver are skipped.
//  2. Scoring (MSAC, Torr & Zisserman 2000): every pose is scored against all
//     N ranges with the whitened residual of the maximum-likelihood cost (5),
//       r_i = (z_i - |p + C v_i - u_i|) / sigma_i   (> 0: range too long),
//     cost = sum_i min(r_i^2, T), T = the chi-square (1 dof) quantile of
//     `inlier_probability`; the lowest cost wins. Sampling stops adaptively
//     once a triple of inliers has been drawn with probability `confidence`,
//     judged by the best hypothesis's inlier count.
//  3. Refinement: SD-WLS (SolveSdWls, eq. 13) on the best hypothesis's
//     inliers; its local minimum with the lowest MSAC cost re-classifies all
//     N ranges (inlier: r_i^2 <= T); repeated until the inlier set is stable
//     (at most `max_refits` times). Optionally Gauss-Newton on cost (5)
//     instead (`refit`).
// The classification is never allowed to leave fewer than
// max(min_inliers, ceil(min_inlier_fraction * N)) inliers: when no
// hypothesis has that much support the data are reported as inconsistent.
// Deterministic: the same input and options give the same result on every
// run and platform.
//
// NLOS: non-line-of-sight ranges are too long (r_i > 0). The default test is
// symmetric, which also catches outliers of either sign (a wrong association,
// an odometry glitch); `nlos_aware_scoring` additionally makes a range that
// is too short count fully against a hypothesis when scoring (see the
// option; the classification stays symmetric).
//
// Usage:
//   rangepose::OutlierRejectionOptions options;  // defaults: see below
//   rangepose::OutlierRejectionResult r =
//       rangepose::RejectOutliers(measurements, options);
//   if (r.status.ok()) { keep measurements[i] for i in r.inliers; }
//   else if (r.inconsistent) { no consensus: too many outliers }
#ifndef RANGEPOSE_GLOBALINIT_OUTLIER_REJECTION_H_
#define RANGEPOSE_GLOBALINIT_OUTLIER_REJECTION_H_

#include <cstdint>
#include <string>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"
#include "rangepose/globalinit/sdwls_solver.h"

namespace rangepose {

// How the pose is re-estimated from the inliers before re-classifying.
enum class OutlierRefit {
  // The global minimum of the SD-WLS cost (13) on the inliers (no starting
  // point needed; beyond building the 8 x 8 data matrix, O(N), its cost does
  // not depend on N).
  kSdWls,
  // Gauss-Newton on the maximum-likelihood cost (5) over the inliers from
  // the current pose (at most 10 steps of O(N); the hypothesis fits three
  // inliers exactly, so it starts close).
  kGaussNewton,
};

struct OutlierRejectionOptions {
  // Run the stage; when false every measurement is an inlier. Default true.
  bool enabled = true;
  // With fewer measurements the stage is skipped (every measurement an
  // inlier, `ran` false). Default 8: with N ranges of which k are outliers,
  // an all-inlier triple is supported by N - k ranges and a triple with an
  // outlier by about 3, so N - k must clearly exceed 3 + the noise's chance
  // fits; at 20-40 % outliers that needs N of about 8 (N = 8 keeps 5-6
  // inliers, >= min_inliers). Must be >= 4.
  int min_measurements = 8;
  // Probability that a clean range passes the test: |r_i| <=
  // sqrt(chi2_1^-1(p)) sigmas. Default 0.999 (3.29 sigma): nominally 0.1 %
  // of clean ranges are rejected (somewhat more in practice, since the
  // fitted pose adds to the residuals). In (0, 1).
  double inlier_probability = 0.999;
  // Adaptive stopping: stop once the probability of having drawn at least
  // one all-inlier triple, given the best hypothesis's inlier fraction, is
  // at least this. Default 0.9999. In (0, 1).
  double confidence = 0.9999;
  // Triples drawn at least / at most (degenerate ones included). Defaults 0
  // and 1000. min_iterations >= 0, max_iterations >= max(1, min_iterations).
  int min_iterations = 0;
  int max_iterations = 1000;
  // Seed of the triple sampler (SplitMix64). Default 1.
  uint64_t seed = 1;
  // Effective range standard deviations used instead of the measurements'
  // sigmas, e.g. inflated by the odometry position uncertainty projected on
  // the range direction: sigma_eff,i^2 = sigma_i^2 + g_i^T P_i g_i. Empty
  // (the default) or one finite value > 0 per measurement, metres.
  std::vector<double> effective_sigmas;
  // When scoring hypotheses, a range shorter than predicted (r_i < 0) is not
  // truncated: its full r_i^2 counts, since NLOS only lengthens ranges.
  // Default false (symmetric MSAC): it relies on the NLOS model holding for
  // every outlier (examples/outlier_evaluation.cc compares the two).
  bool nlos_aware_scoring = false;
  // Fewest inliers accepted, also as a fraction of N (the larger of the two
  // counts). Defaults 5 (two ranges beyond any triple confirm it) and 0.5 (a
  // consensus of at least half the ranges). min_inliers >= 4, fraction in
  // [0, 1].
  int min_inliers = 5;
  double min_inlier_fraction = 0.5;
  // Refit and re-classification rounds. Default 3; 0 keeps the best
  // minimal hypothesis's classification.
  int max_refits = 3;
  // The refit method. Default kSdWls.
  OutlierRefit refit = OutlierRefit::kSdWls;
  // Options of the SD-WLS refits.
  SdWlsOptions sdwls;

  bool IsValid(std::string* error) const;
};

struct OutlierRejectionResult {
  // ok when the classification below is valid (also when the stage was
  // skipped). kInvalidArgument for bad input or options; kUnobservable with
  // `inconsistent` set when no hypothesis reached the minimum support.
  Status status;
  // The stage ran (enabled and N >= min_measurements).
  bool ran = false;
  // No hypothesis had max(min_inliers, ceil(min_inlier_fraction * N))
  // inliers: the ranges do not agree on a pose.
  bool inconsistent = false;
  // Measurement indices, ascending; together they are 0..N-1. When the
  // stage did not run, every index is an inlier.
  std::vector<int> inliers;
  std::vector<int> outliers;
  // The best minimal-solver hypothesis, and the pose the final
  // classification was made at (the last refit; the hypothesis when there
  // was no refit). Valid when `ran` and status ok.
  Pose2 hypothesis;
  Pose2 pose;
  // Whitened residuals r_i = (z_i - |p + C v_i - u_i|) / sigma_i at `pose`
  // (positive: range too long), one per measurement, when `ran`.
  std::vector<double> whitened_residuals;
  // The inlier bound on |r_i| in sigmas: sqrt(chi2_1^-1(inlier_probability)).
  double threshold = 0.0;
  int hypotheses_tried = 0;    // triples drawn (degenerate ones included).
  int degenerate_subsets = 0;  // triples the minimal solver rejected.
  int poses_scored = 0;        // minimal solutions scored.
  int refits = 0;              // refit rounds attempted.
  double seconds = 0.0;        // wall time of the call.
};

// The two-sided standard normal quantile: q with P(|n| <= q) = probability
// for n ~ N(0, 1), so that q^2 is the chi-square (1 dof) quantile. E.g.
// 0.999 -> 3.2905, 0.9973 -> 3.0. Returns NaN outside (0, 1).
double InlierThresholdSigmas(double probability);

// Classifies every measurement as inlier or outlier (see the top of the
// file). Validates the measurements (N >= 3, finite, range > 0; sigma > 0
// unless effective_sigmas is given) and the options.
OutlierRejectionResult RejectOutliers(
    const std::vector<RangeMeasurement>& measurements,
    const OutlierRejectionOptions& options = OutlierRejectionOptions());

}  // namespace rangepose

#endif  // RANGEPOSE_GLOBALINIT_OUTLIER_REJECTION_H_
