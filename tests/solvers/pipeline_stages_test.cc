// The stages of Estimate() on their own (solvers/src/, docs/architecture.md),
// each against an independent reference: noise-free truth, brute force,
// finite differences, or a constructed degeneracy.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <vector>

#include "diagnosis.h"
#include "heading_grid.h"
#include "initialization.h"
#include "input_checks.h"
#include "outlier_stage.h"
#include "range_noise.h"
#include "rangepose/testing/instances.h"
#include "rangepose/testing/outlier_instances.h"
#include "readmission.h"
#include "refinement.h"
#include "start_selection.h"
#include "tunables.h"
#include "uncertainty.h"

namespace rangepose {
namespace {

using testing::GenerateInstance;
using testing::Instance;
using testing::InstanceOptions;

EstimationProblem ProblemOf(const Instance& instance) {
  EstimationProblem problem;
  problem.measurements = instance.measurements;
  return problem;
}

Instance NoiseFree(int n, uint64_t seed) {
  InstanceOptions options;
  options.num_measurements = n;
  options.add_noise = false;
  return GenerateInstance(options, seed);
}

double Cost5(const std::vector<RangeMeasurement>& ms, const Pose2& pose) {
  double cost = 0.0;
  for (const RangeMeasurement& m : ms) {
    const double r = ((pose.Transform(m.v) - m.u).norm() - m.range) / m.sigma;
    cost += 0.5 * r * r;
  }
  return cost;
}

// --- input checks ---

TEST(InputChecks, RigidFormationResidualIsZeroForRigidMotion) {
  std::vector<RangeMeasurement> ms(6);
  const Pose2 rigid{1.5, -2.0, 0.7};
  for (int i = 0; i < 6; ++i) {
    ms[i].v = Eigen::Vector2d(0.9 * i, std::sin(1.3 * i));
    ms[i].u = rigid.Transform(ms[i].v);
    ms[i].range = 2.0;
    ms[i].sigma = 0.1;
  }
  EXPECT_LT(internal::RigidFormationResidual(ms), 1e-12);
  EstimationProblem problem;
  problem.measurements = ms;
  EXPECT_EQ(internal::CheckRigidFormation(problem, 1.0).code(),
            StatusCode::kUnobservable);
  EXPECT_TRUE(internal::CheckRigidFormation(problem, 0.0).ok());  // off
  // Breaking the rigidity by 1 m at one place is a 1/sqrt(6)-ish RMS.
  ms[3].u += Eigen::Vector2d(1.0, 0.0);
  const double residual = internal::RigidFormationResidual(ms);
  EXPECT_GT(residual, 0.2);
  EXPECT_LT(residual, 1.0);
}

TEST(InputChecks, FewerThanThreeDistinctPlacesIsUnobservable) {
  Instance instance = NoiseFree(6, 11);
  for (int i = 2; i < 6; ++i) {
    instance.measurements[i].u = instance.measurements[i % 2].u;
    instance.measurements[i].v = instance.measurements[i % 2].v;
  }
  const Status status = internal::CheckDistinctPlaces(instance.measurements);
  EXPECT_EQ(status.code(), StatusCode::kUnobservable);
  EXPECT_NE(status.message().find("only 2 distinct"), std::string::npos)
      << status.message();
  EXPECT_TRUE(
      internal::CheckDistinctPlaces(NoiseFree(6, 12).measurements).ok());
}

TEST(InputChecks, OdometryMustHaveOnePosePerMeasurement) {
  EstimationProblem problem = ProblemOf(NoiseFree(5, 13));
  problem.odometry.emplace();
  problem.odometry->chains[0].poses.resize(4);
  problem.odometry->chains[1].poses.resize(5);
  const Status status = internal::ValidateInput(problem, EstimatorOptions());
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("one pose per measurement"),
            std::string::npos);
}

TEST(InputChecks, InvalidOptionsAreNamed) {
  EstimatorOptions options;
  options.ambiguity_probability = 1.5;
  const Status status =
      internal::ValidateInput(ProblemOf(NoiseFree(5, 14)), options);
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("ambiguity_probability"), std::string::npos);
}

// --- heading grid ---

