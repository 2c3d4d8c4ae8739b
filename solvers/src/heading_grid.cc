#include "heading_grid.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "range_noise.h"
#include "tunables.h"

namespace rangepose {
namespace internal {

EstimateStage HeadingGridStage(const EstimationProblem& problem) {
  const std::vector<RangeMeasurement>& ms = problem.measurements;
  const Eigen::Index n = static_cast<Eigen::Index>(ms.size());
  const std::vector<double> sigmas = RangeSigmas(problem);
  EstimateStage stage;
  stage.name = "heading_grid";
  double best = std::numeric_limits<double>::infinity();
  for (int h = 0; h < tunables::kGridHeadings; ++h) {
    const double theta =
        -M_PI + 2.0 * M_PI * (h + 0.5) / tunables::kGridHeadings;
    const Eigen::Matrix2d C = RotationMatrix(theta);
    Eigen::MatrixXd A(n, 3);
    Eigen::VectorXd b(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::Vector2d w = C * ms[i].v - ms[i].u;
      const double weight =
          1.0 / sigmas[i] / std::max(ms[i].range, tunables::kGridMinRange);
      A.row(i) << weight * 2.0 * w.transpose(), weight;
      b(i) = weight * (ms[i].range * ms[i].range - w.squaredNorm());
    }
    const Eigen::Vector3d x = A.colPivHouseholderQr().solve(b);
    if (!x.allFinite()) continue;
    SdWlsStationaryPoint point;
    point.pose = Pose2{x(0), x(1), theta};
    point.cost = 0.5 * (A * x - b).squaredNorm();
    point.is_minimum = true;
    stage.candidates.push_back(point);
    if (point.cost < best) {
      best = point.cost;
      stage.pose = point.pose;
      stage.cost = point.cost;
    }
  }
  std::sort(stage.candidates.begin(), stage.candidates.end(),
            [](const SdWlsStationaryPoint& a, const SdWlsStationaryPoint& b) {
              return a.cost < b.cost;
            });
  return stage;
}

}  // namespace internal
}  // namespace rangepose
