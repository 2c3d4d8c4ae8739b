#include "rangepose/core/validation.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "rangepose/core/format.h"

namespace rangepose {
namespace {

std::string Field(size_t i, const char* name) {
  return "measurements[" + std::to_string(i) + "]." + name;
}

std::string Entry(int i, int j) {
  return "range_covariance[" + std::to_string(i) + "][" + std::to_string(j) +
         "]";
}

bool InRange(double value, double lo, double hi) {
  return value >= lo && value <= hi;
}

// The message for a range or sigma outside [kMinLength, kMaxLength]; built
// only on failure (validation allocates nothing per measurement).
Status OutOfBounds(size_t i, const char* name, double value) {
  return Status::InvalidArgument(
      Field(i, name) + ": must be between " + FormatNumber(kMinLength) +
      " and " + FormatNumber(kMaxLength) + " m (got " + FormatNumber(value) +
      "): the solvers square it and divide by it, so such a value would "
      "overflow or underflow; check the units (metres)");
}

}  // namespace

Status ValidateMeasurements(const std::vector<RangeMeasurement>& measurements,
                            int min_measurements, bool check_sigma) {
  if (static_cast<int>(measurements.size()) < min_measurements) {
    return Status::InvalidArgument(
        "measurements: got " + std::to_string(measurements.size()) +
        " measurements, need at least " + std::to_string(min_measurements) +
        " (3 determine the pose up to a finite set, more make it unique)");
  }
  for (size_t i = 0; i < measurements.size(); ++i) {
    const RangeMeasurement& m = measurements[i];
    for (int k = 1; k <= 2; ++k) {
      const Eigen::Vector2d& p = k == 1 ? m.u : m.v;
      const char* name = k == 1 ? "u" : "v";
      const char* what = k == 1 ? "robot 1's position in frame {1}"
                                : "robot 2's position in frame {2}";
      if (!p.allFinite()) {
        return Status::InvalidArgument(
            Field(i, name) + ": must be finite (got " + FormatVector(p) +
            "): give " + what + " in metres");
      }
      if (p.cwiseAbs().maxCoeff() > kMaxLength) {
        return Status::InvalidArgument(
            Field(i, name) + ": each coordinate must be at most " +
            FormatNumber(kMaxLength) + " m in magnitude (got " +
            FormatVector(p) + "): " + what + "; check the units (metres)");
      }
    }
    if (!std::isfinite(m.range) || !(m.range > 0.0)) {
      return Status::InvalidArgument(
          Field(i, "range") + ": must be finite and > 0 (got " +
          FormatNumber(m.range) +
          "): the measured distance in metres; drop invalid sensor readings "
          "before calling");
    }
    if (!InRange(m.range, kMinLength, kMaxLength)) {
      return OutOfBounds(i, "range", m.range);
    }
    if (!check_sigma) continue;
    if (!std::isfinite(m.sigma) || !(m.sigma > 0.0)) {
      return Status::InvalidArgument(
          Field(i, "sigma") + ": must be finite and > 0 (got " +
          FormatNumber(m.sigma) +
          "): the standard deviation of the range noise in metres");
    }
    if (!InRange(m.sigma, kMinLength, kMaxLength)) {
      return OutOfBounds(i, "sigma", m.sigma);
    }
  }
  return Status::Ok();
}

Status ValidateRangeCovariance(const Eigen::MatrixXd& covariance, int n) {
  if (covariance.rows() != n || covariance.cols() != n) {
    return Status::InvalidArgument(
        "range_covariance is " + std::to_string(covariance.rows()) + " x " +
        std::to_string(covariance.cols()) + ", expected " + std::to_string(n) +
        " x " + std::to_string(n) + " (one row and column per measurement)");
  }
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      if (!std::isfinite(covariance(i, j))) {
        return Status::InvalidArgument(Entry(i, j) + " is not finite (got " +
                                       FormatNumber(covariance(i, j)) + ")");
      }
    }
  }
  const double min_variance = kMinLength * kMinLength;
  const double max_variance = kMaxLength * kMaxLength;
  for (int i = 0; i < n; ++i) {
    // Variances <= 0 are reported as "not positive definite" below.
    const double variance = covariance(i, i);
    if (variance > 0.0 && !InRange(variance, min_variance, max_variance)) {
      return Status::InvalidArgument(
          Entry(i, i) + ": a variance must be between " +
          FormatNumber(min_variance) + " and " + FormatNumber(max_variance) +
          " m^2 (got " + FormatNumber(variance) +
          "): such a value would overflow or underflow the weights; check "
          "the units (m^2)");
    }
  }
  const double scale = covariance.cwiseAbs().maxCoeff();
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if (std::abs(covariance(i, j) - covariance(j, i)) > 1e-9 * scale) {
        return Status::InvalidArgument(
            "range_covariance is not symmetric: [" + std::to_string(i) + "][" +
            std::to_string(j) + "] = " + FormatNumber(covariance(i, j)) +
            " but [" + std::to_string(j) + "][" + std::to_string(i) +
            "] = " + FormatNumber(covariance(j, i)));
      }
    }
  }
  Eigen::LLT<Eigen::MatrixXd> llt(0.5 * (covariance + covariance.transpose()));
  if (llt.info() != Eigen::Success) {
    return Status::InvalidArgument(
        "range_covariance is not positive definite: it must be a valid "
        "covariance of the ranges (m^2) with every variance > 0");
  }
  return Status::Ok();
}

Status CheckRotationObservable(
    const std::vector<RangeMeasurement>& measurements, double tolerance) {
  if (measurements.empty()) return Status::Ok();
  double scale = 0.0;
  for (const RangeMeasurement& m : measurements) {
    scale = std::max({scale, m.u.cwiseAbs().maxCoeff(),
                      m.v.cwiseAbs().maxCoeff(), std::abs(m.range)});
  }
  const double tol = tolerance * std::max(scale, 1e-300);
  double spread_u = 0.0, spread_v = 0.0;
  for (const RangeMeasurement& m : measurements) {
    spread_u = std::max(spread_u, (m.u - measurements[0].u).norm());
    spread_v = std::max(spread_v, (m.v - measurements[0].v).norm());
  }
  if (spread_u <= tol) {
    return Status::Unobservable(
        "all u coincide: robot 1 never moved in frame {1}, so the rotation "
        "is unobservable; both robots must move between measurements");
  }
  if (spread_v <= tol) {
    return Status::Unobservable(
        "all v coincide: robot 2 never moved in frame {2}, so the rotation "
        "is unobservable; both robots must move between measurements");
  }
  return Status::Ok();
}

}  // namespace rangepose
