// Tests of the squared-distance model (eq. 13, 21-22) and the 8 x 8 data
// matrix M, each against an independent computation from the measurements.
#include "rangepose/globalinit/squared_distance_model.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>
#include <vector>

#include "rangepose/testing/instances.h"

namespace rangepose {
namespace {

using testing::GenerateInstance;
using testing::Geometry;
using testing::Instance;
using testing::InstanceOptions;

// e_sd,i = |p + C v_i - u_i|^2 - z'_i (eq. 13), z'_i = z_i^2 - var_i.
Eigen::VectorXd DirectResiduals(const Instance& inst, const Pose2& pose) {
  const int n = static_cast<int>(inst.measurements.size());
  Eigen::VectorXd e(n);
  const Eigen::Matrix2d C = RotationMatrix(pose.theta);
  for (int i = 0; i < n; ++i) {
    const RangeMeasurement& m = inst.measurements[i];
    const Eigen::Vector2d w = pose.translation() + C * m.v - m.u;
    e(i) = w.squaredNorm() - (m.range * m.range - inst.range_covariance(i, i));
  }
  return e;
}

// R'_ij = R_ij (4 z_i z_j + 2 R_ij), written out here independently.
Eigen::MatrixXd DirectSquaredCovariance(const Instance& inst) {
  const int n = static_cast<int>(inst.measurements.size());
  Eigen::MatrixXd Rp(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const double r = inst.range_covariance(i, j);
      Rp(i, j) =
          r * (4.0 * inst.measurements[i].range * inst.measurements[j].range +
               2.0 * r);
    }
  }
  return Rp;
}

// 1/2 e^T R'^-1 e from the measurements.
double DirectCost(const Instance& inst, const Pose2& pose) {
  const Eigen::VectorXd e = DirectResiduals(inst, pose);
  return 0.5 * e.dot(DirectSquaredCovariance(inst).ldlt().solve(e));
}

// Size of the terms of 1/2 [m;1]^T M [m;1] before they cancel: a bound on
// the rounding error of the lifted evaluation, eps times this.
double CostTermScale(const Instance& inst, const Pose2& pose) {
  const Vector8d m = LiftPose(pose).cwiseAbs();
  const int n = static_cast<int>(inst.measurements.size());
  Eigen::VectorXd t(n);
  for (int i = 0; i < n; ++i) {
    const RangeMeasurement& ms = inst.measurements[i];
    t(i) = LiftedResidualRow(ms.u, ms.v,
                             ms.range * ms.range - inst.range_covariance(i, i))
               .cwiseAbs()
               .dot(m);
  }
  const Eigen::MatrixXd W = DirectSquaredCovariance(inst).inverse();
  return 0.5 * t.dot(W.cwiseAbs() * t);
}

Pose2 RandomPose(std::mt19937_64& rng, double box) {
  std::uniform_real_distribution<double> pos(-box, box), ang(-M_PI, M_PI);
  Pose2 pose;
  pose.x = pos(rng);
  pose.y = pos(rng);
  pose.theta = ang(rng);
  return pose;
}

TEST(SquaredRangeTest, Eq21And22Values) {
  // z' = z^2 - var, R' = var (4 z^2 + 2 var).
  EXPECT_DOUBLE_EQ(SquaredRangeMeasurement(2.0, 0.01), 3.99);
  EXPECT_DOUBLE_EQ(SquaredRangeVariance(2.0, 0.01), 0.01 * (16.0 + 0.02));
  EXPECT_DOUBLE_EQ(SquaredRangeMeasurement(0.5, 0.25), 0.0);
  EXPECT_DOUBLE_EQ(SquaredRangeVariance(0.5, 0.25), 0.25 * (1.0 + 0.5));

  Eigen::Vector3d z(1.0, 2.0, 3.0);
  Eigen::Matrix3d R;
  R << 0.04, 0.01, -0.02,  //
      0.01, 0.09, 0.0,     //
      -0.02, 0.0, 0.16;
  const Eigen::MatrixXd Rp = SquaredRangeCovariance(z, R);
  ASSERT_EQ(Rp.rows(), 3);
  ASSERT_EQ(Rp.cols(), 3);
  EXPECT_DOUBLE_EQ(Rp(0, 0), 0.04 * (4.0 * 1.0 + 0.08));
  EXPECT_DOUBLE_EQ(Rp(0, 1), 0.01 * (4.0 * 2.0 + 0.02));
  EXPECT_DOUBLE_EQ(Rp(1, 0), 0.01 * (4.0 * 2.0 + 0.02));
  EXPECT_DOUBLE_EQ(Rp(0, 2), -0.02 * (4.0 * 3.0 - 0.04));
  EXPECT_DOUBLE_EQ(Rp(1, 2), 0.0);
  EXPECT_DOUBLE_EQ(Rp(2, 2), 0.16 * (4.0 * 9.0 + 0.32));
  for (int i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(Rp(i, i), SquaredRangeVariance(z(i), R(i, i)));
  }
}

// eq. (21)-(22) are the exact moments of z^2 for z = d + n, n ~ N(0, R),
// when evaluated at the true distances d (Isserlis: Cov(n_i^2, n_j^2) =
// 2 R_ij^2). Monte Carlo check, within 5 standard errors.
TEST(SquaredRangeTest, MomentsMatchMonteCarlo) {
  const int n = 3, samples = 400000;
  Eigen::Vector3d d(1.5, 2.0, 0.8);
  Eigen::Matrix3d R;
  R << 0.09, 0.03, -0.02,  //
      0.03, 0.04, 0.01,    //
      -0.02, 0.01, 0.0625;
  const Eigen::Matrix3d L = R.llt().matrixL();
  std::mt19937_64 rng(12345);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<Eigen::Vector3d> sq(samples);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int k = 0; k < samples; ++k) {
    const Eigen::Vector3d g = testing::DrawVector3(normal, rng);
    sq[k] = (d + L * g).array().square();
    mean += sq[k];
  }
  mean /= samples;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int k = 0; k < samples; ++k) {
    cov += (sq[k] - mean) * (sq[k] - mean).transpose();
  }
  cov /= samples - 1;
  const Eigen::MatrixXd Rp = SquaredRangeCovariance(d, R);
  for (int i = 0; i < n; ++i) {
    const double se_mean = std::sqrt(Rp(i, i) / samples);
    EXPECT_NEAR(mean(i) - R(i, i), d(i) * d(i), 5.0 * se_mean) << i;
    for (int j = 0; j < n; ++j) {
      // Standard error of a sample covariance, from the sample itself.
      double s2 = 0.0;
      for (int k = 0; k < samples; ++k) {
        const double t =
            (sq[k](i) - mean(i)) * (sq[k](j) - mean(j)) - cov(i, j);
        s2 += t * t;
      }
      const double se = std::sqrt(s2 / samples / samples);
      EXPECT_NEAR(cov(i, j), Rp(i, j), 5.0 * se) << i << "," << j;
    }
  }
}

