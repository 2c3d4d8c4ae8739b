// rangepose examples: one estimate compared with the known truth, as the
// real-data examples (mrclam, upf_rpe) report it, plus their small file
// helpers.
#ifndef RANGEPOSE_EXAMPLES_COMMON_TRUTH_COMPARISON_H_
#define RANGEPOSE_EXAMPLES_COMMON_TRUTH_COMPARISON_H_

#include <Eigen/Core>
#include <limits>
#include <string>

#include "rangepose/core/types.h"
#include "rangepose/solvers/estimator.h"

namespace rangepose {
namespace examples {

struct TruthComparison {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  int num_measurements = 0;
  std::string status = "error";  // StatusCodeName of the estimate
  std::string message;
  // An unobservable result still has a pose: its errors are reported, but
  // never bounds or "inside". An ambiguous one has its best minimum's.
  bool has_pose = false;
  Pose2 estimate, truth;
  bool has_covariance = false;
  Eigen::Vector3d bound3 = Eigen::Vector3d::Constant(kNaN);  // 3 sigma
  double position_error = kNaN, heading_error = kNaN;        // m, rad
  // |error| <= 3 sigma in each of x, y, theta; for an ambiguous result, for
  // one of the listed minima (bound3 and nees are then that minimum's).
  bool inside = false;
  int num_minima = 0;  // minima listed (2 or more when ambiguous)
  bool weak = false;   // 3-sigma heading > 180 deg or position > 5 m
  double nees = kNaN;
  int outliers = 0;  // |range residual| > 3 sigma at the estimate
};

// Runs Estimate() and compares its answer with `truth`.
TruthComparison CompareWithTruth(const EstimationProblem& problem,
                                 const EstimatorOptions& options,
                                 const Pose2& truth);

// "none" | "huber" | "cauchy" (anything else: none).
RobustLossType LossFromName(const std::string& name);

// dir + "/" + name (no doubled slash; `name` alone when dir is empty).
std::string JoinPath(const std::string& dir, const std::string& name);

// The data directory: `flag` when set, else $RANGEPOSE_DATA_DIR, else
// `compiled_default`.
std::string DataDirectory(const std::string& flag,
                          const char* compiled_default);

bool IsDirectory(const std::string& path);
bool IsRegularFile(const std::string& path);

}  // namespace examples
}  // namespace rangepose

#endif  // RANGEPOSE_EXAMPLES_COMMON_TRUTH_COMPARISON_H_
