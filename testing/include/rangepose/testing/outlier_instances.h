// rangepose tests, benchmarks and examples: non-line-of-sight (NLOS)
// outliers on top of the seeded instances of rangepose/testing/instances.h
// (CMake target rangepose::testing).
//
// An NLOS range is too long: the signal took a longer, reflected path. A
// chosen fraction of the ranges gets z_i += e_i, e_i uniform in
// [min_error, max_error] (default 0.5-3 m, i.e. 10-60 sigma at sigma =
// 0.05 m); the noise of the range stays. Header-only, deterministic given
// the seed (std::mt19937_64).
#ifndef RANGEPOSE_TESTING_OUTLIER_INSTANCES_H_
#define RANGEPOSE_TESTING_OUTLIER_INSTANCES_H_

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <random>
#include <vector>

#include "rangepose/core/types.h"

namespace rangepose {
namespace testing {

struct NlosOptions {
  double fraction = 0.2;   // round(fraction * N) ranges are corrupted.
  double min_error = 0.5;  // m, added to the range.
  double max_error = 3.0;  // m.
};

// Corrupts round(fraction * N) distinct ranges chosen at random and returns
// their indices, ascending.
inline std::vector<int> AddNlosOutliers(std::vector<RangeMeasurement>* ms,
                                        const NlosOptions& options,
                                        uint64_t seed) {
  std::mt19937_64 rng(seed ^ 0x6e6c6f73ULL);  // "nlos": not the noise stream.
  const int n = static_cast<int>(ms->size());
  const int count = std::min(
      n,
      static_cast<int>(std::lround(options.fraction * static_cast<double>(n))));
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  // Partial Fisher-Yates with an explicit draw (std::shuffle's use of the
  // generator is implementation-defined).
  for (int k = 0; k < count; ++k) {
    const int pick = k + static_cast<int>(rng() % static_cast<uint64_t>(n - k));
    std::swap(order[k], order[pick]);
  }
  std::vector<int> corrupted(order.begin(), order.begin() + count);
  std::sort(corrupted.begin(), corrupted.end());
  std::uniform_real_distribution<double> error(options.min_error,
                                               options.max_error);
  for (int i : corrupted) (*ms)[i].range += error(rng);
  return corrupted;
}

}  // namespace testing
}  // namespace rangepose

#endif  // RANGEPOSE_TESTING_OUTLIER_INSTANCES_H_
