#include "stream_window.h"

#include <algorithm>
#include <string>

namespace rangepose {
namespace examples {

Status BuildStreamWindow(const StreamProblem& stream,
                         const StreamOptions& options, StreamWindow* window) {
  *window = StreamWindow();
  if (stream.robots.size() != 2) {
    return Status::InvalidArgument("a two-robot window needs 2 robots");
  }
  for (size_t i = 1; i < stream.ranges.size(); ++i) {
    if (stream.ranges[i].t < stream.ranges[i - 1].t) {
      return Status::InvalidArgument("window ranges must be in time order");
    }
  }
  StreamTeamProblem built;
  const Status s = BuildTeamProblem(stream, options, &built);
  window->dropped_ranges = built.dropped_ranges;
  if (!s.ok()) return s;
  OdometryData& odometry = window->problem.odometry.emplace();
  const Eigen::Matrix3d floor =
      options.increment_variance_floor * Eigen::Matrix3d::Identity();
  std::vector<int> previous(2, -1);
  for (size_t k = 0; k < built.team.ranges.size(); ++k) {
    const TeamRange& range = built.team.ranges[k];
    const int stream_index = built.stream_range_index[k];
    const double t = stream.ranges[stream_index].t;
    if (!range.antenna_a.isZero(0.0) || !range.antenna_b.isZero(0.0)) {
      return Status::InvalidArgument(
          "a two-robot window has no antenna lever arms (ranges[" +
          std::to_string(stream_index) + "])");
    }
    RangeMeasurement m;
    for (int r = 0; r < 2; ++r) {
      const std::vector<double>& times = built.node_times[r];
      const int node = static_cast<int>(
          std::lower_bound(times.begin(), times.end(), t) - times.begin());
      const OdometryChain& chain = built.team.robots[r].odometry;
      OdometryChain& out = odometry.chains[r];
      out.poses.push_back(chain.poses[node]);
      if (k > 0) {
        // Consecutive ranges are at the same node or at consecutive nodes
        // (every range time is a node of both robots).
        out.increment_covariances.push_back(
            node == previous[r] ? floor
                                : chain.increment_covariances[node - 1]);
      }
      previous[r] = node;
      const Eigen::Vector2d p = chain.poses[node].translation();
      if (r == 0) m.u = p;
      if (r == 1) m.v = p;
    }
    m.range = range.range;
    m.sigma = range.sigma;
    window->problem.measurements.push_back(m);
    window->range_index.push_back(stream_index);
    window->times.push_back(t);
  }
  return Status::Ok();
}

}  // namespace examples
}  // namespace rangepose
