// Outlier rejection: RANSAC over minimal three-range solutions (Trawny &
// Roumeliotis, ICRA 2010, Sec. V, footnote 2), MSAC scoring with the
// whitened range residuals of cost (5), SD-WLS (13) refits.
#include "rangepose/globalinit/outlier_rejection.h"

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "rangepose/core/pose_gauss_newton.h"
#include "rangepose/core/range_model.h"
#include "rangepose/core/statistics.h"
#include "rangepose/core/validation.h"
#include "rangepose/globalinit/three_range_solver.h"

namespace rangepose {
namespace {

// SplitMix64 (Steele, Lea & Flood 2014): a small generator whose output is
// the same on every platform (the std:: distributions are not).
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : state_(seed) {}
  uint64_t Next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  // Uniform in [0, n), by the top 32 bits (bias < n / 2^32).
  int Below(int n) {
    return static_cast<int>(((Next() >> 32) * static_cast<uint64_t>(n)) >> 32);
  }

 private:
  uint64_t state_;
};

// Precomputed data of the scoring loop.
struct Scorer {
  const std::vector<RangeMeasurement>* measurements = nullptr;
  std::vector<double> inverse_sigma;
  double threshold_sq = 0.0;  // T, chi-square (1 dof) quantile.
  bool nlos_aware = false;

  // The whitened residual of cost (5), positive when the range is too long:
  // the range model's (|w| - z) / sigma negated.
  double Residual(int i, double c, double s, const Pose2& pose) const {
    const RangeMeasurement& m = (*measurements)[i];
    return -EvaluateRangeResidual(pose.x, pose.y, c, s, m.u.x(), m.u.y(),
                                  m.v.x(), m.v.y(), m.range, inverse_sigma[i])
                .residual;
  }

  double Rho(double r) const {
    const double r2 = r * r;
    if (nlos_aware && r < 0.0) return r2;  // too short: never truncated.
    return std::min(r2, threshold_sq);
  }

  // MSAC cost sum_i rho(r_i); stops early (returns > bound) once it exceeds
  // `bound`. *inliers counts r_i^2 <= T when the sum is complete.
  double Cost(const Pose2& pose, double bound, int* inliers) const {
    const double c = std::cos(pose.theta), s = std::sin(pose.theta);
    const int n = static_cast<int>(measurements->size());
    double cost = 0.0;
    int count = 0;
    for (int i = 0; i < n; ++i) {
      const double r = Residual(i, c, s, pose);
      cost += Rho(r);
      if (r * r <= threshold_sq) ++count;
      if (cost > bound) return cost;
    }
    if (inliers != nullptr) *inliers = count;
    return cost;
  }

  // Inlier indices (r_i^2 <= T) and all residuals at `pose`.
  std::vector<int> Classify(const Pose2& pose,
                            std::vector<double>* residuals) const {
    const double c = std::cos(pose.theta), s = std::sin(pose.theta);
    const int n = static_cast<int>(measurements->size());
    std::vector<int> inliers;
    if (residuals != nullptr) residuals->assign(n, 0.0);
    for (int i = 0; i < n; ++i) {
      const double r = Residual(i, c, s, pose);
      if (residuals != nullptr) (*residuals)[i] = r;
      if (r * r <= threshold_sq) inliers.push_back(i);
    }
    return inliers;
  }
};

// Triples needed so that one of them is all-inlier with probability
// `confidence`, when `inliers` of the `n` measurements are inliers (drawing
// without replacement within a triple).
double RequiredIterations(int inliers, int n, double confidence) {
  if (inliers < 3) return std::numeric_limits<double>::infinity();
  const double p_good =
      (static_cast<double>(inliers) * (inliers - 1) * (inliers - 2)) /
      (static_cast<double>(n) * (n - 1) * (n - 2));
  if (p_good >= 1.0) return 1.0;
  return std::ceil(std::log1p(-confidence) / std::log1p(-p_good));
}

std::vector<int> Complement(const std::vector<int>& inliers, int n) {
  std::vector<int> outliers;
  size_t k = 0;
  for (int i = 0; i < n; ++i) {
    if (k < inliers.size() && inliers[k] == i) {
      ++k;
    } else {
      outliers.push_back(i);
    }
  }
  return outliers;
}

// Cost (5), 1/2 sum_i ((|w_i| - z_i) / sigma_i)^2 over `subset`, as a
// MinimizePoseGaussNewton problem.
class RefitProblem {
 public:
  RefitProblem(const std::vector<RangeMeasurement>& measurements,
               const std::vector<int>& subset,
               const std::vector<double>& inverse_sigma)
      : measurements_(measurements),
        subset_(subset),
        inverse_sigma_(inverse_sigma) {}

  double Cost(const Pose2& pose) const {
    const double c = std::cos(pose.theta), s = std::sin(pose.theta);
    double cost = 0.0;
    for (int i : subset_) {
      const double r = Evaluate(pose, c, s, i).residual;
      cost += r * r;
    }
    return 0.5 * cost;
  }

