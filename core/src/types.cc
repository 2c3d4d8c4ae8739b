#include "rangepose/core/types.h"

#include <cmath>

namespace rangepose {

Eigen::Matrix2d RotationMatrix(double theta) {
  const double c = std::cos(theta), s = std::sin(theta);
  Eigen::Matrix2d rotation;
  rotation << c, -s, s, c;
  return rotation;
}

Eigen::Matrix2d Pose2::rotation() const { return RotationMatrix(theta); }

Eigen::Vector2d Pose2::Transform(const Eigen::Vector2d& v) const {
  return translation() + rotation() * v;
}

Pose2 Pose2::Inverse() const {
  const Eigen::Vector2d t = -rotation().transpose() * translation();
  return Pose2{t.x(), t.y(), WrapAngle(-theta)};
}

Pose2 Pose2::Compose(const Pose2& other) const {
  const Eigen::Vector2d t = Transform(other.translation());
  return Pose2{t.x(), t.y(), WrapAngle(theta + other.theta)};
}

}  // namespace rangepose
