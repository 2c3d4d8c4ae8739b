// rangepose: validation of a StreamProblem (stream.h), before any node is
// built. Internal to the solvers library.
#ifndef RANGEPOSE_SOLVERS_SRC_STREAM_CHECKS_H_
#define RANGEPOSE_SOLVERS_SRC_STREAM_CHECKS_H_

#include <string>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/solvers/stream.h"

namespace rangepose {
namespace internal {

// A number for a message: up to 9 significant digits, but microseconds of
// large values such as UNIX times (1248444590.123456); "nan", "inf".
std::string StreamNumber(double x);

// "robots[r] ('A')": how messages name robot r.
std::string StreamRobotName(const StreamProblem& stream, int r);

// Everything that does not depend on the interpolation: options, robots
// (ids, odometry arrays, times, noise, antennas) and each range's own
// fields (robots, antennas, t, range, sigma). On success `robot_a` and
// `robot_b` hold, per range, the indices of its `from` and `to` robots.
Status CheckStream(const StreamProblem& stream, const StreamOptions& options,
                   std::vector<int>* robot_a, std::vector<int>* robot_b);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_STREAM_CHECKS_H_