TEST(LiftTest, LiftPoseEntries) {
  const Pose2 pose{1.5, -2.0, 0.7};
  const Vector8d m = LiftPose(pose);
  const Eigen::Vector2d q =
      RotationMatrix(0.7).transpose() * Eigen::Vector2d(1.5, -2.0);
  EXPECT_DOUBLE_EQ(m(0), 1.5 * 1.5 + 4.0);
  EXPECT_NEAR(m(1), q.x(), 1e-15);
  EXPECT_NEAR(m(2), q.y(), 1e-15);
  EXPECT_EQ(m(3), 1.5);
  EXPECT_EQ(m(4), -2.0);
  EXPECT_DOUBLE_EQ(m(5), std::cos(0.7));
  EXPECT_DOUBLE_EQ(m(6), std::sin(0.7));
  EXPECT_EQ(m(7), 1.0);
}

// a_i^T m + b_i = |p + C v - u|^2 - z' for random data.
TEST(LiftTest, LiftedRowReproducesResidual) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> uni(-10.0, 10.0);
  for (int k = 0; k < 1000; ++k) {
    const Eigen::Vector2d u = testing::DrawVector2(uni, rng),
                          v = testing::DrawVector2(uni, rng);
    const double z_sq = std::abs(uni(rng)) * 10.0;
    const Pose2 pose = RandomPose(rng, 10.0);
    const double direct = (pose.Transform(v) - u).squaredNorm() - z_sq;
    const Vector8d row = LiftedResidualRow(u, v, z_sq);
    const double lifted = row.dot(LiftPose(pose));
    const double terms = row.cwiseAbs().dot(LiftPose(pose).cwiseAbs());
    EXPECT_NEAR(lifted, direct, 1e-14 * terms) << k;
  }
}

TEST(ResidualsTest, MatchDirectComputation) {
  for (uint64_t seed = 0; seed < 20; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 10;
    opt.sigma = 0.1;
    opt.sigma_spread = 3.0;
    const Instance inst = GenerateInstance(opt, seed);
    std::mt19937_64 rng(seed);
    for (const Pose2& pose : {inst.truth, RandomPose(rng, 5.0)}) {
      const Eigen::VectorXd e = SdWlsResiduals(inst.measurements, pose);
      const Eigen::VectorXd d = DirectResiduals(inst, pose);
      ASSERT_EQ(e.size(), d.size());
      for (int i = 0; i < e.size(); ++i) {
        EXPECT_NEAR(e(i), d(i),
                    1e-12 * (1.0 + std::abs(d(i)) +
                             std::pow(inst.measurements[i].range, 2)))
            << "seed " << seed << " i " << i;
      }
    }
  }
}

