#include "input_checks.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>

#include "range_noise.h"
#include "rangepose/core/format.h"
#include "rangepose/core/validation.h"
#include "rangepose/globalinit/odometry.h"
#include "tunables.h"

namespace rangepose {
namespace internal {
namespace {

Status ValidateOdometry(const EstimationProblem& problem) {
  const OdometryData& odometry = *problem.odometry;
  const size_t n = problem.measurements.size();
  if (odometry.chains[0].poses.size() != n ||
      odometry.chains[1].poses.size() != n) {
    return Status::InvalidArgument(
        "odometry: need one pose per measurement for each robot (got " +
        std::to_string(odometry.chains[0].poses.size()) + " and " +
        std::to_string(odometry.chains[1].poses.size()) + " for " +
        std::to_string(n) + " measurements)");
  }
  for (int robot = 0; robot < 2; ++robot) {
    const std::vector<Eigen::Vector2d>& antennas = odometry.antennas[robot];
    const std::string name = "odometry.antennas[" + std::to_string(robot) + "]";
    if (!antennas.empty() && antennas.size() != n) {
      return Status::InvalidArgument(
          name + ": give one lever arm per measurement (got " +
          std::to_string(antennas.size()) + " for " + std::to_string(n) +
          " measurements) or none");
    }
    for (size_t i = 0; i < antennas.size(); ++i) {
      if (!antennas[i].allFinite()) {
        return Status::InvalidArgument(name + "[" + std::to_string(i) +
                                       "] is not finite (m, body frame)");
      }
    }
  }
  if (HasAntennas(odometry) && problem.range_covariance.has_value()) {
    return Status::InvalidArgument(
        "odometry.antennas with a range_covariance is not supported; give "
        "independent ranges (sigmas) with lever arms");
  }
  // u, v come from the poses (and antennas): left zero, or equal to them.
  for (size_t i = 0; i < n; ++i) {
    const RangeMeasurement& m = problem.measurements[i];
    const double tol =
        tunables::kOdometryPositionTolerance * (1.0 + m.u.norm() + m.v.norm());
    for (int robot = 0; robot < 2; ++robot) {
      const Eigen::Vector2d& given = robot == 0 ? m.u : m.v;
      if (!given.isZero(0.0) &&
          (AntennaPosition(odometry, robot, i,
                           odometry.chains[robot].poses[i]) -
           given)
                  .norm() > tol) {
        return Status::InvalidArgument(
            "measurements[" + std::to_string(i) + "]." +
            (robot == 0 ? "u" : "v") +
            ": with odometry the positions are the odometry poses' (or "
            "their antennas'); leave u and v zero or equal to them");
      }
    }
  }
  for (int robot = 0; robot < 2; ++robot) {
    const OdometryChain& chain = odometry.chains[robot];
    const Status status =
        ValidateOdometryChain(chain.poses, chain.increment_covariances);
    if (!status.ok()) {
      return Status::InvalidArgument("robot " + std::to_string(robot + 1) +
                                     " " + status.message());
    }
  }
  return Status::Ok();
}

}  // namespace

Status ValidateInput(const EstimationProblem& problem,
                     const EstimatorOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) {
    return Status::InvalidArgument("EstimatorOptions: " + error);
  }
  Status status = ValidateMeasurements(problem.measurements, 3,
                                       !problem.range_covariance.has_value());
  if (status.ok() && problem.range_covariance.has_value()) {
    status =
        ValidateRangeCovariance(*problem.range_covariance,
                                static_cast<int>(problem.measurements.size()));
    // The covariance replaces the sigmas: they must not say otherwise.
    for (size_t i = 0; status.ok() && i < problem.measurements.size(); ++i) {
      const double sigma = problem.measurements[i].sigma;
      const double own = std::sqrt((*problem.range_covariance)(i, i));
      if (sigma != 0.0 && !(std::abs(sigma - own) <= 1e-9 * own)) {
        status = Status::InvalidArgument(
            "measurements[" + std::to_string(i) +
            "].sigma: range_covariance replaces the sigmas; leave them 0 or "
            "equal to sqrt of its diagonal (" +
            FormatNumber(own, 9) + ")");
      }
    }
  }
  if (status.ok() && problem.odometry.has_value())
    status = ValidateOdometry(problem);
  return status;
}

Status CheckObservableGeometry(const EstimationProblem& problem,
                               double rigid_formation_sigmas) {
  Status status = CheckRotationObservable(problem.measurements);
  if (status.ok()) status = CheckDistinctPlaces(problem.measurements);
  if (status.ok())
    status = CheckRigidFormation(problem, rigid_formation_sigmas);
  return status;
}

Status CheckDistinctPlaces(const std::vector<RangeMeasurement>& ms) {
  double scale = 0.0;
  for (const RangeMeasurement& m : ms) {
    scale = std::max({scale, m.u.cwiseAbs().maxCoeff(),
                      m.v.cwiseAbs().maxCoeff(), std::abs(m.range)});
  }
  const double tol = tunables::kSamePlaceTolerance * std::max(scale, 1e-300);
  std::vector<size_t> distinct;
  for (size_t i = 0; i < ms.size() && distinct.size() < 3; ++i) {
    bool known = false;
    for (size_t j : distinct) {
      known = known || ((ms[i].u - ms[j].u).norm() <= tol &&
                        (ms[i].v - ms[j].v).norm() <= tol);
    }
    if (!known) distinct.push_back(i);
  }
  if (distinct.size() >= 3) return Status::Ok();
  return Status::Unobservable(
      "the measurements were taken at only " + std::to_string(distinct.size()) +
      " distinct pairs of places (u_i, v_i): each pair gives one distance "
      "equation, so the translation and rotation are not determined; "
      "measure at three or more places along more varied motion");
}

double RigidFormationResidual(const std::vector<RangeMeasurement>& ms) {
  Eigen::Vector2d mean_u = Eigen::Vector2d::Zero(),
                  mean_v = Eigen::Vector2d::Zero();
  for (const RangeMeasurement& m : ms) {
    mean_u += m.u;
    mean_v += m.v;
  }
  mean_u /= static_cast<double>(ms.size());
  mean_v /= static_cast<double>(ms.size());
  double dot = 0.0, cross = 0.0;
  for (const RangeMeasurement& m : ms) {
    const Eigen::Vector2d a = m.u - mean_u, b = m.v - mean_v;
    dot += a.dot(b);
    cross += a.y() * b.x() - a.x() * b.y();
  }
  const Eigen::Matrix2d R =
      Eigen::Rotation2Dd(std::atan2(cross, dot)).toRotationMatrix();
  double sum = 0.0;
  for (const RangeMeasurement& m : ms) {
    sum += (m.u - mean_u - R * (m.v - mean_v)).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(ms.size()));
}

Status CheckRigidFormation(const EstimationProblem& problem,
                           double rigid_formation_sigmas) {
  if (!(rigid_formation_sigmas > 0.0)) return Status::Ok();
  const std::vector<RangeMeasurement>& ms = problem.measurements;
  double variance = 0.0;
  for (size_t i = 0; i < ms.size(); ++i) variance += RangeVariance(problem, i);
  const double sigma = std::sqrt(variance / static_cast<double>(ms.size()));
  const double residual = RigidFormationResidual(ms);
  if (residual < rigid_formation_sigmas * sigma) {
    return Status::Unobservable(
        "the robots moved in rigid formation (u_i = R v_i + t up to " +
        FormatNumber(residual, 3) + " m RMS, below " +
        FormatNumber(rigid_formation_sigmas, 3) + " range sigmas of " +
        FormatNumber(sigma, 3) +
        " m): the ranges do not determine the translation (the bearing from "
        "robot 1 to robot 2 is lost); the robots must move differently from "
        "each other between measurements");
  }
  return Status::Ok();
}

EstimationProblem WithOdometryPositions(const EstimationProblem& problem) {
  EstimationProblem filled = problem;
  if (!problem.odometry) return filled;
  for (size_t i = 0; i < filled.measurements.size(); ++i) {
    filled.measurements[i].u = AntennaPosition(
        *problem.odometry, 0, i, problem.odometry->chains[0].poses[i]);
    filled.measurements[i].v = AntennaPosition(
        *problem.odometry, 1, i, problem.odometry->chains[1].poses[i]);
  }
  return filled;
}

Eigen::Vector2d OdometryAntenna(const OdometryData& odometry, int robot,
                                size_t i) {
  const std::vector<Eigen::Vector2d>& antennas = odometry.antennas[robot];
  return i < antennas.size() ? antennas[i] : Eigen::Vector2d::Zero();
}

bool HasAntennas(const OdometryData& odometry) {
  for (const std::vector<Eigen::Vector2d>& antennas : odometry.antennas) {
    for (const Eigen::Vector2d& a : antennas) {
      if (!a.isZero(0.0)) return true;
    }
  }
  return false;
}

Eigen::Vector2d AntennaPosition(const OdometryData& odometry, int robot,
                                size_t i, const Pose2& pose) {
  const Eigen::Vector2d a = OdometryAntenna(odometry, robot, i);
  if (a.isZero(0.0)) return pose.translation();
  return pose.Transform(a);
}

}  // namespace internal
}  // namespace rangepose
