#include "rangepose/cost_functions/correlated_range_residual.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "check.h"
#include "rangepose/core/range_model.h"
#include "rangepose/core/validation.h"

namespace rangepose {
namespace {

using RowMajorJacobian =
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>;

Status CheckRangeCovariance(const Eigen::MatrixXd& range_covariance, int n,
                            Eigen::MatrixXd* inverse_cholesky) {
  const Status status = ValidateRangeCovariance(range_covariance, n);
  if (!status.ok()) return status;
  return internal::InverseCholesky("range_covariance", range_covariance,
                                   inverse_cholesky);
}

Status CheckPoseIndex(const char* name, const std::vector<int>& index, int n,
                      int* num_poses) {
  if (static_cast<int>(index.size()) != n) {
    return Status::InvalidArgument(
        std::string(name) + " has " + std::to_string(index.size()) +
        " entries, expected " + std::to_string(n) + " (one per range)");
  }
  std::vector<bool> used(n, false);
  for (int i = 0; i < n; ++i) {
    if (index[i] < 0 || index[i] >= n) {
      return Status::InvalidArgument(
          std::string(name) + "[" + std::to_string(i) +
          "] = " + std::to_string(index[i]) + ": must be in [0, " +
          std::to_string(n) + ") (the robot pose block this range uses)");
    }
    used[index[i]] = true;
  }
  *num_poses = 1 + *std::max_element(index.begin(), index.end());
  for (int k = 0; k < *num_poses; ++k) {
    if (!used[k]) {
      return Status::InvalidArgument(
          std::string(name) + ": pose " + std::to_string(k) +
          " is used by no range; number the poses 0 .. K-1 without gaps");
    }
  }
  return Status::Ok();
}

}  // namespace

// ---------------------------------------------------------------------------
// CorrelatedRangeResidual

CorrelatedRangeResidual::CorrelatedRangeResidual(
    const std::vector<RangeMeasurement>& measurements,
    Eigen::MatrixXd inverse_cholesky)
    : inverse_cholesky_(std::move(inverse_cholesky)) {
  const int n = static_cast<int>(measurements.size());
  u_.resize(2, n);
  v_.resize(2, n);
  ranges_.resize(n);
  for (int i = 0; i < n; ++i) {
    u_.col(i) = measurements[i].u;
    v_.col(i) = measurements[i].v;
    ranges_(i) = measurements[i].range;
  }
  set_num_residuals(n);
  mutable_parameter_block_sizes()->push_back(3);
}

Status CorrelatedRangeResidual::Create(
    const std::vector<RangeMeasurement>& measurements,
    const Eigen::MatrixXd& range_covariance,
    ceres::CostFunction** cost_function) {
  *cost_function = nullptr;
  Status status = ValidateMeasurements(measurements, /*min_measurements=*/1,
                                       /*check_sigma=*/false);
  if (!status.ok()) return status;
  Eigen::MatrixXd inverse_cholesky;
  status = CheckRangeCovariance(range_covariance,
                                static_cast<int>(measurements.size()),
                                &inverse_cholesky);
  if (!status.ok()) return status;
  *cost_function =
      new CorrelatedRangeResidual(measurements, std::move(inverse_cholesky));
  return Status::Ok();
}

ceres::CostFunction* CorrelatedRangeResidual::Create(
    const std::vector<RangeMeasurement>& measurements,
    const Eigen::MatrixXd& range_covariance) {
  ceres::CostFunction* cost_function = nullptr;
  Create(measurements, range_covariance, &cost_function);
  return cost_function;
}

bool CorrelatedRangeResidual::Evaluate(double const* const* parameters,
                                       double* residuals,
                                       double** jacobians) const {
  const int n = static_cast<int>(ranges_.size());
  const double* q = parameters[0];
  const double c = std::cos(q[2]), s = std::sin(q[2]);
  const bool want_jacobian = jacobians != nullptr && jacobians[0] != nullptr;
  Eigen::VectorXd e(n);
  Eigen::Matrix<double, Eigen::Dynamic, 3> de;  // d e / d [x, y, phi].
  if (want_jacobian) de.resize(n, 3);
  for (int i = 0; i < n; ++i) {
    // e_i = |w_i| - z_i (eq. 1, 3, 5): the range model with inverse sigma
    // 1, so n_i = w_i / |w_i|; L^-1 whitens below.
    const RangeResidualTerms t =
        EvaluateRangeResidual(q[0], q[1], c, s, u_(0, i), u_(1, i), v_(0, i),
                              v_(1, i), ranges_(i), /*inv_sigma=*/1.0);
    e(i) = t.residual;
    if (want_jacobian) de.row(i) << t.nx, t.ny, t.DThetaRelative();
  }
  const auto L_inv = inverse_cholesky_.triangularView<Eigen::Lower>();
  Eigen::Map<Eigen::VectorXd>(residuals, n) = L_inv * e;
  if (want_jacobian) RowMajorJacobian(jacobians[0], n, 3) = L_inv * de;
  return true;
}

// ---------------------------------------------------------------------------
// CorrelatedRangeRobotPoseResidual

CorrelatedRangeRobotPoseResidual::CorrelatedRangeRobotPoseResidual(
    Eigen::VectorXd ranges, Eigen::MatrixXd inverse_cholesky,
    std::vector<int> robot1_index, std::vector<int> robot2_index)
    : ranges_(std::move(ranges)),
      inverse_cholesky_(std::move(inverse_cholesky)),
      robot1_index_(std::move(robot1_index)),
      robot2_index_(std::move(robot2_index)) {
  num_robot1_poses_ =
      1 + *std::max_element(robot1_index_.begin(), robot1_index_.end());
  num_robot2_poses_ =
      1 + *std::max_element(robot2_index_.begin(), robot2_index_.end());
  set_num_residuals(static_cast<int>(ranges_.size()));
  mutable_parameter_block_sizes()->assign(
      1 + num_robot1_poses_ + num_robot2_poses_, 3);
}

Status CorrelatedRangeRobotPoseResidual::Create(
    const Eigen::VectorXd& ranges, const Eigen::MatrixXd& range_covariance,
    const std::vector<int>& robot1_index, const std::vector<int>& robot2_index,
    ceres::CostFunction** cost_function) {
  *cost_function = nullptr;
  const int n = static_cast<int>(ranges.size());
  if (n < 1) return Status::InvalidArgument("ranges is empty");
  for (int i = 0; i < n; ++i) {
    const Status status =
        internal::CheckRange("ranges[" + std::to_string(i) + "]", ranges(i));
    if (!status.ok()) return status;
  }
  int num_poses = 0;
  Status status = CheckPoseIndex("robot1_index", robot1_index, n, &num_poses);
  if (!status.ok()) return status;
  status = CheckPoseIndex("robot2_index", robot2_index, n, &num_poses);
  if (!status.ok()) return status;
  Eigen::MatrixXd inverse_cholesky;
  status = CheckRangeCovariance(range_covariance, n, &inverse_cholesky);
  if (!status.ok()) return status;
  *cost_function = new CorrelatedRangeRobotPoseResidual(
      ranges, std::move(inverse_cholesky), robot1_index, robot2_index);
  return Status::Ok();
}

Status CorrelatedRangeRobotPoseResidual::Create(
    const Eigen::VectorXd& ranges, const Eigen::MatrixXd& range_covariance,
    ceres::CostFunction** cost_function) {
  std::vector<int> index(ranges.size());
  for (size_t i = 0; i < index.size(); ++i) index[i] = static_cast<int>(i);
  return Create(ranges, range_covariance, index, index, cost_function);
}

ceres::CostFunction* CorrelatedRangeRobotPoseResidual::Create(
    const Eigen::VectorXd& ranges, const Eigen::MatrixXd& range_covariance,
    const std::vector<int>& robot1_index,
    const std::vector<int>& robot2_index) {
  ceres::CostFunction* cost_function = nullptr;
  Create(ranges, range_covariance, robot1_index, robot2_index, &cost_function);
  return cost_function;
}

bool CorrelatedRangeRobotPoseResidual::Evaluate(double const* const* parameters,
                                                double* residuals,
                                                double** jacobians) const {
  const int n = static_cast<int>(ranges_.size());
  const int robot2_offset = 1 + num_robot1_poses_;
  const double* q = parameters[0];
  const double c = std::cos(q[2]), s = std::sin(q[2]);
  Eigen::VectorXd e(n);
  Eigen::Matrix<double, Eigen::Dynamic, 3> de_dq;  // d e / d [x, y, phi].
  Eigen::Matrix2Xd de_du, de_dv;  // -n_i and C^T n_i, n_i = w_i / |w_i|.
  if (jacobians != nullptr) {
    de_dq.resize(n, 3);
    de_du.resize(2, n);
    de_dv.resize(2, n);
  }
  for (int i = 0; i < n; ++i) {
    const double* u = parameters[1 + robot1_index_[i]];
    const double* v = parameters[robot2_offset + robot2_index_[i]];
    const RangeResidualTerms t = EvaluateRangeResidual(
        q[0], q[1], c, s, u[0], u[1], v[0], v[1], ranges_(i),
        /*inv_sigma=*/1.0);  // e_i = |w_i| - z_i, n_i = w_i / |w_i|.
    e(i) = t.residual;
    if (jacobians == nullptr) continue;
    de_dq.row(i) << t.nx, t.ny, t.DThetaRelative();
    de_du.col(i) << -t.nx, -t.ny;
    de_dv.col(i) << t.DVx(), t.DVy();
  }
  const auto L_inv = inverse_cholesky_.triangularView<Eigen::Lower>();
  Eigen::Map<Eigen::VectorXd>(residuals, n) = L_inv * e;
  if (jacobians == nullptr) return true;
  if (jacobians[0] != nullptr) {
    RowMajorJacobian(jacobians[0], n, 3) = L_inv * de_dq;
  }
  const int num_blocks = static_cast<int>(parameter_block_sizes().size());
  for (int b = 1; b < num_blocks; ++b) {
    if (jacobians[b] != nullptr) RowMajorJacobian(jacobians[b], n, 3).setZero();
  }
  // Range i touches one robot-1 and one robot-2 block; its column of L^-1 is
  // zero above row i. de_i/du = -n_i^T, de_i/dv = n_i^T C.
  for (int i = 0; i < n; ++i) {
    const auto column = inverse_cholesky_.col(i).tail(n - i);
    double* j1 = jacobians[1 + robot1_index_[i]];
    if (j1 != nullptr) {
      RowMajorJacobian(j1, n, 3).block(i, 0, n - i, 2) +=
          column * de_du.col(i).transpose();
    }
    double* j2 = jacobians[robot2_offset + robot2_index_[i]];
    if (j2 != nullptr) {
      RowMajorJacobian(j2, n, 3).block(i, 0, n - i, 2) +=
          column * de_dv.col(i).transpose();
    }
  }
  return true;
}

}  // namespace rangepose
