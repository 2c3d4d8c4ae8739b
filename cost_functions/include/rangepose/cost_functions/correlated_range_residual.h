// rangepose: one residual block over N ranges with correlated noise.
//
// Trawny & Roumeliotis, ICRA 2010, eq. (4)-(5): n ~ N(0, R) with R a full
// N x N covariance, e_i = |w_i| - z_i, w_i = p + C(phi) v_i - u_i (eq. 1, 3).
// With R = L L^T (Cholesky) the residual is r = L^-1 e, so |r|^2 = e^T R^-1 e
// and ceres minimises the WLS cost (5). A full R also arises from the second
// pass that folds odometry uncertainty into the ranges (Sec. VI).
//
// Two forms, analytic Jacobians:
//   CorrelatedRangeResidual           N residuals; one block, the relative
//                                     pose [x, y, phi] (3); u_i, v_i known.
//   CorrelatedRangeRobotPoseResidual  N residuals; blocks, in this order:
//                                       0:          relative pose [x, y, phi]
//                                       1 .. K1:    robot-1 poses [x, y, th]
//                                       K1+1 .. K1+K2: robot-2 poses
//                                     measurement i uses robot-1 pose
//                                     robot1_index[i] and robot-2 pose
//                                     robot2_index[i] (0-based among each
//                                     robot's poses; K1, K2 = max index + 1,
//                                     every pose 0 .. K-1 used, so K <= N).
//                                     Poses shared by several measurements
//                                     appear once, as ceres requires
//                                     distinct blocks in one residual block.
//                                     Headings do not enter (zero columns).
// Evaluation is O(N^2) (L^-1 is formed once, in Create).
//
// Ownership and errors as in range_residual.h: the caller owns the returned
// object until it is handed to ceres::Problem; invalid input returns a
// Status (or nullptr), never aborts.
#ifndef RANGEPOSE_COST_FUNCTIONS_CORRELATED_RANGE_RESIDUAL_H_
#define RANGEPOSE_COST_FUNCTIONS_CORRELATED_RANGE_RESIDUAL_H_

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"

namespace rangepose {

class CorrelatedRangeResidual final : public ceres::CostFunction {
 public:
  // measurements: u, v finite, range finite and > 0 (sigma ignored), N >= 1;
  // range_covariance: N x N, symmetric positive definite (m^2).
  static Status Create(const std::vector<RangeMeasurement>& measurements,
                       const Eigen::MatrixXd& range_covariance,
                       ceres::CostFunction** cost_function);
  // As above; nullptr on invalid input.
  static ceres::CostFunction* Create(
      const std::vector<RangeMeasurement>& measurements,
      const Eigen::MatrixXd& range_covariance);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  CorrelatedRangeResidual(const std::vector<RangeMeasurement>& measurements,
                          Eigen::MatrixXd inverse_cholesky);

  Eigen::Matrix2Xd u_;
  Eigen::Matrix2Xd v_;
  Eigen::VectorXd ranges_;
  Eigen::MatrixXd inverse_cholesky_;  // L^-1, lower triangular.
};

class CorrelatedRangeRobotPoseResidual final : public ceres::CostFunction {
 public:
  // ranges: N finite, > 0 (m); range_covariance: N x N SPD (m^2);
  // robot1_index, robot2_index: N entries each, in [0, N), covering
  // 0 .. K-1 without gaps. Pass the blocks to AddResidualBlock as a
  // std::vector<double*> in the layout above.
  static Status Create(const Eigen::VectorXd& ranges,
                       const Eigen::MatrixXd& range_covariance,
                       const std::vector<int>& robot1_index,
                       const std::vector<int>& robot2_index,
                       ceres::CostFunction** cost_function);
  // One robot pose per measurement for each robot (index i): 2N + 1 blocks,
  // [relative, robot-1 pose 0 .. N-1, robot-2 pose 0 .. N-1].
  static Status Create(const Eigen::VectorXd& ranges,
                       const Eigen::MatrixXd& range_covariance,
                       ceres::CostFunction** cost_function);
  // As above; nullptr on invalid input.
  static ceres::CostFunction* Create(const Eigen::VectorXd& ranges,
                                     const Eigen::MatrixXd& range_covariance,
                                     const std::vector<int>& robot1_index,
                                     const std::vector<int>& robot2_index);

  int num_robot1_poses() const { return num_robot1_poses_; }
  int num_robot2_poses() const { return num_robot2_poses_; }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  CorrelatedRangeRobotPoseResidual(Eigen::VectorXd ranges,
                                   Eigen::MatrixXd inverse_cholesky,
                                   std::vector<int> robot1_index,
                                   std::vector<int> robot2_index);

  Eigen::VectorXd ranges_;
  Eigen::MatrixXd inverse_cholesky_;  // L^-1, lower triangular.
  std::vector<int> robot1_index_;
  std::vector<int> robot2_index_;
  int num_robot1_poses_ = 0;
  int num_robot2_poses_ = 0;
};

}  // namespace rangepose

#endif  // RANGEPOSE_COST_FUNCTIONS_CORRELATED_RANGE_RESIDUAL_H_
