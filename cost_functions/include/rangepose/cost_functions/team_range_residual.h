// rangepose: the range residual of a team (docs/team.md, "Joint problem"):
// a distance between two antennas on two robots, each robot with its own
// odometry frame F_r = (t_r, theta_r) in the reference's frame and node pose
// x = (p, phi) in that frame, the antenna's lever arm `a` fixed in the body
// frame at the node:
//   q_a = t_a + C(theta_a) (p_a + C(phi_a) a_a)   (antenna a, reference frame)
//   q_b = t_b + C(theta_b) (p_b + C(phi_b) a_b)
//   r   = (|q_a - q_b| + b - z) / sigma
// the cost (5) of docs/math.md with u, v the antennas' positions, which
// rotate with the pose blocks they belong to; b is the pair's constant range
// bias (a block of its own) or 0.
//
// Blocks: frame_a [x, y, theta] (3), pose_a [x, y, phi] (3), frame_b (3),
// pose_b (3), and with_bias: bias [b] (1). Analytic Jacobians, with n the
// unit vector (q_a - q_b) / |q_a - q_b| and J = [0 -1; 1 0]:
//   dr/dt_a = n^T,       dr/dtheta_a = n^T J (q_a - t_a),
//   dr/dp_a = n^T C(theta_a),  dr/dphi_a = n^T C(theta_a) J C(phi_a) a_a,
// the negatives for b, dr/db = 1, all over sigma. At q_a = q_b the gradient
// of the distance is undefined: the position Jacobians are then zero.
//
// Ownership: Create returns a new object owned by the caller (the
// ceres::Problem takes it by default). Invalid input never aborts.
//
//   ceres::CostFunction* cost = nullptr;
//   Status s = TeamRangeResidual::Create(z, sigma, a_a, a_b, true, &cost);
//   problem.AddResidualBlock(cost, nullptr, frame_a, pose_a, frame_b,
//                            pose_b, &bias);
#ifndef RANGEPOSE_COST_FUNCTIONS_TEAM_RANGE_RESIDUAL_H_
#define RANGEPOSE_COST_FUNCTIONS_TEAM_RANGE_RESIDUAL_H_

#include <ceres/cost_function.h>

#include <Eigen/Core>

#include "rangepose/core/status.h"

namespace rangepose {

class TeamRangeResidual final : public ceres::CostFunction {
 public:
  // range, sigma: finite, > 0 (m); antennas finite (m).
  static Status Create(double range, double sigma,
                       const Eigen::Vector2d& antenna_a,
                       const Eigen::Vector2d& antenna_b, bool with_bias,
                       ceres::CostFunction** cost_function);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  // The residual alone (bias 0 when with_bias is false and bias null).
  static double Residual(double range, double sigma,
                         const Eigen::Vector2d& antenna_a,
                         const Eigen::Vector2d& antenna_b,
                         const double* frame_a, const double* pose_a,
                         const double* frame_b, const double* pose_b,
                         double bias);

 private:
  TeamRangeResidual(double range, double sigma,
                    const Eigen::Vector2d& antenna_a,
                    const Eigen::Vector2d& antenna_b, bool with_bias);

  double range_;
  double inv_sigma_;
  Eigen::Vector2d antenna_a_;
  Eigen::Vector2d antenna_b_;
  bool with_bias_;
};

}  // namespace rangepose

#endif  // RANGEPOSE_COST_FUNCTIONS_TEAM_RANGE_RESIDUAL_H_
