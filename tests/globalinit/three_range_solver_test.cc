// Tests of the three-range minimal solver (system (2a-b) of Trawny &
// Roumeliotis, ICRA 2010, with N = 3) on seeded random triples: the truth is
// among the returned poses, every pose satisfies the three equations, there
// are never more than 6, a brute-force scan over the heading finds no root
// the solver missed, theta = pi is not special, and degenerate input gives
// an error status, never a NaN pose.
#include "rangepose/globalinit/three_range_solver.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include "rangepose/testing/instances.h"

namespace rangepose {
namespace {

using testing::GenerateInstance;
using testing::Geometry;
using testing::HeadingError;
using testing::Instance;
using testing::InstanceOptions;
using testing::PositionError;
using testing::SceneScale;

std::string Describe(const Pose2& p) {
  std::ostringstream out;
  out.precision(17);
  out << "(" << p.x << ", " << p.y << ", " << p.theta << ")";
  return out.str();
}

Status Solve(const std::vector<RangeMeasurement>& ms,
             std::vector<Pose2>* poses) {
  return SolveThreeRanges(ms[0], ms[1], ms[2], poses);
}

// max_i ||p + C v_i - u_i| - z_i|, straight from eq. (1).
double MaxRangeResidual(const std::vector<RangeMeasurement>& ms,
                        const Pose2& pose) {
  double worst = 0.0;
  for (const RangeMeasurement& m : ms) {
    worst =
        std::max(worst, std::abs((pose.Transform(m.v) - m.u).norm() - m.range));
  }
  return worst;
}

struct TripleCase {
  Geometry geometry;
  bool attach_frames_at_first;
  bool add_noise;
  int seeds;
};

std::vector<RangeMeasurement> MakeTriple(const TripleCase& c, int seed,
                                         Pose2* truth) {
  InstanceOptions opt;
  opt.num_measurements = 3;
  opt.geometry = c.geometry;
  opt.attach_frames_at_first = c.attach_frames_at_first;
  opt.add_noise = c.add_noise;
  opt.sigma = 0.05;
  const Instance inst = GenerateInstance(opt, 7000 + seed);
  if (truth != nullptr) *truth = inst.truth;
  return inst.measurements;
}

// ---------------------------------------------------------------------------
// The reference: the residual of equation 1 as a function of the heading
// alone, written independently of the solver (real 2 x 2 Cramer on the
// original coordinates, no shift, no complex numbers):
//   eq. i - eq. 1:  2 p . ((C v_i - u_i) - (C v_1 - u_1))
//                     = z_i^2 - z_1^2 - |C v_i - u_i|^2 + |C v_1 - u_1|^2,
//   p = n / det,  g(phi) = |n + det (C v_1 - u_1)|^2 - det^2 z_1^2
// (= det^2 (|w_1|^2 - z_1^2), a polynomial in cos, sin without poles).
struct HeadingResidual {
  double g = 0.0;
  double det = 0.0;
  Eigen::Vector2d p = Eigen::Vector2d::Zero();
};

HeadingResidual EvaluateHeading(const std::vector<RangeMeasurement>& ms,
                                double phi) {
  const Eigen::Matrix2d C = RotationMatrix(phi);
  const Eigen::Vector2d w1 = C * ms[0].v - ms[0].u;
  Eigen::Matrix2d A;
  Eigen::Vector2d rhs;
  for (int k = 0; k < 2; ++k) {
    const Eigen::Vector2d wi = C * ms[k + 1].v - ms[k + 1].u;
    A.row(k) = 2.0 * (wi - w1).transpose();
    rhs(k) = ms[k + 1].range * ms[k + 1].range - ms[0].range * ms[0].range -
             wi.squaredNorm() + w1.squaredNorm();
  }
  HeadingResidual h;
  h.det = A(0, 0) * A(1, 1) - A(0, 1) * A(1, 0);
  Eigen::Matrix2d adj;
  adj << A(1, 1), -A(0, 1), -A(1, 0), A(0, 0);
  const Eigen::Vector2d n = adj * rhs;
  h.g = (n + h.det * w1).squaredNorm() -
        h.det * h.det * ms[0].range * ms[0].range;
  h.p = n / h.det;
  return h;
}

// Every sign change of g on a grid of `samples` headings, refined by
// bisection.
std::vector<double> BruteForceHeadings(const std::vector<RangeMeasurement>& ms,
                                       int samples) {
  std::vector<double> roots;
  double prev_phi = -M_PI;
  double prev_g = EvaluateHeading(ms, prev_phi).g;
  for (int k = 1; k <= samples; ++k) {
    const double phi = -M_PI + 2.0 * M_PI * k / samples;
    const double g = EvaluateHeading(ms, phi).g;
    if ((prev_g < 0.0) != (g < 0.0)) {
      double lo = prev_phi, hi = phi, g_lo = prev_g;
      for (int it = 0; it < 80; ++it) {
        const double mid = 0.5 * (lo + hi);
        const double g_mid = EvaluateHeading(ms, mid).g;
        if ((g_mid < 0.0) == (g_lo < 0.0)) {
          lo = mid;
          g_lo = g_mid;
        } else {
          hi = mid;
        }
      }
      roots.push_back(WrapAngle(0.5 * (lo + hi)));
    }
    prev_phi = phi;
    prev_g = g;
  }
  return roots;
}

class ThreeRangeTripleTest : public ::testing::TestWithParam<TripleCase> {};
class ThreeRangeNoiseFreeTest : public ::testing::TestWithParam<TripleCase> {};

// Noise-free triples: the truth is among the poses (relative 1e-8).
TEST_P(ThreeRangeNoiseFreeTest, TruthAmongSolutions) {
  const TripleCase c = GetParam();
  int histogram[kMaxThreeRangeSolutions + 1] = {0};
  for (int seed = 0; seed < c.seeds; ++seed) {
    Pose2 truth;
    const std::vector<RangeMeasurement> ms = MakeTriple(c, seed, &truth);
    std::vector<Pose2> poses;
    const Status s = Solve(ms, &poses);
    ASSERT_TRUE(s.ok()) << "seed " << seed << ": " << s.ToString();
    ASSERT_LE(poses.size(), static_cast<size_t>(kMaxThreeRangeSolutions));
    ++histogram[poses.size()];
    const double scale = SceneScale(ms);
    double best = std::numeric_limits<double>::infinity();
    for (const Pose2& p : poses) {
      best = std::min(best, std::max(PositionError(p, truth) / scale,
                                     HeadingError(p, truth)));
    }
    EXPECT_LT(best, 1e-8) << "seed " << seed << ": truth " << Describe(truth)
                          << " not among " << poses.size() << " poses";
  }
  std::ostringstream out;
  for (int k = 0; k <= kMaxThreeRangeSolutions; ++k) {
    out << " " << k << ":" << histogram[k];
  }
  std::printf("real solutions per triple (count:triples):%s\n",
              out.str().c_str());
  EXPECT_EQ(histogram[0], 0);  // the truth is always one.
}

// Every returned pose satisfies the three range equations (noise-free or
// not), and is finite.
TEST_P(ThreeRangeTripleTest, EverySolutionFitsExactly) {
  const TripleCase c = GetParam();
  for (int seed = 0; seed < c.seeds; ++seed) {
    const std::vector<RangeMeasurement> ms = MakeTriple(c, seed, nullptr);
    std::vector<Pose2> poses;
    const Status s = Solve(ms, &poses);
    ASSERT_TRUE(s.ok()) << "seed " << seed << ": " << s.ToString();
    ASSERT_LE(poses.size(), static_cast<size_t>(kMaxThreeRangeSolutions));
    const double scale = SceneScale(ms);
    for (const Pose2& p : poses) {
      ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) &&
                  std::isfinite(p.theta));
      EXPECT_GT(p.theta, -M_PI);
      EXPECT_LE(p.theta, M_PI);
      EXPECT_LT(MaxRangeResidual(ms, p) / scale, 1e-9)
          << "seed " << seed << " pose " << Describe(p);
    }
    // Distinct poses.
    for (size_t i = 0; i < poses.size(); ++i) {
      for (size_t j = i + 1; j < poses.size(); ++j) {
        EXPECT_GT(std::max(PositionError(poses[i], poses[j]) / scale,
                           HeadingError(poses[i], poses[j])),
                  1e-8)
            << "seed " << seed << ": duplicate poses";
      }
    }
  }
}

