// BM_EstimateProblemFile: rangepose::Estimate (default options) over the
// problems of a file, one CLI input document (docs/format.md) per line,
// cycling through them as BM_EstimateNoOdometry cycles through its pool.
// Registered only when RANGEPOSE_BENCH_PROBLEMS names such a file:
// bench/python_overhead.py writes one and times the Python binding on the
// same problems in the same run.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "estimate_io.h"
#include "json_io.h"
#include "rangepose/solvers/estimator.h"

namespace rangepose {
namespace {

std::vector<EstimationProblem> ReadProblems(const char* path) {
  std::vector<EstimationProblem> problems;
  std::ifstream in(path);
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty()) continue;
    cli::Problem parsed;
    EstimationProblem problem;
    Status status = cli::ParseProblemJson(line, &parsed);
    if (status.ok()) status = cli::ToEstimationProblem(parsed, &problem);
    if (!status.ok()) {
      std::fprintf(stderr, "%s:%d: %s\n", path, line_number,
                   status.ToString().c_str());
      return {};
    }
    problems.push_back(std::move(problem));
  }
  return problems;
}

void BM_EstimateProblemFile(benchmark::State& state,
                            const std::vector<EstimationProblem>* problems) {
  if (problems->empty()) {
    state.SkipWithError("no problems read from RANGEPOSE_BENCH_PROBLEMS");
    return;
  }
  std::size_t k = 0;
  for (auto _ : state) {
    EstimateResult result = Estimate((*problems)[k]);
    benchmark::DoNotOptimize(result);
    k = (k + 1) % problems->size();
  }
}

[[maybe_unused]] const bool kRegistered = [] {
  const char* path = std::getenv("RANGEPOSE_BENCH_PROBLEMS");
  if (path == nullptr || *path == '\0') return false;
  static const std::vector<EstimationProblem> problems = ReadProblems(path);
  benchmark::RegisterBenchmark("BM_EstimateProblemFile", BM_EstimateProblemFile,
                               &problems)
      ->Unit(benchmark::kMillisecond);
  return true;
}();

}  // namespace
}  // namespace rangepose
