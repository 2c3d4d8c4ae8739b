// rangepose: range factors for the caller's own ceres::Problem (SLAM
// backends).
//
// Adds one range residual sqrt(weight) (|p + C v - u| - z) / sigma (eq. 1, 3,
// 5) per factor, tying the caller's relative pose block [x, y, phi] (frame
// {2} in frame {1}) to the caller's robot pose blocks [x, y, theta] (robot 1
// in {1}, robot 2 in {2}); u and v are the antennas' positions, the blocks'
// positions plus the rotated lever arms. Seed the relative pose with
// Estimate() or SolveSdWls() first: the cost (5) has local minima.
//
// Never aborts: everything Ceres would CHECK (block sizes and manifolds
// already in the problem, the same or overlapping memory passed for two
// blocks, non-finite values) is checked first and returned as
// kInvalidArgument naming the argument; on error nothing is added.
//
// Ownership, one sentence per pointer:
//   problem        the caller's; must use the default
//                  Problem::Options::*_ownership = TAKE_OWNERSHIP, as it is
//                  handed the new cost functions, losses and manifold.
//   relative_pose  the caller's 3 doubles, must outlive the problem; gets a
//                  new Pose2Manifold (owned by the problem) when it has none.
//   robot*_pose    the caller's 3 doubles each, must outlive the problem;
//                  factors may share them.
//   residual_ids   the caller's; receives ids owned by the problem.
//
//   std::vector<rangepose::RangeFactor> factors;
//   for (size_t i = 0; i < n; ++i) {
//     rangepose::RangeFactor f;
//     f.range = z[i];
//     f.sigma = 0.05;
//     f.robot1_pose = x1[i].data();
//     f.robot2_pose = x2[i].data();
//     f.weight = result.ranges[i].inlier ? 1.0 : 0.0;  // Estimate's decision
//     factors.push_back(f);
//   }
//   Status s = rangepose::AddRangeFactors(factors, relative, &problem);
#ifndef RANGEPOSE_SOLVERS_SLAM_FACTORS_H_
#define RANGEPOSE_SOLVERS_SLAM_FACTORS_H_

#include <ceres/problem.h>

#include <Eigen/Core>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/solvers/estimator.h"

namespace rangepose {

// One range between two robot pose blocks.
struct RangeFactor {
  double range = 0.0;             // measured distance, m; finite, > 0.
  double sigma = 0.0;             // its standard deviation, m; finite, > 0.
  double* robot1_pose = nullptr;  // [x, y, theta] of robot 1 in {1}.
  double* robot2_pose = nullptr;  // [x, y, theta] of robot 2 in {2}.
  // Antenna positions in each robot's body frame, m. Default zero.
  Eigen::Vector2d antenna1 = Eigen::Vector2d::Zero();
  Eigen::Vector2d antenna2 = Eigen::Vector2d::Zero();
  // Scales the squared residual (an inverse variance factor); finite, >= 0.
  // 0 leaves the factor out (e.g. an outlier of Estimate). Default 1.
  double weight = 1.0;
  // Robust loss on this factor's whitened residual, scale in sigmas; each
  // factor gets its own loss object. Default kNone, 2.0.
  RobustLossType loss = RobustLossType::kNone;
  double loss_scale = 2.0;
};

// The factors for `problem`'s ranges as Estimate() weighed them: weight 0
// for its outliers, 1 otherwise, and the loss its refinement used;
// robot*_poses[i] are the blocks at measurement i. Sizes must match.
Status RangeFactorsFromEstimate(const EstimationProblem& problem,
                                const EstimateResult& result,
                                const std::vector<double*>& robot1_poses,
                                const std::vector<double*>& robot2_poses,
                                std::vector<RangeFactor>* factors);

// Adds the factors with weight > 0. `residual_ids` (optional) receives one
// id per factor, nullptr for those left out.
Status AddRangeFactors(
    const std::vector<RangeFactor>& factors, double* relative_pose,
    ceres::Problem* problem,
    std::vector<ceres::ResidualBlockId>* residual_ids = nullptr);

}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SLAM_FACTORS_H_
