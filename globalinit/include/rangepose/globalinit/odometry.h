// rangepose: odometry uncertainty along a robot's pose chain (paper Sec. VI).
//
// A robot's poses x_0, ..., x_{N-1} at the N measurement times are chained by
// odometry increments d_k = x_{k-1}^-1 x_k, expressed in x_{k-1}'s frame, with
// covariances Q_k (order x, y, theta). The first pose is exact: it defines the
// robot's odometry frame. To first order the pose errors obey
//   e_k = F_k e_{k-1} + G_k n_k,
//   F_k = [I, J (t_k - t_{k-1}); 0, 1],  G_k = diag(C(theta_{k-1}), 1),
// which gives the joint covariance of all poses, and of the positions that
// the squared-distance residuals depend on.
#ifndef RANGEPOSE_GLOBALINIT_ODOMETRY_H_
#define RANGEPOSE_GLOBALINIT_ODOMETRY_H_

#include <Eigen/Core>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"

namespace rangepose {

// a^-1 b: the pose of b in a's frame.
Pose2 Between(const Pose2& a, const Pose2& b);

// One robot's odometry at the N measurement times: its poses in its own
// frame (the first one defines the frame and is exact) and the covariances
// of the N - 1 increments between consecutive ones, in the earlier pose's
// frame (order x, y, theta).
struct OdometryChain {
  std::vector<Pose2> poses;
  std::vector<Eigen::Matrix3d> increment_covariances;
};

// Checks sizes (N - 1 covariances for N poses), finiteness, and that every
// covariance is symmetric positive semi-definite. O(N).
Status ValidateOdometryChain(
    const std::vector<Pose2>& poses,
    const std::vector<Eigen::Matrix3d>& increment_covariances);

// The first-order error model of one step of the chain (see above):
// e_k = F e_{k-1} + G n_k for the step from `previous` to `current`.
Eigen::Matrix3d OdometryErrorTransition(const Pose2& previous,
                                        const Pose2& current);
Eigen::Matrix3d OdometryNoiseInput(const Pose2& previous);

// Joint covariance of the poses (3N x 3N, blocks (x, y, theta) per pose) and
// of the positions (2N x 2N, (x, y) per pose). Dense, O(N^2) memory: for long
// chains use the OdometryChain form of SolveSdWlsSecondPass, which never
// builds it. `increment_covariances[k]` is
// the covariance of the increment from poses[k] to poses[k + 1] (N - 1 of
// them). Fails on sizes that do not match, non-finite values, or
// covariances that are not symmetric positive semi-definite.
Status PropagateOdometryCovariance(
    const std::vector<Pose2>& poses,
    const std::vector<Eigen::Matrix3d>& increment_covariances,
    Eigen::MatrixXd* pose_covariance, Eigen::MatrixXd* position_covariance);

}  // namespace rangepose

#endif  // RANGEPOSE_GLOBALINIT_ODOMETRY_H_
