#include "chain_smoother.h"

#include <ceres/cost_function.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>
#include <memory>

#include "input_checks.h"
#include "rangepose/core/range_model.h"
#include "rangepose/cost_functions/odometry_residual.h"
#include "rangepose/cost_functions/range_residual.h"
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
  const OdometryData& odo = *problem.odometry;
  const int n = static_cast<int>(problem.measurements.size());
  const double cos_relative = std::cos(relative.theta);
  const double sin_relative = std::sin(relative.theta);
  std::vector<Vector6d> predicted(n), filtered(n);
  std::vector<Matrix6d> predicted_cov(n), filtered_cov(n), transition(n);
  Vector6d x = Stack(odo.chains[0].poses[0], odo.chains[1].poses[0]);
  Matrix6d P = Matrix6d::Zero();  // the first poses are exact
  for (int k = 0; k < n; ++k) {
    transition[k] = Matrix6d::Identity();
    if (k > 0) {
      // Prediction: x_k = x_k-1 (+) d_k per robot, errors as in odometry.h.
      Matrix6d W = Matrix6d::Zero();
      Vector6d next;
      for (int r = 0; r < 2; ++r) {
        const std::vector<Pose2>& poses = odo.chains[r].poses;
        const Eigen::Matrix3d& Q = odo.chains[r].increment_covariances[k - 1];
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
    // Range update: z = |p + C v - u| (the range model unwhitened), with
    // dz/du = -n^T, dz/dv = n^T C, n = w / |w|. With lever arms u = t1 +
    // C(theta1) a1, v = t2 + C(theta2) a2, so du/dtheta1 = J C(theta1) a1
    // and dv/dtheta2 = J C(theta2) a2.
    const RangeMeasurement& m = problem.measurements[k];
    const Eigen::Vector2d a1 = OdometryAntenna(odo, 0, k);
    const Eigen::Vector2d a2 = OdometryAntenna(odo, 1, k);
    const bool lever = !a1.isZero(0.0) || !a2.isZero(0.0);
    Eigen::Vector2d u(x(0), x(1)), v(x(3), x(4));
    Eigen::Vector2d l1 = Eigen::Vector2d::Zero(), l2 = Eigen::Vector2d::Zero();
    if (lever) {
      l1 = PoseOf(x, 0).rotation() * a1;
      l2 = PoseOf(x, 1).rotation() * a2;
      u += l1;
      v += l2;
    }
    const RangeResidualTerms t = EvaluateRangeResidual(
        relative.x, relative.y, cos_relative, sin_relative, u.x(), u.y(), v.x(),
        v.y(), m.range, /*inv_sigma=*/1.0);
    if (t.distance > 1e-9 && variances[k] > 0.0) {
      Eigen::Matrix<double, 1, 6> H;
      H << -t.nx, -t.ny, 0.0, t.DVx(), t.DVy(), 0.0;
      if (lever) {
        H(2) = t.nx * l1.y() - t.ny * l1.x();         // -n^T J l1
        H(5) = -t.DVx() * l2.y() + t.DVy() * l2.x();  // n^T C J l2
      }
      const Vector6d PH = P * H.transpose();
      const double S = H.dot(PH.transpose()) + variances[k];
      const Vector6d K = PH / S;
      x -= K * t.residual;  // K (z - |w|)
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
  (*robot1)[0] = odo.chains[0].poses[0];
  (*robot2)[0] = odo.chains[1].poses[0];
}

namespace {

using Matrix63d = Eigen::Matrix<double, 6, 3>;
using Matrix64d = Eigen::Matrix<double, 6, 4>;
using RowMatrix3d = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

// Gauss-Newton normal equations of (5) plus the odometry terms over the
// free variables: the poses k >= 1 (z_k = [robot-1 pose_k, robot-2 pose_k])
// and, when it varies, the relative pose. Index 0 of the per-pose vectors
// is unused (the first poses are fixed).
struct NormalEquations {
  std::vector<Matrix6d> diagonal;      // H(z_k, z_k)
  std::vector<Matrix6d> off_diagonal;  // H(z_k, z_k+1)
  std::vector<Matrix63d> coupling;     // H(z_k, relative)
  std::vector<Vector6d> gradient;      // J_k^T r
  Eigen::Matrix3d relative_diagonal = Eigen::Matrix3d::Zero();
  Eigen::Vector3d relative_gradient = Eigen::Vector3d::Zero();
};

// The residual blocks, built once and evaluated at every step.
class ChainObjective {
 public:
  bool Build(const EstimationProblem& problem,
             const std::vector<double>& sigmas,
             const ceres::LossFunction* loss) {
    const OdometryData& odo = *problem.odometry;
    const int n = static_cast<int>(problem.measurements.size());
    loss_ = loss;
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector2d a1 = OdometryAntenna(odo, 0, k);
      const Eigen::Vector2d a2 = OdometryAntenna(odo, 1, k);
      ranges_.emplace_back(
          RangeResidual::Create(problem.measurements[k].range, sigmas[k]));
      if (!ranges_.back()) return false;
      if (!a1.isZero(0.0) || !a2.isZero(0.0)) {
        // The lever arms rotate with the pose blocks (range_residual.h).
        ranges_.back().reset(CreateAntennaRangeResidual(
            problem.measurements[k].range, sigmas[k], a1, a2));
        if (!ranges_.back()) return false;
      }
    }
    for (int r = 0; r < 2; ++r) {
      const std::vector<Pose2>& poses = odo.chains[r].poses;
      const std::vector<Eigen::Matrix3d>& covariances =
          odo.chains[r].increment_covariances;
      for (int k = 1; k < n; ++k) {
        odometry_[r].emplace_back(OdometryResidual::Create(
            Between(poses[k - 1], poses[k]), covariances[k - 1]));
        if (!odometry_[r].back()) return false;
      }
    }
    return true;
  }

  // The cost at (`relative`, `x`), and with `normal` its normal equations
  // (the relative pose's parts only when `vary_relative`). False when a
  // residual cannot be evaluated or is not finite.
  bool Evaluate(const double* relative, const std::vector<Vector6d>& x,
                bool vary_relative, double* cost,
                NormalEquations* normal) const {
    const int n = static_cast<int>(x.size());
    if (normal != nullptr) {
      normal->diagonal.assign(n, Matrix6d::Zero());
      normal->off_diagonal.assign(n, Matrix6d::Zero());
      normal->coupling.assign(n, Matrix63d::Zero());
      normal->gradient.assign(n, Vector6d::Zero());
      normal->relative_diagonal.setZero();
      normal->relative_gradient.setZero();
    }
    double total = 0.0;
    for (int k = 0; k < n; ++k) {
      // (5): one range between the two robots' poses at time k.
      const double* parameters[3] = {relative, x[k].data(), x[k].data() + 3};
      double residual;
      Eigen::RowVector3d Jr;
      Eigen::Matrix<double, 1, 6> Jz;
      double* jacobians[3] = {vary_relative ? Jr.data() : nullptr, Jz.data(),
                              Jz.data() + 3};
      if (!ranges_[k]->Evaluate(parameters, &residual,
                                normal != nullptr ? jacobians : nullptr) ||
          !std::isfinite(residual)) {
        return false;
      }
      double rho[3] = {residual * residual, 1.0, 0.0};
      if (loss_ != nullptr) loss_->Evaluate(residual * residual, rho);
      total += 0.5 * rho[0];
      if (normal == nullptr) continue;
      // Robust loss by reweighting (the first-order part of Ceres'
      // correction).
      const double w = rho[1];
      if (k > 0) {
        normal->diagonal[k] += w * Jz.transpose() * Jz;
        normal->gradient[k] += w * residual * Jz.transpose();
        if (vary_relative) normal->coupling[k] += w * Jz.transpose() * Jr;
      }
      if (vary_relative) {
        normal->relative_diagonal += w * Jr.transpose() * Jr;
        normal->relative_gradient += w * residual * Jr.transpose();
      }
    }
    for (int r = 0; r < 2; ++r) {
      for (int k = 1; k < n; ++k) {
        const double* parameters[2] = {x[k - 1].data() + 3 * r,
                                       x[k].data() + 3 * r};
        Eigen::Vector3d residual;
        RowMatrix3d Ja, Jb;
        double* jacobians[2] = {Ja.data(), Jb.data()};
        if (!odometry_[r][k - 1]->Evaluate(
                parameters, residual.data(),
                normal != nullptr ? jacobians : nullptr) ||
            !residual.allFinite()) {
          return false;
        }
        total += 0.5 * residual.squaredNorm();
        if (normal == nullptr) continue;
        normal->diagonal[k].block<3, 3>(3 * r, 3 * r) += Jb.transpose() * Jb;
        normal->gradient[k].segment<3>(3 * r) += Jb.transpose() * residual;
        if (k > 1) {
          normal->diagonal[k - 1].block<3, 3>(3 * r, 3 * r) +=
              Ja.transpose() * Ja;
          normal->gradient[k - 1].segment<3>(3 * r) +=
              Ja.transpose() * residual;
          normal->off_diagonal[k - 1].block<3, 3>(3 * r, 3 * r) +=
              Ja.transpose() * Jb;
        }
      }
    }
    *cost = total;
    return std::isfinite(total);
  }

 private:
  const ceres::LossFunction* loss_ = nullptr;
  std::vector<std::unique_ptr<ceres::CostFunction>> ranges_;
  std::vector<std::unique_ptr<ceres::CostFunction>> odometry_[2];
};

// The Levenberg-Marquardt step, (H + mu diag(H)) [dz; dr] = -g. The chain
// block H_zz is block tridiagonal: block forward elimination and back
// substitution solve it for -g_z and the three coupling columns H_zr at
// once; the relative pose's step comes from the 3 x 3 Schur complement
// H_rr - H_rz H_zz^-1 H_zr. False when a pivot is not positive definite.
bool SolveStep(const NormalEquations& h, bool vary_relative, double mu,
               std::vector<Vector6d>* step, Eigen::Vector3d* relative_step,
               Eigen::Matrix3d* schur_complement) {
  const int n = static_cast<int>(h.diagonal.size());
  std::vector<Eigen::LLT<Matrix6d>> pivots(n);
  std::vector<Matrix6d> eliminated(n);  // S_k^-1 H(z_k, z_k+1)
  std::vector<Matrix64d> rhs(n);        // S_k^-1 y_k, y = [-g_z, H_zr]
  for (int k = 1; k < n; ++k) {
    Matrix6d S = h.diagonal[k];
    S.diagonal() *= 1.0 + mu;
    rhs[k] << -h.gradient[k], h.coupling[k];
    if (k > 1) {
      S -= h.off_diagonal[k - 1].transpose() * eliminated[k - 1];
      rhs[k] -= h.off_diagonal[k - 1].transpose() * rhs[k - 1];
    }
    pivots[k].compute(S);
    if (pivots[k].info() != Eigen::Success) return false;
    rhs[k] = pivots[k].solve(rhs[k]);
    if (k + 1 < n) eliminated[k] = pivots[k].solve(h.off_diagonal[k]);
  }
  // Back substitution: u_k = S_k^-1 y_k - S_k^-1 H(z_k, z_k+1) u_k+1, so
  // that u = H_zz^-1 [-g_z, H_zr].
  for (int k = n - 2; k >= 1; --k) rhs[k] -= eliminated[k] * rhs[k + 1];
  relative_step->setZero();
  if (vary_relative) {
    Eigen::Matrix3d schur = h.relative_diagonal;
    schur.diagonal() *= 1.0 + mu;
    Eigen::Vector3d b = -h.relative_gradient;
    for (int k = 1; k < n; ++k) {
      schur -= h.coupling[k].transpose() * rhs[k].rightCols<3>();
      b -= h.coupling[k].transpose() * rhs[k].col(0);
    }
    const Eigen::LLT<Eigen::Matrix3d> llt(schur);
    if (llt.info() != Eigen::Success) return false;
    *schur_complement = schur;
    *relative_step = llt.solve(b);
  }
  step->assign(n, Vector6d::Zero());
  for (int k = 1; k < n; ++k) {
    (*step)[k] = rhs[k].col(0) - rhs[k].rightCols<3>() * *relative_step;
    if (!(*step)[k].allFinite()) return false;
  }
  return relative_step->allFinite();
}

}  // namespace

ChainRefinementSummary RefineOdometryChains(
    const EstimationProblem& problem, const std::vector<double>& sigmas,
    const ceres::LossFunction* loss, const ChainRefinementOptions& options,
    Pose2* relative, std::vector<Pose2>* robot1, std::vector<Pose2>* robot2) {
  ChainRefinementSummary summary;
  const int n = static_cast<int>(robot1->size());
  ChainObjective objective;
  if (n < 2 || !objective.Build(problem, sigmas, loss)) return summary;
  std::vector<Vector6d> x(n), trial(n), step;
  for (int k = 0; k < n; ++k) x[k] = Stack((*robot1)[k], (*robot2)[k]);
  double r[3] = {relative->x, relative->y, relative->theta}, trial_r[3];
  NormalEquations normal;
  double cost;
  if (!objective.Evaluate(r, x, options.vary_relative, &cost, &normal)) {
    return summary;
  }
  ++summary.evaluations;
  summary.initial_cost = cost;
  summary.ok = true;
  // Gauss-Newton first; Levenberg-Marquardt damping mu diag(H) only after a
  // rejected step: it grows by 2, 4, 8, ... on rejections in a row and
  // shrinks 3x on each accepted step.
  double mu = 0.0, nu = 2.0;
  int rejections = 0, settled = 0;
  while (summary.steps < options.max_steps &&
         rejections < options.max_consecutive_rejections) {
    Eigen::Vector3d dr;
    bool decreased = false;
    double trial_cost = cost;
    Eigen::Matrix3d schur;
    if (SolveStep(normal, options.vary_relative, mu, &step, &dr, &schur)) {
      trial[0] = x[0];
      for (int k = 1; k < n; ++k) {
        trial[k] = x[k] + step[k];
        trial[k](2) = WrapAngle(trial[k](2));
        trial[k](5) = WrapAngle(trial[k](5));
      }
      trial_r[0] = r[0] + dr(0);
      trial_r[1] = r[1] + dr(1);
      trial_r[2] = WrapAngle(r[2] + dr(2));
      ++summary.evaluations;
      decreased =
          objective.Evaluate(trial_r, trial, false, &trial_cost, nullptr) &&
          trial_cost < cost;
    }
    if (!decreased) {
      mu = mu == 0.0 ? 1e-6 : mu * nu;
      nu *= 2.0;
      ++rejections;
      continue;
    }
    rejections = 0;
    nu = 2.0;
    mu *= 0.3;
    if (mu < 1e-9) mu = 0.0;
    const double decrease = (cost - trial_cost) / cost;
    x.swap(trial);
    std::copy(trial_r, trial_r + 3, r);
    cost = trial_cost;
    ++summary.steps;
    const double change =
        std::hypot(dr(0), dr(1)) / options.length_scale + std::abs(dr(2));
    const bool small =
        change < options.relative_pose_tolerance ||
        dr.dot(schur * dr) < options.relative_pose_mahalanobis_tolerance;
    settled = options.vary_relative && small ? settled + 1 : 0;
    if (decrease < options.function_tolerance || settled >= 2 ||
        summary.steps >= options.max_steps) {
      break;
    }
    double same_cost;
    if (!objective.Evaluate(r, x, options.vary_relative, &same_cost, &normal)) {
      break;
    }
    ++summary.evaluations;
  }
  summary.final_cost = cost;
  // The marginal information at the returned point (undamped).
  if (options.vary_relative && summary.steps > 0) {
    double same_cost;
    Eigen::Vector3d dr;
    Eigen::Matrix3d schur;
    if (objective.Evaluate(r, x, true, &same_cost, &normal) &&
        SolveStep(normal, true, 0.0, &step, &dr, &schur)) {
      summary.relative_information = schur;
      summary.has_relative_information = true;
    }
  }
  *relative = Pose2{r[0], r[1], r[2]};
  for (int k = 1; k < n; ++k) {
    (*robot1)[k] = PoseOf(x[k], 0);
    (*robot2)[k] = PoseOf(x[k], 1);
  }
  return summary;
}

}  // namespace internal
}  // namespace rangepose
