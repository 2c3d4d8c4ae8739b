// rangepose internal, refinement step "start selection": the poses the
// Ceres refinement starts from (docs/pipeline.md).
#ifndef RANGEPOSE_SOLVERS_SRC_START_SELECTION_H_
#define RANGEPOSE_SOLVERS_SRC_START_SELECTION_H_

#include <Eigen/Core>
#include <vector>

#include "rangepose/solvers/estimator.h"

namespace rangepose {
namespace internal {

// The last stage's answer, then the local minima of every SD-WLS stage,
// latest stage first (the relinearised pass can prefer a wrong minimum when
// odometry has drifted; pass 1's are then still tried), at most
// tunables::kMaxRefinementStarts.
std::vector<Pose2> CollectStarts(const std::vector<EstimateStage>& stages);

// Without odometry and without a robust loss: the starts ranked by a cheap
// polish on (5) (PolishRangeOnlyPose), keeping the distinct polished minima
// within `ambiguity_threshold` (2 dJ) of the best, best first. The best
// tunables::kGridStarts heading-grid poses are ranked too when N <=
// tunables::kGridStartsUpTo or when the best polished minimum fits worse
// than chance: a safety net for near-degenerate instances where the
// polynomial solver's roots cluster and miss the global minimum. `stages`
// tells whether the grid seeded the run already.
std::vector<Pose2> RankRangeOnlyStarts(const EstimationProblem& problem,
                                       const EstimatorOptions& options,
                                       const std::vector<EstimateStage>& stages,
                                       const std::vector<Pose2>& starts,
                                       double ambiguity_threshold);

// Gauss-Newton on (5) with the positions fixed, from *pose, in plain Eigen
// (a few microseconds, against a Ceres solve's set-up); returns the cost.
// `whitening` is L^-1 for R = L L^T (correlated ranges), or empty.
double PolishRangeOnlyPose(const std::vector<RangeMeasurement>& measurements,
                           const Eigen::MatrixXd& whitening, Pose2* pose);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_START_SELECTION_H_
