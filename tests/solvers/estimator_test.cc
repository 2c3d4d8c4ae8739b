// The estimation pipeline: noise-free truth, the WLS optimum against a
// multi-start search, covariance consistency (NEES) in the paper's setting,
// and statuses for bad and unobservable input.
#include "rangepose/solvers/estimator.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "globalinit/test_instances.h"

namespace rangepose {
namespace {

// WLS cost (5): 1/2 sum ((|p + C v - u| - z) / sigma)^2.
double WlsCost(const std::vector<RangeMeasurement>& ms, const Pose2& pose) {
  double cost = 0.0;
  for (const RangeMeasurement& m : ms) {
    const double r = ((pose.Transform(m.v) - m.u).norm() - m.range) / m.sigma;
    cost += 0.5 * r * r;
  }
  return cost;
}

// Independent minimisation of (5): Gauss-Newton with numeric Jacobians from
// a grid of headings and translations.
double MultiStartWls(const std::vector<RangeMeasurement>& ms) {
  double best = 1e300;
  for (int h = 0; h < 24; ++h) {
    for (int t = 0; t < 9; ++t) {
      Pose2 pose{3.0 * ((t % 3) - 1), 3.0 * ((t / 3) - 1),
                 -M_PI + 2 * M_PI * h / 24};
      for (int it = 0; it < 60; ++it) {
        const int n = static_cast<int>(ms.size());
        Eigen::MatrixXd J(n, 3);
        Eigen::VectorXd r(n);
        for (int i = 0; i < n; ++i) {
          const Eigen::Vector2d w = pose.Transform(ms[i].v) - ms[i].u;
          const double d = std::max(w.norm(), 1e-12);
          r(i) = (d - ms[i].range) / ms[i].sigma;
          const Eigen::Vector2d JCv =
              Eigen::Vector2d(-(pose.rotation() * ms[i].v).y(),
                              (pose.rotation() * ms[i].v).x());
          J.row(i) << w.x() / d, w.y() / d, w.dot(JCv) / d;
          J.row(i) /= ms[i].sigma;
        }
        const Eigen::Vector3d step =
            (J.transpose() * J + 1e-9 * Eigen::Matrix3d::Identity())
                .ldlt()
                .solve(-J.transpose() * r);
        pose.x += step(0);
        pose.y += step(1);
        pose.theta = WrapAngle(pose.theta + step(2));
        if (step.norm() < 1e-12) break;
      }
      best = std::min(best, WlsCost(ms, pose));
    }
  }
  return best;
}

TEST(EstimatorTest, NoiseFreeRecoversTruthWithZeroCost) {
  for (int seed = 0; seed < 50; ++seed) {
    testing::InstanceOptions opt;
    opt.num_measurements = 6;
    opt.sigma = 0.05;
    opt.add_noise = false;
    opt.unbiased_squared_ranges = false;
    const testing::Instance inst = testing::GenerateInstance(opt, 100 + seed);
    EstimationProblem problem;
    problem.measurements = inst.measurements;
    const EstimateResult r = Estimate(problem);
    ASSERT_TRUE(r.status.ok()) << r.status.ToString();
    EXPECT_LT(testing::PositionError(r.pose, inst.truth), 1e-7);
    EXPECT_LT(testing::HeadingError(r.pose, inst.truth), 1e-7);
    EXPECT_LT(r.cost, 1e-12);
    ASSERT_EQ(r.stages.size(), 2u);
    EXPECT_EQ(r.stages[0].name, "sdwls");
    EXPECT_EQ(r.stages[1].name, "refine");
    EXPECT_TRUE(r.has_covariance);
  }
}

TEST(EstimatorTest, RefinedPoseIsTheWlsOptimum) {
  int lower = 0, total = 0;
  for (int seed = 0; seed < 150; ++seed) {
    testing::InstanceOptions opt;
    opt.num_measurements = 5 + seed % 6;
    opt.sigma = 0.02 + 0.1 * (seed % 4);
    const testing::Instance inst = testing::GenerateInstance(opt, 300 + seed);
    EstimationProblem problem;
    problem.measurements = inst.measurements;
    const EstimateResult r = Estimate(problem);
    if (!r.status.ok()) continue;
    ++total;
    const double brute = MultiStartWls(inst.measurements);
    if (brute < r.cost - 1e-9 * (1.0 + r.cost)) {
      ++lower;
      ADD_FAILURE() << "seed " << 300 + seed << ": multi-start " << brute
                    << " < refined " << r.cost;
    }
  }
  std::printf("[ wls optimum ] %d instances, multi-start lower in %d\n", total,
              lower);
  EXPECT_GE(total, 140);
  EXPECT_EQ(lower, 0);
}

// The seed paper's simulation (Sec. V): N = 5, sigma = 0.05 m.
TEST(EstimatorTest, CovarianceIsConsistentInThePapersSetting) {
  std::vector<double> nees;
  for (int seed = 0; seed < 500; ++seed) {
    testing::InstanceOptions opt;
    opt.num_measurements = 5;
    opt.sigma = 0.05;
    const testing::Instance inst = testing::GenerateInstance(opt, 5000 + seed);
    EstimationProblem problem;
    problem.measurements = inst.measurements;
    const EstimateResult r = Estimate(problem);
    if (!r.status.ok() || !r.has_covariance) continue;
    Eigen::Vector3d e(r.pose.x - inst.truth.x, r.pose.y - inst.truth.y,
                      WrapAngle(r.pose.theta - inst.truth.theta));
    nees.push_back(e.dot(r.covariance.ldlt().solve(e)));
  }
  ASSERT_GE(nees.size(), 490u);
  std::vector<double> sorted = nees;
  std::sort(sorted.begin(), sorted.end());
  const double median = sorted[sorted.size() / 2];
  const double inside = std::count_if(nees.begin(), nees.end(),
                                      [](double v) { return v < 7.81; }) /
                        static_cast<double>(nees.size());
  std::printf("[ nees ] %zu trials, median %.3f, inside 7.81: %.1f%%\n",
              nees.size(), median, 100.0 * inside);
  EXPECT_GE(median, 1.9);
  EXPECT_LE(median, 2.9);
  EXPECT_GE(inside, 0.88);
}

TEST(EstimatorTest, BadAndUnobservableInputGetStatuses) {
  testing::InstanceOptions opt;
  opt.num_measurements = 6;
  const testing::Instance inst = testing::GenerateInstance(opt, 1);
  EstimationProblem problem;
  problem.measurements = inst.measurements;
  problem.measurements[2].sigma = -1.0;
  EXPECT_EQ(Estimate(problem).status.code(), StatusCode::kInvalidArgument);

  problem.measurements = inst.measurements;
  for (RangeMeasurement& m : problem.measurements) m.v = inst.measurements[0].v;
  const EstimateResult r = Estimate(problem);
  EXPECT_EQ(r.status.code(), StatusCode::kUnobservable);
  EXPECT_NE(r.status.message().find("rotation"), std::string::npos);

  EstimatorOptions options;
  options.initializer = InitializerType::kCustom;  // but no initializer
  problem.measurements = inst.measurements;
  EXPECT_EQ(Estimate(problem, options).status.code(),
            StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rangepose
