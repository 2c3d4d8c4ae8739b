// Replay of a recorded stream through the online estimator
// (online_replay.h).
#include "rangepose/solvers/online_replay.h"

#include <algorithm>
#include <numeric>
#include <string>

namespace rangepose {

std::vector<OnlineRobot> OnlineRobots(const StreamProblem& stream) {
  std::vector<OnlineRobot> robots;
  for (const StreamRobot& r : stream.robots) {
    robots.push_back({r.id, r.noise, r.antennas});
  }
  return robots;
}

Status ReplayStream(
    const StreamProblem& stream, OnlineEstimator* online,
    const std::function<void(int, const OnlineResult&)>& on_update,
    OnlineResult* final_result) {
  if (online == nullptr) return Status::InvalidArgument("online is null");
  const size_t m = stream.robots.size();
  for (size_t r = 0; r < m; ++r) {
    const OdometryStream& o = stream.robots[r].odometry;
    if (o.x.size() != o.t.size() || o.y.size() != o.t.size() ||
        o.theta.size() != o.t.size()) {
      return Status::InvalidArgument(
          "robots[" + std::to_string(r) +
          "].odometry: t, x, y and theta must have the same length");
    }
  }
  std::vector<size_t> next(m, 0);
  auto feed = [&](size_t r, size_t k) -> Status {
    const OdometryStream& o = stream.robots[r].odometry;
    Status s = online->AddOdometry(stream.robots[r].id, o.t[k],
                                   {o.x[k], o.y[k], o.theta[k]});
    if (!s.ok()) {
      return Status::InvalidArgument("robots[" + std::to_string(r) +
                                     "].odometry[" + std::to_string(k) +
                                     "]: " + s.message());
    }
    return Status::Ok();
  };
  std::vector<int> order(stream.ranges.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return stream.ranges[a].t < stream.ranges[b].t;
  });
  for (int i : order) {
    const double t = stream.ranges[i].t;
    for (size_t r = 0; r < m; ++r) {
      const OdometryStream& o = stream.robots[r].odometry;
      while (next[r] < o.t.size() && (next[r] == 0 || o.t[next[r] - 1] < t)) {
        Status s = feed(r, next[r]++);
        if (!s.ok()) return s;
      }
    }
    Status s = online->AddRange(stream.ranges[i]);
    if (!s.ok()) {
      return Status::InvalidArgument("ranges[" + std::to_string(i) +
                                     "]: " + s.message());
    }
    const OnlineResult result = online->Update();
    if (on_update) on_update(i, result);
  }
  for (size_t r = 0; r < m; ++r) {
    while (next[r] < stream.robots[r].odometry.t.size()) {
      Status s = feed(r, next[r]++);
      if (!s.ok()) return s;
    }
  }
  const OnlineResult last = online->Finish();
  if (final_result != nullptr) *final_result = last;
  return Status::Ok();
}

}  // namespace rangepose