// Completeness: every heading where the brute-force residual g(phi) changes
// sign (20000 samples, bisection) is a returned pose.
TEST_P(ThreeRangeTripleTest, FindsEveryBruteForceRoot) {
  const TripleCase c = GetParam();
  int brute_roots = 0;
  for (int seed = 0; seed < c.seeds; ++seed) {
    const std::vector<RangeMeasurement> ms = MakeTriple(c, seed, nullptr);
    std::vector<Pose2> poses;
    ASSERT_TRUE(Solve(ms, &poses).ok());
    const double scale = SceneScale(ms);
    for (double phi : BruteForceHeadings(ms, 20000)) {
      ++brute_roots;
      const HeadingResidual h = EvaluateHeading(ms, phi);
      bool matched = false;
      for (const Pose2& p : poses) {
        if (std::abs(WrapAngle(p.theta - phi)) < 1e-6 &&
            (p.translation() - h.p).norm() / scale < 1e-5) {
          matched = true;
        }
      }
      EXPECT_TRUE(matched) << "seed " << seed
                           << ": brute-force root phi = " << phi
                           << " p = " << h.p.transpose() << " not among "
                           << poses.size() << " poses";
    }
    // Conversely each pose is a root of g (relative to its terms).
    for (const Pose2& p : poses) {
      const HeadingResidual h = EvaluateHeading(ms, p.theta);
      const double g_scale =
          h.det * h.det * (ms[0].range * ms[0].range + scale * scale);
      EXPECT_LT(std::abs(h.g), 1e-7 * g_scale) << "seed " << seed;
    }
  }
  EXPECT_GT(brute_roots, c.seeds);  // at least the truth-like ones.
}

