// rangepose internal: the heading profile of the SD-WLS cost (13),
//   g(theta) = min_p F(p, theta),  F = 1/2 [m;1]^T M [m;1],
// computed exactly for each heading (docs/sdwls_template.md, "Self-check").
#ifndef RANGEPOSE_GLOBALINIT_SRC_SDWLS_PROFILE_H_
#define RANGEPOSE_GLOBALINIT_SRC_SDWLS_PROFILE_H_

#include <Eigen/Core>

#include "rangepose/globalinit/squared_distance_model.h"

namespace rangepose {
namespace internal {

struct ProfilePoint {
  double theta = 0.0;
  Eigen::Vector2d p = Eigen::Vector2d::Zero();
  double cost = 0.0;  // g(theta) = F(p, theta).
};

// The global minimum over the translation of (13) at heading `theta`. For a
// fixed heading (13) is a quadratic in w = (r, x, y) with r = |p|^2: a
// generalised trust-region problem, solved through its single Lagrange
// multiplier (the one that makes the Lagrangian's Hessian PSD).
ProfilePoint MinimizeOverTranslation(const Matrix8d& M, double theta);

// Golden-section refinement of a profile minimum bracketed by [lo, hi].
ProfilePoint RefineProfileMinimum(const Matrix8d& M, double lo, double hi,
                                  int iterations);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_GLOBALINIT_SRC_SDWLS_PROFILE_H_
