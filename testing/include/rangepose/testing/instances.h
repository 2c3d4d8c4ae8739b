// rangepose tests, benchmarks and examples: seeded random instances with
// ground truth (CMake target rangepose::testing).
//
// Two geometries:
//  - kRandomWalk, the seed paper's simulation (Trawny & Roumeliotis, ICRA
//    2010, Sec. V): robot 1 does a random walk in {1} with displacements of
//    3-6 m between measurements; robot 2 is placed in {1} at 1-2 m from robot
//    1 and expressed in {2} through the true pose (v_i = C^T (r_i - p)).
//  - kWide: u_i, v_i and the translation uniform in a box.
// Ranges are the true distances (eq. 1) plus N(0, R) noise (eq. 4), R
// diagonal or full (random SPD, correlated noise drawn through Cholesky).
// Header-only; everything is deterministic given the seed (std::mt19937_64).
#ifndef RANGEPOSE_TESTING_INSTANCES_H_
#define RANGEPOSE_TESTING_INSTANCES_H_

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <random>
#include <vector>

#include "rangepose/core/types.h"

namespace rangepose {
namespace testing {

enum class Geometry { kRandomWalk, kWide };

struct InstanceOptions {
  int num_measurements = 5;  // N.
  Geometry geometry = Geometry::kRandomWalk;
  // kRandomWalk: robot 1's displacement between measurements, m.
  double min_step = 3.0;
  double max_step = 6.0;
  // kRandomWalk: robot-to-robot distance, m.
  double min_distance = 1.0;
  double max_distance = 2.0;
  // kRandomWalk: u_1 = v_1 = 0 (frames attached at the first measurement);
  // otherwise u_1 and p are uniform in [-box_half_width, box_half_width]^2.
  bool attach_frames_at_first = true;
  // kWide (and kRandomWalk when not attached): box half width, m.
  double box_half_width = 10.0;
  // Standard deviation of the range noise, m. Written into every
  // RangeMeasurement::sigma even when no noise is added.
  double sigma = 0.05;
  // sigma_i uniform in [sigma, sigma * sigma_spread]; 1 = all equal.
  double sigma_spread = 1.0;
  // Full covariance R = S (0.5 I + 0.5 K) S, S = diag(sigma_i), K a random
  // correlation matrix (unit diagonal), so R_ii = sigma_i^2.
  bool full_covariance = false;
  bool add_noise = true;
  // Without noise only: range_i = sqrt(d_i^2 + R_ii), so z'_i = d_i^2 exactly
  // (eq. 21) and the truth is a zero-cost minimum of the SD-WLS cost (13).
  bool unbiased_squared_ranges = false;
};

// The environment variable RANGEPOSE_TEST_SCALE, a number in (0, 1] (default
// 1), scales the instance counts of the costliest brute-force tests:
// scripts/run_sanitized_tests.sh sets it because the instrumented build runs
// them 30-60x slower. Returns max(minimum, round(scale * count)), at most
// count; an unset, unparsable or out-of-range value means 1.
inline int ScaledTrialCount(int count, int minimum) {
  const char* text = std::getenv("RANGEPOSE_TEST_SCALE");
  if (text == nullptr) return count;
  char* end = nullptr;
  const double scale = std::strtod(text, &end);
  if (end == text || !(scale > 0.0) || !(scale <= 1.0)) return count;
  const int scaled = static_cast<int>(std::lround(scale * count));
  return std::min(count, std::max(minimum, scaled));
}

// Diagonal instances larger than this get no dense range_covariance.
constexpr int kMaxDenseDiagonal = 5000;

struct Instance {
  Pose2 truth;  // frame {2} in frame {1}.
  std::vector<RangeMeasurement> measurements;
  // N x N R: diag(sigma_i^2) for diagonal instances (empty when N >
  // kMaxDenseDiagonal), R_ii = sigma_i^2 also for full ones.
  Eigen::MatrixXd range_covariance;
  Eigen::VectorXd true_distances;  // d_i = |p + C v_i - u_i|.
  bool full_covariance = false;
};

inline double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

// C++ leaves the order in which a call's arguments are evaluated unspecified
// (GCC goes right to left, Clang left to right), so random vectors are never
// built from several draws inside one call. These draw the last coordinate
// first (GCC's order), so that every compiler builds the instances the tests
// were calibrated on.
template <class Distribution, class Engine>
Eigen::Vector2d DrawVector2(Distribution& distribution, Engine& rng) {
  const double y = distribution(rng);
  const double x = distribution(rng);
  return Eigen::Vector2d(x, y);
}

template <class Distribution, class Engine>
Eigen::Vector3d DrawVector3(Distribution& distribution, Engine& rng) {
  const double z = distribution(rng);
  const double y = distribution(rng);
  const double x = distribution(rng);
  return Eigen::Vector3d(x, y, z);
}

inline Eigen::Vector2d UniformVector2(std::mt19937_64& rng, double lo,
                                      double hi) {
  std::uniform_real_distribution<double> uniform(lo, hi);
  return DrawVector2(uniform, rng);
}

inline Eigen::Vector2d RandomDirection(std::mt19937_64& rng) {
  const double a = Uniform(rng, -M_PI, M_PI);
  return Eigen::Vector2d(std::cos(a), std::sin(a));
}

// A random N x N correlation matrix (SPD, unit diagonal) from B B^T + I/N.
inline Eigen::MatrixXd RandomCorrelation(int n, std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::MatrixXd B(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) B(i, j) = normal(rng);
  }
  Eigen::MatrixXd S = B * B.transpose() / n;
  S.diagonal().array() += 1.0 / n;
  const Eigen::VectorXd d = S.diagonal().cwiseSqrt().cwiseInverse();
  Eigen::MatrixXd K = d.asDiagonal() * S * d.asDiagonal();
  K.diagonal().setOnes();
  return 0.5 * (K + K.transpose());
}

inline Instance GenerateInstance(const InstanceOptions& options,
                                 uint64_t seed) {
  std::mt19937_64 rng(seed);
  const int n = options.num_measurements;
  const double box = options.box_half_width;
  Instance inst;
  inst.full_covariance = options.full_covariance;
  inst.truth.theta = Uniform(rng, -M_PI, M_PI);
  const Eigen::Matrix2d C = RotationMatrix(inst.truth.theta);

  std::vector<Eigen::Vector2d> u(n), r(n);  // r_i: robot 2 in {1}.
  if (options.geometry == Geometry::kRandomWalk) {
    Eigen::Vector2d p = Eigen::Vector2d::Zero();
    if (options.attach_frames_at_first) {
      u[0].setZero();
    } else {
      u[0] = UniformVector2(rng, -box, box);
      p = UniformVector2(rng, -box, box);
    }
    for (int i = 0; i < n; ++i) {
      // The direction is drawn before the length (see DrawVector2).
      if (i > 0) {
        const Eigen::Vector2d direction = RandomDirection(rng);
        u[i] = u[i - 1] +
               Uniform(rng, options.min_step, options.max_step) * direction;
      }
      const Eigen::Vector2d direction = RandomDirection(rng);
      r[i] = u[i] + Uniform(rng, options.min_distance, options.max_distance) *
                        direction;
    }
    if (options.attach_frames_at_first) p = r[0];  // so that v_1 = 0.
    inst.truth.x = p.x();
    inst.truth.y = p.y();
  } else {
    inst.truth.x = Uniform(rng, -box, box);
    inst.truth.y = Uniform(rng, -box, box);
    for (int i = 0; i < n; ++i) {
      u[i] = UniformVector2(rng, -box, box);
      const Eigen::Vector2d v = UniformVector2(rng, -box, box);
      r[i] = inst.truth.Transform(v);
    }
  }

  Eigen::VectorXd sigmas(n);
  for (int i = 0; i < n; ++i) {
    sigmas(i) =
        options.sigma_spread > 1.0
            ? Uniform(rng, options.sigma, options.sigma * options.sigma_spread)
            : options.sigma;
  }
  if (options.full_covariance) {
    Eigen::MatrixXd K = RandomCorrelation(n, rng);
    K = 0.5 * K + 0.5 * Eigen::MatrixXd::Identity(n, n);
    inst.range_covariance = sigmas.asDiagonal() * K * sigmas.asDiagonal();
  } else if (n <= kMaxDenseDiagonal) {
    inst.range_covariance = sigmas.array().square().matrix().asDiagonal();
  }

  inst.true_distances.resize(n);
  inst.measurements.resize(n);
  const Eigen::Vector2d p = inst.truth.translation();
  for (int i = 0; i < n; ++i) {
    RangeMeasurement& m = inst.measurements[i];
    m.u = u[i];
    m.v = C.transpose() * (r[i] - p);
    m.sigma = sigmas(i);
    inst.true_distances(i) = (inst.truth.Transform(m.v) - m.u).norm();
  }

  // Noise n = L g, R = L L^T; redrawn until every range is > 0 (a sensor
  // does not report negative distances).
  Eigen::VectorXd noise = Eigen::VectorXd::Zero(n);
  if (options.add_noise) {
    Eigen::MatrixXd L;
    if (options.full_covariance) L = inst.range_covariance.llt().matrixL();
    std::normal_distribution<double> normal(0.0, 1.0);
    for (int attempt = 0; attempt < 1000; ++attempt) {
      Eigen::VectorXd g(n);
      for (int i = 0; i < n; ++i) g(i) = normal(rng);
      noise = options.full_covariance ? Eigen::VectorXd(L * g)
                                      : Eigen::VectorXd(sigmas.cwiseProduct(g));
      if ((inst.true_distances + noise).minCoeff() > 0.0) break;
    }
  }
  for (int i = 0; i < n; ++i) {
    const double d = inst.true_distances(i);
    const double var = sigmas(i) * sigmas(i);  // R_ii.
    inst.measurements[i].range =
        (!options.add_noise && options.unbiased_squared_ranges)
            ? std::sqrt(d * d + var)
            : d + noise(i);
  }
  return inst;
}

// The size of the scene, independent of where the frames' origins are: the
// largest distance of a u_i (v_i) from the centroid of the u (v), or range.
inline double SceneScale(const std::vector<RangeMeasurement>& ms) {
  Eigen::Vector2d cu = Eigen::Vector2d::Zero(), cv = Eigen::Vector2d::Zero();
  for (const RangeMeasurement& m : ms) {
    cu += m.u;
    cv += m.v;
  }
  cu /= static_cast<double>(ms.size());
  cv /= static_cast<double>(ms.size());
  double scale = 0.0;
  for (const RangeMeasurement& m : ms) {
    scale = std::max({scale, (m.u - cu).norm(), (m.v - cv).norm(), m.range});
  }
  return scale;
}

inline double PositionError(const Pose2& a, const Pose2& b) {
  return (a.translation() - b.translation()).norm();
}

inline double HeadingError(const Pose2& a, const Pose2& b) {
  return std::abs(WrapAngle(a.theta - b.theta));
}

// The SD-WLS cost (13) evaluated straight from the measurements, written
// independently of the library (no data matrix M): e_sd,i = |w_i|^2 - z'_i,
// z'_i = z_i^2 - R_ii (eq. 21), W = R'^-1 with R'_ij = R_ij (4 z_i z_j +
// 2 R_ij) (eq. 22).
class ReferenceSdWls {
 public:
  ReferenceSdWls(const std::vector<RangeMeasurement>& measurements,
                 const Eigen::MatrixXd& range_covariance)
      : ms_(measurements) {
    const int n = static_cast<int>(ms_.size());
    z_sq_.resize(n);
    Eigen::MatrixXd Rp(n, n);
    for (int i = 0; i < n; ++i) {
      z_sq_(i) = ms_[i].range * ms_[i].range - range_covariance(i, i);
      for (int j = 0; j < n; ++j) {
        const double r = range_covariance(i, j);
        Rp(i, j) = r * (4.0 * ms_[i].range * ms_[j].range + 2.0 * r);
      }
    }
    W_ = Rp.ldlt().solve(Eigen::MatrixXd::Identity(n, n));
    W_ = 0.5 * (W_ + W_.transpose()).eval();
  }
  // Diagonal R = diag(sigma_i^2).
  explicit ReferenceSdWls(const std::vector<RangeMeasurement>& measurements)
      : ReferenceSdWls(measurements, DiagonalCovariance(measurements)) {}

