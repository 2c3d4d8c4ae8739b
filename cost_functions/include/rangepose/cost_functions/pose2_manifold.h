// rangepose: a Ceres manifold for planar pose blocks [x, y, theta].
//
// Use it for the relative pose block [x, y, phi] (frame {2} in frame {1}) and
// for robot pose blocks [x, y, theta] (a robot in its own odometry frame).
// The tangent space is R^3 and Plus is addition, so both Jacobians are the
// identity; the only difference from a Euclidean block is that theta stays in
// (-pi, pi]: Plus wraps its result and Minus returns the wrapped difference,
// so Plus(x, Minus(y, x)) == y modulo 2 pi.
//
// Ownership: ceres::Problem::SetManifold takes ownership by default
// (Problem::Options::manifold_ownership); one instance may be shared by any
// number of blocks of the same problem.
//
//   auto* manifold = new rangepose::Pose2Manifold;
//   problem.SetManifold(relative_pose, manifold);
//   problem.SetManifold(robot1_pose_k, manifold);
#ifndef RANGEPOSE_COST_FUNCTIONS_POSE2_MANIFOLD_H_
#define RANGEPOSE_COST_FUNCTIONS_POSE2_MANIFOLD_H_

#include <ceres/manifold.h>

namespace rangepose {

class Pose2Manifold final : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 3; }
  int TangentSize() const override { return 3; }
  // x_plus_delta = [x + dx, y + dy, wrap(theta + dtheta)]. Returns false
  // when the result is not finite (Ceres then rejects the step).
  bool Plus(const double* x, const double* delta,
            double* x_plus_delta) const override;
  // Identity (3 x 3, row-major).
  bool PlusJacobian(const double* x, double* jacobian) const override;
  // y_minus_x = [y - x (position), wrap(theta_y - theta_x)].
  bool Minus(const double* y, const double* x,
             double* y_minus_x) const override;
  // Identity (3 x 3, row-major).
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

}  // namespace rangepose

#endif  // RANGEPOSE_COST_FUNCTIONS_POSE2_MANIFOLD_H_
