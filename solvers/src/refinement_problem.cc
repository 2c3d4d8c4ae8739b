#include "refinement_problem.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "input_checks.h"
#include "loss.h"
#include "range_noise.h"
#include "rangepose/core/angle.h"
#include "rangepose/cost_functions/correlated_range_residual.h"
#include "rangepose/cost_functions/odometry_residual.h"
#include "rangepose/cost_functions/pose2_manifold.h"
#include "rangepose/cost_functions/range_residual.h"
#include "rangepose/globalinit/odometry.h"
#include "tunables.h"

namespace rangepose {
namespace internal {

Pose2 Blocks::RelativePose() const {
  return Pose2{relative[0], relative[1], WrapAngle(relative[2])};
}

void Blocks::SetRelativePose(const Pose2& pose) {
  relative[0] = pose.x;
  relative[1] = pose.y;
  relative[2] = pose.theta;
}

namespace {

Status MeasurementError(int i, const Status& s) {
  return Status::InvalidArgument("measurements[" + std::to_string(i) +
                                 "]: " + s.message());
}

// Without odometry: the relative pose is the only block.
Status AddFixedPositionRanges(const EstimationProblem& input, int n,
                              ceres::LossFunction* loss, Blocks* blocks,
                              ceres::Problem* problem) {
  const std::vector<RangeMeasurement>& ms = input.measurements;
  if (input.range_covariance.has_value()) {
    ceres::CostFunction* cost = nullptr;
    const Status s =
        CorrelatedRangeResidual::Create(ms, *input.range_covariance, &cost);
    if (!s.ok()) return s;
    problem->AddResidualBlock(cost, loss, blocks->relative);
    return Status::Ok();
  }
  // Most precise first: the Householder QR of DENSE_QR and the SVD of the
  // covariance then keep the information of the other ranges when the
  // weights span many orders of magnitude (Powell & Reid's row ordering).
  std::vector<int> order(static_cast<size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&ms](int a, int b) { return ms[a].sigma < ms[b].sigma; });
  for (int i : order) {
    ceres::CostFunction* cost = nullptr;
    const Status s = FixedPositionRangeResidual::Create(ms[i], &cost);
    if (!s.ok()) return MeasurementError(i, s);
    problem->AddResidualBlock(cost, loss, blocks->relative);
  }
  return Status::Ok();
}

// With odometry: ranges between the robots' pose blocks.
Status AddChainRanges(const EstimationProblem& input, int n,
                      ceres::LossFunction* loss, Blocks* blocks,
                      ceres::Problem* problem) {
  const std::vector<RangeMeasurement>& ms = input.measurements;
  if (input.range_covariance.has_value()) {
    Eigen::VectorXd ranges(n);
    for (int i = 0; i < n; ++i) ranges(i) = ms[i].range;
    ceres::CostFunction* cost = nullptr;
    const Status s = CorrelatedRangeRobotPoseResidual::Create(
        ranges, input.range_covariance->topLeftCorner(n, n), &cost);
    if (!s.ok()) return s;
    std::vector<double*> parameters = {blocks->relative};
    for (const auto& chain : blocks->chains) {
      for (int i = 0; i < n; ++i) {
        parameters.push_back(const_cast<double*>(chain[i].data()));
      }
    }
    problem->AddResidualBlock(cost, loss, parameters);
    return Status::Ok();
  }
  for (int i = 0; i < n; ++i) {
    ceres::CostFunction* cost = nullptr;
    const Eigen::Vector2d a1 = OdometryAntenna(*input.odometry, 0, i);
    const Eigen::Vector2d a2 = OdometryAntenna(*input.odometry, 1, i);
    const Status s = RangeResidual::Create(ms[i].range, ms[i].sigma, &cost);
    if (!s.ok()) return MeasurementError(i, s);
    if (!a1.isZero(0.0) || !a2.isZero(0.0)) {
      // The lever arms rotate with the pose blocks (range_residual.h).
      delete cost;
      cost = CreateAntennaRangeResidual(ms[i].range, ms[i].sigma, a1, a2);
      CHECK(cost != nullptr);  // range, sigma checked above, arms by input
    }
    problem->AddResidualBlock(cost, loss, blocks->relative,
                              blocks->chains[0][i].data(),
                              blocks->chains[1][i].data());
  }
  return Status::Ok();
}

}  // namespace

Status BuildProblem(const EstimationProblem& input,
                    const EstimatorOptions& options, int count, Blocks* blocks,
                    ceres::Problem* problem) {
  const int n = count;
  auto* manifold = new Pose2Manifold;  // owned by the problem once set
  problem->AddParameterBlock(blocks->relative, 3, manifold);
  ceres::LossFunction* loss = MakeLoss(options.loss, options.loss_scale);
  if (!input.odometry.has_value()) {
    return AddFixedPositionRanges(input, n, loss, blocks, problem);
  }
  for (int i = 0; i < n; ++i) {
    for (auto& chain : blocks->chains) {
      problem->AddParameterBlock(chain[i].data(), 3, manifold);
    }
  }
  // The first poses define the robots' frames.
  for (auto& chain : blocks->chains) {
    problem->SetParameterBlockConstant(chain[0].data());
  }
  for (int robot = 0; robot < 2; ++robot) {
    const OdometryChain& odometry = input.odometry->chains[robot];
    std::vector<std::array<double, 3>>& chain = blocks->chains[robot];
    for (int k = 1; k < n; ++k) {
      ceres::CostFunction* cost = nullptr;
      const Status s = OdometryResidual::Create(
          Between(odometry.poses[k - 1], odometry.poses[k]),
          odometry.increment_covariances[k - 1], &cost);
      if (!s.ok()) {
        return Status::InvalidArgument("robot " + std::to_string(robot + 1) +
                                       " odometry increment " +
                                       std::to_string(k) + ": " + s.message());
      }
      problem->AddResidualBlock(cost, nullptr, chain[k - 1].data(),
                                chain[k].data());
    }
  }
  return AddChainRanges(input, n, loss, blocks, problem);
}

void ExtendChains(const OdometryData& odometry, int count, Blocks* blocks) {
  for (int robot = 0; robot < 2; ++robot) {
    const std::vector<Pose2>& poses = odometry.chains[robot].poses;
    std::vector<std::array<double, 3>>& b = blocks->chains[robot];
    const int old = static_cast<int>(b.size());
    b.resize(count);
    for (int k = old; k < count; ++k) {
      Pose2 pose = poses[0];
      if (k > 0) {
        pose = Pose2{b[k - 1][0], b[k - 1][1], b[k - 1][2]}.Compose(
            Between(poses[k - 1], poses[k]));
      }
      b[k] = {pose.x, pose.y, pose.theta};
    }
  }
}

namespace {

// Stops Ceres once the relative pose block has stopped moving: with long
// odometry chains the far pose blocks converge slowly (Gauss-Newton is
// linear where ranges constrain them only tangentially), long after the
// relative pose has settled.
class RelativePoseConvergence : public ceres::IterationCallback {
 public:
  // `information` (may be nullptr): the relative pose's marginal
  // information; a step whose squared Mahalanobis length under it is below
  // tunables::kSettledMahalanobis2 also counts as small.
  RelativePoseConvergence(const double* relative, double length,
                          double tolerance, const Eigen::Matrix3d* information)
      : relative_(relative),
        length_(length),
        tolerance_(tolerance),
        information_(information) {
    std::copy(relative, relative + 3, previous_);
  }
  ceres::CallbackReturnType operator()(
      const ceres::IterationSummary& summary) override {
    if (!summary.step_is_successful) return ceres::SOLVER_CONTINUE;
    const double change =
        std::hypot(relative_[0] - previous_[0], relative_[1] - previous_[1]) /
            length_ +
        std::abs(WrapAngle(relative_[2] - previous_[2]));
    const Eigen::Vector3d step(relative_[0] - previous_[0],
                               relative_[1] - previous_[1],
                               WrapAngle(relative_[2] - previous_[2]));
    std::copy(relative_, relative_ + 3, previous_);
    if (summary.iteration == 0) return ceres::SOLVER_CONTINUE;
    const bool small =
        change < tolerance_ ||
        (information_ != nullptr &&
         step.dot(*information_ * step) < tunables::kSettledMahalanobis2);
    // Small steps in a row, so one lucky step does not stop it.
    settled_ = small ? settled_ + 1 : 0;
    return settled_ >= tunables::kSettledSteps
               ? ceres::SOLVER_TERMINATE_SUCCESSFULLY
               : ceres::SOLVER_CONTINUE;
  }

