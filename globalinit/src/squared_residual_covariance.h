// rangepose internal: the covariance S of the squared-distance residuals
// e_sd (R' of eq. 22, or R'_eff of the second pass, Sec. VI) and the two
// operations the solver needs from it: whitening L^-1 X (S = L L^T) and
// S^-1 e.
//
// Three forms:
//   - diagonal: independent ranges, S = diag(R'_ii);
//   - dense: a full N x N S (correlated ranges, or a caller's dense odometry
//     position covariance), Cholesky factored, O(N^3);
//   - chain: S = D + H P H^T where D = diag(R'_ii) and P is the covariance of
//     both robots' odometry pose errors, a Gauss-Markov chain
//     e_k = F_k e_{k-1} + G_k n_k (odometry.h). Applied in O(N) without
//     forming S: a Kalman filter over the chain gives the innovations
//     nu_k / sqrt(sigma_k) = (L^-1 e)_k, and its adjoint (a Bryson-Frazier
//     backward pass) gives S^-1 e.
#ifndef RANGEPOSE_GLOBALINIT_SRC_SQUARED_RESIDUAL_COVARIANCE_H_
#define RANGEPOSE_GLOBALINIT_SRC_SQUARED_RESIDUAL_COVARIANCE_H_

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <memory>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"
#include "rangepose/globalinit/odometry.h"

namespace rangepose {
namespace internal {

class SquaredResidualCovariance {
 public:
  // S = diag(variances).
  static SquaredResidualCovariance Diagonal(const Eigen::VectorXd& variances);
  // A full symmetric S; fails when it is not positive definite.
  static Status Dense(const Eigen::MatrixXd& covariance,
                      SquaredResidualCovariance* out);
  // S = diag(variances) + H P H^T for the two robots' odometry chains,
  // linearised at the relative pose `at`: row i of H is
  // d e_sd,i / d(robot-1 pose i, robot-2 pose i) = [-2 w_i^T, 0, 2 w_i^T C, 0]
  // with w_i = p + C v_i - u_i (u_i, v_i the chain positions). The chains
  // must be valid (ValidateOdometryChain) and have variances.size() poses.
  static SquaredResidualCovariance Chain(const Eigen::VectorXd& variances,
                                         const OdometryChain& robot1,
                                         const OdometryChain& robot2,
                                         const Pose2& at);

  Eigen::Index size() const { return marginal_variances_.size(); }
  bool is_diagonal() const { return kind_ == Kind::kDiagonal; }
  // S_ii.
  const Eigen::VectorXd& marginal_variances() const {
    return marginal_variances_;
  }
  // L^-1 X for an N x c matrix X, S = L L^T.
  Eigen::MatrixXd Whiten(const Eigen::MatrixXd& X) const;
  // S^-1 e.
  Eigen::VectorXd Solve(const Eigen::VectorXd& e) const;
  // Multiplies S by `factor` (e.g. 1 / length^4 when the data are scaled).
  void Scale(double factor);

 private:
  enum class Kind { kDiagonal, kDense, kChain };
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  using Matrix6d = Eigen::Matrix<double, 6, 6>;

  Kind kind_ = Kind::kDiagonal;
  Eigen::VectorXd marginal_variances_;
  // Dense only (an empty Eigen::LLT is not safely copyable).
  std::shared_ptr<const Eigen::LLT<Eigen::MatrixXd>> llt_;
  // Chain: per measurement k, the row h_k of H, the Kalman gain K_k and
  // innovation variance sigma_k, and the transition F_k from k - 1 to k.
  std::vector<Vector6d> h_, gain_;
  std::vector<double> innovation_variance_;
  std::vector<Matrix6d> transition_;
  double scale_ = 1.0;  // S = scale_ * (the covariance built above)
};

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_GLOBALINIT_SRC_SQUARED_RESIDUAL_COVARIANCE_H_
