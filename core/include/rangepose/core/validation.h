// rangepose: input validation shared by every initializer and estimator.
// Messages name the field and the measurement index (0-based), say what is
// wrong and what to do, e.g. "measurements[3].sigma: must be finite and > 0
// (got -0.10000000000000001): the standard deviation of the range noise in
// metres".
#ifndef RANGEPOSE_CORE_VALIDATION_H_
#define RANGEPOSE_CORE_VALIDATION_H_

#include <Eigen/Core>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"

namespace rangepose {

// Lengths the solvers accept, in metres: every coordinate of u and v at most
// kMaxLength in magnitude, ranges and sigmas in [kMinLength, kMaxLength]
// (variances in [kMinLength^2, kMaxLength^2] m^2). The solvers square
// ranges and sigmas and divide by them, and take fourth powers of the
// coordinates; within these bounds nothing overflows or underflows a double.
constexpr double kMinLength = 1e-15;
constexpr double kMaxLength = 1e15;

// Checks N >= min_measurements, finite u and v within kMaxLength, ranges
// finite, > 0 and within [kMinLength, kMaxLength], and the same for the
// sigmas. With `check_sigma` false the sigmas are ignored (a full covariance
// is given).
Status ValidateMeasurements(const std::vector<RangeMeasurement>& measurements,
                            int min_measurements = 3, bool check_sigma = true);

// Checks that `covariance` is N x N, finite, with positive variances within
// [kMinLength^2, kMaxLength^2], symmetric (relative tolerance 1e-9) and
// positive definite.
Status ValidateRangeCovariance(const Eigen::MatrixXd& covariance, int n);

// Returns kUnobservable when all u_i or all v_i coincide (the rotation is then
// undetermined: one robot never moved relative to its frame). `tolerance` is
// relative to the spread of the data and the ranges.
Status CheckRotationObservable(
    const std::vector<RangeMeasurement>& measurements, double tolerance = 1e-9);

}  // namespace rangepose

#endif  // RANGEPOSE_CORE_VALIDATION_H_
