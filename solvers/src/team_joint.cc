// The joint maximum-likelihood problem of a team (docs/team.md, "Joint
// problem"): the cost (5) summed over all ranges, with every robot's frame
// F_r and node poses x_{r,k} as blocks, plus the odometry residuals.
#include <ceres/covariance.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <cmath>
#include <memory>
#include <utility>

#include "rangepose/cost_functions/odometry_residual.h"
#include "rangepose/cost_functions/pose2_manifold.h"
#include "rangepose/cost_functions/team_range_residual.h"
#include "team_internal.h"

namespace rangepose {
namespace internal {
namespace {

// The bias block of range i, or -1 (no bias estimated).
int BiasIndex(const TeamJointSetup& setup, int i) {
  return setup.bias_of_range.empty() ? -1 : setup.bias_of_range[i];
}

// r = (|q_a - q_b| + b - z) / sigma, q the antennas mapped to the reference
// frame (cost_functions/team_range_residual.h); b the pair's bias or 0.
double RangeResidual(const TeamProblem& problem, const TeamJointSetup& setup,
                     int i, const TeamState& s) {
  const TeamRange& r = problem.ranges[i];
  const int bias = BiasIndex(setup, i);
  return TeamRangeResidual::Residual(
      r.range, r.sigma, r.antenna_a, r.antenna_b, s.frames[r.robot_a].data(),
      s.poses[r.robot_a][r.node_a].data(), s.frames[r.robot_b].data(),
      s.poses[r.robot_b][r.node_b].data(), bias >= 0 ? s.biases[bias] : 0.0);
}

// Builds the problem over the blocks of `state` (which must outlive it).
std::unique_ptr<ceres::Problem> BuildProblem(const TeamProblem& problem,
                                             const TeamJointSetup& setup,
                                             TeamState* state) {
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  auto out = std::make_unique<ceres::Problem>(problem_options);
  static Pose2Manifold manifold;  // stateless; shared by every block
  const int m = static_cast<int>(problem.robots.size());
  for (int r = 0; r < m; ++r) {
    if (!setup.active_robots[r]) continue;
    double* frame = state->frames[r].data();
    out->AddParameterBlock(frame, 3, &manifold);
    if (r == setup.reference) out->SetParameterBlockConstant(frame);
    const OdometryChain& chain = problem.robots[r].odometry;
    std::vector<std::array<double, 3>>& poses = state->poses[r];
    for (size_t k = 0; k < poses.size(); ++k) {
      out->AddParameterBlock(poses[k].data(), 3, &manifold);
    }
    out->SetParameterBlockConstant(poses[0].data());  // defines the frame
    for (size_t k = 1; k < poses.size(); ++k) {
      // Checked by the input checks: SPD covariances.
      ceres::CostFunction* cost =
          OdometryResidual::Create(Between(chain.poses[k - 1], chain.poses[k]),
                                   chain.increment_covariances[k - 1]);
      CHECK(cost != nullptr);
      out->AddResidualBlock(cost, nullptr, poses[k - 1].data(),
                            poses[k].data());
    }
  }
  for (size_t i = 0; i < problem.ranges.size(); ++i) {
    if (!setup.active_ranges[i]) continue;
    const TeamRange& r = problem.ranges[i];
    const int bias = BiasIndex(setup, static_cast<int>(i));
    ceres::CostFunction* cost = nullptr;
    // Checked by the input checks: finite ranges, sigmas and antennas.
    CHECK(TeamRangeResidual::Create(r.range, r.sigma, r.antenna_a, r.antenna_b,
                                    bias >= 0, &cost)
              .ok());
    std::vector<double*> blocks = {state->frames[r.robot_a].data(),
                                   state->poses[r.robot_a][r.node_a].data(),
                                   state->frames[r.robot_b].data(),
                                   state->poses[r.robot_b][r.node_b].data()};
    if (bias >= 0) blocks.push_back(&state->biases[bias]);
    out->AddResidualBlock(cost, nullptr, blocks);
  }
  return out;
}

}  // namespace

TeamState InitialTeamState(const TeamProblem& problem,
                           const std::vector<Pose2>& frames) {
  TeamState s;
  const size_t m = problem.robots.size();
  s.frames.resize(m);
  s.poses.resize(m);
  for (size_t r = 0; r < m; ++r) {
    s.frames[r] = {frames[r].x, frames[r].y, frames[r].theta};
    for (const Pose2& p : problem.robots[r].odometry.poses) {
      s.poses[r].push_back({p.x, p.y, p.theta});
    }
  }
  if (problem.estimate_range_bias) {
    s.biases.assign(GroupTeamPairs(problem).size(), 0.0);
  }
  return s;
}

Status SolveTeamJoint(const TeamProblem& problem, const TeamJointSetup& setup,
                      const ceres::Solver::Options& solver_options,
                      TeamState* state, int* iterations) {
  std::unique_ptr<ceres::Problem> p = BuildProblem(problem, setup, state);
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, p.get(), &summary);
  if (iterations != nullptr) *iterations += summary.num_successful_steps;
  if (!summary.IsSolutionUsable() || !std::isfinite(summary.final_cost)) {
    return Status::SolverFailure("joint problem: " + summary.BriefReport());
  }
  state->cost = summary.final_cost;
  return Status::Ok();
}

double TeamRangeCost(const TeamProblem& problem, const TeamJointSetup& setup,
                     const std::vector<int>& ranges, const TeamState& state) {
  double cost = 0.0;
  for (int i : ranges) {
    const double r = RangeResidual(problem, setup, i, state);
    cost += 0.5 * r * r;
  }
  return cost;
}

bool TeamFrameCovariance(const TeamProblem& problem,
                         const TeamJointSetup& setup, const TeamState& state,
                         Eigen::MatrixXd* covariance,
                         std::vector<double>* bias_variances) {
  TeamState copy = state;
  std::unique_ptr<ceres::Problem> p = BuildProblem(problem, setup, &copy);
  const int m = static_cast<int>(problem.robots.size());
  std::vector<int> free;
  for (int r = 0; r < m; ++r) {
    if (setup.active_robots[r] && r != setup.reference) free.push_back(r);
  }
  covariance->setZero(3 * m, 3 * m);
  // The bias blocks in the problem (pairs with active ranges): their
  // marginal variances; the frames' covariances are marginals over them.
  std::vector<int> biases;
  if (bias_variances != nullptr) {
    bias_variances->assign(copy.biases.size(), NAN);
    for (size_t b = 0; b < copy.biases.size(); ++b) {
      if (p->HasParameterBlock(&copy.biases[b])) {
        biases.push_back(static_cast<int>(b));
      }
    }
  }
  if (free.empty() && biases.empty()) return true;
  std::vector<std::pair<const double*, const double*>> blocks;
  for (size_t i = 0; i < free.size(); ++i) {
    for (size_t j = i; j < free.size(); ++j) {
      blocks.emplace_back(copy.frames[free[i]].data(),
                          copy.frames[free[j]].data());
    }
  }
  for (int b : biases) {
    blocks.emplace_back(&copy.biases[b], &copy.biases[b]);
  }
  ceres::Covariance::Options options;
  options.algorithm_type = ceres::SPARSE_QR;
  ceres::Covariance c(options);
  if (!c.Compute(blocks, p.get())) return false;
  for (size_t i = 0; i < free.size(); ++i) {
    for (size_t j = i; j < free.size(); ++j) {
      double block[9];
      if (!c.GetCovarianceBlockInTangentSpace(copy.frames[free[i]].data(),
                                              copy.frames[free[j]].data(),
                                              block)) {
        return false;
      }
      const Eigen::Matrix3d B =
          Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(block);
      covariance->block<3, 3>(3 * free[i], 3 * free[j]) = B;
      covariance->block<3, 3>(3 * free[j], 3 * free[i]) = B.transpose();
    }
  }
  for (int b : biases) {
    double v = NAN;
    if (!c.GetCovarianceBlock(&copy.biases[b], &copy.biases[b], &v)) {
      return false;
    }
    (*bias_variances)[b] = v;
  }
  *covariance = 0.5 * (*covariance + covariance->transpose());
  return covariance->allFinite();
}

}  // namespace internal
}  // namespace rangepose