  static Eigen::MatrixXd DiagonalCovariance(
      const std::vector<RangeMeasurement>& ms) {
    Eigen::VectorXd var(ms.size());
    for (size_t i = 0; i < ms.size(); ++i) var(i) = ms[i].sigma * ms[i].sigma;
    return var.asDiagonal();
  }

  int size() const { return static_cast<int>(ms_.size()); }
  const Eigen::MatrixXd& weight() const { return W_; }
  const Eigen::VectorXd& squared_ranges() const { return z_sq_; }
  const std::vector<RangeMeasurement>& measurements() const { return ms_; }

  Eigen::VectorXd Residuals(const Pose2& pose) const {
    Eigen::VectorXd e(size());
    const Eigen::Matrix2d C = RotationMatrix(pose.theta);
    for (int i = 0; i < size(); ++i) {
      e(i) = (pose.translation() + C * ms_[i].v - ms_[i].u).squaredNorm() -
             z_sq_(i);
    }
    return e;
  }

  double Cost(const Pose2& pose) const {
    const Eigen::VectorXd e = Residuals(pose);
    return 0.5 * e.dot(W_ * e);
  }

  // 1/2 sum_ij W_ij z'_i z'_j: the cost of predicting every distance as 0, a
  // natural unit of cost for the instance.
  double CostUnit() const { return 0.5 * z_sq_.dot(W_ * z_sq_); }

