#include <cmath>
#include <string>

#include "rangepose/solvers/estimator.h"

namespace rangepose {

OutlierRejectionOptions EstimatorOptions::DefaultOutlierRejection() {
  OutlierRejectionOptions o;
  o.refit = OutlierRefit::kGaussNewton;
  return o;
}

ceres::Solver::Options EstimatorOptions::DefaultSolverOptions() {
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.max_num_iterations = 100;
  o.function_tolerance = 1e-12;
  o.gradient_tolerance = 1e-12;
  o.parameter_tolerance = 1e-12;
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  o.num_threads = 1;
  // Start as Gauss-Newton: the initial pose is already near the optimum,
  // and Ceres' default (1e4) damps the weak directions of long odometry
  // chains for tens of iterations. Failed steps still shrink the region.
  o.initial_trust_region_radius = 1e12;
  return o;
}

bool EstimatorOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& message) {
    if (error != nullptr) *error = message;
    return false;
  };
  if (initializer == InitializerType::kCustom &&
      custom_initializer == nullptr) {
    return fail("initializer is kCustom but custom_initializer is null");
  }
  if (initializer == InitializerType::kGiven &&
      (!std::isfinite(initial_pose.x) || !std::isfinite(initial_pose.y) ||
       !std::isfinite(initial_pose.theta))) {
    return fail("initial_pose is not finite");
  }
  if (!(ambiguity_probability >= 0.0 && ambiguity_probability < 1.0)) {
    return fail("ambiguity_probability must be in [0, 1)");
  }
  if (!(max_standard_deviation > 0.0)) {
    return fail("max_standard_deviation must be > 0 (inf to switch it off)");
  }
  if (!(rigid_formation_sigmas >= 0.0 &&
        std::isfinite(rigid_formation_sigmas))) {
    return fail("rigid_formation_sigmas must be finite and >= 0");
  }
  if (!(readmission_sigmas >= 0.0 && std::isfinite(readmission_sigmas))) {
    return fail("readmission_sigmas must be finite and >= 0");
  }
  if (!(relative_pose_tolerance >= 0.0)) {
    return fail("relative_pose_tolerance must be >= 0");
  }
  if (loss != RobustLossType::kNone &&
      !(loss_scale > 0.0 && std::isfinite(loss_scale))) {
    return fail("loss_scale must be finite and > 0");
  }
  std::string sdwls_error;
  if (!sdwls.IsValid(&sdwls_error)) return fail("sdwls: " + sdwls_error);
  std::string rejection_error;
  if (!outlier_rejection.IsValid(&rejection_error)) {
    return fail("outlier_rejection: " + rejection_error);
  }
  std::string ceres_error;
  if (!solver_options.IsValid(&ceres_error)) {
    return fail("solver_options: " + ceres_error);
  }
  return true;
}

}  // namespace rangepose