TEST(HeadingGrid, ExactAtAGridHeading) {
  // With the truth's heading on the grid, the linear least squares of the
  // squared distances is exact there: cost 0 and the true translation.
  const int h = 7;
  const double theta =
      -M_PI + 2.0 * M_PI * (h + 0.5) / internal::tunables::kGridHeadings;
  Instance instance = NoiseFree(8, 21);
  instance.truth.theta = theta;
  for (RangeMeasurement& m : instance.measurements) {
    m.range = (instance.truth.Transform(m.v) - m.u).norm();
  }
  const EstimateStage grid = internal::HeadingGridStage(ProblemOf(instance));
  ASSERT_EQ(grid.candidates.size(),
            static_cast<size_t>(internal::tunables::kGridHeadings));
  EXPECT_EQ(grid.name, "heading_grid");
  EXPECT_NEAR(grid.pose.theta, theta, 1e-12);
  EXPECT_NEAR(grid.pose.x, instance.truth.x, 1e-6);
  EXPECT_NEAR(grid.pose.y, instance.truth.y, 1e-6);
  EXPECT_LT(grid.cost, 1e-12);
  for (size_t k = 1; k < grid.candidates.size(); ++k) {
    EXPECT_LE(grid.candidates[k - 1].cost, grid.candidates[k].cost);
  }
}

// --- initialization ---

TEST(Initialization, SdWlsFindsTheNoiseFreeTruth) {
  InstanceOptions options;
  options.num_measurements = 6;
  options.add_noise = false;
  options.unbiased_squared_ranges = true;  // the truth minimises (13)
  const Instance instance = GenerateInstance(options, 31);
  std::vector<EstimateStage> stages;
  ASSERT_TRUE(
      internal::InitializePose(ProblemOf(instance), EstimatorOptions(), &stages)
          .ok());
  ASSERT_EQ(stages.size(), 1u);
  EXPECT_EQ(stages[0].name, "sdwls");
  EXPECT_LT(testing::PositionError(stages[0].pose, instance.truth), 1e-6);
  EXPECT_LT(testing::HeadingError(stages[0].pose, instance.truth), 1e-6);
}

TEST(Initialization, GivenPoseReportsItsSdWlsCost) {
  const Instance instance = NoiseFree(6, 32);
  EstimatorOptions options;
  options.initializer = InitializerType::kGiven;
  options.initial_pose = instance.truth;
  std::vector<EstimateStage> stages;
  ASSERT_TRUE(
      internal::InitializePose(ProblemOf(instance), options, &stages).ok());
  ASSERT_EQ(stages.size(), 1u);
  EXPECT_EQ(stages[0].name, "given");
  EXPECT_EQ(stages[0].pose.x, instance.truth.x);
  EXPECT_GE(stages[0].cost, 0.0);
  // Far from the truth the SD-WLS cost (13) is larger.
  options.initial_pose = Pose2{instance.truth.x + 3.0, instance.truth.y, 0.0};
  std::vector<EstimateStage> far;
  ASSERT_TRUE(
      internal::InitializePose(ProblemOf(instance), options, &far).ok());
  EXPECT_GT(far[0].cost, stages[0].cost);
}

// --- second pass ---

TEST(SecondPass, RelinearisedSdWlsKeepsTheNoiseFreeTruth) {
  // Two chains with exact ranges; the odometry uncertainty only reweights.
  const Pose2 truth{1.2, -0.7, 0.4};
  EstimationProblem problem;
  problem.odometry.emplace();
  for (int k = 0; k < 12; ++k) {
    const Pose2 a{0.8 * k, std::sin(0.7 * k), 0.15 * k};
    const Pose2 b{2.0 * std::cos(0.5 * k), 0.6 * k, -0.1 * k};
    if (k == 0) {
      problem.odometry->chains[0].poses.push_back(Pose2{});
      problem.odometry->chains[1].poses.push_back(Pose2{});
    } else {
      problem.odometry->chains[0].poses.push_back(a);
      problem.odometry->chains[1].poses.push_back(b);
      for (auto& chain : problem.odometry->chains) {
        chain.increment_covariances.push_back(
            Eigen::Vector3d(1e-4, 1e-4, 1e-5).asDiagonal());
      }
    }
    RangeMeasurement m;
    m.u = problem.odometry->chains[0].poses.back().translation();
    m.v = problem.odometry->chains[1].poses.back().translation();
    m.range = (truth.Transform(m.v) - m.u).norm();
    m.sigma = 0.01;
    problem.measurements.push_back(m);
  }
  ASSERT_TRUE(internal::ValidateInput(problem, EstimatorOptions()).ok());
  std::vector<EstimateStage> stages;
  ASSERT_TRUE(
      internal::InitializePose(problem, EstimatorOptions(), &stages).ok());
  EstimateStage relinearized;
  ASSERT_TRUE(internal::SecondPass(problem, EstimatorOptions(),
                                   stages.back().pose, &relinearized));
  EXPECT_EQ(relinearized.name, "sdwls_relinearized");
  EXPECT_FALSE(relinearized.candidates.empty());
  // (21) subtracts R_ii from z^2, so exact ranges are biased by sigma^2 /
  // (2 d): micrometres here.
  EXPECT_LT(testing::PositionError(relinearized.pose, truth), 1e-3);
  EXPECT_LT(testing::HeadingError(relinearized.pose, truth), 1e-3);
}

