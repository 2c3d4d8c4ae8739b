// rangepose: the range model, evaluated in one place. Every Ceres functor,
// Gauss-Newton loop, filter update and readmission test uses it.
//
// docs/math.md, "Measurement model": w = p + C(theta) v - u (eq. 1, 3); the
// predicted distance is |w| and the whitened residual of a range z with
// standard deviation sigma is r = (|w| - z) / sigma (eq. 5).
//
// Floating-point order (kept by every caller, so that the analytic and the
// templated forms give the same bits on doubles):
//   C v = (c vx - s vy, s vx + c vy), w = (p + C v) - u,
//   |w| = sqrt(wx^2 + wy^2), r = (|w| - z) * (1 / sigma).
#ifndef RANGEPOSE_CORE_RANGE_MODEL_H_
#define RANGEPOSE_CORE_RANGE_MODEL_H_

#include <cmath>

namespace rangepose {
namespace range_model_internal {

// C v and w = p + C v - u, with c = cos(theta), s = sin(theta). T is the
// scalar of the pose (double or ceres::Jet), U that of u and v (T or
// double).
template <typename T, typename U>
inline void RangeVector(const T& x, const T& y, const T& c, const T& s,
                        const U& ux, const U& uy, const U& vx, const U& vy,
                        T* cvx, T* cvy, T* wx, T* wy) {
  *cvx = c * vx - s * vy;
  *cvy = s * vx + c * vy;
  *wx = x + *cvx - ux;
  *wy = y + *cvy - uy;
}

}  // namespace range_model_internal

// r and what every Jacobian follows from: n = w / (|w| sigma) (zero at
// |w| = 0, where |w| is not differentiable) and C v. Then
//   dr/dp = n^T, dr/dtheta = n^T J C v (J C v = [-(Cv)_y, (Cv)_x]),
//   dr/du = -n^T, dr/dv = n^T C.
// Unused members cost nothing: the evaluation is inline, and a caller that
// reads only `residual` or `distance` compiles to just those.
struct RangeResidualTerms {
  double residual = 0.0;
  double distance = 0.0;  // |w|
  double nx = 0.0, ny = 0.0;
  double cvx = 0.0, cvy = 0.0;
  double c = 1.0, s = 0.0;  // cos(theta), sin(theta)

  // dr/dtheta of the relative pose (dr/dx = nx, dr/dy = ny).
  double DThetaRelative() const { return ny * cvx - nx * cvy; }
  // dr/dv = n^T C.
  double DVx() const { return c * nx + s * ny; }
  double DVy() const { return -s * nx + c * ny; }
};

// The terms at relative pose (x, y, theta) with cos and sin of theta given
// (callers that evaluate many ranges at one pose compute them once).
// inv_sigma = 1 gives the unwhitened error |w| - z and n = w / |w|.
inline RangeResidualTerms EvaluateRangeResidual(double x, double y, double c,
                                                double s, double ux, double uy,
                                                double vx, double vy,
                                                double range,
                                                double inv_sigma) {
  RangeResidualTerms t;
  t.c = c;
  t.s = s;
  double wx, wy;
  range_model_internal::RangeVector(x, y, c, s, ux, uy, vx, vy, &t.cvx, &t.cvy,
                                    &wx, &wy);
  t.distance = std::sqrt(wx * wx + wy * wy);
  t.residual = (t.distance - range) * inv_sigma;
  const double scale = t.distance > 0.0 ? inv_sigma / t.distance : 0.0;
  t.nx = wx * scale;
  t.ny = wy * scale;
  return t;
}

// The same at relative pose (x, y, theta) = relative[0..2].
inline RangeResidualTerms EvaluateRangeResidual(const double* relative,
                                                double ux, double uy, double vx,
                                                double vy, double range,
                                                double inv_sigma) {
  return EvaluateRangeResidual(relative[0], relative[1], std::cos(relative[2]),
                               std::sin(relative[2]), ux, uy, vx, vy, range,
                               inv_sigma);
}

// |p + C v - u| at relative pose relative[0..2] for a templated scalar T
// (autodiff functors); u and v are T or double. On doubles it equals
// EvaluateRangeResidual(...).distance bit for bit.
template <typename T, typename U>
inline T PredictedRange(const T* relative, const U& ux, const U& uy,
                        const U& vx, const U& vy) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T c = cos(relative[2]);
  const T s = sin(relative[2]);
  T cvx, cvy, wx, wy;
  range_model_internal::RangeVector(relative[0], relative[1], c, s, ux, uy, vx,
                                    vy, &cvx, &cvy, &wx, &wy);
  return sqrt(wx * wx + wy * wy);
}

}  // namespace rangepose

#endif  // RANGEPOSE_CORE_RANGE_MODEL_H_
