// rangepose internal, pipeline stage "uncertainty": the marginal covariance
// and information of the relative pose at a refined minimum, and whether
// they determine it (docs/pipeline.md#uncertainty).
#ifndef RANGEPOSE_SOLVERS_SRC_UNCERTAINTY_H_
#define RANGEPOSE_SOLVERS_SRC_UNCERTAINTY_H_

#include <Eigen/Core>
#include <string>

#include "rangepose/solvers/estimator.h"
#include "refinement_problem.h"

namespace rangepose {
namespace internal {

struct Uncertainty {
  bool has_covariance = false;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // (x, y, theta)
  bool have_information = false;
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero();
  // Of the information of robot 2's mean position and the heading, with
  // translation scaled by the ranges' RMS; ascending.
  Eigen::Vector3d eigenvalues = Eigen::Vector3d::Zero();
  bool observable = true;
  std::string why;  // when not observable: the lost direction
};

// Covariance from ceres::Covariance (when options.compute_covariance); the
// observability check uses its inverse, the marginal information. When
// there is no covariance (switched off, or Ceres finds the Jacobian rank
// deficient) the marginal information comes from the sparse Jacobian
// instead (O(N) over the chains). The checks work in the coordinates of
// robot 2's mean position, so frame origins far from the data do not
// distort them. Unobservable when the information is rank deficient, or
// wider than options.max_standard_deviation along some direction; there is
// then no covariance.
Uncertainty ComputeUncertainty(const EstimationProblem& problem,
                               const EstimatorOptions& options,
                               const RefinementSolution& solution);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_UNCERTAINTY_H_
