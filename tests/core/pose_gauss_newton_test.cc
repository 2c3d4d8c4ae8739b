// MinimizePoseGaussNewton on range problems (cost (5)) and on hand-made
// problems that exercise each option.
#include "rangepose/core/pose_gauss_newton.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>
#include <utility>
#include <vector>

#include "rangepose/core/angle.h"
#include "rangepose/core/range_model.h"
#include "rangepose/core/types.h"

namespace rangepose {
namespace {

// Cost (5): 1/2 sum_i ((|p + C v_i - u_i| - z_i) / sigma_i)^2.
class RangeProblem {
 public:
  explicit RangeProblem(std::vector<RangeMeasurement> measurements)
      : measurements_(std::move(measurements)) {}

  double Cost(const Pose2& pose) const {
    double cost = 0.0;
    for (const RangeMeasurement& m : measurements_) {
      const double r = Terms(pose, m).residual;
      cost += r * r;
    }
    return 0.5 * cost;
  }

  void Linearize(const Pose2& pose, Eigen::Matrix3d* jtj,
                 Eigen::Vector3d* jtr) const {
    jtj->setZero();
    jtr->setZero();
    for (const RangeMeasurement& m : measurements_) {
      const RangeResidualTerms t = Terms(pose, m);
      const Eigen::Vector3d j(t.nx, t.ny, t.DThetaRelative());
      *jtj += j * j.transpose();
      *jtr += t.residual * j;
    }
  }

 private:
  static RangeResidualTerms Terms(const Pose2& pose,
                                  const RangeMeasurement& m) {
    const double relative[3] = {pose.x, pose.y, pose.theta};
    return EvaluateRangeResidual(relative, m.u.x(), m.u.y(), m.v.x(), m.v.y(),
                                 m.range, 1.0 / m.sigma);
  }

