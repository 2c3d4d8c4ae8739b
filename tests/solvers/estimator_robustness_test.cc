// Ambiguity and degeneracy reporting of rangepose::Estimate: every listed
// minimum is checked against an independent evaluation of the cost (5), its
// own covariance against a finite-difference (J^T J)^-1, and degenerate
// motion against the unobservable status.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "rangepose/solvers/estimator.h"
#include "rangepose/testing/instances.h"
#include "rangepose/testing/outlier_instances.h"

namespace rangepose {
namespace {

using testing::DrawVector2;
using testing::GenerateInstance;
using testing::Instance;
using testing::InstanceOptions;

// Whitened range residuals (|p + C v_i - u_i| - z_i) / sigma_i, eq. (5).
Eigen::VectorXd Residuals(const std::vector<RangeMeasurement>& ms,
                          const Eigen::Vector3d& x) {
  const Pose2 pose{x(0), x(1), x(2)};
  Eigen::VectorXd r(ms.size());
  for (size_t i = 0; i < ms.size(); ++i) {
    r(i) = ((pose.Transform(ms[i].v) - ms[i].u).norm() - ms[i].range) /
           ms[i].sigma;
  }
  return r;
}

double Cost(const std::vector<RangeMeasurement>& ms, const Pose2& pose) {
  return 0.5 * Residuals(ms, Eigen::Vector3d(pose.x, pose.y, pose.theta))
                   .squaredNorm();
}

// (J^T J)^-1 with a central-difference Jacobian.
Eigen::Matrix3d FiniteDifferenceCovariance(
    const std::vector<RangeMeasurement>& ms, const Pose2& pose) {
  const Eigen::Vector3d x(pose.x, pose.y, pose.theta);
  Eigen::MatrixXd J(ms.size(), 3);
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d step = Eigen::Vector3d::Zero();
    step(k) = 1e-6;
    J.col(k) = (Residuals(ms, x + step) - Residuals(ms, x - step)) / 2e-6;
  }
  return (J.transpose() * J).inverse();
}

// A local minimum: no neighbour on a small 3 x 3 x 3 stencil (scaled by the
// covariance) has a lower cost.
bool IsLocalMinimum(const std::vector<RangeMeasurement>& ms, const Pose2& pose,
                    const Eigen::Matrix3d& covariance) {
  const double cost = Cost(ms, pose);
  const Eigen::Vector3d sd = covariance.diagonal().cwiseSqrt();
  for (int i = -1; i <= 1; ++i)
    for (int j = -1; j <= 1; ++j)
      for (int k = -1; k <= 1; ++k) {
        if (i == 0 && j == 0 && k == 0) continue;
        const Pose2 q{pose.x + 1e-3 * i * sd(0), pose.y + 1e-3 * j * sd(1),
                      pose.theta + 1e-3 * k * sd(2)};
        if (Cost(ms, q) < cost - 1e-12 * (1.0 + cost)) return false;
      }
  return true;
}

double Mahalanobis2(const Pose2& a, const Pose2& b,
                    const Eigen::Matrix3d& covariance) {
  const Eigen::Vector3d d(a.x - b.x, a.y - b.y, WrapAngle(a.theta - b.theta));
  return d.dot(covariance.ldlt().solve(d));
}

EstimationProblem PapersSetting(uint64_t seed, Instance* instance) {
  InstanceOptions opt;
  opt.num_measurements = 5;
  opt.sigma = 0.05;
  *instance = GenerateInstance(opt, seed);
  EstimationProblem problem;
  problem.measurements = instance->measurements;
  return problem;
}

// Every listed minimum is a distinct local minimum of (5) with its own
// covariance, within the stated chi-square threshold of the best and
// outside the best one's 3-sigma region.
TEST(EstimatorAmbiguityTest, ListedMinimaAreDistinctNearOptimalLocalMinima) {
  constexpr double kThreshold = 11.345;  // chi2_3^-1(0.99)
  int ambiguous = 0;
  for (uint64_t seed = 0; seed < 400; ++seed) {
    Instance inst;
    const EstimationProblem problem = PapersSetting(7000 + seed, &inst);
    const EstimateResult r = Estimate(problem);
    if (r.status.code() != StatusCode::kAmbiguous) {
      ASSERT_TRUE(r.status.ok())
          << "seed " << 7000 + seed << ": " << r.status.ToString();
      ASSERT_EQ(r.minima.size(), 1u);
      continue;
    }
    ++ambiguous;
    SCOPED_TRACE("seed " + std::to_string(7000 + seed));
    ASSERT_GE(r.minima.size(), 2u);
    EXPECT_EQ(r.minima[0].pose.x, r.pose.x);
    EXPECT_EQ(r.minima[0].pose.theta, r.pose.theta);
    EXPECT_TRUE(r.has_covariance);
    for (size_t k = 0; k < r.minima.size(); ++k) {
      const EstimateMinimum& m = r.minima[k];
      EXPECT_NEAR(m.cost, Cost(problem.measurements, m.pose),
                  1e-9 * (1.0 + m.cost));
      ASSERT_TRUE(m.has_covariance);
      const Eigen::Matrix3d reference =
          FiniteDifferenceCovariance(problem.measurements, m.pose);
      EXPECT_LT((m.covariance - reference).norm(), 1e-5 * reference.norm());
      EXPECT_TRUE(IsLocalMinimum(problem.measurements, m.pose, m.covariance));
      EXPECT_LT(2.0 * (m.cost - r.minima[0].cost), kThreshold);
      if (k == 0) continue;
      EXPECT_GE(m.cost, r.minima[k - 1].cost);
      EXPECT_GE(Mahalanobis2(m.pose, r.minima[0].pose, r.minima[0].covariance),
                14.16);
    }
  }
  std::printf("[ ambiguity ] %d of 400 paper-setting trials ambiguous\n",
              ambiguous);
  EXPECT_GT(ambiguous, 0);  // the check above must have run
  EXPECT_LT(ambiguous, 40);
}

// ambiguity_probability = 0 switches the check off without changing the
// answer; a higher probability flags a superset of the trials.
TEST(EstimatorAmbiguityTest, ThresholdOffKeepsTheAnswerAndIsMonotone) {
  EstimatorOptions off, strict;
  off.ambiguity_probability = 0.0;
  strict.ambiguity_probability = 0.999;
  int flagged = 0, flagged_strict = 0;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    Instance inst;
    const EstimationProblem problem = PapersSetting(7000 + seed, &inst);
    const EstimateResult a = Estimate(problem);
    const EstimateResult b = Estimate(problem, off);
    const EstimateResult c = Estimate(problem, strict);
    ASSERT_TRUE(b.status.ok()) << "seed " << 7000 + seed;
    EXPECT_EQ(b.minima.size(), 1u);
    EXPECT_NEAR(a.pose.x, b.pose.x, 1e-9);
    EXPECT_NEAR(a.pose.y, b.pose.y, 1e-9);
    EXPECT_NEAR(WrapAngle(a.pose.theta - b.pose.theta), 0.0, 1e-9);
    const bool is_a = a.status.code() == StatusCode::kAmbiguous;
    const bool is_c = c.status.code() == StatusCode::kAmbiguous;
    flagged += is_a;
    flagged_strict += is_c;
    if (is_a) {
      EXPECT_TRUE(is_c) << "seed " << 7000 + seed;
    }
  }
  EXPECT_GE(flagged_strict, flagged);
}

