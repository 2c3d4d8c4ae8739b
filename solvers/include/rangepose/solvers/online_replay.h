// rangepose: replays a recorded stream (stream.h) through the online
// estimator (online_estimator.h), as the CLI's --online does.
#ifndef RANGEPOSE_SOLVERS_ONLINE_REPLAY_H_
#define RANGEPOSE_SOLVERS_ONLINE_REPLAY_H_

#include <functional>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/solvers/online_estimator.h"
#include "rangepose/solvers/stream.h"

namespace rangepose {

// The robots' static configuration (ids, noise models, antennas).
std::vector<OnlineRobot> OnlineRobots(const StreamProblem& stream);

// Feeds `stream` to `online` in time order: before range i (ranges sorted
// by time, stably), every robot's odometry up to and including its first
// sample at or after range i's time, then the range, then Update(), whose
// answer goes to on_update(i, result) (i indexes stream.ranges). After the
// last range the remaining odometry, then Finish(), whose answer is
// returned in *final_result (when not null). Stops at the first input the
// estimator refuses and returns its status (kInvalidArgument, prefixed
// with the range's or sample's index).
Status ReplayStream(
    const StreamProblem& stream, OnlineEstimator* online,
    const std::function<void(int, const OnlineResult&)>& on_update,
    OnlineResult* final_result);

}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_ONLINE_REPLAY_H_
