// Uses an installed rangepose through find_package(rangepose CONFIG): solves a
// small noise-free SD-WLS problem (Trawny & Roumeliotis, ICRA 2010, eq. 13)
// and checks the answer against the pose that generated the ranges. The
// ranges are chosen so that the squared measurements z'_i = z_i^2 - sigma_i^2
// (eq. 21) equal the true squared distances: the SD-WLS cost is then exactly
// zero at the true pose, which is its unique global minimum.
// Exit status: 0 when the solver recovers the pose, 1 otherwise.
#include <Eigen/Core>
#include <cmath>
#include <cstdio>
#include <vector>

#include "rangepose/core/types.h"
#include "rangepose/globalinit/sdwls_solver.h"

namespace {

constexpr double kPi = 3.14159265358979323846;

// Angle difference wrapped to [-pi, pi], computed here so that the check does
// not depend on the library's own helpers.
double AngleDiff(double a, double b) {
  return std::remainder(a - b, 2.0 * kPi);
}

}  // namespace

int main() {
  // Truth: frame {2} in frame {1}.
  const double x = 1.3, y = -0.8, theta = 0.7;
  const Eigen::Matrix2d C = (Eigen::Matrix2d() << std::cos(theta),
                             -std::sin(theta), std::sin(theta), std::cos(theta))
                                .finished();
  const Eigen::Vector2d p(x, y);

  // Robot positions at six measurement times: u in {1}, v in {2}, metres.
  const double u[6][2] = {{0.0, 0.0}, {2.1, 0.4},  {3.0, 2.5},
                          {1.2, 3.9}, {-0.9, 2.2}, {-1.5, -0.6}};
  const double v[6][2] = {{0.0, 0.0}, {-1.0, 1.7}, {0.8, 3.1},
                          {2.9, 2.0}, {3.3, -0.5}, {1.1, -2.4}};

  std::vector<rangepose::RangeMeasurement> measurements;
  measurements.reserve(6);
  for (int i = 0; i < 6; ++i) {
    rangepose::RangeMeasurement m;
    m.u = Eigen::Vector2d(u[i][0], u[i][1]);
    m.v = Eigen::Vector2d(v[i][0], v[i][1]);
    m.sigma = 0.05;
    const double d = (p + C * m.v - m.u).norm();  // eq. (1).
    m.range = std::sqrt(d * d + m.sigma * m.sigma);
    measurements.push_back(m);
  }

  const rangepose::SdWlsResult result = rangepose::SolveSdWls(measurements);
  std::printf("consumer: SolveSdWls status: %s\n",
              result.status.ToString().c_str());
  if (!result.status.ok()) return 1;

  const rangepose::Pose2& pose = result.pose;
  std::printf(
      "consumer: pose x=%.9f y=%.9f theta=%.9f cost=%.3g "
      "(%d real of %d complex stationary points)\n",
      pose.x, pose.y, pose.theta, result.cost, result.num_real_solutions,
      result.num_complex_solutions);
  const double position_error = std::hypot(pose.x - x, pose.y - y);
  const double angle_error = std::abs(AngleDiff(pose.theta, theta));
  std::printf("consumer: position error %.3g m, heading error %.3g rad\n",
              position_error, angle_error);
  if (!(position_error < 1e-6 && angle_error < 1e-6)) {
    std::printf("consumer: FAILED: expected x=%.3f y=%.3f theta=%.3f\n", x, y,
                theta);
    return 1;
  }
  std::printf("consumer: OK\n");
  return 0;
}
