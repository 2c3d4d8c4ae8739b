#include "readmission.h"

#include <algorithm>
#include <cmath>

#include "input_checks.h"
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
    const std::array<double, 3>& p1 = blocks.chains[0][i];
    const std::array<double, 3>& p2 = blocks.chains[1][i];
    Eigen::Vector2d u(p1[0], p1[1]), v(p2[0], p2[1]);
    if (problem.odometry) {  // the antennas' positions (lever arms)
      u = AntennaPosition(*problem.odometry, 0, i, Pose2{p1[0], p1[1], p1[2]});
      v = AntennaPosition(*problem.odometry, 1, i, Pose2{p2[0], p2[1], p2[2]});
    }
    const RangeResidualTerms t = EvaluateRangeResidual(
        blocks.relative, u.x(), u.y(), v.x(), v.y(),
        problem.measurements[i].range, 1.0 / readmission.sigmas[k]);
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
