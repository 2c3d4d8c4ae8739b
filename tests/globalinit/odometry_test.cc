// Odometry covariance propagation (checked against Monte Carlo) and the
// SD-WLS second pass (paper Sec. VI).
#include "rangepose/globalinit/odometry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "../../globalinit/src/squared_residual_covariance.h"
#include "rangepose/globalinit/sdwls_solver.h"
#include "rangepose/testing/instances.h"

namespace rangepose {
namespace {

std::vector<Pose2> RandomChain(int n, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> step(0.5, 2.0), turn(-1.0, 1.0);
  std::vector<Pose2> poses = {Pose2{0.3, -0.2, 0.4}};
  for (int k = 1; k < n; ++k) {
    poses.push_back(
        poses.back().Compose(Pose2{step(rng), 0.3 * turn(rng), turn(rng)}));
  }
  return poses;
}

Eigen::Matrix3d RandomCovariance(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  Eigen::Matrix3d A;
  for (int i = 0; i < 9; ++i) A(i / 3, i % 3) = g(rng);
  Eigen::Matrix3d Q =
      1e-4 * (A * A.transpose() + 0.2 * Eigen::Matrix3d::Identity());
  return Q;
}

TEST(OdometryTest, PropagatedCovarianceMatchesMonteCarlo) {
  std::mt19937_64 rng(42);
  const int n = 6;
  const std::vector<Pose2> poses = RandomChain(n, rng);
  std::vector<Eigen::Matrix3d> covariances;
  for (int k = 1; k < n; ++k) covariances.push_back(RandomCovariance(rng));
  Eigen::MatrixXd S, P;
  ASSERT_TRUE(PropagateOdometryCovariance(poses, covariances, &S, &P).ok());

  // Sample noisy increments, compose, and compare the sample covariance.
  const int samples = 40000;
  Eigen::MatrixXd errors(3 * n, samples);
  std::normal_distribution<double> g;
  for (int s = 0; s < samples; ++s) {
    Pose2 x = poses[0];
    errors.block<3, 1>(0, s).setZero();
    for (int k = 1; k < n; ++k) {
      const Pose2 d = Between(poses[k - 1], poses[k]);
      const Eigen::Matrix3d L = covariances[k - 1].llt().matrixL();
      const Eigen::Vector3d noise = L * testing::DrawVector3(g, rng);
      x = x.Compose(Pose2{d.x + noise(0), d.y + noise(1), d.theta + noise(2)});
      errors.block<3, 1>(3 * k, s) << x.x - poses[k].x, x.y - poses[k].y,
          WrapAngle(x.theta - poses[k].theta);
    }
  }
  const Eigen::MatrixXd sample = errors * errors.transpose() / samples;
  const double relative = (sample - S).norm() / S.norm();
  EXPECT_LT(relative, 0.03) << "propagated vs Monte Carlo covariance";
  // Positions are the (x, y) blocks.
  EXPECT_NEAR(P(2, 2), S(3, 3), 1e-15);
  EXPECT_NEAR(P(3, 4), S(4, 6), 1e-15);
  EXPECT_EQ((S.topLeftCorner<3, 3>().norm()), 0.0);  // the first pose is exact
}

TEST(OdometryTest, BadInputGivesStatus) {
  std::mt19937_64 rng(1);
  const std::vector<Pose2> poses = RandomChain(4, rng);
  Eigen::MatrixXd S, P;
  std::vector<Eigen::Matrix3d> too_few(2, Eigen::Matrix3d::Identity());
  EXPECT_FALSE(PropagateOdometryCovariance(poses, too_few, &S, &P).ok());
  std::vector<Eigen::Matrix3d> indefinite(3, Eigen::Matrix3d::Identity());
  indefinite[1](2, 2) = -1.0;
  const Status s = PropagateOdometryCovariance(poses, indefinite, &S, &P);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("positive semi-definite"), std::string::npos);
  std::vector<Eigen::Matrix3d> nan(3, Eigen::Matrix3d::Identity());
  nan[0](0, 1) = std::nan("");
  EXPECT_FALSE(PropagateOdometryCovariance(poses, nan, &S, &P).ok());
}

OdometryPositionCovariance ChainCovariances(int n, double scale,
                                            std::mt19937_64& rng) {
  OdometryPositionCovariance odometry;
  for (Eigen::MatrixXd* out : {&odometry.robot1, &odometry.robot2}) {
    const std::vector<Pose2> chain = RandomChain(n, rng);
    std::vector<Eigen::Matrix3d> q;
    for (int k = 1; k < n; ++k) q.push_back(scale * RandomCovariance(rng));
    EXPECT_TRUE(PropagateOdometryCovariance(chain, q, nullptr, out).ok());
  }
  return odometry;
}

TEST(SecondPassTest, NoiseFreeDataGiveTheTruth) {
  std::mt19937_64 rng(7);
  for (int seed = 0; seed < 30; ++seed) {
    testing::InstanceOptions opt;
    opt.num_measurements = 6;
    opt.sigma = 0.05;
    opt.add_noise = false;
    opt.unbiased_squared_ranges = true;
    const testing::Instance inst = testing::GenerateInstance(opt, 9000 + seed);
    const SdWlsResult first = SolveSdWls(inst.measurements);
    ASSERT_TRUE(first.status.ok());
    const OdometryPositionCovariance odometry =
        ChainCovariances(opt.num_measurements, 10.0, rng);
    const SdWlsResult second =
        SolveSdWlsSecondPass(inst.measurements, nullptr, odometry, first.pose);
    ASSERT_TRUE(second.status.ok()) << second.status.ToString();
    const double scale = testing::SceneScale(inst.measurements);
    EXPECT_LT(testing::PositionError(second.pose, inst.truth) / scale, 1e-9);
    EXPECT_LT(testing::HeadingError(second.pose, inst.truth), 1e-9);
  }
}

TEST(SecondPassTest, ZeroOdometryCovarianceEqualsFirstPass) {
  for (int seed = 0; seed < 30; ++seed) {
    testing::InstanceOptions opt;
    opt.num_measurements = 7;
    opt.sigma = 0.05;
    const testing::Instance inst = testing::GenerateInstance(opt, 9100 + seed);
    const SdWlsResult first = SolveSdWls(inst.measurements);
    ASSERT_TRUE(first.status.ok());
    OdometryPositionCovariance zero;
    zero.robot1 = zero.robot2 = Eigen::MatrixXd::Zero(14, 14);
    const SdWlsResult second =
        SolveSdWlsSecondPass(inst.measurements, nullptr, zero, first.pose);
    ASSERT_TRUE(second.status.ok());
    EXPECT_NEAR(second.pose.x, first.pose.x, 1e-9);
    EXPECT_NEAR(second.pose.y, first.pose.y, 1e-9);
    EXPECT_NEAR(WrapAngle(second.pose.theta - first.pose.theta), 0.0, 1e-9);
    EXPECT_NEAR(second.cost, first.cost, 1e-9 * (1.0 + first.cost));
  }
}

TEST(SecondPassTest, WrongSizeIsAnError) {
  testing::InstanceOptions opt;
  opt.num_measurements = 5;
  const testing::Instance inst = testing::GenerateInstance(opt, 1);
  OdometryPositionCovariance bad;
  bad.robot1 = bad.robot2 = Eigen::MatrixXd::Zero(4, 4);
  const SdWlsResult r =
      SolveSdWlsSecondPass(inst.measurements, nullptr, bad, Pose2{});
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
}

// Chains through the instance's positions with random headings and
// increment covariances.
void ChainsThrough(const std::vector<RangeMeasurement>& ms, double scale,
                   std::mt19937_64& rng, OdometryChain* robot1,
                   OdometryChain* robot2) {
  std::uniform_real_distribution<double> heading(-M_PI, M_PI);
  for (OdometryChain* chain : {robot1, robot2}) {
    chain->poses.clear();
    chain->increment_covariances.clear();
    for (size_t i = 0; i < ms.size(); ++i) {
      const Eigen::Vector2d& p = chain == robot1 ? ms[i].u : ms[i].v;
      chain->poses.push_back(Pose2{p.x(), p.y(), heading(rng)});
      if (i > 0) {
        chain->increment_covariances.push_back(scale * RandomCovariance(rng));
      }
    }
  }
}

OdometryPositionCovariance DenseOf(const OdometryChain& robot1,
                                   const OdometryChain& robot2) {
  OdometryPositionCovariance dense;
  EXPECT_TRUE(PropagateOdometryCovariance(robot1.poses,
                                          robot1.increment_covariances, nullptr,
                                          &dense.robot1)
                  .ok());
  EXPECT_TRUE(PropagateOdometryCovariance(robot2.poses,
                                          robot2.increment_covariances, nullptr,
                                          &dense.robot2)
                  .ok());
  return dense;
}

// The O(N) Kalman whitening and its adjoint against the dense
// R'_eff = D + G_u P_u G_u^T + G_v P_v G_v^T built here from the propagated
// covariances.
TEST(ChainCovarianceTest, WhitenAndSolveMatchDenseCovariance) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 3 + trial % 9;
    std::vector<RangeMeasurement> ms(n);
    std::uniform_real_distribution<double> coordinate(-5.0, 5.0);
    for (RangeMeasurement& m : ms) {
      m.u = testing::DrawVector2(coordinate, rng);
      m.v = testing::DrawVector2(coordinate, rng);
    }
    OdometryChain robot1, robot2;
    ChainsThrough(ms, 30.0, rng, &robot1, &robot2);
    const OdometryPositionCovariance P = DenseOf(robot1, robot2);
    const Pose2 at{coordinate(rng), coordinate(rng), 1.3};
    Eigen::VectorXd d(n);
    for (int i = 0; i < n; ++i) d(i) = 0.01 * (1.0 + i % 3);
    Eigen::MatrixXd Gu = Eigen::MatrixXd::Zero(n, 2 * n), Gv = Gu;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d w = at.Transform(ms[i].v) - ms[i].u;
      Gu.block<1, 2>(i, 2 * i) = -2.0 * w.transpose();
      Gv.block<1, 2>(i, 2 * i) = 2.0 * w.transpose() * at.rotation();
    }
    const Eigen::MatrixXd S = Eigen::MatrixXd(d.asDiagonal()) +
                              Gu * P.robot1 * Gu.transpose() +
                              Gv * P.robot2 * Gv.transpose();
    internal::SquaredResidualCovariance chain =
        internal::SquaredResidualCovariance::Chain(d, robot1, robot2, at);
    chain.Scale(0.25);
    const Eigen::MatrixXd S_scaled = 0.25 * S;
    const Eigen::MatrixXd X = Eigen::MatrixXd::Random(n, 4);
    const Eigen::MatrixXd whitened = chain.Whiten(X);
    const Eigen::MatrixXd gram = whitened.transpose() * whitened;
    const Eigen::MatrixXd expected = X.transpose() * S_scaled.llt().solve(X);
    EXPECT_LT((gram - expected).norm(), 1e-9 * expected.norm()) << trial;
    const Eigen::VectorXd e = X.col(0);
    const Eigen::VectorXd solved = chain.Solve(e);
    const Eigen::VectorXd expected_solved = S_scaled.llt().solve(e);
    EXPECT_LT((solved - expected_solved).norm(), 1e-9 * expected_solved.norm())
        << trial;
    EXPECT_LT((chain.marginal_variances() - S_scaled.diagonal()).norm(),
              1e-12 * S_scaled.diagonal().norm());
    // Whitening is L^-1 for the lower Cholesky factor in time order.
    const Eigen::MatrixXd L = S_scaled.llt().matrixL();
    EXPECT_LT((chain.Whiten(L) - Eigen::MatrixXd::Identity(n, n)).norm(),
              1e-8 * n);
  }
}

