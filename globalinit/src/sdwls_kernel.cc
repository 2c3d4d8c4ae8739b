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

}  // namespace

bool SdWlsActionEigen(const double* M, double* eigenvalues_re,
                      double* eigenvalues_im, double* eigenvectors_re,
                      double* eigenvectors_im, double real_tolerance) {
  static_assert(kSdWlsBasisSize == tmpl::kNumBasis, "basis size");
  constexpr int kN = tmpl::kNumBasis;
  ActionMatrix action;
  if (!BuildActionMatrix(Eigen::Map<const Matrix8d>(M), &action)) return false;
  // The full decomposition: eigenvalues only plus inverse iteration lost a
  // saddle of nearly equal eigenvalues (StationarityTest) and, with the
  // fallback that fixes it, cost more (docs/sdwls_template.md, "Roots").
  Eigen::EigenSolver<ActionMatrix> eigen(action, /*computeEigenvectors=*/true);
  if (eigen.info() != Eigen::Success) return false;
  const Eigen::Matrix<Complex, kN, kN> vectors = eigen.eigenvectors();
  for (int k = 0; k < kN; ++k) {
    const Complex lambda = eigen.eigenvalues()(k);
    eigenvalues_re[k] = lambda.real();
    eigenvalues_im[k] = lambda.imag();
    // Only the candidates of a real solution are used (cos(theta) real and
    // in [-1, 1], one of each conjugate pair).
    const bool wanted = std::abs(lambda.imag()) <= real_tolerance &&
                        lambda.imag() >= 0.0 &&
                        std::abs(lambda.real()) <= 1.0 + real_tolerance;
    for (int i = 0; i < kN; ++i) {
      eigenvectors_re[k * kN + i] = wanted ? vectors(i, k).real() : 0.0;
      eigenvectors_im[k * kN + i] = wanted ? vectors(i, k).imag() : 0.0;
    }
  }
  return true;
}

}  // namespace internal
}  // namespace rangepose
