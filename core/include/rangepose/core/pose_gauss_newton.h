// rangepose: Gauss-Newton with step halving over one planar pose, the one
// small dense least-squares loop of the library (ranking refinement starts,
// RANSAC refits). Header-only: the problem is a template parameter, so the
// hot loops inline.
#ifndef RANGEPOSE_CORE_POSE_GAUSS_NEWTON_H_
#define RANGEPOSE_CORE_POSE_GAUSS_NEWTON_H_

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>

#include "rangepose/core/angle.h"
#include "rangepose/core/types.h"

namespace rangepose {

struct PoseGaussNewtonOptions {
  // Gauss-Newton steps at most. Default 30.
  int max_iterations = 30;
  // A step is tried at fractions 1, 1/2, ..., 2^-(max_step_halvings - 1) of
  // its length until the cost decreases. Default 10.
  int max_step_halvings = 10;
  // Accept a trial whose cost equals the current one. Default false.
  bool accept_equal_cost = false;
  // Stop when an accepted step lowers the cost by at most this times
  // (1 + cost). 0 turns it off. Default 1e-14.
  double relative_cost_tolerance = 1e-14;
  // Stop when the full step's squared length under J^T J (its Mahalanobis
  // length in standard deviations, squared) is below this. 0 turns it off.
  // Default 0.
  double step_information_tolerance = 0.0;
};

struct PoseGaussNewtonSummary {
  double cost = 0.0;  // at the returned pose
  int iterations = 0;
  // The normal equations gave a non-finite step (singular or NaN data).
  bool singular = false;
};

// Minimises problem.Cost(pose) from *pose. `Problem` provides
//   double Cost(const Pose2& pose) const;                  // 1/2 |r|^2
//   void Linearize(const Pose2& pose, Eigen::Matrix3d* jtj,
//                  Eigen::Vector3d* jtr) const;            // J^T J, J^T r
// with J = dr/d(x, y, theta). The heading stays wrapped to (-pi, pi].
template <typename Problem>
PoseGaussNewtonSummary MinimizePoseGaussNewton(
    const Problem& problem, const PoseGaussNewtonOptions& options,
    Pose2* pose) {
  PoseGaussNewtonSummary summary;
  summary.cost = problem.Cost(*pose);
  for (int it = 0; it < options.max_iterations; ++it) {
    Eigen::Matrix3d jtj;
    Eigen::Vector3d jtr;
    problem.Linearize(*pose, &jtj, &jtr);
    const Eigen::Vector3d step = jtj.ldlt().solve(-jtr);
    if (!step.allFinite()) {
      summary.singular = true;
      break;
    }
    ++summary.iterations;
    bool improved = false;
    double fraction = 1.0;
    for (int halving = 0; halving < options.max_step_halvings && !improved;
         ++halving, fraction *= 0.5) {
      const Pose2 trial{pose->x + fraction * step(0),
                        pose->y + fraction * step(1),
                        WrapAngle(pose->theta + fraction * step(2))};
      const double trial_cost = problem.Cost(trial);
      if (trial_cost < summary.cost ||
          (options.accept_equal_cost && trial_cost == summary.cost)) {
        improved = true;
        const double decrease = summary.cost - trial_cost;
        *pose = trial;
        summary.cost = trial_cost;
        if (options.relative_cost_tolerance > 0.0 &&
            decrease <=
                options.relative_cost_tolerance * (1.0 + summary.cost)) {
          return summary;
        }
      }
    }
    if (!improved ||
        step.dot(jtj * step) < options.step_information_tolerance) {
      break;
    }
  }
  return summary;
}

}  // namespace rangepose

#endif  // RANGEPOSE_CORE_POSE_GAUSS_NEWTON_H_
