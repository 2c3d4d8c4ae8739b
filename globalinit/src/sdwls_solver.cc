#include "rangepose/globalinit/sdwls_solver.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <string>

#include "rangepose/core/sigma_floor.h"
#include "rangepose/core/validation.h"
#include "rangepose/globalinit/three_range_solver.h"
#include "sdwls_kernel.h"
#include "sdwls_profile.h"
#include "sdwls_template.inc"
#include "squared_residual_covariance.h"

namespace rangepose {
namespace {

namespace tmpl = internal::sdwls_template;

// Roots kept after polishing on M, before the residual-based polish.
constexpr double kLooseAcceptTolerance = 1e-4;
using Complex = std::complex<double>;

// max_k |g_k| / (|J|^T |M| |m|)_k: the gradient of (13), i.e. 2 x (14a-b),
// relative to the magnitude of its terms.
double RelativeGradient(const Matrix8d& M, const Pose2& pose,
                        Eigen::Vector3d* gradient, Eigen::Matrix3d* hessian) {
  SdWlsCostDerivatives(M, pose, gradient, hessian);
  const double c = std::cos(pose.theta), s = std::sin(pose.theta);
  const Vector8d m = LiftPose(pose).cwiseAbs();
  const Vector8d Mm = M.cwiseAbs() * m;
  const double ax = std::abs(pose.x), ay = std::abs(pose.y);
  Eigen::Vector3d scale;
  scale(0) =
      2 * ax * Mm(0) + (std::abs(c) + std::abs(s)) * (Mm(1) + Mm(2)) + Mm(3);
  scale(1) =
      2 * ay * Mm(0) + (std::abs(c) + std::abs(s)) * (Mm(1) + Mm(2)) + Mm(4);
  scale(2) = (m(1) + m(2)) * (Mm(1) + Mm(2)) + std::abs(s) * Mm(5) +
             std::abs(c) * Mm(6);
  double residual = 0.0;
  for (int k = 0; k < 3; ++k) {
    residual = std::max(residual,
                        std::abs((*gradient)(k)) / std::max(scale(k), 1e-300));
  }
  return residual;
}

// Newton's method on (13) from a root of the polynomial system.
Pose2 Polish(const Matrix8d& M, Pose2 pose, int max_iterations) {
  for (int it = 0; it < max_iterations; ++it) {
    Eigen::Vector3d g;
    Eigen::Matrix3d H;
    SdWlsCostDerivatives(M, pose, &g, &H);
    const Eigen::Vector3d step = H.fullPivLu().solve(-g);
    if (!step.allFinite() || step.norm() > 0.5) break;  // not converging
    pose.x += step(0);
    pose.y += step(1);
    pose.theta = WrapAngle(pose.theta + step(2));
    if (step.norm() < 1e-13 * (1.0 + pose.translation().norm())) break;
  }
  return pose;
}

}  // namespace

bool SdWlsOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* message) {
    if (error != nullptr) *error = message;
    return false;
  };
  if (max_polish_iterations < 0) {
    return fail("max_polish_iterations must be >= 0");
  }
  if (!(real_root_tolerance > 0.0 && real_root_tolerance < 1.0)) {
    return fail("real_root_tolerance must be in (0, 1)");
  }
  if (!(stationary_tolerance > 0.0 && stationary_tolerance < 1.0)) {
    return fail("stationary_tolerance must be in (0, 1)");
  }
  if (!(duplicate_tolerance > 0.0 && duplicate_tolerance < 1.0)) {
    return fail("duplicate_tolerance must be in (0, 1)");
  }
  if (check_headings < 0 || check_headings > 100000) {
    return fail("check_headings must be in [0, 100000]");
  }
  return true;
}

