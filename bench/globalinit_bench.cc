// Timings of the SD-WLS solver (Trawny & Roumeliotis, ICRA 2010, Sec. IV),
// the linear 5-distance baseline, the floor set by a 28 x 28 real
// eigenvalue problem (the action matrix has 28 eigenvalues, Prop. 1), the
// three-range minimal solver and the outlier rejection stage (RANSAC over
// minimal solutions, Sec. V, footnote 2).
// Instances are generated outside the timed loop; each iteration takes the
// next of a few pre-generated ones so no single instance is cached.
#include <benchmark/benchmark.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "rangepose/globalinit/linear_five_distance.h"
#include "rangepose/globalinit/outlier_rejection.h"
#include "rangepose/globalinit/sdwls_solver.h"
#include "rangepose/globalinit/three_range_solver.h"
#include "rangepose/testing/instances.h"
#include "rangepose/testing/outlier_instances.h"

namespace rangepose {
namespace {

constexpr int kNumInstances = 8;

std::vector<testing::Instance> MakeInstances(int n, bool full_covariance,
                                             int count) {
  std::vector<testing::Instance> instances;
  for (int k = 0; k < count; ++k) {
    testing::InstanceOptions options;
    options.num_measurements = n;
    options.sigma = 0.05;  // the paper's experiment (Sec. VI).
    options.full_covariance = full_covariance;
    instances.push_back(testing::GenerateInstance(options, 1000 + k));
  }
  return instances;
}

// Fewer instances for the large N, to keep setup time and memory modest.
int InstanceCount(int n) { return n >= 10000 ? 2 : kNumInstances; }

void BM_SdWlsSolve(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const std::vector<testing::Instance> instances =
      MakeInstances(n, false, InstanceCount(n));
  size_t k = 0;
  double real_solutions = 0.0;
  for (auto _ : state) {
    SdWlsResult result = SolveSdWls(instances[k].measurements);
    benchmark::DoNotOptimize(result);
    if (!result.status.ok()) {
      state.SkipWithError(result.status.ToString().c_str());
      break;
    }
    real_solutions += result.num_real_solutions;
    k = (k + 1) % instances.size();
  }
  state.counters["real_solutions"] =
      benchmark::Counter(real_solutions, benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_SdWlsSolve)
    ->Arg(3)
    ->Arg(5)
    ->Arg(10)
    ->Arg(100)
    ->Arg(1000)
    ->Arg(100000)
    ->Unit(benchmark::kMicrosecond);

// Far field: positions uniform over +-M (M = 10 m) in each robot's frame,
// the robots D = ratio M apart (default 300), sigma = 0.05 m.
std::vector<std::vector<RangeMeasurement>> FarFieldInstances(
    int n, int count, double ratio = 300.0) {
  std::vector<std::vector<RangeMeasurement>> out;
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> box(-10.0, 10.0), angle(-M_PI, M_PI);
  std::normal_distribution<double> noise(0.0, 0.05);
  for (int k = 0; k < count; ++k) {
    const double bearing = angle(rng), theta = angle(rng);
    const double distance = 10.0 * ratio;
    const Pose2 truth{distance * std::cos(bearing),
                      distance * std::sin(bearing), theta};
    std::vector<RangeMeasurement> ms(n);
    for (RangeMeasurement& m : ms) {
      const double ux = box(rng), uy = box(rng), vx = box(rng), vy = box(rng);
      m.u = Eigen::Vector2d(ux, uy);
      m.v = Eigen::Vector2d(vx, vy);
      m.sigma = 0.05;
      m.range = (truth.Transform(m.v) - m.u).norm() + noise(rng);
    }
    out.push_back(ms);
  }
  return out;
}

// Solves the instances in turn; counts the self-check's repairs.
void SolveInstancesInTurn(
    benchmark::State& state,
    const std::vector<std::vector<RangeMeasurement>>& instances) {
  size_t k = 0;
  double repaired = 0.0;
  for (auto _ : state) {
    SdWlsResult result = SolveSdWls(instances[k]);
    benchmark::DoNotOptimize(result);
    if (!result.status.ok()) {
      state.SkipWithError(result.status.ToString().c_str());
      break;
    }
    repaired += result.repaired;
    k = (k + 1) % instances.size();
  }
  state.counters["repaired"] =
      benchmark::Counter(repaired, benchmark::Counter::kAvgIterations);
}

void BM_SdWlsSolveFarField(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  SolveInstancesInTurn(state, FarFieldInstances(n, kNumInstances));
}
BENCHMARK(BM_SdWlsSolveFarField)->Arg(5)->Unit(benchmark::kMicrosecond);

// Many ranges in the far field (D/M = 100, the geometry of
// tests/globalinit/sdwls_large_n_test.cc): N = 10^3 .. 10^5 independent
// ranges; the O(N) part (validation, data matrix, polish, self-check) against
// the fixed cost of the eigenproblem.
void BM_SdWlsSolveLargeN(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  SolveInstancesInTurn(state, FarFieldInstances(n, InstanceCount(n), 100.0));
  state.counters["sec_per_range"] = benchmark::Counter(
      static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate |
                                  benchmark::Counter::kInvert);
}
BENCHMARK(BM_SdWlsSolveLargeN)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(100000)
    ->Unit(benchmark::kMillisecond);

void BM_SdWlsSolveFullCovariance(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const std::vector<testing::Instance> instances =
      MakeInstances(n, true, InstanceCount(n));
  size_t k = 0;
  for (auto _ : state) {
    SdWlsResult result =
        SolveSdWls(instances[k].measurements, instances[k].range_covariance);
    benchmark::DoNotOptimize(result);
    if (!result.status.ok()) {
      state.SkipWithError(result.status.ToString().c_str());
      break;
    }
    k = (k + 1) % instances.size();
  }
}
BENCHMARK(BM_SdWlsSolveFullCovariance)
    ->Arg(5)
    ->Arg(50)
    ->Arg(500)
    ->Unit(benchmark::kMicrosecond);

void BM_Linear5(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const std::vector<testing::Instance> instances =
      MakeInstances(n, false, kNumInstances);
  size_t k = 0;
  for (auto _ : state) {
    LinearFiveDistanceResult result =
        SolveLinearFiveDistance(instances[k].measurements);
    benchmark::DoNotOptimize(result);
    if (!result.status.ok()) {
      state.SkipWithError(result.status.ToString().c_str());
      break;
    }
    k = (k + 1) % instances.size();
  }
}
BENCHMARK(BM_Linear5)->Arg(5)->Unit(benchmark::kMicrosecond);

// The floor of any action-matrix solver of (14): eigenvalues of a 28 x 28
// real matrix, without eigenvectors.
void BM_Eigen28x28RealEigenvalues(benchmark::State& state) {
  using Matrix28d = Eigen::Matrix<double, 28, 28>;
  std::mt19937_64 rng(42);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<Matrix28d> matrices(kNumInstances);
  for (Matrix28d& m : matrices) {
    for (int i = 0; i < 28; ++i) {
      for (int j = 0; j < 28; ++j) m(i, j) = normal(rng);
    }
  }
  Eigen::EigenSolver<Matrix28d> solver;
  size_t k = 0;
  for (auto _ : state) {
    solver.compute(matrices[k], /*computeEigenvectors=*/false);
    benchmark::DoNotOptimize(solver.eigenvalues().data());
    benchmark::ClobberMemory();
    k = (k + 1) % matrices.size();
  }
}
BENCHMARK(BM_Eigen28x28RealEigenvalues)->Unit(benchmark::kMicrosecond);

// The minimal solver on noisy triples of the paper's setting (sigma = 0.05
// m); real_solutions counts the poses returned per call (2, 4 or 6).
void BM_ThreeRangeSolver(benchmark::State& state) {
  constexpr int kTriples = 64;
  std::vector<testing::Instance> instances = MakeInstances(3, false, kTriples);
  std::vector<Pose2> poses;
  size_t k = 0;
  double real_solutions = 0.0;
  for (auto _ : state) {
    const std::vector<RangeMeasurement>& ms = instances[k].measurements;
    const Status s = SolveThreeRanges(ms[0], ms[1], ms[2], &poses);
    benchmark::DoNotOptimize(poses.data());
    if (!s.ok()) {
      state.SkipWithError(s.ToString().c_str());
      break;
    }
    real_solutions += poses.size();
    k = (k + 1) % instances.size();
  }
  state.counters["real_solutions"] =
      benchmark::Counter(real_solutions, benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_ThreeRangeSolver)->Unit(benchmark::kMicrosecond);

// The outlier rejection stage with 20 % of the ranges NLOS (+0.5..+3 m),
// default options (SD-WLS refits), and with Gauss-Newton refits.
void RunRejectOutliers(benchmark::State& state, OutlierRefit refit) {
  const int n = static_cast<int>(state.range(0));
  std::vector<testing::Instance> instances =
      MakeInstances(n, false, kNumInstances);
  testing::NlosOptions nlos;
  nlos.fraction = 0.2;
  for (size_t k = 0; k < instances.size(); ++k) {
    testing::AddNlosOutliers(&instances[k].measurements, nlos, 1000 + k);
  }
  OutlierRejectionOptions options;
  options.refit = refit;
  size_t k = 0;
  double hypotheses = 0.0, refits = 0.0;
  for (auto _ : state) {
    OutlierRejectionResult result =
        RejectOutliers(instances[k].measurements, options);
    benchmark::DoNotOptimize(result);
    if (!result.status.ok()) {
      state.SkipWithError(result.status.ToString().c_str());
      break;
    }
    hypotheses += result.hypotheses_tried;
    refits += result.refits;
    k = (k + 1) % instances.size();
  }
  state.counters["hypotheses"] =
      benchmark::Counter(hypotheses, benchmark::Counter::kAvgIterations);
  state.counters["refits"] =
      benchmark::Counter(refits, benchmark::Counter::kAvgIterations);
}

void BM_RejectOutliers(benchmark::State& state) {
  RunRejectOutliers(state, OutlierRefit::kSdWls);
}
BENCHMARK(BM_RejectOutliers)
    ->Arg(20)
    ->Arg(50)
    ->Arg(200)
    ->Unit(benchmark::kMicrosecond);

void BM_RejectOutliersGaussNewton(benchmark::State& state) {
  RunRejectOutliers(state, OutlierRefit::kGaussNewton);
}
BENCHMARK(BM_RejectOutliersGaussNewton)
    ->Arg(20)
    ->Arg(50)
    ->Arg(200)
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace rangepose

BENCHMARK_MAIN();