// Rigid formation with a deviation well inside the range noise, with and
// without noise: never a confident answer.
TEST(EstimatorDegeneracyTest, NearRigidFormationIsUnobservable) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int seed = 0; seed < 40; ++seed) {
    Instance inst;
    EstimationProblem problem = PapersSetting(8000 + seed, &inst);
    const Eigen::Vector2d offset =
        inst.truth.Transform(problem.measurements[0].v) -
        problem.measurements[0].u;
    for (RangeMeasurement& m : problem.measurements) {
      // u_i = R v_i + t up to 0.2 sigma.
      m.v = inst.truth.Inverse().Transform(m.u + offset) +
            0.01 * DrawVector2(normal, rng);
      m.range = (inst.truth.Transform(m.v) - m.u).norm() +
                (seed % 2 ? 0.05 * normal(rng) : 0.0);
    }
    const EstimateResult r = Estimate(problem);
    EXPECT_EQ(r.status.code(), StatusCode::kUnobservable)
        << "seed " << 8000 + seed << ": " << r.status.ToString();
    EXPECT_NE(r.status.message().find("rigid formation"), std::string::npos);
    EXPECT_FALSE(r.has_covariance);
  }
}

// Near rigid formation over many measurements (N = 40): departures from a
// rigid fit of 0.7 range sigma RMS are refused as a rigid formation,
// although 4.5 sigma in total (tried: judged by the information instead,
// 30 of 30 got a covariance and only 10 held the truth in their 0.999
// region); at 2.8 sigma RMS a confident answer holds the truth.
TEST(EstimatorDegeneracyTest, NearRigidFormationOverManyMeasurements) {
  std::mt19937_64 rng(6);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (const double departure : {0.025, 0.1}) {  // m per axis
    int refused = 0, answered = 0, inside = 0;
    for (int seed = 0; seed < 30; ++seed) {
      InstanceOptions opt;
      opt.num_measurements = 40;
      opt.sigma = 0.05;
      const Instance inst = GenerateInstance(opt, 8100 + seed);
      EstimationProblem problem;
      problem.measurements = inst.measurements;
      const Eigen::Vector2d offset =
          inst.truth.Transform(problem.measurements[0].v) -
          problem.measurements[0].u;
      for (RangeMeasurement& m : problem.measurements) {
        m.v = inst.truth.Inverse().Transform(m.u + offset) +
              departure * DrawVector2(normal, rng);
        m.range = (inst.truth.Transform(m.v) - m.u).norm() + 0.05 * normal(rng);
      }
      const EstimateResult r = Estimate(problem);
      refused +=
          r.status.message().find("rigid formation") != std::string::npos;
      if ((r.status.ok() || r.status.code() == StatusCode::kAmbiguous) &&
          r.has_covariance) {
        ++answered;
        inside += Mahalanobis2(r.pose, inst.truth, r.covariance) < 16.27;
      }
    }
    std::printf(
        "[ near rigid, N = 40, %.3f m per axis ] %d of 30 refused as "
        "rigid, %d answered, truth inside the 0.999 region in %d\n",
        departure, refused, answered, inside);
    if (departure < 0.05) {
      EXPECT_EQ(refused, 30);
    } else {
      EXPECT_GE(answered, 20);
      EXPECT_GE(inside, 0.9 * answered);
    }
  }
}

