#include "refinement.h"

#include <algorithm>
#include <iterator>
#include <utility>

#include "chain_smoother.h"
#include "loss.h"
#include "range_noise.h"
#include "start_selection.h"
#include "tunables.h"

namespace rangepose {
namespace internal {
namespace {

// The refinement's working state: the solves so far and what failed.
class Refiner {
 public:
  Refiner(const EstimationProblem& input, const EstimatorOptions& options,
          const Readmission* readmission, double threshold,
          RefinementOutcome* outcome)
      : input_(input),
        options_(options),
        readmission_(readmission),
        threshold_(threshold),
        length_(LengthScale(input.measurements)),
        outcome_(outcome) {
    if (readmission_ != nullptr) outcome_->outliers = readmission_->rejected;
  }

  // Every start on the first `count` measurements.
  bool SolveStarts(const std::vector<Pose2>& starts, int count) {
    std::vector<RefinementSolution> solutions;
    for (const Pose2& initial : starts) {
      auto blocks = std::make_unique<Blocks>();
      blocks->SetRelativePose(initial);
      if (input_.odometry.has_value())
        ExtendChains(*input_.odometry, count, blocks.get());
      if (!Solve(count, std::move(blocks), nullptr, &solutions)) return false;
    }
    Replace(std::move(solutions));
    return true;
  }

  // From each window solution: smoothed chains, the chain LM, then Ceres on
  // the whole problem. The best window's chain solve decides readmission.
  bool SolveWholeProblem() {
    const int n = static_cast<int>(input_.measurements.size());
    const std::vector<double> variances = RangeVariances(input_);
    const std::vector<double> sigmas = RangeSigmas(input_);
    const std::unique_ptr<ceres::LossFunction> loss(
        MakeLoss(options_.loss, options_.loss_scale));
    std::vector<RefinementSolution> solutions;
    for (const RefinementSolution& window : outcome_->solutions) {
      auto blocks = std::make_unique<Blocks>();
      const Pose2 window_pose = window.blocks->RelativePose();
      std::copy(window.blocks->relative, window.blocks->relative + 3,
                blocks->relative);
      std::vector<Pose2> robot1, robot2;
      SmoothOdometryChains(input_, variances, window_pose, &robot1, &robot2);
      // The O(N) Levenberg-Marquardt on the chains and the relative pose
      // (independent ranges only); its estimate of the relative pose's
      // marginal information lets the Ceres solve stop once the relative
      // pose moves by less than 0.3% of a standard deviation per step.
      Eigen::Matrix3d chain_information;
      bool have_chain_information = false;
      if (!input_.range_covariance.has_value()) {
        ChainRefinementOptions chain_options;
        chain_options.relative_pose_tolerance =
            options_.relative_pose_tolerance;
        if (!(options_.relative_pose_tolerance > 0.0)) {
          chain_options.relative_pose_mahalanobis_tolerance = 0.0;
        }
        chain_options.length_scale = length_;
        Pose2 relative = window_pose;
        const ChainRefinementSummary chains =
            RefineOdometryChains(input_, sigmas, loss.get(), chain_options,
                                 &relative, &robot1, &robot2);
        if (chains.ok) {
          blocks->SetRelativePose(relative);
          chain_information = chains.relative_information;
          have_chain_information = chains.has_relative_information;
        }
      }
      for (int k = 0; k < n; ++k) {
        blocks->chains[0].push_back(
            {robot1[k].x, robot1[k].y, robot1[k].theta});
        blocks->chains[1].push_back(
            {robot2[k].x, robot2[k].y, robot2[k].theta});
      }
      if (readmission_ != nullptr && !readmission_done_) Readmit(*blocks);
      if (!Solve(n, std::move(blocks),
                 have_chain_information ? &chain_information : nullptr,
                 &solutions)) {
        return false;
      }
    }
    Replace(std::move(solutions));
    return true;
  }

  // Readmission without a chain solve: the ranges the best solution fits go
  // back in with their own sigmas, and every solution is solved again from
  // where it is.
  bool ReadmitAndResolve() {
    if (readmission_ == nullptr || readmission_done_ ||
        outcome_->solutions.empty() ||
        !Readmit(*outcome_->solutions.front().blocks)) {
      return true;
    }
    const int n = static_cast<int>(input_.measurements.size());
    std::vector<RefinementSolution> solutions;
    for (const RefinementSolution& solution : outcome_->solutions) {
      if (!Solve(n, std::make_unique<Blocks>(*solution.blocks), nullptr,
                 &solutions)) {
        return false;
      }
    }
    Replace(std::move(solutions));
    return true;
  }

