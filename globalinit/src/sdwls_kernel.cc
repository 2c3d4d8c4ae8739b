// The SD-WLS numerical kernel: template fill, elimination and the real
// 28 x 28 eigenproblem (see sdwls_kernel.h).
#include "sdwls_kernel.h"

#include <complex>

// A private copy of Eigen: every Eigen symbol of this translation unit lives
// in namespace rangepose_kernel_eigen, so compiling it with other flags (AVX2)
// cannot clash with Eigen code elsewhere in the program (One Definition Rule).
#define Eigen rangepose_kernel_eigen
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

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
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(tmpl::kNumRows, tmpl::kNumColumns);
  for (const tmpl::TemplateTerm& t : tmpl::kTemplateTerms) {
    const Complex& c = coefficients[t.equation][t.coefficient];
    C(t.row, t.column) += t.factor * (t.part == 0 ? c.real() : c.imag());
  }
  // [C_E C_R] [e; r] + C_B b = 0 on the solutions: eliminate the excess and
  // reducible functions, [e; r] = -X b.
  // Only the reducible rows of X are needed: forward substitution with L,
  // then back substitution with the trailing block of U alone.
  Eigen::PartialPivLU<Eigen::MatrixXd> lu(C.leftCols(tmpl::kNumRows));
  Eigen::MatrixXd Y = lu.permutationP() * C.rightCols(tmpl::kNumBasis);
  lu.matrixLU().triangularView<Eigen::UnitLower>().solveInPlace(Y);
  Eigen::Matrix<double, tmpl::kNumReducible, tmpl::kNumBasis> X_reducible =
      Y.bottomRows(tmpl::kNumReducible);
  lu.matrixLU()
      .bottomRightCorner(tmpl::kNumReducible, tmpl::kNumReducible)
      .triangularView<Eigen::Upper>()
      .solveInPlace(X_reducible);
  if (!X_reducible.allFinite()) return false;

  action->setZero();
  constexpr int kFirstBasisColumn = tmpl::kNumExcess + tmpl::kNumReducible;
  for (const tmpl::ActionTerm& t : tmpl::kActionTerms) {
    if (t.column < kFirstBasisColumn) {
      action->row(t.basis) -=
          t.factor * X_reducible.row(t.column - tmpl::kNumExcess);
    } else {
      (*action)(t.basis, t.column - kFirstBasisColumn) += t.factor;
    }
  }
  return action->allFinite();
}

}  // namespace

bool SdWlsActionEigen(const double* M, double* eigenvalues_re,
                      double* eigenvalues_im, double* eigenvectors_re,
                      double* eigenvectors_im) {
  static_assert(kSdWlsBasisSize == tmpl::kNumBasis, "basis size");
  ActionMatrix action;
  if (!BuildActionMatrix(Eigen::Map<const Matrix8d>(M), &action)) return false;
  Eigen::EigenSolver<ActionMatrix> eigen(action, true);
  if (eigen.info() != Eigen::Success) return false;
  const Eigen::Matrix<Complex, tmpl::kNumBasis, tmpl::kNumBasis> vectors =
      eigen.eigenvectors();  // returned by value
  for (int k = 0; k < tmpl::kNumBasis; ++k) {
    eigenvalues_re[k] = eigen.eigenvalues()(k).real();
    eigenvalues_im[k] = eigen.eigenvalues()(k).imag();
    for (int i = 0; i < tmpl::kNumBasis; ++i) {
      eigenvectors_re[k * tmpl::kNumBasis + i] = vectors(i, k).real();
      eigenvectors_im[k * tmpl::kNumBasis + i] = vectors(i, k).imag();
    }
  }
  return true;
}

}  // namespace internal
}  // namespace rangepose