  // 1/2 sum_ij |W_ij| t_i t_j with t_i = |e_i| + |w_i|^2 + |z'_i|: the size
  // of the terms of (13) before they cancel. Evaluating (13) in floating
  // point, from the residuals or from M, errs by eps (or more) times this.
  double CostTermScale(const Pose2& pose) const {
    const Eigen::Matrix2d C = RotationMatrix(pose.theta);
    Eigen::VectorXd t(size());
    for (int i = 0; i < size(); ++i) {
      const double w2 =
          (pose.translation() + C * ms_[i].v - ms_[i].u).squaredNorm();
      t(i) = std::abs(w2 - z_sq_(i)) + w2 + std::abs(z_sq_(i));
    }
    return 0.5 * t.dot(W_.cwiseAbs() * t);
  }

  // (14a) = e^T W [w_1 .. w_N]^T (2 entries) and (14b) = e^T W [w_i^T J C
  // v_i]_i, divided by the magnitude of their terms with e_j expanded into
  // |w_j|^2 and z'_j: sum_ij |W_ij| (|e_j| + |w_j|^2 + |z'_j|) |w_i| (and
  // |w_i||v_i| for (14b)). Rounding makes this ~1e-16; a root off by a relative
  // delta makes it ~delta.
  Eigen::Vector3d RelativeEq14(const Pose2& pose) const {
    const Eigen::Matrix2d C = RotationMatrix(pose.theta);
    Eigen::Matrix2d J;
    J << 0.0, -1.0, 1.0, 0.0;
    const int n = size();
    Eigen::VectorXd e(n), mag(n), wn(n), wjcv(n), vn(n);
    Eigen::MatrixXd w(2, n);
    for (int i = 0; i < n; ++i) {
      w.col(i) = pose.translation() + C * ms_[i].v - ms_[i].u;
      e(i) = w.col(i).squaredNorm() - z_sq_(i);
      mag(i) = std::abs(e(i)) + w.col(i).squaredNorm() + std::abs(z_sq_(i));
      wn(i) = w.col(i).norm();
      vn(i) = ms_[i].v.norm();
      wjcv(i) = w.col(i).dot(J * C * ms_[i].v);
    }
    const Eigen::VectorXd We = W_ * e;
    const Eigen::VectorXd Wmag = W_.cwiseAbs() * mag;
    const Eigen::Vector2d eq14a = w * We;
    const double eq14b = We.dot(wjcv);
    const double scale_a = Wmag.dot(wn);
    const double scale_b = Wmag.dot(wn.cwiseProduct(vn));
    return Eigen::Vector3d(std::abs(eq14a(0)) / scale_a,
                           std::abs(eq14a(1)) / scale_a,
                           scale_b > 0.0 ? std::abs(eq14b) / scale_b : 0.0);
  }

 private:
  std::vector<RangeMeasurement> ms_;
  Eigen::VectorXd z_sq_;
  Eigen::MatrixXd W_;
};

}  // namespace testing
}  // namespace rangepose

#endif  // RANGEPOSE_TESTING_INSTANCES_H_
