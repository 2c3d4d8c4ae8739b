// rangepose internal: the Ceres problem of the refinement (docs/math.md,
// cost (5)): the relative pose block, plus, with odometry, one pose block per
// robot per measurement tied by odometry residuals (first poses constant).
#ifndef RANGEPOSE_SOLVERS_SRC_REFINEMENT_PROBLEM_H_
#define RANGEPOSE_SOLVERS_SRC_REFINEMENT_PROBLEM_H_

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <array>
#include <memory>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/solvers/estimator.h"

namespace rangepose {
namespace internal {

// Parameter blocks. Owned here; the problem owns cost, loss and manifold
// objects. chains[robot][k] is that robot's pose at measurement k.
struct Blocks {
  double relative[3] = {0.0, 0.0, 0.0};
  std::array<std::vector<std::array<double, 3>>, 2> chains;

  Pose2 RelativePose() const;  // heading wrapped
  void SetRelativePose(const Pose2& pose);
};

// The problem over the first `count` measurements (all of them without
// odometry). With odometry, blocks->chains hold `count` initial poses
// (ExtendChains).
Status BuildProblem(const EstimationProblem& input,
                    const EstimatorOptions& options, int count, Blocks* blocks,
                    ceres::Problem* problem);

// Initial values of the pose blocks from their current length up to
// `count`: the last one composed with the odometry increments (dead
// reckoning); the first pose is the odometry's own (exact).
void ExtendChains(const OdometryData& odometry, int count, Blocks* blocks);

// One solved refinement problem; the problem points into the blocks.
struct RefinementSolution {
  std::unique_ptr<Blocks> blocks;
  std::unique_ptr<ceres::Problem> problem;  // destroyed before the blocks
  ceres::Solver::Summary summary;
};

// Builds the problem over the first `count` measurements on `blocks` and
// solves it with options.solver_options, adapted to the problem's size (see
// the .cc). With odometry and options.relative_pose_tolerance > 0 the solve
// also stops once the relative pose has settled; `relative_information`
// (may be nullptr) is an estimate of its marginal information for that
// rule. A non-ok Status means the problem could not be built.
Status SolveWindow(const EstimationProblem& input,
                   const EstimatorOptions& options, int count,
                   std::unique_ptr<Blocks> blocks, RefinementSolution* out,
                   const Eigen::Matrix3d* relative_information = nullptr);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_REFINEMENT_PROBLEM_H_
