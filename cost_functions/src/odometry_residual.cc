#include "rangepose/cost_functions/odometry_residual.h"

#include <cmath>

#include "check.h"

namespace rangepose {

Status OdometrySqrtInformation(const Eigen::Matrix3d& covariance,
                               Eigen::Matrix3d* sqrt_information) {
  return internal::InverseCholesky("odometry covariance", covariance,
                                   sqrt_information);
}

Status OdometryResidual::Create(const Pose2& measured_increment,
                                const Eigen::Matrix3d& covariance,
                                ceres::CostFunction** cost_function) {
  *cost_function = nullptr;
  if (!std::isfinite(measured_increment.x) ||
      !std::isfinite(measured_increment.y) ||
      !std::isfinite(measured_increment.theta)) {
    return Status::InvalidArgument(
        "measured_increment is not finite: give the odometry increment "
        "(dx, dy in metres, dtheta in radians) in the previous pose's frame");
  }
  Eigen::Matrix3d sqrt_information;
  const Status status = OdometrySqrtInformation(covariance, &sqrt_information);
  if (!status.ok()) return status;
  *cost_function = new OdometryResidual(measured_increment, sqrt_information);
  return Status::Ok();
}

ceres::CostFunction* OdometryResidual::Create(
    const Pose2& measured_increment, const Eigen::Matrix3d& covariance) {
  ceres::CostFunction* cost_function = nullptr;
  Create(measured_increment, covariance, &cost_function);
  return cost_function;
}

bool OdometryResidual::Evaluate(double const* const* parameters,
                                double* residuals, double** jacobians) const {
  const double* a = parameters[0];
  const double* b = parameters[1];
  const double c = std::cos(a[2]), s = std::sin(a[2]);
  const double dx = b[0] - a[0], dy = b[1] - a[1];
  const double g0 = c * dx + s * dy;  // C_a^T (p_b - p_a).
  const double g1 = -s * dx + c * dy;
  const Eigen::Vector3d e(g0 - increment_.x, g1 - increment_.y,
                          WrapAngle(b[2] - a[2] - increment_.theta));
  Eigen::Map<Eigen::Vector3d> r(residuals);
  r = sqrt_information_ * e;
  if (jacobians == nullptr) return true;
  using RowMajor3d = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
  // de/db = blockdiag(C_a^T, 1); de/da = [-C_a^T, -J C_a^T dp; 0, 0, -1].
  RowMajor3d de_db;
  de_db << c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0;
  if (jacobians[0] != nullptr) {
    RowMajor3d de_da;
    de_da << -c, -s, g1, s, -c, -g0, 0.0, 0.0, -1.0;
    Eigen::Map<RowMajor3d> j_a(jacobians[0]);
    j_a = sqrt_information_ * de_da;
  }
  if (jacobians[1] != nullptr) {
    Eigen::Map<RowMajor3d> j_b(jacobians[1]);
    j_b = sqrt_information_ * de_db;
  }
  return true;
}

}  // namespace rangepose
