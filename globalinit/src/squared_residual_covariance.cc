#include "squared_residual_covariance.h"

#include <cmath>

namespace rangepose {
namespace internal {

SquaredResidualCovariance SquaredResidualCovariance::Diagonal(
    const Eigen::VectorXd& variances) {
  SquaredResidualCovariance s;
  s.kind_ = Kind::kDiagonal;
  s.marginal_variances_ = variances;
  return s;
}

Status SquaredResidualCovariance::Dense(const Eigen::MatrixXd& covariance,
                                        SquaredResidualCovariance* out) {
  SquaredResidualCovariance s;
  s.kind_ = Kind::kDense;
  auto llt = std::make_shared<Eigen::LLT<Eigen::MatrixXd>>(covariance);
  if (llt->info() != Eigen::Success) {
    return Status::InvalidArgument(
        "the covariance of the squared-distance residuals is not positive "
        "definite");
  }
  s.llt_ = std::move(llt);
  s.marginal_variances_ = covariance.diagonal();
  *out = std::move(s);
  return Status::Ok();
}

SquaredResidualCovariance SquaredResidualCovariance::Chain(
    const Eigen::VectorXd& variances, const OdometryChain& robot1,
    const OdometryChain& robot2, const Pose2& at) {
  const Eigen::Index n = variances.size();
  SquaredResidualCovariance s;
  s.kind_ = Kind::kChain;
  s.marginal_variances_.resize(n);
  s.h_.resize(n);
  s.gain_.resize(n);
  s.innovation_variance_.resize(n);
  s.transition_.resize(n);
  const Eigen::Matrix2d C = at.rotation();
  // State: robot-1 pose error (x, y, theta) then robot-2's; the first poses
  // are exact, so the state starts at zero with zero covariance.
  Matrix6d predicted = Matrix6d::Zero();  // P_k|k-1
  Matrix6d marginal = Matrix6d::Zero();   // P_k (no measurements)
  for (Eigen::Index k = 0; k < n; ++k) {
    Matrix6d F = Matrix6d::Identity();
    if (k > 0) {
      Matrix6d W = Matrix6d::Zero();
      const OdometryChain* chains[2] = {&robot1, &robot2};
      for (int r = 0; r < 2; ++r) {
        const Pose2& prev = chains[r]->poses[k - 1];
        const Pose2& cur = chains[r]->poses[k];
        F.block<3, 3>(3 * r, 3 * r) = OdometryErrorTransition(prev, cur);
        const Eigen::Matrix3d G = OdometryNoiseInput(prev);
        W.block<3, 3>(3 * r, 3 * r) =
            G * chains[r]->increment_covariances[k - 1] * G.transpose();
      }
      predicted = F * predicted * F.transpose() + W;
      marginal = F * marginal * F.transpose() + W;
    }
    s.transition_[k] = F;
    const Eigen::Vector2d u = robot1.poses[k].translation();
    const Eigen::Vector2d v = robot2.poses[k].translation();
    const Eigen::Vector2d w = at.Transform(v) - u;
    Vector6d h = Vector6d::Zero();
    h.segment<2>(0) = -2.0 * w;                 // d e_sd / d u
    h.segment<2>(3) = 2.0 * C.transpose() * w;  // d e_sd / d v
    const Vector6d Ph = predicted * h;
    const double sigma = h.dot(Ph) + variances(k);
    s.h_[k] = h;
    s.gain_[k] = Ph / sigma;
    s.innovation_variance_[k] = sigma;
    s.marginal_variances_(k) = h.dot(marginal * h) + variances(k);
    // P_k|k = P_k|k-1 - sigma K K^T, kept symmetric.
    predicted -= sigma * s.gain_[k] * s.gain_[k].transpose();
    predicted = 0.5 * (predicted + predicted.transpose()).eval();
  }
  return s;
}

Eigen::MatrixXd SquaredResidualCovariance::Whiten(
    const Eigen::MatrixXd& X) const {
  const double factor = 1.0 / std::sqrt(scale_);
  switch (kind_) {
    case Kind::kDiagonal:
      return marginal_variances_.cwiseSqrt().cwiseInverse().asDiagonal() * X;
    case Kind::kDense:
      return factor * llt_->matrixL().solve(X);
    case Kind::kChain:
      break;
  }
  // Innovations of the Kalman filter, one column at a time in parallel.
  const Eigen::Index n = X.rows(), c = X.cols();
  Eigen::MatrixXd out(n, c);
  Eigen::Matrix<double, 6, Eigen::Dynamic> state =
      Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, c);
  for (Eigen::Index k = 0; k < n; ++k) {
    if (k > 0) state = transition_[k] * state;
    const Eigen::RowVectorXd innovation = X.row(k) - h_[k].transpose() * state;
    out.row(k) = factor / std::sqrt(innovation_variance_[k]) * innovation;
    state += gain_[k] * innovation;
  }
  return out;
}

Eigen::VectorXd SquaredResidualCovariance::Solve(
    const Eigen::VectorXd& e) const {
  switch (kind_) {
    case Kind::kDiagonal:
      return e.cwiseQuotient(marginal_variances_);
    case Kind::kDense:
      return llt_->solve(e) / scale_;
    case Kind::kChain:
      break;
  }
  // Forward: innovations nu_k. Backward (the filter's adjoint):
  //   (S^-1 e)_k = nu_k / sigma_k - K_k^T lambda_k,
  //   lambda_k-1 = F_k^T (lambda_k + h_k (S^-1 e)_k).
  const Eigen::Index n = e.size();
  Eigen::VectorXd innovation(n);
  Vector6d state = Vector6d::Zero();
  for (Eigen::Index k = 0; k < n; ++k) {
    if (k > 0) state = transition_[k] * state;
    innovation(k) = e(k) - h_[k].dot(state);
    state += gain_[k] * innovation(k);
  }
  Eigen::VectorXd out(n);
  Vector6d adjoint = Vector6d::Zero();
  for (Eigen::Index k = n - 1; k >= 0; --k) {
    out(k) = innovation(k) / innovation_variance_[k] - gain_[k].dot(adjoint);
    adjoint += h_[k] * out(k);
    adjoint = transition_[k].transpose() * adjoint;
  }
  return out / scale_;
}

void SquaredResidualCovariance::Scale(double factor) {
  if (kind_ == Kind::kDiagonal) {
    marginal_variances_ *= factor;
    return;
  }
  scale_ *= factor;
  marginal_variances_ *= factor;
}

}  // namespace internal
}  // namespace rangepose
