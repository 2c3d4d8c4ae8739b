// rangepose internal: readmission of ranges the outlier stage rejected with
// odometry. They stay in the problem with an inflated sigma, and go back in
// with their own sigma when the refined solution fits them within the
// inlier bound: the RANSAC classification judges them at dead-reckoned
// positions, so it also rejects a few clean ranges, often the early,
// informative ones.
#ifndef RANGEPOSE_SOLVERS_SRC_READMISSION_H_
#define RANGEPOSE_SOLVERS_SRC_READMISSION_H_

#include <vector>

#include "rangepose/solvers/estimator.h"
#include "refinement_problem.h"

namespace rangepose {
namespace internal {

struct Readmission {
  std::vector<int> rejected;   // ascending indices into the measurements
  std::vector<double> sigmas;  // their own sigmas
  double bound = 0.0;          // |whitened residual| of an inlier, at most
};

// The rejected ranges that the solution in `blocks` (all N poses of both
// chains) fits within the bound, ascending; none when the chains are not
// complete.
std::vector<int> Readmitted(const EstimationProblem& problem,
                            const Readmission& readmission,
                            const Blocks& blocks);

// `problem` with the readmitted ranges' own sigmas back.
EstimationProblem WithReadmitted(const EstimationProblem& problem,
                                 const Readmission& readmission,
                                 const std::vector<int>& readmitted);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_READMISSION_H_
