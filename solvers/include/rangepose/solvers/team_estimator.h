// rangepose: every robot's frame of a team from inter-robot ranges and each
// robot's odometry (docs/team.md).
//
// EstimateTeam() returns, for every robot, the pose of its odometry frame in
// the reference robot's frame (metres, radians) with its marginal 3 x 3
// covariance, and the joint covariance of all frames. In order:
//   1. input checks;
//   2. the two-robot pipeline (Estimate, estimator.h) for every pair with at
//      least `min_pair_ranges` ranges (its own outlier rejection, SD-WLS
//      initializer, second pass and refinement);
//   3. cycle consistency: every triangle of pairwise answers is composed and
//      tested against its first-order covariance; pairs that fail in more
//      triangles than they pass are left out of the initial estimate;
//   4. the initial team estimate: planar rotation synchronisation (the
//      leading eigenvector of the M x M Hermitian matrix of pairwise
//      headings), then translations by weighted linear least squares;
//   5. one joint Ceres problem: all ranges between answered robots, every
//      robot's odometry chain as pose blocks with odometry residuals, the
//      frames as parameter blocks (the reference's held at the identity);
//      a pair whose ranges do not fit the joint optimum (chi-square test)
//      is dropped and the problem solved again;
//   5a. multilateration: a robot that no chain of pairs connects but that
//      has at least `min_pair_ranges` ranges to the connected robots (a
//      few to each of several) is placed by the two-robot pipeline on a
//      range-only problem against their nodes at the joint optimum, and
//      joins the joint problem (most ranges first, until none is left);
//   6. restarts for robots anchored only by weak (unobservable) pairwise
//      answers: each of their pairs' poses and eight headings, one robot at
//      a time, then `weak_restarts` random starts of all of them at once;
//   7. covariance (ceres::Covariance) of all frames;
//   8. ambiguity: every alternative minimum of a pairwise answer (and the
//      restarts) as a start of the joint problem; distinct joint minima that
//      a likelihood-ratio test cannot reject are reported per robot; and the
//      observability check per robot.
// Cost and memory are linear in the number of ranges and odometry nodes
// (the joint problem is sparse), quadratic in the number of robots.
//
// Per robot status: ok; kAmbiguous (`minima` lists every near-optimal frame
// with its covariance, best first); kUnobservable (no chain of pairs with
// enough ranges connects the robot to the reference, or its covariance is
// wider than max_standard_deviation: `lost_direction` names the direction).
// A pair whose own answer is unobservable (e.g. the two robots hardly
// moved) still seeds the initial estimate when it gave a pose; the joint
// problem's covariance decides whether its robots are determined.
// The other robots are still answered. The overall status is
// kInvalidArgument for bad input, else kUnobservable when any robot is,
// else kAmbiguous when any robot is, else ok.
//
// Usage:
//   rangepose::TeamProblem team;
//   team.robots = {{"A", chain_a}, {"B", chain_b}, {"C", chain_c}};
//   team.ranges.push_back({0, node_a, 1, node_b, range, sigma});
//   rangepose::TeamResult r = rangepose::EstimateTeam(team);
//   for (const auto& robot : r.robots)
//     if (robot.status.ok()) use(robot.frame, robot.covariance);
#ifndef RANGEPOSE_SOLVERS_TEAM_ESTIMATOR_H_
#define RANGEPOSE_SOLVERS_TEAM_ESTIMATOR_H_

#include <ceres/solver.h>

#include <Eigen/Core>
#include <string>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"
#include "rangepose/globalinit/odometry.h"
#include "rangepose/solvers/estimator.h"

