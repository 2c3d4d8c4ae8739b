// The three-range minimal solver (Trawny & Roumeliotis, ICRA 2010, system
// (2a-b) with N = 3).
//
// Derivation. Shift the frames so that measurement 1 is at the origins and
// scale by the data's size L:
//   U_i = (u_i - u_1) / L,  V_i = (v_i - v_1) / L,  Z_i = z_i / L,
//   P = (p + C v_1 - u_1) / L,
// so that w_i / L = P + C V_i - U_i and equation 1 reads |P|^2 = Z_1^2. Write
// points of the plane as complex numbers and z = e^{i theta} (C V = z V).
// Subtracting equation 1 from equations 2 and 3 (eq. 2a):
//   conj(P) a_i + P conj(a_i) = r_i,   i = 2, 3,
//   a_i = z V_i - U_i,
//   r_i = Z_i^2 - Z_1^2 - |V_i|^2 - |U_i|^2 + conj(U_i) V_i z
//         + U_i conj(V_i) / z,
// linear in (X, Y) = (conj(P), P) with coefficients that are Laurent
// polynomials in z (on |z| = 1, conj(z) = 1 / z). Cramer's rule:
//   D = a_2 conj(a_3) - a_3 conj(a_2)           (powers z^-1 .. z^1),
//   X = N_X / D,  N_X = r_2 conj(a_3) - r_3 conj(a_2)   (z^-2 .. z^1),
//   Y = N_Y / D,  N_Y = a_2 r_3 - a_3 r_2               (z^-1 .. z^2).
// Substituting into equation 1, X Y = Z_1^2:
//   f(z) = N_X N_Y - Z_1^2 D^2 = sum_{k=-3..3} f_k z^k = 0.
// On the unit circle D = 2i cross(a_2, a_3) is imaginary and N_X = -conj(N_Y),
// so f = Z_1^2 |D|^2 - |N_Y|^2 is a real trigonometric polynomial of degree 3
// (f_-k = conj(f_k)): z^3 f(z) is a degree-6 polynomial, whose 6 roots are the
// 6 complex solutions of (2a-b); its roots on the unit circle are the real
// headings. They are found as the real roots of a real degree-6 polynomial:
// with theta = theta_0 + psi, t = tan(psi / 2), e^{i psi} = (1 + it)/(1 - it),
//   (1 + t^2)^3 f = sum_k f_k e^{ik theta_0} (1 + it)^{3+k} (1 - it)^{3-k},
// whose leading coefficient is f(theta_0 + pi). theta_0 + pi is put where
// |f| is largest among 8 equally spaced headings (8 samples determine a
// degree-3 trigonometric polynomial), so no root is near t = infinity: no
// heading (theta = pi included) is special, unlike the plain tan(theta / 2)
// substitution. The real roots are isolated between the critical points
// (recursively, the roots of the derivatives) and refined by safeguarded
// Newton steps. Each heading gives P = N_Y / D (or, where D = 0, the two
// points of the rank-1 2 x 2 system's line of solutions on the circle
// |P| = Z_1), then Newton steps on the three squared-range equations polish
// (P, theta).
#include "rangepose/globalinit/three_range_solver.h"

#include <Eigen/Core>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <string>

