// The online estimator's window problem kept between updates
// (online_estimator.h): each robot's nodes (the distinct times of its ranges
// in the window) with their interpolated poses in the robot's odometry frame,
// the propagated covariance of the increment from the previous node and its
// square-root information, all computed once, when the node is made. A range
// entering the window makes at most one new node per robot (the ranges come
// in time order), and a range leaving it frees the nodes no other range in
// the window uses. Build() then writes the window's team problem: the same
// (to the bit) as BuildTeamProblem(OnlineEstimator::WindowProblem()), for
// O(window) compositions instead of the interpolation and covariance
// propagation of every node at every update.
#ifndef RANGEPOSE_SOLVERS_SRC_ONLINE_WINDOW_H_
#define RANGEPOSE_SOLVERS_SRC_ONLINE_WINDOW_H_

#include <Eigen/Core>
#include <deque>
#include <vector>

#include "rangepose/core/types.h"
#include "rangepose/solvers/online_estimator.h"
#include "rangepose/solvers/stream.h"

namespace rangepose {
namespace internal {

class OnlineWindowProblem {
 public:
  // One entry per robot: its noise model and the floor added to the
  // diagonal of every increment covariance (StreamOptions).
  OnlineWindowProblem(std::vector<OdometryNoiseModel> noise,
                      double increment_variance_floor);

  // The range that enters the window next (ranges enter in non-decreasing
  // time): robots a != b, its lever arms, and the robots' kept odometry,
  // which must cover t and the robots' last node times.
  void Push(double t, int a, int b, const Eigen::Vector2d& antenna_a,
            const Eigen::Vector2d& antenna_b, double range, double sigma,
            const std::deque<OnlineSample>& odometry_a,
            const std::deque<OnlineSample>& odometry_b);
  // The window's first range leaves.
  void Pop();

  int num_ranges() const { return static_cast<int>(ranges_.size()); }
  // False when some robot has no range in the window (BuildTeamProblem
  // would give it one node at its first odometry sample: use that).
  bool EveryRobotHasANode() const;

  // The window's team problem as BuildTeamProblem builds it (node_times,
  // team.robots' chains, team.ranges in window order, stream_range_index
  // 0..n-1; estimate_range_bias as given), and per robot and node k >= 1
  // the square-root information of increment k (OdometrySqrtInformation of
  // increment_covariances[k - 1]); sqrt_information_ok false when one of
  // those covariances is not SPD. Requires EveryRobotHasANode().
  void Build(const std::vector<std::string>& ids, bool estimate_range_bias,
             StreamTeamProblem* out,
             std::vector<std::vector<Eigen::Matrix3d>>* sqrt_information,
             bool* sqrt_information_ok) const;

 private:
  struct Node {
    double t;
    Pose2 pose;                  // in the robot's odometry frame
    Eigen::Matrix3d covariance;  // from the previous node, with the floor
    Eigen::Matrix3d sqrt_information;
    bool sqrt_ok = false;
    int uses = 0;  // window ranges at this node
  };
  struct Range {
    int a, b;
    long node_a, node_b;  // node ids: first_id_[r] + position
    Eigen::Vector2d antenna_a, antenna_b;
    double range, sigma;
  };
  // The node of robot r at time t, made if it is new.
  long NodeAt(int r, double t, const std::deque<OnlineSample>& odometry);

  std::vector<OdometryNoiseModel> noise_;
  double floor_;
  std::vector<std::deque<Node>> nodes_;
  std::vector<long> first_id_;  // the id of nodes_[r].front()
  std::deque<Range> ranges_;
  OdometryStream piece_;  // scratch: the samples around a new node
};

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_ONLINE_WINDOW_H_
