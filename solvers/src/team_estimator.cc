// EstimateTeam: the stages in order (team_estimator.h, docs/team.md).
#include "rangepose/solvers/team_estimator.h"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <random>
#include <sstream>

#include "rangepose/core/angle.h"
#include "rangepose/core/statistics.h"
#include "rangepose/cost_functions/odometry_residual.h"
#include "rangepose/cost_functions/team_range_residual.h"
#include "team_internal.h"

namespace rangepose {
namespace {

using internal::TeamJointSetup;
using internal::TeamState;

double Seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}

Pose2 FrameOf(const TeamState& s, int r) {
  return Pose2{s.frames[r][0], s.frames[r][1], s.frames[r][2]};
}

Status CheckInput(const TeamProblem& problem, const TeamOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) return Status::InvalidArgument(error);
  const int m = static_cast<int>(problem.robots.size());
  if (m < 2) {
    return Status::InvalidArgument("a team needs at least 2 robots; got " +
                                   std::to_string(m));
  }
  if (options.reference < 0 || options.reference >= m) {
    return Status::InvalidArgument(
        "TeamOptions.reference = " + std::to_string(options.reference) +
        " is not a robot index (0.." + std::to_string(m - 1) + ")");
  }
  if (!options.initial_frames.empty() &&
      static_cast<int>(options.initial_frames.size()) != m) {
    return Status::InvalidArgument(
        "TeamOptions.initial_frames needs one frame per robot (" +
        std::to_string(m) + "), got " +
        std::to_string(options.initial_frames.size()));
  }
  for (const Pose2& f : options.initial_frames) {
    if (!(std::isfinite(f.x) && std::isfinite(f.y) && std::isfinite(f.theta))) {
      return Status::InvalidArgument("TeamOptions.initial_frames not finite");
    }
  }
  for (int r = 0; r < m; ++r) {
    const TeamRobot& robot = problem.robots[r];
    const std::string name =
        "robots[" + std::to_string(r) + "] ('" + robot.id + "')";
    if (robot.id.empty()) {
      return Status::InvalidArgument("robots[" + std::to_string(r) +
                                     "].id is empty; give every robot a name");
    }
    for (int q = 0; q < r; ++q) {
      if (problem.robots[q].id == robot.id) {
        return Status::InvalidArgument("robot id '" + robot.id +
                                       "' is used twice; ids must be unique");
      }
    }
    if (robot.odometry.poses.empty()) {
      return Status::InvalidArgument(name + " has no poses");
    }
    const Status chain = ValidateOdometryChain(
        robot.odometry.poses, robot.odometry.increment_covariances);
    if (!chain.ok()) {
      return Status::InvalidArgument(name + ": " + chain.message());
    }
    for (size_t k = 0; k < robot.odometry.increment_covariances.size(); ++k) {
      Eigen::Matrix3d s;
      const Status spd =
          OdometrySqrtInformation(robot.odometry.increment_covariances[k], &s);
      if (!spd.ok()) {
        return Status::InvalidArgument(
            name + " increment " + std::to_string(k) + ": " + spd.message() +
            " (give a perfectly known component a small variance)");
      }
    }
  }
  for (size_t i = 0; i < problem.ranges.size(); ++i) {
    const TeamRange& r = problem.ranges[i];
    const std::string name = "ranges[" + std::to_string(i) + "]";
    if (r.robot_a < 0 || r.robot_a >= m || r.robot_b < 0 || r.robot_b >= m) {
      return Status::InvalidArgument(name + " names a robot index outside 0.." +
                                     std::to_string(m - 1));
    }
    if (r.robot_a == r.robot_b) {
      return Status::InvalidArgument(
          name +
          " joins two nodes of the same robot; team ranges are "
          "between different robots");
    }
    const int na =
        static_cast<int>(problem.robots[r.robot_a].odometry.poses.size());
    const int nb =
        static_cast<int>(problem.robots[r.robot_b].odometry.poses.size());
    if (r.node_a < 0 || r.node_a >= na || r.node_b < 0 || r.node_b >= nb) {
      return Status::InvalidArgument(name +
                                     " names a node index outside its "
                                     "robot's poses");
    }
    if (!(std::isfinite(r.range) && r.range > 0.0)) {
      return Status::InvalidArgument(name + ".range must be finite and > 0");
    }
    if (!(std::isfinite(r.sigma) && r.sigma > 0.0)) {
      return Status::InvalidArgument(name + ".sigma must be finite and > 0");
    }
    if (!r.antenna_a.allFinite() || !r.antenna_b.allFinite()) {
      return Status::InvalidArgument(
          name +
          ".antenna_a / antenna_b must be finite (the antennas' lever arms "
          "in their robots' body frames, m)");
    }
  }
  return Status::Ok();
}

