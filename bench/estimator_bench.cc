// Timings of the whole rangepose::Estimate pipeline (SD-WLS, the odometry
// second pass, Ceres refinement, covariance) and of what a user would do
// without rangepose: plain Ceres from a grid of initial guesses, keeping the
// lowest final cost.
//
// Without odometry the instances follow the seed paper's simulation (Trawny &
// Roumeliotis, ICRA 2010, Sec. V; rangepose/testing/instances.h):
// sigma = 0.05 m, robot-to-robot distances 1-2 m, displacements 3-6 m between
// measurements. With odometry they come from rangepose::sim
// (rangepose/testing/two_robot_simulation.h, the paper's Sec. VI: wheel
// odometry, a range every 3 s). Each pool
// of instances is generated once per process (outside the timed loops); each
// iteration takes the pool's next instance, continuing across runs and
// repetitions.
//
// Counters:
//   ok_rate               fraction of timed runs with status ok (MultiStart:
//                         with at least one usable Ceres solution).
//   converged_rate        Estimate only: fraction of runs whose kept Ceres
//                         refinement ended with CONVERGENCE or USER_SUCCESS
//                         (the estimator's own stopping rule), not, e.g., at
//                         max_num_iterations.
//   position_error_m, heading_error_rad
//                         Estimate only: mean errors from the truth over the
//                         runs with status ok;
//   gross_error_rate      the fraction of those off by more than 1 m or
//                         0.5 rad (a wrong minimum rather than noise).
//   ceres_iterations      Estimate only: mean Ceres iterations of the kept
//                         refinement (EstimateResult::iterations, which
//                         counts iteration 0).
//   <stage>_ms            Estimate only: mean time of each stage of
//                         EstimateResult::stages (sdwls, sdwls_relinearized,
//                         refine; refine includes the covariance).
//   global_rate           fraction of the pool's instances on which the timed
//                         method reaches the instance's global optimum;
//   estimate_global_rate  the same for rangepose::Estimate (MultiStart only).
// The global optimum of an instance is the lowest WLS cost (5), evaluated here
// independently of both methods, over the final poses of every start of the
// 12 x 12, 4 x 4 and 2 x 2 multi-start grids and of Estimate. A method
// reaches it when its cost is within 1e-9 relative (+ 1e-12 absolute) and its
// pose within 1e-6 (m + rad). The rates are computed once per pool (500
// instances for N = 5), outside the timed loops.
#include <benchmark/benchmark.h>
#include <ceres/ceres.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"
#include "rangepose/cost_functions/range_residual.h"
#include "rangepose/solvers/estimator.h"
#include "rangepose/testing/instances.h"
#include "rangepose/testing/two_robot_simulation.h"