// --- start selection ---

TEST(StartSelection, PolishReachesTheBruteForceMinimum) {
  InstanceOptions options;
  options.num_measurements = 10;
  const Instance instance = GenerateInstance(options, 41);
  Pose2 pose = instance.truth;
  pose.x += 0.05;
  pose.theta -= 0.02;
  const double cost = internal::PolishRangeOnlyPose(instance.measurements,
                                                    Eigen::MatrixXd(), &pose);
  EXPECT_NEAR(cost, Cost5(instance.measurements, pose), 1e-9 * (1.0 + cost));
  // No pose on a fine grid around it is lower.
  double lowest = std::numeric_limits<double>::infinity();
  for (int i = -10; i <= 10; ++i) {
    for (int j = -10; j <= 10; ++j) {
      for (int k = -10; k <= 10; ++k) {
        const Pose2 q{pose.x + 1e-3 * i, pose.y + 1e-3 * j,
                      pose.theta + 1e-3 * k};
        lowest = std::min(lowest, Cost5(instance.measurements, q));
      }
    }
  }
  EXPECT_LE(cost, lowest + 1e-9);
}

TEST(StartSelection, CollectStartsKeepsDistinctMinimaLatestStageFirst) {
  EstimateStage pass1, pass2;
  pass1.pose = Pose2{1, 0, 0};
  pass2.pose = Pose2{2, 0, 0};
  for (int k = 0; k < 30; ++k) {
    SdWlsStationaryPoint p;
    p.pose = Pose2{static_cast<double>(k), 1.0, 0.0};
    p.is_minimum = k % 2 == 0;
    pass1.candidates.push_back(p);
  }
  pass2.candidates = {pass1.candidates[0], pass1.candidates[0]};
  const std::vector<Pose2> starts = internal::CollectStarts({pass1, pass2});
  ASSERT_EQ(starts.size(),
            static_cast<size_t>(internal::tunables::kMaxRefinementStarts));
  EXPECT_EQ(starts[0].x, 2.0);  // the last stage's answer
  EXPECT_EQ(starts[1].x, 0.0);  // then its minima, repeats once
  EXPECT_EQ(starts[2].x, 2.0);  // then pass 1's minima (x = 0 already in)
  EXPECT_EQ(starts[2].y, 1.0);
}

// --- readmission ---

TEST(Readmission, ReadmitsExactlyTheRangesWithinTheBound) {
  Instance instance = NoiseFree(4, 51);
  EstimationProblem problem = ProblemOf(instance);
  internal::Blocks blocks;
  blocks.SetRelativePose(instance.truth);
  for (const RangeMeasurement& m : instance.measurements) {
    blocks.chains[0].push_back({m.u.x(), m.u.y(), 0.0});
    blocks.chains[1].push_back({m.v.x(), m.v.y(), 0.0});
  }
  problem.measurements[1].range += 0.2;  // 2 sigma off at sigma 0.1
  problem.measurements[3].range += 0.5;  // 5 sigma off
  internal::Readmission readmission;
  readmission.rejected = {1, 3};
  readmission.sigmas = {0.1, 0.1};
  readmission.bound = 3.0;
  const std::vector<int> readmitted =
      internal::Readmitted(problem, readmission, blocks);
  EXPECT_EQ(readmitted, std::vector<int>({1}));
  problem.measurements[1].sigma = 100.0;
  const EstimationProblem restored =
      internal::WithReadmitted(problem, readmission, readmitted);
  EXPECT_EQ(restored.measurements[1].sigma, 0.1);
  EXPECT_EQ(restored.measurements[3].sigma, problem.measurements[3].sigma);
  // Incomplete chains: nothing is judged.
  blocks.chains[0].pop_back();
  EXPECT_TRUE(internal::Readmitted(problem, readmission, blocks).empty());
}

