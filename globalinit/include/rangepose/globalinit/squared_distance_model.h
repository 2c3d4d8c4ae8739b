// rangepose: the squared-distance measurement model and the SD-WLS cost.
//
// Trawny & Roumeliotis, ICRA 2010, Sec. IV. With w_i = p + C v_i - u_i, the
// SD-WLS residual is e_sd,i = |w_i|^2 - z'_i (eq. 13), and the Gaussian
// approximation of the squared measurements is (eq. 21-22)
//   z'_i  = z_i^2 - R_ii,
//   R'_ij = R_ij (4 z_i z_j + 2 R_ij).
//
// The residual is linear in the lifted vector
//   m = [x^2 + y^2, q1, q2, x, y, c, s],  q = C^T p,
// e_sd,i = a_i^T m + b_i, so the cost (13) is F = 1/2 [m;1]^T M [m;1] with the
// 8 x 8 PSD data matrix M = [A b]^T R'^-1 [A b]. Whatever N is, the data enter
// the polynomial system only through M.
#ifndef RANGEPOSE_GLOBALINIT_SQUARED_DISTANCE_MODEL_H_
#define RANGEPOSE_GLOBALINIT_SQUARED_DISTANCE_MODEL_H_

#include <Eigen/Core>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"

namespace rangepose {

using Matrix8d = Eigen::Matrix<double, 8, 8>;
using Vector8d = Eigen::Matrix<double, 8, 1>;

// eq. (21): z'_i = z_i^2 - var_i.
inline double SquaredRangeMeasurement(double range, double variance) {
  return range * range - variance;
}

// eq. (22), diagonal: R'_ii = var_i (4 z_i^2 + 2 var_i).
inline double SquaredRangeVariance(double range, double variance) {
  return variance * (4.0 * range * range + 2.0 * variance);
}

// eq. (22), full: R'_ij = R_ij (4 z_i z_j + 2 R_ij).
Eigen::MatrixXd SquaredRangeCovariance(const Eigen::VectorXd& ranges,
                                       const Eigen::MatrixXd& covariance);

// [m; 1] for a pose (8 entries).
Vector8d LiftPose(const Pose2& pose);

// [a_i; b_i] for one measurement with squared measurement z'_i = `z_sq`.
Vector8d LiftedResidualRow(const Eigen::Vector2d& u, const Eigen::Vector2d& v,
                           double z_sq);

// M for independent ranges (R diagonal from the sigmas), O(N).
// Does not validate; call ValidateMeasurements first.
Matrix8d SdWlsDataMatrix(const std::vector<RangeMeasurement>& measurements);

// M for a full N x N range covariance R (sigmas ignored), through the
// Cholesky factor of R' (eq. 22). Fails when R' is not positive definite.
Status SdWlsDataMatrix(const std::vector<RangeMeasurement>& measurements,
                       const Eigen::MatrixXd& range_covariance, Matrix8d* M);

// The SD-WLS cost (13): 1/2 [m;1]^T M [m;1].
double SdWlsCost(const Matrix8d& M, const Pose2& pose);

// Gradient (and optionally Hessian) of (13) with respect to (x, y, theta).
double SdWlsCostDerivatives(const Matrix8d& M, const Pose2& pose,
                            Eigen::Vector3d* gradient,
                            Eigen::Matrix3d* hessian = nullptr);

// The SD-WLS residuals e_sd,i (eq. 13), one per measurement.
Eigen::VectorXd SdWlsResiduals(
    const std::vector<RangeMeasurement>& measurements, const Pose2& pose);

}  // namespace rangepose

#endif  // RANGEPOSE_GLOBALINIT_SQUARED_DISTANCE_MODEL_H_
