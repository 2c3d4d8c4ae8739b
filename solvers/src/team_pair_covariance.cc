// The covariance of one pair's pairwise answer from a compact two-robot
// joint problem (docs/team.md, "Pairs"): cheaper than the two-robot
// pipeline's own covariance, and over all of the pair's ranges.
#include <algorithm>
#include <vector>

#include "team_internal.h"

namespace rangepose {
namespace internal {
namespace {

// Node 0 and the ranged nodes of a chain (sorted, unique) as a chain of
// their own: the increments between them composed to first order.
OdometryChain CompactChain(const OdometryChain& chain,
                           const std::vector<int>& nodes) {
  OdometryChain out;
  for (size_t k = 0; k < nodes.size(); ++k) {
    out.poses.push_back(chain.poses[nodes[k]]);
    if (k == 0) continue;
    Pose2 increment;
    Eigen::Matrix3d covariance;
    ComposeIncrements(chain, nodes[k - 1], nodes[k], &increment, &covariance);
    out.increment_covariances.push_back(covariance);
  }
  return out;
}

}  // namespace

bool PairFrameCovariance(const TeamProblem& problem, const TeamPairRanges& pair,
                         const Pose2& relative, Eigen::Matrix3d* covariance) {
  const int robots[2] = {pair.robot_a, pair.robot_b};
  std::vector<int> nodes[2] = {{0}, {0}};
  for (int index : pair.ranges) {
    const TeamRange& r = problem.ranges[index];
    nodes[r.robot_a == pair.robot_a ? 0 : 1].push_back(r.node_a);
    nodes[r.robot_b == pair.robot_a ? 0 : 1].push_back(r.node_b);
  }
  TeamProblem sub;
  sub.estimate_range_bias = problem.estimate_range_bias;
  for (int side = 0; side < 2; ++side) {
    std::vector<int>& n = nodes[side];
    std::sort(n.begin(), n.end());
    n.erase(std::unique(n.begin(), n.end()), n.end());
    sub.robots.push_back(
        {problem.robots[robots[side]].id,
         CompactChain(problem.robots[robots[side]].odometry, n)});
  }
  auto compact_index = [&](int side, int node) {
    return static_cast<int>(
        std::lower_bound(nodes[side].begin(), nodes[side].end(), node) -
        nodes[side].begin());
  };
  for (int index : pair.ranges) {
    TeamRange r = problem.ranges[index];  // keeps every other field
    const int side_a = r.robot_a == pair.robot_a ? 0 : 1;
    const int side_b = 1 - side_a;
    r.node_a = compact_index(side_a, r.node_a);
    r.node_b = compact_index(side_b, r.node_b);
    r.robot_a = side_a;
    r.robot_b = side_b;
    sub.ranges.push_back(r);
  }
  TeamJointSetup setup;
  setup.reference = 0;
  setup.active_robots = {true, true};
  setup.active_ranges.assign(sub.ranges.size(), true);
  const TeamState state = InitialTeamState(sub, {Pose2(), relative});
  Eigen::MatrixXd joint;
  if (!TeamFrameCovariance(sub, setup, state, &joint)) return false;
  *covariance = joint.block<3, 3>(3, 3);
  return covariance->allFinite();
}

}  // namespace internal
}  // namespace rangepose