// The data matrix reproduces 1/2 sum e_sd,i^2 / R'_ii (diagonal) and
// 1/2 e^T R'^-1 e (full) computed from the measurements.
void CheckDataMatrixCost(const Instance& inst, const Matrix8d& M,
                         uint64_t seed) {
  EXPECT_LE((M - M.transpose()).cwiseAbs().maxCoeff(),
            1e-14 * M.cwiseAbs().maxCoeff());
  Eigen::SelfAdjointEigenSolver<Matrix8d> eig(M);
  EXPECT_GE(eig.eigenvalues().minCoeff(),
            -1e-12 * eig.eigenvalues().cwiseAbs().maxCoeff())
      << "M is not PSD, seed " << seed;
  std::mt19937_64 rng(seed + 1000);
  std::vector<Pose2> poses = {inst.truth};
  for (int k = 0; k < 5; ++k) poses.push_back(RandomPose(rng, 20.0));
  for (const Pose2& pose : poses) {
    const double direct = DirectCost(inst, pose);
    const double lifted = SdWlsCost(M, pose);
    EXPECT_NEAR(lifted, direct,
                1e-12 * CostTermScale(inst, pose) + 1e-12 * direct)
        << "seed " << seed << " pose " << pose.x << " " << pose.y << " "
        << pose.theta;
  }
}

TEST(DataMatrixTest, DiagonalReproducesCost) {
  for (uint64_t seed = 0; seed < 50; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 3 + static_cast<int>(seed % 20);
    opt.sigma = 0.02 + 0.01 * (seed % 7);
    opt.sigma_spread = 4.0;
    opt.geometry = seed % 2 ? Geometry::kWide : Geometry::kRandomWalk;
    const Instance inst = GenerateInstance(opt, seed);
    CheckDataMatrixCost(inst, SdWlsDataMatrix(inst.measurements), seed);
  }
}

TEST(DataMatrixTest, FullReproducesCost) {
  for (uint64_t seed = 0; seed < 50; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 3 + static_cast<int>(seed % 20);
    opt.sigma = 0.02 + 0.01 * (seed % 7);
    opt.sigma_spread = 4.0;
    opt.full_covariance = true;
    opt.geometry = seed % 2 ? Geometry::kWide : Geometry::kRandomWalk;
    const Instance inst = GenerateInstance(opt, seed);
    ASSERT_GT((inst.range_covariance -
               Eigen::MatrixXd(inst.range_covariance.diagonal().asDiagonal()))
                  .cwiseAbs()
                  .maxCoeff(),
              0.0);
    Matrix8d M;
    const Status status =
        SdWlsDataMatrix(inst.measurements, inst.range_covariance, &M);
    ASSERT_TRUE(status.ok()) << status.ToString();
    CheckDataMatrixCost(inst, M, seed);
  }
}

// A diagonal R through the full-covariance path gives the diagonal M.
TEST(DataMatrixTest, FullWithDiagonalCovarianceMatchesDiagonal) {
  for (uint64_t seed = 0; seed < 20; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 8;
    opt.sigma = 0.05;
    opt.sigma_spread = 5.0;
    const Instance inst = GenerateInstance(opt, seed);
    const Matrix8d Md = SdWlsDataMatrix(inst.measurements);
    Matrix8d Mf;
    ASSERT_TRUE(
        SdWlsDataMatrix(inst.measurements, inst.range_covariance, &Mf).ok());
    EXPECT_LE((Md - Mf).cwiseAbs().maxCoeff(), 1e-12 * Md.cwiseAbs().maxCoeff())
        << "seed " << seed;
  }
}

TEST(DataMatrixTest, IndefiniteCovarianceFailsCleanly) {
  InstanceOptions opt;
  opt.num_measurements = 4;
  const Instance inst = GenerateInstance(opt, 3);
  Eigen::MatrixXd R = Eigen::MatrixXd::Identity(4, 4) * 0.01;
  R(0, 1) = R(1, 0) = 0.02;  // |corr| > 1.
  Matrix8d M = Matrix8d::Zero();
  const Status status = SdWlsDataMatrix(inst.measurements, R, &M);
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument) << status.ToString();
  EXPECT_FALSE(status.message().empty());
}