// --- outlier stage ---

TEST(OutlierStage, DropsGrossOutliersWithoutOdometry) {
  InstanceOptions options;
  options.num_measurements = 20;
  Instance instance = GenerateInstance(options, 61);
  testing::NlosOptions nlos;
  nlos.fraction = 0.1;
  nlos.min_error = 2.0;
  const std::vector<int> corrupted =
      testing::AddNlosOutliers(&instance.measurements, nlos, 61);
  const EstimationProblem problem = ProblemOf(instance);
  ASSERT_TRUE(internal::OutlierStageApplies(problem, EstimatorOptions()));
  const internal::OutlierStageOutcome outcome =
      internal::RunOutlierStage(problem, EstimatorOptions());
  ASSERT_TRUE(outcome.status.ok()) << outcome.status.ToString();
  ASSERT_TRUE(outcome.ran);
  EXPECT_EQ(outcome.outliers, corrupted);
  ASSERT_TRUE(outcome.problem != nullptr);
  EXPECT_EQ(outcome.problem->measurements.size(),
            instance.measurements.size() - corrupted.size());
  EXPECT_TRUE(outcome.needs_robust_loss);
  EXPECT_TRUE(outcome.readmission == nullptr);  // only with odometry
  EXPECT_EQ(outcome.stage.name, "outlier_rejection");
}

TEST(OutlierStage, CleanDataKeepsTheProblem) {
  InstanceOptions options;
  options.num_measurements = 20;
  const EstimationProblem problem = ProblemOf(GenerateInstance(options, 62));
  const internal::OutlierStageOutcome outcome =
      internal::RunOutlierStage(problem, EstimatorOptions());
  ASSERT_TRUE(outcome.status.ok());
  EXPECT_TRUE(outcome.outliers.empty());
  EXPECT_TRUE(outcome.problem == nullptr);
  EXPECT_FALSE(outcome.needs_robust_loss);
}

TEST(OutlierStage, DoesNotApplyToCorrelatedRangesOrFewMeasurements) {
  InstanceOptions options;
  options.num_measurements = 10;
  options.full_covariance = true;
  const Instance instance = GenerateInstance(options, 63);
  EstimationProblem problem = ProblemOf(instance);
  problem.range_covariance = instance.range_covariance;
  EXPECT_FALSE(internal::OutlierStageApplies(problem, EstimatorOptions()));
  EXPECT_FALSE(internal::OutlierStageApplies(ProblemOf(NoiseFree(5, 64)),
                                             EstimatorOptions()));
}

// --- refinement, uncertainty, diagnosis ---

TEST(Refinement, NoiseFreeTruthIsTheOnlyMinimum) {
  const Instance instance = NoiseFree(8, 71);
  const EstimationProblem problem = ProblemOf(instance);
  std::vector<EstimateStage> stages;
  ASSERT_TRUE(
      internal::InitializePose(problem, EstimatorOptions(), &stages).ok());
  const internal::RefinementOutcome outcome =
      internal::Refine(problem, EstimatorOptions(), stages, nullptr,
                       internal::AmbiguityThreshold(EstimatorOptions()));
  ASSERT_TRUE(outcome.status.ok()) << outcome.status.ToString();
  ASSERT_FALSE(outcome.solutions.empty());
  const Pose2 pose = outcome.solutions.front().blocks->RelativePose();
  EXPECT_LT(testing::PositionError(pose, instance.truth), 1e-7);
  EXPECT_LT(testing::HeadingError(pose, instance.truth), 1e-7);
  EXPECT_LT(outcome.solutions.front().summary.final_cost, 1e-12);
}