 private:
  const double* relative_;
  double previous_[3];
  double length_, tolerance_;
  const Eigen::Matrix3d* information_;
  int settled_ = 0;
};

// The caller's solver options, adapted to the problem's size.
ceres::Solver::Options SolverOptionsFor(const EstimationProblem& input,
                                        const EstimatorOptions& options,
                                        int count) {
  ceres::Solver::Options solver_options = options.solver_options;
  if (input.odometry.has_value() &&
      solver_options.linear_solver_type == ceres::DENSE_QR &&
      count > tunables::kSparseLinearSolverAbove) {
    solver_options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  }
  // The whole problem after the first window: left at the default
  // Levenberg-Marquardt from radius 1e12, the first Gauss-Newton steps from
  // the smoothed chains overshoot, the radius collapses (to ~1e6, damping the
  // weak directions of the far pose blocks) and then grows by only a few
  // percent per step, so the solve crawls and the relative pose is stopped
  // short of the optimum (up to a few percent of its standard deviation).
  // Dogleg bounds the step instead of damping it, and an unsuccessful step
  // costs only a residual evaluation (the factorisation is reused); from
  // radius 100 it stops closer to the optimum in fewer iterations.
  if (input.odometry.has_value() && count > tunables::kFirstWindow &&
      count == static_cast<int>(input.measurements.size()) &&
      solver_options.trust_region_strategy_type == ceres::LEVENBERG_MARQUARDT &&
      solver_options.initial_trust_region_radius ==
          EstimatorOptions::DefaultSolverOptions()
              .initial_trust_region_radius) {
    solver_options.trust_region_strategy_type = ceres::DOGLEG;
    solver_options.initial_trust_region_radius =
        tunables::kFullProblemTrustRegionRadius;
  }
  return solver_options;
}

}  // namespace

Status SolveWindow(const EstimationProblem& input,
                   const EstimatorOptions& options, int count,
                   std::unique_ptr<Blocks> blocks, RefinementSolution* out,
                   const Eigen::Matrix3d* relative_information) {
  out->blocks = std::move(blocks);
  out->problem = std::make_unique<ceres::Problem>();
  const Status status = BuildProblem(input, options, count, out->blocks.get(),
                                     out->problem.get());
  if (!status.ok()) return status;
  ceres::Solver::Options solver_options =
      SolverOptionsFor(input, options, count);
  RelativePoseConvergence convergence(
      out->blocks->relative, LengthScale(input.measurements),
      options.relative_pose_tolerance, relative_information);
  if (input.odometry.has_value() && options.relative_pose_tolerance > 0.0) {
    solver_options.update_state_every_iteration = true;
    solver_options.callbacks.push_back(&convergence);
  }
  ceres::Solve(solver_options, out->problem.get(), &out->summary);
  return Status::Ok();
}

}  // namespace internal
}  // namespace rangepose
