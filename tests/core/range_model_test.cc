// EvaluateRangeResidual and PredictedRange against an independent Eigen
// evaluation of |p + C v - u| and central finite differences.
#include "rangepose/core/range_model.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <random>

namespace rangepose {
namespace {

// r = (|p + C(theta) v - u| - z) / sigma, written independently.
double ReferenceResidual(const Eigen::Vector3d& pose, const Eigen::Vector2d& u,
                         const Eigen::Vector2d& v, double z, double sigma) {
  Eigen::Matrix2d C;
  C << std::cos(pose(2)), -std::sin(pose(2)), std::sin(pose(2)),
      std::cos(pose(2));
  return ((pose.head<2>() + C * v - u).norm() - z) / sigma;
}

// All seven parameters (x, y, theta, ux, uy, vx, vy) as one vector.
using Vector7d = Eigen::Matrix<double, 7, 1>;

double ReferenceResidual(const Vector7d& a, double z, double sigma) {
  return ReferenceResidual(a.head<3>(), a.segment<2>(3), a.tail<2>(), z, sigma);
}

struct RandomCase {
  Vector7d a;  // x, y, theta, ux, uy, vx, vy
  double z, sigma;
};

RandomCase Draw(std::mt19937* rng) {
  std::uniform_real_distribution<double> coordinate(-10.0, 10.0);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  std::uniform_real_distribution<double> positive(0.05, 5.0);
  RandomCase c;
  c.a << coordinate(*rng), coordinate(*rng), angle(*rng), coordinate(*rng),
      coordinate(*rng), coordinate(*rng), coordinate(*rng);
  c.z = positive(*rng) * 3.0;
  c.sigma = positive(*rng);
  return c;
}

RangeResidualTerms Evaluate(const RandomCase& c) {
  return EvaluateRangeResidual(c.a.data(), c.a(3), c.a(4), c.a(5), c.a(6), c.z,
                               1.0 / c.sigma);
}

TEST(RangeModelTest, ResidualMatchesIndependentEvaluation) {
  std::mt19937 rng(20240611);
  for (int trial = 0; trial < 500; ++trial) {
    const RandomCase c = Draw(&rng);
    const RangeResidualTerms t = Evaluate(c);
    const double expected = ReferenceResidual(c.a, c.z, c.sigma);
    EXPECT_NEAR(t.residual, expected, 1e-12 * (1.0 + std::abs(expected)));
    EXPECT_NEAR(t.distance, c.z + expected * c.sigma,
                1e-12 * (1.0 + t.distance));
    EXPECT_EQ(t.c, std::cos(c.a(2)));
    EXPECT_EQ(t.s, std::sin(c.a(2)));
  }
}

TEST(RangeModelTest, JacobiansMatchCentralDifferences) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 500; ++trial) {
    const RandomCase c = Draw(&rng);
    const RangeResidualTerms t = Evaluate(c);
    if (t.distance < 0.1) continue;  // keep away from the kink at |w| = 0
    // dr/d(x, y, theta, ux, uy, vx, vy) from the terms (range_model.h).
    Vector7d analytic;
    analytic << t.nx, t.ny, t.DThetaRelative(), -t.nx, -t.ny, t.DVx(), t.DVy();
    for (int k = 0; k < 7; ++k) {
      const double h = 1e-6;
      Vector7d plus = c.a, minus = c.a;
      plus(k) += h;
      minus(k) -= h;
      const double numeric = (ReferenceResidual(plus, c.z, c.sigma) -
                              ReferenceResidual(minus, c.z, c.sigma)) /
                             (2.0 * h);
      const double scale = 1.0 + std::abs(numeric) + 10.0 / c.sigma;
      EXPECT_NEAR(analytic(k), numeric, 1e-7 * scale)
          << "trial " << trial << ", parameter " << k;
    }
  }
}

TEST(RangeModelTest, GivenCosineAndSineEqualsAngleForm) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 100; ++trial) {
    const RandomCase c = Draw(&rng);
    const RangeResidualTerms a = Evaluate(c);
    const RangeResidualTerms b = EvaluateRangeResidual(
        c.a(0), c.a(1), std::cos(c.a(2)), std::sin(c.a(2)), c.a(3), c.a(4),
        c.a(5), c.a(6), c.z, 1.0 / c.sigma);
    EXPECT_EQ(a.residual, b.residual);
    EXPECT_EQ(a.distance, b.distance);
    EXPECT_EQ(a.nx, b.nx);
    EXPECT_EQ(a.ny, b.ny);
    EXPECT_EQ(a.cvx, b.cvx);
    EXPECT_EQ(a.cvy, b.cvy);
  }
}