// Robot 2 moves only millimetres against 5 cm range noise: the heading is
// not determined to better than tens of degrees, so no answer is given.
TEST(EstimatorDegeneracyTest, TooLittleMotionForTheNoiseIsUnobservable) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> jitter(-5e-3, 5e-3);
  std::normal_distribution<double> normal(0.0, 1.0);
  int weak = 0;
  for (int seed = 0; seed < 40; ++seed) {
    Instance inst;
    EstimationProblem problem = PapersSetting(8100 + seed, &inst);
    for (RangeMeasurement& m : problem.measurements) {
      m.v = problem.measurements[0].v + DrawVector2(jitter, rng);
      m.range = (inst.truth.Transform(m.v) - m.u).norm() + 0.05 * normal(rng);
    }
    for (bool covariance : {true, false}) {
      EstimatorOptions options;
      options.compute_covariance = covariance;
      const EstimateResult r = Estimate(problem, options);
      SCOPED_TRACE("seed " + std::to_string(8100 + seed) + ": " +
                   r.status.ToString());
      EXPECT_EQ(r.status.code(), StatusCode::kUnobservable);
      EXPECT_FALSE(r.has_covariance);
      weak += r.status.message().find("weakly determined") != std::string::npos;
    }
  }
  std::printf("[ little motion ] %d of 80 refused for a too wide covariance\n",
              weak);
  EXPECT_GT(weak, 0);
}

// The same motion with the noise 100 times smaller is observable: the
// threshold is about the noise, not the motion alone.
TEST(EstimatorDegeneracyTest, SmallMotionWithSmallNoiseIsObservable) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> jitter(-0.05, 0.05);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int seed = 0; seed < 20; ++seed) {
    Instance inst;
    EstimationProblem problem = PapersSetting(8200 + seed, &inst);
    for (RangeMeasurement& m : problem.measurements) {
      m.v = problem.measurements[0].v + DrawVector2(jitter, rng);
      m.sigma = 1e-4;
      m.range = (inst.truth.Transform(m.v) - m.u).norm() + 1e-4 * normal(rng);
    }
    const EstimateResult r = Estimate(problem);
    if (r.status.code() == StatusCode::kAmbiguous) continue;
    ASSERT_TRUE(r.status.ok())
        << "seed " << 8200 + seed << ": " << r.status.ToString();
    EXPECT_LT(Mahalanobis2(r.pose, inst.truth, r.covariance), 14.16)
        << "seed " << 8200 + seed;
  }
}