namespace rangepose {
namespace {

using Complex = std::complex<double>;

// A Laurent polynomial sum_{k=-3..3} c[k + 3] z^k. Every product formed
// below stays within these powers (see the degree counts above).
using Laurent = std::array<Complex, 7>;
constexpr int kOffset = 3;

Laurent Zero() {
  Laurent p;
  p.fill(Complex(0.0, 0.0));
  return p;
}

// c0 + c1 z + cm1 / z.
Laurent Linear(Complex c0, Complex c1, Complex cm1) {
  Laurent p = Zero();
  p[kOffset] = c0;
  p[kOffset + 1] = c1;
  p[kOffset - 1] = cm1;
  return p;
}

Laurent Multiply(const Laurent& a, const Laurent& b) {
  Laurent p = Zero();
  for (int i = 0; i < 7; ++i) {
    if (a[i] == 0.0) continue;
    for (int j = 0; j < 7; ++j) {
      const int k = i + j - kOffset;
      if (k >= 0 && k < 7) p[k] += a[i] * b[j];
    }
  }
  return p;
}

Laurent Subtract(const Laurent& a, const Laurent& b) {
  Laurent p;
  for (int i = 0; i < 7; ++i) p[i] = a[i] - b[i];
  return p;
}

Laurent Scale(const Laurent& a, double s) {
  Laurent p;
  for (int i = 0; i < 7; ++i) p[i] = s * a[i];
  return p;
}

double MaxAbs(const Laurent& a) {
  double m = 0.0;
  for (const Complex& c : a) m = std::max(m, std::abs(c));
  return m;
}

Complex Evaluate(const Laurent& a, Complex z) {
  // Horner on z^3 a(z), then divide by z^3 (|z| = 1 here).
  Complex value(0.0, 0.0);
  for (int i = 6; i >= 0; --i) value = value * z + a[i];
  return value / (z * z * z);
}

Complex ToComplex(const Eigen::Vector2d& v) { return Complex(v.x(), v.y()); }

bool Finite(const RangeMeasurement& m) {
  return m.u.allFinite() && m.v.allFinite() && std::isfinite(m.range) &&
         m.range > 0.0;
}

// Normalised data (see the derivation): index 0 is measurement 1.
struct Normalized {
  std::array<Eigen::Vector2d, 3> U, V;
  std::array<double, 3> Z;
};

// Residuals r_i = |P + C V_i - U_i|^2 - Z_i^2 and their magnitude scale
// |w_i|^2 + Z_i^2 (what the subtraction cancels).
void Residuals(const Normalized& d, const Eigen::Vector3d& x,
               Eigen::Vector3d* r, Eigen::Matrix3d* jacobian,
               Eigen::Vector3d* scale) {
  const double c = std::cos(x(2)), s = std::sin(x(2));
  Eigen::Matrix2d C;
  C << c, -s, s, c;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector2d Cv = C * d.V[i];
    const Eigen::Vector2d w = x.head<2>() + Cv - d.U[i];
    (*r)(i) = w.squaredNorm() - d.Z[i] * d.Z[i];
    if (scale != nullptr) (*scale)(i) = w.squaredNorm() + d.Z[i] * d.Z[i];
    if (jacobian != nullptr) {
      // d w / d theta = J C V = (-Cv_y, Cv_x).
      jacobian->row(i) << 2.0 * w.x(), 2.0 * w.y(),
          2.0 * (-w.x() * Cv.y() + w.y() * Cv.x());
    }
  }
}

// Newton on the three squared-range equations (2a) in (P, theta). Returns
// the largest relative residual |r_i| / (|w_i|^2 + Z_i^2) at the end.
double Polish(const Normalized& d, Eigen::Vector3d* x) {
  constexpr int kMaxIterations = 8;
  Eigen::Vector3d r, scale;
  Eigen::Matrix3d jac;
  for (int it = 0; it < kMaxIterations; ++it) {
    Residuals(d, *x, &r, &jac, &scale);
    if (r.cwiseAbs().maxCoeff() <= 1e-15 * scale.maxCoeff()) break;
    const Eigen::Vector3d step = jac.partialPivLu().solve(-r);
    if (!step.allFinite() || step.norm() > 1.0) break;  // not converging.
    *x += step;
    if (step.norm() < 1e-15) break;
  }
  Residuals(d, *x, &r, nullptr, &scale);
  double worst = 0.0;
  for (int i = 0; i < 3; ++i)
    worst = std::max(worst, std::abs(r(i)) / scale(i));
  return std::isfinite(worst) ? worst : 1.0;
}

// A real polynomial sum_{j=0..n} c[j] t^j of degree n <= 6.
struct RealPolynomial {
  std::array<double, 7> c{};
  int n = 0;

