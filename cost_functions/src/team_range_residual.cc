#include "rangepose/cost_functions/team_range_residual.h"

#include <cmath>

#include "check.h"

namespace rangepose {
namespace {

Eigen::Matrix2d Rot(double theta) {
  const double c = std::cos(theta), s = std::sin(theta);
  Eigen::Matrix2d r;
  r << c, -s, s, c;
  return r;
}

// J x for J = [0 -1; 1 0].
Eigen::Vector2d Perp(const Eigen::Vector2d& x) {
  return Eigen::Vector2d(-x.y(), x.x());
}

// One end of the range: the antenna in the reference frame and what the
// Jacobians need.
struct End {
  Eigen::Matrix2d frame_rotation;  // C(theta)
  Eigen::Vector2d in_frame;        // p + C(phi) a (in the robot's frame)
  Eigen::Vector2d lever_rotated;   // C(phi) a
  Eigen::Vector2d position;        // t + C(theta) in_frame
};

End Antenna(const double* frame, const double* pose,
            const Eigen::Vector2d& antenna) {
  End e;
  e.frame_rotation = Rot(frame[2]);
  e.lever_rotated = Rot(pose[2]) * antenna;
  e.in_frame = Eigen::Vector2d(pose[0], pose[1]) + e.lever_rotated;
  e.position =
      Eigen::Vector2d(frame[0], frame[1]) + e.frame_rotation * e.in_frame;
  return e;
}

// dr/d(frame) and dr/d(pose) of one end, sign +1 for a, -1 for b.
void EndJacobians(const End& e, const Eigen::Vector2d& n, double scale,
                  double* frame_jacobian, double* pose_jacobian) {
  if (frame_jacobian != nullptr) {
    frame_jacobian[0] = scale * n.x();
    frame_jacobian[1] = scale * n.y();
    frame_jacobian[2] = scale * n.dot(Perp(e.frame_rotation * e.in_frame));
  }
  if (pose_jacobian != nullptr) {
    const Eigen::Vector2d g = e.frame_rotation.transpose() * n;  // C^T n
    pose_jacobian[0] = scale * g.x();
    pose_jacobian[1] = scale * g.y();
    pose_jacobian[2] = scale * g.dot(Perp(e.lever_rotated));
  }
}

}  // namespace

TeamRangeResidual::TeamRangeResidual(double range, double sigma,
                                     const Eigen::Vector2d& antenna_a,
                                     const Eigen::Vector2d& antenna_b,
                                     bool with_bias)
    : range_(range),
      inv_sigma_(1.0 / sigma),
      antenna_a_(antenna_a),
      antenna_b_(antenna_b),
      with_bias_(with_bias) {
  set_num_residuals(1);
  std::vector<int32_t>* sizes = mutable_parameter_block_sizes();
  *sizes = {3, 3, 3, 3};
  if (with_bias) sizes->push_back(1);
}

Status TeamRangeResidual::Create(double range, double sigma,
                                 const Eigen::Vector2d& antenna_a,
                                 const Eigen::Vector2d& antenna_b,
                                 bool with_bias,
                                 ceres::CostFunction** cost_function) {
  *cost_function = nullptr;
  Status status = internal::CheckRange("range", range);
  if (!status.ok()) return status;
  status = internal::CheckSigma("sigma", sigma);
  if (!status.ok()) return status;
  if (!antenna_a.allFinite() || !antenna_b.allFinite()) {
    return Status::InvalidArgument(
        "antenna lever arms must be finite (m, in the robot's body frame)");
  }
  *cost_function =
      new TeamRangeResidual(range, sigma, antenna_a, antenna_b, with_bias);
  return Status::Ok();
}

double TeamRangeResidual::Residual(double range, double sigma,
                                   const Eigen::Vector2d& antenna_a,
                                   const Eigen::Vector2d& antenna_b,
                                   const double* frame_a, const double* pose_a,
                                   const double* frame_b, const double* pose_b,
                                   double bias) {
  const Eigen::Vector2d d = Antenna(frame_a, pose_a, antenna_a).position -
                            Antenna(frame_b, pose_b, antenna_b).position;
  return (d.norm() + bias - range) / sigma;
}

bool TeamRangeResidual::Evaluate(double const* const* parameters,
                                 double* residuals, double** jacobians) const {
  const End a = Antenna(parameters[0], parameters[1], antenna_a_);
  const End b = Antenna(parameters[2], parameters[3], antenna_b_);
  const double bias = with_bias_ ? parameters[4][0] : 0.0;
  const Eigen::Vector2d d = a.position - b.position;
  const double distance = d.norm();
  residuals[0] = (distance + bias - range_) * inv_sigma_;
  if (jacobians == nullptr) return true;
  const Eigen::Vector2d n = distance > 1e-12 ? Eigen::Vector2d(d / distance)
                                             : Eigen::Vector2d::Zero();
  EndJacobians(a, n, inv_sigma_, jacobians[0], jacobians[1]);
  EndJacobians(b, n, -inv_sigma_, jacobians[2], jacobians[3]);
  if (with_bias_ && jacobians[4] != nullptr) jacobians[4][0] = inv_sigma_;
  return true;
}

}  // namespace rangepose
