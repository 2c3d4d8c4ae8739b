#include "rangepose/globalinit/linear_five_distance.h"

#include <Eigen/Core>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "rangepose/core/format.h"
#include "rangepose/core/validation.h"

namespace rangepose {
namespace {

// Above this the 5 x 5 solve (or the null space) is treated as singular.
constexpr double kMaxConditionNumber = 1e12;

using Vector7d = Eigen::Matrix<double, 7, 1>;
using Matrix7d = Eigen::Matrix<double, 7, 7>;

// Index of each entry of y = [cos phi, sin phi, cos t, sin t, cos(t - phi),
// sin(t - phi), 1].
enum : int { kCp = 0, kSp, kCt, kSt, kCd, kSd, kOne };

// The five constraints on y as symmetric quadratic forms y^T Q_k y = 0
// (homogenised with y_7 = 1).
std::array<Matrix7d, 5> ConstraintForms() {
  std::array<Matrix7d, 5> q;
  for (Matrix7d& m : q) m.setZero();
  // cos^2 + sin^2 - 1 = 0 for phi, t and t - phi.
  const int pairs[3][2] = {{kCp, kSp}, {kCt, kSt}, {kCd, kSd}};
  for (int k = 0; k < 3; ++k) {
    q[k](pairs[k][0], pairs[k][0]) = 1.0;
    q[k](pairs[k][1], pairs[k][1]) = 1.0;
    q[k](kOne, kOne) = -1.0;
  }
  // Adds w * y_i y_j to form m, kept symmetric.
  auto add = [](Matrix7d& m, int i, int j, double w) {
    m(i, j) += 0.5 * w;
    m(j, i) += 0.5 * w;
  };
  // cos(t - phi) - cos t cos phi - sin t sin phi = 0.
  add(q[3], kCd, kOne, 1.0);
  add(q[3], kCt, kCp, -1.0);
  add(q[3], kSt, kSp, -1.0);
  // sin(t - phi) - sin t cos phi + cos t sin phi = 0.
  add(q[4], kSd, kOne, 1.0);
  add(q[4], kSt, kCp, -1.0);
  add(q[4], kCt, kSp, 1.0);
  return q;
}

}  // namespace

LinearFiveDistanceResult SolveLinearFiveDistance(
    const std::vector<RangeMeasurement>& measurements) {
  LinearFiveDistanceResult result;
  result.status = ValidateMeasurements(measurements, 5, /*check_sigma=*/false);
  if (!result.status.ok()) return result;
  result.status = CheckRotationObservable(measurements);
  if (!result.status.ok()) return result;

  const int n = static_cast<int>(measurements.size());
  const Eigen::Vector2d u1 = measurements[0].u;
  const Eigen::Vector2d v1 = measurements[0].v;

  // Length scale so that the system's entries are O(1); only the angles come
  // out of the system, so nothing needs to be scaled back.
  double scale = 0.0;
  for (const RangeMeasurement& m : measurements) {
    scale = std::max({scale, (m.u - u1).norm(), (m.v - v1).norm(), m.range});
  }
  const double z1 = measurements[0].range / scale;

  // Shifted frames: u'_i = u_i - u_1, v'_i = v_i - v_1, p' = p + C v_1 - u_1,
  // so w_i = p' + C v'_i - u'_i and |p'| = z_1, p' = z_1 [cos t, sin t].
  // Expanding z_i^2 = |p'|^2 + |v'|^2 + |u'|^2 + 2 p'^T C v' - 2 p'^T u'
  //                   - 2 u'^T C v' with
  //   p'^T C v' = z_1 (v'_x cos(t - phi) + v'_y sin(t - phi)),
  //   p'^T u'   = z_1 (u'_x cos t + u'_y sin t),
  //   u'^T C v' = (u' . v') cos phi - (u'_x v'_y - u'_y v'_x) sin phi
  // gives, for i = 2..N, the row a_i^T y = 0 with
  //   a_i = [-2 u'.v', 2 u' x v', -2 z_1 u'_x, -2 z_1 u'_y,
  //          2 z_1 v'_x, 2 z_1 v'_y, z_1^2 + |u'|^2 + |v'|^2 - z_i^2].
  Eigen::MatrixXd a(n - 1, 7);
  for (int i = 1; i < n; ++i) {
    const Eigen::Vector2d u = (measurements[i].u - u1) / scale;
    const Eigen::Vector2d v = (measurements[i].v - v1) / scale;
    const double zi = measurements[i].range / scale;
    const double cross = u.x() * v.y() - u.y() * v.x();
    a.row(i - 1) << -2.0 * u.dot(v), 2.0 * cross, -2.0 * z1 * u.x(),
        -2.0 * z1 * u.y(), 2.0 * z1 * v.x(), 2.0 * z1 * v.y(),
        z1 * z1 + u.squaredNorm() + v.squaredNorm() - zi * zi;
  }

  // Null space (N = 5) or least-squares null space (N > 5): the right
  // singular vectors of the three smallest singular values.
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::VectorXd& sv = svd.singularValues();
  if (sv.size() < 4 || !(sv(3) > sv(0) / kMaxConditionNumber)) {
    result.status = Status::SolverFailure(
        "degenerate geometry: the linear system in [cos phi, sin phi, cos t, "
        "sin t, cos(t - phi), sin(t - phi), 1] has rank < 4, so its solution "
        "set is not 3-dimensional; the robots' motions must be more varied");
    return result;
  }
  Eigen::Matrix<double, 7, 3> basis = svd.matrixV().rightCols<3>();

  // Rotate the (orthonormal) basis so that only its last vector has a
  // non-zero 7th entry r: y = l1 b1 + l2 b2 + b3 / r. Every y with y_7 = 1
  // and unit pairs has |y| = 2, so for the true y |r| >= 1/2 (noise-free).
  const Eigen::RowVector3d last = basis.row(kOne);
  const double r = last.norm();
  if (!(r > 1e-6)) {
    result.status = Status::SolverFailure(
        "degenerate geometry: no vector of the null space has last entry 1");
    return result;
  }
  {
    // Householder reflection H mapping last^T onto r e_3 (H = H^T = H^-1).
    Eigen::Vector3d h = last.transpose();
    h(2) -= r;
    const double hn = h.squaredNorm();
    if (hn > 0.0) {
      const Eigen::Matrix3d reflect =
          Eigen::Matrix3d::Identity() - 2.0 * h * h.transpose() / hn;
      basis = (basis * reflect).eval();
    }
  }
  const Vector7d b1 = basis.col(0);
  const Vector7d b2 = basis.col(1);
  const Vector7d b0 = basis.col(2) / basis(kOne, 2);  // last entry exactly 1.

  // y^T Q y = l1^2 b1'Qb1 + l2^2 b2'Qb2 + 2 l1 l2 b1'Qb2 + 2 l1 b1'Qb0
  //           + 2 l2 b2'Qb0 + b0'Qb0 = 0: linear in
  // [l1^2, l2^2, l1 l2, l1, l2] (Q symmetric, so the cross terms double).
  const std::array<Matrix7d, 5> forms = ConstraintForms();
  Eigen::Matrix<double, 5, 5> m;
  Eigen::Matrix<double, 5, 1> rhs;
  for (int k = 0; k < 5; ++k) {
    const Matrix7d& q = forms[k];
    m(k, 0) = b1.dot(q * b1);
    m(k, 1) = b2.dot(q * b2);
    m(k, 2) = 2.0 * b1.dot(q * b2);
    m(k, 3) = 2.0 * b1.dot(q * b0);
    m(k, 4) = 2.0 * b2.dot(q * b0);
    rhs(k) = -b0.dot(q * b0);
  }
  Eigen::JacobiSVD<Eigen::Matrix<double, 5, 5>> msvd(
      m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix<double, 5, 1> msv = msvd.singularValues();
  result.condition_number =
      msv(4) > 0.0 ? msv(0) / msv(4) : std::numeric_limits<double>::infinity();
  if (!(result.condition_number < kMaxConditionNumber)) {
    result.status = Status::SolverFailure(
        "degenerate geometry: the 5 x 5 system in [l1^2, l2^2, l1 l2, l1, "
        "l2] is singular (condition number " +
        FormatNumber(result.condition_number, 3) +
        "); the measurements do not determine the pose uniquely");
    return result;
  }
  const Eigen::Matrix<double, 5, 1> mono = msvd.solve(rhs);

  // With noise the monomials are not consistent; take the linear ones.
  const Vector7d y = mono(3) * b1 + mono(4) * b2 + b0;
  if (!y.allFinite()) {
    result.status = Status::SolverFailure(
        "linear 5-distance solve produced a non-finite solution");
    return result;
  }
  const double phi = std::atan2(y(kSp), y(kCp));
  const double t = std::atan2(y(kSt), y(kCt));

  // p' = z_1 [cos t, sin t], p = p' - C v_1 + u_1.
  const Eigen::Vector2d p_shift =
      measurements[0].range * Eigen::Vector2d(std::cos(t), std::sin(t));
  const Eigen::Vector2d p = p_shift - RotationMatrix(phi) * v1 + u1;
  result.pose = Pose2{p.x(), p.y(), WrapAngle(phi)};
  result.status = Status::Ok();
  return result;
}

}  // namespace rangepose
