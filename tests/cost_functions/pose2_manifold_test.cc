#include "rangepose/cost_functions/pose2_manifold.h"

#include <ceres/numeric_diff_cost_function.h>
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <random>

#include "rangepose/core/types.h"

namespace rangepose {
namespace {

// The invariants of ceres/manifold_test_utils.h (Hertzberg et al. 2011),
// written out because that header needs gmock, which these tests do not link.

Eigen::Vector3d Plus(const Pose2Manifold& m, const Eigen::Vector3d& x,
                     const Eigen::Vector3d& delta) {
  Eigen::Vector3d out;
  EXPECT_TRUE(m.Plus(x.data(), delta.data(), out.data()));
  return out;
}

Eigen::Vector3d Minus(const Pose2Manifold& m, const Eigen::Vector3d& y,
                      const Eigen::Vector3d& x) {
  Eigen::Vector3d out;
  EXPECT_TRUE(m.Minus(y.data(), x.data(), out.data()));
  return out;
}

// Equal as poses: positions equal, headings equal modulo 2 pi.
void ExpectSamePose(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                    double tolerance = 1e-12) {
  EXPECT_NEAR(a.x(), b.x(), tolerance);
  EXPECT_NEAR(a.y(), b.y(), tolerance);
  EXPECT_NEAR(WrapAngle(a.z() - b.z()), 0.0, tolerance);
}

Eigen::Vector3d RandomPose(std::mt19937_64& rng, double angle_range) {
  std::uniform_real_distribution<double> pos(-10.0, 10.0);
  std::uniform_real_distribution<double> ang(-angle_range, angle_range);
  // Drawn last to first, never inside one call (argument order is
  // unspecified in C++).
  const double theta = ang(rng);
  const double y = pos(rng);
  return Eigen::Vector3d(pos(rng), y, theta);
}

TEST(Pose2ManifoldTest, Sizes) {
  const Pose2Manifold m;
  EXPECT_EQ(m.AmbientSize(), 3);
  EXPECT_EQ(m.TangentSize(), 3);
}

TEST(Pose2ManifoldTest, InvariantsHoldAtRandomPoints) {
  const Pose2Manifold m;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    std::mt19937_64 rng(seed);
    for (int trial = 0; trial < 50; ++trial) {
      const Eigen::Vector3d x = RandomPose(rng, M_PI);
      const Eigen::Vector3d y = RandomPose(rng, 20.0);     // Unwrapped heading.
      const Eigen::Vector3d delta = RandomPose(rng, 3.0);  // |dtheta| < pi.
      const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
      ExpectSamePose(Plus(m, x, zero), x);
      EXPECT_LT(Minus(m, x, x).norm(), 1e-15);
      // Minus(Plus(x, delta), x) == delta for |dtheta| < pi.
      EXPECT_LT((Minus(m, Plus(m, x, delta), x) - delta).norm(), 1e-12);
      // Plus(x, Minus(y, x)) == y modulo 2 pi.
      ExpectSamePose(Plus(m, x, Minus(m, y, x)), y);
      // Results are wrapped.
      EXPECT_LE(std::abs(Plus(m, x, delta).z()), M_PI);
      EXPECT_LE(std::abs(Minus(m, y, x).z()), M_PI);
    }
  }
}

TEST(Pose2ManifoldTest, WrapsAtPlusMinusPi) {
  const Pose2Manifold m;
  const Eigen::Vector3d x(1.0, 2.0, 3.0);
  const Eigen::Vector3d p = Plus(m, x, Eigen::Vector3d(0.5, -0.5, 0.5));
  EXPECT_DOUBLE_EQ(p.x(), 1.5);
  EXPECT_DOUBLE_EQ(p.y(), 1.5);
  EXPECT_NEAR(p.z(), 3.5 - 2.0 * M_PI, 1e-15);
  // From 3.0 to -3.0 is +0.283 rad across the seam, not -6 rad.
  const Eigen::Vector3d d =
      Minus(m, Eigen::Vector3d(0.0, 0.0, -3.0), Eigen::Vector3d(0, 0, 3.0));
  EXPECT_NEAR(d.z(), 2.0 * M_PI - 6.0, 1e-15);
  EXPECT_NEAR(
      Minus(m, Eigen::Vector3d(0, 0, 3.0), Eigen::Vector3d(0, 0, -3.0)).z(),
      6.0 - 2.0 * M_PI, 1e-15);
  // Exactly pi stays pi, -pi maps to pi (the range is (-pi, pi]).
  EXPECT_DOUBLE_EQ(
      Plus(m, Eigen::Vector3d(0, 0, M_PI), Eigen::Vector3d::Zero()).z(), M_PI);
  EXPECT_DOUBLE_EQ(
      Plus(m, Eigen::Vector3d(0, 0, -M_PI), Eigen::Vector3d::Zero()).z(), M_PI);
  // Many turns.
  EXPECT_NEAR(
      Plus(m, Eigen::Vector3d(0, 0, 0.1), Eigen::Vector3d(0, 0, 10.0 * M_PI))
          .z(),
      0.1, 1e-13);
}

// Numeric derivative of Plus(x, .) at 0 and of Minus(., x) at x.
struct PlusAt {
  explicit PlusAt(const Eigen::Vector3d& x) : x(x) {}
  bool operator()(const double* delta, double* out) const {
    return Pose2Manifold().Plus(x.data(), delta, out);
  }
  Eigen::Vector3d x;
};
struct MinusAt {
  explicit MinusAt(const Eigen::Vector3d& x) : x(x) {}
  bool operator()(const double* y, double* out) const {
    return Pose2Manifold().Minus(y, x.data(), out);
  }
  Eigen::Vector3d x;
};

TEST(Pose2ManifoldTest, JacobiansMatchNumericDerivatives) {
  const Pose2Manifold m;
  std::mt19937_64 rng(9);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d x = RandomPose(rng, 3.0);  // Away from the seam.
    Eigen::Matrix<double, 3, 3, Eigen::RowMajor> plus_j, minus_j, num_plus,
        num_minus;
    ASSERT_TRUE(m.PlusJacobian(x.data(), plus_j.data()));
    ASSERT_TRUE(m.MinusJacobian(x.data(), minus_j.data()));
    const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
    Eigen::Vector3d out;
    const double* p0[1] = {zero.data()};
    double* j0[1] = {num_plus.data()};
    ceres::NumericDiffCostFunction<PlusAt, ceres::CENTRAL, 3, 3>(new PlusAt(x))
        .Evaluate(p0, out.data(), j0);
    const double* p1[1] = {x.data()};
    double* j1[1] = {num_minus.data()};
    ceres::NumericDiffCostFunction<MinusAt, ceres::CENTRAL, 3, 3>(
        new MinusAt(x))
        .Evaluate(p1, out.data(), j1);
    EXPECT_LT((plus_j - num_plus).norm(), 1e-8);
    EXPECT_LT((minus_j - num_minus).norm(), 1e-8);
    EXPECT_LT((minus_j * plus_j - Eigen::Matrix3d::Identity()).norm(), 1e-15);
  }
}

TEST(Pose2ManifoldTest, NonFiniteStepIsRejected) {
  const Pose2Manifold m;
  const Eigen::Vector3d x(0.0, 0.0, 0.0);
  Eigen::Vector3d out;
  const Eigen::Vector3d bad(NAN, 0.0, 0.0);
  EXPECT_FALSE(m.Plus(x.data(), bad.data(), out.data()));
}

}  // namespace
}  // namespace rangepose
