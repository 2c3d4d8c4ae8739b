// rangepose: the odometry residual between two consecutive poses of a robot.
//
// Poses a = [x_a, y_a, th_a], b = [x_b, y_b, th_b] of one robot in its own
// odometry frame; the measured increment m = [dx, dy, dth] is b expressed in
// a's frame (m = a^-1 * b, as Pose2::Inverse().Compose()). The residual is
//   r = S [C(th_a)^T (p_b - p_a) - [dx, dy];  wrap(th_b - th_a - dth)],
// with S the square-root information of the increment's 3 x 3 covariance P
// (P = L L^T, S = L^-1, so |r|^2 = e^T P^-1 e, the Mahalanobis distance).
// Blocks: pose a (3), pose b (3); 3 residuals; analytic Jacobians.
// Use Pose2Manifold on both blocks.
//
// Ownership and errors as in range_residual.h: the caller owns the returned
// object until it is handed to ceres::Problem; a covariance that is not
// finite, symmetric and positive definite returns a Status (or nullptr) and
// never aborts. A perfectly known component (zero variance) is not SPD: give
// it a small variance instead.
#ifndef RANGEPOSE_COST_FUNCTIONS_ODOMETRY_RESIDUAL_H_
#define RANGEPOSE_COST_FUNCTIONS_ODOMETRY_RESIDUAL_H_

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>
#include <cmath>

#include "rangepose/core/angle.h"
#include "rangepose/core/status.h"
#include "rangepose/core/types.h"

namespace rangepose {

// S = L^-1 with covariance = L L^T (S^T S = covariance^-1). Fails unless the
// covariance is finite, symmetric (relative tolerance 1e-9) and positive
// definite.
Status OdometrySqrtInformation(const Eigen::Matrix3d& covariance,
                               Eigen::Matrix3d* sqrt_information);

// Templated reference of OdometryResidual, for
// ceres::AutoDiffCostFunction<OdometryFunctor, 3, 3, 3>.
class OdometryFunctor {
 public:
  OdometryFunctor(const Pose2& measured_increment,
                  const Eigen::Matrix3d& sqrt_information)
      : increment_(measured_increment), sqrt_information_(sqrt_information) {}

  template <typename T>
  bool operator()(const T* pose_a, const T* pose_b, T* residual) const {
    using std::cos;
    using std::sin;
    const T c = cos(pose_a[2]);
    const T s = sin(pose_a[2]);
    const T dx = pose_b[0] - pose_a[0];
    const T dy = pose_b[1] - pose_a[1];
    T e[3];
    e[0] = c * dx + s * dy - increment_.x;
    e[1] = -s * dx + c * dy - increment_.y;
    e[2] = WrapAngle(pose_b[2] - pose_a[2] - increment_.theta);
    for (int i = 0; i < 3; ++i) {
      residual[i] = sqrt_information_(i, 0) * e[0] +
                    sqrt_information_(i, 1) * e[1] +
                    sqrt_information_(i, 2) * e[2];
    }
    return true;
  }

 private:
  Pose2 increment_;
  Eigen::Matrix3d sqrt_information_;
};

class OdometryResidual final : public ceres::SizedCostFunction<3, 3, 3> {
 public:
  // measured_increment: finite; covariance: 3 x 3 SPD, order (dx, dy, dth),
  // units m^2, m rad, rad^2.
  static Status Create(const Pose2& measured_increment,
                       const Eigen::Matrix3d& covariance,
                       ceres::CostFunction** cost_function);
  // As above; nullptr on invalid input.
  static ceres::CostFunction* Create(const Pose2& measured_increment,
                                     const Eigen::Matrix3d& covariance);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  OdometryResidual(const Pose2& measured_increment,
                   const Eigen::Matrix3d& sqrt_information)
      : increment_(measured_increment), sqrt_information_(sqrt_information) {}

  Pose2 increment_;
  Eigen::Matrix3d sqrt_information_;
};

}  // namespace rangepose

#endif  // RANGEPOSE_COST_FUNCTIONS_ODOMETRY_RESIDUAL_H_