// The frames' initial values: the caller's, or synchronised from the pairs
// not in `excluded` (after the cycle test).
Status InitialFrames(const TeamProblem& problem, const TeamOptions& options,
                     const std::vector<bool>& connected,
                     const std::vector<bool>& excluded, TeamResult* result,
                     std::vector<Pose2>* frames) {
  const int m = static_cast<int>(problem.robots.size());
  auto start = std::chrono::steady_clock::now();
  const std::vector<bool> usable = internal::CycleConsistentPairs(
      m, excluded, options.cycle_probability, &result->pairs);
  for (size_t p = 0; p < result->pairs.size(); ++p) {
    result->pairs[p].used_in_initialization = usable[p];
  }
  result->stages.push_back({"cycles", 0.0, Seconds(start)});
  if (!options.initial_frames.empty()) {
    *frames = options.initial_frames;
    (*frames)[options.reference] = Pose2();
    return Status::Ok();
  }
  start = std::chrono::steady_clock::now();
  const Status s = internal::SynchronizeFrames(m, options.reference, connected,
                                               result->pairs, usable, frames);
  result->stages.push_back({"synchronization", 0.0, Seconds(start)});
  return s;
}

// TeamResult::range_biases: every pair with ranges in the joint problem.
// Separable from the geometry when BiasMotionInflation is at most
// max_bias_variance_inflation; the sigma is the marginal of the joint
// covariance (with the odometry's uncertainty), so sigma^2 >= motion
// inflation x the known-geometry variance 1 / sum_i sigma_i^-2.
void ReportBiases(const TeamProblem& problem, const TeamOptions& options,
                  const std::vector<internal::TeamPairRanges>& groups,
                  const TeamJointSetup& setup, const TeamState& state,
                  const std::vector<double>* variances, TeamResult* result) {
  const std::vector<double> motion =
      internal::BiasMotionInflation(problem, setup, state);
  for (size_t p = 0; p < groups.size(); ++p) {
    double information = 0.0;  // sum of 1 / sigma^2 of its active ranges
    for (int i : groups[p].ranges) {
      if (!setup.active_ranges[i]) continue;
      information += 1.0 / (problem.ranges[i].sigma * problem.ranges[i].sigma);
    }
    if (information == 0.0) continue;
    TeamRangeBias b;
    b.robot_a = groups[p].robot_a;
    b.robot_b = groups[p].robot_b;
    b.value = state.biases[p];
    b.known_geometry_sigma = 1.0 / std::sqrt(information);
    const std::string pair = "range bias of ('" + problem.robots[b.robot_a].id +
                             "', '" + problem.robots[b.robot_b].id + "')";
    const double variance =
        variances != nullptr ? (*variances)[p] : static_cast<double>(NAN);
    const bool has_variance = std::isfinite(variance) && variance >= 0.0;
    b.sigma = has_variance ? std::sqrt(variance) : static_cast<double>(NAN);
    b.variance_inflation = variance * information;
    if (setup.bias_of_range[groups[p].ranges[0]] < 0) {
      b.sigma = NAN;
      b.variance_inflation = NAN;
      b.observable = false;
      b.message = pair + ": not estimated (fewer than min_pair_ranges = " +
                  std::to_string(options.min_pair_ranges) +
                  " ranges); taken as 0";
      result->range_biases.push_back(b);
      continue;
    }
    b.motion_inflation = motion[p];
    internal::JudgeBiasSeparability(pair, options.max_bias_variance_inflation,
                                    &b);
    result->range_biases.push_back(b);
  }
}

}  // namespace

ceres::Solver::Options TeamOptions::DefaultSolverOptions() {
  ceres::Solver::Options o;
  o.linear_solver_type =
      ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE) ||
              ceres::IsSparseLinearAlgebraLibraryTypeAvailable(
                  ceres::EIGEN_SPARSE)
          ? ceres::SPARSE_NORMAL_CHOLESKY
          : ceres::DENSE_QR;
  if (!ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE)) {
    o.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
  }
  o.function_tolerance = 1e-12;
  o.gradient_tolerance = 1e-12;
  o.parameter_tolerance = 1e-12;
  o.max_num_iterations = 200;
  o.num_threads = 1;
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  return o;
}

EstimatorOptions TeamOptions::DefaultPairwiseOptions() {
  EstimatorOptions o;
  o.compute_covariance = false;
  if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE) ||
      ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::EIGEN_SPARSE)) {
    o.solver_options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    if (!ceres::IsSparseLinearAlgebraLibraryTypeAvailable(
            ceres::SUITE_SPARSE)) {
      o.solver_options.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
    }
  }
  return o;
}

