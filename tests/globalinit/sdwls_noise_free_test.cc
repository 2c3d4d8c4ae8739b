// Noise-free sweep of SolveSdWls (Trawny & Roumeliotis, ICRA 2010, Sec. IV):
// many seeded instances of several geometries (N = 3..50, near and far
// field, diagonal and full R). Checked against independent truth:
//  - with z'_i = d_i^2 exactly (ranges sqrt(d_i^2 + R_ii), eq. 21) the truth
//    is the zero-cost minimum of (13) and must be returned to 1e-9;
//  - every returned stationary point has a small gradient of (13), by
//    central differences of the reference cost (not the solver's measure);
//  - exact ranges d_i with sigma > 0 are not noise-free for (13): eq. (21)
//    subtracts R_ii, so (13) at the truth is > 0 and its minimum lies
//    O(sigma^2) away; the solver must return that minimum, not the truth.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "rangepose/globalinit/sdwls_solver.h"
#include "rangepose/testing/instances.h"

namespace rangepose {
namespace {

using testing::GenerateInstance;
using testing::Geometry;
using testing::HeadingError;
using testing::Instance;
using testing::InstanceOptions;
using testing::PositionError;
using testing::ReferenceSdWls;
using testing::SceneScale;

std::string Describe(const Pose2& p) {
  std::ostringstream out;
  out.precision(17);
  out << "(" << p.x << ", " << p.y << ", " << p.theta << ")";
  return out.str();
}

SdWlsResult Solve(const Instance& inst) {
  return inst.full_covariance
             ? SolveSdWls(inst.measurements, inst.range_covariance)
             : SolveSdWls(inst.measurements);
}

// Far field: u_i, v_i uniform in [-M, M]^2 in their own frames, the robots
// D = ratio M apart. Ranges exact; `unbiased` gives sqrt(d_i^2 + R_ii).
Instance FarFieldInstance(double ratio, int n, bool full, bool unbiased,
                          uint64_t seed) {
  std::mt19937_64 rng(seed);
  constexpr double kHalfWidth = 10.0;  // M, metres.
  Instance inst;
  const double bearing = testing::Uniform(rng, -M_PI, M_PI);
  const double distance = ratio * kHalfWidth;
  inst.truth.theta = testing::Uniform(rng, -M_PI, M_PI);
  inst.truth.x = distance * std::cos(bearing);
  inst.truth.y = distance * std::sin(bearing);
  Eigen::VectorXd sigmas(n);
  inst.measurements.resize(n);
  inst.true_distances.resize(n);
  for (int i = 0; i < n; ++i) {
    RangeMeasurement& m = inst.measurements[i];
    m.u = testing::UniformVector2(rng, -kHalfWidth, kHalfWidth);
    m.v = testing::UniformVector2(rng, -kHalfWidth, kHalfWidth);
    sigmas(i) = testing::Uniform(rng, 0.02, 0.1);
    m.sigma = sigmas(i);
    inst.true_distances(i) = (inst.truth.Transform(m.v) - m.u).norm();
  }
  inst.full_covariance = full;
  if (full) {
    const Eigen::MatrixXd K = testing::RandomCorrelation(n, rng);
    inst.range_covariance = sigmas.asDiagonal() *
                            (0.5 * K + 0.5 * Eigen::MatrixXd::Identity(n, n)) *
                            sigmas.asDiagonal();
  } else {
    inst.range_covariance = sigmas.array().square().matrix().asDiagonal();
  }
  for (int i = 0; i < n; ++i) {
    const double d = inst.true_distances(i);
    inst.measurements[i].range =
        unbiased ? std::sqrt(d * d + inst.range_covariance(i, i)) : d;
  }
  return inst;
}

// The gradient of (13) by five-point central differences of the reference
// cost, each component over the magnitude of its terms: with t_j = |e_j| +
// |w_j|^2 + |z'_j|, sum_ij |W_ij| t_j |d e_i / d q_k| (d e_i / d p = 2 w_i,
// d e_i / d theta = 2 w_i^T J C v_i, bounded by 2 |w_i| |v_i|). (13) is
// quartic in p, so the stencil is exact there up to rounding; the steps move
// each w_i by at most 1e-3 of the ranges. A point off by a relative delta
// gives ~delta.
double FiniteDifferenceGradient(const ReferenceSdWls& ref, const Pose2& pose) {
  const std::vector<RangeMeasurement>& ms = ref.measurements();
  const int n = ref.size();
  const Eigen::Matrix2d C = RotationMatrix(pose.theta);
  Eigen::VectorXd t(n), wn(n), vn(n);
  double range2 = 0.0, v_max = 0.0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d w = pose.translation() + C * ms[i].v - ms[i].u;
    const double z = ref.squared_ranges()(i);
    t(i) = std::abs(w.squaredNorm() - z) + w.squaredNorm() + std::abs(z);
    wn(i) = w.norm();
    vn(i) = ms[i].v.norm();
    range2 += ms[i].range * ms[i].range / n;
    v_max = std::max(v_max, vn(i));
  }
  const Eigen::VectorXd Wt = ref.weight().cwiseAbs() * t;
  const double range = std::sqrt(range2);
  const double scale[3] = {2.0 * Wt.dot(wn), 2.0 * Wt.dot(wn),
                           2.0 * Wt.dot(wn.cwiseProduct(vn))};
  const double step[3] = {1e-3 * range, 1e-3 * range,
                          1e-3 * range / std::max(v_max, range)};
  double worst = 0.0;
  for (int k = 0; k < 3; ++k) {
    auto at = [&](double offset) {
      Pose2 q = pose;
      (k == 0 ? q.x : k == 1 ? q.y : q.theta) += offset;
      return ref.Cost(q);
    };
    const double h = step[k];
    const double g =
        (8.0 * (at(h) - at(-h)) - (at(2 * h) - at(-2 * h))) / (12.0 * h);
    worst = std::max(worst, std::abs(g) / scale[k]);
  }
  return worst;
}

constexpr double kTruthTolerance = 1e-9;  // relative position, abs. heading.
constexpr double kGradientTolerance = 1e-7;

struct SweepCase {
  const char* name;
  int n;
  bool full;
  double far_ratio;  // 0: near field (random walk), < 0: wide box.
  int seeds;
};

Instance SweepInstance(const SweepCase& c, bool unbiased, uint64_t seed) {
  if (c.far_ratio > 0.0) {
    return FarFieldInstance(c.far_ratio, c.n, c.full, unbiased, seed);
  }
  InstanceOptions opt;
  opt.num_measurements = c.n;
  opt.geometry = c.far_ratio < 0.0 ? Geometry::kWide : Geometry::kRandomWalk;
  opt.full_covariance = c.full;
  opt.sigma = 0.02;
  opt.sigma_spread = 4.0;
  opt.add_noise = false;
  opt.unbiased_squared_ranges = unbiased;
  return GenerateInstance(opt, seed);
}

class NoiseFreeSweepTest : public ::testing::TestWithParam<SweepCase> {};

TEST_P(NoiseFreeSweepTest, ReturnsTruthWithZeroCost) {
  const SweepCase c = GetParam();
  int failures = 0;
  double worst_position = 0.0, worst_heading = 0.0, worst_gradient = 0.0;
  for (int k = 0; k < c.seeds; ++k) {
    const uint64_t seed = 910000 + 100 * static_cast<uint64_t>(c.n) + k;
    const Instance inst = SweepInstance(c, /*unbiased=*/true, seed);
    const SdWlsResult r = Solve(inst);
    if (!r.status.ok() || r.stationary_points.empty()) {
      ++failures;
      ADD_FAILURE() << c.name << " seed " << seed << ": "
                    << r.status.ToString();
      continue;
    }
    const double scale = SceneScale(inst.measurements);
    const ReferenceSdWls ref(inst.measurements, inst.range_covariance);
    // N = 3 has several zero-cost minima: the truth must be one of them.
    const SdWlsStationaryPoint* match = &r.stationary_points.front();
    if (c.n == 3) {
      for (const SdWlsStationaryPoint& sp : r.stationary_points) {
        if (PositionError(sp.pose, inst.truth) <
            PositionError(match->pose, inst.truth)) {
          match = &sp;
        }
      }
    }
    const double position = PositionError(match->pose, inst.truth) / scale;
    const double heading = HeadingError(match->pose, inst.truth);
    worst_position = std::max(worst_position, position);
    worst_heading = std::max(worst_heading, heading);
    const double zero_cost = 1e-16 * ref.CostUnit();
    const bool zero = ref.Cost(r.pose) < zero_cost &&
                      std::abs(r.cost) < 1e-12 * ref.CostTermScale(r.pose);
    if (!(position < kTruthTolerance && heading < kTruthTolerance) || !zero) {
      ++failures;
      ADD_FAILURE() << c.name << " seed " << seed << ": truth "
                    << Describe(inst.truth) << " returned "
                    << Describe(match->pose) << " rel. position error "
                    << position << " heading error " << heading << " cost "
                    << r.cost << " reference cost " << ref.Cost(r.pose)
                    << " (unit " << ref.CostUnit() << ")";
    }
    // Every returned point is stationary by (13)'s own finite differences.
    for (const SdWlsStationaryPoint& sp : r.stationary_points) {
      const double g = FiniteDifferenceGradient(ref, sp.pose);
      worst_gradient = std::max(worst_gradient, g);
      EXPECT_LT(g, kGradientTolerance)
          << c.name << " seed " << seed << ": point " << Describe(sp.pose)
          << " cost " << sp.cost << " solver residual "
          << sp.polynomial_residual;
    }
  }
  std::printf(
      "[ noise-free sweep ] %s: %d seeds, %d failures, worst rel. position "
      "%.3g, heading %.3g, FD gradient %.3g\n",
      c.name, c.seeds, failures, worst_position, worst_heading, worst_gradient);
  EXPECT_EQ(failures, 0);
}

// Exact ranges with sigma > 0: (13) at the truth is positive (eq. 21
// subtracts R_ii), so the truth is not its minimum. The solver's answer must be
// the minimum: stationary by finite differences, below (13) at the truth, and
// O(sigma^2) from the truth (N = 3: at one of its zero-cost points).
TEST_P(NoiseFreeSweepTest, ExactRangesWithSigmaGiveTheMinimumOf13) {
  const SweepCase c = GetParam();
  double worst_offset = 0.0;
  for (int k = 0; k < std::min(c.seeds, 10); ++k) {
    const uint64_t seed = 920000 + 100 * static_cast<uint64_t>(c.n) + k;
    const Instance inst = SweepInstance(c, /*unbiased=*/false, seed);
    const SdWlsResult r = Solve(inst);
    ASSERT_TRUE(r.status.ok()) << c.name << " seed " << seed;
    const double scale = SceneScale(inst.measurements);
    const ReferenceSdWls ref(inst.measurements, inst.range_covariance);
    EXPECT_GT(ref.Cost(inst.truth), 0.0);
    EXPECT_LT(ref.Cost(r.pose), ref.Cost(inst.truth)) << c.name << " " << seed;
    EXPECT_LT(FiniteDifferenceGradient(ref, r.pose), kGradientTolerance)
        << c.name << " seed " << seed << " " << Describe(r.pose);
    worst_offset =
        std::max(worst_offset, PositionError(r.pose, inst.truth) / scale);
  }
  std::printf("[ exact ranges, sigma > 0 ] %s: worst rel. offset %.3g\n",
              c.name, worst_offset);
}

INSTANTIATE_TEST_SUITE_P(
    Geometries, NoiseFreeSweepTest,
    ::testing::Values(SweepCase{"near_N3_diag", 3, false, 0.0, 60},
                      SweepCase{"near_N4_diag", 4, false, 0.0, 60},
                      SweepCase{"near_N6_full", 6, true, 0.0, 60},
                      SweepCase{"near_N12_diag", 12, false, 0.0, 40},
                      SweepCase{"near_N50_full", 50, true, 0.0, 20},
                      SweepCase{"wide_N3_full", 3, true, -1.0, 60},
                      SweepCase{"wide_N6_diag", 6, false, -1.0, 60},
                      SweepCase{"wide_N20_full", 20, true, -1.0, 30},
                      SweepCase{"wide_N50_diag", 50, false, -1.0, 20},
                      SweepCase{"far30_N5_diag", 5, false, 30.0, 40},
                      SweepCase{"far30_N10_full", 10, true, 30.0, 40},
                      SweepCase{"far300_N8_diag", 8, false, 300.0, 40},
                      SweepCase{"far300_N50_full", 50, true, 300.0, 20}),
    [](const ::testing::TestParamInfo<SweepCase>& info) {
      return std::string(info.param.name);
    });

// The finite-difference check can fail: a minimum moved by 1e-6 of the
// scene is caught.
TEST(NoiseFreeSweepCheckTest, GradientCheckCatchesAnOffsetPoint) {
  InstanceOptions opt;
  opt.num_measurements = 8;
  opt.geometry = Geometry::kWide;
  opt.add_noise = false;
  opt.unbiased_squared_ranges = true;
  const Instance inst = GenerateInstance(opt, 930001);
  const ReferenceSdWls ref(inst.measurements, inst.range_covariance);
  const double scale = SceneScale(inst.measurements);
  EXPECT_LT(FiniteDifferenceGradient(ref, inst.truth), 1e-9);
  Pose2 off = inst.truth;
  off.x += 1e-6 * scale;
  EXPECT_GT(FiniteDifferenceGradient(ref, off), kGradientTolerance);
  off = inst.truth;
  off.theta += 1e-6;
  EXPECT_GT(FiniteDifferenceGradient(ref, off), kGradientTolerance);
}

// The reported instance (u, v uniform in [-5, 5]^2, truth (3, -2, 0.7),
// sigma 0.05, ranges |p + C v - u| exactly): the 1e-4 offset is the minimum
// of (13) under eq. (21); with z'_i = d_i^2 the truth comes back.
TEST(NoiseFreeSweepCheckTest, ReportedInstance) {
  const double data[6][5] = {
      {3.3498163050200898, 0.9655402696788729, 1.2927316974905025,
       0.8103647878035645, 1.5174455388421662},
      {-2.111367583087964, -4.570484293057886, 0.9991227313227293,
       0.35248105361650683, 6.636378364474662},
      {4.736543951062142, 0.9647170406468843, 4.957771042185515,
       0.019460846969260537, 2.0573578781498885},
      {2.9026316441872124, 4.103393812954527, 2.7102257640250746,
       -0.05838221371690455, 4.924727716118407},
      {1.881544475917451, -3.1000852661227682, 4.976744931721894,
       4.786219213695594, 8.176954310964222},
      {4.814789806272664, -2.1525994998235145, -1.0643195503330038,
       -1.7807473720779496, 2.405502778539026}};
  const Pose2 truth{3.0, -2.0, 0.7};
  std::vector<RangeMeasurement> ms(6);
  for (int i = 0; i < 6; ++i) {
    ms[i].u = Eigen::Vector2d(data[i][0], data[i][1]);
    ms[i].v = Eigen::Vector2d(data[i][2], data[i][3]);
    ms[i].range = data[i][4];
    ms[i].sigma = 0.05;
    ASSERT_NEAR((truth.Transform(ms[i].v) - ms[i].u).norm(), ms[i].range,
                1e-12);
  }
  const double scale = SceneScale(ms);
  {
    const SdWlsResult r = SolveSdWls(ms);
    ASSERT_TRUE(r.status.ok());
    const ReferenceSdWls ref(ms);
    EXPECT_GT(ref.Cost(truth), 2e-4);  // eq. (21): z'_i = d_i^2 - 0.0025.
    EXPECT_LT(ref.Cost(r.pose), 0.5 * ref.Cost(truth));
    EXPECT_NEAR(r.cost, ref.Cost(r.pose), 1e-12);
    EXPECT_LT(FiniteDifferenceGradient(ref, r.pose), kGradientTolerance);
    EXPECT_GT(PositionError(r.pose, truth), 1e-5);
  }
  {
    std::vector<RangeMeasurement> unbiased(ms);
    for (RangeMeasurement& m : unbiased) {
      m.range = std::sqrt(m.range * m.range + m.sigma * m.sigma);
    }
    const SdWlsResult r = SolveSdWls(unbiased);
    ASSERT_TRUE(r.status.ok());
    EXPECT_LT(PositionError(r.pose, truth) / scale, kTruthTolerance)
        << Describe(r.pose);
    EXPECT_LT(HeadingError(r.pose, truth), kTruthTolerance);
    EXPECT_LT(r.cost, 1e-20);
  }
  {
    // The offset is the O(sigma^2) bias of eq. (21): sigma = 1e-6 moves the
    // minimum by ~1e-12.
    std::vector<RangeMeasurement> tiny(ms);
    for (RangeMeasurement& m : tiny) m.sigma = 1e-6;
    const SdWlsResult r = SolveSdWls(tiny);
    ASSERT_TRUE(r.status.ok());
    EXPECT_LT(PositionError(r.pose, truth) / scale, kTruthTolerance)
        << Describe(r.pose);
    EXPECT_LT(HeadingError(r.pose, truth), kTruthTolerance);
  }
}

}  // namespace
}  // namespace rangepose
