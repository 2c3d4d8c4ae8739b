// rangepose: BuildTeamProblem's (stream.h) interpolation and covariance
// propagation, for code that builds a stream's team problem piece by piece
// (the online estimator keeps its window's nodes between updates,
// online_window.h). Internal to the solvers library.
#ifndef RANGEPOSE_SOLVERS_SRC_STREAM_INTERNAL_H_
#define RANGEPOSE_SOLVERS_SRC_STREAM_INTERNAL_H_

#include <Eigen/Core>

#include "rangepose/core/types.h"
#include "rangepose/solvers/stream.h"

namespace rangepose {
namespace internal {

// The pose at time t (inside o's time span) as BuildTeamProblem interpolates
// it: the sample at t, or InterpolatePose between the two around it.
Pose2 StreamPoseAt(const OdometryStream& o, double t);

// The first-order covariance of the increment from the pose at t0 to the
// pose at t1 (t0 <= t1, both inside o's span), propagated through every
// sample between them, as BuildTeamProblem does for two consecutive nodes
// (without the increment variance floor). Only the samples from the last
// one at or before t0 to the first one at or after t1 matter: on any o
// holding those the result is the same to the bit.
Eigen::Matrix3d StreamIncrementCovariance(const OdometryStream& o,
                                          const OdometryNoiseModel& noise,
                                          double t0, double t1);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_STREAM_INTERNAL_H_