std::string CaseName(const TripleCase& c) {
  std::string name = c.geometry == Geometry::kWide ? "Wide" : "RandomWalk";
  if (c.geometry == Geometry::kRandomWalk) {
    name += c.attach_frames_at_first ? "Attached" : "Offset";
  }
  name += c.add_noise ? "Noisy" : "NoiseFree";
  return name;
}
std::string CaseName(const ::testing::TestParamInfo<TripleCase>& info) {
  return CaseName(info.param);
}
void PrintTo(const TripleCase& c, std::ostream* os) {
  *os << CaseName(c) << ", " << c.seeds << " seeds";
}

INSTANTIATE_TEST_SUITE_P(
    Triples, ThreeRangeNoiseFreeTest,
    ::testing::Values(TripleCase{Geometry::kRandomWalk, true, false, 500},
                      TripleCase{Geometry::kRandomWalk, false, false, 300},
                      TripleCase{Geometry::kWide, false, false, 500}),
    [](const ::testing::TestParamInfo<TripleCase>& info) {
      return CaseName(info);
    });
INSTANTIATE_TEST_SUITE_P(
    Triples, ThreeRangeTripleTest,
    ::testing::Values(TripleCase{Geometry::kRandomWalk, true, false, 500},
                      TripleCase{Geometry::kRandomWalk, false, false, 300},
                      TripleCase{Geometry::kWide, false, false, 500},
                      TripleCase{Geometry::kRandomWalk, true, true, 300},
                      TripleCase{Geometry::kWide, false, true, 300}),
    [](const ::testing::TestParamInfo<TripleCase>& info) {
      return CaseName(info);
    });

// Brute force finds up to 6 roots on wide geometries: the bound is reached.
// (On random triples the solver returns 2, 4 or 6 real poses, 6 in about 5 %
// of them.)
TEST(ThreeRangeSolverTest, SixRealSolutionsOccur) {
  int max_count = 0;
  for (int seed = 0; seed < 3000 && max_count < 6; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 3;
    opt.geometry = Geometry::kWide;
    opt.add_noise = false;
    const Instance inst = GenerateInstance(opt, 9000 + seed);
    std::vector<Pose2> poses;
    ASSERT_TRUE(Solve(inst.measurements, &poses).ok());
    max_count = std::max(max_count, static_cast<int>(poses.size()));
  }
  EXPECT_EQ(max_count, kMaxThreeRangeSolutions);
}

// ---------------------------------------------------------------------------
// Headings at and near pi (where tan(theta / 2) would be singular), large
// offsets and small scales.