namespace rangepose {
namespace {

constexpr double kSigma = 0.05;  // m, the paper's range noise (Sec. VI).

// ---------------------------------------------------------------------------
// Instance pools.

// Problems and their true relative poses.
struct Pool {
  std::vector<EstimationProblem> problems;
  std::vector<Pose2> truths;
};

int NoOdometryPoolSize(int n) {
  if (n <= 5) return 500;  // also the pool of the global-optimum rates
  return n <= 50 ? 16 : 8;
}

const Pool& GetNoOdometryPool(int n) {
  static std::map<int, Pool> pools;
  auto it = pools.find(n);
  if (it != pools.end()) return it->second;
  Pool& pool = pools[n];
  for (int k = 0; k < NoOdometryPoolSize(n); ++k) {
    testing::InstanceOptions options;
    options.num_measurements = n;
    options.sigma = kSigma;
    const testing::Instance inst =
        testing::GenerateInstance(options, 7000 + 97 * n + k);
    EstimationProblem problem;
    problem.measurements = inst.measurements;
    pool.problems.push_back(std::move(problem));
    pool.truths.push_back(inst.truth);
  }
  return pool;
}

int OdometryPoolSize(int n) {
  if (n <= 10) return 16;
  if (n <= 100) return 8;
  return 4;
}

// The simulator's defaults (the seed paper's Sec. VI: two differential-drive
// robots in a 4 m x 5 m area, 10 Hz wheel odometry with 8 mm/s noise, a range
// every 3 s with sigma = 0.05 m) with N measurements.
const Pool& GetOdometryPool(int n) {
  static std::map<int, Pool> pools;
  auto it = pools.find(n);
  if (it != pools.end()) return it->second;
  Pool& pool = pools[n];
  sim::TwoRobotSimulationOptions options;
  options.num_measurements = n;
  options.range_sigma = kSigma;
  options.record_trajectories = false;
  for (int k = 0; k < OdometryPoolSize(n); ++k) {
    std::mt19937_64 rng(9000 + 131 * n + k);
    sim::TwoRobotSimulation simulation;
    const Status status = sim::SimulateTwoRobots(options, &rng, &simulation);
    if (!status.ok()) {
      std::fprintf(stderr, "SimulateTwoRobots: %s\n",
                   status.ToString().c_str());
      std::abort();
    }
    pool.problems.push_back(std::move(simulation.problem));
    pool.truths.push_back(simulation.relative_pose);
  }
  return pool;
}
// ---------------------------------------------------------------------------
// The multi-start Ceres baseline.

// The WLS cost (5), 1/2 sum ((|p + C v_i - u_i| - z_i) / sigma_i)^2, written
// independently of the library's residuals.
double WlsCost(const std::vector<RangeMeasurement>& ms, const Pose2& pose) {
  const Eigen::Matrix2d C = RotationMatrix(pose.theta);
  double cost = 0.0;
  for (const RangeMeasurement& m : ms) {
    const double e =
        ((pose.translation() + C * m.v - m.u).norm() - m.range) / m.sigma;
    cost += 0.5 * e * e;
  }
  return cost;
}

struct GridResult {
  Pose2 best;
  double best_cost = 0.0;
  bool found = false;
  std::vector<Pose2> finals;  // every start's final pose (when requested)
};

// Plain Ceres on the relative pose block [x, y, theta] (no manifold, the
// heading is wrapped afterwards) from headings x bearings starts: heading
// theta_h = 2 pi h / H, translation p = u_0 - C v_0 + r_0 [cos b, sin b]
// with b = 2 pi j / B (the circle of poses consistent with the first range).
// One ceres::Problem per instance, re-solved from each start. The solver
// options are Estimate's defaults (DENSE_QR, tolerances 1e-12), so the
// baseline is not handicapped by looser stopping rules (Estimate adds its
// own, which stops once the relative pose has settled).
GridResult MultiStartCeres(const std::vector<RangeMeasurement>& ms,
                           int headings, int bearings, bool keep_finals) {
  double x[3] = {0.0, 0.0, 0.0};
  ceres::Problem problem;
  for (const RangeMeasurement& m : ms) {
    problem.AddResidualBlock(FixedPositionRangeResidual::Create(m), nullptr, x);
  }
  const ceres::Solver::Options options =
      EstimatorOptions::DefaultSolverOptions();
  const RangeMeasurement& first = ms.front();
  GridResult result;
  for (int h = 0; h < headings; ++h) {
    const double theta = 2.0 * M_PI * h / headings;
    const Eigen::Vector2d center = first.u - RotationMatrix(theta) * first.v;
    for (int j = 0; j < bearings; ++j) {
      const double b = 2.0 * M_PI * j / bearings;
      x[0] = center.x() + first.range * std::cos(b);
      x[1] = center.y() + first.range * std::sin(b);
      x[2] = theta;
      ceres::Solver::Summary summary;
      ceres::Solve(options, &problem, &summary);
      if (!summary.IsSolutionUsable()) continue;
      const Pose2 pose{x[0], x[1], WrapAngle(x[2])};
      if (keep_finals) result.finals.push_back(pose);
      if (!result.found || summary.final_cost < result.best_cost) {
        result.found = true;
        result.best = pose;
        result.best_cost = summary.final_cost;
      }
    }
  }
  return result;
}

// The multi-start grids timed and rated: g headings x g bearings.
constexpr int kGrids[] = {12, 4, 2};

// The global optimum of each instance of a pool and which methods reach it.
struct GlobalRates {
  double estimate = 0.0;        // rangepose::Estimate
  std::map<int, double> grids;  // g -> rate of the g x g multi-start
};

bool Reaches(const std::vector<RangeMeasurement>& ms, const Pose2& pose,
             const Pose2& optimum, double optimal_cost) {
  const double cost = WlsCost(ms, pose);
  const double pose_error = testing::PositionError(pose, optimum) +
                            testing::HeadingError(pose, optimum);
  return cost <= optimal_cost * (1.0 + 1e-9) + 1e-12 && pose_error <= 1e-6;
}

const GlobalRates& GetGlobalRates(int n) {
  static std::map<int, GlobalRates> cache;
  auto it = cache.find(n);
  if (it != cache.end()) return it->second;
  const Pool& pool = GetNoOdometryPool(n);
  int estimate = 0;
  std::map<int, int> grid_hits;
  for (const EstimationProblem& problem : pool.problems) {
    const std::vector<RangeMeasurement>& ms = problem.measurements;
    const EstimateResult est = Estimate(problem);
    std::map<int, GridResult> grids;
    // Every final pose of every start is a candidate for the optimum.
    std::vector<Pose2> candidates;
    for (int g : kGrids) {
      const GridResult& r = grids[g] =
          MultiStartCeres(ms, g, g, /*keep_finals=*/true);
      candidates.insert(candidates.end(), r.finals.begin(), r.finals.end());
    }
    // Ambiguous answers carry a pose too: the best of the listed minima.
    const bool answered =
        est.status.ok() || est.status.code() == StatusCode::kAmbiguous;
    if (answered) candidates.push_back(est.pose);
    if (candidates.empty()) continue;
    Pose2 optimum = candidates.front();
    double optimal_cost = WlsCost(ms, optimum);
    for (const Pose2& c : candidates) {
      const double cost = WlsCost(ms, c);
      if (cost < optimal_cost) {
        optimal_cost = cost;
        optimum = c;
      }
    }
    if (answered && Reaches(ms, est.pose, optimum, optimal_cost)) {
      ++estimate;
    }
    for (const auto& [g, r] : grids) {
      if (r.found && Reaches(ms, r.best, optimum, optimal_cost)) ++grid_hits[g];
    }
  }
  const double count = static_cast<double>(pool.problems.size());
  GlobalRates& rates = cache[n];
  rates.estimate = estimate / count;
  for (int g : kGrids) rates.grids[g] = grid_hits[g] / count;
  return rates;
}

// The largest N whose pool also gets the global-optimum rates (the 12 x 12
// grid costs 144 Ceres solves per instance).
constexpr int kMaxGlobalRateN = 50;

// ---------------------------------------------------------------------------
// Benchmarks.

// The next instance of a pool to run. Kept across runs and repetitions, so
// benchmarks with a fixed number of iterations still cycle through the pool.
size_t& Cursor(const Pool& pool) {
  static std::map<const Pool*, size_t> cursors;
  return cursors[&pool];
}

// An estimate this far from the truth is a gross error (a wrong minimum, not
// noise: with sigma = 0.05 m the errors are ~0.01-0.3 m, ~0.01-0.2 rad).
constexpr double kGrossPositionError = 1.0;  // m
constexpr double kGrossHeadingError = 0.5;   // rad

// Sums of the runs' outcomes and stage times, reported as per-run averages.
class RunStats {
 public:
  void Add(const EstimateResult& result, const Pose2& truth) {
    if (result.status.ok()) {
      ok_ += 1.0;
      const double position = testing::PositionError(result.pose, truth);
      const double heading = testing::HeadingError(result.pose, truth);
      position_error_ += position;
      heading_error_ += heading;
      if (position > kGrossPositionError || heading > kGrossHeadingError) {
        gross_ += 1.0;
      }
    }
    iterations_ += result.iterations;
    // The estimator's own stopping rule ends Ceres with USER_SUCCESS.
    if (result.termination == ceres::CONVERGENCE ||
        result.termination == ceres::USER_SUCCESS) {
      converged_ += 1.0;
    }
    for (const EstimateStage& stage : result.stages) {
      stage_ms_[stage.name] += 1e3 * stage.seconds;
    }
  }
  // ok_rate, converged_rate, ceres_iterations and <stage>_ms (e.g. sdwls_ms,
  // sdwls_relinearized_ms, refine_ms; refine includes the covariance).
  void Report(benchmark::State& state) const {
    state.counters["ok_rate"] =
        benchmark::Counter(ok_, benchmark::Counter::kAvgIterations);
    // Means over the runs with status ok.
    const double runs_ok = std::max(ok_, 1.0);
    state.counters["position_error_m"] = position_error_ / runs_ok;
    state.counters["heading_error_rad"] = heading_error_ / runs_ok;
    state.counters["gross_error_rate"] = gross_ / runs_ok;
    state.counters["converged_rate"] =
        benchmark::Counter(converged_, benchmark::Counter::kAvgIterations);
    state.counters["ceres_iterations"] =
        benchmark::Counter(iterations_, benchmark::Counter::kAvgIterations);
    for (const auto& [name, ms] : stage_ms_) {
      state.counters[name + "_ms"] =
          benchmark::Counter(ms, benchmark::Counter::kAvgIterations);
    }
  }

