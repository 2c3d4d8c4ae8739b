// rangepose internal, pipeline stage "input checks": is the input well
// formed, and can it determine the pose at all? Every failure is a Status
// that names the field or the geometry and says what to do.
#ifndef RANGEPOSE_SOLVERS_SRC_INPUT_CHECKS_H_
#define RANGEPOSE_SOLVERS_SRC_INPUT_CHECKS_H_

#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"
#include "rangepose/solvers/estimator.h"

namespace rangepose {
namespace internal {

// Options (EstimatorOptions::IsValid), measurements, range covariance and
// odometry (one pose per measurement per robot, u and v zero or equal to
// the poses' positions, sigmas 0 or equal to the covariance's,
// valid increment covariances): kInvalidArgument on the first problem.
Status ValidateInput(const EstimationProblem& problem,
                     const EstimatorOptions& options);

// A copy with u, v set to the odometry poses' positions, or their antennas'
// (OdometryData::antennas) (a plain copy without odometry). Call after
// ValidateInput.
EstimationProblem WithOdometryPositions(const EstimationProblem& problem);

// The lever arm of robot `robot`'s antenna at measurement i (zero when
// OdometryData::antennas[robot] is empty).
Eigen::Vector2d OdometryAntenna(const OdometryData& odometry, int robot,
                                size_t i);

// Whether any lever arm is non-zero.
bool HasAntennas(const OdometryData& odometry);

// The position the range of measurement i is taken at, for robot `robot`
// at `pose`: pose.translation() + C(pose.theta) antenna (the translation
// exactly when there is no lever arm).
Eigen::Vector2d AntennaPosition(const OdometryData& odometry, int robot,
                                size_t i, const Pose2& pose);

// Geometry that leaves the pose undetermined (kUnobservable): one robot
// never moved (CheckRotationObservable), fewer than three distinct pairs of
// places (CheckDistinctPlaces), or both robots moved in rigid formation
// (CheckRigidFormation, skipped when rigid_formation_sigmas is 0).
Status CheckObservableGeometry(const EstimationProblem& problem,
                               double rigid_formation_sigmas);

// Measurements repeated at the same pair of places (u_i, v_i) carry one
// equation between them; fewer than three distinct pairs leave a family of
// poses (the SD-WLS system (13) is then singular).
Status CheckDistinctPlaces(const std::vector<RangeMeasurement>& measurements);

// The RMS residual of the best 2-D rigid fit u_i ~ R v_i + t (Procrustes).
// When it is ~0, every range is |t' + R' v_i - u_i| for one circle of poses
// (R' = R, t' on a circle around t), and the ranges cannot tell them apart.
double RigidFormationResidual(
    const std::vector<RangeMeasurement>& measurements);

// kUnobservable when RigidFormationResidual is below rigid_formation_sigmas
// times the ranges' RMS sigma.
Status CheckRigidFormation(const EstimationProblem& problem,
                           double rigid_formation_sigmas);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_INPUT_CHECKS_H_
