// rangepose internal: the range noise of a problem, whichever way it was
// given (a sigma per range or a covariance), and the problem's length scale.
#ifndef RANGEPOSE_SOLVERS_SRC_RANGE_NOISE_H_
#define RANGEPOSE_SOLVERS_SRC_RANGE_NOISE_H_

#include <Eigen/Core>
#include <vector>

#include "rangepose/core/types.h"
#include "rangepose/solvers/estimator.h"

namespace rangepose {
namespace internal {

// R_ii: the covariance diagonal when one is given, else sigma_i^2.
double RangeVariance(const EstimationProblem& problem, size_t i);
std::vector<double> RangeVariances(const EstimationProblem& problem);
// sqrt(R_ii) for every range.
std::vector<double> RangeSigmas(const EstimationProblem& problem);

// No off-diagonal entry (exactly zero).
bool IsDiagonal(const Eigen::MatrixXd& covariance);

// The same problem with independent ranges: a diagonal range_covariance
// becomes the measurements' sigmas. Must be diagonal (or absent).
EstimationProblem WithIndependentRanges(const EstimationProblem& problem);

// The ranges' RMS (m): the length that makes translation and heading
// comparable in the pipeline's tests.
double LengthScale(const std::vector<RangeMeasurement>& measurements);

// |translation difference| / length + |heading difference| (rad).
double PoseDistance(const Pose2& a, const Pose2& b, double length);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_RANGE_NOISE_H_