bool TeamOptions::IsValid(std::string* error) const {
  std::string message;
  std::string pairwise_error;
  auto in01 = [](double p) { return std::isfinite(p) && p > 0.0 && p < 1.0; };
  if (min_pair_ranges < 3) {
    message = "min_pair_ranges must be >= 3";
  } else if (!in01(cycle_probability)) {
    message = "cycle_probability must be in (0, 1)";
  } else if (!(pair_fit_probability == 0.0 || in01(pair_fit_probability))) {
    message = "pair_fit_probability must be 0 (off) or in (0, 1)";
  } else if (!(ambiguity_probability == 0.0 || in01(ambiguity_probability))) {
    message = "ambiguity_probability must be 0 (off) or in (0, 1)";
  } else if (!(max_bias_variance_inflation >= 1.0)) {
    message = "max_bias_variance_inflation must be >= 1 (inf: never flag)";
  } else if (weak_restarts < 0) {
    message = "weak_restarts must be >= 0";
  } else if (!(max_standard_deviation > 0.0)) {
    message = "max_standard_deviation must be > 0 (inf switches it off)";
  } else if (!pairwise.IsValid(&pairwise_error)) {
    message = "pairwise: " + pairwise_error;
  } else {
    std::string ceres_error;
    if (!solver_options.IsValid(&ceres_error)) {
      message = "solver_options: " + ceres_error;
    }
  }
  if (message.empty()) return true;
  if (error != nullptr) *error = "TeamOptions." + message;
  return false;
}

Eigen::Matrix3d TeamResult::CrossCovariance(int a, int b) const {
  const int m = static_cast<int>(joint_covariance.rows()) / 3;
  if (!has_joint_covariance || a < 0 || b < 0 || a >= m || b >= m) {
    return Eigen::Matrix3d::Zero();
  }
  return joint_covariance.block<3, 3>(3 * a, 3 * b);
}

