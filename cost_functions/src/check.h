// Private helpers for the Create functions' input checks.
#ifndef RANGEPOSE_COST_FUNCTIONS_SRC_CHECK_H_
#define RANGEPOSE_COST_FUNCTIONS_SRC_CHECK_H_

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>
#include <string>

#include "rangepose/core/format.h"
#include "rangepose/core/status.h"

namespace rangepose {
namespace internal {

inline bool IsPositiveFinite(double value) {
  return std::isfinite(value) && value > 0.0;
}

inline Status CheckRange(const std::string& field, double range) {
  if (IsPositiveFinite(range)) return Status::Ok();
  return Status::InvalidArgument(
      field + " = " + FormatNumber(range) +
      ": must be finite and > 0 (measured distance in metres); drop invalid "
      "sensor readings before calling");
}

inline Status CheckSigma(const std::string& field, double sigma) {
  if (IsPositiveFinite(sigma)) return Status::Ok();
  return Status::InvalidArgument(
      field + " = " + FormatNumber(sigma) +
      ": must be finite and > 0 (standard deviation of the range noise in "
      "metres)");
}

// L^-1 for a covariance = L L^T: finite, symmetric (relative tolerance 1e-9)
// and positive definite, else an error naming `field`.
template <typename Matrix>
Status InverseCholesky(const std::string& field, const Matrix& covariance,
                       Matrix* inverse_cholesky) {
  if (covariance.rows() != covariance.cols() || covariance.rows() == 0) {
    return Status::InvalidArgument(field + " must be square and non-empty");
  }
  if (!covariance.allFinite()) {
    return Status::InvalidArgument(field + " has non-finite entries");
  }
  const double scale = covariance.cwiseAbs().maxCoeff();
  const double asymmetry =
      (covariance - covariance.transpose()).cwiseAbs().maxCoeff();
  if (asymmetry > 1e-9 * scale) {
    return Status::InvalidArgument(
        field + " is not symmetric (max |P - P^T| = " +
        FormatNumber(asymmetry) + "): give a symmetric covariance");
  }
  const Matrix symmetric = 0.5 * (covariance + covariance.transpose());
  Eigen::LLT<Matrix> llt(symmetric);
  if (llt.info() != Eigen::Success ||
      !(llt.matrixL().toDenseMatrix().diagonal().minCoeff() > 0.0)) {
    return Status::InvalidArgument(
        field +
        " is not positive definite (Cholesky failed): every variance must "
        "be > 0 and the correlations consistent");
  }
  const int n = static_cast<int>(covariance.rows());
  Matrix inverse = Matrix::Identity(n, n);
  llt.matrixL().solveInPlace(inverse);
  if (!inverse.allFinite()) {
    return Status::InvalidArgument(
        field +
        " is numerically singular (its inverse Cholesky factor "
        "overflows)");
  }
  inverse.template triangularView<Eigen::StrictlyUpper>().setZero();
  *inverse_cholesky = inverse;
  return Status::Ok();
}

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_COST_FUNCTIONS_SRC_CHECK_H_
