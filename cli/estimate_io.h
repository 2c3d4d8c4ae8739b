// rangepose: between the CLI's parsed input (json_io.h) and the Ceres
// pipeline rangepose::Estimate() (solvers/estimator.h).
//
// ToEstimationProblem decides how the optional odometry fields are used:
//   - no "odom1_cov" / "odom2_cov" on any measurement: the positions u, v
//     (taken from "pose1" / "pose2" when those are given) are treated as
//     exact, the headings are not used, and there are no odometry blocks;
//   - any "odomK_cov" given: the odometry of both robots is used. Every
//     measurement then needs "pose1" and "pose2", and every measurement after
//     the first needs "odom1_cov" and "odom2_cov", positive definite (the
//     refinement whitens each increment by its inverse Cholesky factor; give
//     a small variance to a component known almost exactly). Anything less
//     is kInvalidArgument naming the field and the measurement index.
//
// EstimateReport turns an EstimateResult into the Report that ReportJson
// writes, with the stage names Estimate gives, in order: "outlier_rejection"
// (when it ran), "sdwls" and/or "heading_grid", or "linear", then
// "sdwls_relinearized" with odometry, then "refine" (docs/format.md,
// "Stages").
//
// Nothing here throws or aborts.
#ifndef RANGEPOSE_CLI_ESTIMATE_IO_H_
#define RANGEPOSE_CLI_ESTIMATE_IO_H_

#include "json_io.h"
#include "rangepose/core/status.h"
#include "rangepose/solvers/estimator.h"

namespace rangepose {
namespace cli {

// Fills *out (reset first) from a problem that ParseProblemJson accepted.
// On failure returns kInvalidArgument and resets *out.
Status ToEstimationProblem(const Problem& problem, EstimationProblem* out);

// The stages, covariance, minima, outliers and status of `result` (ok,
// ambiguous or unobservable; any other status is copied and ReportJson will
// refuse it). Per stage: "seconds"; SD-WLS stages their stationary points
// as candidates (lowest cost first); "linear" its pose as the single
// candidate; "outlier_rejection" and "heading_grid" no candidates; "refine"
// no candidates but "termination" (Ceres' termination type, e.g.
// "CONVERGENCE") and "iterations".
Report EstimateReport(const EstimateResult& result, int num_measurements);

// The flags that tune --refine=ceres (defaults: the flags' defaults).
struct RefineOptions {
  RobustLossType loss = RobustLossType::kNone;
  double loss_scale = 2.0;
  bool compute_covariance = true;
  bool second_pass = true;
  bool outlier_rejection = true;
};

// The estimator options of --refine=ceres with `initializer`.
EstimatorOptions ToEstimatorOptions(InitializerType initializer,
                                    const RefineOptions& refine);

// Whether the CLI writes `result` as a report: ok, or ambiguous or
// unobservable once at least one stage ran (any other status is an error).
bool IsReportable(const EstimateResult& result);

}  // namespace cli
}  // namespace rangepose

#endif  // RANGEPOSE_CLI_ESTIMATE_IO_H_