TeamResult EstimateTeam(const TeamProblem& problem,
                        const TeamOptions& options) {
  TeamResult result;
  result.status = CheckInput(problem, options);
  if (!result.status.ok()) return result;
  const int m = static_cast<int>(problem.robots.size());
  const int reference = options.reference;
  result.reference = reference;
  result.robots.resize(m);
  for (int r = 0; r < m; ++r) result.robots[r].id = problem.robots[r].id;

  // 2. Pairwise answers.
  auto start = std::chrono::steady_clock::now();
  const std::vector<internal::TeamPairRanges> groups =
      internal::GroupTeamPairs(problem);
  result.pairs.resize(groups.size());
  for (size_t p = 0; p < groups.size(); ++p) {
    TeamPairResult& pr = result.pairs[p];
    pr.robot_a = groups[p].robot_a;
    pr.robot_b = groups[p].robot_b;
    pr.num_ranges = static_cast<int>(groups[p].ranges.size());
    if (pr.num_ranges < options.min_pair_ranges) continue;
    const EstimationProblem pair =
        internal::PairProblem(problem, groups[p], options.min_pair_ranges);
    if (static_cast<int>(pair.measurements.size()) < 3) continue;
    const EstimateResult e = Estimate(pair, options.pairwise);
    pr.pairwise_ran = true;
    pr.pairwise_status = e.status;
    // The covariance of a solved pair: the pipeline's, or (by default, the
    // pipeline's switched off) from the compact two-robot joint problem.
    Eigen::Matrix3d covariance =
        e.minima.empty() ? Eigen::Matrix3d::Zero() : e.minima[0].covariance;
    bool usable =
        (e.status.ok() || e.status.code() == StatusCode::kAmbiguous) &&
        !e.minima.empty();
    if (usable && !e.minima[0].has_covariance) {
      usable = !options.pairwise.compute_covariance &&
               internal::PairFrameCovariance(problem, groups[p],
                                             e.minima[0].pose, &covariance);
    }
    if (!usable) {
      if (!e.minima.empty() && std::isfinite(e.minima[0].pose.x) &&
          std::isfinite(e.minima[0].pose.y) &&
          std::isfinite(e.minima[0].pose.theta)) {
        pr.weak = true;
        pr.relative = e.minima[0].pose;
        pr.covariance = kWeakPairVariance * Eigen::Matrix3d::Identity();
      }
      continue;
    }
    pr.solved = true;
    pr.relative = e.minima[0].pose;
    pr.covariance = covariance;
    pr.minima = e.minima;
  }
  result.stages.push_back({"pairwise", 0.0, Seconds(start)});

  // Robots connected to the reference through solved pairs.
  std::vector<bool> solved(result.pairs.size());
  for (size_t p = 0; p < result.pairs.size(); ++p) {
    solved[p] = result.pairs[p].solved || result.pairs[p].weak;
  }
  std::vector<bool> connected =
      internal::ConnectedRobots(m, reference, result.pairs, solved);

  // 3.-4. Cycles and the initial estimate.
  std::vector<bool> dropped(result.pairs.size(), false);
  std::vector<Pose2> frames;
  Status s =
      InitialFrames(problem, options, connected, dropped, &result, &frames);
  if (!s.ok()) {
    result.status = s;
    return result;
  }

  // 5. The joint problem; drop pairs that do not fit, one at a time.
  TeamJointSetup setup;
  setup.reference = reference;
  setup.active_robots = connected;
  auto set_ranges = [&]() {
    setup.active_ranges.assign(problem.ranges.size(), false);
    for (size_t p = 0; p < groups.size(); ++p) {
      if (dropped[p]) continue;
      if (!connected[groups[p].robot_a] || !connected[groups[p].robot_b]) {
        continue;
      }
      for (int i : groups[p].ranges) setup.active_ranges[i] = true;
    }
  };
  set_ranges();
  if (problem.estimate_range_bias) {
    setup.bias_of_range.assign(problem.ranges.size(), -1);
    // A pair with fewer than min_pair_ranges ranges gets no bias block (one
    // range and its bias trade exactly, which would make the joint problem
    // rank deficient): its bias is taken as 0 and reported not observable.
    for (size_t p = 0; p < groups.size(); ++p) {
      if (static_cast<int>(groups[p].ranges.size()) < options.min_pair_ranges) {
        continue;
      }
      for (int i : groups[p].ranges) {
        setup.bias_of_range[i] = static_cast<int>(p);
      }
    }
  }
  TeamState state = internal::InitialTeamState(problem, frames);
  bool any_answered = std::count(connected.begin(), connected.end(), true) > 1;
  if (any_answered) {
    for (size_t round = 0; round <= groups.size(); ++round) {
      start = std::chrono::steady_clock::now();
      s = internal::SolveTeamJoint(problem, setup, options.solver_options,
                                   &state, &result.iterations);
      result.stages.push_back({"joint", state.cost, Seconds(start)});
      if (!s.ok()) {
        result.status = s;
        return result;
      }
      if (options.pair_fit_probability == 0.0) break;
      int worst = -1;
      double worst_ratio = 1.0;
      for (size_t p = 0; p < groups.size(); ++p) {
        TeamPairResult& pr = result.pairs[p];
        if (dropped[p] || !connected[pr.robot_a] || !connected[pr.robot_b]) {
          continue;
        }
        pr.joint_cost =
            internal::TeamRangeCost(problem, setup, groups[p].ranges, state);
        pr.fit_bound = 0.5 * ChiSquareQuantile(options.pair_fit_probability,
                                               pr.num_ranges);
        const double ratio = pr.joint_cost / pr.fit_bound;
        if (ratio <= worst_ratio) continue;
        // Only when every robot stays connected without it.
        std::vector<bool> usable(result.pairs.size());
        for (size_t q = 0; q < usable.size(); ++q) {
          usable[q] = (result.pairs[q].solved || result.pairs[q].weak) &&
                      !dropped[q] && q != p;
        }
        const std::vector<bool> still =
            internal::ConnectedRobots(m, reference, result.pairs, usable);
        if (still != connected) continue;
        worst = static_cast<int>(p);
        worst_ratio = ratio;
      }
      if (worst < 0) break;
      dropped[worst] = true;
      result.pairs[worst].dropped = true;
      set_ranges();
      s = InitialFrames(problem, options, connected, dropped, &result, &frames);
      if (!s.ok()) {
        result.status = s;
        return result;
      }
      state = internal::InitialTeamState(problem, frames);
    }
  }
  // 5a. Robots that no chain of pairs connects (e.g. a few ranges to each
  // of several robots): the frame of each by the two-robot pipeline on a
  // range-only problem against the connected robots' nodes at the joint
  // optimum, the robot with the most such ranges first; it joins the joint
  // problem, which is solved again. Its other minima are ambiguity starts.
  std::vector<std::vector<Pose2>> seeds(m);
  {
    start = std::chrono::steady_clock::now();
    std::vector<bool> usable_range(problem.ranges.size(), false);
    for (size_t p = 0; p < groups.size(); ++p) {
      if (dropped[p]) continue;
      for (int i : groups[p].ranges) usable_range[i] = true;
    }
    std::vector<bool> tried(m, false);
    bool ran = false;
    for (;;) {
      int best = -1;
      EstimationProblem best_problem;
      for (int r = 0; r < m; ++r) {
        if (connected[r] || tried[r]) continue;
        EstimationProblem candidate = internal::MultilaterationProblem(
            problem, state, r, connected, usable_range);
        if (static_cast<int>(candidate.measurements.size()) <
                options.min_pair_ranges ||
            (best >= 0 && candidate.measurements.size() <=
                              best_problem.measurements.size())) {
          continue;
        }
        best = r;
        best_problem = std::move(candidate);
      }
      if (best < 0) break;
      ran = tried[best] = true;
      const EstimateResult e = Estimate(best_problem, options.pairwise);
      if (e.minima.empty() || !std::isfinite(e.minima[0].pose.x) ||
          !std::isfinite(e.minima[0].pose.y) ||
          !std::isfinite(e.minima[0].pose.theta)) {
        continue;
      }
      const Pose2& f = e.minima[0].pose;
      state.frames[best] = {f.x, f.y, WrapAngle(f.theta)};
      for (size_t k = 1; k < e.minima.size(); ++k) {
        seeds[best].push_back(e.minima[k].pose);
      }
      connected[best] = true;
      setup.active_robots = connected;
      set_ranges();
      s = internal::SolveTeamJoint(problem, setup, options.solver_options,
                                   &state, &result.iterations);
      if (!s.ok()) {
        result.status = s;
        return result;
      }
      any_answered = true;
    }
    if (ran) {
      result.stages.push_back({"multilateration", state.cost, Seconds(start)});
    }
  }

  // 5b. Robots anchored only by weak pairs (unobservable pairwise answers):
  // the joint problem again from other starts for each: every pair's pose
  // and eight headings about its mean position; the best optimum is kept.
  std::vector<bool> firm_pairs(result.pairs.size());
  for (size_t p = 0; p < result.pairs.size(); ++p) {
    firm_pairs[p] = result.pairs[p].solved && !dropped[p];
  }
  const std::vector<bool> firm =
      internal::ConnectedRobots(m, reference, result.pairs, firm_pairs);
  struct Trial {
    int robot = 0;  // the robot restarted; -1: every weak robot
    TeamState state;
  };
  std::vector<Trial> trials;
  auto try_start = [&](int r, const Pose2& frame, const TeamState& from) {
    Trial t{r, from};
    t.state.frames[r] = {frame.x, frame.y, WrapAngle(frame.theta)};
    if (internal::SolveTeamJoint(problem, setup, options.solver_options,
                                 &t.state, &result.iterations)
            .ok()) {
      trials.push_back(std::move(t));
    }
  };
  if (any_answered) {
    start = std::chrono::steady_clock::now();
    bool searched = false;
    for (int r = 0; r < m; ++r) {
      if (r == reference || !connected[r] || firm[r]) continue;
      searched = true;
      const TeamState base = state;
      for (size_t p = 0; p < result.pairs.size(); ++p) {
        const TeamPairResult& pr = result.pairs[p];
        if (!(pr.solved || pr.weak) || dropped[p]) continue;
        if (pr.robot_a != r && pr.robot_b != r) continue;
        const int other = pr.robot_a == r ? pr.robot_b : pr.robot_a;
        if (!connected[other]) continue;
        try_start(r,
                  pr.robot_b == r
                      ? FrameOf(base, other).Compose(pr.relative)
                      : FrameOf(base, other).Compose(pr.relative.Inverse()),
                  base);
      }
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (const auto& x : base.poses[r]) mean += Eigen::Vector2d(x[0], x[1]);
      mean /= static_cast<double>(base.poses[r].size());
      const Pose2 f = FrameOf(base, r);
      const Eigen::Vector2d c = f.Transform(mean);
      for (int j = 1; j < 8; ++j) {
        Pose2 g;
        g.theta = f.theta + j * M_PI / 4.0;
        const Eigen::Vector2d t = c - RotationMatrix(g.theta) * mean;
        g.x = t.x();
        g.y = t.y();
        try_start(r, g, base);
      }
      for (const Trial& t : trials) {
        if (t.state.cost < state.cost - 1e-9 * (1.0 + state.cost)) {
          state = t.state;
        }
      }
    }
    // All weak robots at once from seeded random starts.
    if (searched && options.weak_restarts > 0) {
      std::mt19937_64 rng(20261218);
      std::uniform_real_distribution<double> unit(-1.0, 1.0);
      Eigen::Vector2d center = Eigen::Vector2d::Zero();
      int count = 0;
      double sum_sq = 0.0;
      int ranges = 0;
      for (int r = 0; r < m; ++r) {
        if (!(r == reference || (connected[r] && firm[r]))) continue;
        const Pose2 f = FrameOf(state, r);
        for (const auto& x : state.poses[r]) {
          center += f.Transform(Eigen::Vector2d(x[0], x[1]));
          ++count;
        }
      }
      center /= std::max(1, count);
      for (size_t i = 0; i < problem.ranges.size(); ++i) {
        if (!setup.active_ranges[i]) continue;
        sum_sq += problem.ranges[i].range * problem.ranges[i].range;
        ++ranges;
      }
      const double spread = 1.5 * std::sqrt(sum_sq / std::max(1, ranges));
      const TeamState base = state;
      for (int k = 0; k < options.weak_restarts; ++k) {
        Trial t{-1, base};
        for (int r = 0; r < m; ++r) {
          if (r == reference || !connected[r] || firm[r]) continue;
          Eigen::Vector2d mean = Eigen::Vector2d::Zero();
          for (const auto& x : base.poses[r]) {
            mean += Eigen::Vector2d(x[0], x[1]);
          }
          mean /= static_cast<double>(base.poses[r].size());
          const double theta = M_PI * unit(rng);
          const Eigen::Vector2d c =
              center + spread * Eigen::Vector2d(unit(rng), unit(rng));
          const Eigen::Vector2d tr = c - RotationMatrix(theta) * mean;
          t.state.frames[r] = {tr.x(), tr.y(), theta};
        }
        if (internal::SolveTeamJoint(problem, setup, options.solver_options,
                                     &t.state, &result.iterations)
                .ok()) {
          if (t.state.cost < state.cost - 1e-9 * (1.0 + state.cost)) {
            state = t.state;
          }
          trials.push_back(std::move(t));
        }
      }
    }
    if (searched) result.stages.push_back({"restarts", 0.0, Seconds(start)});
  }
  result.cost = state.cost;

  // 7. Covariance (before the ambiguity check, which needs it).
  start = std::chrono::steady_clock::now();
  Eigen::MatrixXd joint = Eigen::MatrixXd::Zero(3 * m, 3 * m);
  bool have_covariance = false;
  std::vector<double> bias_variances;
  if (options.compute_covariance && any_answered) {
    have_covariance = internal::TeamFrameCovariance(
        problem, setup, state, &joint,
        problem.estimate_range_bias ? &bias_variances : nullptr);
    result.has_joint_covariance = have_covariance;
    if (have_covariance) result.joint_covariance = joint;
    result.stages.push_back({"covariance", 0.0, Seconds(start)});
  }
  if (problem.estimate_range_bias && any_answered) {
    ReportBiases(problem, options, groups, setup, state,
                 have_covariance ? &bias_variances : nullptr, &result);
  }

  // 6. Ambiguity: the other minima of the pairwise answers as starts of the
  // joint problem, and the restarts above; distinct optima within the
  // likelihood-ratio bound are reported.
  std::vector<std::vector<TeamMinimum>> alternatives(m);
  if (options.ambiguity_probability > 0.0 && any_answered) {
    start = std::chrono::steady_clock::now();
    const double ambiguity_bound =
        ChiSquareQuantile(options.ambiguity_probability, 3);
    const double same_answer =
        ChiSquareQuantile(TwoSidedNormalProbability(3.0), 3);
    for (size_t p = 0; p < result.pairs.size(); ++p) {
      const TeamPairResult& pr = result.pairs[p];
      if (!pr.solved || dropped[p] || pr.minima.size() < 2) continue;
      for (int side = 0; side < 2; ++side) {
        const int r = side == 0 ? pr.robot_b : pr.robot_a;
        const int other = side == 0 ? pr.robot_a : pr.robot_b;
        if (r == reference || !connected[r]) continue;
        for (size_t k = 1; k < pr.minima.size(); ++k) {
          const Pose2 rel = pr.minima[k].pose;
          try_start(r,
                    side == 0 ? FrameOf(state, other).Compose(rel)
                              : FrameOf(state, other).Compose(rel.Inverse()),
                    state);
        }
      }
    }
    for (int r = 0; r < m; ++r) {
      for (const Pose2& seed : seeds[r]) try_start(r, seed, state);
    }
    for (const Trial& trial : trials) {
      if (2.0 * (trial.state.cost - state.cost) >= ambiguity_bound) continue;
      for (int r = 0; r < m; ++r) {
        if (trial.robot >= 0 ? r != trial.robot
                             : (r == reference || !connected[r] || firm[r])) {
          continue;
        }
        const Pose2 f = FrameOf(trial.state, r);
        // The same answer as the best, or as one already found?
        auto same = [&](const Pose2& g, const Eigen::Matrix3d& cov) {
          Eigen::Vector3d d(f.x - g.x, f.y - g.y, WrapAngle(f.theta - g.theta));
          Eigen::Matrix3d c = cov + 1e-12 * Eigen::Matrix3d::Identity();
          return d.dot(c.ldlt().solve(d)) < same_answer;
        };
        const Eigen::Matrix3d best_cov =
            have_covariance
                ? Eigen::Matrix3d(joint.block<3, 3>(3 * r, 3 * r))
                : Eigen::Matrix3d(1e-6 * Eigen::Matrix3d::Identity());
        if (same(FrameOf(state, r), best_cov)) continue;
        bool duplicate = false;
        for (const TeamMinimum& a : alternatives[r]) {
          if (same(a.frame, a.has_covariance ? a.covariance : best_cov)) {
            duplicate = true;
          }
        }
        if (duplicate) continue;
        TeamMinimum alt;
        alt.frame = f;
        alt.cost = trial.state.cost;
        Eigen::MatrixXd trial_joint;
        if (options.compute_covariance &&
            internal::TeamFrameCovariance(problem, setup, trial.state,
                                          &trial_joint)) {
          alt.has_covariance = true;
          alt.covariance = trial_joint.block<3, 3>(3 * r, 3 * r);
        }
        alternatives[r].push_back(alt);
      }
    }
    result.stages.push_back({"ambiguity", 0.0, Seconds(start)});
  }

  // Per-robot answers.
  bool any_unobservable = false, any_ambiguous = false;
  for (int r = 0; r < m; ++r) {
    TeamRobotResult& out = result.robots[r];
    double sum_sq = 0.0;
    for (size_t i = 0; i < problem.ranges.size(); ++i) {
      const TeamRange& range = problem.ranges[i];
      if (!setup.active_ranges[i]) continue;
      if (range.robot_a != r && range.robot_b != r) continue;
      ++out.num_ranges;
      sum_sq += range.range * range.range;
    }
    if (r == reference) {
      out.status = Status::Ok();
      out.has_covariance = true;
      TeamMinimum self;
      self.has_covariance = true;
      out.minima.push_back(self);
      out.poses.clear();
      for (const auto& p : state.poses[r])
        out.poses.push_back({p[0], p[1], p[2]});
      continue;
    }
    if (!connected[r]) {
      out.status = Status::Unobservable(
          "robot '" + out.id + "' is not connected to the reference '" +
          problem.robots[reference].id +
          "' by a chain of pairs with at least " +
          std::to_string(options.min_pair_ranges) +
          " ranges each for which the two-robot pipeline finds a pose, nor "
          "has it that many ranges to the robots that are; give it more "
          "ranges to the other robots, and move it between them");
      any_unobservable = true;
      continue;
    }
    out.frame = FrameOf(state, r);
    for (const auto& p : state.poses[r])
      out.poses.push_back({p[0], p[1], p[2]});
    TeamMinimum best;
    best.frame = out.frame;
    best.cost = state.cost;
    if (have_covariance) {
      out.has_covariance = best.has_covariance = true;
      out.covariance = best.covariance = joint.block<3, 3>(3 * r, 3 * r);
    }
    out.minima.push_back(best);
    std::sort(alternatives[r].begin(), alternatives[r].end(),
              [](const TeamMinimum& x, const TeamMinimum& y) {
                return x.cost < y.cost;
              });
    for (const TeamMinimum& a : alternatives[r]) out.minima.push_back(a);
    if (options.compute_covariance && !have_covariance) {
      out.status = Status::Unobservable(
          "the joint problem's Jacobian is rank deficient: some frame is not "
          "determined by the ranges");
      any_unobservable = true;
      continue;
    }
    if (have_covariance) {
      const double L =
          out.num_ranges > 0 ? std::sqrt(sum_sq / out.num_ranges) : 1.0;
      Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
      D(0, 0) = D(1, 1) = 1.0 / L;
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(D * out.covariance *
                                                         D);
      const double widest = std::sqrt(std::max(0.0, eig.eigenvalues()(2)));
      if (!(widest <= options.max_standard_deviation)) {
        out.lost_direction = eig.eigenvectors().col(2);
        std::ostringstream msg;
        msg << "robot '" << out.id << "': standard deviation " << widest
            << " (translation in units of the RMS range " << L
            << " m, heading in rad) along (" << out.lost_direction.transpose()
            << ") exceeds max_standard_deviation "
            << options.max_standard_deviation;
        out.status = Status::Unobservable(msg.str());
        any_unobservable = true;
        continue;
      }
    }
    if (out.minima.size() > 1) {
      out.status = Status::Ambiguous(
          "robot '" + out.id + "': " + std::to_string(out.minima.size()) +
          " frames explain the ranges almost equally well (see minima)");
      any_ambiguous = true;
    } else {
      out.status = Status::Ok();
    }
  }
  if (any_unobservable) {
    result.status = Status::Unobservable(
        "some robots' frames are not determined (see their status); the "
        "others are answered");
  } else if (any_ambiguous) {
    result.status = Status::Ambiguous(
        "some robots' frames are ambiguous (see their minima)");
  } else {
    result.status = Status::Ok();
  }
  return result;
}