namespace {

// Adds `point` to `points` unless a root already there polished to the same
// place (within `tolerance`, relative); then the better converged one stays.
void MergeStationaryPoint(const SdWlsStationaryPoint& point, double tolerance,
                          std::vector<SdWlsStationaryPoint>* points) {
  for (SdWlsStationaryPoint& other : *points) {
    const double distance =
        std::hypot(other.pose.x - point.pose.x, other.pose.y - point.pose.y) +
        std::abs(WrapAngle(other.pose.theta - point.pose.theta));
    if (distance < tolerance * (1.0 + point.pose.translation().norm())) {
      if (point.polynomial_residual < other.polynomial_residual) other = point;
      return;
    }
  }
  points->push_back(point);
}

void SortByCost(std::vector<SdWlsStationaryPoint>* points) {
  std::sort(points->begin(), points->end(),
            [](const SdWlsStationaryPoint& a, const SdWlsStationaryPoint& b) {
              return a.cost < b.cost;
            });
}

// The real stationary points of 1/2 [m;1]^T M [m;1]; roots whose polished
// relative gradient is below `accept_tolerance` are kept.
int StationaryPointsOfDataMatrix(const Matrix8d& M, const SdWlsOptions& options,
                                 double accept_tolerance,
                                 std::vector<SdWlsStationaryPoint>* points,
                                 bool* full_decomposition) {
  points->clear();
  if (!M.allFinite()) return -1;
  // The roots do not depend on the scale of M; keep the coefficients O(1).
  const double scale = M.cwiseAbs().maxCoeff();
  if (!(scale > 0.0)) return -1;
  const Matrix8d Ms = M / scale;

  constexpr int kN = internal::kSdWlsBasisSize;
  static_assert(kN == tmpl::kNumBasis, "kernel and template disagree");
  double values_re[kN], values_im[kN], vectors_re[kN * kN], vectors_im[kN * kN];
  bool full = false;
  const int count = internal::SdWlsActionRoots(
      Ms.data(), options.real_root_tolerance, options.real_roots_only,
      values_re, values_im, vectors_re, vectors_im, &full);
  if (full_decomposition != nullptr) *full_decomposition = full;
  if (count < 0) return -1;

  for (int k = 0; k < count; ++k) {
    // Real solutions give real eigenvalues (cos(theta)) with real
    // eigenvectors; nearly real pairs (full decomposition only) are
    // projected and polished too.
    auto v = [&](int i) {
      return Complex(vectors_re[k * kN + i], vectors_im[k * kN + i]);
    };
    const Complex one = v(tmpl::kBasisOne);
    if (!(std::abs(one) > 1e-300)) continue;
    auto value = [&](int index, double factor) {
      return (factor * v(index) / one).real();
    };
    const double x = 0.5 * value(tmpl::kBasisRP, tmpl::kFactorRP);
    const double y = -0.5 * value(tmpl::kBasisSP, tmpl::kFactorSP);
    const double c = 0.5 * value(tmpl::kBasisRZ, tmpl::kFactorRZ);
    const double s = -0.5 * value(tmpl::kBasisSZ, tmpl::kFactorSZ);
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(c) ||
        !std::isfinite(s)) {
      continue;
    }
    if (std::abs(std::hypot(c, s) - 1.0) > options.real_root_tolerance) {
      continue;  // not on the unit circle: a complex solution
    }
    Pose2 root{x, y, std::atan2(s, c)};

    SdWlsStationaryPoint point;
    Eigen::Vector3d gradient;
    Eigen::Matrix3d hessian;
    point.unpolished_residual = RelativeGradient(Ms, root, &gradient, &hessian);
    point.pose = Polish(Ms, root, options.max_polish_iterations);
    point.polynomial_residual =
        RelativeGradient(Ms, point.pose, &gradient, &hessian);
    if (!(point.polynomial_residual < accept_tolerance)) {
      // In a cluster of eigenvalues the eigenvector (hence x, y) is far less
      // accurate than the eigenvalue: start again from the heading alone,
      // with the translation that minimises (13) there.
      const internal::ProfilePoint at =
          internal::MinimizeOverTranslation(Ms, root.theta);
      point.pose = Polish(Ms, Pose2{at.p.x(), at.p.y(), root.theta},
                          options.max_polish_iterations);
      point.polynomial_residual =
          RelativeGradient(Ms, point.pose, &gradient, &hessian);
    }
    if (!(point.polynomial_residual < accept_tolerance)) continue;
    point.cost = SdWlsCost(M, point.pose);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> curvature(
        hessian, Eigen::EigenvaluesOnly);
    point.is_minimum = curvature.eigenvalues()(0) > 0.0;

    // Merge roots that polished to the same point.
    MergeStationaryPoint(point, options.duplicate_tolerance, points);
  }
  SortByCost(points);
  return tmpl::kNumBasis;
}

}  // namespace

int SdWlsStationaryPoints(const Matrix8d& M, const SdWlsOptions& options,
                          std::vector<SdWlsStationaryPoint>* points,
                          bool* full_decomposition) {
  return StationaryPointsOfDataMatrix(M, options, options.stationary_tolerance,
                                      points, full_decomposition);
}

namespace {

// The SD-WLS cost (13) evaluated from the residuals themselves (no lifting),
// so that it keeps full precision when the cost is near zero or the robots
// are far from their frames' origins. W = R'^-1 (eq. 22).
class ResidualModel {
 public:
  // `variances` are the range variances R_ii (for z'_i, eq. 21); `covariance`
  // is R' (eq. 22) or R'_eff (second pass), in the same units.
  ResidualModel(const std::vector<RangeMeasurement>& measurements,
                const Eigen::VectorXd& variances,
                const internal::SquaredResidualCovariance& covariance)
      : measurements_(measurements), covariance_(covariance) {
    const Eigen::Index n = static_cast<Eigen::Index>(measurements.size());
    z_sq_.resize(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      z_sq_(i) = SquaredRangeMeasurement(measurements[i].range, variances(i));
    }
    weights_ = covariance.marginal_variances().cwiseInverse();
    full_ = !covariance.is_diagonal();
  }

  // With diagonal R, ranges with sigma below `sigma_floor` (normalised
  // units) are classified as precise (see IsMinimum).
  void SetSigmaFloor(const std::vector<RangeMeasurement>& measurements,
                     double sigma_floor) {
    if (full_) return;
    precise_.assign(measurements.size(), false);
    floor_weights_ = weights_;
    for (size_t i = 0; i < measurements.size(); ++i) {
      const double sigma = measurements[i].sigma;
      if (sigma < sigma_floor) {
        precise_[i] = true;
        const double ratio = sigma / sigma_floor;
        floor_weights_(static_cast<Eigen::Index>(i)) *= ratio * ratio;
      }
    }
  }

