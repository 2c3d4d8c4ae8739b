// The online estimator's window problem kept between updates
// (online_window.h).
#include "online_window.h"

#include <glog/logging.h>

#include <algorithm>
#include <utility>

#include "rangepose/cost_functions/odometry_residual.h"
#include "rangepose/globalinit/odometry.h"
#include "stream_internal.h"

namespace rangepose {
namespace internal {

OnlineWindowProblem::OnlineWindowProblem(std::vector<OdometryNoiseModel> noise,
                                         double increment_variance_floor)
    : noise_(std::move(noise)),
      floor_(increment_variance_floor),
      nodes_(noise_.size()),
      first_id_(noise_.size(), 0) {}

bool OnlineWindowProblem::EveryRobotHasANode() const {
  for (const auto& n : nodes_) {
    if (n.empty()) return false;
  }
  return true;
}

long OnlineWindowProblem::NodeAt(int r, double t,
                                 const std::deque<OnlineSample>& odometry) {
  std::deque<Node>& nodes = nodes_[r];
  const long back_id = first_id_[r] + static_cast<long>(nodes.size()) - 1;
  if (!nodes.empty() && nodes.back().t == t) return back_id;
  CHECK(nodes.empty() || nodes.back().t < t) << "ranges out of time order";
  const bool has_previous = !nodes.empty();
  const double t0 = has_previous ? nodes.back().t : t;
  // The samples from the last one at or before t0 to the first one at or
  // after t: all that the interpolation at t and the propagation from t0
  // to t read (stream_internal.h).
  auto by_time = [](const OnlineSample& s, double v) { return s.t < v; };
  auto hi = std::lower_bound(odometry.begin(), odometry.end(), t, by_time);
  CHECK(hi != odometry.end()) << "the odometry does not cover the range";
  auto lo =
      std::upper_bound(odometry.begin(), odometry.end(), t0,
                       [](double v, const OnlineSample& s) { return v < s.t; });
  CHECK(lo != odometry.begin()) << "the odometry starts after the node";
  --lo;
  piece_.t.clear();
  piece_.x.clear();
  piece_.y.clear();
  piece_.theta.clear();
  for (auto it = lo; it <= hi; ++it) {
    piece_.t.push_back(it->t);
    piece_.x.push_back(it->pose.x);
    piece_.y.push_back(it->pose.y);
    piece_.theta.push_back(it->pose.theta);
  }
  Node node;
  node.t = t;
  node.pose = StreamPoseAt(piece_, t);
  node.covariance.setZero();
  node.sqrt_information.setZero();
  if (has_previous) {
    // As BuildTeamProblem: the propagated covariance plus the floor.
    const Eigen::Matrix3d floor = floor_ * Eigen::Matrix3d::Identity();
    node.covariance =
        StreamIncrementCovariance(piece_, noise_[r], t0, t) + floor;
    node.sqrt_ok =
        OdometrySqrtInformation(node.covariance, &node.sqrt_information).ok();
  }
  nodes.push_back(node);
  return back_id + 1;
}

void OnlineWindowProblem::Push(double t, int a, int b,
                               const Eigen::Vector2d& antenna_a,
                               const Eigen::Vector2d& antenna_b, double range,
                               double sigma,
                               const std::deque<OnlineSample>& odometry_a,
                               const std::deque<OnlineSample>& odometry_b) {
  Range r;
  r.a = a;
  r.b = b;
  r.node_a = NodeAt(a, t, odometry_a);
  r.node_b = NodeAt(b, t, odometry_b);
  r.antenna_a = antenna_a;
  r.antenna_b = antenna_b;
  r.range = range;
  r.sigma = sigma;
  ++nodes_[a][r.node_a - first_id_[a]].uses;
  ++nodes_[b][r.node_b - first_id_[b]].uses;
  ranges_.push_back(r);
}

void OnlineWindowProblem::Pop() {
  CHECK(!ranges_.empty());
  const Range r = ranges_.front();
  ranges_.pop_front();
  for (const auto& [robot, id] :
       {std::make_pair(r.a, r.node_a), std::make_pair(r.b, r.node_b)}) {
    --nodes_[robot][id - first_id_[robot]].uses;
    // The ranges leave in time order: the nodes they free are the first.
    while (!nodes_[robot].empty() && nodes_[robot].front().uses == 0) {
      nodes_[robot].pop_front();
      ++first_id_[robot];
    }
  }
}

void OnlineWindowProblem::Build(
    const std::vector<std::string>& ids, bool estimate_range_bias,
    StreamTeamProblem* out,
    std::vector<std::vector<Eigen::Matrix3d>>* sqrt_information,
    bool* sqrt_information_ok) const {
  CHECK(EveryRobotHasANode());
  const int m = static_cast<int>(nodes_.size());
  *out = StreamTeamProblem();
  *sqrt_information_ok = true;
  out->node_times.resize(m);
  out->team.robots.resize(m);
  out->team.estimate_range_bias = estimate_range_bias;
  sqrt_information->resize(m);
  for (int r = 0; r < m; ++r) {
    const std::deque<Node>& nodes = nodes_[r];
    TeamRobot& robot = out->team.robots[r];
    robot.id = ids[r];
    std::vector<double>& times = out->node_times[r];
    times.reserve(nodes.size());
    robot.odometry.poses.reserve(nodes.size());
    robot.odometry.increment_covariances.reserve(nodes.size());
    std::vector<Eigen::Matrix3d>& sqrt = (*sqrt_information)[r];
    sqrt.assign(1, Eigen::Matrix3d::Zero());  // none for node 0
    sqrt.reserve(nodes.size());
    const Pose2& origin = nodes.front().pose;
    for (size_t k = 0; k < nodes.size(); ++k) {
      times.push_back(nodes[k].t);
      // As BuildTeamProblem: in the frame of the first node (exactly the
      // identity there).
      robot.odometry.poses.push_back(k == 0 ? Pose2()
                                            : Between(origin, nodes[k].pose));
      if (k == 0) continue;
      robot.odometry.increment_covariances.push_back(nodes[k].covariance);
      sqrt.push_back(nodes[k].sqrt_information);
      if (!nodes[k].sqrt_ok) *sqrt_information_ok = false;
    }
  }
  out->team.ranges.reserve(ranges_.size());
  out->stream_range_index.reserve(ranges_.size());
  for (size_t i = 0; i < ranges_.size(); ++i) {
    const Range& r = ranges_[i];
    TeamRange range;
    range.robot_a = r.a;
    range.node_a = static_cast<int>(r.node_a - first_id_[r.a]);
    range.robot_b = r.b;
    range.node_b = static_cast<int>(r.node_b - first_id_[r.b]);
    range.range = r.range;
    range.sigma = r.sigma;
    range.antenna_a = r.antenna_a;
    range.antenna_b = r.antenna_b;
    out->team.ranges.push_back(range);
    out->stream_range_index.push_back(static_cast<int>(i));
  }
}

}  // namespace internal
}  // namespace rangepose
