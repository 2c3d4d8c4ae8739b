// rangepose: the one angle convention. Headings and heading differences are
// wrapped to (-pi, pi].
#ifndef RANGEPOSE_CORE_ANGLE_H_
#define RANGEPOSE_CORE_ANGLE_H_

#include <cmath>

namespace rangepose {

// Wraps an angle to (-pi, pi]; non-finite input is returned unchanged.
double WrapAngle(double angle);

// The same for ceres::Jet and other scalar types with floor/ceil (autodiff
// functors): angle - 2 pi ceil((angle - pi) / 2 pi). The derivative is 1
// everywhere but at the wrap point.
template <typename T>
inline T WrapAngle(const T& angle) {
  using std::ceil;
  const T two_pi(2.0 * M_PI);
  return angle - two_pi * ceil((angle - T(M_PI)) / two_pi);
}

}  // namespace rangepose

#endif  // RANGEPOSE_CORE_ANGLE_H_