  // Cost (13), and its gradient and Hessian in (x, y, theta). Returns the
  // gradient relative to the magnitude of its terms (2 x (14a-b)).
  double Evaluate(const Pose2& pose, double* cost, Eigen::Vector3d* gradient,
                  Eigen::Matrix3d* hessian) const {
    const Eigen::Index n = z_sq_.size();
    const Eigen::Matrix2d C = pose.rotation();
    Eigen::Matrix2d JC;
    JC << -C(1, 0), -C(1, 1), C(0, 0), C(0, 1);  // J C
    const Eigen::Vector2d p = pose.translation();
    // W e: a full R' needs all residuals first; a diagonal one does not.
    Eigen::VectorXd We;
    if (full_) {
      Eigen::VectorXd e(n);
      for (Eigen::Index i = 0; i < n; ++i) {
        const RangeMeasurement& m = measurements_[i];
        e(i) = (p + C * m.v - m.u).squaredNorm() - z_sq_(i);
      }
      We = covariance_.Solve(e);
      *cost = 0.5 * e.dot(We);
    } else {
      *cost = 0.0;
    }
    gradient->setZero();
    hessian->setZero();
    Eigen::Vector3d scale = Eigen::Vector3d::Zero();
    Eigen::MatrixXd D(full_ ? n : 0, 3);
    for (Eigen::Index i = 0; i < n; ++i) {
      const RangeMeasurement& m = measurements_[i];
      const Eigen::Vector2d Cv = C * m.v;
      const Eigen::Vector2d w = p + Cv - m.u;
      const Eigen::Vector2d JCv = JC * m.v;
      double We_i;
      if (full_) {
        We_i = We(i);
      } else {
        const double e_i = w.squaredNorm() - z_sq_(i);
        We_i = weights_(i) * e_i;
        *cost += 0.5 * e_i * We_i;
      }
      Eigen::Vector3d de;  // eq. (14): d e_i / d(p, theta)
      de << 2.0 * w, 2.0 * w.dot(JCv);
      *gradient += We_i * de;
      // Second derivatives of e_i, weighted by (W e)_i.
      (*hessian)(0, 0) += 2.0 * We_i;
      (*hessian)(1, 1) += 2.0 * We_i;
      hessian->block<2, 1>(0, 2) += 2.0 * We_i * JCv;
      (*hessian)(2, 2) += 2.0 * We_i * (JCv.squaredNorm() - w.dot(Cv));
      // Gauss-Newton part.
      if (full_) {
        D.row(i) = de.transpose();
      } else {
        *hessian += weights_(i) * de * de.transpose();
      }
      // Magnitude of the terms: |W e| and the parts of e_i.
      const double magnitude =
          std::abs(We_i) +
          weights_(i) *
              ((p - m.u).squaredNorm() + Cv.squaredNorm() + std::abs(z_sq_(i)));
      scale += magnitude * de.cwiseAbs();
    }
    hessian->block<1, 2>(2, 0) = hessian->block<2, 1>(0, 2).transpose();
    if (full_) {
      const Eigen::MatrixXd whitened = covariance_.Whiten(D);
      *hessian += whitened.transpose() * whitened;
    }
    double relative = 0.0;
    for (int k = 0; k < 3; ++k) {
      relative = std::max(
          relative, std::abs((*gradient)(k)) / std::max(scale(k), 1e-300));
    }
    return relative;
  }

  // With precise ranges (SetSigmaFloor) (13) is, to rounding, the other
  // ranges' cost F_o constrained to e_j = 0 for the precise ranges j: their
  // Hessian is 1e21 times larger along the de_j and all rounding in the
  // other directions, and W e of a precise range is rounding noise times
  // its weight. So the stationary points are the KKT points of that
  // problem, with the multipliers lambda_j in place of W e. At `pose`:
  // g_o = dF_o, G = [de_j], e_j, the multipliers from g_o + G lambda = 0
  // (least squares), the Hessian of the Lagrangian H_L (plus de_j de_j^T at
  // the floor's weight, which makes it positive definite exactly when H_L
  // is on the constraints' tangent space), and the magnitudes of the terms
  // of g_o and of e_j (for relative tests).
  struct Constrained {
    Eigen::Vector3d g_other = Eigen::Vector3d::Zero();
    Eigen::Vector3d g_scale = Eigen::Vector3d::Zero();
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();  // H_L + floor's de de^T
    Eigen::Matrix3d H_L = Eigen::Matrix3d::Zero();
    Eigen::MatrixXd G;
    Eigen::VectorXd e, e_scale, lambda;
  };
  Constrained Linearize(const Pose2& pose) const {
    const Eigen::Matrix2d C = pose.rotation();
    Eigen::Matrix2d JC;
    JC << -C(1, 0), -C(1, 1), C(0, 0), C(0, 1);
    const Eigen::Vector2d p = pose.translation();
    Constrained out;
    const Eigen::Index k_count = static_cast<Eigen::Index>(
        std::count(precise_.begin(), precise_.end(), true));
    out.G.resize(3, k_count);
    out.e.resize(k_count);
    out.e_scale.resize(k_count);
    std::vector<Eigen::Matrix3d> d2e_precise;
    for (size_t i = 0; i < measurements_.size(); ++i) {
      const Eigen::Index k = static_cast<Eigen::Index>(i);
      const RangeMeasurement& m = measurements_[i];
      const Eigen::Vector2d Cv = C * m.v;
      const Eigen::Vector2d w = p + Cv - m.u;
      const Eigen::Vector2d JCv = JC * m.v;
      const double e = w.squaredNorm() - z_sq_(k);
      Eigen::Vector3d de;  // eq. (14)
      de << 2.0 * w, 2.0 * w.dot(JCv);
      Eigen::Matrix3d d2e = Eigen::Matrix3d::Zero();
      d2e(0, 0) = d2e(1, 1) = 2.0;
      d2e.block<2, 1>(0, 2) = 2.0 * JCv;
      d2e.block<1, 2>(2, 0) = 2.0 * JCv.transpose();
      d2e(2, 2) = 2.0 * (JCv.squaredNorm() - w.dot(Cv));
      const double magnitude =
          (p - m.u).squaredNorm() + Cv.squaredNorm() + std::abs(z_sq_(k));
      if (precise_[i]) {
        const Eigen::Index j = static_cast<Eigen::Index>(d2e_precise.size());
        out.G.col(j) = de;
        out.e(j) = e;
        out.e_scale(j) = magnitude;
        d2e_precise.push_back(d2e);
        out.H += floor_weights_(k) * de * de.transpose();
      } else {
        out.g_other += weights_(k) * e * de;
        out.g_scale += weights_(k) * (std::abs(e) + magnitude) * de.cwiseAbs();
        out.H_L += weights_(k) * (de * de.transpose() + e * d2e);
      }
    }
    out.lambda = out.G.completeOrthogonalDecomposition().solve(-out.g_other);
    for (size_t j = 0; j < d2e_precise.size(); ++j) {
      out.H_L += out.lambda(static_cast<Eigen::Index>(j)) * d2e_precise[j];
    }
    out.H += out.H_L;
    return out;
  }