 private:
  double ok_ = 0.0;
  double position_error_ = 0.0, heading_error_ = 0.0, gross_ = 0.0;
  double iterations_ = 0.0;  // of the kept refinement start
  double converged_ = 0.0;   // it ended with CONVERGENCE or USER_SUCCESS
  std::map<std::string, double> stage_ms_;
};

void BM_EstimateNoOdometry(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Pool& pool = GetNoOdometryPool(n);
  size_t& k = Cursor(pool);
  RunStats stats;
  for (auto _ : state) {
    EstimateResult result = Estimate(pool.problems[k]);
    benchmark::DoNotOptimize(result);
    stats.Add(result, pool.truths[k]);
    k = (k + 1) % pool.problems.size();
  }
  stats.Report(state);
  if (n <= kMaxGlobalRateN) {
    state.counters["global_rate"] = GetGlobalRates(n).estimate;
  }
}
BENCHMARK(BM_EstimateNoOdometry)
    ->Arg(5)
    ->Arg(50)
    ->Arg(500)
    ->Unit(benchmark::kMillisecond);

void BM_EstimateWithOdometry(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Pool& pool = GetOdometryPool(n);
  size_t& k = Cursor(pool);
  RunStats stats;
  for (auto _ : state) {
    EstimateResult result = Estimate(pool.problems[k]);
    benchmark::DoNotOptimize(result);
    stats.Add(result, pool.truths[k]);
    k = (k + 1) % pool.problems.size();
  }
  stats.Report(state);
}
BENCHMARK(BM_EstimateWithOdometry)
    ->Arg(7)
    ->Arg(100)
    ->Unit(benchmark::kMillisecond);
// Large N: a fixed, small number of iterations per repetition.
BENCHMARK(BM_EstimateWithOdometry)
    ->Arg(1000)
    ->Iterations(2)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EstimateWithOdometry)
    ->Arg(10000)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

void MultiStartBenchmark(benchmark::State& state, int grid) {
  const int n = static_cast<int>(state.range(0));
  const Pool& pool = GetNoOdometryPool(n);
  size_t& k = Cursor(pool);
  double found = 0.0;
  for (auto _ : state) {
    GridResult result =
        MultiStartCeres(pool.problems[k].measurements, grid, grid, false);
    benchmark::DoNotOptimize(result);
    if (result.found) found += 1.0;
    k = (k + 1) % pool.problems.size();
  }
  state.counters["ok_rate"] =
      benchmark::Counter(found, benchmark::Counter::kAvgIterations);
  const GlobalRates& rates = GetGlobalRates(n);
  state.counters["global_rate"] = rates.grids.at(grid);
  state.counters["estimate_global_rate"] = rates.estimate;
}

// 12 headings x 12 bearings = 144 Ceres solves per instance.
void BM_MultiStartCeresBaseline(benchmark::State& state) {
  MultiStartBenchmark(state, 12);
}
BENCHMARK(BM_MultiStartCeresBaseline)->Arg(5)->Unit(benchmark::kMillisecond);

// Cheaper grids (16 and 4 solves): the time / success-rate tradeoff.
void BM_MultiStartCeresBaseline4x4(benchmark::State& state) {
  MultiStartBenchmark(state, 4);
}
BENCHMARK(BM_MultiStartCeresBaseline4x4)->Arg(5)->Unit(benchmark::kMillisecond);

void BM_MultiStartCeresBaseline2x2(benchmark::State& state) {
  MultiStartBenchmark(state, 2);
}
BENCHMARK(BM_MultiStartCeresBaseline2x2)->Arg(5)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rangepose