namespace internal {

std::vector<double> BiasMotionInflation(const TeamProblem& problem,
                                        const TeamJointSetup& setup,
                                        const TeamState& state) {
  const int m = static_cast<int>(problem.robots.size());
  std::vector<int> frame_column(m, -1);
  int columns = 0;
  for (int r = 0; r < m; ++r) {
    if (setup.active_robots[r] && r != setup.reference) {
      frame_column[r] = columns;
      columns += 3;
    }
  }
  std::vector<int> bias_column(state.biases.size(), -1);
  std::vector<int> rows;
  for (size_t i = 0; i < problem.ranges.size(); ++i) {
    if (!setup.active_ranges[i]) continue;
    rows.push_back(static_cast<int>(i));
    const int b = setup.bias_of_range.empty() ? -1 : setup.bias_of_range[i];
    if (b >= 0 && bias_column[b] < 0) bias_column[b] = columns++;
  }
  Eigen::MatrixXd jacobian = Eigen::MatrixXd::Zero(rows.size(), columns);
  for (size_t row = 0; row < rows.size(); ++row) {
    const TeamRange& r = problem.ranges[rows[row]];
    const int b =
        setup.bias_of_range.empty() ? -1 : setup.bias_of_range[rows[row]];
    ceres::CostFunction* raw = nullptr;
    // Checked by the input checks: finite ranges, sigmas and antennas.
    CHECK(TeamRangeResidual::Create(r.range, r.sigma, r.antenna_a, r.antenna_b,
                                    b >= 0, &raw)
              .ok());
    const std::unique_ptr<ceres::CostFunction> cost(raw);
    double bias = b >= 0 ? state.biases[b] : 0.0;
    const double* parameters[5] = {
        state.frames[r.robot_a].data(), state.poses[r.robot_a][r.node_a].data(),
        state.frames[r.robot_b].data(), state.poses[r.robot_b][r.node_b].data(),
        &bias};
    double d_frame_a[3], d_pose_a[3], d_frame_b[3], d_pose_b[3], d_bias[1];
    double* jacobians[5] = {d_frame_a, d_pose_a, d_frame_b, d_pose_b, d_bias};
    double residual = 0.0;
    CHECK(cost->Evaluate(parameters, &residual, jacobians));
    for (int side = 0; side < 2; ++side) {
      const int robot = side == 0 ? r.robot_a : r.robot_b;
      if (frame_column[robot] < 0) continue;
      const double* d = side == 0 ? d_frame_a : d_frame_b;
      for (int k = 0; k < 3; ++k) jacobian(row, frame_column[robot] + k) = d[k];
    }
    if (b >= 0) jacobian(row, bias_column[b]) = d_bias[0];
  }
  std::vector<double> inflation(state.biases.size(), NAN);
  for (size_t b = 0; b < bias_column.size(); ++b) {
    const int col = bias_column[b];
    if (col < 0) continue;
    const Eigen::VectorXd c = jacobian.col(col);
    Eigen::MatrixXd others(jacobian.rows(), columns - 1);
    others << jacobian.leftCols(col), jacobian.rightCols(columns - 1 - col);
    double residual = c.squaredNorm();
    if (others.cols() > 0) {
      // Rank-revealing: frames the ranges do not determine (e.g. the heading
      // of a robot with one antenna that never moves) add nothing to P.
      const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> qr(others);
      residual = (c - others * qr.solve(c)).squaredNorm();
    }
    inflation[b] = residual <= 1e-12 * c.squaredNorm()
                       ? static_cast<double>(INFINITY)
                       : c.squaredNorm() / residual;
  }
  return inflation;
}

void JudgeBiasSeparability(const std::string& pair, double max_inflation,
                           TeamRangeBias* bias) {
  const bool has_variance = std::isfinite(bias->sigma);
  std::ostringstream msg;
  msg.precision(3);
  if (!(bias->motion_inflation <= max_inflation)) {
    bias->observable = false;
    msg << pair << ": not separable from the geometry in this motion (";
    if (std::isinf(bias->motion_inflation)) {
      msg << "a bias and a shift of the frames explain the ranges exactly "
             "alike";
    } else {
      msg << "with the odometry exact its variance would still be "
          << bias->motion_inflation
          << " times its variance with the frames known, above "
             "max_bias_variance_inflation "
          << max_inflation;
    }
    if (has_variance) {
      msg << "; sigma " << bias->sigma << " m";
    } else {
      msg << "; no sigma: the joint problem is rank deficient";
    }
    msg << "): the ranges change as the distance along one line of sight "
           "does, so a bias and a shift of the frames explain them alike; "
           "move the robots over a wider span of distances and directions";
    bias->message = msg.str();
  } else if (!has_variance) {
    bias->observable = false;
    bias->message = pair +
                    ": no covariance (the joint problem is rank deficient or "
                    "the covariance was not computed)";
  }
}

}  // namespace internal
}  // namespace rangepose
