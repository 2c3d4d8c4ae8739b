// rangepose: the range residual of one robot-to-robot distance measurement.
//
// Trawny & Roumeliotis, ICRA 2010: w = p + C(phi) v - u (eq. 1, 3), and the
// whitened WLS residual (eq. 5) r = (|w| - z) / sigma, where
//   [x, y, phi] = p, phi: the relative pose, frame {2} in frame {1};
//   u: robot 1's position in {1}; v: robot 2's position in {2};
//   z: the measured distance (m), sigma: its standard deviation (m).
//
// Two forms, both with analytic Jacobians (the hot path of i-WLS):
//   RangeResidual                blocks: relative pose [x, y, phi] (3),
//                                        robot-1 pose  [x, y, theta] (3),
//                                        robot-2 pose  [x, y, theta] (3);
//                                u, v are the blocks' positions; the headings
//                                do not enter (zero Jacobian columns) but the
//                                blocks match the odometry residual's.
//   FixedPositionRangeResidual   block:  relative pose [x, y, phi] (3);
//                                u, v are known constants.
// One residual each. At |w| = 0 the gradient of |w| is undefined; the
// analytic forms then report a zero Jacobian.
//
// Ownership: Create returns a new object owned by the caller; passing it to
// ceres::Problem::AddResidualBlock hands ownership to the problem (default
// Problem::Options::cost_function_ownership). Invalid input never aborts:
// the Status overload says what is wrong, the other returns nullptr.
// Messages name the field; callers add the measurement index.
//
//   ceres::CostFunction* cost = nullptr;
//   Status status = FixedPositionRangeResidual::Create(measurement, &cost);
//   if (!status.ok()) return status;
//   problem.AddResidualBlock(cost, nullptr, relative_pose);
#ifndef RANGEPOSE_COST_FUNCTIONS_RANGE_RESIDUAL_H_
#define RANGEPOSE_COST_FUNCTIONS_RANGE_RESIDUAL_H_

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>

#include "rangepose/core/range_model.h"
#include "rangepose/core/status.h"
#include "rangepose/core/types.h"

namespace rangepose {

// Templated reference of RangeResidual, for ceres::AutoDiffCostFunction<
// RangeFunctor, 1, 3, 3, 3>. Not differentiable at |w| = 0.
class RangeFunctor {
 public:
  RangeFunctor(double range, double sigma)
      : range_(range), inv_sigma_(1.0 / sigma) {}

  template <typename T>
  bool operator()(const T* relative_pose, const T* robot1_pose,
                  const T* robot2_pose, T* residual) const {
    residual[0] = (PredictedRange(relative_pose, robot1_pose[0], robot1_pose[1],
                                  robot2_pose[0], robot2_pose[1]) -
                   range_) *
                  inv_sigma_;
    return true;
  }

 private:
  double range_;
  double inv_sigma_;
};

// Range between antennas mounted off the robots' reference points:
// u = t1 + C(theta1) a1, v = t2 + C(theta2) a2, with a1 (a2) the antenna in
// robot 1's (2's) body frame, m. Blocks as RangeResidual's; for
// ceres::AutoDiffCostFunction<AntennaRangeFunctor, 1, 3, 3, 3>.
class AntennaRangeFunctor {
 public:
  AntennaRangeFunctor(double range, double sigma, const Eigen::Vector2d& a1,
                      const Eigen::Vector2d& a2)
      : range_(range), inv_sigma_(1.0 / sigma), a1_(a1), a2_(a2) {}

  template <typename T>
  bool operator()(const T* relative_pose, const T* robot1_pose,
                  const T* robot2_pose, T* residual) const {
    using std::cos;
    using std::sin;
    const T c1 = cos(robot1_pose[2]), s1 = sin(robot1_pose[2]);
    const T c2 = cos(robot2_pose[2]), s2 = sin(robot2_pose[2]);
    const T ux = robot1_pose[0] + c1 * a1_.x() - s1 * a1_.y();
    const T uy = robot1_pose[1] + s1 * a1_.x() + c1 * a1_.y();
    const T vx = robot2_pose[0] + c2 * a2_.x() - s2 * a2_.y();
    const T vy = robot2_pose[1] + s2 * a2_.x() + c2 * a2_.y();
    residual[0] =
        (PredictedRange(relative_pose, ux, uy, vx, vy) - range_) * inv_sigma_;
    return true;
  }

 private:
  double range_;
  double inv_sigma_;
  Eigen::Vector2d a1_;
  Eigen::Vector2d a2_;
};

// AntennaRangeFunctor as a cost function (automatic derivatives), blocks as
// RangeResidual's: the range between two antennas whose lever arms a1, a2
// rotate with the robot pose blocks. range, sigma finite and > 0, lever
// arms finite; nullptr otherwise. Owned by the caller.
ceres::CostFunction* CreateAntennaRangeResidual(double range, double sigma,
                                                const Eigen::Vector2d& a1,
                                                const Eigen::Vector2d& a2);

// Templated reference of FixedPositionRangeResidual, for
// ceres::AutoDiffCostFunction<FixedPositionRangeFunctor, 1, 3>.
class FixedPositionRangeFunctor {
 public:
  explicit FixedPositionRangeFunctor(const RangeMeasurement& measurement)
      : u_(measurement.u),
        v_(measurement.v),
        range_(measurement.range),
        inv_sigma_(1.0 / measurement.sigma) {}

  template <typename T>
  bool operator()(const T* relative_pose, T* residual) const {
    residual[0] =
        (PredictedRange(relative_pose, u_.x(), u_.y(), v_.x(), v_.y()) -
         range_) *
        inv_sigma_;
    return true;
  }

 private:
  Eigen::Vector2d u_;
  Eigen::Vector2d v_;
  double range_;
  double inv_sigma_;
};

// Range residual over relative pose, robot-1 pose and robot-2 pose blocks.
class RangeResidual final : public ceres::SizedCostFunction<1, 3, 3, 3> {
 public:
  // range: finite, > 0 (m); sigma: finite, > 0 (m).
  static Status Create(double range, double sigma,
                       ceres::CostFunction** cost_function);
  // As above; nullptr on invalid input.
  static ceres::CostFunction* Create(double range, double sigma);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  RangeResidual(double range, double sigma)
      : range_(range), inv_sigma_(1.0 / sigma) {}

  double range_;
  double inv_sigma_;
};

// Range residual with known positions u, v: the relative pose is the only
// block. Uses measurement.u, .v, .range and .sigma.
class FixedPositionRangeResidual final : public ceres::SizedCostFunction<1, 3> {
 public:
  // u, v finite; range finite, > 0 (m); sigma finite, > 0 (m).
  static Status Create(const RangeMeasurement& measurement,
                       ceres::CostFunction** cost_function);
  // As above; nullptr on invalid input.
  static ceres::CostFunction* Create(const RangeMeasurement& measurement);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  explicit FixedPositionRangeResidual(const RangeMeasurement& measurement)
      : u_(measurement.u),
        v_(measurement.v),
        range_(measurement.range),
        inv_sigma_(1.0 / measurement.sigma) {}

  Eigen::Vector2d u_;
  Eigen::Vector2d v_;
  double range_;
  double inv_sigma_;
};

}  // namespace rangepose

#endif  // RANGEPOSE_COST_FUNCTIONS_RANGE_RESIDUAL_H_
