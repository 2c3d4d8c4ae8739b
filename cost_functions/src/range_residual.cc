#include "rangepose/cost_functions/range_residual.h"

#include <ceres/autodiff_cost_function.h>

#include "check.h"
#include "rangepose/core/range_model.h"

namespace rangepose {
namespace {

// dr/d(x, y, phi) of the relative pose: n^T [I, J C v] (range_model.h).
inline void RelativePoseJacobian(const RangeResidualTerms& t,
                                 double* jacobian) {
  jacobian[0] = t.nx;
  jacobian[1] = t.ny;
  jacobian[2] = t.DThetaRelative();
}

}  // namespace

Status RangeResidual::Create(double range, double sigma,
                             ceres::CostFunction** cost_function) {
  *cost_function = nullptr;
  Status status = internal::CheckRange("range", range);
  if (!status.ok()) return status;
  status = internal::CheckSigma("sigma", sigma);
  if (!status.ok()) return status;
  *cost_function = new RangeResidual(range, sigma);
  return Status::Ok();
}

ceres::CostFunction* RangeResidual::Create(double range, double sigma) {
  ceres::CostFunction* cost_function = nullptr;
  Create(range, sigma, &cost_function);
  return cost_function;
}

bool RangeResidual::Evaluate(double const* const* parameters, double* residuals,
                             double** jacobians) const {
  const double* robot1 = parameters[1];
  const double* robot2 = parameters[2];
  const RangeResidualTerms t =
      EvaluateRangeResidual(parameters[0], robot1[0], robot1[1], robot2[0],
                            robot2[1], range_, inv_sigma_);
  residuals[0] = t.residual;
  if (jacobians == nullptr) return true;
  if (jacobians[0] != nullptr) RelativePoseJacobian(t, jacobians[0]);
  if (jacobians[1] != nullptr) {
    jacobians[1][0] = -t.nx;
    jacobians[1][1] = -t.ny;
    jacobians[1][2] = 0.0;
  }
  if (jacobians[2] != nullptr) {  // n^T C.
    jacobians[2][0] = t.DVx();
    jacobians[2][1] = t.DVy();
    jacobians[2][2] = 0.0;
  }
  return true;
}

ceres::CostFunction* CreateAntennaRangeResidual(double range, double sigma,
                                                const Eigen::Vector2d& a1,
                                                const Eigen::Vector2d& a2) {
  if (!internal::CheckRange("range", range).ok() ||
      !internal::CheckSigma("sigma", sigma).ok() || !a1.allFinite() ||
      !a2.allFinite()) {
    return nullptr;
  }
  return new ceres::AutoDiffCostFunction<AntennaRangeFunctor, 1, 3, 3, 3>(
      new AntennaRangeFunctor(range, sigma, a1, a2));
}

Status FixedPositionRangeResidual::Create(const RangeMeasurement& measurement,
                                          ceres::CostFunction** cost_function) {
  *cost_function = nullptr;
  if (!measurement.u.allFinite()) {
    return Status::InvalidArgument(
        "u is not finite: give robot 1's position in frame {1} in metres");
  }
  if (!measurement.v.allFinite()) {
    return Status::InvalidArgument(
        "v is not finite: give robot 2's position in frame {2} in metres");
  }
  Status status = internal::CheckRange("range", measurement.range);
  if (!status.ok()) return status;
  status = internal::CheckSigma("sigma", measurement.sigma);
  if (!status.ok()) return status;
  *cost_function = new FixedPositionRangeResidual(measurement);
  return Status::Ok();
}

ceres::CostFunction* FixedPositionRangeResidual::Create(
    const RangeMeasurement& measurement) {
  ceres::CostFunction* cost_function = nullptr;
  Create(measurement, &cost_function);
  return cost_function;
}

bool FixedPositionRangeResidual::Evaluate(double const* const* parameters,
                                          double* residuals,
                                          double** jacobians) const {
  const RangeResidualTerms t = EvaluateRangeResidual(
      parameters[0], u_.x(), u_.y(), v_.x(), v_.y(), range_, inv_sigma_);
  residuals[0] = t.residual;
  if (jacobians != nullptr && jacobians[0] != nullptr) {
    RelativePoseJacobian(t, jacobians[0]);
  }
  return true;
}

}  // namespace rangepose
