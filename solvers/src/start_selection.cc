#include "start_selection.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "heading_grid.h"
#include "range_noise.h"
#include "rangepose/core/pose_gauss_newton.h"
#include "rangepose/core/range_model.h"
#include "rangepose/core/statistics.h"
#include "tunables.h"

namespace rangepose {
namespace internal {

std::vector<Pose2> CollectStarts(const std::vector<EstimateStage>& stages) {
  std::vector<Pose2> starts = {stages.back().pose};
  for (auto stage = stages.rbegin(); stage != stages.rend(); ++stage) {
    for (const SdWlsStationaryPoint& sp : stage->candidates) {
      if (static_cast<int>(starts.size()) >= tunables::kMaxRefinementStarts) {
        break;
      }
      if (!sp.is_minimum) continue;
      bool known = false;
      for (const Pose2& q : starts) {
        known = known || PoseDistance(sp.pose, q, 1.0) < tunables::kSameStart;
      }
      if (!known) starts.push_back(sp.pose);
    }
  }
  return starts;
}

namespace {

// Cost (5) with fixed positions, for MinimizePoseGaussNewton: whitened by
// 1 / sigma_i, or by `whitening` (correlated ranges).
class RangeOnlyCost {
 public:
  RangeOnlyCost(const std::vector<RangeMeasurement>& measurements,
                const Eigen::MatrixXd& whitening)
      : ms_(measurements), whitening_(whitening) {}

  double Cost(const Pose2& pose) const {
    Eigen::VectorXd r;
    Evaluate(pose, &r, nullptr);
    return 0.5 * r.squaredNorm();
  }

  void Linearize(const Pose2& pose, Eigen::Matrix3d* jtj,
                 Eigen::Vector3d* jtr) const {
    Eigen::VectorXd r;
    Eigen::MatrixXd J;
    Evaluate(pose, &r, &J);
    *jtj = J.transpose() * J;
    *jtr = J.transpose() * r;
  }

 private:
  void Evaluate(const Pose2& x, Eigen::VectorXd* r, Eigen::MatrixXd* J) const {
    const Eigen::Index n = static_cast<Eigen::Index>(ms_.size());
    const bool whiten = whitening_.size() > 0;
    r->resize(n);
    if (J != nullptr) J->resize(n, 3);
    const double c = std::cos(x.theta), s = std::sin(x.theta);
    for (Eigen::Index i = 0; i < n; ++i) {
      const RangeMeasurement& m = ms_[i];
      const double inv_sigma = whiten ? 1.0 : 1.0 / m.sigma;
      const RangeResidualTerms t =
          EvaluateRangeResidual(x.x, x.y, c, s, m.u.x(), m.u.y(), m.v.x(),
                                m.v.y(), m.range, inv_sigma);
      (*r)(i) = t.residual;
      if (J != nullptr) J->row(i) << t.nx, t.ny, t.DThetaRelative();
    }
    if (whiten) {
      *r = whitening_ * *r;
      if (J != nullptr) *J = whitening_ * *J;
    }
  }

  const std::vector<RangeMeasurement>& ms_;
  const Eigen::MatrixXd& whitening_;
};

}  // namespace

double PolishRangeOnlyPose(const std::vector<RangeMeasurement>& measurements,
                           const Eigen::MatrixXd& whitening, Pose2* pose) {
  PoseGaussNewtonOptions options;
  options.max_iterations = tunables::kPolishIterations;
  return MinimizePoseGaussNewton(RangeOnlyCost(measurements, whitening),
                                 options, pose)
      .cost;
}

std::vector<Pose2> RankRangeOnlyStarts(const EstimationProblem& problem,
                                       const EstimatorOptions& options,
                                       const std::vector<EstimateStage>& stages,
                                       const std::vector<Pose2>& starts,
                                       double ambiguity_threshold) {
  const double length = LengthScale(problem.measurements);
  Eigen::MatrixXd whitening;
  if (problem.range_covariance.has_value()) {
    const Eigen::Index m = problem.range_covariance->rows();
    whitening = problem.range_covariance->llt().matrixL().solve(
        Eigen::MatrixXd::Identity(m, m));
  }
  std::vector<std::pair<double, Pose2>> ranked;
  auto rank = [&](Pose2 p) {
    const double cost =
        PolishRangeOnlyPose(problem.measurements, whitening, &p);
    if (!std::isfinite(cost)) return;
    for (const auto& r : ranked) {
      if (PoseDistance(r.second, p, length) < tunables::kSameMinimum) return;
    }
    ranked.emplace_back(cost, p);
  };
  for (const Pose2& p : starts) rank(p);
  const int n = static_cast<int>(problem.measurements.size());
  double best = std::numeric_limits<double>::infinity();
  for (const auto& r : ranked) best = std::min(best, r.first);
  const bool grid_seeded = std::any_of(
      stages.begin(), stages.end(),
      [](const EstimateStage& s) { return s.name == "heading_grid"; });
  if (options.initializer == InitializerType::kSdWls && !grid_seeded &&
      (n <= tunables::kGridStartsUpTo ||
       !(2.0 * best <= ChiSquareQuantile(tunables::kGridFitProbability,
                                         std::max(n - 3, 1))))) {
    const EstimateStage grid = HeadingGridStage(problem);
    for (size_t k = 0; k < grid.candidates.size() && k < tunables::kGridStarts;
         ++k) {
      rank(grid.candidates[k].pose);
    }
  }
  std::sort(ranked.begin(), ranked.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  if (ranked.empty()) return starts;
  // 2 dJ within the threshold (ties only when the ambiguity test is off).
  const double keep =
      std::max(ambiguity_threshold,
               2.0 * tunables::kPolishTieRelativeCost * ranked.front().first);
  std::vector<Pose2> kept;
  for (const auto& r : ranked) {
    if (kept.empty() || 2.0 * (r.first - ranked.front().first) < keep) {
      kept.push_back(r.second);
    }
  }
  return kept;
}

}  // namespace internal
}  // namespace rangepose
