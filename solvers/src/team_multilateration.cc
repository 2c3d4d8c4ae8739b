// Seeding a robot that no pair answers (docs/team.md, "Multilateration"):
// its frame from its ranges to the robots already estimated, by the
// two-robot pipeline on a range-only problem.
#include <cmath>

#include "team_internal.h"

namespace rangepose {
namespace internal {

EstimationProblem MultilaterationProblem(const TeamProblem& problem,
                                         const TeamState& state, int robot,
                                         const std::vector<bool>& known,
                                         const std::vector<bool>& usable) {
  EstimationProblem out;
  for (size_t i = 0; i < problem.ranges.size(); ++i) {
    if (!usable[i]) continue;
    const TeamRange& r = problem.ranges[i];
    const bool a_is_robot = r.robot_a == robot;
    if (!a_is_robot && r.robot_b != robot) continue;
    const int other = a_is_robot ? r.robot_b : r.robot_a;
    if (other == robot || !known[other]) continue;
    const int other_node = a_is_robot ? r.node_b : r.node_a;
    const int own_node = a_is_robot ? r.node_a : r.node_b;
    const auto& x = state.poses[other][other_node];
    const auto& f = state.frames[other];
    const auto& y = state.poses[robot][own_node];
    const Pose2 other_frame{f[0], f[1], f[2]};
    const Pose2 other_pose{x[0], x[1], x[2]};
    const Pose2 own_pose{y[0], y[1], y[2]};
    RangeMeasurement m;
    // The antennas' positions: robot 1's in the reference frame, robot 2's
    // in its own odometry frame (the frame maps them rigidly).
    m.u = other_frame.Transform(
        other_pose.Transform(a_is_robot ? r.antenna_b : r.antenna_a));
    m.v = own_pose.Transform(a_is_robot ? r.antenna_a : r.antenna_b);
    m.range = r.range;
    m.sigma = r.sigma;
    out.measurements.push_back(m);
  }
  return out;
}

}  // namespace internal
}  // namespace rangepose