// The covariance is the inverse of J^T J of (5), J by central differences.
TEST(Uncertainty, CovarianceIsTheInverseFiniteDifferenceInformation) {
  InstanceOptions options;
  options.num_measurements = 12;
  const Instance instance = GenerateInstance(options, 81);
  const EstimationProblem problem = ProblemOf(instance);
  std::vector<EstimateStage> stages;
  ASSERT_TRUE(
      internal::InitializePose(problem, EstimatorOptions(), &stages).ok());
  const internal::RefinementOutcome outcome =
      internal::Refine(problem, EstimatorOptions(), stages, nullptr,
                       internal::AmbiguityThreshold(EstimatorOptions()));
  ASSERT_TRUE(outcome.status.ok());
  const internal::Uncertainty u = internal::ComputeUncertainty(
      problem, EstimatorOptions(), outcome.solutions.front());
  ASSERT_TRUE(u.has_covariance);
  ASSERT_TRUE(u.observable);
  const Pose2 x = outcome.solutions.front().blocks->RelativePose();
  const int n = static_cast<int>(problem.measurements.size());
  Eigen::MatrixXd J(n, 3);
  const double h = 1e-6;
  for (int c = 0; c < 3; ++c) {
    Pose2 plus = x, minus = x;
    (&plus.x)[c] += h;
    (&minus.x)[c] -= h;
    for (int i = 0; i < n; ++i) {
      const RangeMeasurement& m = problem.measurements[i];
      J(i, c) = ((plus.Transform(m.v) - m.u).norm() -
                 (minus.Transform(m.v) - m.u).norm()) /
                (2.0 * h * m.sigma);
    }
  }
  const Eigen::Matrix3d expected = (J.transpose() * J).inverse();
  EXPECT_LT((u.covariance - expected).norm(), 1e-5 * expected.norm())
      << u.covariance << "\n\n"
      << expected;
  EXPECT_LT((u.information * u.covariance - Eigen::Matrix3d::Identity())
                .cwiseAbs()
                .maxCoeff(),
            1e-6);
}

TEST(Diagnosis, TwoEqualMinimaAreAmbiguous) {
  // Three exact ranges: several poses fit exactly (cost 0), so the
  // likelihood-ratio test cannot tell them apart.
  InstanceOptions options;
  options.num_measurements = 3;
  options.add_noise = false;
  for (uint64_t seed = 90; seed < 140; ++seed) {
    const EstimationProblem problem =
        ProblemOf(GenerateInstance(options, seed));
    std::vector<EstimateStage> stages;
    if (!internal::InitializePose(problem, EstimatorOptions(), &stages).ok()) {
      continue;
    }
    internal::RefinementOutcome outcome =
        internal::Refine(problem, EstimatorOptions(), stages, nullptr,
                         internal::AmbiguityThreshold(EstimatorOptions()));
    if (!outcome.status.ok() || outcome.solutions.size() < 2) continue;
    EstimateResult result;
    internal::Diagnose(problem, EstimatorOptions(), outcome.solutions,
                       internal::AmbiguityThreshold(EstimatorOptions()),
                       &result);
    if (result.status.code() == StatusCode::kUnobservable) continue;
    EXPECT_EQ(result.status.code(), StatusCode::kAmbiguous)
        << result.status.ToString();
    EXPECT_GE(result.minima.size(), 2u);
    for (size_t k = 1; k < result.minima.size(); ++k) {
      EXPECT_LE(result.minima[k - 1].cost, result.minima[k].cost);
      EXPECT_LT(2.0 * (result.minima[k].cost - result.minima[0].cost),
                internal::AmbiguityThreshold(EstimatorOptions()));
    }
    return;  // one such instance suffices
  }
  FAIL() << "no three-range instance with two exact fits among 50 seeds";
}

TEST(Diagnosis, AmbiguityThresholdIsTheChiSquareQuantile) {
  EstimatorOptions options;
  options.ambiguity_probability = 0.99;
  EXPECT_NEAR(internal::AmbiguityThreshold(options), 11.3449, 1e-3);
  options.ambiguity_probability = 0.0;
  EXPECT_EQ(internal::AmbiguityThreshold(options), 0.0);
}

// --- noise helpers ---

TEST(RangeNoise, DiagonalCovarianceBecomesSigmas) {
  EstimationProblem problem = ProblemOf(NoiseFree(4, 101));
  problem.range_covariance =
      Eigen::Vector4d(0.01, 0.04, 0.09, 0.16).asDiagonal();
  ASSERT_TRUE(internal::IsDiagonal(*problem.range_covariance));
  const EstimationProblem independent =
      internal::WithIndependentRanges(problem);
  EXPECT_FALSE(independent.range_covariance.has_value());
  for (int i = 0; i < 4; ++i) {
    EXPECT_DOUBLE_EQ(independent.measurements[i].sigma, 0.1 * (i + 1));
  }
  (*problem.range_covariance)(0, 1) = (*problem.range_covariance)(1, 0) = 1e-4;
  EXPECT_FALSE(internal::IsDiagonal(*problem.range_covariance));
}

}  // namespace
}  // namespace rangepose