  std::vector<RangeMeasurement> measurements_;
};

std::vector<RangeMeasurement> MakeMeasurements(const Pose2& truth, int n,
                                               double sigma, double noise,
                                               unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> coordinate(-5.0, 5.0);
  std::normal_distribution<double> gaussian(0.0, 1.0);
  std::vector<RangeMeasurement> measurements(n);
  for (RangeMeasurement& m : measurements) {
    m.u = Eigen::Vector2d(coordinate(rng), coordinate(rng));
    m.v = Eigen::Vector2d(coordinate(rng), coordinate(rng));
    // Independent of range_model.h: Eigen's rotation.
    const Eigen::Matrix2d C =
        Eigen::Rotation2Dd(truth.theta).toRotationMatrix();
    m.range =
        (truth.translation() + C * m.v - m.u).norm() + noise * gaussian(rng);
    m.sigma = sigma;
  }
  return measurements;
}

double HeadingError(double a, double b) { return std::abs(WrapAngle(a - b)); }

TEST(PoseGaussNewtonTest, NoiseFreeConvergesToTheTruth) {
  const Pose2 truth{1.3, -0.7, 0.6};
  const RangeProblem problem(MakeMeasurements(truth, 12, 0.05, 0.0, 1));
  for (const Pose2& start :
       {Pose2{1.5, -0.5, 0.5}, Pose2{1.0, -1.0, 0.8}, Pose2{1.3, -0.7, 0.3}}) {
    Pose2 pose = start;
    const PoseGaussNewtonSummary summary =
        MinimizePoseGaussNewton(problem, PoseGaussNewtonOptions(), &pose);
    EXPECT_FALSE(summary.singular);
    EXPECT_GE(summary.iterations, 2);
    EXPECT_NEAR(pose.x, truth.x, 1e-9);
    EXPECT_NEAR(pose.y, truth.y, 1e-9);
    EXPECT_NEAR(HeadingError(pose.theta, truth.theta), 0.0, 1e-9);
    EXPECT_LT(summary.cost, 1e-15);
    EXPECT_EQ(summary.cost, problem.Cost(pose));
  }
}

TEST(PoseGaussNewtonTest, HeadingStaysWrapped) {
  const Pose2 truth{0.5, 2.0, -M_PI + 0.02};
  const RangeProblem problem(MakeMeasurements(truth, 10, 0.05, 0.0, 2));
  Pose2 pose{0.6, 1.9, M_PI - 0.05};
  const PoseGaussNewtonSummary summary =
      MinimizePoseGaussNewton(problem, PoseGaussNewtonOptions(), &pose);
  EXPECT_FALSE(summary.singular);
  EXPECT_GT(pose.theta, -M_PI);
  EXPECT_LE(pose.theta, M_PI);
  EXPECT_NEAR(pose.theta, truth.theta, 1e-9);
  EXPECT_NEAR(pose.x, truth.x, 1e-9);
}

TEST(PoseGaussNewtonTest, NoisyReachesTheGridMinimum) {
  const Pose2 truth{-2.0, 1.0, 1.2};
  const RangeProblem problem(MakeMeasurements(truth, 12, 0.1, 0.1, 3));
  Pose2 pose{truth.x + 0.2, truth.y - 0.15, truth.theta + 0.1};
  const PoseGaussNewtonSummary summary =
      MinimizePoseGaussNewton(problem, PoseGaussNewtonOptions(), &pose);
  ASSERT_FALSE(summary.singular);
  // Brute force: a 61^3 grid around the truth, then a finer one around its
  // best point.
  auto grid_search = [&](const Pose2& center, double step_xy, double step_theta,
                         Pose2* best) {
    double best_cost = std::numeric_limits<double>::infinity();
    for (int i = -30; i <= 30; ++i) {
      for (int j = -30; j <= 30; ++j) {
        for (int k = -30; k <= 30; ++k) {
          const Pose2 p{center.x + i * step_xy, center.y + j * step_xy,
                        center.theta + k * step_theta};
          const double cost = problem.Cost(p);
          if (cost < best_cost) {
            best_cost = cost;
            *best = p;
          }
        }
      }
    }
    return best_cost;
  };
  Pose2 coarse, fine;
  const double coarse_cost = grid_search(truth, 0.01, 0.005, &coarse);
  const double fine_cost = grid_search(coarse, 0.0005, 0.00025, &fine);
  // The minimum is inside the coarse box (not on its edge).
  EXPECT_LT(std::abs(coarse.x - truth.x), 0.29);
  EXPECT_LT(std::abs(coarse.y - truth.y), 0.29);
  EXPECT_LT(std::abs(coarse.theta - truth.theta), 0.145);
  EXPECT_LE(fine_cost, coarse_cost);
  // Gauss-Newton's point is at least as good as every grid point, and
  // within a fine grid step of the best one.
  EXPECT_LE(summary.cost, fine_cost + 1e-12);
  EXPECT_NEAR(pose.x, fine.x, 0.001);
  EXPECT_NEAR(pose.y, fine.y, 0.001);
  EXPECT_NEAR(pose.theta, fine.theta, 0.0005);
  // The noise moved the minimum off the truth.
  EXPECT_GT(summary.cost, 1e-3);
}

// Normal equations that are not finite: a range with sigma = 0.
TEST(PoseGaussNewtonTest, NonFiniteNormalEquationsAreSingular) {
  std::vector<RangeMeasurement> measurements =
      MakeMeasurements(Pose2{1.0, 1.0, 0.0}, 6, 0.05, 0.0, 4);
  measurements[2].sigma = 0.0;
  measurements[2].range += 0.1;
  const RangeProblem problem(measurements);
  const Pose2 start{1.1, 0.9, 0.1};
  Pose2 pose = start;
  const PoseGaussNewtonSummary summary =
      MinimizePoseGaussNewton(problem, PoseGaussNewtonOptions(), &pose);
  EXPECT_TRUE(summary.singular);
  EXPECT_EQ(summary.iterations, 0);
  EXPECT_EQ(pose.x, start.x);
  EXPECT_EQ(pose.y, start.y);
  EXPECT_EQ(pose.theta, start.theta);
}

// Linearize reports NaN (e.g. NaN data).
struct NaNProblem {
  double Cost(const Pose2&) const { return 1.0; }
  void Linearize(const Pose2&, Eigen::Matrix3d* jtj,
                 Eigen::Vector3d* jtr) const {
    jtj->setIdentity();
    *jtr = Eigen::Vector3d(std::nan(""), 0.0, 0.0);
  }
};

TEST(PoseGaussNewtonTest, NaNStepIsSingular) {
  Pose2 pose{1.0, 2.0, 0.5};
  const PoseGaussNewtonSummary summary =
      MinimizePoseGaussNewton(NaNProblem(), PoseGaussNewtonOptions(), &pose);
  EXPECT_TRUE(summary.singular);
  EXPECT_EQ(summary.iterations, 0);
  EXPECT_EQ(summary.cost, 1.0);
  EXPECT_EQ(pose.x, 1.0);
}

TEST(PoseGaussNewtonTest, MaxIterations) {
  const Pose2 truth{1.3, -0.7, 0.6};
  const RangeProblem problem(MakeMeasurements(truth, 12, 0.05, 0.0, 5));
  const Pose2 start{1.8, -0.2, 0.2};
  PoseGaussNewtonOptions options;
  options.max_iterations = 0;
  Pose2 pose = start;
  PoseGaussNewtonSummary summary =
      MinimizePoseGaussNewton(problem, options, &pose);
  EXPECT_EQ(summary.iterations, 0);
  EXPECT_EQ(pose.x, start.x);
  EXPECT_EQ(summary.cost, problem.Cost(start));

  options.max_iterations = 1;
  summary = MinimizePoseGaussNewton(problem, options, &pose);
  EXPECT_EQ(summary.iterations, 1);
  EXPECT_LT(summary.cost, problem.Cost(start));
  EXPECT_GT(summary.cost, 1e-6);  // one step is not enough from there

  options.max_iterations = 30;
  pose = start;
  summary = MinimizePoseGaussNewton(problem, options, &pose);
  EXPECT_GT(summary.iterations, 1);
  EXPECT_NEAR(pose.x, truth.x, 1e-9);
}

TEST(PoseGaussNewtonTest, Tolerances) {
  const Pose2 truth{1.3, -0.7, 0.6};
  const RangeProblem problem(MakeMeasurements(truth, 12, 0.05, 0.0, 6));
  const Pose2 start{1.8, -0.2, 0.2};
  PoseGaussNewtonOptions options;
  options.relative_cost_tolerance = 1e9;  // any accepted step ends it
  Pose2 pose = start;
  EXPECT_EQ(MinimizePoseGaussNewton(problem, options, &pose).iterations, 1);

  options.relative_cost_tolerance = 0.0;
  options.step_information_tolerance = 1e30;  // every step is "small"
  pose = start;
  EXPECT_EQ(MinimizePoseGaussNewton(problem, options, &pose).iterations, 1);

  options.step_information_tolerance = 0.0;
  pose = start;
  EXPECT_GT(MinimizePoseGaussNewton(problem, options, &pose).iterations, 3);
}

// A flat cost: the step (-1, 0, 0) never lowers it.
struct FlatProblem {
  double Cost(const Pose2&) const { return 1.0; }
  void Linearize(const Pose2&, Eigen::Matrix3d* jtj,
                 Eigen::Vector3d* jtr) const {
    jtj->setIdentity();
    *jtr = Eigen::Vector3d(1.0, 0.0, 0.0);
  }
};

TEST(PoseGaussNewtonTest, AcceptEqualCost) {
  PoseGaussNewtonOptions options;
  options.max_iterations = 4;
  Pose2 pose;
  PoseGaussNewtonSummary summary =
      MinimizePoseGaussNewton(FlatProblem(), options, &pose);
  EXPECT_EQ(summary.iterations, 1);  // rejected, stop
  EXPECT_EQ(pose.x, 0.0);

  options.accept_equal_cost = true;
  options.relative_cost_tolerance = 0.0;
  summary = MinimizePoseGaussNewton(FlatProblem(), options, &pose);
  EXPECT_EQ(summary.iterations, 4);  // each full step accepted
  EXPECT_EQ(pose.x, -4.0);
}

// Cost 1/2 (x - 0.1)^2 with a linearization that points at x = 10: only a
// step of 1/64 (the 7th trial) lowers the cost from x = 0.
struct OvershootProblem {
  double Cost(const Pose2& pose) const {
    return 0.5 * (pose.x - 0.1) * (pose.x - 0.1);
  }
  void Linearize(const Pose2& pose, Eigen::Matrix3d* jtj,
                 Eigen::Vector3d* jtr) const {
    jtj->setIdentity();
    *jtr = Eigen::Vector3d(pose.x - 10.0, 0.0, 0.0);
  }
};

TEST(PoseGaussNewtonTest, MaxStepHalvings) {
  PoseGaussNewtonOptions options;
  options.max_iterations = 1;
  options.max_step_halvings = 6;  // fractions 1 .. 1/32
  Pose2 pose;
  MinimizePoseGaussNewton(OvershootProblem(), options, &pose);
  EXPECT_EQ(pose.x, 0.0);
  options.max_step_halvings = 7;  // ... and 1/64
  MinimizePoseGaussNewton(OvershootProblem(), options, &pose);
  EXPECT_EQ(pose.x, 10.0 / 64.0);
}

}  // namespace
}  // namespace rangepose