std::vector<RangeMeasurement> Exact(const Pose2& truth,
                                    const std::vector<Eigen::Vector2d>& u,
                                    const std::vector<Eigen::Vector2d>& v) {
  std::vector<RangeMeasurement> ms(3);
  for (int i = 0; i < 3; ++i) {
    ms[i].u = u[i];
    ms[i].v = v[i];
    ms[i].range = (truth.Transform(v[i]) - u[i]).norm();
    ms[i].sigma = 0.05;
  }
  return ms;
}

TEST(ThreeRangeSolverTest, HeadingAtPi) {
  const std::vector<Eigen::Vector2d> u = {{0.0, 0.0}, {4.0, 1.0}, {1.0, 5.0}};
  const std::vector<Eigen::Vector2d> v = {{0.0, 0.0}, {3.0, -2.0}, {-1.0, 4.0}};
  for (double theta : {M_PI, -M_PI + 1e-12, M_PI - 1e-9, 0.0, M_PI / 2}) {
    const Pose2 truth{1.5, -0.7, WrapAngle(theta)};
    const std::vector<RangeMeasurement> ms = Exact(truth, u, v);
    std::vector<Pose2> poses;
    ASSERT_TRUE(Solve(ms, &poses).ok());
    double best = std::numeric_limits<double>::infinity();
    for (const Pose2& p : poses) {
      best = std::min(best, PositionError(p, truth) + HeadingError(p, truth));
    }
    EXPECT_LT(best, 1e-9) << "theta " << theta;
  }
}

// Frames far from the origin (1e4 m) and scenes of 1 mm to 1 km: robot 2's
// positions r_i in {1} are u_i plus a scaled offset, v_i = C^T (r_i - p).
TEST(ThreeRangeSolverTest, InvariantToOffsetAndScale) {
  const std::vector<Eigen::Vector2d> u0 = {{0.0, 0.0}, {4.0, 1.0}, {1.0, 5.0}};
  const std::vector<Eigen::Vector2d> d0 = {
      {1.0, 0.5}, {-1.2, 0.4}, {0.3, -1.5}};
  const double cases[][2] = {{1e-3, 0.0}, {1.0, 0.0}, {1e3, 0.0},
                             {1.0, 1e4},  {1e3, 1e4}, {1e-2, 1e2}};
  for (const auto& sc : cases) {
    {
      const double scale = sc[0], offset = sc[1];
      const Pose2 truth{offset, -offset, 2.0};
      const Eigen::Matrix2d C = RotationMatrix(truth.theta);
      std::vector<Eigen::Vector2d> u, v;
      for (int i = 0; i < 3; ++i) {
        u.push_back(scale * u0[i] + Eigen::Vector2d(-offset, 0.5 * offset));
        const Eigen::Vector2d r = u.back() + scale * d0[i];
        v.push_back(C.transpose() * (r - truth.translation()));
      }
      const std::vector<RangeMeasurement> ms = Exact(truth, u, v);
      std::vector<Pose2> poses;
      const Status s = Solve(ms, &poses);
      ASSERT_TRUE(s.ok()) << s.ToString();
      double best = std::numeric_limits<double>::infinity();
      for (const Pose2& p : poses) {
        best = std::min(best, std::max(PositionError(p, truth) / scale,
                                       HeadingError(p, truth)));
      }
      // The coordinates' rounding, eps * offset relative to the scene, errs
      // the heading, which moves p by |v_1| ~ offset times as much.
      const double r = offset / scale;
      EXPECT_LT(best, 1e-8 + 1e-12 * r * r)
          << "scale " << scale << " offset " << offset;
    }
  }
}

// ---------------------------------------------------------------------------
// Degenerate and invalid input: an error status, an empty vector, no NaN.

void ExpectError(const std::vector<RangeMeasurement>& ms, StatusCode code,
                 const char* what) {
  std::vector<Pose2> poses = {Pose2{1.0, 2.0, 3.0}};  // must be cleared.
  const Status s = Solve(ms, &poses);
  EXPECT_EQ(s.code(), code) << what << ": " << s.ToString();
  EXPECT_FALSE(s.message().empty()) << what;
  EXPECT_TRUE(poses.empty()) << what;
}

