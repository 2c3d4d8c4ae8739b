#include "rangepose/solvers/slam_factors.h"

#include <ceres/autodiff_cost_function.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>

#include "loss.h"
#include "range_noise.h"
#include "rangepose/cost_functions/pose2_manifold.h"
#include "rangepose/cost_functions/range_residual.h"

namespace rangepose {
namespace {

std::string FactorName(size_t i) {
  return "factors[" + std::to_string(i) + "]";
}

bool FiniteBlock(const double* block) {
  return std::isfinite(block[0]) && std::isfinite(block[1]) &&
         std::isfinite(block[2]);
}

// One block the call would add or use, for the aliasing check.
struct Span {
  std::uintptr_t begin = 0;
  std::uintptr_t end = 0;
  std::string name;  // empty for blocks already in the problem
};

// Ceres CHECKs that a block has one size and that no two blocks overlap in
// memory; both are checked here first.
Status CheckBlocks(const ceres::Problem& problem,
                   const std::vector<std::pair<double*, std::string>>& blocks) {
  std::vector<Span> spans;
  std::vector<double*> existing;
  problem.GetParameterBlocks(&existing);
  for (double* b : existing) {
    const auto begin = reinterpret_cast<std::uintptr_t>(b);
    spans.push_back(
        {begin, begin + sizeof(double) * problem.ParameterBlockSize(b), ""});
  }
  for (const auto& [block, name] : blocks) {
    if (problem.HasParameterBlock(block)) {
      if (problem.ParameterBlockSize(block) != 3) {
        return Status::InvalidArgument(
            name + ": already in the problem with size " +
            std::to_string(problem.ParameterBlockSize(block)) +
            " (a pose block has 3 doubles)");
      }
      continue;
    }
    const auto begin = reinterpret_cast<std::uintptr_t>(block);
    spans.push_back({begin, begin + 3 * sizeof(double), name});
  }
  std::sort(spans.begin(), spans.end(), [](const Span& a, const Span& b) {
    return a.begin < b.begin || (a.begin == b.begin && a.name < b.name);
  });
  for (size_t k = 1; k < spans.size(); ++k) {
    const Span& a = spans[k - 1];
    const Span& b = spans[k];
    if (a.begin == b.begin && a.end == b.end && !a.name.empty() &&
        !b.name.empty()) {
      continue;  // one new block shared by several factors
    }
    if (b.begin < a.end) {
      const std::string& name = b.name.empty() ? a.name : b.name;
      const std::string other = (b.name.empty() || a.name.empty())
                                    ? "a block already in the problem"
                                    : (name == a.name ? b.name : a.name);
      return Status::InvalidArgument(name + ": its 3 doubles overlap " + other);
    }
  }
  return Status::Ok();
}

Status CheckFactor(const RangeFactor& f, const double* relative_pose,
                   const std::string& name) {
  if (f.robot1_pose == nullptr || f.robot2_pose == nullptr) {
    return Status::InvalidArgument(
        name + (f.robot1_pose == nullptr ? ".robot1_pose" : ".robot2_pose") +
        " is null");
  }
  if (f.robot1_pose == f.robot2_pose) {
    return Status::InvalidArgument(
        name + ".robot1_pose and .robot2_pose are the same block");
  }
  if (f.robot1_pose == relative_pose || f.robot2_pose == relative_pose) {
    return Status::InvalidArgument(
        name +
        (f.robot1_pose == relative_pose ? ".robot1_pose" : ".robot2_pose") +
        " is the relative_pose block");
  }
  if (!FiniteBlock(f.robot1_pose) || !FiniteBlock(f.robot2_pose)) {
    return Status::InvalidArgument(
        name + (FiniteBlock(f.robot1_pose) ? ".robot2_pose" : ".robot1_pose") +
        " holds a non-finite value");
  }
  if (!f.antenna1.allFinite() || !f.antenna2.allFinite()) {
    return Status::InvalidArgument(name +
                                   ": antenna lever arms must be finite");
  }
  if (!(f.weight >= 0.0 && std::isfinite(f.weight))) {
    return Status::InvalidArgument(name + ".weight must be finite and >= 0");
  }
  if (f.loss != RobustLossType::kNone &&
      !(f.loss_scale > 0.0 && std::isfinite(f.loss_scale))) {
    return Status::InvalidArgument(name + ".loss_scale must be finite and > 0");
  }
  return Status::Ok();
}

}  // namespace

Status RangeFactorsFromEstimate(const EstimationProblem& problem,
                                const EstimateResult& result,
                                const std::vector<double*>& robot1_poses,
                                const std::vector<double*>& robot2_poses,
                                std::vector<RangeFactor>* factors) {
  if (factors == nullptr) {
    return Status::InvalidArgument("factors must not be null");
  }
  const size_t n = problem.measurements.size();
  if (result.ranges.size() != n) {
    return Status::InvalidArgument(
        "result: has " + std::to_string(result.ranges.size()) + " ranges for " +
        std::to_string(n) +
        " measurements (not an Estimate() result of this problem?)");
  }
  if (robot1_poses.size() != n || robot2_poses.size() != n) {
    return Status::InvalidArgument(
        "robot1_poses, robot2_poses: need one block per measurement (got " +
        std::to_string(robot1_poses.size()) + " and " +
        std::to_string(robot2_poses.size()) + " for " + std::to_string(n) +
        ")");
  }
  if (problem.range_covariance &&
      !internal::IsDiagonal(*problem.range_covariance)) {
    return Status::InvalidArgument(
        "problem.range_covariance has off-diagonal entries: correlated ranges "
        "are not independent factors (use CorrelatedRangeResidual)");
  }
  std::vector<RangeFactor> out(n);
  for (size_t i = 0; i < n; ++i) {
    RangeFactor& f = out[i];
    f.range = problem.measurements[i].range;
    f.sigma = problem.range_covariance
                  ? std::sqrt((*problem.range_covariance)(i, i))
                  : problem.measurements[i].sigma;
    f.robot1_pose = robot1_poses[i];
    f.robot2_pose = robot2_poses[i];
    f.weight = result.ranges[i].inlier ? 1.0 : 0.0;
    f.loss = result.loss;
    f.loss_scale = result.loss_scale;
  }
  *factors = std::move(out);
  return Status::Ok();
}

Status AddRangeFactors(const std::vector<RangeFactor>& factors,
                       double* relative_pose, ceres::Problem* problem,
                       std::vector<ceres::ResidualBlockId>* residual_ids) {
  if (problem == nullptr) {
    return Status::InvalidArgument("problem must not be null");
  }
  if (relative_pose == nullptr) {
    return Status::InvalidArgument("relative_pose must not be null");
  }
  if (!FiniteBlock(relative_pose)) {
    return Status::InvalidArgument(
        "relative_pose holds a non-finite value (seed it first)");
  }
  // Everything is checked and created before anything is added.
  std::vector<std::pair<double*, std::string>> blocks = {
      {relative_pose, "relative_pose"}};
  std::vector<std::unique_ptr<ceres::CostFunction>> costs(factors.size());
  for (size_t i = 0; i < factors.size(); ++i) {
    const RangeFactor& f = factors[i];
    const std::string name = FactorName(i);
    Status s = CheckFactor(f, relative_pose, name);
    ceres::CostFunction* cost = nullptr;
    if (s.ok()) s = RangeResidual::Create(f.range, f.sigma, &cost);
    if (!s.ok()) {
      return s.message().rfind(name, 0) == 0
                 ? s
                 : Status::InvalidArgument(name + "." + s.message());
    }
    costs[i].reset(cost);
    blocks.emplace_back(f.robot1_pose, name + ".robot1_pose");
    blocks.emplace_back(f.robot2_pose, name + ".robot2_pose");
    if (f.weight == 0.0) {
      costs[i].reset();
      continue;
    }
    const double sigma = f.sigma / std::sqrt(f.weight);
    if (!(sigma > 0.0 && std::isfinite(sigma))) {
      return Status::InvalidArgument(name +
                                     ": sigma / sqrt(weight) is not finite");
    }
    if (f.antenna1.isZero(0.0) && f.antenna2.isZero(0.0)) {
      if (f.weight != 1.0)
        costs[i].reset(RangeResidual::Create(f.range, sigma));
    } else {
      costs[i].reset(
          new ceres::AutoDiffCostFunction<AntennaRangeFunctor, 1, 3, 3, 3>(
              new AntennaRangeFunctor(f.range, sigma, f.antenna1, f.antenna2)));
    }
  }
  const Status blocks_ok = CheckBlocks(*problem, blocks);
  if (!blocks_ok.ok()) return blocks_ok;

  if (!problem->HasParameterBlock(relative_pose)) {
    problem->AddParameterBlock(relative_pose, 3, new Pose2Manifold);
  } else if (problem->GetManifold(relative_pose) == nullptr) {
    problem->SetManifold(relative_pose, new Pose2Manifold);
  }
  for (size_t i = 0; i < factors.size(); ++i) {
    ceres::ResidualBlockId id = nullptr;
    if (costs[i]) {
      const RangeFactor& f = factors[i];
      id = problem->AddResidualBlock(
          costs[i].release(), internal::MakeLoss(f.loss, f.loss_scale),
          relative_pose, f.robot1_pose, f.robot2_pose);
    }
    if (residual_ids != nullptr) residual_ids->push_back(id);
  }
  return Status::Ok();
}

}  // namespace rangepose
