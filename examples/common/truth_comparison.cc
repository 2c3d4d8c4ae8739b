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
  c.has_pose = r.status.ok() || r.status.code() == StatusCode::kUnobservable;
  if (!c.has_pose) return c;
  c.estimate = r.pose;
  c.position_error = (r.pose.translation() - truth.translation()).norm();
  c.heading_error = WrapAngle(r.pose.theta - truth.theta);
  for (const RangeMeasurement& m : problem.measurements) {
    const double predicted = (r.pose.Transform(m.v) - m.u).norm();
    if (std::abs(m.range - predicted) > 3.0 * m.sigma) ++c.outliers;
  }
  if (r.status.ok() && r.has_covariance) {
    c.has_covariance = true;
    const Eigen::Vector3d error(r.pose.x - truth.x, r.pose.y - truth.y,
                                c.heading_error);
    c.inside = true;
    for (int i = 0; i < 3; ++i) {
      c.bound3(i) = 3.0 * std::sqrt(std::max(0.0, r.covariance(i, i)));
      c.inside = c.inside && std::abs(error(i)) <= c.bound3(i);
    }
    c.weak = c.bound3(2) > M_PI || std::max(c.bound3(0), c.bound3(1)) > 5.0;
    c.nees = error.dot(r.covariance.ldlt().solve(error));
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
