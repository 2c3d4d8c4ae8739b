// rangepose: the estimation pipeline (one call).
//
// Estimate() returns the pose of frame {2} in frame {1} (metres, radians)
// from robot-to-robot ranges, with each robot's odometry when given (Trawny &
// Roumeliotis, ICRA 2010). In order: input and degeneracy checks; outlier
// rejection (RANSAC over minimal solutions); pass 1, the global minimum of
// the SD-WLS cost (13) (or the heading grid when SD-WLS fails numerically,
// the linear method, a given pose or the caller's initializer); with
// odometry, pass 2, SD-WLS relinearised with the odometry uncertainty
// (Sec. VI); Ceres refinement of the maximum-likelihood cost (5) from every
// local minimum found; the marginal covariance of (x, y, theta), the
// observability and the ambiguity checks. docs/pipeline.md says what runs
// when and which status each check returns; docs/architecture.md where each
// stage is implemented.
//
// Statuses: ok; kInvalidArgument (bad input or options); kUnobservable (the
// data do not determine the pose: the message names why, e.g. the lost
// direction; never a confident number); kAmbiguous (another local minimum of
// (5) cannot be rejected by a likelihood-ratio test: `minima` lists every
// such minimum with its own covariance, best first); kSolverFailure;
// kInternal.
//
// Usage:
//   rangepose::EstimationProblem problem;
//   problem.measurements = ...;            // range, sigma (and u, v)
//   problem.odometry = odometry;           // optional: u, v from its poses
//   rangepose::EstimateResult r = rangepose::Estimate(problem);
//   if (r.status.ok()) use(r.pose, r.covariance, r.ranges, r.refined_chains);
// The outlier stage's decision and the loss go to a backend's own graph
// with RangeFactorsFromEstimate (slam_factors.h).
#ifndef RANGEPOSE_SOLVERS_ESTIMATOR_H_
#define RANGEPOSE_SOLVERS_ESTIMATOR_H_

#include <ceres/solver.h>

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"
#include "rangepose/globalinit/odometry.h"
#include "rangepose/globalinit/outlier_rejection.h"
#include "rangepose/globalinit/sdwls_solver.h"

