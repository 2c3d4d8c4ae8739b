// rangepose::sim: a simulated team of M differential-drive robots with wheel
// odometry and ranges between every pair, the multi-robot version of
// two_robot_simulation.h (same motion, odometry and range models).
//
// Each robot's odometry frame is its true pose at the first node; every
// robot has one node per measurement time, and at each time every pair
// (a, b) measures its distance with probability range_probability (node i
// of a to node i of b).
//
// Usage:
//   rangepose::sim::TeamSimulationOptions options;
//   options.num_robots = 5;
//   std::mt19937_64 rng(seed);
//   rangepose::sim::TeamSimulation sim;
//   if (rangepose::sim::SimulateTeam(options, &rng, &sim).ok())
//     r = rangepose::EstimateTeam(sim.problem);  // vs sim.TrueFrame(0, k)
//
// Determinism: the result depends only on the options and the RNG's state;
// the noises are standard normal draws scaled by their sigmas, drawn
// whatever the noise settings, so the motion does not depend on them.
#ifndef RANGEPOSE_TESTING_TEAM_SIMULATION_H_
#define RANGEPOSE_TESTING_TEAM_SIMULATION_H_

#include <random>
#include <string>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"
#include "rangepose/solvers/team_estimator.h"
#include "rangepose/testing/two_robot_simulation.h"

namespace rangepose {
namespace sim {

struct TeamSimulationOptions {
  int num_robots = 4;  // M >= 2
  int num_nodes = 20;  // nodes per robot, >= 1
  // Probability that a pair measures its distance at a node time, (0, 1].
  // Default 1 (num_nodes ranges per pair).
  double range_probability = 1.0;
  // Motion, wheel odometry and range noise as in the two-robot simulator;
  // its num_measurements and record_trajectories are ignored.
  TwoRobotSimulationOptions model;

  bool IsValid(std::string* error) const;
};

struct TeamSimulation {
  // robots[r].id is "A", "B", ...; ranges as described above.
  TeamProblem problem;
  // True first poses in the world (each robot's odometry frame).
  std::vector<Pose2> world_frames;
  // True poses of every node: in the world, and in the robot's own frame.
  std::vector<std::vector<Pose2>> world_poses;
  std::vector<std::vector<Pose2>> true_poses;
  // Frame of robot r in robot `reference`'s frame.
  Pose2 TrueFrame(int reference, int r) const;
};

// Fails, leaving `simulation` untouched, on invalid options or null
// pointers.
Status SimulateTeam(const TeamSimulationOptions& options, std::mt19937_64* rng,
                    TeamSimulation* simulation);

}  // namespace sim
}  // namespace rangepose

#endif  // RANGEPOSE_TESTING_TEAM_SIMULATION_H_
