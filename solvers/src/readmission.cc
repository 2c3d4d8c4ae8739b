#include "readmission.h"

#include <algorithm>
#include <cmath>

#include "rangepose/core/range_model.h"

namespace rangepose {
namespace internal {

std::vector<int> Readmitted(const EstimationProblem& problem,
                            const Readmission& readmission,
                            const Blocks& blocks) {
  std::vector<int> readmitted;
  if (blocks.chains[0].size() != problem.measurements.size()) {
    return readmitted;
  }
  for (size_t k = 0; k < readmission.rejected.size(); ++k) {
    const int i = readmission.rejected[k];
    const std::array<double, 3>& u = blocks.chains[0][i];
    const std::array<double, 3>& v = blocks.chains[1][i];
    const RangeResidualTerms t = EvaluateRangeResidual(
        blocks.relative, u[0], u[1], v[0], v[1], problem.measurements[i].range,
        1.0 / readmission.sigmas[k]);
    if (std::abs(t.residual) <= readmission.bound) readmitted.push_back(i);
  }
  return readmitted;
}

EstimationProblem WithReadmitted(const EstimationProblem& problem,
                                 const Readmission& readmission,
                                 const std::vector<int>& readmitted) {
  EstimationProblem restored = problem;
  for (size_t k = 0; k < readmission.rejected.size(); ++k) {
    const int i = readmission.rejected[k];
    if (std::binary_search(readmitted.begin(), readmitted.end(), i)) {
      restored.measurements[i].sigma = readmission.sigmas[k];
    }
  }
  return restored;
}

}  // namespace internal
}  // namespace rangepose