// N = 20, sigma = 0.05 m, 20% of the ranges with NLOS errors of +0.5 to
// +3 m: the corrupted ranges are reported, and the answer agrees with the
// estimate from the clean ranges to within its 3-sigma region.
TEST(EstimatorOutlierTest,
     NlosRangesAreRejectedAndTheAnswerMatchesTheCleanOne) {
  int close = 0, found = 0, corrupted_total = 0, false_rejections = 0;
  constexpr int kTrials = 100;
  for (int seed = 0; seed < kTrials; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 20;
    opt.sigma = 0.05;
    const Instance inst = GenerateInstance(opt, 9000 + seed);
    EstimationProblem clean;
    clean.measurements = inst.measurements;
    const EstimateResult reference = Estimate(clean);
    if (!reference.status.ok()) continue;
    EstimationProblem corrupted = clean;
    testing::NlosOptions nlos;
    const std::vector<int> truth_outliers =
        testing::AddNlosOutliers(&corrupted.measurements, nlos, 9000 + seed);
    const EstimateResult r = Estimate(corrupted);
    ASSERT_TRUE(r.status.ok() || r.status.code() == StatusCode::kAmbiguous)
        << "seed " << 9000 + seed << ": " << r.status.ToString();
    ASSERT_FALSE(r.stages.empty());
    EXPECT_EQ(r.stages.front().name, "outlier_rejection");
    EXPECT_TRUE(std::is_sorted(r.outliers.begin(), r.outliers.end()));
    for (int i : truth_outliers) {
      found += std::count(r.outliers.begin(), r.outliers.end(), i) > 0;
    }
    for (int i : r.outliers) {
      false_rejections +=
          std::count(truth_outliers.begin(), truth_outliers.end(), i) == 0;
    }
    corrupted_total += static_cast<int>(truth_outliers.size());
    close += Mahalanobis2(r.pose, reference.pose, reference.covariance) < 14.16;
  }
  std::printf(
      "[ outliers ] %d trials: %d of %d NLOS ranges rejected, %d clean ones "
      "rejected, answer within 3 sigma of the clean one in %d\n",
      kTrials, found, corrupted_total, false_rejections, close);
  EXPECT_GE(close, 97);
  EXPECT_GE(found, 0.97 * corrupted_total);
  EXPECT_LE(false_rejections, 0.02 * kTrials * 16);
}

// Below min_measurements or when switched off, the stage does not run and
// nothing is rejected (with odometry it runs: odometry_estimator_test.cc).
TEST(EstimatorOutlierTest, StageRunsOnlyWhenItApplies) {
  InstanceOptions opt;
  opt.num_measurements = 7;
  const Instance inst = GenerateInstance(opt, 3);
  EstimationProblem problem;
  problem.measurements = inst.measurements;
  problem.measurements[2].range += 2.0;
  EstimateResult r = Estimate(problem);
  EXPECT_TRUE(r.outliers.empty());
  EXPECT_NE(r.stages.front().name, "outlier_rejection");
  opt.num_measurements = 12;
  const Instance big = GenerateInstance(opt, 4);
  problem.measurements = big.measurements;
  problem.measurements[2].range += 2.0;
  r = Estimate(problem);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  EXPECT_EQ(r.outliers, std::vector<int>{2});
  EstimatorOptions off;
  off.outlier_rejection.enabled = false;
  r = Estimate(problem, off);
  EXPECT_TRUE(r.outliers.empty());
  EXPECT_NE(r.stages.front().name, "outlier_rejection");
}

TEST(EstimatorDegeneracyTest, OptionsAreValidated) {
  EstimatorOptions o;
  std::string error;
  o.ambiguity_probability = 1.0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("ambiguity_probability"), std::string::npos);
  o = EstimatorOptions();
  o.max_standard_deviation = 0.0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("max_standard_deviation"), std::string::npos);
  o = EstimatorOptions();
  o.rigid_formation_sigmas = -1.0;
  EXPECT_FALSE(o.IsValid(&error));
  o = EstimatorOptions();
  o.max_standard_deviation = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(o.IsValid(&error)) << error;
}

}  // namespace
}  // namespace rangepose
