#include "rangepose/cost_functions/team_range_residual.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "rangepose/core/types.h"
#include "rangepose/cost_functions/range_residual.h"

namespace rangepose {
namespace {

double U(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

struct Case {
  double blocks[4][3];
  double bias = 0.0;
  Eigen::Vector2d antenna_a, antenna_b;
  double range = 0.0, sigma = 0.0;
};

Case RandomCase(std::mt19937_64& rng) {
  Case c;
  for (auto& b : c.blocks) {
    b[0] = U(rng, -4, 4);
    b[1] = U(rng, -4, 4);
    b[2] = U(rng, -M_PI, M_PI);
  }
  c.bias = U(rng, -0.3, 0.3);
  c.antenna_a = Eigen::Vector2d(U(rng, -0.4, 0.4), U(rng, -0.4, 0.4));
  c.antenna_b = Eigen::Vector2d(U(rng, -0.4, 0.4), U(rng, -0.4, 0.4));
  c.range = U(rng, 1, 6);
  c.sigma = U(rng, 0.02, 0.2);
  return c;
}

// Independent: the antenna through Pose2 composition, F (x (+) a).
double Direct(const Case& c) {
  auto pose = [](const double* p) { return Pose2{p[0], p[1], p[2]}; };
  const Eigen::Vector2d qa =
      pose(c.blocks[0]).Transform(pose(c.blocks[1]).Transform(c.antenna_a));
  const Eigen::Vector2d qb =
      pose(c.blocks[2]).Transform(pose(c.blocks[3]).Transform(c.antenna_b));
  return ((qa - qb).norm() + c.bias - c.range) / c.sigma;
}

std::unique_ptr<ceres::CostFunction> Make(const Case& c, bool bias) {
  ceres::CostFunction* cost = nullptr;
  EXPECT_TRUE(TeamRangeResidual::Create(c.range, c.sigma, c.antenna_a,
                                        c.antenna_b, bias, &cost)
                  .ok());
  return std::unique_ptr<ceres::CostFunction>(cost);
}

TEST(TeamRangeResidualTest, MatchesPoseComposition) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 50; ++trial) {
    const Case c = RandomCase(rng);
    auto cost = Make(c, true);
    const double* p[5] = {c.blocks[0], c.blocks[1], c.blocks[2], c.blocks[3],
                          &c.bias};
    double r = NAN;
    ASSERT_TRUE(cost->Evaluate(p, &r, nullptr));
    EXPECT_NEAR(r, Direct(c), 1e-10);
    EXPECT_NEAR(TeamRangeResidual::Residual(
                    c.range, c.sigma, c.antenna_a, c.antenna_b, c.blocks[0],
                    c.blocks[1], c.blocks[2], c.blocks[3], c.bias),
                r, 1e-12);
    // Without the bias block: the bias is 0.
    Case no_bias = c;
    no_bias.bias = 0.0;
    auto plain = Make(c, false);
    ASSERT_TRUE(plain->Evaluate(p, &r, nullptr));
    EXPECT_NEAR(r, Direct(no_bias), 1e-10);
  }
}

// Analytic Jacobians against central finite differences of the independent
// formula, every block and every coordinate (the lever arm's rotation with
// the pose heading and the frame heading included).
TEST(TeamRangeResidualTest, JacobiansMatchFiniteDifferences) {
  std::mt19937_64 rng(12);
  for (int trial = 0; trial < 50; ++trial) {
    Case c = RandomCase(rng);
    for (bool with_bias : {false, true}) {
      auto cost = Make(c, with_bias);
      const double* p[5] = {c.blocks[0], c.blocks[1], c.blocks[2], c.blocks[3],
                            &c.bias};
      std::vector<double> storage(13);
      double* jac[5] = {&storage[0], &storage[3], &storage[6], &storage[9],
                        &storage[12]};
      double r = NAN;
      ASSERT_TRUE(cost->Evaluate(p, &r, jac));
      const double h = 1e-6;
      for (int b = 0; b < 4; ++b) {
        for (int k = 0; k < 3; ++k) {
          Case plus = c, minus = c;
          plus.blocks[b][k] += h;
          minus.blocks[b][k] -= h;
          if (!with_bias) plus.bias = minus.bias = 0.0;
          const double fd = (Direct(plus) - Direct(minus)) / (2 * h);
          EXPECT_NEAR(jac[b][k], fd, 1e-6 * (1.0 + std::abs(fd)))
              << "trial " << trial << " block " << b << " coordinate " << k;
        }
      }
      if (with_bias) {
        Case plus = c, minus = c;
        plus.bias += h;
        minus.bias -= h;
        EXPECT_NEAR(jac[4][0], (Direct(plus) - Direct(minus)) / (2 * h), 1e-6);
      }
    }
  }
}

// The lever arm matters: a heading change of the node moves the antenna, so
// with a non-zero antenna the pose heading's Jacobian is non-zero.
TEST(TeamRangeResidualTest, LeverArmRotatesWithThePose) {
  Case c;
  for (auto& b : c.blocks) b[0] = b[1] = b[2] = 0.0;
  c.blocks[2][0] = 3.0;  // robot b 3 m along x
  c.antenna_a = Eigen::Vector2d(0.0, 0.2);
  c.antenna_b = Eigen::Vector2d::Zero();
  c.range = 3.0;
  c.sigma = 0.1;
  auto cost = Make(c, false);
  const double* p[4] = {c.blocks[0], c.blocks[1], c.blocks[2], c.blocks[3]};
  double storage[12];
  double* jac[4] = {storage, storage + 3, storage + 6, storage + 9};
  double r = NAN;
  ASSERT_TRUE(cost->Evaluate(p, &r, jac));
  EXPECT_NEAR(r, (std::hypot(3.0, 0.2) - 3.0) / 0.1, 1e-12);
  EXPECT_GT(std::abs(jac[1][2]), 1.0);  // d/dphi_a: the antenna swings
  EXPECT_EQ(jac[3][2], 0.0);            // no lever arm on b
}

// The two-robot antenna residual (range_residual.h): relative pose, robot-1
// pose, robot-2 pose; u = t1 + C1 a1, v = t2 + C2 a2, r = (|p + C v - u| -
// z) / sigma. Values against Pose2 composition, Jacobians against central
// differences.
TEST(TeamRangeResidualTest, TwoRobotAntennaResidualMatchesFiniteDifferences) {
  std::mt19937_64 rng(13);
  for (int trial = 0; trial < 50; ++trial) {
    Case c = RandomCase(rng);
    std::unique_ptr<ceres::CostFunction> cost(
        CreateAntennaRangeResidual(c.range, c.sigma, c.antenna_a, c.antenna_b));
    ASSERT_NE(cost, nullptr);
    auto direct = [&](const Case& k) {
      auto pose = [](const double* p) { return Pose2{p[0], p[1], p[2]}; };
      const Eigen::Vector2d u = pose(k.blocks[1]).Transform(k.antenna_a);
      const Eigen::Vector2d v = pose(k.blocks[2]).Transform(k.antenna_b);
      return ((pose(k.blocks[0]).Transform(v) - u).norm() - k.range) / k.sigma;
    };
    const double* p[3] = {c.blocks[0], c.blocks[1], c.blocks[2]};
    double storage[9];
    double* jac[3] = {storage, storage + 3, storage + 6};
    double r = NAN;
    ASSERT_TRUE(cost->Evaluate(p, &r, jac));
    EXPECT_NEAR(r, direct(c), 1e-10);
    const double h = 1e-6;
    for (int b = 0; b < 3; ++b) {
      for (int k = 0; k < 3; ++k) {
        Case plus = c, minus = c;
        plus.blocks[b][k] += h;
        minus.blocks[b][k] -= h;
        const double fd = (direct(plus) - direct(minus)) / (2 * h);
        EXPECT_NEAR(jac[b][k], fd, 1e-6 * (1.0 + std::abs(fd)));
      }
    }
  }
  EXPECT_EQ(CreateAntennaRangeResidual(1.0, 0.1, Eigen::Vector2d(NAN, 0),
                                       Eigen::Vector2d::Zero()),
            nullptr);
}

TEST(TeamRangeResidualTest, RejectsBadInput) {
  ceres::CostFunction* cost = nullptr;
  const Eigen::Vector2d zero = Eigen::Vector2d::Zero();
  EXPECT_FALSE(
      TeamRangeResidual::Create(-1.0, 0.1, zero, zero, false, &cost).ok());
  EXPECT_FALSE(
      TeamRangeResidual::Create(1.0, 0.0, zero, zero, false, &cost).ok());
  EXPECT_FALSE(TeamRangeResidual::Create(1.0, 0.1, Eigen::Vector2d(NAN, 0.0),
                                         zero, false, &cost)
                   .ok());
  EXPECT_EQ(cost, nullptr);
}

}  // namespace
}  // namespace rangepose
