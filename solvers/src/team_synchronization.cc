// The initial team estimate from pairwise answers (docs/team.md,
// "Synchronisation"): headings by the eigenvector method, then translations
// by weighted linear least squares.
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <complex>

#include "rangepose/core/angle.h"
#include "team_internal.h"

namespace rangepose {
namespace internal {

Status SynchronizeFrames(int num_robots, int reference,
                         const std::vector<bool>& connected,
                         const std::vector<TeamPairResult>& pairs,
                         const std::vector<bool>& usable,
                         std::vector<Pose2>* frames) {
  frames->assign(num_robots, Pose2());
  // Unknowns: the connected robots (the reference included for the
  // headings, removed by the gauge for the translations).
  std::vector<int> slot(num_robots, -1);
  int n = 0;
  for (int r = 0; r < num_robots; ++r) {
    if (connected[r]) slot[r] = n++;
  }
  if (n <= 1) return Status::Ok();

  // Headings: maximise sum_ab w_ab Re(conj(z_a) e^{-i theta_ab} z_b) over
  // unit z, relaxed to |z| = sqrt(n): the leading eigenvector of H with
  // H_ab = w_ab e^{-i theta_ab}, H_ba = conj(H_ab), w_ab = 1 / var(theta_ab).
  Eigen::MatrixXcd H = Eigen::MatrixXcd::Zero(n, n);
  for (size_t p = 0; p < pairs.size(); ++p) {
    if (!usable[p]) continue;
    const TeamPairResult& pr = pairs[p];
    const int a = slot[pr.robot_a], b = slot[pr.robot_b];
    if (a < 0 || b < 0) continue;
    const double w = 1.0 / std::max(pr.covariance(2, 2), 1e-12);
    const std::complex<double> h = std::polar(w, -pr.relative.theta);
    H(a, b) += h;
    H(b, a) += std::conj(h);
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXcd> eigen(H);
  if (eigen.info() != Eigen::Success) {
    return Status::SolverFailure("rotation synchronisation: eigen solver");
  }
  const Eigen::VectorXcd z = eigen.eigenvectors().col(n - 1);
  const double reference_angle = std::arg(z(slot[reference]));
  std::vector<double> heading(num_robots, 0.0);
  for (int r = 0; r < num_robots; ++r) {
    if (slot[r] >= 0)
      heading[r] = WrapAngle(std::arg(z(slot[r])) - reference_angle);
  }

  // Translations: t_b - t_a = C(theta_a) t_ab with weight
  // (C_a Sigma_t C_a^T)^-1; t_reference = 0.
  std::vector<int> unknown(num_robots, -1);
  int m = 0;
  for (int r = 0; r < num_robots; ++r) {
    if (slot[r] >= 0 && r != reference) unknown[r] = m++;
  }
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * m, 2 * m);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(2 * m);
  for (size_t p = 0; p < pairs.size(); ++p) {
    if (!usable[p]) continue;
    const TeamPairResult& pr = pairs[p];
    if (slot[pr.robot_a] < 0 || slot[pr.robot_b] < 0) continue;
    const Eigen::Matrix2d C = RotationMatrix(heading[pr.robot_a]);
    Eigen::Matrix2d S = C * pr.covariance.topLeftCorner<2, 2>() * C.transpose();
    S += 1e-12 * (1.0 + S.trace()) * Eigen::Matrix2d::Identity();
    const Eigen::Matrix2d W = S.inverse();
    const Eigen::Vector2d d = C * pr.relative.translation();
    const int ia = unknown[pr.robot_a], ib = unknown[pr.robot_b];
    // Residual t_b - t_a - d.
    if (ib >= 0) {
      A.block<2, 2>(2 * ib, 2 * ib) += W;
      rhs.segment<2>(2 * ib) += W * d;
    }
    if (ia >= 0) {
      A.block<2, 2>(2 * ia, 2 * ia) += W;
      rhs.segment<2>(2 * ia) -= W * d;
    }
    if (ia >= 0 && ib >= 0) {
      A.block<2, 2>(2 * ia, 2 * ib) -= W;
      A.block<2, 2>(2 * ib, 2 * ia) -= W;
    }
  }
  Eigen::LDLT<Eigen::MatrixXd> ldlt(A);
  const Eigen::VectorXd t = ldlt.solve(rhs);
  if (ldlt.info() != Eigen::Success || !t.allFinite()) {
    return Status::SolverFailure("translation least squares failed");
  }
  for (int r = 0; r < num_robots; ++r) {
    if (slot[r] < 0) continue;
    (*frames)[r].theta = heading[r];
    if (unknown[r] >= 0) {
      (*frames)[r].x = t(2 * unknown[r]);
      (*frames)[r].y = t(2 * unknown[r] + 1);
    }
  }
  return Status::Ok();
}

}  // namespace internal
}  // namespace rangepose
