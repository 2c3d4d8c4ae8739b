// The online estimator's warm path (online_estimator.h, docs/streams.md
// "Online"): Newton on the team's joint maximum-likelihood problem
// (the cost (5) over all ranges plus the odometry residuals, as in
// team_joint.cc) from a given state, with an envelope (profile) Cholesky
// factorization in time order (every robot's nodes interleaved by time, the
// frames and biases last), so the fill stays within a band of width ~3M
// (plus the frames' rows) and the frames' and biases' marginal covariance
// is the inverse of the last block's Schur complement, L22^-T L22^-1 with
// L22 the factor's trailing block.
#ifndef RANGEPOSE_SOLVERS_SRC_ONLINE_WARM_H_
#define RANGEPOSE_SOLVERS_SRC_ONLINE_WARM_H_

#include <Eigen/Core>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"
#include "rangepose/solvers/team_estimator.h"

namespace rangepose {
namespace internal {

struct WarmSolution {
  // In: the start; out: the optimum. frames[reference] and every
  // poses[r][0] are held fixed.
  std::vector<Pose2> frames;
  std::vector<std::vector<Pose2>> poses;
  // Range biases (TeamProblem::estimate_range_bias): in, per team range,
  // the index of its pair's bias in `biases`, or -1 (no bias; empty: none
  // at all); in: the start, out: the optimum (m). A range's residual is
  // (|q_a - q_b| + b - z) / sigma (cost_functions/team_range_residual.h).
  std::vector<int> bias_of_range;
  std::vector<double> biases;
  double cost = 0.0;  // 1/2 sum of squared whitened residuals (all terms)
  int iterations = 0;
  bool converged = false;
  // Marginal covariance of the frames (3M x 3M, rows of the reference
  // zero), in the tangent of Pose2Manifold (x, y, theta).
  bool has_covariance = false;
  Eigen::MatrixXd frame_covariance;
  // The biases' marginal variances (m^2), from the same inverse.
  std::vector<double> bias_variances;
};

// The whitened residual (|F_a(x_a (+) antenna_a) - F_b(x_b (+) antenna_b)|
// + bias - z) / sigma of one range at the given state.
double WarmRangeResidual(const TeamRange& range,
                         const std::vector<Pose2>& frames,
                         const std::vector<std::vector<Pose2>>& poses,
                         double bias = 0.0);

// Newton (the exact Hessian of the cost: J^T J plus r_i times each
// residual's Hessian; Gauss-Newton's J^T J when that is not positive
// definite), with step halving when the cost rises, over the frames and
// node poses, using the ranges with use_range[i], until a step's length in
// standard deviations, sqrt(-g^T step) = sqrt(step^T H step), is below
// min(0.1, tolerance); then one Gauss-Newton step with J^T J, whose
// factorization gives the covariance; converged when that last step is
// below `tolerance` (the remaining error is then a fraction of it).
// node_times[r][k] orders the variables. kSolverFailure when the normal
// equations are singular (has_covariance false) or a step is not finite. The
// team's chains must have SPD increment covariances. sqrt_information, when
// given, holds per robot and node k >= 1 OdometrySqrtInformation of the
// chain's increment_covariances[k - 1] (computed once per node by the
// caller instead of at every solve).
Status SolveWarm(const TeamProblem& team, int reference,
                 const std::vector<bool>& use_range,
                 const std::vector<std::vector<double>>& node_times,
                 int max_iterations, double tolerance, WarmSolution* solution,
                 const std::vector<std::vector<Eigen::Matrix3d>>*
                     sqrt_information = nullptr);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_ONLINE_WARM_H_