  double operator()(double t) const {
    double value = c[n];
    for (int j = n - 1; j >= 0; --j) value = value * t + c[j];
    return value;
  }
  RealPolynomial Derivative() const {
    RealPolynomial d;
    d.n = std::max(0, n - 1);
    for (int j = 1; j <= n; ++j) d.c[j - 1] = j * c[j];
    return d;
  }
};

// The root of p in [a, b], where p(a) and p(b) differ in sign and p is
// monotone: Newton steps, falling back to bisection when a step leaves the
// bracket.
double BracketedRoot(const RealPolynomial& p, const RealPolynomial& dp,
                     double a, double b) {
  double fa = p(a);
  double t = 0.5 * (a + b);
  for (int it = 0; it < 100; ++it) {
    const double ft = p(t);
    if (ft == 0.0) return t;
    if ((ft < 0.0) == (fa < 0.0)) {
      a = t;
      fa = ft;
    } else {
      b = t;
    }
    const double slope = dp(t);
    double next = t - ft / slope;
    if (!(next > a && next < b)) next = 0.5 * (a + b);  // also NaN.
    if (std::abs(next - t) <= 1e-15 * std::max(1.0, std::abs(t))) {
      return next;
    }
    t = next;
  }
  return t;
}

// Real roots of p in (lo, hi), ascending, by recursion on the derivative:
// between consecutive critical points p is monotone. A critical point where
// |p| is below `tiny` (a double root, or a near-double one split into a
// complex pair by rounding) counts as a root too; the Newton polish on the
// range equations decides.
int RealRoots(const RealPolynomial& p, double lo, double hi, double tiny,
              std::array<double, 12>* roots) {
  int count = 0;
  if (p.n == 0) return 0;
  if (p.n == 1) {
    const double t = -p.c[0] / p.c[1];
    if (t > lo && t < hi) (*roots)[count++] = t;
    return count;
  }
  const RealPolynomial dp = p.Derivative();
  std::array<double, 12> critical;
  const int num_critical = RealRoots(dp, lo, hi, 0.0, &critical);
  double a = lo, fa = p(lo);
  for (int k = 0; k <= num_critical; ++k) {
    const double b = k < num_critical ? critical[k] : hi;
    const double fb = p(b);
    if ((fa < 0.0) != (fb < 0.0)) {
      (*roots)[count++] = BracketedRoot(p, dp, a, b);
    } else if (k < num_critical && std::abs(fb) <= tiny) {
      (*roots)[count++] = b;
    }
    a = b;
    fa = fb;
  }
  return count;
}

// (1 + it)^{3+k} (1 - it)^{3-k}, k = -3..3, as polynomials in t.
using ComplexPolynomial = std::array<Complex, 7>;
const std::array<ComplexPolynomial, 7>& HalfAngleBasis() {
  static const std::array<ComplexPolynomial, 7> basis = [] {
    std::array<ComplexPolynomial, 7> b;
    for (int k = -3; k <= 3; ++k) {
      ComplexPolynomial q;
      q.fill(Complex(0.0, 0.0));
      q[0] = 1.0;
      int degree = 0;
      for (int f = 0; f < 6; ++f) {
        const Complex root_coeff =
            f < 3 + k ? Complex(0.0, 1.0) : Complex(0.0, -1.0);
        for (int j = degree + 1; j >= 1; --j) q[j] += root_coeff * q[j - 1];
        ++degree;
      }
      b[k + 3] = q;
    }
    return b;
  }();
  return basis;
}

// Relative tolerances.
constexpr double kZeroCoefficient = 1e-12;  // D or f vanishing identically.
constexpr double kDoubleRoot = 1e-10;       // |f| at a critical point.
constexpr double kSingularD = 1e-9;         // |D(z)| / max |D_k|.
constexpr double kAccept = 1e-9;            // relative residual kept.
constexpr double kDuplicate = 1e-7;         // normalised pose distance.

}  // namespace