TEST(SecondPassTest, ChainFormEqualsDenseForm) {
  std::mt19937_64 rng(21);
  for (int seed = 0; seed < 40; ++seed) {
    testing::InstanceOptions opt;
    opt.num_measurements = 4 + seed % 5;
    opt.sigma = 0.05;
    const testing::Instance inst = testing::GenerateInstance(opt, 9300 + seed);
    const SdWlsResult first = SolveSdWls(inst.measurements);
    ASSERT_TRUE(first.status.ok());
    OdometryChain robot1, robot2;
    ChainsThrough(inst.measurements, 10.0, rng, &robot1, &robot2);
    const SdWlsResult chain = SolveSdWlsSecondPass(inst.measurements, nullptr,
                                                   robot1, robot2, first.pose);
    const SdWlsResult dense = SolveSdWlsSecondPass(
        inst.measurements, nullptr, DenseOf(robot1, robot2), first.pose);
    ASSERT_EQ(chain.status.ok(), dense.status.ok()) << seed;
    if (!dense.status.ok()) continue;
    ASSERT_EQ(chain.stationary_points.size(), dense.stationary_points.size());
    for (size_t k = 0; k < dense.stationary_points.size(); ++k) {
      const Pose2& a = chain.stationary_points[k].pose;
      const Pose2& b = dense.stationary_points[k].pose;
      EXPECT_LT(testing::PositionError(a, b), 1e-8) << seed << " " << k;
      EXPECT_LT(testing::HeadingError(a, b), 1e-8) << seed << " " << k;
      EXPECT_NEAR(chain.stationary_points[k].cost,
                  dense.stationary_points[k].cost,
                  1e-8 * (1.0 + dense.stationary_points[k].cost));
    }
    // With correlated ranges the chain form goes through the dense path.
    const Eigen::MatrixXd R =
        0.0025 * testing::RandomCorrelation(opt.num_measurements, rng);
    const SdWlsResult chain_full =
        SolveSdWlsSecondPass(inst.measurements, &R, robot1, robot2, first.pose);
    const SdWlsResult dense_full = SolveSdWlsSecondPass(
        inst.measurements, &R, DenseOf(robot1, robot2), first.pose);
    ASSERT_EQ(chain_full.status.ok(), dense_full.status.ok());
    if (dense_full.status.ok()) {
      EXPECT_LT(testing::PositionError(chain_full.pose, dense_full.pose),
                1e-12);
    }
  }
}

