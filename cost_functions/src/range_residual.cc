#include "rangepose/cost_functions/range_residual.h"

#include <cmath>

#include "check.h"

namespace rangepose {
namespace {

// r = (|w| - z) / sigma with w = p + C(phi) v - u (eq. 1, 3, 5). Fills
// n = w / (|w| sigma) (zero at |w| = 0) and C v, from which every Jacobian
// follows: dr/dp = n^T, dr/dphi = n^T J C v, dr/du = -n^T, dr/dv = n^T C.
struct RangeTerms {
  double residual;
  double nx, ny;    // n.
  double cvx, cvy;  // C v.
  double c, s;
};

inline RangeTerms EvaluateRange(const double* relative_pose, double ux,
                                double uy, double vx, double vy, double range,
                                double inv_sigma) {
  RangeTerms t;
  t.c = std::cos(relative_pose[2]);
  t.s = std::sin(relative_pose[2]);
  t.cvx = t.c * vx - t.s * vy;
  t.cvy = t.s * vx + t.c * vy;
  const double wx = relative_pose[0] + t.cvx - ux;
  const double wy = relative_pose[1] + t.cvy - uy;
  const double d = std::sqrt(wx * wx + wy * wy);
  t.residual = (d - range) * inv_sigma;
  const double scale = d > 0.0 ? inv_sigma / d : 0.0;
  t.nx = wx * scale;
  t.ny = wy * scale;
  return t;
}

inline void RelativePoseJacobian(const RangeTerms& t, double* jacobian) {
  jacobian[0] = t.nx;
  jacobian[1] = t.ny;
  jacobian[2] =
      t.ny * t.cvx - t.nx * t.cvy;  // n^T J C v, J C v = [-Cv_y, Cv_x].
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
  const RangeTerms t = EvaluateRange(parameters[0], robot1[0], robot1[1],
                                     robot2[0], robot2[1], range_, inv_sigma_);
  residuals[0] = t.residual;
  if (jacobians == nullptr) return true;
  if (jacobians[0] != nullptr) RelativePoseJacobian(t, jacobians[0]);
  if (jacobians[1] != nullptr) {
    jacobians[1][0] = -t.nx;
    jacobians[1][1] = -t.ny;
    jacobians[1][2] = 0.0;
  }
  if (jacobians[2] != nullptr) {  // n^T C.
    jacobians[2][0] = t.c * t.nx + t.s * t.ny;
    jacobians[2][1] = -t.s * t.nx + t.c * t.ny;
    jacobians[2][2] = 0.0;
  }
  return true;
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
  const RangeTerms t = EvaluateRange(parameters[0], u_.x(), u_.y(), v_.x(),
                                     v_.y(), range_, inv_sigma_);
  residuals[0] = t.residual;
  if (jacobians != nullptr && jacobians[0] != nullptr) {
    RelativePoseJacobian(t, jacobians[0]);
  }
  return true;
}

}  // namespace rangepose
