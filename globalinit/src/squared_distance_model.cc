#include "rangepose/globalinit/squared_distance_model.h"

#include <Eigen/Cholesky>
#include <cmath>

namespace rangepose {

Eigen::MatrixXd SquaredRangeCovariance(const Eigen::VectorXd& ranges,
                                       const Eigen::MatrixXd& covariance) {
  const Eigen::Index n = ranges.size();
  Eigen::MatrixXd result(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) {
      const double r = covariance(i, j);
      result(i, j) = r * (4.0 * ranges(i) * ranges(j) + 2.0 * r);  // eq. (22)
    }
  }
  return result;
}

Vector8d LiftPose(const Pose2& pose) {
  const double c = std::cos(pose.theta), s = std::sin(pose.theta);
  Vector8d m;
  m << pose.x * pose.x + pose.y * pose.y,  // |p|^2
      pose.x * c + pose.y * s,             // q1 = (C^T p)_1
      pose.y * c - pose.x * s,             // q2 = (C^T p)_2
      pose.x, pose.y, c, s, 1.0;
  return m;
}

Vector8d LiftedResidualRow(const Eigen::Vector2d& u, const Eigen::Vector2d& v,
                           double z_sq) {
  Vector8d row;
  row << 1.0, 2.0 * v.x(), 2.0 * v.y(), -2.0 * u.x(), -2.0 * u.y(),
      -2.0 * u.dot(v), 2.0 * (u.x() * v.y() - u.y() * v.x()),
      u.squaredNorm() + v.squaredNorm() - z_sq;
  return row;
}

Matrix8d SdWlsDataMatrix(const std::vector<RangeMeasurement>& measurements) {
  Matrix8d M = Matrix8d::Zero();
  for (const RangeMeasurement& m : measurements) {
    const double variance = m.sigma * m.sigma;
    const Vector8d row =
        LiftedResidualRow(m.u, m.v, SquaredRangeMeasurement(m.range, variance));
    const double weight = 1.0 / SquaredRangeVariance(m.range, variance);
    M.selfadjointView<Eigen::Lower>().rankUpdate(row, weight);
  }
  return M.selfadjointView<Eigen::Lower>();
}

Status SdWlsDataMatrix(const std::vector<RangeMeasurement>& measurements,
                       const Eigen::MatrixXd& range_covariance, Matrix8d* M) {
  const Eigen::Index n = static_cast<Eigen::Index>(measurements.size());
  Eigen::VectorXd ranges(n);
  Eigen::MatrixXd rows(n, 8);
  for (Eigen::Index i = 0; i < n; ++i) ranges(i) = measurements[i].range;
  const Eigen::MatrixXd squared_cov =
      SquaredRangeCovariance(ranges, range_covariance);
  for (Eigen::Index i = 0; i < n; ++i) {
    rows.row(i) = LiftedResidualRow(measurements[i].u, measurements[i].v,
                                    SquaredRangeMeasurement(
                                        ranges(i), range_covariance(i, i)))
                      .transpose();
  }
  Eigen::LLT<Eigen::MatrixXd> llt(squared_cov);
  if (llt.info() != Eigen::Success) {
    return Status::InvalidArgument(
        "the squared-range covariance R' of eq. (22) is not positive "
        "definite; check range_covariance");
  }
  const Eigen::MatrixXd whitened = llt.matrixL().solve(rows);  // L^-1 [A b]
  *M = whitened.transpose() * whitened;
  return Status::Ok();
}

double SdWlsCost(const Matrix8d& M, const Pose2& pose) {
  const Vector8d m = LiftPose(pose);
  return 0.5 * m.dot(M * m);
}

double SdWlsCostDerivatives(const Matrix8d& M, const Pose2& pose,
                            Eigen::Vector3d* gradient,
                            Eigen::Matrix3d* hessian) {
  const double x = pose.x, y = pose.y;
  const double c = std::cos(pose.theta), s = std::sin(pose.theta);
  const Vector8d m = LiftPose(pose);
  const Vector8d Mm = M * m;
  // Jacobian of [m;1] with respect to (x, y, theta).
  Eigen::Matrix<double, 8, 3> J;
  J << 2 * x, 2 * y, 0,       //
      c, s, -x * s + y * c,   // q1
      -s, c, -y * s - x * c,  // q2
      1, 0, 0,                //
      0, 1, 0,                //
      0, 0, -s,               //
      0, 0, c,                //
      0, 0, 0;
  if (gradient != nullptr) *gradient = J.transpose() * Mm;
  if (hessian != nullptr) {
    Eigen::Matrix3d H = J.transpose() * M * J;
    // Second derivatives of the lifted entries, weighted by (M m)_k.
    H(0, 0) += 2 * Mm(0);
    H(1, 1) += 2 * Mm(0);
    // q1: d2/dx dth = -s, d2/dy dth = c, d2/dth2 = -q1.
    H(0, 2) += -s * Mm(1);
    H(1, 2) += c * Mm(1);
    H(2, 2) += -m(1) * Mm(1);
    // q2: d2/dx dth = -c, d2/dy dth = -s, d2/dth2 = -q2.
    H(0, 2) += -c * Mm(2);
    H(1, 2) += -s * Mm(2);
    H(2, 2) += -m(2) * Mm(2);
    // c, s: d2/dth2 = -c, -s.
    H(2, 2) += -c * Mm(5) - s * Mm(6);
    H(2, 0) = H(0, 2);
    H(2, 1) = H(1, 2);
    *hessian = H;
  }
  return 0.5 * m.dot(Mm);
}

Eigen::VectorXd SdWlsResiduals(
    const std::vector<RangeMeasurement>& measurements, const Pose2& pose) {
  Eigen::VectorXd residuals(measurements.size());
  for (size_t i = 0; i < measurements.size(); ++i) {
    const RangeMeasurement& m = measurements[i];
    const double d2 = (pose.Transform(m.v) - m.u).squaredNorm();
    residuals(i) = d2 - SquaredRangeMeasurement(m.range, m.sigma * m.sigma);
  }
  return residuals;
}

}  // namespace rangepose