  // The relative KKT residual: the Lagrangian's gradient over the other
  // ranges' terms, and each e_j over its terms.
  static double KktResidual(const Constrained& c) {
    const Eigen::Vector3d g = c.g_other + c.G * c.lambda;
    double r = 0.0;
    for (int k = 0; k < 3; ++k) {
      r = std::max(r, std::abs(g(k)) / std::max(c.g_scale(k), 1e-300));
    }
    for (Eigen::Index j = 0; j < c.e.size(); ++j) {
      r = std::max(r, std::abs(c.e(j)) / std::max(c.e_scale(j), 1e-300));
    }
    return r;
  }

  // Newton steps on the KKT conditions, [H_L G; G^T 0] [dx; dl] =
  // -[g_o + G lambda; e], with backtracking on the KKT residual; fills the
  // point's cost (from the true weights), residual and curvature.
  void RefineConstrained(int max_iterations,
                         SdWlsStationaryPoint* point) const {
    Constrained c = Linearize(point->pose);
    double residual = KktResidual(c);
    const Eigen::Index k_count = c.e.size();
    for (int it = 0; it < max_iterations && residual > 1e-15; ++it) {
      Eigen::MatrixXd K = Eigen::MatrixXd::Zero(3 + k_count, 3 + k_count);
      Eigen::VectorXd rhs(3 + k_count);
      K.topLeftCorner<3, 3>() = c.H_L;
      K.topRightCorner(3, k_count) = c.G;
      K.bottomLeftCorner(k_count, 3) = c.G.transpose();
      rhs.head<3>() = -(c.g_other + c.G * c.lambda);
      rhs.tail(k_count) = -c.e;
      const Eigen::VectorXd step = K.fullPivLu().solve(rhs);
      if (!step.allFinite()) break;
      bool improved = false;
      for (double fraction = 1.0; fraction > 0.1 && !improved;
           fraction *= 0.5) {
        Pose2 next = point->pose;
        next.x += fraction * step(0);
        next.y += fraction * step(1);
        next.theta = WrapAngle(next.theta + fraction * step(2));
        const Constrained next_c = Linearize(next);
        const double next_residual = KktResidual(next_c);
        if (next_residual < residual) {
          point->pose = next;
          residual = next_residual;
          c = next_c;
          improved = true;
        }
      }
      if (!improved) break;
    }
    double cost = 0.0;
    Eigen::Vector3d g;
    Eigen::Matrix3d H;
    Evaluate(point->pose, &cost, &g, &H);
    point->cost = cost;
    point->polynomial_residual = residual;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> curvature(
        c.H, Eigen::EigenvaluesOnly);
    point->is_minimum = curvature.eigenvalues()(0) > 0.0;
  }

  // Newton steps on the residual form of (13); fills cost, residual and
  // curvature of `point`.
  void Refine(int max_iterations, SdWlsStationaryPoint* point) const {
    if (!precise_.empty()) {
      RefineConstrained(max_iterations, point);
      return;
    }
    double cost = 0.0;
    Eigen::Vector3d g;
    Eigen::Matrix3d H;
    double residual = Evaluate(point->pose, &cost, &g, &H);
    for (int it = 0; it < max_iterations && residual > 1e-15; ++it) {
      const Eigen::Vector3d step = H.fullPivLu().solve(-g);
      if (!step.allFinite()) break;
      // Backtrack on the relative gradient: near a nearly double root a full
      // Newton step can overshoot.
      bool improved = false;
      for (double fraction = 1.0; fraction > 0.1 && !improved;
           fraction *= 0.5) {
        Pose2 next = point->pose;
        next.x += fraction * step(0);
        next.y += fraction * step(1);
        next.theta = WrapAngle(next.theta + fraction * step(2));
        double next_cost = 0.0;
        Eigen::Vector3d next_g;
        Eigen::Matrix3d next_H;
        const double next_residual =
            Evaluate(next, &next_cost, &next_g, &next_H);
        if (next_residual < residual) {
          point->pose = next;
          residual = next_residual;
          cost = next_cost;
          g = next_g;
          H = next_H;
          improved = true;
        }
      }
      if (!improved) break;
    }
    point->cost = cost;
    point->polynomial_residual = residual;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> curvature(
        H, Eigen::EigenvaluesOnly);
    point->is_minimum = curvature.eigenvalues()(0) > 0.0;
  }

 private:
  const std::vector<RangeMeasurement>& measurements_;
  const internal::SquaredResidualCovariance& covariance_;
  Eigen::VectorXd z_sq_, weights_;
  bool full_ = false;
  // Precise ranges (below the sigma floor) and the floor's weights.
  std::vector<bool> precise_;
  Eigen::VectorXd floor_weights_;
};

// Translation and scale that bring the data to unit spread (applied to u,
// v and the ranges), and the inverse map of the answer.
struct Normalization {
  Eigen::Vector2d u_mean = Eigen::Vector2d::Zero();
  Eigen::Vector2d v_mean = Eigen::Vector2d::Zero();
  double length = 1.0;

