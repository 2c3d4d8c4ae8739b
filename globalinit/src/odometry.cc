#include "rangepose/globalinit/odometry.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <string>

namespace rangepose {

Pose2 Between(const Pose2& a, const Pose2& b) { return a.Inverse().Compose(b); }

Status ValidateOdometryChain(
    const std::vector<Pose2>& poses,
    const std::vector<Eigen::Matrix3d>& increment_covariances) {
  if (poses.empty() || increment_covariances.size() + 1 != poses.size()) {
    return Status::InvalidArgument(
        "need one odometry increment covariance per consecutive pair of "
        "poses: got " +
        std::to_string(poses.size()) + " poses and " +
        std::to_string(increment_covariances.size()) + " covariances");
  }
  for (size_t k = 0; k < poses.size(); ++k) {
    const Pose2& p = poses[k];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.theta)) {
      return Status::InvalidArgument("odometry pose " + std::to_string(k) +
                                     " is not finite");
    }
  }
  for (size_t k = 0; k < increment_covariances.size(); ++k) {
    const Eigen::Matrix3d& Q = increment_covariances[k];
    const double scale = Q.cwiseAbs().maxCoeff();
    if (!Q.allFinite() || (Q - Q.transpose()).cwiseAbs().maxCoeff() >
                              1e-9 * std::max(scale, 1e-300)) {
      return Status::InvalidArgument("odometry increment covariance " +
                                     std::to_string(k + 1) +
                                     " is not a finite symmetric matrix");
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(Q,
                                                       Eigen::EigenvaluesOnly);
    if (eig.eigenvalues()(0) < -1e-12 * std::max(scale, 1e-300)) {
      return Status::InvalidArgument("odometry increment covariance " +
                                     std::to_string(k + 1) +
                                     " is not positive semi-definite");
    }
  }
  return Status::Ok();
}

Eigen::Matrix3d OdometryErrorTransition(const Pose2& previous,
                                        const Pose2& current) {
  Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
  F(0, 2) = -(current.y - previous.y);  // J (t_k - t_{k-1})
  F(1, 2) = current.x - previous.x;
  return F;
}

Eigen::Matrix3d OdometryNoiseInput(const Pose2& previous) {
  Eigen::Matrix3d G = Eigen::Matrix3d::Identity();
  G.topLeftCorner<2, 2>() = previous.rotation();
  return G;
}

Status PropagateOdometryCovariance(
    const std::vector<Pose2>& poses,
    const std::vector<Eigen::Matrix3d>& increment_covariances,
    Eigen::MatrixXd* pose_covariance, Eigen::MatrixXd* position_covariance) {
  const Status status = ValidateOdometryChain(poses, increment_covariances);
  if (!status.ok()) return status;
  const Eigen::Index n = static_cast<Eigen::Index>(poses.size());
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(3 * n, 3 * n);  // x_0 is exact
  for (Eigen::Index k = 1; k < n; ++k) {
    const Eigen::Matrix3d F = OdometryErrorTransition(poses[k - 1], poses[k]);
    const Eigen::Matrix3d G = OdometryNoiseInput(poses[k - 1]);
    // Cross terms with the earlier poses, then the new block.
    S.block(3 * k, 0, 3, 3 * k) = F * S.block(3 * (k - 1), 0, 3, 3 * k);
    S.block(0, 3 * k, 3 * k, 3) = S.block(3 * k, 0, 3, 3 * k).transpose();
    S.block<3, 3>(3 * k, 3 * k) =
        F * S.block<3, 3>(3 * (k - 1), 3 * (k - 1)) * F.transpose() +
        G * increment_covariances[k - 1] * G.transpose();
  }
  if (position_covariance != nullptr) {
    position_covariance->resize(2 * n, 2 * n);
    for (Eigen::Index i = 0; i < n; ++i) {
      for (Eigen::Index j = 0; j < n; ++j) {
        position_covariance->block<2, 2>(2 * i, 2 * j) =
            S.block<2, 2>(3 * i, 3 * j);
      }
    }
  }
  if (pose_covariance != nullptr) *pose_covariance = std::move(S);
  return Status::Ok();
}

}  // namespace rangepose