namespace rangepose {

// Each robot's own poses at the N measurement times (robot 1 in {1}, robot 2
// in {2}; their positions must equal the measurements' u, v) and the
// covariances of the N - 1 odometry increments between consecutive ones
// (expressed in the earlier pose's frame, order x, y, theta).
// chains[0] is robot 1's, chains[1] robot 2's.
//
// Optional antenna lever arms: antennas[r][i] is the position of the
// antenna robot r ranged with at measurement i, in that robot's body frame
// at pose i (m). Each is empty (default: the ranges are between the poses'
// positions) or has one entry per measurement. The range is then between
// u_i = t1_i + C(theta1_i) antennas[0][i] and v_i = t2_i + C(theta2_i)
// antennas[1][i]: the lever arm rotates with the pose, in the refinement's
// residuals, the chain smoother, the second pass's R'_eff (a heading error
// dtheta moves the antenna by J C a dtheta) and the outlier stage's
// effective sigmas. Not with a range_covariance (kInvalidArgument).
struct OdometryData {
  std::array<OdometryChain, 2> chains;
  std::array<std::vector<Eigen::Vector2d>, 2> antennas;
};

// The input. Optional data are std::optional: set means used, so nothing
// can be filled in and silently ignored.
struct EstimationProblem {
  // range and sigma of each range, and, without odometry, the positions u
  // and v (the antennas' positions, when the robots range from antennas
  // off their reference points). With odometry, u and v are taken from the
  // odometry poses (and antennas): leave them zero (or equal to those
  // positions; anything else is kInvalidArgument).
  std::vector<RangeMeasurement> measurements;
  // N x N covariance of the ranges (m^2); when set it replaces the sigmas,
  // which must then be left 0 or equal sqrt of its diagonal.
  std::optional<Eigen::MatrixXd> range_covariance;
  // Both robots' poses at the N measurement times and their odometry
  // covariances; when set, the refinement estimates the pose chains too.
  std::optional<OdometryData> odometry;
};

// The caller's own initializer.
class RelativePoseInitializer {
 public:
  virtual ~RelativePoseInitializer() = default;
  virtual Status Initialize(const EstimationProblem& problem,
                            Pose2* pose) const = 0;
};

enum class InitializerType { kSdWls, kLinear, kGiven, kCustom };
enum class RobustLossType { kNone, kHuber, kCauchy };

struct EstimatorOptions {
  // Gross range outliers (e.g. NLOS) are rejected before pass 1: RANSAC
  // over minimal 3-range solutions scored against the range noise
  // (globalinit/outlier_rejection.h, defaults there: on from 8
  // measurements, inliers within 3.29 sigma). The rest of the pipeline runs
  // on the inliers; when any range was rejected the refinement also uses a
  // robust loss (Huber at loss_scale unless `loss` names one). With
  // odometry the ranges are judged in windows of 32 measurements, each in
  // the robots' frames at its first measurement, against the range sigma
  // plus the dead-reckoned positions' uncertainty since then; a rejected
  // range keeps its place in the pose chains with weight 1e-6 and is
  // readmitted when the refined solution fits it within the inlier bound
  // (no robust loss is added, except that a window without a consensus
  // keeps all its ranges under the Huber loss). Runs only with independent
  // ranges (sigmas or a diagonal range_covariance); otherwise it is skipped.
  // The default differs from OutlierRejectionOptions' own in one field:
  // refit = kGaussNewton (SD-WLS runs on the inliers right after, so an
  // SD-WLS refit would duplicate that work).
  OutlierRejectionOptions outlier_rejection = DefaultOutlierRejection();
  // Final readmission: after the refinement, a rejected range goes back in
  // when the answer predicts it within this many standard deviations (its
  // sigma and the answer's own uncertainty at it), and the answer is solved
  // again (at most 3 rounds); when every rejected range is back, the answer
  // is the all-ranges one, without the added robust loss. RANSAC judges
  // ranges at rough poses and so also rejects some clean ones (a few per
  // thousand); at the refined answer a clean range is beyond 4.5 sigma with
  // probability 7e-6. 0 turns it off. Default 4.5.
  double readmission_sigmas = 4.5;
  // Pass 1. Default kSdWls (the global optimum of (13)).
  InitializerType initializer = InitializerType::kSdWls;
  Pose2 initial_pose;  // used with kGiven.
  // Used with kCustom; not owned, must outlive the call. Default null.
  const RelativePoseInitializer* custom_initializer = nullptr;
  SdWlsOptions sdwls;  // options of both SD-WLS passes.
  // Pass 2 (odometry relinearisation) when odometry is given. Default true.
  bool second_pass = true;
  // Ceres refinement of (5) (with odometry residuals). Default true.
  bool refine = true;
  // Robust loss on the whitened range residuals, per range. Needs
  // independent ranges: with a range_covariance that has off-diagonal
  // entries Estimate returns kInvalidArgument. Default kNone.
  RobustLossType loss = RobustLossType::kNone;
  // Loss scale in units of the whitened residual (sigmas). Default 2.0.
  double loss_scale = 2.0;
  // With odometry, the refinement stops once two successive steps move the
  // relative pose by less than this (translation over the ranges' RMS, plus
  // heading in radians), or, beyond the first 64 measurements with
  // independent ranges, by less than 0.3% of its standard deviation (under
  // the marginal information of the O(N) chain solve that precedes Ceres),
  // even if far odometry pose blocks still creep, so on long runs the final
  // cost can exceed the optimum's by a few units (the far chains) while the
  // relative pose has settled. 0 turns both rules off and leaves convergence
  // to solver_options alone. Default 1e-5 (20 um per step at 2 m ranges).
  double relative_pose_tolerance = 1e-5;
  // Marginal covariance of the relative pose. Default true.
  bool compute_covariance = true;
  // Ambiguity. Another local minimum k of (5) is reported (status
  // kAmbiguous) when 2 (J_k - J_best) < chi2_3^-1(ambiguity_probability):
  // a likelihood-ratio test at that level cannot tell it from the best
  // (2 dJ is ~chi-square with 3 dof when k holds the truth). Minima inside
  // the best one's 3-sigma region (Mahalanobis^2 < 14.16) are the same
  // answer and are not reported. 0 switches the check off. Default 0.99
  // (2 dJ < 11.34).
  double ambiguity_probability = 0.99;
  // Unobservable when the marginal covariance is wider than this along any
  // direction: the largest standard deviation of (x / L, y / L, theta) with
  // L the ranges' RMS, i.e. heading in radians and translation in range
  // units. Beyond it the linearised covariance no longer describes the
  // uncertainty (3 sigma spans more than +-86 degrees). inf switches it
  // off. Default 0.5.
  double max_standard_deviation = 0.5;
  // Unobservable when both robots moved in rigid formation: the best 2-D
  // rigid fit u_i ~ R v_i + t leaves an RMS residual below this many range
  // sigmas (RMS). The ranges are then all the same function of one bearing,
  // which they do not determine (and the polynomial system (13)
  // degenerates). 0 switches it off. Default 1.0.
  double rigid_formation_sigmas = 1.0;
  // Passed to ceres::Solve; defaults: DENSE_QR (left at DENSE_QR, it becomes
  // SPARSE_NORMAL_CHOLESKY for problems with odometry and more than 50
  // measurements), initial trust region radius 1e12 (Gauss-Newton steps
  // first; left at Levenberg-Marquardt with that radius, the whole problem
  // with odometry after the first window is solved with Dogleg from radius
  // 100), function/gradient/parameter tolerances 1e-12, 100 iterations,
  // one thread, silent.
  ceres::Solver::Options solver_options = DefaultSolverOptions();

