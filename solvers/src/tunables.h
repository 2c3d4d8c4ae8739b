// rangepose internal: every fixed threshold of the estimation pipeline, in
// one place, each with what it decides. The user-facing ones are
// EstimatorOptions fields; these are the pipeline's own choices (see
// docs/pipeline.md for the stages that use them).
#ifndef RANGEPOSE_SOLVERS_SRC_TUNABLES_H_
#define RANGEPOSE_SOLVERS_SRC_TUNABLES_H_

#include <cstddef>

namespace rangepose {
namespace internal {
namespace tunables {

// --- Input checks (input_checks.cc) ---
// The odometry poses' positions must equal u, v to this, relative to
// 1 + |u| + |v|.
constexpr double kOdometryPositionTolerance = 1e-9;
// Two measurements are at the same pair of places when u and v agree to
// this, relative to the data's largest coordinate or range.
constexpr double kSamePlaceTolerance = 1e-9;

// --- Heading grid (heading_grid.cc) ---
// Headings of the grid that seeds the refinement when SD-WLS fails
// numerically, and that backs it up on small or badly fitting problems.
constexpr int kGridHeadings = 12;
// Ranges shorter than this (m) get the weight of one this long in the
// grid's linear least squares (the weight is 1 / (sigma z)).
constexpr double kGridMinRange = 1e-9;

// --- Start selection (start_selection.cc) ---
// Local minima of the SD-WLS stages to start the refinement from, at most.
constexpr int kMaxRefinementStarts = 12;
// Two starts are the same when their poses agree to this (translation in
// m plus heading in rad).
constexpr double kSameStart = 1e-9;
// Grid poses (lowest grid cost first) ranked with the SD-WLS minima ...
constexpr size_t kGridStarts = 4;
// ... always up to this many measurements, and beyond when the best
// polished SD-WLS minimum fits worse than chance: 2 J above the
// chi-square quantile at this probability with N - 3 degrees of freedom.
constexpr int kGridStartsUpTo = 20;
constexpr double kGridFitProbability = 0.999;
// Without the ambiguity test, polished starts within this relative cost
// of the best are still refined (ties).
constexpr double kPolishTieRelativeCost = 1e-6;
// Gauss-Newton iterations of the polish on (5) with fixed positions.
constexpr int kPolishIterations = 30;

// --- Refinement (refinement.cc, refinement_problem.cc) ---
// With odometry the starts are compared on the first this many
// measurements (dead reckoning is still close there).
constexpr int kFirstWindow = 64;
// With odometry and more measurements than this, DENSE_QR (the default)
// becomes SPARSE_NORMAL_CHOLESKY.
constexpr int kSparseLinearSolverAbove = 50;
// Initial Dogleg trust region radius of the whole problem with odometry,
// in Ceres' Jacobian-scaled step units (refinement_problem.cc says why).
constexpr double kFullProblemTrustRegionRadius = 100.0;
// The Ceres stopping rule on the relative pose: a step whose squared
// Mahalanobis length is below this (0.3% of a standard deviation) is
// small; two small steps in a row stop the solve.
constexpr double kSettledMahalanobis2 = 1e-5;
constexpr int kSettledSteps = 2;
// Two refined poses are the same minimum when they agree to this
// (translation over the ranges' RMS plus heading in rad).
constexpr double kSameMinimum = 1e-5;

// --- Outlier stage (outlier_stage.cc) ---
// With odometry the ranges are judged in windows of this many
// measurements (at 3 s per range, 10% NLOS over 300 ranges: 87% found
// with 64, 93% with 32, 98% with 16; longer windows give RANSAC more
// ranges and motion per window). A last window shorter than half of it is
// merged into the one before.
constexpr int kOutlierWindow = 32;
// With odometry a rejected range keeps its place in the pose chains with
// its sigma multiplied by this over the largest range sigma: weight 1e-6
// of any inlier's.
constexpr double kRejectedSigmaFactor = 1e3;

// --- Uncertainty (uncertainty.cc) ---
// Marginal information is rank deficient below this reciprocal condition
// number (translation scaled by the ranges' RMS, so the three directions
// are comparable).
constexpr double kMinReciprocalCondition = 1e-10;
// With ranges below the relative sigma floor (core/sigma_floor.h) Ceres'
// covariance may have a reciprocal condition number down to 1e-14 over the
// squared spread of sigmas below the floor, but not below this (its SVD's
// singular values are then still 30 rounding units apart).
constexpr double kMinPreciseReciprocalCondition = 1e-30;
// Above this many measurements with odometry the covariance uses Ceres'
// SPARSE_QR instead of a dense SVD of the Jacobian.
constexpr size_t kMaxDenseCovariance = 20;
// The lost direction is named "the rotation" or "the translation" when
// that part of the weakest eigenvector has at least this norm.
constexpr double kNamedDirectionShare = 0.9;

// --- Diagnosis (diagnosis.cc) ---
// Alternatives inside the best minimum's region of this probability
// (chi-square, 3 dof: the "3-sigma" region, Mahalanobis^2 < 14.16) are the
// same answer and are not reported.
constexpr double kSameAnswerSigmas = 3.0;

// --- Final readmission (estimator.cc) ---
// Rounds of readmission and re-solving after the refinement.
constexpr int kReadmissionRounds = 3;

}  // namespace tunables
}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_TUNABLES_H_
