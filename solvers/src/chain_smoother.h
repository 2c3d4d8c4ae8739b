// rangepose internal: initial values for the odometry pose blocks.
//
// Dead reckoning drifts: over hundreds of measurements the chains start far
// from the optimum of (5) and Gauss-Newton can end in a wrong local minimum.
// With the relative pose held at a good estimate, an extended Kalman filter
// over both robots' poses (odometry prediction with the first-order model of
// odometry.h, one range update per measurement) followed by a
// Rauch-Tung-Striebel smoother gives poses near the optimum in O(N). Its
// linearisation along the way leaves the chains' cost still about 10x the
// optimum's on long runs; a few O(N) Levenberg-Marquardt steps on the chains
// and the relative pose (RefineOdometryChains) close most of that before the
// Ceres solve of the whole problem, which is several times dearer per
// iteration.
#ifndef RANGEPOSE_SOLVERS_SRC_CHAIN_SMOOTHER_H_
#define RANGEPOSE_SOLVERS_SRC_CHAIN_SMOOTHER_H_

#include <ceres/loss_function.h>

#include <Eigen/Core>
#include <vector>

#include "rangepose/core/types.h"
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

struct ChainRefinementOptions {
  // Also solve for the relative pose (else it is held fixed). Default true.
  bool vary_relative = true;
  // Accepted steps at most. Default 20.
  int max_steps = 20;
  // Stop once a step lowers the cost by less than this fraction. Default
  // 1e-9.
  double function_tolerance = 1e-9;
  // With vary_relative: stop after two accepted steps in a row that move the
  // relative pose by less than this (translation over length_scale plus
  // heading, rad), as the estimator's Ceres callback does. Default 1e-5.
  double relative_pose_tolerance = 1e-5;
  double length_scale = 1.0;  // m
  // ... or by less than this squared Mahalanobis distance under the
  // relative pose's marginal information (the Schur complement of the
  // step's normal equations). Default 1e-5 (0.3% of a standard
  // deviation).
  double relative_pose_mahalanobis_tolerance = 1e-5;
  // Give up after this many rejected steps in a row (the damping grows
  // each time). Default 6.
  int max_consecutive_rejections = 6;
};

// What RefineOdometryChains did; costs are (5) plus the odometry terms, as
// Ceres counts them (1/2 sum of squared whitened residuals, robust loss on
// the ranges).
struct ChainRefinementSummary {
  double initial_cost = 0.0;
  double final_cost = 0.0;
  int steps = 0;        // accepted steps
  int evaluations = 0;  // cost evaluations, rejected steps included
  bool ok = false;      // false: a residual could not be built or evaluated
  // With vary_relative and at least one step: the relative pose's marginal
  // information (Gauss-Newton) at the returned point.
  bool has_relative_information = false;
  Eigen::Matrix3d relative_information = Eigen::Matrix3d::Zero();
};

// Levenberg-Marquardt on (5) plus the odometry terms over both pose chains
// and the relative pose, from `relative`, `robot1`, `robot2` (updated in
// place; the first poses stay). Each range couples only the two robots'
// poses at its time (and the relative pose), each odometry term only
// consecutive poses of one robot, so the chain part of the normal equations
// is block tridiagonal over [robot-1 pose_k, robot-2 pose_k] with a 3-column
// border for the relative pose: one step is a 6 x 6 block Cholesky sweep and
// a 3 x 3 Schur complement, O(N), several times cheaper than a Ceres
// iteration on the same problem. The residuals are rangepose's own cost
// functions, so the objective is exactly the one Ceres then refines.
// `sigmas` are the range standard deviations; `loss` (may be nullptr) the
// robust loss on the whitened ranges, handled by reweighting. Independent
// ranges only (no full range covariance).
ChainRefinementSummary RefineOdometryChains(
    const EstimationProblem& problem, const std::vector<double>& sigmas,
    const ceres::LossFunction* loss, const ChainRefinementOptions& options,
    Pose2* relative, std::vector<Pose2>* robot1, std::vector<Pose2>* robot2);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_CHAIN_SMOOTHER_H_