  const std::string& failure() const { return failure_; }

 private:
  // One solve on the current problem; a usable solution joins `kept`.
  bool Solve(int count, std::unique_ptr<Blocks> blocks,
             const Eigen::Matrix3d* relative_information,
             std::vector<RefinementSolution>* kept) {
    RefinementSolution solved;
    outcome_->status =
        SolveWindow(outcome_->Problem(input_), options_, count,
                    std::move(blocks), &solved, relative_information);
    if (!outcome_->status.ok()) return false;
    outcome_->iterations += static_cast<int>(solved.summary.iterations.size());
    if (!solved.summary.IsSolutionUsable()) {
      failure_ = solved.summary.message;
      return true;
    }
    kept->push_back(std::move(solved));
    return true;
  }

  // Readmits the rejected ranges that `at` fits; true when any was.
  bool Readmit(const Blocks& at) {
    readmission_done_ = true;
    const std::vector<int> readmitted = Readmitted(input_, *readmission_, at);
    outcome_->outliers.clear();
    std::set_difference(readmission_->rejected.begin(),
                        readmission_->rejected.end(), readmitted.begin(),
                        readmitted.end(),
                        std::back_inserter(outcome_->outliers));
    if (readmitted.empty()) return false;
    outcome_->readmitted_problem = std::make_unique<EstimationProblem>(
        WithReadmitted(input_, *readmission_, readmitted));
    return true;
  }

  // Best first, repeats of one minimum merged, only those within the
  // ambiguity threshold (2 dJ, J = 1/2 sum r^2) of the best.
  void Replace(std::vector<RefinementSolution> solutions) {
    std::sort(solutions.begin(), solutions.end(),
              [](const RefinementSolution& a, const RefinementSolution& b) {
                return a.summary.final_cost < b.summary.final_cost;
              });
    std::vector<RefinementSolution> kept;
    for (RefinementSolution& s : solutions) {
      bool known = false;
      for (const RefinementSolution& k : kept) {
        known = known ||
                PoseDistance(s.blocks->RelativePose(), k.blocks->RelativePose(),
                             length_) < tunables::kSameMinimum;
      }
      if (known) continue;
      if (!kept.empty() &&
          !(2.0 * (s.summary.final_cost - kept.front().summary.final_cost) <
            threshold_)) {
        continue;
      }
      kept.push_back(std::move(s));
    }
    outcome_->solutions = std::move(kept);
  }

  const EstimationProblem& input_;
  const EstimatorOptions& options_;
  const Readmission* readmission_;
  const double threshold_;
  const double length_;
  RefinementOutcome* outcome_;
  bool readmission_done_ = false;
  std::string failure_;
};

}  // namespace

RefinementOutcome Refine(const EstimationProblem& problem,
                         const EstimatorOptions& options,
                         const std::vector<EstimateStage>& stages,
                         const Readmission* readmission,
                         double ambiguity_threshold) {
  RefinementOutcome outcome;
  std::vector<Pose2> starts = CollectStarts(stages);
  if (!problem.odometry.has_value() && options.loss == RobustLossType::kNone) {
    starts = RankRangeOnlyStarts(problem, options, stages, starts,
                                 ambiguity_threshold);
  }
  Refiner refiner(problem, options, readmission, ambiguity_threshold, &outcome);
  const int n = static_cast<int>(problem.measurements.size());
  const int count =
      problem.odometry.has_value() ? std::min(n, tunables::kFirstWindow) : n;
  if (!refiner.SolveStarts(starts, count)) return outcome;
  if (!outcome.solutions.empty() && count < n && !refiner.SolveWholeProblem()) {
    return outcome;
  }
  if (!refiner.ReadmitAndResolve()) return outcome;
  if (outcome.solutions.empty()) {
    outcome.status = Status::SolverFailure(
        "Ceres refinement failed from every start: " + refiner.failure());
  }
  return outcome;
}

}  // namespace internal
}  // namespace rangepose
