// Estimate(): the pipeline as a straight sequence of stages
// (docs/pipeline.md, docs/architecture.md). Each stage lives in its own file.
#include "rangepose/solvers/estimator.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "diagnosis.h"
#include "initialization.h"
#include "input_checks.h"
#include "outlier_stage.h"
#include "range_noise.h"
#include "rangepose/core/range_model.h"
#include "refinement.h"
#include "stopwatch.h"
#include "tunables.h"

namespace rangepose {
namespace {

// A robust loss acts on single ranges. A diagonal covariance is the same as
// sigmas; correlated ranges are whitened together, and a loss on their joint
// residual would not down-weight any one range.
Status CheckLossNeedsIndependentRanges(const EstimationProblem& problem,
                                       const EstimatorOptions& options) {
  if (!problem.range_covariance.has_value() ||
      options.loss == RobustLossType::kNone ||
      internal::IsDiagonal(*problem.range_covariance)) {
    return Status::Ok();
  }
  return Status::InvalidArgument(
      "a robust loss needs independent ranges: range_covariance has "
      "off-diagonal entries (correlated ranges are whitened together, so "
      "a loss could not down-weight one range); use the sigmas, or no "
      "loss");
}

// Refinement, then uncertainty and diagnosis of its minima: stage "refine".
void RefineAndDiagnose(const EstimationProblem& problem,
                       const EstimatorOptions& options,
                       const internal::Readmission* readmission,
                       EstimateResult* result) {
  const internal::Stopwatch clock;
  const double ambiguity_threshold = internal::AmbiguityThreshold(options);
  internal::RefinementOutcome refined = internal::Refine(
      problem, options, result->stages, readmission, ambiguity_threshold);
  if (readmission != nullptr) result->outliers = refined.outliers;
  result->iterations = refined.iterations;
  if (!refined.status.ok()) {
    result->status = refined.status;
    return;
  }
  const internal::RefinementSolution& best = refined.solutions.front();
  result->termination = best.summary.termination_type;
  result->ceres_brief_report = best.summary.BriefReport();
  result->pose = best.blocks->RelativePose();
  result->cost = best.summary.final_cost;  // 1/2 sum of squared whitened r
  const size_t n = problem.measurements.size();
  if (problem.odometry && best.blocks->chains[0].size() == n &&
      best.blocks->chains[1].size() == n) {
    result->refined_chains.emplace();
    for (int r = 0; r < 2; ++r) {
      for (const std::array<double, 3>& b : best.blocks->chains[r]) {
        (*result->refined_chains)[r].push_back(
            Pose2{b[0], b[1], WrapAngle(b[2])});
      }
    }
  }
  internal::Diagnose(refined.Problem(problem), options, refined.solutions,
                     ambiguity_threshold, result);
  EstimateStage stage;
  stage.name = "refine";
  stage.pose = result->pose;
  stage.cost = result->cost;
  stage.seconds = clock.Seconds();
  result->stages.push_back(stage);
}

// Stages 3-7 on `problem` (after the outlier stage), appended to `result`.
void SolveFromInitialization(const EstimationProblem& input_problem,
                             const EstimatorOptions& options,
                             const internal::Readmission* readmission,
                             EstimateResult* out) {
  EstimateResult& result = *out;
  const EstimationProblem* problem = &input_problem;
  // A robust loss needs independent ranges; a diagonal covariance becomes
  // sigmas.
  result.status = CheckLossNeedsIndependentRanges(*problem, options);
  if (!result.status.ok()) return;
  EstimationProblem independent;
  if (problem->range_covariance.has_value() &&
      options.loss != RobustLossType::kNone) {
    independent = internal::WithIndependentRanges(*problem);
    problem = &independent;
  }

  // 3. Initialization (pass 1).
  result.status = internal::InitializePose(*problem, options, &result.stages);
  if (!result.status.ok()) return;
  result.pose = result.stages.back().pose;
  result.cost = result.stages.back().cost;

  // 4. Second pass: the odometry uncertainty relinearised.
  if (problem->odometry.has_value() && options.second_pass) {
    EstimateStage stage;
    if (internal::SecondPass(*problem, options, result.pose, &stage)) {
      result.pose = stage.pose;
      result.cost = stage.cost;
      result.stages.push_back(std::move(stage));
    }
  }

  // 5-7. Refinement, uncertainty, diagnosis.
  result.loss = options.loss;
  if (options.refine) {
    RefineAndDiagnose(*problem, options, readmission, &result);
  }
}

bool HasAnswer(const EstimateResult& result) {
  return result.status.ok() || result.status.code() == StatusCode::kAmbiguous;
}

// The rejected ranges that the answer does not predict within `bound`
// standard deviations: |r| / sqrt(1 + g^T P g), g = dr/d(x, y, theta).
std::vector<int> StillRejected(const EstimationProblem& input,
                               const EstimateResult& result, double bound) {
  const std::vector<double> sigmas = internal::RangeSigmas(input);
  const double relative[3] = {result.pose.x, result.pose.y, result.pose.theta};
  std::vector<int> still;
  for (int i : result.outliers) {
    const RangeMeasurement& m = input.measurements[i];
    Eigen::Vector2d u = m.u, v = m.v;
    if (result.refined_chains) {
      u = internal::AntennaPosition(*input.odometry, 0, i,
                                    (*result.refined_chains)[0][i]);
      v = internal::AntennaPosition(*input.odometry, 1, i,
                                    (*result.refined_chains)[1][i]);
    }
    const RangeResidualTerms t = EvaluateRangeResidual(
        relative, u.x(), u.y(), v.x(), v.y(), m.range, 1.0 / sigmas[i]);
    const Eigen::Vector3d g(t.nx, t.ny, t.DThetaRelative());
    const double h = result.has_covariance ? g.dot(result.covariance * g) : 0;
    if (!(std::abs(t.residual) <= bound * std::sqrt(1.0 + std::max(h, 0.0)))) {
      still.push_back(i);
    }
  }
  return still;
}

// `input` without the ranges `rejected` (ascending): dropped without
// odometry; with odometry kept in the chains with a negligible weight, as
// the outlier stage does.
EstimationProblem WithoutRanges(const EstimationProblem& input,
                                const std::vector<int>& rejected) {
  EstimationProblem kept = input;
  if (rejected.empty()) return kept;
  const std::vector<double> sigmas = internal::RangeSigmas(input);
  if (!input.odometry) {
    kept.measurements.clear();
    kept.range_covariance.reset();
    size_t next = 0;
    for (size_t i = 0; i < input.measurements.size(); ++i) {
      if (next < rejected.size() && rejected[next] == static_cast<int>(i)) {
        ++next;
        continue;
      }
      kept.measurements.push_back(input.measurements[i]);
      kept.measurements.back().sigma = sigmas[i];
    }
    return kept;
  }
  kept.range_covariance.reset();
  double largest = 0.0;
  for (size_t i = 0; i < sigmas.size(); ++i) {
    kept.measurements[i].sigma = sigmas[i];
    largest = std::max(largest, sigmas[i]);
  }
  for (int i : rejected) {
    kept.measurements[i].sigma =
        internal::tunables::kRejectedSigmaFactor * largest;
  }
  return kept;
}

// Each input range's whitened residual at the answer, and its inlier flag.
void DescribeRanges(const EstimationProblem& input, EstimateResult* result) {
  if (!result->status.ok() && result->status.code() != StatusCode::kAmbiguous) {
    return;
  }
  const std::vector<double> sigmas = internal::RangeSigmas(input);
  const double relative[3] = {result->pose.x, result->pose.y,
                              result->pose.theta};
  result->ranges.resize(input.measurements.size());
  for (size_t i = 0; i < input.measurements.size(); ++i) {
    const RangeMeasurement& m = input.measurements[i];
    Eigen::Vector2d u = m.u, v = m.v;
    if (result->refined_chains) {
      u = internal::AntennaPosition(*input.odometry, 0, i,
                                    (*result->refined_chains)[0][i]);
      v = internal::AntennaPosition(*input.odometry, 1, i,
                                    (*result->refined_chains)[1][i]);
    }
    result->ranges[i].whitened_residual =
        EvaluateRangeResidual(relative, u.x(), u.y(), v.x(), v.y(), m.range,
                              1.0 / sigmas[i])
            .residual;
  }
  for (int i : result->outliers) result->ranges[i].inlier = false;
}

}  // namespace

EstimateResult Estimate(const EstimationProblem& given,
                        const EstimatorOptions& input_options) {
  EstimateResult result;
  // 1. Input checks; with odometry u, v are the poses' positions.
  result.status = internal::ValidateInput(given, input_options);
  if (!result.status.ok()) return result;
  EstimationProblem positioned;
  if (given.odometry) positioned = internal::WithOdometryPositions(given);
  const EstimationProblem& input = given.odometry ? positioned : given;
  result.loss = input_options.loss;
  result.loss_scale = input_options.loss_scale;
  if (result.status.ok()) {
    result.status = internal::CheckObservableGeometry(
        input, input_options.rigid_formation_sigmas);
  }
  if (!result.status.ok()) return result;

  // 2. Outlier stage: it may leave a smaller problem (the inliers), ask for
  // a robust loss, and put rejected ranges up for readmission.
  const EstimationProblem* problem = &input;
  EstimatorOptions options = input_options;
  internal::OutlierStageOutcome outliers;
  if (internal::OutlierStageApplies(input, options)) {
    outliers = internal::RunOutlierStage(input, options);
    if (!outliers.status.ok()) {
      result.status = outliers.status;
      return result;
    }
  }
  if (outliers.ran) {
    result.stages.push_back(outliers.stage);
    result.outliers = outliers.outliers;
    if (outliers.needs_robust_loss && options.loss == RobustLossType::kNone) {
      options.loss = RobustLossType::kHuber;
    }
    // With odometry the geometry was checked on all the ranges with their
    // own sigmas; the inflated sigmas would swamp its RMS sigma.
    if (input.odometry.has_value()) options.rigid_formation_sigmas = 0.0;
    if (outliers.problem) {
      problem = outliers.problem.get();
      result.status = internal::ValidateInput(*problem, options);
      if (result.status.ok()) {
        result.status = internal::CheckObservableGeometry(
            *problem, options.rigid_formation_sigmas);
      }
      if (!result.status.ok()) return result;
    }
  }

  SolveFromInitialization(*problem, options, outliers.readmission.get(),
                          &result);

  // 8. Final readmission of the ranges the answer predicts well.
  if (outliers.ran && options.refine && options.readmission_sigmas > 0.0) {
    for (int round = 0; round < internal::tunables::kReadmissionRounds;
         ++round) {
      if (result.outliers.empty() || !HasAnswer(result)) break;
      const std::vector<int> still =
          StillRejected(input, result, options.readmission_sigmas);
      if (still.size() == result.outliers.size()) break;
      EstimatorOptions again = options;
      again.loss = input_options.loss;
      if (input_options.loss == RobustLossType::kNone &&
          ((!input.odometry && !still.empty()) ||
           (input.odometry && outliers.needs_robust_loss))) {
        again.loss = RobustLossType::kHuber;
      }
      const EstimationProblem kept = WithoutRanges(input, still);
      EstimateResult next;
      next.loss_scale = input_options.loss_scale;
      next.stages.push_back(outliers.stage);
      next.outliers = still;
      SolveFromInitialization(kept, again, nullptr, &next);
      if (!HasAnswer(next)) break;  // keep the previous answer
      result = std::move(next);
    }
  }
  DescribeRanges(input, &result);
  return result;
}

}  // namespace rangepose
