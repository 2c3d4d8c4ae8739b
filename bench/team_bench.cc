// Timings of EstimateTeam and of a plain multi-start Ceres baseline on
// simulated teams (rangepose::sim::SimulateTeam): 20 ranges per pair (one
// per node time), wheel odometry.
//   rangepose_team_bench --benchmark_filter=BM_Team
#include <benchmark/benchmark.h>
#include <ceres/autodiff_cost_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <array>
#include <cmath>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "rangepose/solvers/team_estimator.h"
#include "rangepose/testing/team_simulation.h"

namespace {

constexpr int kInstances = 8;

const std::vector<rangepose::sim::TeamSimulation>& Pool(int robots) {
  static std::map<int, std::vector<rangepose::sim::TeamSimulation>> pools;
  auto it = pools.find(robots);
  if (it != pools.end()) return it->second;
  std::vector<rangepose::sim::TeamSimulation>& pool = pools[robots];
  for (int i = 0; i < kInstances; ++i) {
    rangepose::sim::TeamSimulationOptions options;
    options.num_robots = robots;
    options.num_nodes = 20;
    std::mt19937_64 rng(9000 + 31 * robots + i);
    rangepose::sim::TeamSimulation s;
    if (!rangepose::sim::SimulateTeam(options, &rng, &s).ok()) std::abort();
    pool.push_back(std::move(s));
  }
  return pool;
}

void BM_TeamEstimate(benchmark::State& state) {
  const int robots = static_cast<int>(state.range(0));
  const auto& pool = Pool(robots);
  size_t i = 0;
  int ok = 0, runs = 0;
  std::map<std::string, double> stage_seconds;
  for (auto _ : state) {
    const rangepose::TeamResult r =
        rangepose::EstimateTeam(pool[i++ % pool.size()].problem);
    benchmark::DoNotOptimize(r.cost);
    ok += r.status.ok();
    ++runs;
    for (const rangepose::TeamStage& s : r.stages) {
      stage_seconds[s.name] += s.seconds;
    }
  }
  // Mean milliseconds per call in each stage.
  for (const auto& [name, seconds] : stage_seconds) {
    state.counters[name + "_ms"] = 1e3 * seconds / runs;
  }
  state.counters["ranges"] = static_cast<double>(pool[0].problem.ranges.size());
  state.counters["ok_rate"] = static_cast<double>(ok) / runs;
}
BENCHMARK(BM_TeamEstimate)
    ->ArgName("robots")
    ->Arg(3)
    ->Arg(5)
    ->Arg(10)
    ->Unit(benchmark::kMillisecond);

// The joint problem as a user without rangepose would write it.
struct Range {
  double z, sigma;
  template <typename T>
  bool operator()(const T* fa, const T* xa, const T* fb, const T* xb,
                  T* r) const {
    using std::cos;
    using std::sin;
    using std::sqrt;
    const T ax = fa[0] + cos(fa[2]) * xa[0] - sin(fa[2]) * xa[1];
    const T ay = fa[1] + sin(fa[2]) * xa[0] + cos(fa[2]) * xa[1];
    const T bx = fb[0] + cos(fb[2]) * xb[0] - sin(fb[2]) * xb[1];
    const T by = fb[1] + sin(fb[2]) * xb[0] + cos(fb[2]) * xb[1];
    r[0] =
        (sqrt((ax - bx) * (ax - bx) + (ay - by) * (ay - by) + T(1e-30)) - z) /
        sigma;
    return true;
  }
};

struct Odometry {
  rangepose::Pose2 d;
  Eigen::Matrix3d w;
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    using std::atan2;
    using std::cos;
    using std::sin;
    const T dx = b[0] - a[0], dy = b[1] - a[1];
    const T e0 = cos(a[2]) * dx + sin(a[2]) * dy - d.x;
    const T e1 = -sin(a[2]) * dx + cos(a[2]) * dy - d.y;
    T e2 = b[2] - a[2] - d.theta;
    e2 = atan2(sin(e2), cos(e2));
    for (int i = 0; i < 3; ++i)
      r[i] = w(i, 0) * e0 + w(i, 1) * e1 + w(i, 2) * e2;
    return true;
  }
};

