#include "rangepose/solvers/slam_factors.h"

#include <cmath>
#include <memory>
#include <string>

#include "loss.h"
#include "rangepose/cost_functions/pose2_manifold.h"
#include "rangepose/cost_functions/range_residual.h"

namespace rangepose {

Status AddRangeFactors(const std::vector<RangeMeasurement>& measurements,
                       double* relative_pose,
                       const std::vector<double*>& robot1_poses,
                       const std::vector<double*>& robot2_poses,
                       ceres::Problem* problem,
                       const RangeFactorOptions& options,
                       std::vector<ceres::ResidualBlockId>* residual_ids) {
  if (problem == nullptr || relative_pose == nullptr) {
    return Status::InvalidArgument("problem and relative_pose must be set");
  }
  const size_t n = measurements.size();
  if (robot1_poses.size() != n || robot2_poses.size() != n) {
    return Status::InvalidArgument(
        "need one robot-1 and one robot-2 pose block per measurement (got " +
        std::to_string(robot1_poses.size()) + " and " +
        std::to_string(robot2_poses.size()) + " for " + std::to_string(n) +
        ")");
  }
  if (options.loss != RobustLossType::kNone &&
      !(options.loss_scale > 0.0 && std::isfinite(options.loss_scale))) {
    return Status::InvalidArgument("loss_scale must be finite and > 0");
  }
  // Create everything first so that nothing is added on error.
  std::vector<std::unique_ptr<ceres::CostFunction>> costs;
  for (size_t i = 0; i < n; ++i) {
    if (robot1_poses[i] == nullptr || robot2_poses[i] == nullptr) {
      return Status::InvalidArgument("pose block " + std::to_string(i) +
                                     " is null");
    }
    ceres::CostFunction* cost = nullptr;
    const Status s = RangeResidual::Create(measurements[i].range,
                                           measurements[i].sigma, &cost);
    if (!s.ok()) {
      return Status::InvalidArgument("measurements[" + std::to_string(i) +
                                     "]: " + s.message());
    }
    costs.emplace_back(cost);
  }
  ceres::LossFunction* loss =
      internal::MakeLoss(options.loss, options.loss_scale);
  if (!problem->HasParameterBlock(relative_pose)) {
    problem->AddParameterBlock(relative_pose, 3, new Pose2Manifold);
  } else if (problem->GetManifold(relative_pose) == nullptr) {
    problem->SetManifold(relative_pose, new Pose2Manifold);
  }
  for (size_t i = 0; i < n; ++i) {
    const ceres::ResidualBlockId id =
        problem->AddResidualBlock(costs[i].release(), loss, relative_pose,
                                  robot1_poses[i], robot2_poses[i]);
    if (residual_ids != nullptr) residual_ids->push_back(id);
  }
  return Status::Ok();
}

}  // namespace rangepose
