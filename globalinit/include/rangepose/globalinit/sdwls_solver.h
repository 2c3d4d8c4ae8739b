// rangepose: the globally optimal SD-WLS relative pose (Trawny & Roumeliotis,
// ICRA 2010, Sec. IV).
//
// Finds all 28 complex stationary points of the SD-WLS cost (13) at once, by
// an action-matrix (elimination template) method on the first-order conditions
// (14a-c) written in toric coordinates P = x + iy, Pb = x - iy, z = c + is.
// The template is built on real functions of conjugation-symmetric monomials,
// so the 117 x 145 elimination and the 28 x 28 eigenproblem (multiplication by
// cos(theta)) are real; real solutions are real eigenvalues. Each is polished
// by Newton steps on (13) and returned with its cost, lowest first; the first
// is the global minimum of (13).
//
// Usage:
//   std::vector<rangepose::RangeMeasurement> ms = ...;  // N >= 3
//   rangepose::SdWlsResult r = rangepose::SolveSdWls(ms);
//   if (r.status.ok()) use(r.pose);       // frame {2} in frame {1}
//   for (const auto& sp : r.stationary_points) ...   // every real one
#ifndef RANGEPOSE_GLOBALINIT_SDWLS_SOLVER_H_
#define RANGEPOSE_GLOBALINIT_SDWLS_SOLVER_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"
#include "rangepose/globalinit/odometry.h"
#include "rangepose/globalinit/squared_distance_model.h"

namespace rangepose {

// One real stationary point of (13).
struct SdWlsStationaryPoint {
  Pose2 pose;
  double cost = 0.0;  // (13) at pose.
  // max |(14a)|, |(14b)| at pose, relative to the data scale (after
  // polishing); (14c) holds exactly since c = cos(theta), s = sin(theta).
  double polynomial_residual = 0.0;
  // max |(14a)|, |(14b)| at the root as the eigen solver returned it.
  double unpolished_residual = 0.0;
  bool is_minimum = false;  // Hessian of (13) positive definite.
};

struct SdWlsOptions {
  // Translate and scale the data to unit spread before solving, and map the
  // answer back. Default true; turn off only to test the raw solver.
  bool normalize = true;
  // Maximum Newton steps on (13) to polish each root, first on the lifted
  // form, then on the residuals. Default 20.
  int max_polish_iterations = 20;
  // Eigenvalues of the action matrix with |imaginary part| below this, and
  // roots with |c^2 + s^2 - 1| below it, are projected to the reals and
  // polished (a simple real root stays exactly real in real arithmetic; this
  // catches nearly multiple roots split by rounding: noise-free data make
  // the truth a multiple eigenvalue whose computed copies scatter off the
  // real axis; docs/sdwls_template.md, "Roots"). A polished root must still
  // pass `stationary_tolerance`, so a looser filter costs only polishing
  // time. Default 5e-2.
  double real_root_tolerance = 5e-2;
  // A polished root is kept as a real stationary point only when the
  // relative gradient residual (14a-b) is below this. Default 1e-8.
  double stationary_tolerance = 1e-8;
  // Polished roots closer than this (relative, in normalised units) are
  // merged. Default 1e-6.
  double duplicate_tolerance = 1e-6;
  // Self-check (docs/sdwls_template.md, "Self-check"): the heading profile
  // g(theta) = min_p (13) is evaluated exactly at this many equally spaced
  // headings and compared with the returned minimum; a lower sample means
  // the root set lost the global minimum. 0 turns the check off. Default 64.
  int check_headings = 64;
  // When the check finds a lower sample, refine the profile's minima there
  // and add them as stationary points (status ok, `repaired` set); when
  // false, or when the repair fails, the status is a solver failure.
  bool repair = true;
  // Experimental: find only the real eigenvalues of the action matrix (its
  // characteristic polynomial in Hessenberg form, by Hyman's method) and
  // their eigenvectors, with the full eigen-decomposition as the fallback
  // when that root set may be incomplete (docs/sdwls_template.md, "Real
  // roots only"). Not yet faster than the full decomposition, hence off.
  // Default false.
  bool real_roots_only = false;
  // Tests only: called on the candidate roots of the action matrix
  // (normalised units) before polishing, e.g. to drop some on purpose.
  void (*root_set_hook_for_testing)(std::vector<SdWlsStationaryPoint>*) =
      nullptr;