// 100000 measurements: the chain form never builds an N x N matrix (the
// dense one would need 2 x 1.6e11 bytes for the position covariances).
TEST(SecondPassTest, ChainFormScalesToLongChainsAndKeepsTheTruth) {
  testing::InstanceOptions opt;
  opt.num_measurements = 100000;
  opt.sigma = 0.05;
  opt.add_noise = false;
  opt.unbiased_squared_ranges = true;
  const testing::Instance inst = testing::GenerateInstance(opt, 77);
  std::mt19937_64 rng(5);
  OdometryChain robot1, robot2;
  ChainsThrough(inst.measurements, 1e-3, rng, &robot1, &robot2);
  Pose2 start = inst.truth;
  start.x += 0.05;
  start.theta += 0.02;
  const SdWlsResult r =
      SolveSdWlsSecondPass(inst.measurements, nullptr, robot1, robot2, start);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  const double scale = testing::SceneScale(inst.measurements);
  EXPECT_LT(testing::PositionError(r.pose, inst.truth) / scale, 1e-8);
  EXPECT_LT(testing::HeadingError(r.pose, inst.truth), 1e-8);
}

TEST(SecondPassTest, ChainFormRejectsBadChains) {
  testing::InstanceOptions opt;
  opt.num_measurements = 5;
  const testing::Instance inst = testing::GenerateInstance(opt, 3);
  std::mt19937_64 rng(9);
  OdometryChain robot1, robot2;
  ChainsThrough(inst.measurements, 1.0, rng, &robot1, &robot2);
  OdometryChain moved = robot2;
  moved.poses[3].x += 0.1;
  SdWlsResult r =
      SolveSdWlsSecondPass(inst.measurements, nullptr, robot1, moved, Pose2{});
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("measurements[3]"), std::string::npos)
      << r.status.message();
  OdometryChain short_chain = robot1;
  short_chain.poses.pop_back();
  short_chain.increment_covariances.pop_back();
  r = SolveSdWlsSecondPass(inst.measurements, nullptr, short_chain, robot2,
                           Pose2{});
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  OdometryChain indefinite = robot1;
  indefinite.increment_covariances[1](0, 0) = -1.0;
  r = SolveSdWlsSecondPass(inst.measurements, nullptr, indefinite, robot2,
                           Pose2{});
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("robot 1"), std::string::npos);
  r = SolveSdWlsSecondPass(inst.measurements, nullptr, robot1, robot2,
                           Pose2{std::nan(""), 0.0, 0.0});
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rangepose
