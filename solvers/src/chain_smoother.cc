#include "chain_smoother.h"

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>

#include "rangepose/globalinit/odometry.h"

namespace rangepose {
namespace internal {
namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// State: robot 1's pose, then robot 2's, each (x, y, theta) in its frame.
Vector6d Stack(const Pose2& a, const Pose2& b) {
  Vector6d x;
  x << a.x, a.y, a.theta, b.x, b.y, b.theta;
  return x;
}
Pose2 PoseOf(const Vector6d& x, int robot) {
  return Pose2{x(3 * robot), x(3 * robot + 1), WrapAngle(x(3 * robot + 2))};
}
// a - b with the headings' difference wrapped.
Vector6d Difference(const Vector6d& a, const Vector6d& b) {
  Vector6d d = a - b;
  d(2) = WrapAngle(d(2));
  d(5) = WrapAngle(d(5));
  return d;
}

}  // namespace

void SmoothOdometryChains(const EstimationProblem& problem,
                          const std::vector<double>& variances,
                          const Pose2& relative, std::vector<Pose2>* robot1,
                          std::vector<Pose2>* robot2) {
  const OdometryData& odo = problem.odometry;
  const int n = static_cast<int>(problem.measurements.size());
  const Eigen::Matrix2d C = relative.rotation();
  std::vector<Vector6d> predicted(n), filtered(n);
  std::vector<Matrix6d> predicted_cov(n), filtered_cov(n), transition(n);
  Vector6d x = Stack(odo.robot1_poses[0], odo.robot2_poses[0]);
  Matrix6d P = Matrix6d::Zero();  // the first poses are exact
  for (int k = 0; k < n; ++k) {
    transition[k] = Matrix6d::Identity();
    if (k > 0) {
      // Prediction: x_k = x_k-1 (+) d_k per robot, errors as in odometry.h.
      Matrix6d W = Matrix6d::Zero();
      Vector6d next;
      for (int r = 0; r < 2; ++r) {
        const std::vector<Pose2>& poses =
            r == 0 ? odo.robot1_poses : odo.robot2_poses;
        const Eigen::Matrix3d& Q =
            r == 0 ? odo.robot1_increment_covariances[k - 1]
                   : odo.robot2_increment_covariances[k - 1];
        const Pose2 prev = PoseOf(x, r);
        const Pose2 cur = prev.Compose(Between(poses[k - 1], poses[k]));
        next.segment<3>(3 * r) << cur.x, cur.y, cur.theta;
        transition[k].block<3, 3>(3 * r, 3 * r) =
            OdometryErrorTransition(prev, cur);
        const Eigen::Matrix3d G = OdometryNoiseInput(prev);
        W.block<3, 3>(3 * r, 3 * r) = G * Q * G.transpose();
      }
      x = next;
      P = transition[k] * P * transition[k].transpose() + W;
    }
    predicted[k] = x;
    predicted_cov[k] = P;
    // Range update: z = |p + C v - u|.
    const RangeMeasurement& m = problem.measurements[k];
    const Eigen::Vector2d u = x.segment<2>(0), v = x.segment<2>(3);
    const Eigen::Vector2d w = relative.translation() + C * v - u;
    const double range = w.norm();
    if (range > 1e-9 && variances[k] > 0.0) {
      Eigen::Matrix<double, 1, 6> H = Eigen::Matrix<double, 1, 6>::Zero();
      H.segment<2>(0) = -w.transpose() / range;
      H.segment<2>(3) = w.transpose() * C / range;
      const Vector6d PH = P * H.transpose();
      const double S = H.dot(PH.transpose()) + variances[k];
      const Vector6d K = PH / S;
      x += K * (m.range - range);
      x(2) = WrapAngle(x(2));
      x(5) = WrapAngle(x(5));
      // Joseph form, kept symmetric.
      const Matrix6d A = Matrix6d::Identity() - K * H;
      P = A * P * A.transpose() + variances[k] * K * K.transpose();
      P = 0.5 * (P + P.transpose()).eval();
    }
    filtered[k] = x;
    filtered_cov[k] = P;
  }
  // Rauch-Tung-Striebel: x_k = x_k|k + A_k (x_k+1|N - x_k+1|k),
  // A_k = P_k|k F_k+1^T P_k+1|k^-1.
  std::vector<Vector6d> smoothed(n);
  smoothed[n - 1] = filtered[n - 1];
  for (int k = n - 2; k >= 0; --k) {
    const Eigen::LDLT<Matrix6d> ldlt(predicted_cov[k + 1]);
    const Matrix6d gain_t =
        ldlt.solve(transition[k + 1] * filtered_cov[k]);  // A_k^T
    Vector6d s = filtered[k];
    if (ldlt.info() == Eigen::Success && gain_t.allFinite()) {
      s += gain_t.transpose() * Difference(smoothed[k + 1], predicted[k + 1]);
    }
    smoothed[k] = s;
  }
  robot1->resize(n);
  robot2->resize(n);
  for (int k = 0; k < n; ++k) {
    (*robot1)[k] = PoseOf(smoothed[k], 0);
    (*robot2)[k] = PoseOf(smoothed[k], 1);
  }
  (*robot1)[0] = odo.robot1_poses[0];
  (*robot2)[0] = odo.robot2_poses[0];
}

}  // namespace internal
}  // namespace rangepose
