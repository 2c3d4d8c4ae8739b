// rangepose: input validation shared by every initializer and estimator.
// Messages name the field and the measurement index (0-based) and say what
// to do, e.g. "measurements[3].sigma = -0.1: must be > 0 (standard deviation
// of the range noise, metres)".
#ifndef RANGEPOSE_GLOBALINIT_VALIDATION_H_
#define RANGEPOSE_GLOBALINIT_VALIDATION_H_

#include <Eigen/Core>
#include <vector>

#include "rangepose/globalinit/status.h"
#include "rangepose/globalinit/types.h"

namespace rangepose {

// Checks finite u, v, range > 0, sigma > 0 and N >= min_measurements.
// With `check_sigma` false the sigmas are ignored (a full covariance is given).
Status ValidateMeasurements(const std::vector<RangeMeasurement>& measurements,
                            int min_measurements = 3, bool check_sigma = true);

// Checks that `covariance` is N x N, finite, symmetric (relative tolerance
// 1e-9) and positive definite.
Status ValidateRangeCovariance(const Eigen::MatrixXd& covariance, int n);

// Returns kUnobservable when all u_i or all v_i coincide (the rotation is then
// undetermined: one robot never moved relative to its frame). `tolerance` is
// relative to the spread of the data and the ranges.
Status CheckRotationObservable(
    const std::vector<RangeMeasurement>& measurements, double tolerance = 1e-9);

}  // namespace rangepose

#endif  // RANGEPOSE_GLOBALINIT_VALIDATION_H_
