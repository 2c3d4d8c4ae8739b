// Internal stages of EstimateTeam (team_estimator.h, docs/team.md).
#ifndef RANGEPOSE_SOLVERS_SRC_TEAM_INTERNAL_H_
#define RANGEPOSE_SOLVERS_SRC_TEAM_INTERNAL_H_

#include <array>
#include <string>
#include <vector>

#include "rangepose/solvers/team_estimator.h"

namespace rangepose {
namespace internal {

// --- team_pairwise.cc ---

// The ranges of one pair, robot_a < robot_b (indices into problem.ranges).
struct TeamPairRanges {
  int robot_a = 0;
  int robot_b = 1;
  std::vector<int> ranges;
};

// Every pair with at least one range, in (a, b) order. O(ranges).
std::vector<TeamPairRanges> GroupTeamPairs(const TeamProblem& problem);

// The two-robot problem of one pair: ranges between the same two nodes are
// merged (inverse-variance mean, which leaves the WLS cost's minimiser and
// curvature unchanged); with odometry when a time-ordered subsequence of at
// least min_ranges merged ranges exists (the chains' increments composed
// between its nodes), otherwise the dead-reckoned positions alone.
EstimationProblem PairProblem(const TeamProblem& problem,
                              const TeamPairRanges& pair, int min_ranges);

// Composed increment from node i to node j > i of a chain and its
// first-order covariance (globalinit/odometry.h).
void ComposeIncrements(const OdometryChain& chain, int i, int j,
                       Pose2* increment, Eigen::Matrix3d* covariance);

// Cycle test over every triangle of solved pairs not in `excluded`; sets
// consistent_cycles / inconsistent_cycles. Returns the pairs to leave out
// of the initial estimate (those failing more triangles than they pass,
// worst first, never cutting a robot off). `pairs` indexes as
// TeamResult::pairs.
std::vector<bool> CycleConsistentPairs(int num_robots,
                                       const std::vector<bool>& excluded,
                                       double probability,
                                       std::vector<TeamPairResult>* pairs);

// Robots connected to `reference` through pairs with usable[p].
std::vector<bool> ConnectedRobots(int num_robots, int reference,
                                  const std::vector<TeamPairResult>& pairs,
                                  const std::vector<bool>& usable);

// --- team_synchronization.cc ---

// Frames of the robots in `connected` from the pairs with usable[p]:
// rotations by the eigenvector method, translations by weighted linear
// least squares (docs/team.md). Others are left at the identity.
Status SynchronizeFrames(int num_robots, int reference,
                         const std::vector<bool>& connected,
                         const std::vector<TeamPairResult>& pairs,
                         const std::vector<bool>& usable,
                         std::vector<Pose2>* frames);

// --- team_joint.cc ---

// The state of the joint problem: frames, every robot's node poses, and
// with TeamProblem::estimate_range_bias one range bias per pair (indexed as
// GroupTeamPairs; empty otherwise).
struct TeamState {
  std::vector<std::array<double, 3>> frames;
  std::vector<std::vector<std::array<double, 3>>> poses;
  std::vector<double> biases;
  double cost = 0.0;
};

// What enters the joint problem.
struct TeamJointSetup {
  int reference = 0;
  std::vector<bool> active_robots;
  std::vector<bool> active_ranges;  // per problem.ranges
  // Per problem.ranges: its pair's index into TeamState::biases when the
  // bias is estimated; empty (no bias) otherwise.
  std::vector<int> bias_of_range;
};

// Dead-reckoned poses, the given frames, biases 0.
TeamState InitialTeamState(const TeamProblem& problem,
                           const std::vector<Pose2>& frames);

// Solves the joint problem from `state` and writes the optimum back.
Status SolveTeamJoint(const TeamProblem& problem, const TeamJointSetup& setup,
                      const ceres::Solver::Options& solver_options,
                      TeamState* state, int* iterations);

// 1/2 sum of squared whitened range residuals of the given ranges at state.
double TeamRangeCost(const TeamProblem& problem, const TeamJointSetup& setup,
                     const std::vector<int>& ranges, const TeamState& state);

// Covariance of the active frames (3M x 3M, zero rows for inactive robots
// and the reference), marginal over the node poses and the biases. With
// bias_variances (may be null): the marginal variance of every bias block
// in the problem (NaN for the others). False when Ceres cannot compute it
// (rank deficient).
bool TeamFrameCovariance(const TeamProblem& problem,
                         const TeamJointSetup& setup, const TeamState& state,
                         Eigen::MatrixXd* covariance,
                         std::vector<double>* bias_variances = nullptr);

// --- team_pair_covariance.cc ---

// Covariance of robot_b's frame in robot_a's frame at `relative` (the
// pairwise answer), by ceres::Covariance on a compact two-robot joint
// problem: all of the pair's ranges; each chain reduced to node 0 and its
// ranged nodes, the increments between them composed to first order;
// linearised at the dead-reckoned poses. False when rank deficient.
bool PairFrameCovariance(const TeamProblem& problem, const TeamPairRanges& pair,
                         const Pose2& relative, Eigen::Matrix3d* covariance);

// --- team_multilateration.cc ---

// The range-only two-robot problem that places `robot` against the robots
// in `known` (its ranges with usable[i] to them): robot 1's positions are
// their nodes in the reference frame at `state`, robot 2's the robot's
// nodes in its own frame; the answer is the robot's frame.
EstimationProblem MultilaterationProblem(const TeamProblem& problem,
                                         const TeamState& state, int robot,
                                         const std::vector<bool>& known,
                                         const std::vector<bool>& usable);

// The separability of every bias block from the geometry of the motion
// (docs/team.md, "Range bias"): its variance inflation factor
//   VIF = |c|^2 / |c - P c|^2 = 1 / (1 - rho^2)
// in the whitened range Jacobian at the optimum, c the bias's column
// (dr_i/dbeta = 1 / sigma_i on its pair's ranges), P the projection on the
// columns of every free frame and of the other biases, rho the multiple
// correlation of c with them. The node poses are held at the optimum (the
// motion as the odometry gives it), so VIF is the bias variance with the
// frames estimated over the variance with them known: a property of the
// motion and the antennas, not of the number of ranges or of the odometry
// noise (which widen the reported marginal sigma instead). Infinite when c
// is in the span of the other columns (a bias and a change of the frames
// explain the ranges exactly alike). Indexed as TeamState::biases; NaN for
// biases without a block.
std::vector<double> BiasMotionInflation(const TeamProblem& problem,
                                        const TeamJointSetup& setup,
                                        const TeamState& state);

// The separability verdict of one estimated bias (motion_inflation and sigma
// set; sigma NaN without a covariance): not observable, with a message that
// names `pair`, when motion_inflation exceeds max_inflation
// (TeamOptions::max_bias_variance_inflation) or there is no sigma. Shared by
// EstimateTeam and the online warm path.
void JudgeBiasSeparability(const std::string& pair, double max_inflation,
                           TeamRangeBias* bias);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_TEAM_INTERNAL_H_