Status SolveThreeRanges(const RangeMeasurement& a, const RangeMeasurement& b,
                        const RangeMeasurement& c, std::vector<Pose2>* poses) {
  if (poses == nullptr) {
    return Status::InvalidArgument("SolveThreeRanges: poses is null");
  }
  poses->clear();
  const RangeMeasurement* m[3] = {&a, &b, &c};
  for (int i = 0; i < 3; ++i) {
    if (!Finite(*m[i])) {
      return Status::InvalidArgument(
          "SolveThreeRanges: measurement " + std::to_string(i) +
          " has a non-finite u or v, or a range that is not finite and > 0");
    }
  }

  // Normalise (see the derivation at the top).
  Normalized d;
  double L = 0.0;
  for (int i = 0; i < 3; ++i) {
    d.U[i] = m[i]->u - a.u;
    d.V[i] = m[i]->v - a.v;
    L = std::max({L, d.U[i].norm(), d.V[i].norm(), m[i]->range});
  }
  for (int i = 0; i < 3; ++i) {
    d.U[i] /= L;
    d.V[i] /= L;
    d.Z[i] = m[i]->range / L;
  }
  constexpr double kCoincide = 1e-12;
  if (std::max(d.V[1].norm(), d.V[2].norm()) <= kCoincide ||
      std::max(d.U[1].norm(), d.U[2].norm()) <= kCoincide) {
    return Status::Unobservable(
        "SolveThreeRanges: one robot's three positions coincide, so the "
        "heading is not determined (any rotation about that point fits)");
  }

  // Laurent coefficients of a_i, conj(a_i), r_i (i = 2, 3), then D, N_X, N_Y
  // and f.
  Laurent A[2], Ac[2], R[2];
  for (int k = 0; k < 2; ++k) {
    const Complex U = ToComplex(d.U[k + 1]), V = ToComplex(d.V[k + 1]);
    const double K =
        d.Z[k + 1] * d.Z[k + 1] - d.Z[0] * d.Z[0] - std::norm(V) - std::norm(U);
    A[k] = Linear(-U, V, 0.0);
    Ac[k] = Linear(-std::conj(U), 0.0, std::conj(V));
    R[k] = Linear(K, std::conj(U) * V, U * std::conj(V));
  }
  const Laurent D = Subtract(Multiply(A[0], Ac[1]), Multiply(A[1], Ac[0]));
  const Laurent NX = Subtract(Multiply(R[0], Ac[1]), Multiply(R[1], Ac[0]));
  const Laurent NY = Subtract(Multiply(A[0], R[1]), Multiply(A[1], R[0]));
  const double d_scale = MaxAbs(D);
  if (d_scale <= kZeroCoefficient) {
    return Status::SolverFailure(
        "SolveThreeRanges: degenerate geometry: the differences of the range "
        "equations are linearly dependent in the translation for every "
        "heading (e.g. both robots' positions collinear with equal spacing "
        "ratios); use another triple");
  }
  const Laurent NXNY = Multiply(NX, NY);
  const Laurent DD = Scale(Multiply(D, D), d.Z[0] * d.Z[0]);
  Laurent f = Subtract(NXNY, DD);
  const double f_scale = std::max(MaxAbs(NXNY), MaxAbs(DD));
  if (MaxAbs(f) <= kZeroCoefficient * f_scale) {
    return Status::Unobservable(
        "SolveThreeRanges: the three ranges fit a continuum of headings (the "
        "eliminated polynomial vanishes identically)");
  }
  // f is real on the circle: enforce f_-k = conj(f_k) against rounding.
  for (int k = 0; k <= kOffset; ++k) {
    const Complex avg = 0.5 * (f[kOffset + k] + std::conj(f[kOffset - k]));
    f[kOffset + k] = avg;
    f[kOffset - k] = std::conj(avg);
  }
  f[kOffset] = f[kOffset].real();

  // theta_0 + pi at the largest |f| of 8 samples, then the real polynomial
  // (1 + t^2)^3 f in t = tan((theta - theta_0) / 2).
  double theta_far = 0.0, f_far = 0.0;
  for (int k = 0; k < 8; ++k) {
    const double theta = -M_PI + 2.0 * M_PI * k / 8.0;
    const double value = Evaluate(f, std::polar(1.0, theta)).real();
    if (std::abs(value) > std::abs(f_far)) {
      f_far = value;
      theta_far = theta;
    }
  }
  const double theta0 = theta_far - M_PI;
  RealPolynomial poly;
  poly.n = 6;
  const std::array<ComplexPolynomial, 7>& basis = HalfAngleBasis();
  for (int k = -3; k <= 3; ++k) {
    const Complex coeff = f[kOffset + k] * std::polar(1.0, k * theta0);
    for (int j = 0; j <= 6; ++j) {
      poly.c[j] += (coeff * basis[k + 3][j]).real();
    }
  }
  double poly_scale = 0.0;
  for (double c : poly.c) poly_scale = std::max(poly_scale, std::abs(c));
  // |c_6| = |f(theta_0 + pi)| is the largest sample; a polynomial this
  // unbalanced (c_6 ~ 0 relative to the rest) only arises when the samples
  // are all ~0, which the f == 0 check above rules out.
  double bound = 0.0;  // Cauchy's bound on the roots.
  for (int j = 0; j < 6; ++j) {
    bound = std::max(bound, std::abs(poly.c[j] / poly.c[6]));
  }
  bound = 1.0 + bound;
  std::array<double, 12> t_roots;
  const int num_roots =
      RealRoots(poly, -bound, bound, kDoubleRoot * poly_scale, &t_roots);

  // Candidates (P, theta) from the real roots in t.
  // At most 6 real roots in t, each with up to two candidates (D = 0).
  std::array<Eigen::Vector3d, 12> found;
  std::array<double, 12> found_residual;
  int num_found = 0;
  auto try_candidate = [&](Eigen::Vector3d x) {
    const double residual = Polish(d, &x);
    if (!(residual <= kAccept) || !x.allFinite()) return;
    x(2) = WrapAngle(x(2));
    for (int j = 0; j < num_found; ++j) {
      const double dist = std::max((x.head<2>() - found[j].head<2>()).norm(),
                                   std::abs(WrapAngle(x(2) - found[j](2))));
      if (dist <= kDuplicate) {
        if (residual < found_residual[j]) {
          found[j] = x;
          found_residual[j] = residual;
        }
        return;
      }
    }
    if (num_found == static_cast<int>(found.size())) return;
    found[num_found] = x;
    found_residual[num_found] = residual;
    ++num_found;
  };
  for (int j = 0; j < num_roots; ++j) {
    const double theta = WrapAngle(theta0 + 2.0 * std::atan(t_roots[j]));
    const Complex z = std::polar(1.0, theta);
    const Complex Dz = Evaluate(D, z);
    if (std::abs(Dz) > kSingularD * d_scale) {
      const Complex P = Evaluate(NY, z) / Dz;  // Y = P.
      try_candidate(Eigen::Vector3d(P.real(), P.imag(), theta));
      continue;
    }
    // D(z) = 0: the real system 2 P . a_i = r_i (i = 2, 3) has rank 1. Its
    // solutions are P0 + t n (n a unit normal of the row); |P| = Z_1 gives
    // t = +-sqrt(Z_1^2 - |P0|^2).
    Eigen::Vector2d row(0.0, 0.0);
    double rhs = 0.0;
    for (int k = 0; k < 2; ++k) {
      const Complex ak = Evaluate(A[k], z);
      const Eigen::Vector2d a2(2.0 * ak.real(), 2.0 * ak.imag());
      if (a2.norm() > row.norm()) {
        row = a2;
        rhs = Evaluate(R[k], z).real();
      }
    }
    if (row.norm() <= kZeroCoefficient) continue;
    const Eigen::Vector2d P0 = row * (rhs / row.squaredNorm());
    const Eigen::Vector2d n = Eigen::Vector2d(-row.y(), row.x()).normalized();
    const double t =
        std::sqrt(std::max(0.0, d.Z[0] * d.Z[0] - P0.squaredNorm()));
    for (double sign : {1.0, -1.0}) {
      const Eigen::Vector2d P = P0 + sign * t * n;
      try_candidate(Eigen::Vector3d(P.x(), P.y(), theta));
    }
  }

  // More than 6 distinct exact solutions only when the data are within
  // rounding of a continuum: keep the 6 that fit best.
  std::array<int, 12> order;
  for (int j = 0; j < num_found; ++j) order[j] = j;
  if (num_found > kMaxThreeRangeSolutions) {
    std::sort(order.begin(), order.begin() + num_found, [&](int i, int j) {
      return found_residual[i] < found_residual[j];
    });
    num_found = kMaxThreeRangeSolutions;
  }
  // Back to the caller's frames: p = L P + u_1 - C v_1.
  for (int j = 0; j < num_found; ++j) {
    const Eigen::Vector3d& x = found[order[j]];
    const Eigen::Vector2d p =
        L * x.head<2>() + a.u - RotationMatrix(x(2)) * a.v;
    poses->push_back(Pose2{p.x(), p.y(), WrapAngle(x(2))});
  }
  return Status::Ok();
}

}  // namespace rangepose
