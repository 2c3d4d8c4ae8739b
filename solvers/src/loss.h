// rangepose internal: the robust loss named by RobustLossType.
#ifndef RANGEPOSE_SOLVERS_SRC_LOSS_H_
#define RANGEPOSE_SOLVERS_SRC_LOSS_H_

#include <ceres/loss_function.h>

#include "rangepose/solvers/estimator.h"

namespace rangepose {
namespace internal {

// A new loss (owned by the caller, usually handed to a ceres::Problem), or
// nullptr for kNone. `scale` is in units of the whitened residual.
inline ceres::LossFunction* MakeLoss(RobustLossType type, double scale) {
  switch (type) {
    case RobustLossType::kHuber:
      return new ceres::HuberLoss(scale);
    case RobustLossType::kCauchy:
      return new ceres::CauchyLoss(scale);
    case RobustLossType::kNone:
      break;
  }
  return nullptr;
}

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_LOSS_H_