  std::vector<RangeMeasurement> Apply(
      const std::vector<RangeMeasurement>& measurements) const {
    std::vector<RangeMeasurement> out(measurements);
    for (RangeMeasurement& m : out) {
      m.u = (m.u - u_mean) / length;
      m.v = (m.v - v_mean) / length;
      m.range /= length;
      m.sigma /= length;
    }
    return out;
  }
  // p + C v - u with v = length v' + v_mean, u = length u' + u_mean.
  Pose2 Unapply(const Pose2& pose) const {
    const Eigen::Vector2d p = length * pose.translation() + u_mean -
                              RotationMatrix(pose.theta) * v_mean;
    return Pose2{p.x(), p.y(), pose.theta};
  }
};

Normalization ComputeNormalization(
    const std::vector<RangeMeasurement>& measurements) {
  Normalization n;
  const double count = static_cast<double>(measurements.size());
  for (const RangeMeasurement& m : measurements) {
    n.u_mean += m.u / count;
    n.v_mean += m.v / count;
  }
  double sum = 0.0;
  for (const RangeMeasurement& m : measurements) {
    sum += (m.u - n.u_mean).squaredNorm() + (m.v - n.v_mean).squaredNorm() +
           m.range * m.range;
  }
  n.length = std::sqrt(sum / (3.0 * count));
  if (!(n.length > 0.0) || !std::isfinite(n.length)) n.length = 1.0;
  return n;
}

// R' (eq. 22) plus, for the second pass, G_u P_u G_u^T + G_v P_v G_v^T
// linearised at `at` (docs/odometry.md, "Second pass"), in the caller's
// units.
Eigen::MatrixXd SecondPassSquaredCovariance(
    const std::vector<RangeMeasurement>& measurements,
    const Eigen::MatrixXd* range_covariance,
    const OdometryPositionCovariance& odometry, const Pose2& at) {
  const Eigen::Index n = static_cast<Eigen::Index>(measurements.size());
  Eigen::VectorXd ranges(n);
  for (Eigen::Index i = 0; i < n; ++i) ranges(i) = measurements[i].range;
  Eigen::MatrixXd R(n, n);
  if (range_covariance != nullptr) {
    R = *range_covariance;
  } else {
    R.setZero();
    for (Eigen::Index i = 0; i < n; ++i) {
      R(i, i) = measurements[i].sigma * measurements[i].sigma;
    }
  }
  Eigen::MatrixXd squared = SquaredRangeCovariance(ranges, R);
  const Eigen::Matrix2d C = at.rotation();
  Eigen::MatrixXd Gu = Eigen::MatrixXd::Zero(n, 2 * n);
  Eigen::MatrixXd Gv = Eigen::MatrixXd::Zero(n, 2 * n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const RangeMeasurement& m = measurements[i];
    const Eigen::Vector2d w = at.Transform(m.v) - m.u;
    Gu.block<1, 2>(i, 2 * i) = -2.0 * w.transpose();     // d e_sd,i / d u_i
    Gv.block<1, 2>(i, 2 * i) = 2.0 * w.transpose() * C;  // d e_sd,i / d v_i
  }
  squared += Gu * odometry.robot1 * Gu.transpose() +
             Gv * odometry.robot2 * Gv.transpose();
  return 0.5 * (squared + squared.transpose());
}

// The second pass's odometry, in one of its two forms.
struct SecondPassInput {
  const OdometryPositionCovariance* dense = nullptr;
  const OdometryChain* robot1 = nullptr;
  const OdometryChain* robot2 = nullptr;
  Pose2 at;  // the linearisation point (pass 1's answer)
};

Status ValidateSecondPass(const SecondPassInput& input,
                          const std::vector<RangeMeasurement>& measurements) {
  const size_t n = measurements.size();
  if (!std::isfinite(input.at.x) || !std::isfinite(input.at.y) ||
      !std::isfinite(input.at.theta)) {
    return Status::InvalidArgument(
        "the linearisation point of the second pass is not finite");
  }
  if (input.dense != nullptr) {
    const Eigen::Index n2 = 2 * static_cast<Eigen::Index>(n);
    for (const Eigen::MatrixXd* P :
         {&input.dense->robot1, &input.dense->robot2}) {
      if (P->rows() != n2 || P->cols() != n2 || !P->allFinite()) {
        return Status::InvalidArgument(
            "odometry position covariance must be a finite 2N x 2N matrix "
            "(N = " +
            std::to_string(n) + ")");
      }
    }
    return Status::Ok();
  }
  const OdometryChain* chains[2] = {input.robot1, input.robot2};
  for (int r = 0; r < 2; ++r) {
    const std::string robot = "robot " + std::to_string(r + 1) + " ";
    if (chains[r]->poses.size() != n) {
      return Status::InvalidArgument(
          robot + "odometry: need one pose per measurement (got " +
          std::to_string(chains[r]->poses.size()) + " for " +
          std::to_string(n) + " measurements)");
    }
    const Status s = ValidateOdometryChain(chains[r]->poses,
                                           chains[r]->increment_covariances);
    if (!s.ok()) return Status::InvalidArgument(robot + s.message());
    for (size_t i = 0; i < n; ++i) {
      const RangeMeasurement& m = measurements[i];
      const Eigen::Vector2d& position = r == 0 ? m.u : m.v;
      const double tol = 1e-9 * (1.0 + m.u.norm() + m.v.norm());
      if ((chains[r]->poses[i].translation() - position).norm() > tol) {
        return Status::InvalidArgument(
            "measurements[" + std::to_string(i) + "]: " + robot +
            "odometry pose's position must equal " + (r == 0 ? "u" : "v"));
      }
    }
  }
  return Status::Ok();
}

// The covariance of the squared-distance residuals in normalised units
// (`length` is the normalisation's length scale): R' (eq. 22) for pass 1,
// R'_eff for the second pass.
Status ResidualCovariance(const std::vector<RangeMeasurement>& measurements,
                          const Eigen::MatrixXd* range_covariance,
                          const SecondPassInput* second_pass, double length,
                          internal::SquaredResidualCovariance* out) {
  using internal::SquaredResidualCovariance;
  const Eigen::Index n = static_cast<Eigen::Index>(measurements.size());
  const double length4 = std::pow(length, 4);
  Eigen::VectorXd ranges(n), variances(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    ranges(i) = measurements[i].range;
    const double var = range_covariance != nullptr
                           ? (*range_covariance)(i, i)
                           : measurements[i].sigma * measurements[i].sigma;
    variances(i) = SquaredRangeVariance(ranges(i), var);
  }
  if (second_pass != nullptr && second_pass->dense == nullptr &&
      range_covariance == nullptr) {
    // O(N) along the chains.
    *out = SquaredResidualCovariance::Chain(
        variances, *second_pass->robot1, *second_pass->robot2, second_pass->at);
  } else if (second_pass != nullptr) {
    OdometryPositionCovariance dense;
    const OdometryPositionCovariance* positions = second_pass->dense;
    if (positions == nullptr) {
      // Correlated ranges make S dense anyway.
      if (!PropagateOdometryCovariance(
               second_pass->robot1->poses,
               second_pass->robot1->increment_covariances, nullptr,
               &dense.robot1)
               .ok() ||
          !PropagateOdometryCovariance(
               second_pass->robot2->poses,
               second_pass->robot2->increment_covariances, nullptr,
               &dense.robot2)
               .ok()) {
        return Status::InvalidArgument("invalid odometry chain");
      }
      positions = &dense;
    }
    const Status s = SquaredResidualCovariance::Dense(
        SecondPassSquaredCovariance(measurements, range_covariance, *positions,
                                    second_pass->at),
        out);
    if (!s.ok()) {
      return Status::InvalidArgument(
          "R'_eff of the second pass is not positive definite; check the "
          "odometry covariances");
    }
  } else if (range_covariance != nullptr) {
    const Status s = SquaredResidualCovariance::Dense(
        SquaredRangeCovariance(ranges, *range_covariance), out);
    if (!s.ok()) {
      return Status::InvalidArgument(
          "range_covariance gives a squared-range covariance R' (eq. 22) "
          "that is not positive definite");
    }
  } else {
    *out = SquaredResidualCovariance::Diagonal(variances);
  }
  out->Scale(1.0 / length4);
  return Status::Ok();
}

// The self-check (docs/sdwls_template.md, "Self-check"). The heading profile
// g(theta) = min_p F of (13) (on the lifted form M, exact per heading) is
// sampled at K headings; with the answer's heading theta*, a sample with
// g < g(theta*) - tol proves the root set lost the global minimum. Then the
// lowest sampled minima are refined (golden section on g, Newton on the
// residuals) and merged into `points`. Returns a failure when the check
// still fails afterwards (or repair is off).
Status SelfCheck(const Matrix8d& M, const ResidualModel& model,
                 const SdWlsOptions& options, double relative_tolerance,
                 std::vector<SdWlsStationaryPoint>* points, bool* repaired) {
  const double scale = M.cwiseAbs().maxCoeff();
  const Matrix8d Ms = M / scale;
  const int k_count = options.check_headings;
  const double step = 2.0 * M_PI / k_count;
  // Samples on a fixed grid (an answer's own heading needs no sample).
  constexpr int kMaxStackSamples = 256;
  internal::ProfilePoint stack_samples[kMaxStackSamples];
  std::vector<internal::ProfilePoint> heap_samples;
  internal::ProfilePoint* samples = stack_samples;
  if (k_count > kMaxStackSamples) {
    heap_samples.resize(k_count);
    samples = heap_samples.data();
  }
  int lowest = 0;
  for (int k = 0; k < k_count; ++k) {
    samples[k] = internal::MinimizeOverTranslation(Ms, -M_PI + k * step);
    if (samples[k].cost < samples[lowest].cost) lowest = k;
  }
  auto tolerance = [relative_tolerance](const internal::ProfilePoint& at) {
    const double r = 1.0 + at.p.squaredNorm();
    return relative_tolerance * std::abs(at.cost) + 1e-13 * r * r;
  };
  // (13) on the lifted form at the answer, as the samples are.
  auto answer_cost = [&]() {
    return points->empty() ? std::numeric_limits<double>::infinity()
                           : SdWlsCost(Ms, points->front().pose);
  };
  // A sampled local minimum k predicts the profile's minimum near it by the
  // parabola through samples k - 1, k, k + 1 (never above g_k).
  auto predicted = [&](int k) {
    const double gm = samples[(k + k_count - 1) % k_count].cost;
    const double g0 = samples[k].cost;
    const double gp = samples[(k + 1) % k_count].cost;
    if (g0 > gm || g0 > gp) return std::numeric_limits<double>::infinity();
    const double curvature = gp - 2.0 * g0 + gm;
    if (!(curvature > 0.0)) return g0;
    return g0 - (gp - gm) * (gp - gm) / (8.0 * curvature);
  };
  // A suspect sampled minimum is first re-evaluated at its parabola's
  // vertex (one exact profile value) before any refinement.
  auto confirmed = [&](int k, double answer) {
    if (!(predicted(k) < answer - tolerance(samples[k]))) return false;
    if (samples[k].cost < answer - tolerance(samples[k])) return true;
    const double gm = samples[(k + k_count - 1) % k_count].cost;
    const double g0 = samples[k].cost;
    const double gp = samples[(k + 1) % k_count].cost;
    const double curvature = gp - 2.0 * g0 + gm;
    const double offset =
        curvature > 0.0 ? std::clamp(0.5 * (gm - gp) / curvature, -1.0, 1.0)
                        : 0.0;
    const internal::ProfilePoint vertex =
        internal::MinimizeOverTranslation(Ms, samples[k].theta + offset * step);
    return vertex.cost < answer - tolerance(vertex);
  };
  auto check_passes = [&](double answer) {
    return samples[lowest].cost >= answer - tolerance(samples[lowest]);
  };
  double answer = answer_cost();
  bool suspect = !check_passes(answer);
  for (int k = 0; k < k_count && !suspect; ++k) suspect = confirmed(k, answer);
  if (!suspect) return Status::Ok();

  if (options.repair) {
    const Pose2 before = points->empty() ? Pose2() : points->front().pose;
    const bool had_answer = !points->empty();
    // Discrete local minima of the sampled profile below the answer, lowest
    // first; the first few are refined.
    constexpr int kMaxRepairs = 3;
    int picked[kMaxRepairs];
    int num_picked = 0;
    for (int round = 0; round < kMaxRepairs; ++round) {
      int best = -1;
      for (int k = 0; k < k_count; ++k) {
        if (std::find(picked, picked + num_picked, k) != picked + num_picked) {
          continue;
        }
        if (!confirmed(k, answer)) continue;
        if (best < 0 || predicted(k) < predicted(best)) best = k;
      }
      if (best < 0) break;
      picked[num_picked++] = best;
    }
    for (int j = 0; j < num_picked; ++j) {
      const double theta = samples[picked[j]].theta;
      const internal::ProfilePoint refined =
          internal::RefineProfileMinimum(Ms, theta - step, theta + step, 40);
      SdWlsStationaryPoint point;
      point.pose =
          Pose2{refined.p.x(), refined.p.y(), WrapAngle(refined.theta)};
      point.pose = Polish(Ms, point.pose, options.max_polish_iterations);
      model.Refine(options.max_polish_iterations, &point);
      if (!(point.polynomial_residual < options.stationary_tolerance)) continue;
      MergeStationaryPoint(point, options.duplicate_tolerance, points);
    }
    SortByCost(points);
    answer = answer_cost();
    if (check_passes(answer)) {
      const Pose2& now = points->front().pose;
      *repaired =
          !had_answer ||
          std::hypot(now.x - before.x, now.y - before.y) +
                  std::abs(WrapAngle(now.theta - before.theta)) >
              options.duplicate_tolerance * (1.0 + now.translation().norm());
      return Status::Ok();
    }
  }
  const internal::ProfilePoint& low = samples[lowest];
  std::string message =
      "SD-WLS self-check: the heading profile of (13) at theta = " +
      std::to_string(low.theta) + " rad is below the best stationary point " +
      "found; the root set of the action matrix is incomplete";
  message +=
      options.repair ? " and the repair did not converge" : " (repair is off)";
  return Status::SolverFailure(message);
}

constexpr char kSingularTemplateMessage[] =
    "the SD-WLS elimination template is numerically singular; the motion "
    "may be degenerate (e.g. the robots move in rigid formation)";

SdWlsResult Solve(const std::vector<RangeMeasurement>& measurements,
                  const Eigen::MatrixXd* range_covariance,
                  const SdWlsOptions& options,
                  const SecondPassInput* second_pass = nullptr) {
  SdWlsResult result;
  std::string error;
  if (!options.IsValid(&error)) {
    result.status = Status::InvalidArgument("SdWlsOptions: " + error);
    return result;
  }
  result.status =
      ValidateMeasurements(measurements, 3,
                           /*check_sigma=*/range_covariance == nullptr);
  if (result.status.ok() && range_covariance != nullptr) {
    result.status = ValidateRangeCovariance(
        *range_covariance, static_cast<int>(measurements.size()));
  }
  if (result.status.ok() && second_pass != nullptr) {
    result.status = ValidateSecondPass(*second_pass, measurements);
  }
  if (result.status.ok()) result.status = CheckRotationObservable(measurements);
  if (!result.status.ok()) return result;

  const Normalization normalization =
      options.normalize ? ComputeNormalization(measurements) : Normalization();
  const std::vector<RangeMeasurement> normalized =
      normalization.Apply(measurements);
  const double length2 = normalization.length * normalization.length;
  const Eigen::Index n = static_cast<Eigen::Index>(normalized.size());
  Eigen::VectorXd variances(n);  // R_ii, normalised units
  for (Eigen::Index i = 0; i < n; ++i) {
    variances(i) = range_covariance != nullptr
                       ? (*range_covariance)(i, i) / length2
                       : normalized[i].sigma * normalized[i].sigma;
  }
  internal::SquaredResidualCovariance covariance;
  result.status =
      ResidualCovariance(measurements, range_covariance, second_pass,
                         normalization.length, &covariance);
  if (!result.status.ok()) return result;
  Matrix8d M;
  bool sigma_floored = false;
  double sigma_floor = 0.0;
  if (covariance.is_diagonal()) {
    // The relative sigma floor (rangepose/core/sigma_floor.h) for M and the
    // classification of stationary points only: weights spanning more than
    // 1e6 would leave the other rows below M's rounding (one sigma = 1e-12
    // among 0.05 spans 2.5e21). The residual polish below uses the true
    // weights.
    std::vector<double> sigmas(static_cast<size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) sigmas[i] = normalized[i].sigma;
    const double floor = RelativeSigmaFloor(sigmas);
    if (HasSigmaBelowFloor(sigmas)) {
      sigma_floored = true;
      sigma_floor = floor;
      std::vector<RangeMeasurement> floored(normalized);
      for (RangeMeasurement& m : floored) m.sigma = std::max(m.sigma, floor);
      M = SdWlsDataMatrix(floored);
    } else {
      M = SdWlsDataMatrix(normalized);
    }
  } else {
    // M = A^T S^-1 A through the whitened rows [a_i; b_i] (eq. 13).
    Eigen::MatrixXd rows(n, 8);
    for (Eigen::Index i = 0; i < n; ++i) {
      rows.row(i) = LiftedResidualRow(normalized[i].u, normalized[i].v,
                                      SquaredRangeMeasurement(
                                          normalized[i].range, variances(i)))
                        .transpose();
    }
    const Eigen::MatrixXd whitened = covariance.Whiten(rows);
    M = whitened.transpose() * whitened;
  }

  // Roots polished on M first (cheap), then on the residuals themselves:
  // the lifted form loses digits to cancellation near zero cost.
  std::vector<SdWlsStationaryPoint> candidates;
  result.num_complex_solutions =
      StationaryPointsOfDataMatrix(M, options, kLooseAcceptTolerance,
                                   &candidates, &result.full_decomposition);
  const bool singular_template = result.num_complex_solutions < 0;
  if (singular_template && options.check_headings == 0) {
    result.status = Status::SolverFailure(kSingularTemplateMessage);
    return result;
  }
  if (n == 3) {
    // The minimal problem: its exact solutions (three_range_solver.h) are
    // the zero-cost minima of (13), found also where the action matrix
    // loses them (far field). z'_i = d_i^2 there (eq. 21).
    std::vector<RangeMeasurement> exact(normalized);
    for (Eigen::Index i = 0; i < n; ++i) {
      exact[i].range = std::sqrt(std::max(
          SquaredRangeMeasurement(normalized[i].range, variances(i)), 0.0));
    }
    std::vector<Pose2> poses;
    if (SolveThreeRanges(exact[0], exact[1], exact[2], &poses).ok()) {
      for (const Pose2& pose : poses) {
        SdWlsStationaryPoint point;
        point.pose = pose;
        candidates.push_back(point);
      }
    }
  }
  if (options.root_set_hook_for_testing != nullptr) {
    options.root_set_hook_for_testing(&candidates);
  }
  ResidualModel model(normalized, variances, covariance);
  if (sigma_floored) model.SetSigmaFloor(normalized, sigma_floor);
  for (SdWlsStationaryPoint& point : candidates) {
    model.Refine(options.max_polish_iterations, &point);
    if (!(point.polynomial_residual < options.stationary_tolerance)) continue;
    MergeStationaryPoint(point, options.duplicate_tolerance,
                         &result.stationary_points);
  }
  SortByCost(&result.stationary_points);
  if (options.check_headings > 0) {
    // With the floor, M's minimum is near, not at, the true one.
    result.status = SelfCheck(M, model, options, sigma_floored ? 1e-4 : 1e-8,
                              &result.stationary_points, &result.repaired);
    // An empty root set keeps the messages below.
    if (!result.status.ok() && !result.stationary_points.empty()) {
      return result;
    }
    result.status = Status::Ok();
  }
  for (SdWlsStationaryPoint& point : result.stationary_points) {
    point.pose = normalization.Unapply(point.pose);
  }
  result.num_real_solutions = static_cast<int>(result.stationary_points.size());
  if (result.stationary_points.empty() && singular_template) {
    result.status = Status::SolverFailure(kSingularTemplateMessage);
    return result;
  }
  if (result.stationary_points.empty()) {
    result.status = Status::SolverFailure(
        "no real stationary point of the SD-WLS cost was found to full "
        "precision: the geometry is nearly degenerate (robots that barely "
        "move, move in rigid formation or along one line, or are far apart "
        "compared with how far they move); collect measurements over more "
        "varied motion");
    return result;
  }
  result.pose = result.stationary_points.front().pose;
  result.cost = result.stationary_points.front().cost;
  return result;
}

}  // namespace

