// rangepose internal: initial values for the odometry pose blocks.
//
// Dead reckoning drifts: over hundreds of measurements the chains start far
// from the optimum of (5) and Gauss-Newton can end in a wrong local minimum.
// With the relative pose held at a good estimate, an extended Kalman filter
// over both robots' poses (odometry prediction with the first-order model of
// odometry.h, one range update per measurement) followed by a
// Rauch-Tung-Striebel smoother gives poses near the optimum in O(N).
#ifndef RANGEPOSE_SOLVERS_SRC_CHAIN_SMOOTHER_H_
#define RANGEPOSE_SOLVERS_SRC_CHAIN_SMOOTHER_H_

#include <vector>

#include "rangepose/globalinit/types.h"
#include "rangepose/solvers/estimator.h"

namespace rangepose {
namespace internal {

// Smoothed poses of robot 1 (in {1}) and robot 2 (in {2}) at every
// measurement, given the relative pose. `variances` are the range variances
// (R_ii). The first poses are the odometry's (exact). The odometry must be
// valid (ValidateOdometryChain) with one pose per measurement.
void SmoothOdometryChains(const EstimationProblem& problem,
                          const std::vector<double>& variances,
                          const Pose2& relative, std::vector<Pose2>* robot1,
                          std::vector<Pose2>* robot2);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_CHAIN_SMOOTHER_H_