// Termwise magnitude of the gradient J^T M [m;1]: |J|^T |M| |[m;1]|.
Eigen::Vector3d GradientTermScale(const Matrix8d& M, const Pose2& pose) {
  const double h = 1e-7;
  Eigen::Matrix<double, 8, 3> J;
  for (int k = 0; k < 3; ++k) {
    Pose2 a = pose, b = pose;
    (k == 0 ? a.x : k == 1 ? a.y : a.theta) += h;
    (k == 0 ? b.x : k == 1 ? b.y : b.theta) -= h;
    J.col(k) = (LiftPose(a) - LiftPose(b)) / (2 * h);
  }
  return J.cwiseAbs().transpose() * M.cwiseAbs() * LiftPose(pose).cwiseAbs();
}

TEST(DerivativesTest, GradientAndHessianMatchFiniteDifferences) {
  for (uint64_t seed = 0; seed < 40; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 4 + static_cast<int>(seed % 10);
    opt.sigma = 0.1;
    opt.full_covariance = seed % 2;
    opt.geometry = seed % 4 < 2 ? Geometry::kWide : Geometry::kRandomWalk;
    opt.box_half_width = 2.0;
    const Instance inst = GenerateInstance(opt, seed);
    Matrix8d M;
    ASSERT_TRUE(
        SdWlsDataMatrix(inst.measurements, inst.range_covariance, &M).ok());
    std::mt19937_64 rng(seed);
    for (const Pose2& pose : {inst.truth, RandomPose(rng, 3.0)}) {
      Eigen::Vector3d g;
      Eigen::Matrix3d H;
      const double f = SdWlsCostDerivatives(M, pose, &g, &H);
      EXPECT_NEAR(f, SdWlsCost(M, pose), 1e-14 * std::abs(f));
      Eigen::Vector3d g_only;
      EXPECT_EQ(SdWlsCostDerivatives(M, pose, &g_only), f);
      EXPECT_EQ(g_only, g);
      EXPECT_LE((H - H.transpose()).cwiseAbs().maxCoeff(),
                1e-14 * H.cwiseAbs().maxCoeff());

      const Eigen::Vector3d scale = GradientTermScale(M, pose);
      const double h = 1e-5;
      Eigen::Vector3d g_fd;
      Eigen::Matrix3d H_fd;
      for (int k = 0; k < 3; ++k) {
        Pose2 a = pose, b = pose;
        (k == 0 ? a.x : k == 1 ? a.y : a.theta) += h;
        (k == 0 ? b.x : k == 1 ? b.y : b.theta) -= h;
        g_fd(k) = (SdWlsCost(M, a) - SdWlsCost(M, b)) / (2 * h);
        Eigen::Vector3d ga, gb;
        SdWlsCostDerivatives(M, a, &ga);
        SdWlsCostDerivatives(M, b, &gb);
        H_fd.col(k) = (ga - gb) / (2 * h);
      }
      // Central differences: truncation ~ h^2 |F'''|, rounding ~ eps F / h,
      // both below 1e-8 of the term scale at this (unit) scene size.
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(g(k), g_fd(k), 1e-8 * scale(k))
            << "seed " << seed << " component " << k;
        for (int l = 0; l < 3; ++l) {
          EXPECT_NEAR(H(k, l), H_fd(k, l),
                      1e-7 * (H.cwiseAbs().maxCoeff() + scale.maxCoeff()))
              << "seed " << seed << " H(" << k << "," << l << ")";
        }
      }
    }
  }
}

// The gradient of (13) equals 2 [(14a); (14b)] computed from the data.
TEST(DerivativesTest, GradientIsTwiceEq14) {
  for (uint64_t seed = 0; seed < 20; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 6;
    opt.sigma = 0.2;
    opt.full_covariance = seed % 2;
    const Instance inst = GenerateInstance(opt, seed);
    Matrix8d M;
    ASSERT_TRUE(
        SdWlsDataMatrix(inst.measurements, inst.range_covariance, &M).ok());
    std::mt19937_64 rng(seed);
    const Pose2 pose = RandomPose(rng, 4.0);
    const Eigen::VectorXd We =
        DirectSquaredCovariance(inst).ldlt().solve(DirectResiduals(inst, pose));
    Eigen::Matrix2d Jm;
    Jm << 0, -1, 1, 0;
    const Eigen::Matrix2d C = RotationMatrix(pose.theta);
    Eigen::Vector3d eq14 = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < inst.measurements.size(); ++i) {
      const RangeMeasurement& m = inst.measurements[i];
      const Eigen::Vector2d w = pose.translation() + C * m.v - m.u;
      eq14.head<2>() += We(i) * w;
      eq14(2) += We(i) * w.dot(Jm * C * m.v);
    }
    Eigen::Vector3d g;
    SdWlsCostDerivatives(M, pose, &g);
    const Eigen::Vector3d scale = GradientTermScale(M, pose);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(g(k), 2.0 * eq14(k), 1e-12 * scale(k)) << "seed " << seed;
    }
  }
}

}  // namespace
}  // namespace rangepose