  void Linearize(const Pose2& pose, Eigen::Matrix3d* jtj,
                 Eigen::Vector3d* jtr) const {
    const double c = std::cos(pose.theta), s = std::sin(pose.theta);
    jtj->setZero();
    jtr->setZero();
    for (int i : subset_) {
      const RangeResidualTerms t = Evaluate(pose, c, s, i);
      if (!(t.distance > 0.0)) continue;  // not differentiable there.
      const Eigen::Vector3d jac(t.nx, t.ny, t.DThetaRelative());
      jtj->noalias() += jac * jac.transpose();
      *jtr += t.residual * jac;
    }
  }

 private:
  RangeResidualTerms Evaluate(const Pose2& pose, double c, double s,
                              int i) const {
    const RangeMeasurement& m = measurements_[i];
    return EvaluateRangeResidual(pose.x, pose.y, c, s, m.u.x(), m.u.y(),
                                 m.v.x(), m.v.y(), m.range, inverse_sigma_[i]);
  }

  const std::vector<RangeMeasurement>& measurements_;
  const std::vector<int>& subset_;
  const std::vector<double>& inverse_sigma_;
};

// Gauss-Newton on cost (5) over `subset` from `pose`: at most 10 steps, step
// halving (up to 10 times) keeps the cost from rising (an equal cost is
// accepted), converged once the step is below 1e-10 of a standard
// deviation. Returns false when the normal equations give a non-finite step
// or the cost is not finite.
bool GaussNewtonRefit(const std::vector<RangeMeasurement>& measurements,
                      const std::vector<int>& subset,
                      const std::vector<double>& inverse_sigma, Pose2* pose) {
  PoseGaussNewtonOptions options;
  options.max_iterations = 10;
  options.max_step_halvings = 10;
  options.accept_equal_cost = true;
  options.relative_cost_tolerance = 0.0;
  options.step_information_tolerance = 1e-20;
  const PoseGaussNewtonSummary summary = MinimizePoseGaussNewton(
      RefitProblem(measurements, subset, inverse_sigma), options, pose);
  return !summary.singular && std::isfinite(summary.cost);
}

double Seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}

}  // namespace

bool OutlierRejectionOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& message) {
    if (error != nullptr) *error = message;
    return false;
  };
  if (min_measurements < 4) {
    return fail("min_measurements = " + std::to_string(min_measurements) +
                ": must be >= 4 (three ranges always fit exactly)");
  }
  if (!(inlier_probability > 0.0 && inlier_probability < 1.0)) {
    return fail("inlier_probability must be in (0, 1), e.g. 0.999");
  }
  if (!(confidence > 0.0 && confidence < 1.0)) {
    return fail("confidence must be in (0, 1), e.g. 0.9999");
  }
  if (min_iterations < 0) return fail("min_iterations must be >= 0");
  if (max_iterations < std::max(1, min_iterations)) {
    return fail("max_iterations must be >= max(1, min_iterations)");
  }
  for (size_t i = 0; i < effective_sigmas.size(); ++i) {
    if (!std::isfinite(effective_sigmas[i]) || !(effective_sigmas[i] > 0.0)) {
      return fail("effective_sigmas[" + std::to_string(i) +
                  "] must be finite and > 0 (metres)");
    }
  }
  if (min_inliers < 4) {
    return fail("min_inliers = " + std::to_string(min_inliers) +
                ": must be >= 4 (a triple always fits itself)");
  }
  if (!(min_inlier_fraction >= 0.0 && min_inlier_fraction <= 1.0)) {
    return fail("min_inlier_fraction must be in [0, 1]");
  }
  if (max_refits < 0) return fail("max_refits must be >= 0");
  std::string sdwls_error;
  if (!sdwls.IsValid(&sdwls_error)) return fail("sdwls: " + sdwls_error);
  return true;
}

double InlierThresholdSigmas(double probability) {
  return TwoSidedNormalQuantile(probability);
}

