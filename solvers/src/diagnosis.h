// rangepose internal, pipeline stage "diagnosis" (docs/pipeline.md#statuses):
// the refined minima's uncertainty, and the status it implies: ok;
// kAmbiguous when another minimum passes the likelihood-ratio test;
// kUnobservable when the best minimum, or a reported alternative, has
// information too weak to determine the pose.
#ifndef RANGEPOSE_SOLVERS_SRC_DIAGNOSIS_H_
#define RANGEPOSE_SOLVERS_SRC_DIAGNOSIS_H_

#include <vector>

#include "rangepose/solvers/estimator.h"
#include "refinement_problem.h"

namespace rangepose {
namespace internal {

// chi2_3^-1(ambiguity_probability): 2 dJ below this is a minimum the data
// cannot reject; 0 when the test is off. A bisection of some microseconds:
// compute it once per run.
double AmbiguityThreshold(const EstimatorOptions& options);

// Fills result->minima (the best first, then every alternative outside the
// best one's 3-sigma region, each with its covariance), the best minimum's
// covariance and information eigenvalues, and result->status. `solutions`
// are the refinement's, best first and non-empty; `problem` the one they
// minimise; `ambiguity_threshold` is AmbiguityThreshold(options).
void Diagnose(const EstimationProblem& problem, const EstimatorOptions& options,
              const std::vector<RefinementSolution>& solutions,
              double ambiguity_threshold, EstimateResult* result);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_DIAGNOSIS_H_