TEST(RangeModelTest, ZeroJacobianWhereTheRobotsCoincide) {
  // theta = 0, so C v = v exactly and w = p + v - u = 0 exactly.
  const double x = 1.0, y = -2.0, ux = 1.5, uy = -1.75, vx = 0.5, vy = 0.25;
  const RangeResidualTerms t =
      EvaluateRangeResidual(x, y, 1.0, 0.0, ux, uy, vx, vy, 3.0, 2.0);
  EXPECT_EQ(t.distance, 0.0);
  EXPECT_EQ(t.residual, -6.0);
  EXPECT_EQ(t.nx, 0.0);
  EXPECT_EQ(t.ny, 0.0);
  EXPECT_EQ(t.DThetaRelative(), 0.0);
  EXPECT_EQ(t.DVx(), 0.0);
  EXPECT_EQ(t.DVy(), 0.0);
  const double relative[3] = {x, y, 0.0};
  EXPECT_EQ(PredictedRange(relative, ux, uy, vx, vy), 0.0);
}

TEST(RangeModelTest, PredictedRangeAgrees) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 200; ++trial) {
    const RandomCase c = Draw(&rng);
    const double predicted =
        PredictedRange(c.a.data(), c.a(3), c.a(4), c.a(5), c.a(6));
    // The same operations as the analytic form: the same bits.
    EXPECT_EQ(predicted, Evaluate(c).distance);
    const double expected = ReferenceResidual(c.a, 0.0, 1.0);
    EXPECT_NEAR(predicted, expected, 1e-12 * (1.0 + expected));
  }
}

// A forward-mode dual number, enough for PredictedRange's template (a
// stand-in for ceres::Jet, which core does not depend on).
struct Dual {
  double a = 0.0, d = 0.0;
  Dual() = default;
  Dual(double value, double derivative = 0.0) : a(value), d(derivative) {}
};
Dual operator+(const Dual& p, const Dual& q) { return {p.a + q.a, p.d + q.d}; }
Dual operator-(const Dual& p, const Dual& q) { return {p.a - q.a, p.d - q.d}; }
Dual operator*(const Dual& p, const Dual& q) {
  return {p.a * q.a, p.d * q.a + p.a * q.d};
}
Dual operator-(const Dual& p, double q) { return {p.a - q, p.d}; }
Dual operator*(const Dual& p, double q) { return {p.a * q, p.d * q}; }
Dual cos(const Dual& p) { return {std::cos(p.a), -std::sin(p.a) * p.d}; }
Dual sin(const Dual& p) { return {std::sin(p.a), std::cos(p.a) * p.d}; }
Dual sqrt(const Dual& p) {
  const double r = std::sqrt(p.a);
  return {r, p.d / (2.0 * r)};
}

TEST(RangeModelTest, TemplateDerivativesMatchAnalyticJacobian) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 100; ++trial) {
    const RandomCase c = Draw(&rng);
    const RangeResidualTerms t = EvaluateRangeResidual(
        c.a.data(), c.a(3), c.a(4), c.a(5), c.a(6), c.z, /*inv_sigma=*/1.0);
    if (t.distance < 0.1) continue;
    // Relative pose as duals, u and v as doubles (the fixed-position form).
    for (int k = 0; k < 3; ++k) {
      Dual relative[3] = {Dual(c.a(0)), Dual(c.a(1)), Dual(c.a(2))};
      relative[k].d = 1.0;
      const Dual range =
          PredictedRange(relative, c.a(3), c.a(4), c.a(5), c.a(6));
      const double expected =
          k == 0 ? t.nx : (k == 1 ? t.ny : t.DThetaRelative());
      EXPECT_EQ(range.a, t.distance);
      EXPECT_NEAR(range.d, expected, 1e-12) << trial << " " << k;
    }
    // Everything as duals (the robot-pose form): d/dv_x.
    Dual relative[3] = {Dual(c.a(0)), Dual(c.a(1)), Dual(c.a(2))};
    const Dual range = PredictedRange(relative, Dual(c.a(3)), Dual(c.a(4)),
                                      Dual(c.a(5), 1.0), Dual(c.a(6)));
    EXPECT_NEAR(range.d, t.DVx(), 1e-12) << trial;
  }
}

}  // namespace
}  // namespace rangepose
