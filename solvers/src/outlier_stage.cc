#include "outlier_stage.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <string>

#include "input_checks.h"
#include "range_noise.h"
#include "rangepose/globalinit/odometry.h"
#include "stopwatch.h"
#include "tunables.h"

namespace rangepose {
namespace internal {

bool OutlierStageApplies(const EstimationProblem& problem,
                         const EstimatorOptions& options) {
  const OutlierRejectionOptions& rejection = options.outlier_rejection;
  return rejection.enabled &&
         problem.measurements.size() >=
             static_cast<size_t>(rejection.min_measurements) &&
         (!problem.range_covariance.has_value() ||
          IsDiagonal(*problem.range_covariance));
}

OutlierRejectionResult RejectOutliersAlongChains(
    const OdometryData& odometry, const std::vector<RangeMeasurement>& ms,
    const OutlierRejectionOptions& options, int* unjudged_windows) {
  *unjudged_windows = 0;
  const int n = static_cast<int>(ms.size());
  OutlierRejectionResult merged;
  merged.ran = true;
  merged.whitened_residuals.assign(n, 0.0);
  for (int a = 0; a < n;) {
    int b = std::min(n, a + tunables::kOutlierWindow);
    if (n - b < tunables::kOutlierWindow / 2) b = n;  // no short last window
    std::vector<RangeMeasurement> window(ms.begin() + a, ms.begin() + b);
    OutlierRejectionOptions window_options = options;
    window_options.effective_sigmas.clear();
    for (int robot = 0; robot < 2; ++robot) {
      const std::vector<Pose2>& poses = odometry.chains[robot].poses;
      const std::vector<Eigen::Matrix3d>& covariances =
          odometry.chains[robot].increment_covariances;
      const Pose2 anchor_inverse = poses[a].Inverse();
      Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
      for (int k = a; k < b; ++k) {
        RangeMeasurement& m = window[k - a];
        Eigen::Vector2d& position = robot == 0 ? m.u : m.v;
        position = anchor_inverse.Transform(position);
        if (robot == 0) {
          window_options.effective_sigmas.push_back(
              options.effective_sigmas.empty() ? m.sigma
                                               : options.effective_sigmas[k]);
        }
        if (k > a) {
          const Eigen::Matrix3d F =
              OdometryErrorTransition(poses[k - 1], poses[k]);
          const Eigen::Matrix3d G = OdometryNoiseInput(poses[k - 1]);
          P = F * P * F.transpose() + G * covariances[k - 1] * G.transpose();
          P = 0.5 * (P + P.transpose()).eval();
          Eigen::Matrix2d position = P.topLeftCorner<2, 2>();
          const Eigen::Vector2d arm = OdometryAntenna(odometry, robot, k);
          if (!arm.isZero(0.0)) {
            // The antenna's: A P A^T, A = [I, J C a] (the lever arm swings
            // with the heading error).
            const Eigen::Vector2d l = poses[k].rotation() * arm;
            Eigen::Matrix<double, 2, 3> A;
            A << 1.0, 0.0, -l.y(), 0.0, 1.0, l.x();
            position = A * P * A.transpose();
          }
          const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(
              position, Eigen::EigenvaluesOnly);
          double& sigma = window_options.effective_sigmas[k - a];
          sigma =
              std::sqrt(sigma * sigma + std::max(eig.eigenvalues()(1), 0.0));
        }
      }
    }
    // Position covariances too large to propagate: these ranges cannot be
    // judged against dead reckoning, and all stay.
    const bool judgeable = std::all_of(
        window_options.effective_sigmas.begin(),
        window_options.effective_sigmas.end(),
        [](double sigma) { return std::isfinite(sigma) && sigma > 0.0; });
    if (!judgeable) {
      for (int k = a; k < b; ++k) merged.inliers.push_back(k);
      a = b;
      continue;
    }
    const OutlierRejectionResult r = RejectOutliers(window, window_options);
    if (!r.status.ok() && r.inconsistent) {
      // No consensus in this window: too little motion in it for the
      // minimal solutions, or many outliers. The ranges cannot be judged
      // here; all stay, and the caller bounds their influence with a robust
      // loss (a whole run is not refused for one window).
      for (int k = a; k < b; ++k) merged.inliers.push_back(k);
      ++*unjudged_windows;
      a = b;
      continue;
    }
    if (!r.status.ok()) {
      merged.status =
          Status(r.status.code(), "measurements " + std::to_string(a) + " to " +
                                      std::to_string(b - 1) + ": " +
                                      r.status.message());
      return merged;
    }
    if (a == 0) {
      merged.hypothesis = r.hypothesis;
      merged.pose = r.pose;
      merged.threshold = r.threshold;
    }
    for (int i : r.inliers) merged.inliers.push_back(a + i);
    for (int i : r.outliers) merged.outliers.push_back(a + i);
    if (r.ran) {
      for (int k = a; k < b; ++k) {
        merged.whitened_residuals[k] = r.whitened_residuals[k - a];
      }
    }
    merged.hypotheses_tried += r.hypotheses_tried;
    merged.degenerate_subsets += r.degenerate_subsets;
    merged.poses_scored += r.poses_scored;
    merged.refits += r.refits;
    a = b;
  }
  std::sort(merged.inliers.begin(), merged.inliers.end());
  std::sort(merged.outliers.begin(), merged.outliers.end());
  merged.threshold = InlierThresholdSigmas(options.inlier_probability);
  return merged;
}

OutlierStageOutcome RunOutlierStage(const EstimationProblem& problem,
                                    const EstimatorOptions& options) {
  const Stopwatch clock;
  OutlierStageOutcome outcome;
  std::vector<RangeMeasurement> ms = problem.measurements;
  const std::vector<double> sigmas = RangeSigmas(problem);
  for (size_t i = 0; i < ms.size(); ++i) ms[i].sigma = sigmas[i];
  int unjudged_windows = 0;
  const OutlierRejectionResult rejection =
      problem.odometry.has_value()
          ? RejectOutliersAlongChains(*problem.odometry, ms,
                                      options.outlier_rejection,
                                      &unjudged_windows)
          : RejectOutliers(ms, options.outlier_rejection);
  if (!rejection.status.ok() && rejection.inconsistent &&
      rejection.poses_scored == 0) {
    return outcome;  // ran = false: degenerate motion, not outliers
  }
  if (!rejection.status.ok()) {
    outcome.status = Status(rejection.status.code(),
                            "outlier rejection: " + rejection.status.message());
    return outcome;
  }
  outcome.ran = true;
  outcome.outliers = rejection.outliers;
  outcome.stage.name = "outlier_rejection";
  outcome.stage.pose = rejection.pose;
  for (int i : rejection.inliers) {
    const double r = rejection.whitened_residuals[i];
    outcome.stage.cost += 0.5 * r * r;
  }
  outcome.stage.seconds = clock.Seconds();

  // Without odometry the rejected ranges are dropped and a robust loss
  // guards against any that were missed. With odometry they stay in with
  // weight 1e-6 and are readmitted when the solution fits them: over long
  // runs clean ranges are rejected at the nominal rate (0.1%), so some
  // always are, and a robust loss would change the estimator on clean data;
  // only windows without a consensus (unjudged) bring the robust loss in.
  outcome.needs_robust_loss =
      (!problem.odometry.has_value() && !rejection.outliers.empty()) ||
      unjudged_windows > 0;
  if (rejection.outliers.empty()) return outcome;
  outcome.problem = std::make_unique<EstimationProblem>();
  EstimationProblem& kept = *outcome.problem;
  if (!problem.odometry.has_value()) {
    for (int i : rejection.inliers) kept.measurements.push_back(ms[i]);
    return outcome;
  }
  kept = problem;
  kept.range_covariance.reset();  // diagonal: the sigmas in ms
  kept.measurements = ms;
  double largest = 0.0;
  for (const RangeMeasurement& m : ms) largest = std::max(largest, m.sigma);
  for (int i : rejection.outliers) {
    kept.measurements[i].sigma = tunables::kRejectedSigmaFactor * largest;
  }
  outcome.readmission = std::make_unique<Readmission>();
  outcome.readmission->rejected = rejection.outliers;
  for (int i : rejection.outliers) {
    outcome.readmission->sigmas.push_back(ms[i].sigma);
  }
  outcome.readmission->bound = rejection.threshold;
  return outcome;
}

}  // namespace internal
}  // namespace rangepose
