#include "sdwls_profile.h"

#include <algorithm>
#include <cmath>

namespace rangepose {
namespace internal {
namespace {

// Q = T^T M T with m = T [r, x, y, 1], r = |p|^2, q = C^T p (eq. 13 lifted).
Eigen::Matrix4d HeadingQuadratic(const Matrix8d& M, double c, double s) {
  Eigen::Matrix<double, 8, 4> T = Eigen::Matrix<double, 8, 4>::Zero();
  T(0, 0) = 1.0;
  T(1, 1) = c, T(1, 2) = s;   // q1 = c x + s y
  T(2, 1) = -s, T(2, 2) = c;  // q2 = c y - s x
  T(3, 1) = 1.0;
  T(4, 2) = 1.0;
  T(5, 3) = c;
  T(6, 3) = s;
  T(7, 3) = 1.0;
  const Eigen::Matrix<double, 8, 4> MT = M * T;
  return T.transpose() * MT;
}

}  // namespace

ProfilePoint MinimizeOverTranslation(const Matrix8d& M, double theta) {
  ProfilePoint out;
  out.theta = theta;
  const Eigen::Matrix4d Q =
      HeadingQuadratic(M, std::cos(theta), std::sin(theta));
  // F = 1/2 w^T A w + b^T w + const, w = (r, p). Stationarity of
  // F + nu (|p|^2 - r): r = (nu - b0 - g^T p) / a and
  // (S + 2 nu I) p = -(b_p + g (nu - b0) / a), S = B - g g^T / a; the global
  // minimum has S + 2 nu I PSD, where phi(nu) = |p|^2 - r decreases.
  const double a = Q(0, 0);
  auto cost_at = [&Q](const Eigen::Vector2d& p) {
    const Eigen::Vector4d w(p.squaredNorm(), p.x(), p.y(), 1.0);
    return 0.5 * w.dot(Q * w);
  };
  if (!(a > 0.0)) {
    out.cost = cost_at(out.p);
    return out;
  }
  const Eigen::Vector2d g = Q.block<2, 1>(1, 0);
  const Eigen::Matrix2d S = Q.block<2, 2>(1, 1) - g * g.transpose() / a;
  const double b0 = Q(0, 3);
  const Eigen::Vector2d bp = Q.block<2, 1>(1, 3);
  const double mean = 0.5 * (S(0, 0) + S(1, 1));
  const double radius = std::hypot(0.5 * (S(0, 0) - S(1, 1)), S(0, 1));
  const double nu_lo = -0.5 * (mean - radius);
  const double scale = std::max(
      {std::abs(nu_lo), mean + radius, std::abs(b0), bp.norm(), 1e-300});

  Eigen::Vector2d p;
  auto phi = [&](double nu, double* derivative) {
    Eigen::Matrix2d K = S;
    K(0, 0) += 2.0 * nu;
    K(1, 1) += 2.0 * nu;
    const double det = K(0, 0) * K(1, 1) - K(0, 1) * K(1, 0);
    Eigen::Matrix2d Kinv;
    Kinv << K(1, 1), -K(0, 1), -K(1, 0), K(0, 0);
    Kinv /= det;
    const Eigen::Vector2d h = bp + g * ((nu - b0) / a);
    p = -(Kinv * h);
    const double r = (nu - b0 - g.dot(p)) / a;
    const Eigen::Vector2d dp = Kinv * (-g / a - 2.0 * p);
    const double dr = (1.0 - g.dot(dp)) / a;
    *derivative = 2.0 * p.dot(dp) - dr;
    return p.squaredNorm() - r;
  };

  // Bracket the root of phi on (nu_lo, inf), then safeguarded Newton.
  double lo = nu_lo, hi = nu_lo + scale;
  double d = 0.0;
  for (int k = 0; k < 100 && phi(hi, &d) >= 0.0; ++k) {
    lo = hi;
    hi = nu_lo + (hi - nu_lo) * 4.0;
  }
  double nu = hi;
  double f = phi(nu, &d);
  for (int it = 0; it < 100; ++it) {
    if (f > 0.0)
      lo = nu;
    else
      hi = nu;
    double next = nu - f / d;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (std::abs(next - nu) <= 1e-15 * (std::abs(nu) + scale) ||
        hi - lo <= 1e-15 * (std::abs(nu) + scale)) {
      nu = next;
      f = phi(nu, &d);
      break;
    }
    nu = next;
    f = phi(nu, &d);
  }
  out.p = p;
  out.cost = cost_at(p);
  return out;
}

ProfilePoint RefineProfileMinimum(const Matrix8d& M, double lo, double hi,
                                  int iterations) {
  constexpr double kGolden = 0.6180339887498949;
  double x1 = hi - kGolden * (hi - lo), x2 = lo + kGolden * (hi - lo);
  ProfilePoint p1 = MinimizeOverTranslation(M, x1);
  ProfilePoint p2 = MinimizeOverTranslation(M, x2);
  for (int it = 0; it < iterations; ++it) {
    if (p1.cost < p2.cost) {
      hi = x2;
      x2 = x1, p2 = p1;
      x1 = hi - kGolden * (hi - lo);
      p1 = MinimizeOverTranslation(M, x1);
    } else {
      lo = x1;
      x1 = x2, p1 = p2;
      x2 = lo + kGolden * (hi - lo);
      p2 = MinimizeOverTranslation(M, x2);
    }
  }
  return p1.cost < p2.cost ? p1 : p2;
}

}  // namespace internal
}  // namespace rangepose
