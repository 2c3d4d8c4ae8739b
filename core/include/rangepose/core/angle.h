// rangepose: the one angle convention. Headings and heading differences are
// wrapped to (-pi, pi].
#ifndef RANGEPOSE_CORE_ANGLE_H_
#define RANGEPOSE_CORE_ANGLE_H_

#include <cmath>

namespace rangepose {

// Wraps an angle to (-pi, pi]; non-finite input is returned unchanged.
double WrapAngle(double angle);

// The same for ceres::Jet and other scalar types with ceil and comparisons
// (autodiff functors): angle - 2 pi ceil((angle - pi) / 2 pi), moved back
// into (-pi, pi] when rounding leaves it an ulp outside (an angle an ulp
// above -pi). The derivative is 1 everywhere but at the wrap point. On
// doubles it equals WrapAngle(double) for |angle| < 3 pi and agrees to
// rounding beyond; unlike it, +-inf gives NaN.
template <typename T>
inline T WrapAngle(const T& angle) {
  using std::ceil;
  const T two_pi(2.0 * M_PI);
  T wrapped = angle - two_pi * ceil((angle - T(M_PI)) / two_pi);
  if (wrapped > T(M_PI)) {
    wrapped -= two_pi;
  } else if (wrapped <= T(-M_PI)) {
    wrapped += two_pi;
  }
  return wrapped;
}

}  // namespace rangepose

#endif  // RANGEPOSE_CORE_ANGLE_H_