  static ceres::Solver::Options DefaultSolverOptions();
  static OutlierRejectionOptions DefaultOutlierRejection();
  bool IsValid(std::string* error) const;
};

// One step of the pipeline, in EstimateResult::stages in the order run
// (docs/pipeline.md; the CLI's JSON: docs/format.md, "Stages").
struct EstimateStage {
  // "outlier_rejection" (when it ran); pass 1: "sdwls", "heading_grid"
  // (instead of "sdwls" when SD-WLS fails numerically, after it when SD-WLS
  // finds no local minimum), "linear", "given" or "custom";
  // "sdwls_relinearized" (pass 2, with odometry); "refine".
  std::string name;
  Pose2 pose;
  // The stage's own cost:
  //   "outlier_rejection": 1/2 sum of the squared whitened residuals of the
  //     inliers at the stage's pose (with odometry: the first window's pose,
  //     residuals against the effective sigmas);
  //   "sdwls", "linear", "given", "custom": the SD-WLS cost (13) at the pose;
  //   "heading_grid": the grid's weighted linear least-squares cost at the
  //     best heading;
  //   "sdwls_relinearized": (13) with R'_eff;
  //   "refine": Ceres' final cost of (5), with the odometry residuals when
  //     odometry is given, robustified when a loss is in use.
  double cost = 0.0;
  // "sdwls", "sdwls_relinearized": every real stationary point of (13),
  // lowest cost first; "heading_grid": each heading's fit (cost as above),
  // lowest first. Empty for the other stages.
  std::vector<SdWlsStationaryPoint> candidates;
  double seconds = 0.0;  // wall-clock time of the stage.
};

// One local minimum of the refined cost (5).
struct EstimateMinimum {
  Pose2 pose;
  double cost = 0.0;  // (5): 1/2 sum of squared whitened residuals
  bool has_covariance = false;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // (x, y, theta)
};

// One input range at the answer.
struct EstimateRange {
  // (|p + C v - u| - z) / sigma at the answer, with u, v from the refined
  // chains when odometry is given; sigma is the range's own (sqrt of the
  // range_covariance's diagonal when that is given).
  double whitened_residual = 0.0;
  // false when rejected as an outlier (then also listed in `outliers`).
  bool inlier = true;
};

struct EstimateResult {
  Status status;
  Pose2 pose;  // the final answer (frame {2} in frame {1})
  double cost = 0.0;
  bool has_covariance = false;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // (x, y, theta)
  std::vector<EstimateStage> stages;
  // Ceres refinement diagnostics (when refine is on).
  ceres::TerminationType termination = ceres::FAILURE;
  int iterations = 0;
  std::string ceres_brief_report;
  // Eigenvalues (ascending) of the marginal information matrix of robot 2's
  // mean position and the heading, (p + C v_mean, theta), with translation
  // scaled by the ranges' RMS: the basis of the observability check (frame
  // origins far from the data do not distort it).
  Eigen::Vector3d information_eigenvalues = Eigen::Vector3d::Zero();
  // The refined local minima that explain the data (see
  // ambiguity_probability), best first; minima[0] is the answer. One entry
  // when the status is ok, two or more when it is kAmbiguous.
  std::vector<EstimateMinimum> minima;
  // Indices (into the input measurements, ascending) of the ranges rejected
  // as outliers; the answer uses the others.
  std::vector<int> outliers;
  // One per input measurement when there is an answer (status ok or
  // kAmbiguous, or after pass 1 with refine off); empty otherwise.
  std::vector<EstimateRange> ranges;
  // With odometry and refine on: both robots' refined poses at the N
  // measurement times, (*refined_chains)[0] robot 1's in {1}, [1] robot 2's
  // in {2}. Unset otherwise.
  std::optional<std::array<std::vector<Pose2>, 2>> refined_chains;
  // The robust loss the refinement used (Estimate adds kHuber when it
  // rejected ranges without odometry); with RangeFactorsFromEstimate a
  // backend rebuilds the same cost.
  RobustLossType loss = RobustLossType::kNone;
  double loss_scale = 2.0;
};

EstimateResult Estimate(const EstimationProblem& problem,
                        const EstimatorOptions& options = EstimatorOptions());

}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_ESTIMATOR_H_