  bool IsValid(std::string* error) const;
};

struct SdWlsResult {
  Status status;
  Pose2 pose;         // the global minimum of (13) (valid when status ok).
  double cost = 0.0;  // (13) at pose.
  // Every real stationary point found, lowest cost first.
  std::vector<SdWlsStationaryPoint> stationary_points;
  int num_complex_solutions = 0;  // solutions of (14), real or not (28).
  int num_real_solutions = 0;     // stationary_points.size().
  // The self-check found the action matrix's root set incomplete and the
  // heading profile supplied the global minimum (see SdWlsOptions::repair).
  bool repaired = false;
  // The action matrix's roots came from the full eigen-decomposition: the
  // real-root path was off (the default) or its consistency test failed.
  bool full_decomposition = false;
};

// Independent ranges: R = diag(sigma_i^2).
SdWlsResult SolveSdWls(const std::vector<RangeMeasurement>& measurements,
                       const SdWlsOptions& options = SdWlsOptions());

// Correlated ranges: full N x N covariance R (the sigmas are ignored).
SdWlsResult SolveSdWls(const std::vector<RangeMeasurement>& measurements,
                       const Eigen::MatrixXd& range_covariance,
                       const SdWlsOptions& options = SdWlsOptions());

// Joint covariance of each robot's positions at the N measurement times,
// 2N x 2N in the order (x_1, y_1, ..., x_N, y_N): robot 1's positions u_i in
// {1}, robot 2's positions v_i in {2} (see odometry.h to build them).
struct OdometryPositionCovariance {
  Eigen::MatrixXd robot1;
  Eigen::MatrixXd robot2;
};

// Second pass (paper Sec. VI): the squared-distance residuals are linearised
// at the first pass's answer and the odometry uncertainty is folded into
//   R'_eff = R' + G_u P_u G_u^T + G_v P_v G_v^T,
// G_u = d e_sd / d u = -2 w_i^T, G_v = d e_sd / d v = 2 w_i^T C; SD-WLS is then
// solved with R'_eff. `range_covariance` may be null (sigmas used).
//
// From each robot's odometry chain (the poses must be the measurements' u, v
// with headings): O(N) time and memory with independent ranges; R'_eff is
// never formed (a Kalman filter along the chains whitens the residuals).
// With a full `range_covariance` R'_eff is dense, O(N^2) memory, O(N^3) time.
SdWlsResult SolveSdWlsSecondPass(
    const std::vector<RangeMeasurement>& measurements,
    const Eigen::MatrixXd* range_covariance, const OdometryChain& robot1,
    const OdometryChain& robot2, const Pose2& first_pass,
    const SdWlsOptions& options = SdWlsOptions());

// The same from the caller's own dense position covariances (O(N^3)).
SdWlsResult SolveSdWlsSecondPass(
    const std::vector<RangeMeasurement>& measurements,
    const Eigen::MatrixXd* range_covariance,
    const OdometryPositionCovariance& odometry, const Pose2& first_pass,
    const SdWlsOptions& options = SdWlsOptions());

// Low layer: all real stationary points of F = 1/2 [m;1]^T M [m;1] for a
// symmetric PSD 8 x 8 matrix M (no normalisation is applied). Returns the
// number of complex solutions (28), or -1 on numerical failure.
// `full_decomposition` (optional): whether the full eigen-decomposition ran
// (see SdWlsOptions::real_roots_only).
int SdWlsStationaryPoints(const Matrix8d& M, const SdWlsOptions& options,
                          std::vector<SdWlsStationaryPoint>* points,
                          bool* full_decomposition = nullptr);

}  // namespace rangepose

#endif  // RANGEPOSE_GLOBALINIT_SDWLS_SOLVER_H_