SdWlsResult SolveSdWls(const std::vector<RangeMeasurement>& measurements,
                       const SdWlsOptions& options) {
  return Solve(measurements, nullptr, options);
}

SdWlsResult SolveSdWls(const std::vector<RangeMeasurement>& measurements,
                       const Eigen::MatrixXd& range_covariance,
                       const SdWlsOptions& options) {
  return Solve(measurements, &range_covariance, options);
}

SdWlsResult SolveSdWlsSecondPass(
    const std::vector<RangeMeasurement>& measurements,
    const Eigen::MatrixXd* range_covariance,
    const OdometryPositionCovariance& odometry, const Pose2& first_pass,
    const SdWlsOptions& options) {
  SecondPassInput input;
  input.dense = &odometry;
  input.at = first_pass;
  return Solve(measurements, range_covariance, options, &input);
}

SdWlsResult SolveSdWlsSecondPass(
    const std::vector<RangeMeasurement>& measurements,
    const Eigen::MatrixXd* range_covariance, const OdometryChain& robot1,
    const OdometryChain& robot2, const Pose2& first_pass,
    const SdWlsOptions& options) {
  SecondPassInput input;
  input.robot1 = &robot1;
  input.robot2 = &robot2;
  input.at = first_pass;
  return Solve(measurements, range_covariance, options, &input);
}

}  // namespace rangepose
