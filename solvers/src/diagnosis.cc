#include "diagnosis.h"

#include <string>

#include "rangepose/core/angle.h"
#include "rangepose/core/format.h"
#include "rangepose/core/statistics.h"
#include "tunables.h"
#include "uncertainty.h"

namespace rangepose {
namespace internal {

double AmbiguityThreshold(const EstimatorOptions& options) {
  return options.ambiguity_probability > 0.0
             ? ChiSquareQuantile(options.ambiguity_probability, 3)
             : 0.0;
}

void Diagnose(const EstimationProblem& problem, const EstimatorOptions& options,
              const std::vector<RefinementSolution>& solutions,
              double ambiguity_threshold, EstimateResult* result) {
  const RefinementSolution& best = solutions.front();
  const Pose2 best_pose = best.blocks->RelativePose();
  const Uncertainty u = ComputeUncertainty(problem, options, best);
  result->has_covariance = u.has_covariance;
  result->covariance = u.covariance;
  result->information_eigenvalues = u.eigenvalues;
  result->minima.push_back(
      {best_pose, best.summary.final_cost, u.has_covariance, u.covariance});
  // Alternatives inside the best one's 3-sigma region are the same answer.
  static const double same_answer = ChiSquareQuantile(
      TwoSidedNormalProbability(tunables::kSameAnswerSigmas), 3);
  std::string unobservable = u.observable ? "" : u.why;
  for (size_t k = 1; k < solutions.size(); ++k) {
    const Pose2 pose = solutions[k].blocks->RelativePose();
    if (u.have_information && u.observable) {
      const Eigen::Vector3d d(pose.x - best_pose.x, pose.y - best_pose.y,
                              WrapAngle(pose.theta - best_pose.theta));
      if (d.dot(u.information * d) < same_answer) continue;
    }
    const Uncertainty alternative =
        ComputeUncertainty(problem, options, solutions[k]);
    if (!alternative.observable && unobservable.empty()) {
      unobservable =
          "at a near-optimal alternative minimum, " + alternative.why;
    }
    result->minima.push_back({pose, solutions[k].summary.final_cost,
                              alternative.has_covariance,
                              alternative.covariance});
  }
  if (!unobservable.empty()) {
    result->has_covariance = false;
    result->covariance.setZero();
    for (EstimateMinimum& m : result->minima) {
      m.has_covariance = false;
      m.covariance.setZero();
    }
    result->status = Status::Unobservable(
        "the pose is not fully observable: " + unobservable +
        "; the robots must move more (both of them, not in rigid formation) "
        "between measurements");
  } else if (result->minima.size() > 1) {
    result->status = Status::Ambiguous(
        std::to_string(result->minima.size()) +
        " local minima explain the ranges about equally well (2 dJ = " +
        FormatNumber(2.0 * (result->minima[1].cost - result->minima[0].cost),
                     3) +
        " to the next, below " + FormatNumber(ambiguity_threshold, 3) +
        ", the chi-square quantile at ambiguity_probability " +
        FormatNumber(options.ambiguity_probability, 3) +
        "); see the minima, best first, each with its covariance; more "
        "measurements or more motion will separate them");
  }
}

}  // namespace internal
}  // namespace rangepose
