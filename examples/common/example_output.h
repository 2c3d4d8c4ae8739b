// rangepose examples: small pieces shared by the simulation examples
// (monte_carlo, two_robot_experiment): per-trial seeds, order statistics,
// the output directory and the gnuplot check.
#ifndef RANGEPOSE_EXAMPLES_COMMON_EXAMPLE_OUTPUT_H_
#define RANGEPOSE_EXAMPLES_COMMON_EXAMPLE_OUTPUT_H_

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace rangepose {
namespace examples {

// A seed for trial `trial` derived from `base_seed` (SplitMix64), so results
// do not depend on how trials are spread over threads.
uint64_t TrialSeed(uint64_t base_seed, int trial);

// Quantile q in [0, 1] with linear interpolation between order statistics
// (type 7, as R and numpy); NaN when empty.
double Quantile(std::vector<double> values, double q);

struct Quartiles {
  double q25 = std::numeric_limits<double>::quiet_NaN();
  double median = std::numeric_limits<double>::quiet_NaN();
  double q75 = std::numeric_limits<double>::quiet_NaN();
};
Quartiles ComputeQuartiles(const std::vector<double>& values);

// 100 count / total; NaN when total is 0.
double Percent(int count, int total);

// mkdir -p; true when `path` is a directory afterwards.
bool MakeDirectories(const std::string& path);

// A regular file with at least one byte.
bool IsNonEmptyFile(const std::string& path);

// Whether `s` holds a quote (paths are single-quoted for sh and gnuplot,
// so such a path is refused).
bool HasQuote(const std::string& s);

// Runs job(0) ... job(total - 1) on `threads` threads, each job taking the
// next index (a job writes only its own result slot, so results do not depend
// on the schedule). With `progress` and stderr a terminal, draws a progress
// bar counting `unit`. Returns the wall time in seconds.
double RunInParallel(size_t total, int threads, bool progress, const char* unit,
                     const std::function<void(size_t)>& job);

// `gnuplot` (a path, or a name looked up in PATH) can be run.
bool GnuplotAvailable(const std::string& gnuplot);

}  // namespace examples
}  // namespace rangepose

#endif  // RANGEPOSE_EXAMPLES_COMMON_EXAMPLE_OUTPUT_H_
