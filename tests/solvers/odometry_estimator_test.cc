// The pipeline with simulated wheel odometry (the seed paper's Sec. VI):
// two differential-drive robots (rangepose::sim, rangepose/testing), 10 Hz
// wheel odometry with 8 mm/s wheel-velocity noise, range noise 0.05 m, 4 to
// 7 measurements 3 s apart. Checks the covariance consistency (NEES) and that
// modelling the odometry uncertainty does not make the errors worse.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "rangepose/solvers/estimator.h"
#include "rangepose/testing/outlier_instances.h"
#include "rangepose/testing/two_robot_simulation.h"

namespace rangepose {
namespace {

struct Trial {
  EstimationProblem problem;
  Pose2 truth;
};

// The default simulation (rangepose/testing/two_robot_simulation.h): 10 Hz
// wheel odometry with 8 mm/s noise per wheel, wheel base 0.35 m, range noise
// 0.05 m, measurements 3 s apart, robots in a 4 m x 5 m area.
Trial MakeTrial(int seed) {
  sim::TwoRobotSimulationOptions options;
  options.num_measurements = 4 + seed % 4;
  options.measurement_interval = 3.0;
  options.odometry_period = 0.1;
  options.wheel_velocity_sigma = 0.008;
  options.wheel_base = 0.35;
  options.range_sigma = 0.05;
  options.record_trajectories = false;
  std::mt19937_64 rng(seed);
  sim::TwoRobotSimulation simulation;
  EXPECT_TRUE(sim::SimulateTwoRobots(options, &rng, &simulation).ok());
  return Trial{simulation.problem, simulation.relative_pose};
}

double Nees(const EstimateResult& r, const Pose2& truth) {
  const Eigen::Vector3d e(r.pose.x - truth.x, r.pose.y - truth.y,
                          WrapAngle(r.pose.theta - truth.theta));
  return e.dot(r.covariance.ldlt().solve(e));
}

// Ok, or ambiguous with the answer first among the minima (the consistency
// figures are over every answer).
bool HasPose(const EstimateResult& r) {
  return r.status.ok() || r.status.code() == StatusCode::kAmbiguous;
}

TEST(OdometryEstimatorTest, ConsistentAndNoWorseThanIgnoringOdometry) {
  std::vector<double> nees, nees_ignored, error, error_ignored;
  int relinearized = 0;
  for (int seed = 0; seed < 400; ++seed) {
    const Trial trial = MakeTrial(1000 + seed);
    const EstimateResult with = Estimate(trial.problem);
    EstimationProblem ignored = trial.problem;
    ignored.odometry.reset();
    const EstimateResult without = Estimate(ignored);
    if (!HasPose(with) || !HasPose(without) || !with.has_covariance ||
        !without.has_covariance) {
      continue;
    }
    for (const EstimateStage& s : with.stages) {
      if (s.name == "sdwls_relinearized") ++relinearized;
    }
    nees.push_back(Nees(with, trial.truth));
    nees_ignored.push_back(Nees(without, trial.truth));
    error.push_back(
        (with.pose.translation() - trial.truth.translation()).norm());
    error_ignored.push_back(
        (without.pose.translation() - trial.truth.translation()).norm());
  }
  ASSERT_GE(nees.size(), 360u);
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  auto inside = [](const std::vector<double>& v) {
    return std::count_if(v.begin(), v.end(),
                         [](double x) { return x < 7.81; }) /
           static_cast<double>(v.size());
  };
  std::printf(
      "[ odometry ] %zu trials (%d relinearized): NEES median %.2f, inside "
      "7.81 %.1f%%, median position error %.3f m; ignoring odometry "
      "uncertainty: NEES median %.2f, inside %.1f%%, error %.3f m\n",
      nees.size(), relinearized, median(nees), 100 * inside(nees),
      median(error), median(nees_ignored), 100 * inside(nees_ignored),
      median(error_ignored));
  EXPECT_EQ(relinearized, static_cast<int>(nees.size()));
  EXPECT_GE(median(nees), 1.9);
  EXPECT_LE(median(nees), 3.3);
  EXPECT_GE(inside(nees), 0.85);
  EXPECT_LE(median(error), 1.05 * median(error_ignored));
}

double Mahalanobis2(const Pose2& a, const Pose2& b,
                    const Eigen::Matrix3d& covariance) {
  const Eigen::Vector3d d(a.x - b.x, a.y - b.y, WrapAngle(a.theta - b.theta));
  return d.dot(covariance.ldlt().solve(d));
}

// Long runs (the chains are solved in O(N) before Ceres, which then stops
// once the relative pose moves by less than 0.3% of a standard
// deviation per step): the answer is that of a Ceres solve run to its
// iteration limit with the relative-pose stopping rule off, to well within
// a tenth of a standard deviation, with a consistent covariance.
TEST(OdometryEstimatorTest, LongRunsStopNearTheFullyIteratedAnswer) {
  std::vector<double> nees;
  for (int seed = 0; seed < 4; ++seed) {
    SCOPED_TRACE(seed);
    sim::TwoRobotSimulationOptions options;
    options.num_measurements = 400 + 200 * seed;
    options.record_trajectories = false;
    std::mt19937_64 rng(4200 + seed);
    sim::TwoRobotSimulation simulation;
    ASSERT_TRUE(sim::SimulateTwoRobots(options, &rng, &simulation).ok());
    const EstimateResult fast = Estimate(simulation.problem);
    EstimatorOptions full_options;
    full_options.relative_pose_tolerance = 0.0;
    full_options.solver_options.max_num_iterations = 1000;
    const EstimateResult full = Estimate(simulation.problem, full_options);
    // The outlier stage on clean data: nearly every range stays, and the
    // answer is that without the stage.
    EstimatorOptions no_rejection;
    no_rejection.outlier_rejection.enabled = false;
    const EstimateResult plain = Estimate(simulation.problem, no_rejection);
    ASSERT_TRUE(plain.status.ok()) << plain.status.ToString();
    EXPECT_LE(fast.outliers.size(),
              0.005 * simulation.problem.measurements.size());
    EXPECT_LT(std::sqrt(Mahalanobis2(fast.pose, plain.pose, full.covariance)),
              0.1);
    ASSERT_TRUE(fast.status.ok()) << fast.status.ToString();
    ASSERT_TRUE(full.status.ok()) << full.status.ToString();
    const Eigen::Vector3d d(fast.pose.x - full.pose.x,
                            fast.pose.y - full.pose.y,
                            WrapAngle(fast.pose.theta - full.pose.theta));
    const double distance = std::sqrt(d.dot(full.covariance.ldlt().solve(d)));
    std::printf(
        "N = %zu: %d against %d iterations, %.4f sd apart, cost %.3f "
        "against %.3f\n",
        simulation.problem.measurements.size(), fast.iterations,
        full.iterations, distance, fast.cost, full.cost);
    EXPECT_LT(distance, 0.1);
    EXPECT_LT((fast.covariance - full.covariance).norm(),
              0.05 * full.covariance.norm());
    EXPECT_GE(fast.cost, full.cost - 1e-6 * full.cost);
    nees.push_back(Nees(fast, simulation.relative_pose));
  }
  for (double e : nees) EXPECT_LT(e, 16.3);  // chi2_3 at 0.999
}

// Outliers with odometry: 20 measurements 3 s apart (a minute of driving),
// 20% of the ranges with NLOS errors of +0.5 to +3 m. The ranges are judged
// against sigma_eff (range noise plus the dead-reckoned positions'
// uncertainty); the corrupted ones are reported and the answer agrees with
// the clean data's to within its 3-sigma region. Without the stage the
// corrupted answers are far off (so the check can fail).
TEST(OdometryEstimatorTest, NlosRangesAreRejectedWithOdometry) {
  constexpr int kTrials = 100;
  int trials = 0, close = 0, close_without = 0, found = 0, corrupted = 0,
      false_rejections = 0, clean_total = 0, clean_kept = 0;
  EstimatorOptions off;
  off.outlier_rejection.enabled = false;
  for (int seed = 0; seed < kTrials; ++seed) {
    sim::TwoRobotSimulationOptions options;
    options.num_measurements = 20;
    options.record_trajectories = false;
    std::mt19937_64 rng(5100 + seed);
    sim::TwoRobotSimulation simulation;
    ASSERT_TRUE(sim::SimulateTwoRobots(options, &rng, &simulation).ok());
    const EstimateResult reference = Estimate(simulation.problem);
    if (!reference.status.ok() || !reference.has_covariance) continue;
    ++trials;
    // The clean data lose (almost) nothing to the stage.
    clean_total += 20;
    clean_kept += 20 - static_cast<int>(reference.outliers.size());
    EstimationProblem problem = simulation.problem;
    const std::vector<int> truth = testing::AddNlosOutliers(
        &problem.measurements, testing::NlosOptions(), 5100 + seed);
    const EstimateResult r = Estimate(problem);
    ASSERT_FALSE(r.stages.empty());
    EXPECT_EQ(r.stages.front().name, "outlier_rejection");
    for (int i : truth) {
      found += std::count(r.outliers.begin(), r.outliers.end(), i) > 0;
    }
    for (int i : r.outliers) {
      false_rejections += std::count(truth.begin(), truth.end(), i) == 0;
    }
    corrupted += static_cast<int>(truth.size());
    if (r.status.ok() || r.status.code() == StatusCode::kAmbiguous) {
      close +=
          Mahalanobis2(r.pose, reference.pose, reference.covariance) < 14.16;
    }
    const EstimateResult without = Estimate(problem, off);
    if (without.status.ok() ||
        without.status.code() == StatusCode::kAmbiguous) {
      close_without += Mahalanobis2(without.pose, reference.pose,
                                    reference.covariance) < 14.16;
    }
  }
  std::printf(
      "[ odometry outliers ] %d trials: %d of %d NLOS ranges rejected, %d "
      "clean ones rejected; answer within 3 sigma of the clean one in %d "
      "(without the stage: %d); clean data: %d of %d ranges kept\n",
      trials, found, corrupted, false_rejections, close, close_without,
      clean_kept, clean_total);
  ASSERT_GE(trials, 90);
  EXPECT_GE(close, 0.95 * trials);
  EXPECT_LE(close_without, 0.5 * trials);
  EXPECT_GE(found, 0.93 * corrupted);
  EXPECT_LE(false_rejections, 0.02 * trials * 16);
  EXPECT_GE(clean_kept, 0.99 * clean_total);
}

// The same over long runs (300 measurements, 15 minutes, five windows of
// the outlier stage): 10% NLOS ranges.
TEST(OdometryEstimatorTest, NlosRangesAreRejectedOverLongRuns) {
  int found = 0, corrupted = 0, false_rejections = 0, close = 0;
  constexpr int kTrials = 12;
  for (int seed = 0; seed < kTrials; ++seed) {
    SCOPED_TRACE(seed);
    sim::TwoRobotSimulationOptions options;
    options.num_measurements = 300;
    options.record_trajectories = false;
    std::mt19937_64 rng(5300 + seed);
    sim::TwoRobotSimulation simulation;
    ASSERT_TRUE(sim::SimulateTwoRobots(options, &rng, &simulation).ok());
    const EstimateResult reference = Estimate(simulation.problem);
    ASSERT_TRUE(reference.status.ok()) << reference.status.ToString();
    EstimationProblem problem = simulation.problem;
    testing::NlosOptions nlos;
    nlos.fraction = 0.1;
    const std::vector<int> truth =
        testing::AddNlosOutliers(&problem.measurements, nlos, 5300 + seed);
    const EstimateResult r = Estimate(problem);
    ASSERT_TRUE(r.status.ok()) << r.status.ToString();
    for (int i : truth) {
      found += std::count(r.outliers.begin(), r.outliers.end(), i) > 0;
    }
    for (int i : r.outliers) {
      false_rejections += std::count(truth.begin(), truth.end(), i) == 0;
    }
    corrupted += static_cast<int>(truth.size());
    close += Mahalanobis2(r.pose, reference.pose, reference.covariance) < 14.16;
  }
  std::printf(
      "[ long-run outliers ] %d trials: %d of %d NLOS ranges rejected, %d "
      "clean ones rejected; answer within 3 sigma of the clean one in %d\n",
      kTrials, found, corrupted, false_rejections, close);
  EXPECT_GE(found, 0.9 * corrupted);
  EXPECT_LE(false_rejections, 0.01 * kTrials * 270);
  EXPECT_GE(close, kTrials - 1);
}

// 80% NLOS in the middle one of the outlier stage's three windows: the run
// is not refused (a window without a consensus keeps its ranges under a
// Huber loss; one that finds a consensus rejects what it can), the other
// windows' outliers are still rejected, and the answer stays within 3 sigma
// of the clean data's.
TEST(OdometryEstimatorTest, HeavyOutliersInOneWindowDoNotRefuseTheRun) {
  int answered = 0, close = 0, found_elsewhere = 0, corrupted_elsewhere = 0;
  constexpr int kTrials = 10;
  for (int seed = 0; seed < kTrials; ++seed) {
    SCOPED_TRACE(seed);
    sim::TwoRobotSimulationOptions options;
    options.num_measurements = 96;
    options.record_trajectories = false;
    std::mt19937_64 rng(5500 + seed);
    sim::TwoRobotSimulation simulation;
    ASSERT_TRUE(sim::SimulateTwoRobots(options, &rng, &simulation).ok());
    const EstimateResult reference = Estimate(simulation.problem);
    ASSERT_TRUE(reference.status.ok()) << reference.status.ToString();
    EstimationProblem problem = simulation.problem;
    std::uniform_real_distribution<double> error(0.5, 3.0);
    for (int i = 32; i < 64; ++i) {
      if (i % 5 < 4) problem.measurements[i].range += error(rng);  // 80%
    }
    const std::vector<int> elsewhere = {5, 17, 70, 88};
    for (int i : elsewhere) problem.measurements[i].range += error(rng);
    const EstimateResult r = Estimate(problem);
    ASSERT_FALSE(r.stages.empty());
    EXPECT_EQ(r.stages.front().name, "outlier_rejection");
    if (!(r.status.ok() || r.status.code() == StatusCode::kAmbiguous)) {
      ADD_FAILURE() << r.status.ToString();
      continue;
    }
    ++answered;
    for (int i : elsewhere) {
      found_elsewhere += std::count(r.outliers.begin(), r.outliers.end(), i);
    }
    corrupted_elsewhere += static_cast<int>(elsewhere.size());
    close += Mahalanobis2(r.pose, reference.pose, reference.covariance) < 14.16;
  }
  std::printf(
      "[ 80%% NLOS in one window ] %d of %d answered; outliers of the other "
      "windows rejected: %d of %d; within 3 sigma of the clean answer: %d\n",
      answered, kTrials, found_elsewhere, corrupted_elsewhere, close);
  EXPECT_EQ(answered, kTrials);
  EXPECT_GE(found_elsewhere, 0.8 * corrupted_elsewhere);
  EXPECT_GE(close, kTrials - 1);
}

}  // namespace
}  // namespace rangepose
