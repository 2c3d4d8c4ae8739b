// Odometry covariance propagation (checked against Monte Carlo) and the
// SD-WLS second pass (paper Sec. VI).
#include "rangepose/globalinit/odometry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "globalinit/test_instances.h"
#include "rangepose/globalinit/sdwls_solver.h"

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
      const Eigen::Vector3d noise = L * Eigen::Vector3d(g(rng), g(rng), g(rng));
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

}  // namespace
}  // namespace rangepose
