#include "rangepose/globalinit/validation.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

namespace rangepose {
namespace {

std::string Field(size_t i, const char* name) {
  return "measurements[" + std::to_string(i) + "]." + name;
}

std::string Num(double value) {
  std::ostringstream out;
  out.precision(17);
  out << value;
  return out.str();
}

}  // namespace

Status ValidateMeasurements(const std::vector<RangeMeasurement>& measurements,
                            int min_measurements, bool check_sigma) {
  if (static_cast<int>(measurements.size()) < min_measurements) {
    return Status::InvalidArgument(
        "got " + std::to_string(measurements.size()) +
        " measurements, need at least " + std::to_string(min_measurements) +
        " (3 determine the pose up to a finite set, more make it unique)");
  }
  for (size_t i = 0; i < measurements.size(); ++i) {
    const RangeMeasurement& m = measurements[i];
    if (!m.u.allFinite()) {
      return Status::InvalidArgument(
          Field(i, "u") +
          " is not finite: give robot 1's position in frame "
          "{1} in metres");
    }
    if (!m.v.allFinite()) {
      return Status::InvalidArgument(
          Field(i, "v") +
          " is not finite: give robot 2's position in frame "
          "{2} in metres");
    }
    if (!std::isfinite(m.range) || !(m.range > 0.0)) {
      return Status::InvalidArgument(
          Field(i, "range") + " = " + Num(m.range) +
          ": must be finite and > 0 (measured distance in metres); drop "
          "invalid sensor readings before calling");
    }
    if (check_sigma && (!std::isfinite(m.sigma) || !(m.sigma > 0.0))) {
      return Status::InvalidArgument(
          Field(i, "sigma") + " = " + Num(m.sigma) +
          ": must be finite and > 0 (standard deviation of the range noise "
          "in metres)");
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
        return Status::InvalidArgument("range_covariance[" + std::to_string(i) +
                                       "][" + std::to_string(j) +
                                       "] is not finite");
      }
    }
  }
  const double scale = covariance.cwiseAbs().maxCoeff();
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if (std::abs(covariance(i, j) - covariance(j, i)) > 1e-9 * scale) {
        return Status::InvalidArgument(
            "range_covariance is not symmetric: [" + std::to_string(i) + "][" +
            std::to_string(j) + "] = " + Num(covariance(i, j)) + " but [" +
            std::to_string(j) + "][" + std::to_string(i) +
            "] = " + Num(covariance(j, i)));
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
