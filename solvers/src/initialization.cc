#include "initialization.h"

#include <algorithm>

#include "heading_grid.h"
#include "rangepose/globalinit/linear_five_distance.h"
#include "rangepose/globalinit/odometry.h"
#include "stopwatch.h"

namespace rangepose {
namespace internal {

EstimateStage SdWlsStage(const char* name, const SdWlsResult& result,
                         double seconds) {
  EstimateStage stage;
  stage.name = name;
  stage.pose = result.pose;
  stage.cost = result.cost;
  stage.candidates = result.stationary_points;
  stage.seconds = seconds;
  return stage;
}

namespace {

// Pass 1 with SD-WLS, or the heading grid where SD-WLS cannot answer.
Status InitializeSdWls(const EstimationProblem& problem,
                       const EstimatorOptions& options, const Stopwatch& clock,
                       std::vector<EstimateStage>* stages) {
  const SdWlsResult r =
      problem.range_covariance.has_value()
          ? SolveSdWls(problem.measurements, *problem.range_covariance,
                       options.sdwls)
          : SolveSdWls(problem.measurements, options.sdwls);
  if (r.status.code() == StatusCode::kSolverFailure) {
    // Near-degenerate motion: seed the refinement from a heading grid; its
    // information matrix then decides observability.
    EstimateStage grid = HeadingGridStage(problem);
    if (grid.candidates.empty()) return r.status;
    grid.seconds = clock.Seconds();
    stages->push_back(grid);
    return Status::Ok();
  }
  if (!r.status.ok()) return r.status;
  stages->push_back(SdWlsStage("sdwls", r, clock.Seconds()));
  const bool has_minimum =
      std::any_of(r.stationary_points.begin(), r.stationary_points.end(),
                  [](const SdWlsStationaryPoint& p) { return p.is_minimum; });
  if (!has_minimum) {
    // Only saddles or maxima of (13) to precision: the grid adds starts in
    // a stage after the SD-WLS one.
    EstimateStage grid = HeadingGridStage(problem);
    grid.seconds = clock.Seconds();
    if (!grid.candidates.empty()) stages->push_back(grid);
  }
  return Status::Ok();
}

}  // namespace

Status InitializePose(const EstimationProblem& problem,
                      const EstimatorOptions& options,
                      std::vector<EstimateStage>* stages) {
  const Stopwatch clock;
  if (options.initializer == InitializerType::kSdWls) {
    return InitializeSdWls(problem, options, clock, stages);
  }
  EstimateStage stage;
  switch (options.initializer) {
    case InitializerType::kLinear: {
      const LinearFiveDistanceResult r =
          SolveLinearFiveDistance(problem.measurements);
      if (!r.status.ok()) return r.status;
      stage.name = "linear";
      stage.pose = r.pose;
      break;
    }
    case InitializerType::kGiven:
      stage.name = "given";
      stage.pose = options.initial_pose;
      break;
    case InitializerType::kCustom: {
      stage.name = "custom";
      const Status s =
          options.custom_initializer->Initialize(problem, &stage.pose);
      if (!s.ok()) return s;
      break;
    }
    case InitializerType::kSdWls:
      break;
  }
  Matrix8d M;
  if (problem.range_covariance.has_value()) {
    if (SdWlsDataMatrix(problem.measurements, *problem.range_covariance, &M)
            .ok()) {
      stage.cost = SdWlsCost(M, stage.pose);
    }
  } else {
    stage.cost = SdWlsCost(SdWlsDataMatrix(problem.measurements), stage.pose);
  }
  stage.seconds = clock.Seconds();
  stages->push_back(stage);
  return Status::Ok();
}

bool SecondPass(const EstimationProblem& problem,
                const EstimatorOptions& options, const Pose2& pose,
                EstimateStage* stage) {
  const Stopwatch clock;
  const SdWlsResult r = SolveSdWlsSecondPass(
      problem.measurements,
      problem.range_covariance.has_value() ? &*problem.range_covariance
                                           : nullptr,
      problem.odometry->chains[0], problem.odometry->chains[1], pose,
      options.sdwls);
  if (!r.status.ok()) return false;
  *stage = SdWlsStage("sdwls_relinearized", r, clock.Seconds());
  return true;
}

}  // namespace internal
}  // namespace rangepose
