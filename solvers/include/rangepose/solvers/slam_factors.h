// rangepose: range factors for the caller's own ceres::Problem (SLAM
// backends).
//
// Adds one range residual (|p + C v - u| - z) / sigma (eq. 1, 3, 5) per
// measurement, tying the caller's relative pose block [x, y, phi] (frame {2}
// in frame {1}) to the caller's robot pose blocks [x, y, theta] (robot 1 in
// {1}, robot 2 in {2}) at each measurement time. Seed the relative pose with
// Estimate() or SolveSdWls() first: the cost (5) has local minima.
//
// Ownership: parameter blocks stay the caller's and must outlive the problem.
// The cost functions, the loss function and the Pose2Manifold set on the
// relative pose block (only when it has no manifold yet) are handed to
// `problem`, which must take ownership of them (the ceres::Problem::Options
// default, TAKE_OWNERSHIP); with DO_NOT_TAKE_OWNERSHIP they would leak.
#ifndef RANGEPOSE_SOLVERS_SLAM_FACTORS_H_
#define RANGEPOSE_SOLVERS_SLAM_FACTORS_H_

#include <ceres/problem.h>

#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"
#include "rangepose/solvers/estimator.h"

namespace rangepose {

struct RangeFactorOptions {
  // Robust loss on the whitened residuals. Default kNone.
  RobustLossType loss = RobustLossType::kNone;
  // Loss scale in sigmas. Default 2.0.
  double loss_scale = 2.0;
};

// measurements[i].range and .sigma are used (u, v come from the pose
// blocks); robot1_poses[i], robot2_poses[i] are 3-double blocks. On error
// nothing is added. `residual_ids` (optional) receives one id per range.
Status AddRangeFactors(
    const std::vector<RangeMeasurement>& measurements, double* relative_pose,
    const std::vector<double*>& robot1_poses,
    const std::vector<double*>& robot2_poses, ceres::Problem* problem,
    const RangeFactorOptions& options = RangeFactorOptions(),
    std::vector<ceres::ResidualBlockId>* residual_ids = nullptr);

}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SLAM_FACTORS_H_
