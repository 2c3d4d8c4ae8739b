#include "estimate_io.h"

#include <ceres/types.h>

#include <algorithm>
#include <exception>
#include <new>
#include <string>
#include <utility>
#include <vector>

#include "rangepose/cost_functions/odometry_residual.h"

namespace rangepose {
namespace cli {
namespace {

std::string At(std::size_t i) {
  return "measurements[" + std::to_string(i) + "]";
}

// The first odomK_cov in the input, e.g. "measurements[1].odom1_cov", or "".
std::string FirstOdometryCovariance(const Problem& problem) {
  for (std::size_t i = 0; i < problem.odometry.size(); ++i) {
    if (problem.odometry[i].has_odom1_cov) return At(i) + ".odom1_cov";
    if (problem.odometry[i].has_odom2_cov) return At(i) + ".odom2_cov";
  }
  return "";
}

Status ToEstimationProblemImpl(const Problem& problem, EstimationProblem* out) {
  const std::size_t n = problem.measurements.size();
  if (problem.odometry.size() != n) {
    return Status::Internal(
        "odometry has " + std::to_string(problem.odometry.size()) +
        " entries for " + std::to_string(n) + " measurements");
  }
  out->measurements = problem.measurements;
  out->range_covariance.reset();
  out->odometry.reset();
  if (problem.has_range_covariance) {
    out->range_covariance = problem.range_covariance;
  }
  const std::string first = FirstOdometryCovariance(problem);
  if (first.empty()) return Status::Ok();  // positions exact: no odometry.

  const std::string why = ": " + first +
                          " was given, so the odometry of both robots is "
                          "used and every measurement needs \"pose1\" and "
                          "\"pose2\", and every one after the first "
                          "\"odom1_cov\" and \"odom2_cov\" (or give no "
                          "odomK_cov at all to treat the positions as exact)";
  OdometryData odo;
  for (std::size_t i = 0; i < n; ++i) {
    const MeasurementOdometry& m = problem.odometry[i];
    if (!m.has_pose1)
      return Status::InvalidArgument(At(i) + ".pose1: missing" + why);
    if (!m.has_pose2)
      return Status::InvalidArgument(At(i) + ".pose2: missing" + why);
    odo.chains[0].poses.push_back(m.pose1);
    odo.chains[1].poses.push_back(m.pose2);
    if (i == 0) continue;
    for (int k = 1; k <= 2; ++k) {
      const std::string field = At(i) + ".odom" + std::to_string(k) + "_cov";
      const bool has = k == 1 ? m.has_odom1_cov : m.has_odom2_cov;
      if (!has) return Status::InvalidArgument(field + ": missing" + why);
      const Eigen::Matrix3d& cov = k == 1 ? m.odom1_cov : m.odom2_cov;
      Eigen::Matrix3d sqrt_information;
      const Status s = OdometrySqrtInformation(cov, &sqrt_information);
      if (!s.ok()) {
        return Status::InvalidArgument(
            field + ": " + s.message() +
            " (the Ceres refinement needs a positive definite increment "
            "covariance)");
      }
      (k == 1 ? odo.chains[0].increment_covariances
              : odo.chains[1].increment_covariances)
          .push_back(cov);
    }
  }
  out->odometry = std::move(odo);
  return Status::Ok();
}

bool IsSdWlsStage(const std::string& name) {
  return name == "sdwls" || name == "sdwls_relinearized";
}

}  // namespace

Status ToEstimationProblem(const Problem& problem, EstimationProblem* out) {
  if (out == nullptr) return Status::Internal("estimation problem is null");
  *out = EstimationProblem();
  Status status;
  try {
    status = ToEstimationProblemImpl(problem, out);
  } catch (const std::bad_alloc&) {
    status = Status::InvalidArgument("out of memory while preparing the input");
  } catch (const std::exception& e) {
    status = Status::Internal(std::string("preparing the input: ") + e.what());
  }
  if (!status.ok()) *out = EstimationProblem();
  return status;
}

Report EstimateReport(const EstimateResult& result, int num_measurements) {
  Report report;
  report.status = result.status;
  report.num_measurements = num_measurements;
  report.has_covariance = result.has_covariance;
  report.covariance = result.covariance;
  for (const EstimateMinimum& m : result.minima) {
    report.minima.push_back({m.pose, m.cost, m.has_covariance, m.covariance});
  }
  report.outliers = result.outliers;
  for (const EstimateStage& s : result.stages) {
    report.has_outliers = report.has_outliers || s.name == "outlier_rejection";
  }
  for (const EstimateStage& s : result.stages) {
    Stage stage;
    stage.name = s.name;
    stage.pose = s.pose;
    stage.cost = s.cost;
    if (IsSdWlsStage(s.name)) {
      for (const SdWlsStationaryPoint& p : s.candidates) {
        stage.candidates.push_back({p.pose, p.cost, p.is_minimum});
      }
      std::stable_sort(stage.candidates.begin(), stage.candidates.end(),
                       [](const Candidate& a, const Candidate& b) {
                         return a.cost < b.cost;
                       });
    } else if (s.name == "linear") {
      stage.candidates.push_back({s.pose, s.cost, true});
    } else {
      stage.has_candidates = false;
    }
    stage.extras.emplace_back("seconds", s.seconds);
    if (s.name == "refine") {
      stage.labels.emplace_back(
          "termination", ceres::TerminationTypeToString(result.termination));
      stage.extras.emplace_back("iterations", result.iterations);
    }
    report.stages.push_back(std::move(stage));
  }
  return report;
}

EstimatorOptions ToEstimatorOptions(InitializerType initializer,
                                    const RefineOptions& refine) {
  EstimatorOptions options;
  options.initializer = initializer;
  options.second_pass = refine.second_pass;
  options.outlier_rejection.enabled = refine.outlier_rejection;
  options.refine = true;
  options.loss = refine.loss;
  options.loss_scale = refine.loss_scale;
  options.compute_covariance = refine.compute_covariance;
  return options;
}

bool IsReportable(const EstimateResult& result) {
  if (result.status.ok()) return true;
  const bool partial = result.status.code() == StatusCode::kUnobservable ||
                       result.status.code() == StatusCode::kAmbiguous;
  return partial && !result.stages.empty();
}

}  // namespace cli
}  // namespace rangepose
