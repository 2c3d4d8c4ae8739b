// rangepose internal, pipeline stage "refinement": Ceres on the maximum-
// likelihood cost (5) from every start (docs/pipeline.md#refinement).
//
//   start selection   CollectStarts, RankRangeOnlyStarts (start_selection.h)
//   windowed solves   with odometry, every start on the first
//                     tunables::kFirstWindow measurements (dead reckoning is
//                     close there); without, on all of them
//   whole problem     with odometry and more measurements: from each window
//                     solution, the chains by a Kalman smoother, then the
//                     O(N) chain Levenberg-Marquardt (chain_smoother.h), then
//                     Ceres on everything
//   readmission       ranges rejected with odometry go back in when the
//                     solution fits them (readmission.h)
#ifndef RANGEPOSE_SOLVERS_SRC_REFINEMENT_H_
#define RANGEPOSE_SOLVERS_SRC_REFINEMENT_H_

#include <memory>
#include <string>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/solvers/estimator.h"
#include "readmission.h"
#include "refinement_problem.h"

namespace rangepose {
namespace internal {

struct RefinementOutcome {
  // Not ok when a problem could not be built (kInvalidArgument) or Ceres
  // failed from every start (kSolverFailure).
  Status status;
  // Distinct minima within the ambiguity threshold of the best, best first.
  std::vector<RefinementSolution> solutions;
  int iterations = 0;  // Ceres iterations over all solves
  // With readmission: the ranges still rejected (ascending), and the problem
  // with the readmitted ranges' own sigmas, when any was readmitted.
  std::vector<int> outliers;
  std::unique_ptr<EstimationProblem> readmitted_problem;

  // The problem the solutions minimise.
  const EstimationProblem& Problem(const EstimationProblem& input) const {
    return readmitted_problem ? *readmitted_problem : input;
  }
};

// `stages`: the initialization stages (their answers and SD-WLS minima are
// the starts). `readmission` may be nullptr. `ambiguity_threshold`: 2 dJ
// below which another minimum is kept (0: exact ties only).
RefinementOutcome Refine(const EstimationProblem& problem,
                         const EstimatorOptions& options,
                         const std::vector<EstimateStage>& stages,
                         const Readmission* readmission,
                         double ambiguity_threshold);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_REFINEMENT_H_