// Solves from frames `start` (robot 0's at the identity); the final cost.
double SolveBaseline(const rangepose::TeamProblem& team,
                     const std::vector<std::array<double, 3>>& start) {
  std::vector<std::array<double, 3>> frames = start;
  std::vector<std::vector<std::array<double, 3>>> poses;
  ceres::Problem problem;
  for (size_t r = 0; r < team.robots.size(); ++r) {
    const rangepose::OdometryChain& chain = team.robots[r].odometry;
    poses.emplace_back();
    for (const rangepose::Pose2& p : chain.poses) {
      poses.back().push_back({p.x, p.y, p.theta});
    }
  }
  for (size_t r = 0; r < team.robots.size(); ++r) {
    const rangepose::OdometryChain& chain = team.robots[r].odometry;
    problem.AddParameterBlock(frames[r].data(), 3);
    problem.AddParameterBlock(poses[r][0].data(), 3);
    problem.SetParameterBlockConstant(poses[r][0].data());
    for (size_t k = 1; k < chain.poses.size(); ++k) {
      Odometry f;
      f.d = chain.poses[k - 1].Inverse().Compose(chain.poses[k]);
      const Eigen::Matrix3d L =
          chain.increment_covariances[k - 1].llt().matrixL();
      f.w = L.inverse();
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<Odometry, 3, 3, 3>(new Odometry(f)),
          nullptr, poses[r][k - 1].data(), poses[r][k].data());
    }
  }
  problem.SetParameterBlockConstant(frames[0].data());
  for (const rangepose::TeamRange& g : team.ranges) {
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<Range, 1, 3, 3, 3, 3>(
            new Range{g.range, g.sigma}),
        nullptr, frames[g.robot_a].data(), poses[g.robot_a][g.node_a].data(),
        frames[g.robot_b].data(), poses[g.robot_b][g.node_b].data());
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.max_num_iterations = 200;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  return summary.final_cost;
}

// One random start per iteration (frames uniform over 12 m x 12 m, all
// headings; every fourth start the identity). optimum_rate: the share of
// starts that reach the best cost known for the instance (the best of the
// team estimator and 30 extra random starts, within 1e-6 relative);
// team_rate: the same share for EstimateTeam on the same instances.
void BM_TeamMultiStartBaseline(benchmark::State& state) {
  const int robots = static_cast<int>(state.range(0));
  const auto& pool = Pool(robots);
  std::vector<double> best(pool.size());
  int team_hits = 0;
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> position(-6.0, 6.0);
  std::uniform_real_distribution<double> heading(-M_PI, M_PI);
  auto random_start = [&](bool identity) {
    std::vector<std::array<double, 3>> f(robots, {0.0, 0.0, 0.0});
    if (identity) return f;
    for (int r = 1; r < robots; ++r) {
      f[r] = {position(rng), position(rng), heading(rng)};
    }
    return f;
  };
  std::vector<double> team_costs(pool.size());
  for (size_t i = 0; i < pool.size(); ++i) {
    team_costs[i] = rangepose::EstimateTeam(pool[i].problem).cost;
    best[i] = team_costs[i];
    for (int k = 0; k < 30; ++k) {
      best[i] = std::min(best[i],
                         SolveBaseline(pool[i].problem, random_start(false)));
    }
  }
  for (size_t i = 0; i < pool.size(); ++i) {
    team_hits += team_costs[i] <= best[i] + 1e-6 * (1.0 + best[i]);
  }
  size_t i = 0;
  int hits = 0, runs = 0;
  for (auto _ : state) {
    const size_t k = i++ % pool.size();
    const double cost =
        SolveBaseline(pool[k].problem, random_start(runs % 4 == 0));
    hits += cost <= best[k] + 1e-6 * (1.0 + best[k]);
    ++runs;
  }
  state.counters["optimum_rate"] = static_cast<double>(hits) / runs;
  state.counters["team_rate"] = static_cast<double>(team_hits) / pool.size();
}
BENCHMARK(BM_TeamMultiStartBaseline)
    ->ArgName("robots")
    ->Arg(5)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
