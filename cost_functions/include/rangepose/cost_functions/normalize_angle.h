// rangepose: angle wrapping usable with ceres::Jet (autodiff functors).
#ifndef RANGEPOSE_COST_FUNCTIONS_NORMALIZE_ANGLE_H_
#define RANGEPOSE_COST_FUNCTIONS_NORMALIZE_ANGLE_H_

#include <cmath>

namespace rangepose {

// Wraps an angle to [-pi, pi); the derivative is 1 everywhere but at the
// wrap point. For plain doubles prefer rangepose::WrapAngle ((-pi, pi]).
template <typename T>
inline T NormalizeAngle(const T& angle) {
  using std::floor;
  const T two_pi(2.0 * M_PI);
  return angle - two_pi * floor((angle + T(M_PI)) / two_pi);
}

}  // namespace rangepose

#endif  // RANGEPOSE_COST_FUNCTIONS_NORMALIZE_ANGLE_H_
