#include "range_noise.h"

#include <algorithm>
#include <cmath>

#include "rangepose/core/angle.h"

namespace rangepose {
namespace internal {

double RangeVariance(const EstimationProblem& problem, size_t i) {
  const Eigen::Index k = static_cast<Eigen::Index>(i);
  return problem.range_covariance.has_value()
             ? (*problem.range_covariance)(k, k)
             : problem.measurements[i].sigma * problem.measurements[i].sigma;
}

std::vector<double> RangeVariances(const EstimationProblem& problem) {
  std::vector<double> variances(problem.measurements.size());
  for (size_t i = 0; i < variances.size(); ++i) {
    variances[i] = RangeVariance(problem, i);
  }
  return variances;
}

std::vector<double> RangeSigmas(const EstimationProblem& problem) {
  std::vector<double> sigmas(problem.measurements.size());
  for (size_t i = 0; i < sigmas.size(); ++i) {
    sigmas[i] = problem.range_covariance.has_value()
                    ? std::sqrt(RangeVariance(problem, i))
                    : problem.measurements[i].sigma;
  }
  return sigmas;
}

bool IsDiagonal(const Eigen::MatrixXd& covariance) {
  return (covariance - Eigen::MatrixXd(covariance.diagonal().asDiagonal()))
             .cwiseAbs()
             .maxCoeff() == 0.0;
}

EstimationProblem WithIndependentRanges(const EstimationProblem& problem) {
  EstimationProblem independent = problem;
  if (!problem.range_covariance.has_value()) return independent;
  const std::vector<double> sigmas = RangeSigmas(problem);
  for (size_t i = 0; i < sigmas.size(); ++i) {
    independent.measurements[i].sigma = sigmas[i];
  }
  independent.range_covariance.reset();
  return independent;
}

double LengthScale(const std::vector<RangeMeasurement>& measurements) {
  double sum = 0.0;
  for (const RangeMeasurement& m : measurements) sum += m.range * m.range;
  return std::sqrt(sum / std::max<size_t>(measurements.size(), 1));
}

double PoseDistance(const Pose2& a, const Pose2& b, double length) {
  return std::hypot(a.x - b.x, a.y - b.y) / length +
         std::abs(WrapAngle(a.theta - b.theta));
}

}  // namespace internal
}  // namespace rangepose
