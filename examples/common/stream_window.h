// rangepose examples: a two-robot window of a recording through the stream
// API (rangepose/solvers/stream.h). The recording's odometry poses and its
// ranges go into a StreamProblem; BuildTeamProblem interpolates the poses
// at the range times and propagates the increment covariances; this turns
// the result into the two-robot EstimationProblem of Estimate(), one
// measurement per kept range (ranges at the same time share the robots'
// poses; their increment is the identity with covariance
// increment_variance_floor). Used by examples/common/mrclam.cc and
// upf_rpe.cc.
#ifndef RANGEPOSE_EXAMPLES_COMMON_STREAM_WINDOW_H_
#define RANGEPOSE_EXAMPLES_COMMON_STREAM_WINDOW_H_

#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/solvers/estimator.h"
#include "rangepose/solvers/stream.h"

namespace rangepose {
namespace examples {

struct StreamWindow {
  // Robot 0 of the stream is robot 1 of the problem (frame {1}), robot 1
  // is robot 2.
  EstimationProblem problem;
  // Per measurement: its index in StreamProblem::ranges and its time.
  std::vector<int> range_index;
  std::vector<double> times;
  std::vector<DroppedRange> dropped_ranges;
};

// `stream` must have exactly two robots, ranges in time order and no
// antenna lever arms (Estimate has none).
Status BuildStreamWindow(const StreamProblem& stream,
                         const StreamOptions& options, StreamWindow* window);

}  // namespace examples
}  // namespace rangepose

#endif  // RANGEPOSE_EXAMPLES_COMMON_STREAM_WINDOW_H_
