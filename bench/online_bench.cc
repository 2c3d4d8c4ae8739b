// Timing of OnlineEstimator::Update (solvers/online_estimator.h) after each
// new range, on a simulated log of 3 robots (testing/stream_simulation.h:
// odometry at 50 Hz, every pair ranging at 10 Hz): BM_OnlineUpdate/window:W.
//   rangepose_online_bench --benchmark_filter=BM_OnlineUpdate
// Before timing, the log is replayed until the window is full and the answer
// ok. Each iteration then feeds the odometry up to the next range, the range,
// and calls Update(). Google Benchmark's time is the mean over iterations,
// which the rare full solves dominate; the counters give the per-update
// distribution: median_ms, p90_ms, max_ms (wall clock), cpu_median_ms (this
// thread's CPU time), warm_iterations (mean Newton iterations) and
// full_fraction (the fraction of updates that took the full path).
// BM_OnlineUpdateRangeBias/window:200: the same with the range bias
// estimated.
#include <benchmark/benchmark.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <memory>
#include <random>
#include <vector>

#include "rangepose/solvers/online_estimator.h"
#include "rangepose/solvers/online_replay.h"
#include "rangepose/testing/stream_simulation.h"

namespace {

using rangepose::OnlineEstimator;
using rangepose::OnlineOptions;
using rangepose::OnlinePath;
using rangepose::OnlineResult;
using rangepose::StreamProblem;

const rangepose::sim::StreamSimulation& Log() {
  static const rangepose::sim::StreamSimulation log = [] {
    rangepose::sim::StreamSimulationOptions options;
    options.num_robots = 3;
    options.duration = 400.0;  // 3 pairs x 10 Hz: ~12000 ranges
    std::mt19937_64 rng(20261218);
    rangepose::sim::StreamSimulation s;
    if (!rangepose::sim::SimulateStream(options, &rng, &s).ok()) std::abort();
    return s;
  }();
  return log;
}

// This thread's CPU time (ms): on a loaded machine the wall-clock time of
// one update also counts the time other processes held the core.
double ThreadCpuMs() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * t.tv_sec + 1e-6 * t.tv_nsec;
}

// Feeds the log range by range.
class Feeder {
 public:
  Feeder(const StreamProblem& log, int window, bool estimate_range_bias)
      : log_(log) {
    OnlineOptions options;
    options.window = window;
    options.estimate_range_bias = estimate_range_bias;
    if (!OnlineEstimator::Create(rangepose::OnlineRobots(log), options,
                                 &online_)
             .ok()) {
      std::abort();
    }
    next_.assign(log.robots.size(), 0);
  }
  bool Done() const { return range_ >= log_.ranges.size(); }
  OnlineResult Step() {
    const rangepose::StreamRange& r = log_.ranges[range_++];
    for (size_t q = 0; q < log_.robots.size(); ++q) {
      const rangepose::OdometryStream& o = log_.robots[q].odometry;
      size_t& k = next_[q];
      while (k < o.t.size() && (k == 0 || o.t[k - 1] < r.t)) {
        if (!online_
                 ->AddOdometry(log_.robots[q].id, o.t[k],
                               {o.x[k], o.y[k], o.theta[k]})
                 .ok()) {
          std::abort();
        }
        ++k;
      }
    }
    if (!online_->AddRange(r).ok()) std::abort();
    return online_->Update();
  }

 private:
  const StreamProblem& log_;
  std::unique_ptr<OnlineEstimator> online_;
  std::vector<size_t> next_;
  size_t range_ = 0;
};

// Replays until the window is full and the answer ok (untimed).
std::unique_ptr<Feeder> Ready(int window, bool estimate_range_bias) {
  auto feeder =
      std::make_unique<Feeder>(Log().problem, window, estimate_range_bias);
  while (!feeder->Done()) {
    const OnlineResult r = feeder->Step();
    if (r.window_ranges >= window && r.status.ok()) return feeder;
  }
  std::abort();
}

void Run(benchmark::State& state, bool estimate_range_bias) {
  const int window = static_cast<int>(state.range(0));
  std::unique_ptr<Feeder> feeder = Ready(window, estimate_range_bias);
  std::vector<double> ms, cpu_ms;
  int full = 0, not_ok = 0;
  double iterations = 0.0;
  for (auto _ : state) {
    if (feeder->Done()) {
      state.PauseTiming();
      feeder = Ready(window, estimate_range_bias);
      state.ResumeTiming();
    }
    const auto start = std::chrono::steady_clock::now();
    const double cpu_start = ThreadCpuMs();
    const OnlineResult r = feeder->Step();
    cpu_ms.push_back(ThreadCpuMs() - cpu_start);
    ms.push_back(std::chrono::duration<double, std::milli>(
                     std::chrono::steady_clock::now() - start)
                     .count());
    iterations += r.warm_iterations;
    full += r.path == OnlinePath::kFull;
    not_ok += !r.status.ok();
    benchmark::DoNotOptimize(r.team.cost);
  }
  std::sort(ms.begin(), ms.end());
  std::sort(cpu_ms.begin(), cpu_ms.end());
  const size_t n = ms.size();
  if (n == 0) return;
  state.counters["cpu_median_ms"] = cpu_ms[n / 2];
  state.counters["warm_iterations"] = iterations / n;
  state.counters["median_ms"] = ms[n / 2];
  state.counters["p90_ms"] = ms[std::min(n - 1, n * 9 / 10)];
  state.counters["max_ms"] = ms[n - 1];
  state.counters["full_fraction"] = static_cast<double>(full) / n;
  state.counters["not_ok_fraction"] = static_cast<double>(not_ok) / n;
}
void BM_OnlineUpdate(benchmark::State& state) { Run(state, false); }
BENCHMARK(BM_OnlineUpdate)
    ->ArgName("window")
    ->Arg(50)
    ->Arg(200)
    ->Iterations(2000)
    ->Unit(benchmark::kMillisecond);

// The same with OnlineOptions::estimate_range_bias (one bias per pair; the
// simulated log has none, which changes nothing in the cost of an update).
void BM_OnlineUpdateRangeBias(benchmark::State& state) { Run(state, true); }
BENCHMARK(BM_OnlineUpdateRangeBias)
    ->ArgName("window")
    ->Arg(200)
    ->Iterations(2000)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
