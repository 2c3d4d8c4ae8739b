// rangepose: basic types shared by all layers.
//
// Frame convention (Trawny & Roumeliotis, ICRA 2010, eq. 1): the relative pose
// is the pose of frame {2} in frame {1}. With p = [x, y] and C = C(theta), a
// point with coordinates v in frame {2} has coordinates p + C v in frame {1}.
// Units: metres and radians throughout.
#ifndef RANGEPOSE_CORE_TYPES_H_
#define RANGEPOSE_CORE_TYPES_H_

#include <Eigen/Core>

#include "rangepose/core/angle.h"

namespace rangepose {

// One robot-to-robot distance measurement (eq. 1, 3).
struct RangeMeasurement {
  Eigen::Vector2d u = Eigen::Vector2d::Zero();  // robot 1 in frame {1}, m.
  Eigen::Vector2d v = Eigen::Vector2d::Zero();  // robot 2 in frame {2}, m.
  double range = 0.0;  // measured distance z_i = |p + C v - u| + n_i, m.
  double sigma = 0.0;  // standard deviation of the range noise n_i, m.
};

// A planar pose: translation (x, y) in metres and heading theta in radians.
struct Pose2 {
  double x = 0.0;
  double y = 0.0;
  double theta = 0.0;

  Eigen::Vector2d translation() const { return Eigen::Vector2d(x, y); }
  Eigen::Matrix2d rotation() const;
  // p + C(theta) v: coordinates in frame {1} of the point v given in {2}.
  Eigen::Vector2d Transform(const Eigen::Vector2d& v) const;
  // The pose of {1} in {2}.
  Pose2 Inverse() const;
  // This pose composed with `other` (this * other).
  Pose2 Compose(const Pose2& other) const;
};

// C(theta) = [[cos, -sin], [sin, cos]].
Eigen::Matrix2d RotationMatrix(double theta);

}  // namespace rangepose

#endif  // RANGEPOSE_CORE_TYPES_H_
