// The SD-WLS numerical kernel: template fill, elimination and the real
// 28 x 28 eigenproblem (see sdwls_kernel.h).
#include "sdwls_kernel.h"

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>

#include "sdwls_template.inc"

namespace rangepose {
namespace internal {
namespace {

namespace tmpl = internal::sdwls_template;
using Complex = std::complex<double>;
using Matrix8d = Eigen::Matrix<double, 8, 8>;
using Matrix8c = Eigen::Matrix<Complex, 8, 8>;
using ActionMatrix = Eigen::Matrix<double, tmpl::kNumBasis, tmpl::kNumBasis>;

// [m;1] = T n with n = [P Pb, P/z, Pb z, P, Pb, z, 1/z, 1]
// (docs/sdwls_template.md, "Toric coordinates"): q1 + i q2 = P / z,
// q1 - i q2 = Pb z, x + iy = P, c + is = z.
Matrix8c ToricChangeOfVariables() {
  const Complex half(0.5, 0.0), ihalf(0.0, 0.5);
  Matrix8c T = Matrix8c::Zero();
  T(0, 0) = 1.0;                      // x^2 + y^2 = P Pb
  T(1, 1) = half, T(1, 2) = half;     // q1
  T(2, 1) = -ihalf, T(2, 2) = ihalf;  // q2
  T(3, 3) = half, T(3, 4) = half;     // x
  T(4, 3) = -ihalf, T(4, 4) = ihalf;  // y
  T(5, 5) = half, T(5, 6) = half;     // c
  T(6, 5) = -ihalf, T(6, 6) = ihalf;  // s
  T(7, 7) = 1.0;
  return T;
}

constexpr int kTemplateSize = tmpl::kNumRows * tmpl::kNumColumns;
struct TemplateBuffer {
  alignas(64) double data[tmpl::kNumRows][tmpl::kNumColumns];
};

TemplateBuffer& ThreadTemplate() {
  thread_local TemplateBuffer buffer;
  return buffer;
}

// Gaussian elimination with partial pivoting of the template's first
// kNumRows columns, applied to the whole rows (so the basis columns become
// L^-1 P C_B), skipping zero multipliers (the template is 22% non-zero);
// then back substitution with the trailing kNumReducible block of U.
// Returns false on a zero pivot or a non-finite result.
// The clones need x86-64 and GCC's ifunc (glibc on Linux); elsewhere (ARM,
// clang, musl, macOS, Windows) the baseline alone is compiled.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && \
    defined(__linux__) && defined(__GLIBC__) &&                        \
    defined(RANGEPOSE_KERNEL_DISPATCH)
__attribute__((target_clones("arch=haswell", "default")))
#endif
bool EliminateTemplate(TemplateBuffer* buffer,
                       double X[tmpl::kNumReducible][tmpl::kNumBasis]) {
  constexpr int kRows = tmpl::kNumRows, kCols = tmpl::kNumColumns;
  double(*C)[kCols] = buffer->data;
  for (int k = 0; k < kRows; ++k) {
    int pivot = k;
    double best = std::abs(C[k][k]);
    for (int i = k + 1; i < kRows; ++i) {
      const double a = std::abs(C[i][k]);
      if (a > best) best = a, pivot = i;
    }
    if (!(best > 0.0)) return false;
    if (pivot != k) {
      for (int j = k; j < kCols; ++j) std::swap(C[k][j], C[pivot][j]);
    }
    const double inverse = 1.0 / C[k][k];
    const double* row_k = C[k];
    for (int i = k + 1; i < kRows; ++i) {
      const double l = C[i][k] * inverse;
      if (l == 0.0) continue;
      double* row_i = C[i];
      for (int j = k + 1; j < kCols; ++j) row_i[j] -= l * row_k[j];
    }
  }
  // U_rr X = Y_r on the trailing block (rows and columns kNumExcess..).
  for (int i = kRows - 1; i >= tmpl::kNumExcess; --i) {
    double* x = X[i - tmpl::kNumExcess];
    for (int j = 0; j < tmpl::kNumBasis; ++j) x[j] = C[i][kRows + j];
    for (int m = i + 1; m < kRows; ++m) {
      const double u = C[i][m];
      if (u == 0.0) continue;
      const double* xm = X[m - tmpl::kNumExcess];
      for (int j = 0; j < tmpl::kNumBasis; ++j) x[j] -= u * xm[j];
    }
    const double inverse = 1.0 / C[i][i];
    for (int j = 0; j < tmpl::kNumBasis; ++j) {
      x[j] *= inverse;
      if (!std::isfinite(x[j])) return false;
    }
  }
  return true;
}

// The real action matrix of multiplication by cos(theta) in the quotient
// ring, from the elimination template (tools/generate_sdwls_template.cc).
// Returns false on numerical failure.
bool BuildActionMatrix(const Matrix8d& M, ActionMatrix* action) {
  static const Matrix8c T = ToricChangeOfVariables();
  const Matrix8c H = T.transpose() * M.cast<Complex>() * T;  // F = 1/2 n^T H n

  // Coefficients of f0 = dF/dP, f1 = dF/dPb, f2 = z dF/dz.
  Complex coefficients[3][32] = {};
  for (const tmpl::CoefficientTerm& t : tmpl::kCoefficientTerms) {
    coefficients[t.equation][t.coefficient] +=
        static_cast<double>(t.factor) * H(t.h_row, t.h_col);
  }
  // The template lives in per-thread storage (132.5 KiB, above glibc's
  // mmap threshold): no heap allocation per call.
  TemplateBuffer& C = ThreadTemplate();
  std::fill(&C.data[0][0], &C.data[0][0] + kTemplateSize, 0.0);
  for (const tmpl::TemplateTerm& t : tmpl::kTemplateTerms) {
    const Complex& c = coefficients[t.equation][t.coefficient];
    C.data[t.row][t.column] += t.factor * (t.part == 0 ? c.real() : c.imag());
  }
  // [C_E C_R] [e; r] + C_B b = 0 on the solutions: eliminate the excess and
  // reducible functions, [e; r] = -X b. Only the reducible rows of X are
  // needed: elimination on [C_E C_R | C_B], then back substitution with the
  // trailing block alone.
  double X_reducible[tmpl::kNumReducible][tmpl::kNumBasis];
  if (!EliminateTemplate(&C, X_reducible)) return false;

  action->setZero();
  constexpr int kFirstBasisColumn = tmpl::kNumExcess + tmpl::kNumReducible;
  for (const tmpl::ActionTerm& t : tmpl::kActionTerms) {
    if (t.column < kFirstBasisColumn) {
      const double* x = X_reducible[t.column - tmpl::kNumExcess];
      for (int j = 0; j < tmpl::kNumBasis; ++j) {
        (*action)(t.basis, j) -= t.factor * x[j];
      }
    } else {
      (*action)(t.basis, t.column - kFirstBasisColumn) += t.factor;
    }
  }
  return action->allFinite();
}

// Hyman's method on the upper Hessenberg matrix H (row-major, unreduced):
// with x_{n-1} = 1, rows n-1 .. 1 of (H - lambda I) x = 0 determine
// x_{n-2} .. x_0 by back substitution along the subdiagonal, and row 0's
// residual r(lambda) is det(H - lambda I) up to the constant factor
// (-1)^(n-1) prod_i h_{i,i-1}: same roots and sign changes. At a root, x is
// the eigenvector. Also returns dr/dlambda when `derivative` is set.
struct HymanMatrix {
  static constexpr int kN = tmpl::kNumBasis;
  double h[kN][kN];        // row-major Hessenberg
  double inverse_sub[kN];  // 1 / h_{i,i-1}
};

template <bool kDerivative>
double HymanResidual(const HymanMatrix& H, double lambda, double* x,
                     double* derivative) {
  constexpr int kN = HymanMatrix::kN;
  double dx[kN];
  x[kN - 1] = 1.0;
  if (kDerivative) dx[kN - 1] = 0.0;
  for (int i = kN - 1; i >= 1; --i) {
    const double* row = H.h[i];
    double s = (row[i] - lambda) * x[i];
    double ds = 0.0;
    if (kDerivative) ds = (row[i] - lambda) * dx[i] - x[i];
    for (int j = i + 1; j < kN; ++j) {
      s += row[j] * x[j];
      if (kDerivative) ds += row[j] * dx[j];
    }
    x[i - 1] = -s * H.inverse_sub[i];
    if (kDerivative) dx[i - 1] = -ds * H.inverse_sub[i];
  }
  const double* row = H.h[0];
  double r = (row[0] - lambda) * x[0];
  double dr = 0.0;
  if (kDerivative) dr = (row[0] - lambda) * dx[0] - x[0];
  for (int j = 1; j < kN; ++j) {
    r += row[j] * x[j];
    if (kDerivative) dr += row[j] * dx[j];
  }
  if (kDerivative) *derivative = dr;
  return r;
}

// A root of r in [a, b] with r(a) r(b) < 0: Newton's method safeguarded by
// bisection (the bracket shrinks with every evaluation). Returns false when
// the root's slope contradicts the bracket (then [a, b] holds 3 or more
// roots) or the iteration does not converge.
bool BracketedRoot(const HymanMatrix& H, double a, double b, double ra,
                   double* root, double* x) {
  double lambda = 0.5 * (a + b);
  const double slope_sign = ra < 0.0 ? 1.0 : -1.0;  // sign of r(b) - r(a)
  for (int it = 0; it < 60; ++it) {
    double dr;
    const double r = HymanResidual<true>(H, lambda, x, &dr);
    if (!std::isfinite(r) || !std::isfinite(dr)) return false;
    if (r == 0.0) break;
    if ((r < 0.0) == (ra < 0.0)) {
      a = lambda;
    } else {
      b = lambda;
    }
    double next = lambda - r / dr;
    if (!(next > a && next < b) || dr * slope_sign <= 0.0) {
      next = 0.5 * (a + b);
    }
    const double change = std::abs(next - lambda);
    lambda = next;
    if (change <= 4e-16 * (1.0 + std::abs(lambda)) || b - a <= 1e-15) break;
  }
  double dr;
  const double r = HymanResidual<true>(H, lambda, x, &dr);
  *root = lambda;
  // A simple root has the bracket's slope; the opposite slope means the
  // interval holds an odd number >= 3 of roots (or a multiple one).
  return std::isfinite(r) && dr * slope_sign > 0.0;
}

// The zero of r' in [a, b] (r'(a) r'(b) < 0) by the Illinois variant of
// regula falsi; `curvature` is r'' there (the final secant slope).
bool StationaryOfResidual(const HymanMatrix& H, double a, double b, double da,
                          double db, double* lambda, double* curvature,
                          double* x) {
  int side = 0;
  double m = 0.5 * (a + b);
  for (int it = 0; it < 40; ++it) {
    m = (a * db - b * da) / (db - da);
    if (!(m > a && m < b)) m = 0.5 * (a + b);
    double dm;
    HymanResidual<true>(H, m, x, &dm);
    if (!std::isfinite(dm)) return false;
    if ((dm < 0.0) == (da < 0.0)) {
      a = m, da = dm;
      if (side == -1) db *= 0.5;
      side = -1;
    } else {
      b = m, db = dm;
      if (side == 1) da *= 0.5;
      side = 1;
    }
    if (b - a <= 1e-10 * (1.0 + std::abs(m)) || dm == 0.0) break;
  }
  double d_lo, d_hi;
  const double step = std::max(1e-7, b - a);
  HymanResidual<true>(H, m - step, x, &d_lo);
  HymanResidual<true>(H, m + step, x, &d_hi);
  *lambda = m;
  *curvature = (d_hi - d_lo) / (2.0 * step);
  return std::isfinite(*curvature) && *curvature != 0.0;
}

// Intervals of the real-root search on [-1 - tol, 1 + tol].
constexpr int kRootGridIntervals = 96;

// The real eigenvalues of the action matrix in [-1 - tol, 1 + tol] and their
// eigenvectors, without the full decomposition (docs/sdwls_template.md,
// "Roots"): Hessenberg reduction A = Q H Q^T, sign changes of Hyman's
// determinant on a grid, Newton in each bracket, the eigenvector Q x from
// the back substitution. Returns the number of roots, or -1 when the root
// set may be incomplete (a near-real complex pair or an unbracketed pair of
// real roots between grid points, an interval with several roots, a nearly
// reducible H, non-finite values): then the caller uses the full
// eigen-decomposition.
int RealRootsByHyman(const ActionMatrix& action, double tolerance,
                     double* roots, double* vectors) {
  constexpr int kN = tmpl::kNumBasis;
  Eigen::HessenbergDecomposition<ActionMatrix> hessenberg(action);
  const ActionMatrix& packed = hessenberg.packedMatrix();
  HymanMatrix H;
  double norm = 0.0;
  for (int i = 0; i < kN; ++i) {
    for (int j = 0; j < kN; ++j) {
      H.h[i][j] = j >= i - 1 ? packed(i, j) : 0.0;
      norm = std::max(norm, std::abs(H.h[i][j]));
    }
  }
  if (!(norm > 0.0) || !std::isfinite(norm)) return -1;
  for (int i = 1; i < kN; ++i) {
    if (!(std::abs(H.h[i][i - 1]) > 1e-30 * norm)) return -1;  // reducible
    H.inverse_sub[i] = 1.0 / H.h[i][i - 1];
  }
  // The grid is uniform in the heading: lambda = cos(theta) crowds the
  // roots of headings near 0 and pi towards +-1.
  constexpr int kGrid = kRootGridIntervals;
  const double radius = 1.0 + tolerance;
  double grid[kGrid + 1], r[kGrid + 1], dr[kGrid + 1];
  double x[kN];
  for (int g = 0; g <= kGrid; ++g) {
    grid[g] = -radius * std::cos(M_PI * g / kGrid);
    r[g] = HymanResidual<true>(H, grid[g], x, &dr[g]);
    if (!std::isfinite(r[g]) || !std::isfinite(dr[g])) return -1;
  }
  bool pair_root[kN];
  double pairs[kRootGridIntervals][2];  // (u, w^2) of nearly real pairs
  int num_pairs = 0;
  int count = 0;
  // Appends the eigenpair at `root` (x: Hyman's vector there).
  auto add = [&](double root) {
    if (count == kN) return false;
    Eigen::Map<Eigen::Matrix<double, kN, 1>> v(vectors + count * kN);
    v = hessenberg.matrixQ() * Eigen::Map<Eigen::Matrix<double, kN, 1>>(x);
    if (!v.allFinite()) return false;
    pair_root[count] = false;
    roots[count++] = root;
    return true;
  };
  // The consistency test of an interval [a, b]: with the roots d found in
  // it divided out, q = r / prod (l - d_j) must change sign no more and
  // have no interior minimum of |q| (both ends' Newton steps for q pointing
  // into the interval); otherwise the interval may hold more roots (a
  // cluster) and the full decomposition must resolve it.
  auto consistent = [&](int g, const double* d, int k) {
    const double a = grid[g], b = grid[g + 1];
    double slope_a = dr[g] / r[g], slope_b = dr[g + 1] / r[g + 1];
    bool negative_a = r[g] < 0.0, negative_b = r[g + 1] < 0.0;
    for (int j = 0; j < k; ++j) {
      slope_a -= 1.0 / (a - d[j]);
      slope_b -= 1.0 / (b - d[j]);
      if (a < d[j]) negative_a = !negative_a;
      if (b < d[j]) negative_b = !negative_b;
    }
    if (!std::isfinite(slope_a) || !std::isfinite(slope_b)) return false;
    return negative_a == negative_b && !(slope_a < 0.0 && slope_b > 0.0);
  };
  for (int g = 0; g < kGrid; ++g) {
    const double a = grid[g], b = grid[g + 1];
    if (r[g] == 0.0) {
      HymanResidual<false>(H, a, x, nullptr);
      if (!add(a)) return -1;
      continue;
    }
    if ((r[g] < 0.0) != (r[g + 1] < 0.0)) {
      double root;
      if (!BracketedRoot(H, a, b, r[g], &root, x) || !add(root) ||
          !consistent(g, &root, 1)) {
        return -1;
      }
      continue;
    }
    // No sign change, but |r| has a local minimum inside (r' changes sign,
    // both ends' Newton steps point into the interval): two real roots, or
    // a nearly real complex pair (noise-free data make the truth a double
    // root that rounding may split either way).
    if (!(r[g] * dr[g] < 0.0 && r[g + 1] * dr[g + 1] > 0.0)) continue;
    double lambda;
    double curvature;
    if (!StationaryOfResidual(H, a, b, dr[g], dr[g + 1], &lambda, &curvature,
                              x)) {
      return -1;
    }
    const double r_min = HymanResidual<false>(H, lambda, x, nullptr);
    if (!std::isfinite(r_min)) return -1;
    if ((r_min < 0.0) != (r[g] < 0.0)) {
      double pair[2];
      if (!BracketedRoot(H, a, lambda, r[g], &pair[0], x) || !add(pair[0]) ||
          !BracketedRoot(H, lambda, b, r_min, &pair[1], x) || !add(pair[1]) ||
          !consistent(g, pair, 2)) {
        return -1;
      }
      continue;
    }
    // r ~ r_min + curvature/2 (l - lambda)^2: roots lambda +- i w with
    // w^2 = -2 r_min / curvature. A pair within the real-root tolerance is
    // a candidate, as in the full decomposition (projected to the reals).
    const double w2 = 2.0 * r_min / curvature;
    if (w2 <= tolerance * tolerance) {
      HymanResidual<false>(H, lambda, x, nullptr);
      const double pair[2] = {lambda, lambda};
      if (!add(lambda) || !consistent(g, pair, 2)) return -1;
      pair_root[count - 1] = true;
      pairs[num_pairs][0] = lambda, pairs[num_pairs++][1] = 0.0;
    } else if (w2 > 0.0) {
      pairs[num_pairs][0] = lambda, pairs[num_pairs++][1] = w2;
    }
  }
  // Global test: with every root found (and the nearly real pairs, as
  // u +- i w) divided out of r, the quotient q must keep one sign on the
  // whole grid, and every interior minimum of |q| must be a complex pair
  // farther than 3 tolerances from the real axis (located by the zero of
  // S = q'/q, w^2 = 2 / S' there, then divided out too). Else a root may be
  // missing (a cluster) and the full decomposition runs.
  // q's sign and S at l (Maehly's implicit deflation).
  auto deflated = [&](double l, double rl, double drl, bool* negative) {
    double slope = drl / rl;
    *negative = rl < 0.0;
    for (int j = 0; j < count; ++j) {
      if (pair_root[j]) continue;  // divided out below as a pair
      slope -= 1.0 / (l - roots[j]);
      if (l < roots[j]) *negative = !*negative;
    }
    for (int j = 0; j < num_pairs; ++j) {
      const double u = l - pairs[j][0];
      slope -= 2.0 * u / (u * u + pairs[j][1]);
    }
    return slope;
  };
  for (int pass = 0; pass < kRootGridIntervals; ++pass) {
    int inward = -1;
    bool first_negative = false, previous_negative = false;
    double previous_slope = 0.0, slope_a = 0.0, slope_b = 0.0;
    for (int g = 0; g <= kGrid && inward < 0; ++g) {
      bool negative;
      const double slope = deflated(grid[g], r[g], dr[g], &negative);
      if (!std::isfinite(slope)) return -1;
      if (g == 0) first_negative = negative;
      if (g > 0 && negative != previous_negative) return -1;
      if (g > 0 && previous_slope < 0.0 && slope > 0.0) {
        inward = g - 1, slope_a = previous_slope, slope_b = slope;
      }
      previous_negative = negative, previous_slope = slope;
    }
    if (inward < 0) return count;
    if (num_pairs == kRootGridIntervals) return -1;
    // Illinois on S in the interval; q must not change sign on the way.
    double a = grid[inward], b = grid[inward + 1], m = 0.5 * (a + b);
    int side = 0;
    auto slope_at = [&](double l, double* out) {
      double d;
      const double rl = HymanResidual<true>(H, l, x, &d);
      bool negative;
      *out = deflated(l, rl, d, &negative);
      return std::isfinite(*out) && negative == first_negative;
    };
    for (int it = 0; it < 6; ++it) {
      m = (a * slope_b - b * slope_a) / (slope_b - slope_a);
      if (!(m > a && m < b)) m = 0.5 * (a + b);
      double sm;
      if (!slope_at(m, &sm)) return -1;
      if (sm < 0.0) {
        a = m, slope_a = sm;
        if (side == -1) slope_b *= 0.5;
        side = -1;
      } else {
        b = m, slope_b = sm;
        if (side == 1) slope_a *= 0.5;
        side = 1;
      }
      if (b - a <= 1e-6 * (b - a + std::abs(m)) || sm == 0.0) break;
    }
    const double delta = std::max(1e-7, b - a);
    double s_lo, s_hi;
    if (!slope_at(m - delta, &s_lo) || !slope_at(m + delta, &s_hi)) return -1;
    const double w2 = 2.0 * (2.0 * delta) / (s_hi - s_lo);
    if (!(w2 > 0.0)) return -1;  // real roots
    if (w2 <= tolerance * tolerance) {
      // A nearly real pair: a candidate, as in the full decomposition.
      HymanResidual<false>(H, m, x, nullptr);
      if (!add(m)) return -1;
      pair_root[count - 1] = true;
    }
    pairs[num_pairs][0] = m, pairs[num_pairs++][1] = w2;
  }
  return -1;
}

// The wanted eigenpairs from the full decomposition.
int RootsByFullDecomposition(const ActionMatrix& action, double tolerance,
                             double* roots_re, double* roots_im,
                             double* vectors_re, double* vectors_im) {
  constexpr int kN = tmpl::kNumBasis;
  Eigen::EigenSolver<ActionMatrix> eigen(action, /*computeEigenvectors=*/true);
  if (eigen.info() != Eigen::Success) return -1;
  const Eigen::Matrix<Complex, kN, kN> vectors = eigen.eigenvectors();
  int count = 0;
  for (int k = 0; k < kN; ++k) {
    const Complex lambda = eigen.eigenvalues()(k);
    // Only the candidates of a real solution are used (cos(theta) real and
    // in [-1, 1], one of each conjugate pair).
    const bool wanted = std::abs(lambda.imag()) <= tolerance &&
                        lambda.imag() >= 0.0 &&
                        std::abs(lambda.real()) <= 1.0 + tolerance;
    if (!wanted) continue;
    roots_re[count] = lambda.real();
    roots_im[count] = lambda.imag();
    for (int i = 0; i < kN; ++i) {
      const Complex v = vectors(i, k);
      vectors_re[count * kN + i] = v.real();
      vectors_im[count * kN + i] = v.imag();
    }
    ++count;
  }
  return count;
}

}  // namespace

int SdWlsActionRoots(const double* M, double real_tolerance, bool real_only,
                     double* roots_re, double* roots_im, double* vectors_re,
                     double* vectors_im, bool* full_decomposition) {
  static_assert(kSdWlsBasisSize == tmpl::kNumBasis, "basis size");
  constexpr int kN = tmpl::kNumBasis;
  ActionMatrix action;
  *full_decomposition = false;
  if (!BuildActionMatrix(Eigen::Map<const Matrix8d>(M), &action)) return -1;
  if (real_only) {
    const int count =
        RealRootsByHyman(action, real_tolerance, roots_re, vectors_re);
    if (count >= 0) {
      std::fill(roots_im, roots_im + count, 0.0);
      std::fill(vectors_im, vectors_im + count * kN, 0.0);
      return count;
    }
  }
  *full_decomposition = true;
  return RootsByFullDecomposition(action, real_tolerance, roots_re, roots_im,
                                  vectors_re, vectors_im);
}

}  // namespace internal
}  // namespace rangepose
