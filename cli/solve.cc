#include "solve.h"

#include <chrono>
#include <exception>
#include <new>
#include <vector>

#include "rangepose/core/validation.h"
#include "rangepose/globalinit/linear_five_distance.h"
#include "rangepose/globalinit/sdwls_solver.h"
#include "rangepose/globalinit/squared_distance_model.h"
#include "rangepose/solvers/estimator.h"

namespace rangepose {
namespace cli {
namespace {

// --refine=none: the initializer alone, one stage.
Status SolveInitializerOnly(const Problem& problem, InitializerType initializer,
                            Report* report) {
  const std::vector<RangeMeasurement>& ms = problem.measurements;
  Status status = CheckRotationObservable(ms);
  if (!status.ok()) return status;
  report->num_measurements = static_cast<int>(ms.size());
  const auto start = std::chrono::steady_clock::now();
  auto seconds = [start] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                         start)
        .count();
  };
  if (initializer == InitializerType::kSdWls) {
    const SdWlsResult result = problem.has_range_covariance
                                   ? SolveSdWls(ms, problem.range_covariance)
                                   : SolveSdWls(ms);
    if (!result.status.ok()) return result.status;
    report->stages.push_back(SdWlsStage(result));
    report->stages.back().extras.emplace_back("seconds", seconds());
    return Status::Ok();
  }
  const LinearFiveDistanceResult result = SolveLinearFiveDistance(ms);
  if (!result.status.ok()) return result.status;
  Matrix8d M;
  if (problem.has_range_covariance) {
    status = SdWlsDataMatrix(ms, problem.range_covariance, &M);
    if (!status.ok()) return status;
  } else {
    M = SdWlsDataMatrix(ms);
  }
  report->stages.push_back(LinearStage(result, SdWlsCost(M, result.pose)));
  report->stages.back().extras.emplace_back("seconds", seconds());
  return Status::Ok();
}

// --refine=ceres: rangepose::Estimate.
Status SolveWithCeres(const Problem& problem, const SolveOptions& options,
                      Report* report) {
  EstimationProblem estimation;
  Status status = ToEstimationProblem(problem, &estimation);
  if (!status.ok()) return status;
  const EstimateResult result = Estimate(
      estimation, ToEstimatorOptions(options.initializer, options.refinement));
  if (!IsReportable(result)) return result.status;
  *report =
      EstimateReport(result, static_cast<int>(problem.measurements.size()));
  if (options.initializer == InitializerType::kLinear) {
    // The estimator does not keep the linear method's conditioning; the
    // method is deterministic, so this is the same solve.
    const LinearFiveDistanceResult linear =
        SolveLinearFiveDistance(problem.measurements);
    for (Stage& stage : report->stages) {
      if (stage.name == "linear" && linear.status.ok()) {
        stage.extras.emplace_back("condition_number", linear.condition_number);
      }
    }
  }
  return Status::Ok();
}

Status SolveDocumentImpl(const std::string& text, const SolveOptions& options,
                         std::string* json) {
  Problem problem;
  Status status = ParseProblemJson(text, &problem);
  if (!status.ok()) return status;
  Report report;
  status = SolveProblem(problem, options, &report);
  if (!status.ok()) return status;
  status = ReportJson(report, json);
  if (!status.ok()) return status;
  return report.status;
}

}  // namespace

Status SolveProblem(const Problem& problem, const SolveOptions& options,
                    Report* report) {
  if (report == nullptr) return Status::Internal("report is null");
  if (options.initializer != InitializerType::kSdWls &&
      options.initializer != InitializerType::kLinear) {
    return Status::InvalidArgument("initializer: must be sdwls or linear");
  }
  try {
    return options.refine
               ? SolveWithCeres(problem, options, report)
               : SolveInitializerOnly(problem, options.initializer, report);
  } catch (const std::bad_alloc&) {
    return Status::InvalidArgument("out of memory while solving the input");
  } catch (const std::exception& e) {
    return Status::Internal(std::string("solving: ") + e.what());
  }
}

Status SolveDocument(const std::string& text, const SolveOptions& options,
                     std::string* json) {
  if (json == nullptr) return Status::Internal("output is null");
  json->clear();
  Status status;
  try {
    status = SolveDocumentImpl(text, options, json);
  } catch (const std::bad_alloc&) {
    status = Status::InvalidArgument("out of memory while solving the input");
  } catch (const std::exception& e) {
    status = Status::Internal(std::string("solving: ") + e.what());
  }
  const bool reported = status.ok() ||
                        status.code() == StatusCode::kUnobservable ||
                        status.code() == StatusCode::kAmbiguous;
  if (!reported || json->empty()) *json = StatusJson(status);
  return status;
}

}  // namespace cli
}  // namespace rangepose