OutlierRejectionResult RejectOutliers(
    const std::vector<RangeMeasurement>& measurements,
    const OutlierRejectionOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  OutlierRejectionResult result;
  std::string error;
  if (!options.IsValid(&error)) {
    result.status =
        Status::InvalidArgument("OutlierRejectionOptions: " + error);
    return result;
  }
  const int n = static_cast<int>(measurements.size());
  const bool own_sigmas = options.effective_sigmas.empty();
  result.status = ValidateMeasurements(measurements, 3, own_sigmas);
  if (!result.status.ok()) return result;
  if (!own_sigmas && static_cast<int>(options.effective_sigmas.size()) != n) {
    result.status = Status::InvalidArgument(
        "effective_sigmas has " +
        std::to_string(options.effective_sigmas.size()) +
        " entries, expected one per measurement (" + std::to_string(n) + ")");
    return result;
  }
  result.threshold = InlierThresholdSigmas(options.inlier_probability);
  if (!options.enabled || n < options.min_measurements) {
    for (int i = 0; i < n; ++i) result.inliers.push_back(i);
    result.seconds = Seconds(start);
    return result;
  }
  result.ran = true;

  Scorer scorer;
  scorer.measurements = &measurements;
  scorer.threshold_sq = result.threshold * result.threshold;
  scorer.nlos_aware = options.nlos_aware_scoring;
  scorer.inverse_sigma.resize(n);
  for (int i = 0; i < n; ++i) {
    scorer.inverse_sigma[i] = 1.0 / (own_sigmas ? measurements[i].sigma
                                                : options.effective_sigmas[i]);
  }
  const int min_support = std::max(
      options.min_inliers,
      static_cast<int>(std::ceil(options.min_inlier_fraction * n - 1e-9)));

  // 1-2. Hypotheses from random triples, MSAC scores, adaptive stopping.
  SplitMix64 rng(options.seed);
  std::vector<Pose2> poses;
  poses.reserve(kMaxThreeRangeSolutions);
  double best_cost = std::numeric_limits<double>::infinity();
  int best_inliers = 0;
  bool have_best = false;
  double required = std::numeric_limits<double>::infinity();
  while (result.hypotheses_tried < options.max_iterations &&
         (result.hypotheses_tried < options.min_iterations ||
          result.hypotheses_tried < required)) {
    ++result.hypotheses_tried;
    const int i = rng.Below(n);
    int j = rng.Below(n - 1);
    if (j >= i) ++j;
    int k = rng.Below(n - 2);
    if (k >= std::min(i, j)) ++k;
    if (k >= std::max(i, j)) ++k;
    const Status s = SolveThreeRanges(measurements[i], measurements[j],
                                      measurements[k], &poses);
    if (!s.ok()) {
      ++result.degenerate_subsets;
      continue;
    }
    for (const Pose2& pose : poses) {
      ++result.poses_scored;
      int inliers = 0;
      const double cost = scorer.Cost(pose, best_cost, &inliers);
      if (cost < best_cost) {
        best_cost = cost;
        best_inliers = inliers;
        result.hypothesis = pose;
        have_best = true;
        required = RequiredIterations(best_inliers, n, options.confidence);
      }
    }
  }
  if (!have_best || best_inliers < min_support) {
    result.inconsistent = true;
    result.status = Status::Unobservable(
        "inconsistent ranges: the best of " +
        std::to_string(result.hypotheses_tried) + " minimal hypotheses has " +
        std::to_string(best_inliers) + " inliers of " + std::to_string(n) +
        " (within " + std::to_string(result.threshold) +
        " sigma), need at least " + std::to_string(min_support) +
        " (min_inliers, min_inlier_fraction); too many outliers, or sigmas "
        "too small for the odometry drift (see effective_sigmas)");
    result.inliers.clear();
    result.outliers.clear();
    result.seconds = Seconds(start);
    return result;
  }

  // 3. Refits (SD-WLS (13) or Gauss-Newton on (5)) on the inliers,
  // re-classification of all N.
  result.pose = result.hypothesis;
  std::vector<int> inliers = scorer.Classify(result.pose, nullptr);
  std::vector<RangeMeasurement> subset;
  for (int round = 0; round < options.max_refits; ++round) {
    ++result.refits;
    Pose2 refit_pose = result.pose;
    if (options.refit == OutlierRefit::kGaussNewton) {
      if (!GaussNewtonRefit(measurements, inliers, scorer.inverse_sigma,
                            &refit_pose)) {
        break;  // keep the current classification.
      }
    } else {
      subset.clear();
      for (int i : inliers) {
        subset.push_back(measurements[i]);
        subset.back().sigma = 1.0 / scorer.inverse_sigma[i];
      }
      const SdWlsResult fit = SolveSdWls(subset, options.sdwls);
      if (!fit.status.ok()) break;  // keep the current classification.
      // The refit's local minimum that best explains all N ranges.
      bool have_pose = false;
      double refit_cost = std::numeric_limits<double>::infinity();
      for (const SdWlsStationaryPoint& sp : fit.stationary_points) {
        if (!sp.is_minimum) continue;
        const double cost = scorer.Cost(
            sp.pose, std::numeric_limits<double>::infinity(), nullptr);
        if (cost < refit_cost) {
          refit_cost = cost;
          refit_pose = sp.pose;
          have_pose = true;
        }
      }
      if (!have_pose) break;
    }
    const std::vector<int> next = scorer.Classify(refit_pose, nullptr);
    if (static_cast<int>(next.size()) < min_support) break;
    result.pose = refit_pose;
    const bool stable = next == inliers;
    inliers = next;
    if (stable) break;
  }
  result.inliers = scorer.Classify(result.pose, &result.whitened_residuals);
  result.outliers = Complement(result.inliers, n);
  result.seconds = Seconds(start);
  return result;
}

}  // namespace rangepose