namespace rangepose {

// One robot: a name and its odometry chain, the poses of its nodes in its
// own odometry frame (node k is poses[k]; poses[0] is exact and defines the
// frame) with the covariances of the increments between consecutive nodes
// (globalinit/odometry.h). A single node (no increments) is allowed.
struct TeamRobot {
  std::string id;
  OdometryChain odometry;
};

// A distance between node `node_a` of robot `robot_a` and node `node_b` of
// robot `robot_b` (indices into TeamProblem::robots and their poses).
struct TeamRange {
  int robot_a = 0;
  int node_a = 0;
  int robot_b = 1;
  int node_b = 0;
  double range = 0.0;  // m, finite, > 0
  double sigma = 0.0;  // m, finite, > 0
  // The antennas' positions in their robots' body frames at those nodes
  // (lever arms, m): the range is |F_a(x_a (+) antenna_a) -
  // F_b(x_b (+) antenna_b)|, the lever arm rotating with its pose block.
  // Default zero: the range is between the nodes' positions.
  Eigen::Vector2d antenna_a = Eigen::Vector2d::Zero();
  Eigen::Vector2d antenna_b = Eigen::Vector2d::Zero();
};

struct TeamProblem {
  std::vector<TeamRobot> robots;  // M >= 2
  std::vector<TeamRange> ranges;
  // Estimate one constant additive bias per pair of robots with ranges
  // (range = true distance + bias + noise), jointly with the frames. A pair
  // with fewer than TeamOptions::min_pair_ranges ranges keeps bias 0
  // (reported not observable). Default false.
  bool estimate_range_bias = false;
};

struct TeamOptions {
  // Index of the reference robot (its frame is the identity). Default 0.
  int reference = 0;
  // A pair is solved by the two-robot pipeline when it has at least this
  // many ranges (>= 3). Pairs with fewer still enter the joint problem when
  // both robots are connected to the reference otherwise. Default 6.
  int min_pair_ranges = 6;
  // Options of the pairwise Estimate calls. The pairwise answers only seed
  // the joint problem (which refines every chain and gives the covariances
  // reported), so the default is EstimatorOptions() with two changes:
  // compute_covariance = false (a solved pair's covariance, for the cycle
  // test and the synchronisation weights, comes from a compact two-robot
  // joint problem over all the pair's ranges instead, ten times cheaper
  // than the pipeline's dense SVD) and a sparse linear solver
  // (SPARSE_NORMAL_CHOLESKY when available; the same optimum). With
  // compute_covariance = true the pipeline's own covariance is used.
  // Default: DefaultPairwiseOptions().
  EstimatorOptions pairwise = DefaultPairwiseOptions();
  // A triangle of pairwise answers is consistent when its composed error
  // has Mahalanobis^2 below chi2_3^-1(cycle_probability). Default 0.999.
  double cycle_probability = 0.999;
  // The whitened range residuals of a pair in the joint optimum are tested
  // against chi2_n^-1(pair_fit_probability) (n its ranges); the worst pair
  // above is dropped and the problem solved again, as long as no robot
  // loses its connection. 0 switches the test off. Default 0.9999.
  double pair_fit_probability = 0.9999;
  // As EstimatorOptions::ambiguity_probability, per robot, on the joint
  // cost. 0 switches the check off. Default 0.99.
  double ambiguity_probability = 0.99;
  // As EstimatorOptions::max_standard_deviation, per robot (translation in
  // units of the RMS range, heading in radians). Default 0.5.
  double max_standard_deviation = 0.5;
  // With TeamProblem::estimate_range_bias: a pair's bias is reported not
  // separable from the geometry (TeamRangeBias::observable false) when its
  // motion inflation (TeamRangeBias::motion_inflation: its variance with the
  // frames estimated and the node poses as the odometry gives them, over
  // its variance with the frames known too) exceeds this, i.e. when the
  // multiple correlation of its Jacobian column with the frames' is above
  // sqrt(1 - 1 / this). Default 100 (correlation 0.995: even with exact
  // odometry the sigma would be 10 times the known-geometry one). Must be
  // >= 1; inf never flags.
  double max_bias_variance_inflation = 100.0;
  // Start the joint problem from these frames (one per robot, pose of its
  // frame in the reference's; the reference's is ignored) instead of the
  // initial team estimate; pairwise answers are still computed for the
  // ambiguity check. Empty (default): not used.
  std::vector<Pose2> initial_frames;
  // Robots anchored to the reference only through weak pairs (unobservable
  // pairwise answers) get this many extra joint solves in which all their
  // frames start at once from seeded random headings, their mean positions
  // placed uniformly within 1.5 RMS ranges of the others' mean (after the
  // one-robot restarts). Default 32; 0 switches it off.
  int weak_restarts = 32;
  // Marginal and joint covariances. Default true.
  bool compute_covariance = true;
  // Passed to ceres::Solve for the joint problem; defaults: sparse normal
  // Cholesky, Levenberg-Marquardt, tolerances 1e-12, 200 iterations, one
  // thread, silent.
  ceres::Solver::Options solver_options = DefaultSolverOptions();

