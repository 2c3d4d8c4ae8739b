#include "rangepose/globalinit/linear_five_distance.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <sstream>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"
#include "rangepose/testing/instances.h"

namespace rangepose {
namespace {

using ::testing::HasSubstr;

struct Instance {
  Pose2 truth;
  std::vector<RangeMeasurement> measurements;
};

// Simulation of Trawny & Roumeliotis Sec. V: robot 1 moves 3-6 m between
// measurements, robot 2 stays 1-2 m from it, random relative pose. With
// `anchored` the frames sit at the first measurement (u_1 = v_1 = 0);
// otherwise u_1, v_1 are random.
Instance MakeInstance(std::mt19937& rng, int n, double sigma, bool anchored) {
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  std::uniform_real_distribution<double> step(3.0, 6.0);
  std::uniform_real_distribution<double> apart(1.0, 2.0);
  std::uniform_real_distribution<double> offset(-5.0, 5.0);
  std::normal_distribution<double> noise(0.0, sigma);
  auto dir = [](double a) { return Eigen::Vector2d(std::cos(a), std::sin(a)); };

  const double phi = angle(rng);
  const Eigen::Matrix2d c = RotationMatrix(phi);
  Eigen::Vector2d u = Eigen::Vector2d::Zero();
  Eigen::Vector2d v1 = Eigen::Vector2d::Zero();
  if (!anchored) {
    u = testing::DrawVector2(offset, rng);
    v1 = testing::DrawVector2(offset, rng);
  }
  // Robot 2 at the first measurement, in frame {1}; then p = g_1 - C v_1.
  // Direction before length: the order GCC always used (see DrawVector2).
  const Eigen::Vector2d first_direction = dir(angle(rng));
  const Eigen::Vector2d g1 = u + apart(rng) * first_direction;
  const Eigen::Vector2d p = g1 - c * v1;

  Instance instance;
  instance.truth = Pose2{p.x(), p.y(), phi};
  for (int i = 0; i < n; ++i) {
    if (i > 0) {
      const Eigen::Vector2d direction = dir(angle(rng));
      u += step(rng) * direction;
    }
    Eigen::Vector2d g = g1;
    if (i > 0) {
      const Eigen::Vector2d direction = dir(angle(rng));
      g = u + apart(rng) * direction;
    }
    RangeMeasurement m;
    m.u = u;
    m.v = c.transpose() * (g - p);
    m.range = (g - u).norm() + (sigma > 0.0 ? noise(rng) : 0.0);
    m.sigma = sigma > 0.0 ? sigma : 0.01;
    instance.measurements.push_back(m);
  }
  return instance;
}

double PositionError(const Pose2& a, const Pose2& b) {
  return (a.translation() - b.translation()).norm();
}

double AngleError(const Pose2& a, const Pose2& b) {
  return std::abs(WrapAngle(a.theta - b.theta));
}

double Percentile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  const size_t k = static_cast<size_t>(q * (values.size() - 1));
  return values[k];
}

struct ExactCase {
  int n;
  bool anchored;
};

class LinearFiveDistanceExactTest : public ::testing::TestWithParam<ExactCase> {
};

TEST_P(LinearFiveDistanceExactTest, RecoversTruthWithoutNoise) {
  const ExactCase param = GetParam();
  std::mt19937 rng(1000 + 17 * param.n + (param.anchored ? 0 : 1));
  const int kTrials = 300;
  double worst_position = 0.0, worst_angle = 0.0;
  for (int trial = 0; trial < kTrials; ++trial) {
    const Instance instance = MakeInstance(rng, param.n, 0.0, param.anchored);
    const LinearFiveDistanceResult result =
        SolveLinearFiveDistance(instance.measurements);
    ASSERT_TRUE(result.status.ok())
        << "trial " << trial << ": " << result.status.ToString();
    EXPECT_GT(result.condition_number, 0.0);
    EXPECT_TRUE(std::isfinite(result.condition_number));
    const double ep = PositionError(result.pose, instance.truth);
    const double ea = AngleError(result.pose, instance.truth);
    EXPECT_LT(ep, 1e-8) << "trial " << trial;
    EXPECT_LT(ea, 1e-8) << "trial " << trial;
    EXPECT_GT(result.pose.theta, -M_PI);
    EXPECT_LE(result.pose.theta, M_PI);
    worst_position = std::max(worst_position, ep);
    worst_angle = std::max(worst_angle, ea);
  }
  std::ostringstream worst;
  worst << worst_position << " m, " << worst_angle << " rad";
  RecordProperty("worst_error", worst.str());
}

INSTANTIATE_TEST_SUITE_P(
    Sizes, LinearFiveDistanceExactTest,
    ::testing::Values(ExactCase{5, true}, ExactCase{6, true},
                      ExactCase{8, true}, ExactCase{20, true},
                      ExactCase{5, false}, ExactCase{8, false},
                      ExactCase{20, false}),
    [](const ::testing::TestParamInfo<ExactCase>& info) {
      return "N" + std::to_string(info.param.n) +
             (info.param.anchored ? "_anchored" : "_shifted");
    });

// The estimate is equivariant: re-expressing frame {1} by a rigid motion T
// (u -> T u) must change the answer to T * pose, also with noise.
TEST(LinearFiveDistanceTest, EquivariantUnderChangeOfFrameOne) {
  std::mt19937 rng(7);
  const Pose2 change{3.0, -2.0, 1.1};
  for (int trial = 0; trial < 50; ++trial) {
    Instance instance = MakeInstance(rng, 6, 0.02, false);
    const LinearFiveDistanceResult a =
        SolveLinearFiveDistance(instance.measurements);
    for (RangeMeasurement& m : instance.measurements) {
      m.u = change.Transform(m.u);
    }
    const LinearFiveDistanceResult b =
        SolveLinearFiveDistance(instance.measurements);
    ASSERT_TRUE(a.status.ok()) << a.status.ToString();
    ASSERT_TRUE(b.status.ok()) << b.status.ToString();
    const Pose2 expected = change.Compose(a.pose);
    EXPECT_LT(PositionError(b.pose, expected), 1e-7) << "trial " << trial;
    EXPECT_LT(AngleError(b.pose, expected), 1e-7) << "trial " << trial;
  }
}

// Errors of the N = 5 method over `trials` random instances (infinite when
// the solver fails).
void NoisyErrors(uint32_t seed, double sigma, int trials,
                 std::vector<double>* position_errors,
                 std::vector<double>* angle_errors, int* failures) {
  std::mt19937 rng(seed);
  *failures = 0;
  for (int trial = 0; trial < trials; ++trial) {
    const Instance instance = MakeInstance(rng, 5, sigma, true);
    const LinearFiveDistanceResult result =
        SolveLinearFiveDistance(instance.measurements);
    if (!result.status.ok()) {
      ++*failures;
      position_errors->push_back(std::numeric_limits<double>::infinity());
      angle_errors->push_back(std::numeric_limits<double>::infinity());
      continue;
    }
    position_errors->push_back(PositionError(result.pose, instance.truth));
    angle_errors->push_back(AngleError(result.pose, instance.truth));
  }
}

// The paper's simulation (Sec. V), sigma = 0.01 m. The method has a heavy
// tail (p95 position error about 0.3 m here, about 9x that of WLS; medians
// about 2x in position and 3.5x in angle, as the paper reports), so the
// 95% bound is set on the angle and the p90 one on the position.
TEST(LinearFiveDistanceTest, SmallNoiseGivesSmallErrors) {
  std::vector<double> position_errors, angle_errors;
  int failures = 0;
  NoisyErrors(2010, 0.01, 1000, &position_errors, &angle_errors, &failures);
  EXPECT_LE(failures, 10);
  EXPECT_LT(Percentile(position_errors, 0.5), 0.05);
  EXPECT_LT(Percentile(angle_errors, 0.5), 0.02);
  EXPECT_LT(Percentile(position_errors, 0.9), 0.2);
  EXPECT_LT(Percentile(position_errors, 0.95), 0.5);
  EXPECT_LT(Percentile(angle_errors, 0.95), 0.2);
}

// Same geometry and noise directions, noise 10x smaller: the errors are
// first order in the noise (no bias, no exact-only shortcut).
TEST(LinearFiveDistanceTest, ErrorsScaleWithNoise) {
  std::vector<double> p_small, a_small, p_large, a_large;
  int failures = 0;
  NoisyErrors(77, 0.001, 400, &p_small, &a_small, &failures);
  EXPECT_EQ(failures, 0);
  NoisyErrors(77, 0.01, 400, &p_large, &a_large, &failures);
  EXPECT_EQ(failures, 0);
  const double ratio_p = Percentile(p_small, 0.5) / Percentile(p_large, 0.5);
  const double ratio_a = Percentile(a_small, 0.5) / Percentile(a_large, 0.5);
  EXPECT_GT(ratio_p, 0.05);
  EXPECT_LT(ratio_p, 0.2);
  EXPECT_GT(ratio_a, 0.05);
  EXPECT_LT(ratio_a, 0.2);
}

TEST(LinearFiveDistanceTest, MoreMeasurementsReduceNoiseError) {
  std::mt19937 rng(99);
  std::vector<double> errors5, errors20;
  for (int trial = 0; trial < 300; ++trial) {
    for (int n : {5, 20}) {
      const Instance instance = MakeInstance(rng, n, 0.01, true);
      const LinearFiveDistanceResult result =
          SolveLinearFiveDistance(instance.measurements);
      const double e = result.status.ok()
                           ? AngleError(result.pose, instance.truth)
                           : std::numeric_limits<double>::infinity();
      (n == 5 ? errors5 : errors20).push_back(e);
    }
  }
  EXPECT_LT(Percentile(errors20, 0.5), Percentile(errors5, 0.5));
}

TEST(LinearFiveDistanceTest, SigmaIsIgnored) {
  std::mt19937 rng(3);
  Instance instance = MakeInstance(rng, 5, 0.0, true);
  for (RangeMeasurement& m : instance.measurements) m.sigma = 0.0;
  const LinearFiveDistanceResult result =
      SolveLinearFiveDistance(instance.measurements);
  ASSERT_TRUE(result.status.ok()) << result.status.ToString();
  EXPECT_LT(PositionError(result.pose, instance.truth), 1e-8);
}

TEST(LinearFiveDistanceTest, RejectsTooFewMeasurements) {
  std::mt19937 rng(4);
  for (int n = 0; n < 5; ++n) {
    const Instance instance = MakeInstance(rng, n, 0.0, true);
    const LinearFiveDistanceResult result =
        SolveLinearFiveDistance(instance.measurements);
    EXPECT_EQ(result.status.code(), StatusCode::kInvalidArgument) << n;
    EXPECT_THAT(result.status.message(), HasSubstr("at least 5"));
  }
}

TEST(LinearFiveDistanceTest, RejectsNonFiniteAndNonPositiveInput) {
  std::mt19937 rng(5);
  const Instance good = MakeInstance(rng, 6, 0.0, true);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  struct BadCase {
    void (*corrupt)(RangeMeasurement&, double, double);
    const char* field;
  };
  const BadCase cases[] = {
      {[](RangeMeasurement& m, double n, double) { m.u.x() = n; },
       "measurements[2].u"},
      {[](RangeMeasurement& m, double, double i) { m.v.y() = i; },
       "measurements[2].v"},
      {[](RangeMeasurement& m, double n, double) { m.range = n; },
       "measurements[2].range"},
      {[](RangeMeasurement& m, double, double i) { m.range = i; },
       "measurements[2].range"},
      {[](RangeMeasurement& m, double, double) { m.range = 0.0; },
       "measurements[2].range"},
      {[](RangeMeasurement& m, double, double) { m.range = -1.0; },
       "measurements[2].range"},
  };
  for (const BadCase& bad : cases) {
    std::vector<RangeMeasurement> measurements = good.measurements;
    bad.corrupt(measurements[2], nan, inf);
    const LinearFiveDistanceResult result =
        SolveLinearFiveDistance(measurements);
    EXPECT_EQ(result.status.code(), StatusCode::kInvalidArgument) << bad.field;
    EXPECT_THAT(result.status.message(), HasSubstr(bad.field));
  }
}

TEST(LinearFiveDistanceTest, CoincidentPositionsAreUnobservable) {
  std::mt19937 rng(6);
  const Instance instance = MakeInstance(rng, 6, 0.0, false);
  std::vector<RangeMeasurement> same_u = instance.measurements;
  for (RangeMeasurement& m : same_u) m.u = same_u[0].u;
  const LinearFiveDistanceResult a = SolveLinearFiveDistance(same_u);
  EXPECT_EQ(a.status.code(), StatusCode::kUnobservable);
  EXPECT_THAT(a.status.message(), HasSubstr("all u coincide"));

  std::vector<RangeMeasurement> same_v = instance.measurements;
  for (RangeMeasurement& m : same_v) m.v = same_v[0].v;
  const LinearFiveDistanceResult b = SolveLinearFiveDistance(same_v);
  EXPECT_EQ(b.status.code(), StatusCode::kUnobservable);
  EXPECT_THAT(b.status.message(), HasSubstr("all v coincide"));
}

// Both robots stay on the x-axis of frame {1}: the mirror image of the pose
// in that axis fits the data equally well, so the method must report failure
// instead of returning one of them.
TEST(LinearFiveDistanceTest, CollinearMotionFailsCleanly) {
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> along(-10.0, 10.0);
  const Pose2 truth{1.2, 0.4, 0.7};
  std::vector<RangeMeasurement> measurements;
  for (int i = 0; i < 6; ++i) {
    RangeMeasurement m;
    m.u = Eigen::Vector2d(along(rng), 0.0);
    const Eigen::Vector2d g(along(rng), 0.0);  // robot 2, in frame {1}.
    m.v = truth.Inverse().Transform(g);
    m.range = std::max((g - m.u).norm(), 1e-3);
    measurements.push_back(m);
  }
  const LinearFiveDistanceResult result = SolveLinearFiveDistance(measurements);
  EXPECT_EQ(result.status.code(), StatusCode::kSolverFailure);
  EXPECT_THAT(result.status.message(), HasSubstr("degenerate geometry"));
}

}  // namespace
}  // namespace rangepose
