#include "initialization.h"

#include <algorithm>

#include "heading_grid.h"
#include "input_checks.h"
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
  if (HasAntennas(*problem.odometry)) {
    // The antennas' position covariances, A P A^T with A_i = [I, J C a_i]
    // per pose (a heading error dtheta moves the antenna by J C a dtheta),
    // in the dense form of R'_eff: O(N^3), fine for the short chains the
    // team's pairs give (ValidateInput refuses a range_covariance here).
    OdometryPositionCovariance positions;
    for (int robot = 0; robot < 2; ++robot) {
      const OdometryChain& chain = problem.odometry->chains[robot];
      Eigen::MatrixXd P;
      if (!PropagateOdometryCovariance(chain.poses, chain.increment_covariances,
                                       &P, nullptr)
               .ok()) {
        return false;
      }
      const Eigen::Index n = static_cast<Eigen::Index>(chain.poses.size());
      Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * n, 3 * n);
      for (Eigen::Index i = 0; i < n; ++i) {
        const Eigen::Vector2d l =
            chain.poses[i].rotation() *
            OdometryAntenna(*problem.odometry, robot, static_cast<size_t>(i));
        A.block<2, 2>(2 * i, 3 * i).setIdentity();
        A.block<2, 1>(2 * i, 3 * i + 2) = Eigen::Vector2d(-l.y(), l.x());
      }
      (robot == 0 ? positions.robot1 : positions.robot2) =
          A * P * A.transpose();
    }
    const SdWlsResult r = SolveSdWlsSecondPass(problem.measurements, nullptr,
                                               positions, pose, options.sdwls);
    if (!r.status.ok()) return false;
    *stage = SdWlsStage("sdwls_relinearized", r, clock.Seconds());
    return true;
  }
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
