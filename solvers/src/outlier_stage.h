// rangepose internal, pipeline stage "outlier rejection"
// (docs/pipeline.md#outlier-rejection): gross range outliers (e.g. NLOS)
// found by RANSAC over minimal three-range solutions
// (globalinit/outlier_rejection.h), before pass 1.
//
// Without odometry the rejected ranges are dropped and the refinement uses a
// robust loss against any that were missed. With odometry the positions are
// dead-reckoned and drift, so the ranges are judged window by window (see
// RejectOutliersAlongChains); a rejected range keeps its place in the pose
// chains with weight 1e-6 and may be readmitted later (readmission.h).
#ifndef RANGEPOSE_SOLVERS_SRC_OUTLIER_STAGE_H_
#define RANGEPOSE_SOLVERS_SRC_OUTLIER_STAGE_H_

#include <memory>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/globalinit/outlier_rejection.h"
#include "rangepose/solvers/estimator.h"
#include "readmission.h"

namespace rangepose {
namespace internal {

// Whether the stage runs: enabled, enough measurements, independent ranges.
bool OutlierStageApplies(const EstimationProblem& problem,
                         const EstimatorOptions& options);

struct OutlierStageOutcome {
  // Not ok: the stage found no consensus (its message says why).
  Status status;
  // False when no triple of ranges has a real minimal solution: degenerate
  // motion rather than outliers; the pipeline goes on without the stage and
  // its own checks say what is wrong.
  bool ran = false;
  EstimateStage stage;        // "outlier_rejection"
  std::vector<int> outliers;  // rejected, ascending
  // The problem the pipeline goes on with, when it differs from the input:
  // the inliers (without odometry), or every range with independent sigmas
  // and the rejected ones inflated (with odometry).
  std::unique_ptr<EstimationProblem> problem;
  // The refinement should bound the ranges' influence with a robust loss
  // (Huber at loss_scale, unless the caller named one).
  bool needs_robust_loss = false;
  // With odometry: the rejected ranges, up for readmission.
  std::unique_ptr<Readmission> readmission;
};

OutlierStageOutcome RunOutlierStage(const EstimationProblem& problem,
                                    const EstimatorOptions& options);

// With odometry the positions u_i, v_i are dead-reckoned, and over a long
// run they drift far beyond the range noise. So the ranges are judged in
// windows of tunables::kOutlierWindow consecutive measurements, each in the
// robots' frames at the window's first measurement: there the dead-reckoned
// positions are precise, and the window's own relative pose absorbs the
// drift before it. Each range is judged against sigma_eff,i^2 = sigma_i^2 +
// lmax(P_u,i) + lmax(P_v,i), the most that the position covariances
// (propagated from the window's first pose, odometry.h) can add along any
// range direction. O(N). The result's pose is the first window's.
// `unjudged_windows`: windows without a consensus, whose ranges all stay.
OutlierRejectionResult RejectOutliersAlongChains(
    const OdometryData& odometry,
    const std::vector<RangeMeasurement>& measurements,
    const OutlierRejectionOptions& options, int* unjudged_windows);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_OUTLIER_STAGE_H_