TEST(ThreeRangeSolverTest, DegenerateInput) {
  const Pose2 truth{1.0, 0.5, 0.7};
  // Robot 2 static: heading unobservable.
  ExpectError(Exact(truth, {{0, 0}, {3, 1}, {1, 4}}, {{1, 1}, {1, 1}, {1, 1}}),
              StatusCode::kUnobservable, "robot 2 static");
  // Robot 1 static.
  ExpectError(Exact(truth, {{2, 2}, {2, 2}, {2, 2}}, {{0, 0}, {3, 1}, {1, 4}}),
              StatusCode::kUnobservable, "robot 1 static");
  // Robot 2 static and robot 1 on a line: also unobservable.
  ExpectError(Exact(truth, {{0, 0}, {1, 1}, {3, 3}}, {{0, 0}, {0, 0}, {0, 0}}),
              StatusCode::kUnobservable, "static and collinear");
  // Both collinear with the same spacing ratio: D(theta) = 0 for every
  // heading.
  ExpectError(Exact(truth, {{0, 0}, {1, 0}, {3, 0}}, {{0, 0}, {0, 2}, {0, 6}}),
              StatusCode::kSolverFailure, "collinear, equal ratios");
  // Invalid values.
  std::vector<RangeMeasurement> ms =
      Exact(truth, {{0, 0}, {3, 1}, {1, 4}}, {{0, 0}, {2, -1}, {-1, 3}});
  std::vector<RangeMeasurement> bad = ms;
  bad[1].range = 0.0;
  ExpectError(bad, StatusCode::kInvalidArgument, "zero range");
  bad = ms;
  bad[2].range = -1.0;
  ExpectError(bad, StatusCode::kInvalidArgument, "negative range");
  bad = ms;
  bad[0].u.x() = std::numeric_limits<double>::quiet_NaN();
  ExpectError(bad, StatusCode::kInvalidArgument, "NaN u");
  bad = ms;
  bad[2].v.y() = std::numeric_limits<double>::infinity();
  ExpectError(bad, StatusCode::kInvalidArgument, "infinite v");
  bad = ms;
  bad[1].range = std::numeric_limits<double>::infinity();
  ExpectError(bad, StatusCode::kInvalidArgument, "infinite range");
  EXPECT_EQ(SolveThreeRanges(ms[0], ms[1], ms[2], nullptr).code(),
            StatusCode::kInvalidArgument);
}

// Near-degenerate and inconsistent triples: ok or an error, never a NaN pose,
// and every returned pose fits.
TEST(ThreeRangeSolverTest, NearDegenerateNeverNaN) {
  const Pose2 truth{1.0, 0.5, 0.7};
  for (double eps : {1e-3, 1e-6, 1e-9, 1e-12, 1e-15}) {
    for (int variant = 0; variant < 3; ++variant) {
      std::vector<Eigen::Vector2d> u = {{0, 0}, {1, 0}, {3, 0}};
      std::vector<Eigen::Vector2d> v = {{0, 0}, {0, 2}, {0, 6}};
      if (variant == 0) u[2].y() += eps;
      if (variant == 1) v = {{1, 1}, {1 + eps, 1}, {1, 1 - eps}};
      if (variant == 2) v[1].x() += eps;
      std::vector<RangeMeasurement> ms = Exact(truth, u, v);
      std::vector<Pose2> poses;
      const Status s = Solve(ms, &poses);
      if (!s.ok()) {
        EXPECT_TRUE(poses.empty());
        continue;
      }
      for (const Pose2& p : poses) {
        ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) &&
                    std::isfinite(p.theta));
        EXPECT_LT(MaxRangeResidual(ms, p), 1e-6) << "eps " << eps;
      }
    }
  }
  // Inconsistent ranges (triangle inequality broken): no solution is fine.
  std::vector<RangeMeasurement> ms =
      Exact(truth, {{0, 0}, {3, 1}, {1, 4}}, {{0, 0}, {2, -1}, {-1, 3}});
  ms[1].range += 50.0;
  std::vector<Pose2> poses;
  ASSERT_TRUE(Solve(ms, &poses).ok());
  EXPECT_TRUE(poses.empty());
}

}  // namespace
}  // namespace rangepose
