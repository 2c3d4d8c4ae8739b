#include "start_selection.h"

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "heading_grid.h"
#include "range_noise.h"
#include "rangepose/core/pose_gauss_newton.h"
#include "rangepose/core/range_model.h"
#include "rangepose/core/sigma_floor.h"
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

namespace {

// Cost (5) and its whitened residuals and Jacobian; `stiff` (may be null)
// collects the unwhitened errors |w| - z and their gradients of the ranges
// with sigma below `floor`.
double EvaluateRangeOnly(const std::vector<RangeMeasurement>& ms,
                         const Pose2& x, double floor, Eigen::VectorXd* r,
                         Eigen::MatrixXd* J, Eigen::VectorXd* stiff_error,
                         Eigen::MatrixXd* stiff_gradient) {
  const Eigen::Index n = static_cast<Eigen::Index>(ms.size());
  r->resize(n);
  if (J != nullptr) J->resize(n, 3);
  Eigen::Index k = 0;
  if (stiff_error != nullptr) {
    stiff_error->resize(n);
    stiff_gradient->resize(n, 3);
  }
  const double c = std::cos(x.theta), s = std::sin(x.theta);
  for (Eigen::Index i = 0; i < n; ++i) {
    const RangeMeasurement& m = ms[i];
    const RangeResidualTerms t =
        EvaluateRangeResidual(x.x, x.y, c, s, m.u.x(), m.u.y(), m.v.x(),
                              m.v.y(), m.range, 1.0 / m.sigma);
    (*r)(i) = t.residual;
    if (J != nullptr) J->row(i) << t.nx, t.ny, t.DThetaRelative();
    if (stiff_error != nullptr && m.sigma < floor) {
      (*stiff_error)(k) = t.residual * m.sigma;
      stiff_gradient->row(k) << m.sigma * t.nx, m.sigma * t.ny,
          m.sigma * t.DThetaRelative();
      ++k;
    }
  }
  if (stiff_error != nullptr) {
    stiff_error->conservativeResize(k);
    stiff_gradient->conservativeResize(k, 3);
  }
  return 0.5 * r->squaredNorm();
}

// Gauss-Newton on (5) when some ranges are far more precise than the others
// (sigma below the relative floor, rangepose/core/sigma_floor.h). Two things
// stop the plain loop there: J^T J keeps only the precise ranges (their
// weights swamp the others' below its rounding), and the precise ranges are
// a narrow curved valley, so a Gauss-Newton step along it raises their
// residuals by its second-order term (a 0.2 mm step at 7 m changes a range
// by 3 nm: 3000 sigma at sigma = 1e-12 m). So the step is the least-squares
// solution by Householder QR with column pivoting on the rows sorted by
// decreasing norm (row-wise stable: Powell & Reid 1969, Cox & Higham 1998),
// and each trial is projected back onto the precise ranges by minimum-norm
// Gauss-Newton steps on their unwhitened errors. Returns the cost.
double PolishWithPreciseRanges(const std::vector<RangeMeasurement>& ms,
                               double floor, Pose2* pose) {
  Eigen::VectorXd r, e;
  Eigen::MatrixXd J, G;
  auto project = [&](Pose2* x) {
    for (int it = 0; it < 3; ++it) {
      EvaluateRangeOnly(ms, *x, floor, &r, nullptr, &e, &G);
      if (e.size() == 0) return;
      const Eigen::Vector3d d = G.completeOrthogonalDecomposition().solve(-e);
      if (!d.allFinite()) return;
      x->x += d(0);
      x->y += d(1);
      x->theta = WrapAngle(x->theta + d(2));
    }
  };
  Pose2 current = *pose;
  project(&current);
  double cost =
      EvaluateRangeOnly(ms, current, floor, &r, nullptr, nullptr, nullptr);
  if (!(cost <=
        EvaluateRangeOnly(ms, *pose, floor, &r, nullptr, nullptr, nullptr))) {
    current = *pose;
    cost = EvaluateRangeOnly(ms, current, floor, &r, nullptr, nullptr, nullptr);
  }
  for (int it = 0; it < tunables::kPolishIterations; ++it) {
    EvaluateRangeOnly(ms, current, floor, &r, &J, nullptr, nullptr);
    std::vector<Eigen::Index> order(static_cast<size_t>(r.size()));
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&J](Eigen::Index a, Eigen::Index b) {
      return J.row(a).squaredNorm() > J.row(b).squaredNorm();
    });
    Eigen::MatrixXd Js(J.rows(), 3);
    Eigen::VectorXd rs(r.size());
    for (size_t i = 0; i < order.size(); ++i) {
      Js.row(i) = J.row(order[i]);
      rs(i) = r(order[i]);
    }
    const Eigen::Vector3d step = Js.colPivHouseholderQr().solve(-rs);
    if (!step.allFinite()) break;
    bool improved = false;
    double fraction = 1.0;
    for (int halving = 0; halving < 10 && !improved; ++halving) {
      Pose2 trial{current.x + fraction * step(0),
                  current.y + fraction * step(1),
                  WrapAngle(current.theta + fraction * step(2))};
      project(&trial);
      const double trial_cost =
          EvaluateRangeOnly(ms, trial, floor, &r, nullptr, nullptr, nullptr);
      if (trial_cost < cost) {
        improved = true;
        const double decrease = cost - trial_cost;
        current = trial;
        cost = trial_cost;
        if (decrease <= 1e-14 * (1.0 + cost)) it = tunables::kPolishIterations;
      }
      fraction *= 0.5;
    }
    if (!improved) break;
  }
  *pose = current;
  return cost;
}

}  // namespace

double PolishRangeOnlyPose(const std::vector<RangeMeasurement>& measurements,
                           const Eigen::MatrixXd& whitening, Pose2* pose) {
  PoseGaussNewtonOptions options;
  options.max_iterations = tunables::kPolishIterations;
  const double cost = MinimizePoseGaussNewton(
                          RangeOnlyCost(measurements, whitening), options, pose)
                          .cost;
  if (whitening.size() > 0 || !std::isfinite(cost)) return cost;
  std::vector<double> sigmas;
  sigmas.reserve(measurements.size());
  for (const RangeMeasurement& m : measurements) sigmas.push_back(m.sigma);
  if (!HasSigmaBelowFloor(sigmas)) return cost;
  return PolishWithPreciseRanges(measurements, RelativeSigmaFloor(sigmas),
                                 pose);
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