  static ceres::Solver::Options DefaultSolverOptions();
  static EstimatorOptions DefaultPairwiseOptions();
  bool IsValid(std::string* error) const;
};

// One minimum of the joint cost for one robot's frame.
struct TeamMinimum {
  Pose2 frame;
  double cost = 0.0;  // joint cost 1/2 sum of squared whitened residuals
  bool has_covariance = false;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
};

struct TeamRobotResult {
  std::string id;
  // ok, kAmbiguous or kUnobservable (the message says why); the reference
  // is ok with the identity and a zero covariance.
  Status status;
  Pose2 frame;  // its odometry frame in the reference's frame
  bool has_covariance = false;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // (x, y, theta)
  // Best first; minima[0] is `frame`. One entry when ok, two or more when
  // kAmbiguous, empty when kUnobservable without an estimate.
  std::vector<TeamMinimum> minima;
  // kUnobservable from a wide covariance: its widest direction (unit
  // vector in (x / L, y / L, theta), L the RMS range). Zero otherwise.
  Eigen::Vector3d lost_direction = Eigen::Vector3d::Zero();
  int num_ranges = 0;  // ranges of this robot used in the joint problem
  // Refined poses of its nodes in its own frame (empty when unanswered).
  std::vector<Pose2> poses;
};

// One pair of robots (robot_a < robot_b).
// The covariance given to a weak pair's pose in the synchronisation:
// diag(1 m^2, 1 m^2, 1 rad^2).
constexpr double kWeakPairVariance = 1.0;

struct TeamPairResult {
  int robot_a = 0;
  int robot_b = 1;
  int num_ranges = 0;
  // The two-robot answer (frame b in frame a) when it was run: solved when
  // ok or ambiguous with a covariance; weak when it was unobservable but
  // still gave a pose, which then only seeds the initial estimate (with
  // covariance diag(kWeakPairVariance)) and is not tested around cycles.
  bool solved = false;
  bool weak = false;
  bool pairwise_ran = false;  // Estimate ran (enough ranges)
  Status pairwise_status;
  Pose2 relative;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  std::vector<EstimateMinimum> minima;
  // Triangles through this pair that passed / failed the cycle test.
  int consistent_cycles = 0;
  int inconsistent_cycles = 0;
  bool used_in_initialization = false;
  // Dropped from the joint problem by the pair fit test.
  bool dropped = false;
  // 1/2 sum of its squared whitened residuals at the joint optimum (before
  // a drop), and the bound it was tested against.
  double joint_cost = 0.0;
  double fit_bound = 0.0;
};

// The estimated range bias of one pair (TeamProblem::estimate_range_bias).
struct TeamRangeBias {
  int robot_a = 0;  // robot_a < robot_b
  int robot_b = 1;
  double value = 0.0;  // m
  // m, marginal standard deviation (frames, node poses and the other
  // biases estimated); NaN without a covariance.
  double sigma = 0.0;
  // m, its standard deviation with every frame and pose known,
  // 1 / sqrt(sum_i sigma_i^-2) over its ranges.
  double known_geometry_sigma = 0.0;
  // sigma^2 / known_geometry_sigma^2: how much the geometry and the
  // odometry widen it (grows with the number of ranges when the odometry
  // dominates; a diagnostic, not the separability test). NaN without sigma.
  double variance_inflation = 0.0;
  // The separability test (TeamOptions::max_bias_variance_inflation): its
  // variance with the frames estimated and the node poses held at the
  // optimum, over known_geometry_sigma^2 (1 / (1 - rho^2), rho the multiple
  // correlation of its column with the frames' in the whitened range
  // Jacobian); a property of the motion and antennas. inf when a shift of
  // the frames matches a bias exactly. <= variance_inflation. NaN when the
  // bias was not estimated.
  double motion_inflation = 0.0;
  // false when the motion does not separate the bias from the geometry
  // (motion_inflation above TeamOptions::max_bias_variance_inflation), when
  // it was not estimated (fewer than min_pair_ranges ranges) or has no
  // covariance; `message` says which.
  bool observable = true;
  std::string message;
};

struct TeamStage {
  // In order: "pairwise", "cycles", "synchronization", "joint" (one per
  // solve; cycles and synchronization again after a pair is dropped),
  // "multilateration" (when run; cost: the joint cost after it),
  // "restarts" (when run), "covariance", "ambiguity".
  std::string name;
  double cost = 0.0;  // "joint": Ceres' final cost; 0 for the others
  double seconds = 0.0;
};

struct TeamResult {
  Status status;
  int reference = 0;
  std::vector<TeamRobotResult> robots;  // one per input robot, input order
  std::vector<TeamPairResult> pairs;    // every pair with a range
  std::vector<TeamStage> stages;
  double cost = 0.0;   // final joint cost
  int iterations = 0;  // Ceres iterations over all joint solves
  // With TeamProblem::estimate_range_bias: one entry per pair with ranges
  // in the joint problem. The frames' covariances are then the marginals
  // with the biases estimated.
  std::vector<TeamRangeBias> range_biases;
  // Joint covariance of all frames (3M x 3M, robot r at rows 3r..3r+2,
  // order x, y, theta); rows of the reference and of robots without an
  // estimate are zero. Set when has_joint_covariance.
  bool has_joint_covariance = false;
  Eigen::MatrixXd joint_covariance;
  // The 3 x 3 cross-covariance of frames a and b (zero when unavailable).
  Eigen::Matrix3d CrossCovariance(int a, int b) const;
};

TeamResult EstimateTeam(const TeamProblem& problem,
                        const TeamOptions& options = TeamOptions());

}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_TEAM_ESTIMATOR_H_
