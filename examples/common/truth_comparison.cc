#include "truth_comparison.h"

#include <sys/stat.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace rangepose {
namespace examples {

TruthComparison CompareWithTruth(const EstimationProblem& problem,
                                 const EstimatorOptions& options,
                                 const Pose2& truth) {
  TruthComparison c;
  c.num_measurements = static_cast<int>(problem.measurements.size());
  c.truth = truth;
  const EstimateResult r = Estimate(problem, options);
  c.status = StatusCodeName(r.status.code());
  c.message = r.status.message();
  const bool ambiguous = r.status.code() == StatusCode::kAmbiguous;
  // An unobservable result refused before any stage ran (e.g. rigid
  // formation) has no pose to compare.
  c.has_pose =
      r.status.ok() || ambiguous ||
      (r.status.code() == StatusCode::kUnobservable && !r.stages.empty());
  if (!c.has_pose) return c;
  c.estimate = r.pose;
  c.num_minima = static_cast<int>(r.minima.size());
  c.position_error = (r.pose.translation() - truth.translation()).norm();
  c.heading_error = WrapAngle(r.pose.theta - truth.theta);
  for (const RangeMeasurement& m : problem.measurements) {
    const double predicted = (r.pose.Transform(m.v) - m.u).norm();
    if (std::abs(m.range - predicted) > 3.0 * m.sigma) ++c.outliers;
  }
  if (!(r.status.ok() || ambiguous) || !r.has_covariance) return c;
  // The best minimum, or for an ambiguous result the first listed minimum
  // whose 3-sigma box holds the truth.
  std::vector<EstimateMinimum> minima = r.minima;
  if (minima.empty()) minima.push_back({r.pose, r.cost, true, r.covariance});
  for (const EstimateMinimum& m : minima) {
    if (!m.has_covariance) continue;
    const Eigen::Vector3d error(m.pose.x - truth.x, m.pose.y - truth.y,
                                WrapAngle(m.pose.theta - truth.theta));
    bool inside = true;
    Eigen::Vector3d bound3;
    for (int i = 0; i < 3; ++i) {
      bound3(i) = 3.0 * std::sqrt(std::max(0.0, m.covariance(i, i)));
      inside = inside && std::abs(error(i)) <= bound3(i);
    }
    if (c.has_covariance && !inside) continue;
    c.has_covariance = true;
    c.inside = inside;
    c.bound3 = bound3;
    c.weak = bound3(2) > M_PI || std::max(bound3(0), bound3(1)) > 5.0;
    c.nees = error.dot(m.covariance.ldlt().solve(error));
    if (inside) break;
  }
  return c;
}

RobustLossType LossFromName(const std::string& name) {
  if (name == "huber") return RobustLossType::kHuber;
  if (name == "cauchy") return RobustLossType::kCauchy;
  return RobustLossType::kNone;
}

std::string JoinPath(const std::string& dir, const std::string& name) {
  if (dir.empty()) return name;
  return dir.back() == '/' ? dir + name : dir + "/" + name;
}

std::string DataDirectory(const std::string& flag,
                          const char* compiled_default) {
  if (!flag.empty()) return flag;
  const char* env = std::getenv("RANGEPOSE_DATA_DIR");
  if (env != nullptr && env[0] != '\0') return env;
  return compiled_default;
}

bool IsDirectory(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

bool IsRegularFile(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

}  // namespace examples
}  // namespace rangepose
