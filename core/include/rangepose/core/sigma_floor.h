// rangepose: the relative sigma floor. A range whose sigma is far below the
// others' makes the weights (1 / sigma^2) span more orders of magnitude than
// a double keeps: normal equations, J^T J and the data matrix M of SD-WLS
// then know only that range. Where the weights' spread would destroy
// information, the library uses max(sigma_i, floor) (the SD-WLS data matrix,
// the classification of its stationary points, the observability check);
// the answer and its covariance always use the true sigmas
// (docs/pipeline.md, "Precise ranges").
#ifndef RANGEPOSE_CORE_SIGMA_FLOOR_H_
#define RANGEPOSE_CORE_SIGMA_FLOOR_H_

#include <algorithm>
#include <vector>

namespace rangepose {

// The floor relative to the median sigma: weights then span at most 1e6.
constexpr double kRelativeSigmaFloor = 1e-3;

// kRelativeSigmaFloor times the median of `sigmas` (the upper median for an
// even count); 0 for an empty list.
inline double RelativeSigmaFloor(std::vector<double> sigmas) {
  if (sigmas.empty()) return 0.0;
  const size_t middle = sigmas.size() / 2;
  std::nth_element(sigmas.begin(), sigmas.begin() + middle, sigmas.end());
  return kRelativeSigmaFloor * sigmas[middle];
}

// Whether some sigma is below the floor of the list.
inline bool HasSigmaBelowFloor(const std::vector<double>& sigmas) {
  const double floor = RelativeSigmaFloor(sigmas);
  return std::any_of(sigmas.begin(), sigmas.end(),
                     [floor](double s) { return s < floor; });
}

}  // namespace rangepose

#endif  // RANGEPOSE_CORE_SIGMA_FLOOR_H_
