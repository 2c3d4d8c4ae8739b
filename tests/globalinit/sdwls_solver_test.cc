// Tests of the SD-WLS solver (Trawny & Roumeliotis, ICRA 2010, Sec. IV) on
// seeded random instances with ground truth: truth recovery without noise,
// stationarity (14a-c) of every returned point, completeness (Morse count),
// and invariance under rigid motions of either frame and under scaling.
#include "rangepose/globalinit/sdwls_solver.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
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
using testing::ReferenceSdWls;
using testing::SceneScale;

constexpr double kTruthTolerance = 1e-9;  // relative position, abs. heading.

SdWlsResult Solve(const Instance& inst) {
  return inst.full_covariance
             ? SolveSdWls(inst.measurements, inst.range_covariance)
             : SolveSdWls(inst.measurements);
}

std::string Describe(const Pose2& p) {
  std::ostringstream out;
  out.precision(17);
  out << "(" << p.x << ", " << p.y << ", " << p.theta << ")";
  return out.str();
}

// ---------------------------------------------------------------------------
// Noise-free instances: the truth is recovered.

struct NoiseFreeCase {
  int n;
  int seeds;
  Geometry geometry;
  bool full_covariance;
};

class NoiseFreeTest : public ::testing::TestWithParam<NoiseFreeCase> {};

TEST_P(NoiseFreeTest, RecoversTruth) {
  const NoiseFreeCase c = GetParam();
  int failures = 0;
  double worst_position = 0.0, worst_heading = 0.0;
  for (int seed = 0; seed < c.seeds; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = c.n;
    opt.geometry = c.geometry;
    opt.full_covariance = c.full_covariance;
    opt.sigma = 0.01;
    opt.sigma_spread = 3.0;
    opt.add_noise = false;
    opt.unbiased_squared_ranges = true;  // the truth has zero cost.
    const Instance inst = GenerateInstance(opt, 5000 + seed);
    const SdWlsResult r = Solve(inst);
    if (!r.status.ok()) {
      ADD_FAILURE() << "N " << c.n << " seed " << 5000 + seed << ": "
                    << r.status.ToString();
      ++failures;
      continue;
    }
    const double scale = SceneScale(inst.measurements);
    const ReferenceSdWls ref(inst.measurements, inst.range_covariance);
    // N = 3 has up to 6 zero-cost minima; the truth must be one of them.
    // N > 3: the unique zero-cost point is the global minimum.
    double best_pos = 1e300, best_head = 1e300;
    const SdWlsStationaryPoint* match = nullptr;
    if (c.n == 3) {
      for (const SdWlsStationaryPoint& sp : r.stationary_points) {
        const double e = PositionError(sp.pose, inst.truth) / scale +
                         HeadingError(sp.pose, inst.truth);
        if (e < best_pos + best_head) {
          best_pos = PositionError(sp.pose, inst.truth) / scale;
          best_head = HeadingError(sp.pose, inst.truth);
          match = &sp;
        }
      }
    } else {
      best_pos = PositionError(r.pose, inst.truth) / scale;
      best_head = HeadingError(r.pose, inst.truth);
      match = r.stationary_points.empty() ? nullptr : &r.stationary_points[0];
    }
    worst_position = std::max(worst_position, best_pos);
    worst_heading = std::max(worst_heading, best_head);
    const bool ok = best_pos < kTruthTolerance && best_head < kTruthTolerance;
    // ~zero cost: (13) of a relative residual 1e-8 is 1e-16 of the unit.
    // The reported cost may err by the floor of the stationarity test.
    const double zero_cost = 1e-16 * ref.CostUnit();
    const bool zero =
        match != nullptr && ref.Cost(match->pose) < zero_cost &&
        std::abs(match->cost) < 1e-12 * ref.CostTermScale(match->pose);
    if (!ok || !zero) {
      ++failures;
      ADD_FAILURE() << "N " << c.n << " seed " << 5000 + seed << ": truth "
                    << Describe(inst.truth) << " returned "
                    << (match ? Describe(match->pose) : "none")
                    << " rel. position error " << best_pos << " heading error "
                    << best_head << " cost " << (match ? match->cost : -1.0)
                    << " (unit " << ref.CostUnit() << "), "
                    << r.num_real_solutions << " real solutions";
    }
    if (c.n == 3) {
      // The minimal problem (2) has 6 complex solutions; the non-real ones
      // come in conjugate pairs, so 2, 4 or 6 are real (zero-cost points).
      int zero_points = 0;
      for (const SdWlsStationaryPoint& sp : r.stationary_points) {
        if (ref.Cost(sp.pose) < zero_cost) ++zero_points;
      }
      EXPECT_TRUE(zero_points == 2 || zero_points == 4 || zero_points == 6)
          << "N 3 seed " << 5000 + seed << ": " << zero_points
          << " zero-cost stationary points";
    }
  }
  std::printf(
      "[ noise-free ] N %d %s%s: %d seeds, %d failures, worst rel. "
      "position error %.3g, worst heading error %.3g\n",
      c.n, c.geometry == Geometry::kWide ? "wide" : "random walk",
      c.full_covariance ? " full R" : "", c.seeds, failures, worst_position,
      worst_heading);
  EXPECT_EQ(failures, 0);
}

INSTANTIATE_TEST_SUITE_P(
    Sizes, NoiseFreeTest,
    ::testing::Values(NoiseFreeCase{3, 100, Geometry::kRandomWalk, false},
                      NoiseFreeCase{4, 100, Geometry::kRandomWalk, false},
                      NoiseFreeCase{5, 100, Geometry::kRandomWalk, false},
                      NoiseFreeCase{10, 100, Geometry::kRandomWalk, false},
                      NoiseFreeCase{1000, 10, Geometry::kRandomWalk, false},
                      NoiseFreeCase{3, 50, Geometry::kWide, false},
                      NoiseFreeCase{5, 50, Geometry::kWide, false},
                      NoiseFreeCase{5, 50, Geometry::kRandomWalk, true},
                      NoiseFreeCase{10, 30, Geometry::kWide, true}),
    [](const ::testing::TestParamInfo<NoiseFreeCase>& info) {
      return "N" + std::to_string(info.param.n) +
             (info.param.geometry == Geometry::kWide ? "_wide" : "_walk") +
             (info.param.full_covariance ? "_full" : "_diag");
    });

// The low layer on M built from exact squared distances with unit weights.
// Exact data make the truth a multiple eigenvalue of the action matrix, the
// hardest case for the root filter (real_root_tolerance): many seeds, both
// geometries.
TEST(SdWlsStationaryPointsTest, ExactDataMatrixGivesTruth) {
  for (int seed = 0; seed < 400; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = seed < 200 ? 4 + seed % 5 : 4 + seed % 12;
    opt.geometry = seed < 200 ? Geometry::kRandomWalk : Geometry::kWide;
    opt.add_noise = false;
    const Instance inst = GenerateInstance(opt, 7000 + seed);
    Matrix8d M = Matrix8d::Zero();
    for (size_t i = 0; i < inst.measurements.size(); ++i) {
      const RangeMeasurement& m = inst.measurements[i];
      const Vector8d row = LiftedResidualRow(
          m.u, m.v, inst.true_distances(i) * inst.true_distances(i));
      M += row * row.transpose();
    }
    std::vector<SdWlsStationaryPoint> points;
    const int count = SdWlsStationaryPoints(M, SdWlsOptions(), &points);
    EXPECT_EQ(count, 28) << "seed " << 7000 + seed;
    ASSERT_FALSE(points.empty()) << "seed " << 7000 + seed;
    const double scale = SceneScale(inst.measurements);
    EXPECT_LT(PositionError(points[0].pose, inst.truth) / scale,
              kTruthTolerance)
        << "seed " << 7000 + seed << " truth " << Describe(inst.truth)
        << " got " << Describe(points[0].pose);
    EXPECT_LT(HeadingError(points[0].pose, inst.truth), kTruthTolerance)
        << "seed " << 7000 + seed;
  }
}

// ---------------------------------------------------------------------------
// Every returned point is a stationary point of (13); the set is complete.

// Index of a stationary point (number of negative Hessian eigenvalues), or
// -1 when the Hessian is too close to singular to tell.
int MorseIndex(const Matrix8d& M, const Pose2& pose, double length) {
  Eigen::Vector3d g;
  Eigen::Matrix3d H;
  SdWlsCostDerivatives(M, pose, &g, &H);
  // Make the units uniform (x, y in scene lengths).
  const Eigen::Vector3d d(length, length, 1.0);
  H = d.asDiagonal() * H * d.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(H);
  const Eigen::Vector3d l = eig.eigenvalues();
  if (l.cwiseAbs().minCoeff() < 1e-9 * l.cwiseAbs().maxCoeff()) return -1;
  return static_cast<int>((l.array() < 0.0).count());
}

struct StationarityStats {
  int instances = 0;
  int points = 0;
  int failures = 0;
  int morse_failures = 0;
  int morse_skipped = 0;
  double worst_eq14 = 0.0;
  double worst_fd = 0.0;
  double worst_reported = 0.0;
  double worst_cost_error = 0.0;  // relative to CostTermScale.
  int negative_costs = 0;
};

void CheckStationaryPoints(const Instance& inst, uint64_t seed,
                           StationarityStats* stats) {
  const int n = static_cast<int>(inst.measurements.size());
  const SdWlsResult r = Solve(inst);
  ++stats->instances;
  if (!r.status.ok()) {
    ++stats->failures;
    ADD_FAILURE() << "N " << n << " seed " << seed << ": "
                  << r.status.ToString();
    return;
  }
  const ReferenceSdWls ref(inst.measurements, inst.range_covariance);
  Matrix8d M;
  ASSERT_TRUE(
      SdWlsDataMatrix(inst.measurements, inst.range_covariance, &M).ok());
  const double length = SceneScale(inst.measurements);

  EXPECT_EQ(r.num_complex_solutions, 28) << "seed " << seed;
  EXPECT_EQ(r.num_real_solutions, static_cast<int>(r.stationary_points.size()));
  ASSERT_FALSE(r.stationary_points.empty());
  EXPECT_EQ(r.pose.x, r.stationary_points[0].pose.x);
  EXPECT_EQ(r.pose.y, r.stationary_points[0].pose.y);
  EXPECT_EQ(r.pose.theta, r.stationary_points[0].pose.theta);
  EXPECT_EQ(r.cost, r.stationary_points[0].cost);

  int morse_sum = 0;
  bool morse_known = true;
  bool instance_failed = false;
  for (size_t k = 0; k < r.stationary_points.size(); ++k) {
    const SdWlsStationaryPoint& sp = r.stationary_points[k];
    ++stats->points;
    if (k > 0) {
      EXPECT_LE(r.stationary_points[k - 1].cost, sp.cost) << "not sorted";
      for (size_t j = 0; j < k; ++j) {
        const double d =
            PositionError(sp.pose, r.stationary_points[j].pose) / length +
            HeadingError(sp.pose, r.stationary_points[j].pose);
        EXPECT_GT(d, 1e-9) << "seed " << seed << ": points " << j << " and "
                           << k << " coincide";
      }
    }
    // The reported cost is (13) at the pose.
    // The reported cost is (13) at the pose, to 1e-9 relative or 1e-12 of
    // the size of its terms (the floor of any floating-point evaluation is
    // 1e-16 of it; zero-cost points need the floor).
    const double cost = ref.Cost(sp.pose);
    const double cost_error = std::abs(sp.cost - cost);
    stats->worst_cost_error = std::max(stats->worst_cost_error,
                                       cost_error / ref.CostTermScale(sp.pose));
    if (sp.cost < 0.0) ++stats->negative_costs;
    EXPECT_LE(cost_error, 1e-9 * cost + 1e-12 * ref.CostTermScale(sp.pose))
        << "N " << n << " seed " << seed << " point " << k << " reported "
        << sp.cost << " direct " << cost;

    // (14a-b) from the measurements; (14c) holds as the pose stores theta.
    const double eq14 = ref.RelativeEq14(sp.pose).maxCoeff();
    // Central differences of SdWlsCost, relative to the gradient's term
    // magnitudes |J|^T |M| |m| (rounding ~ eps L / h = 1e-10, truncation
    // ~ (h / L)^2 = 1e-12 of it).
    const double hx = 1e-6 * length, ht = 1e-6;
    Eigen::Matrix<double, 8, 3> Jm;
    Eigen::Vector3d g_fd;
    for (int c = 0; c < 3; ++c) {
      const double h = c < 2 ? hx : ht;
      Pose2 a = sp.pose, b = sp.pose;
      (c == 0 ? a.x : c == 1 ? a.y : a.theta) += h;
      (c == 0 ? b.x : c == 1 ? b.y : b.theta) -= h;
      g_fd(c) = (SdWlsCost(M, a) - SdWlsCost(M, b)) / (2 * h);
      Jm.col(c) = (LiftPose(a) - LiftPose(b)) / (2 * h);
    }
    const Eigen::Vector3d g_scale =
        Jm.cwiseAbs().transpose() * M.cwiseAbs() * LiftPose(sp.pose).cwiseAbs();
    const double fd = g_fd.cwiseAbs().cwiseQuotient(g_scale).maxCoeff();
    stats->worst_eq14 = std::max(stats->worst_eq14, eq14);
    stats->worst_fd = std::max(stats->worst_fd, fd);
    stats->worst_reported =
        std::max(stats->worst_reported, sp.polynomial_residual);
    if (!(eq14 < 1e-10) || !(fd < 1e-8) || !(sp.polynomial_residual < 1e-10)) {
      instance_failed = true;
      ADD_FAILURE() << "N " << n << " seed " << seed << " point " << k << " "
                    << Describe(sp.pose) << " cost " << sp.cost
                    << ": relative (14) residual " << eq14
                    << ", finite-difference gradient " << fd
                    << ", reported residual " << sp.polynomial_residual
                    << " (unpolished " << sp.unpolished_residual << ")";
    }
    const int index = MorseIndex(M, sp.pose, length);
    if (index < 0) {
      morse_known = false;
    } else {
      morse_sum += index % 2 == 0 ? 1 : -1;
      EXPECT_EQ(sp.is_minimum, index == 0)
          << "seed " << seed << " point " << k << " index " << index;
    }
  }
  if (instance_failed) ++stats->failures;
  // F is coercive on R^2 x S^1 (quartic in p), so its stationary points
  // satisfy sum (-1)^index = Euler characteristic = 0. A missed minimum or
  // saddle breaks it.
  if (!morse_known) {
    ++stats->morse_skipped;
  } else if (morse_sum != 0) {
    ++stats->morse_failures;
    std::ostringstream points;
    for (const SdWlsStationaryPoint& sp : r.stationary_points) {
      points << " " << Describe(sp.pose) << " idx "
             << MorseIndex(M, sp.pose, length) << " cost " << sp.cost << ";";
    }
    ADD_FAILURE() << "N " << n << " seed " << seed << ": sum of (-1)^index "
                  << morse_sum << " != 0 over " << r.num_real_solutions
                  << " points, some stationary point is missing:"
                  << points.str();
  }
}

TEST(StationarityTest, EveryPointSatisfiesEq14) {
  StationarityStats diag, full;
  const int sizes[] = {3, 4, 5, 7, 10, 20, 50};
  const double sigmas[] = {0.01, 0.05, 0.1, 0.2, 0.5};
  int seed = 0;
  for (int n : sizes) {
    for (double sigma : sigmas) {
      for (int rep = 0; rep < 6; ++rep, ++seed) {
        InstanceOptions opt;
        opt.num_measurements = n;
        opt.sigma = sigma;
        opt.sigma_spread = rep % 2 ? 3.0 : 1.0;
        opt.geometry = rep % 3 == 2 ? Geometry::kWide : Geometry::kRandomWalk;
        opt.full_covariance = false;
        CheckStationaryPoints(GenerateInstance(opt, 20000 + seed), 20000 + seed,
                              &diag);
        opt.full_covariance = true;
        CheckStationaryPoints(GenerateInstance(opt, 30000 + seed), 30000 + seed,
                              &full);
      }
    }
  }
  for (const auto& [name, s] :
       {std::pair<const char*, StationarityStats>{"diagonal", diag},
        {"full", full}}) {
    std::printf(
        "[ stationarity ] %s: %d instances, %d points, %d failing "
        "instances; worst relative (14) %.3g, worst FD gradient %.3g, worst "
        "reported residual %.3g; Morse count failures %d (skipped %d); "
        "worst reported-cost error %.3g of the term scale, %d negative "
        "reported costs\n",
        name, s.instances, s.points, s.failures, s.worst_eq14, s.worst_fd,
        s.worst_reported, s.morse_failures, s.morse_skipped, s.worst_cost_error,
        s.negative_costs);
  }
  EXPECT_EQ(diag.failures + full.failures, 0);
  EXPECT_EQ(diag.morse_failures + full.morse_failures, 0);
}

// A generic symmetric PSD M (not from any measurements) also has 28 complex
// stationary points (docs/sdwls_template.md, "Toric coordinates"); the real
// ones satisfy the gradient condition and the Morse count.
TEST(SdWlsStationaryPointsTest, GenericDataMatrix) {
  std::mt19937_64 rng(99);
  std::normal_distribution<double> normal(0.0, 1.0);
  int morse_failures = 0;
  for (int trial = 0; trial < 100; ++trial) {
    Eigen::Matrix<double, 10, 8> A;
    for (int i = 0; i < 10; ++i) {
      for (int j = 0; j < 8; ++j) A(i, j) = normal(rng);
    }
    const Matrix8d M = A.transpose() * A;
    std::vector<SdWlsStationaryPoint> points;
    EXPECT_EQ(SdWlsStationaryPoints(M, SdWlsOptions(), &points), 28)
        << "trial " << trial;
    int morse_sum = 0;
    bool known = true;
    for (const SdWlsStationaryPoint& sp : points) {
      Eigen::Vector3d g;
      SdWlsCostDerivatives(M, sp.pose, &g);
      const Vector8d m = LiftPose(sp.pose).cwiseAbs();
      EXPECT_LT(g.cwiseAbs().maxCoeff(),
                1e-10 * (M.cwiseAbs() * m).sum() * (1.0 + m.maxCoeff()))
          << "trial " << trial << " " << Describe(sp.pose);
      const int index = MorseIndex(M, sp.pose, 1.0);
      if (index < 0) known = false;
      morse_sum += index % 2 == 0 ? 1 : -1;
    }
    if (known && morse_sum != 0) ++morse_failures;
  }
  EXPECT_EQ(morse_failures, 0);
}

// ---------------------------------------------------------------------------
// Invariance: moving either frame or scaling all lengths moves the answer
// accordingly.

std::vector<RangeMeasurement> MoveFrame1(std::vector<RangeMeasurement> ms,
                                         const Pose2& t1) {
  for (RangeMeasurement& m : ms) m.u = t1.Transform(m.u);
  return ms;
}

std::vector<RangeMeasurement> MoveFrame2(std::vector<RangeMeasurement> ms,
                                         const Pose2& t2) {
  for (RangeMeasurement& m : ms) m.v = t2.Transform(m.v);
  return ms;
}

std::vector<RangeMeasurement> Scale(std::vector<RangeMeasurement> ms,
                                    double k) {
  for (RangeMeasurement& m : ms) {
    m.u *= k;
    m.v *= k;
    m.range *= k;
    m.sigma *= k;
  }
  return ms;
}

struct Transformed {
  const char* name;
  std::vector<RangeMeasurement> measurements;
  Eigen::MatrixXd covariance;
  Pose2 expected;
  double length;  // scene size of the transformed problem.
};

TEST(InvarianceTest, RigidMotionsAndScaling) {
  int failures = 0, skipped = 0, compared = 0;
  double worst_position = 0.0, worst_heading = 0.0;
  for (int seed = 0; seed < 60; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 4 + seed % 12;
    opt.sigma = 0.02 + 0.01 * (seed % 10);
    opt.full_covariance = seed % 3 == 0;
    opt.geometry = seed % 4 == 3 ? Geometry::kWide : Geometry::kRandomWalk;
    const Instance inst = GenerateInstance(opt, 40000 + seed);
    const SdWlsResult base = Solve(inst);
    ASSERT_TRUE(base.status.ok()) << base.status.ToString();
    ASSERT_FALSE(base.stationary_points.empty());
    // A near tie between the two lowest minima could flip under rounding.
    if (base.stationary_points.size() > 1) {
      double second = -1.0;
      for (size_t k = 1; k < base.stationary_points.size(); ++k) {
        if (base.stationary_points[k].is_minimum) {
          second = base.stationary_points[k].cost;
          break;
        }
      }
      if (second >= 0.0 && second - base.cost < 1e-6 * (base.cost + 1e-300)) {
        ++skipped;
        continue;
      }
    }
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> pos(-50.0, 50.0), ang(-M_PI, M_PI);
    const Pose2 t1{pos(rng), pos(rng), ang(rng)};
    const Pose2 t2{pos(rng), pos(rng), ang(rng)};
    const Pose2 far1{1e4, 1e4, ang(rng)};
    const Pose2 far2{-1e4, 1e4, ang(rng)};
    const double L = SceneScale(inst.measurements);
    const Eigen::MatrixXd& R = inst.range_covariance;
    const double mm = 1e-3 / L;  // ranges of about 1 mm.
    const Pose2 p = base.pose;
    std::vector<Transformed> cases = {
        {"frame1", MoveFrame1(inst.measurements, t1), R, t1.Compose(p), L},
        {"frame2", MoveFrame2(inst.measurements, t2), R,
         p.Compose(t2.Inverse()), L},
        {"both", MoveFrame2(MoveFrame1(inst.measurements, t1), t2), R,
         t1.Compose(p).Compose(t2.Inverse()), L},
        {"offset_1e4", MoveFrame2(MoveFrame1(inst.measurements, far1), far2), R,
         far1.Compose(p).Compose(far2.Inverse()), L},
        {"scale_1mm", Scale(inst.measurements, mm), R * mm * mm,
         Pose2{mm * p.x, mm * p.y, p.theta}, mm * L},
        {"scale_1e3", Scale(inst.measurements, 1e3), R * 1e6,
         Pose2{1e3 * p.x, 1e3 * p.y, p.theta}, 1e3 * L},
    };
    for (const Transformed& t : cases) {
      const SdWlsResult r = inst.full_covariance
                                ? SolveSdWls(t.measurements, t.covariance)
                                : SolveSdWls(t.measurements);
      ++compared;
      if (!r.status.ok()) {
        ++failures;
        ADD_FAILURE() << t.name << " seed " << 40000 + seed << ": "
                      << r.status.ToString();
        continue;
      }
      const double dp = PositionError(r.pose, t.expected) / t.length;
      const double dh = HeadingError(r.pose, t.expected);
      worst_position = std::max(worst_position, dp);
      worst_heading = std::max(worst_heading, dh);
      // (13) is invariant; evaluated from the measurements (the reported
      // cost's accuracy is checked in StationarityTest).
      const ReferenceSdWls ref_base(inst.measurements, R);
      const ReferenceSdWls ref_t(t.measurements, t.covariance);
      const double base_cost = ref_base.Cost(base.pose);
      const double cost = ref_t.Cost(r.pose);
      const bool cost_ok =
          std::abs(cost - base_cost) <=
          1e-9 * base_cost + 1e-14 * ref_base.CostTermScale(base.pose);
      // 1e4 m from the origin the coordinates keep about 4 fewer digits of
      // the scene, and the compilers' roundings differ by about 1e-9.
      const double tolerance = std::string(t.name) == "offset_1e4"
                                   ? 10.0 * kTruthTolerance
                                   : kTruthTolerance;
      if (!(dp < tolerance) || !(dh < tolerance) || !cost_ok) {
        ++failures;
        ADD_FAILURE() << t.name << " seed " << 40000 + seed << " N "
                      << opt.num_measurements << ": expected "
                      << Describe(t.expected) << " got " << Describe(r.pose)
                      << " rel. position error " << dp << " heading error "
                      << dh << " cost " << cost << " vs " << base_cost;
      }
    }
  }
  std::printf(
      "[ invariance ] %d comparisons, %d failures, %d seeds skipped "
      "(near-tied minima); worst rel. position %.3g, heading %.3g\n",
      compared, failures, skipped, worst_position, worst_heading);
  EXPECT_EQ(failures, 0);
}

// ---------------------------------------------------------------------------
// Degenerate but valid input: no abort, and a clean status or a valid answer.

TEST(DegenerateTest, RigidFormationDoesNotAbort) {
  // u_i = R0 v_i + t0 for all i: the root count drops to 20
  // (docs/sdwls_template.md, "Failures").
  for (int seed = 0; seed < 20; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 6;
    opt.geometry = Geometry::kWide;
    opt.add_noise = false;
    Instance inst = GenerateInstance(opt, 50000 + seed);
    const Pose2 formation{0.7, -1.2, 0.4};
    for (RangeMeasurement& m : inst.measurements) {
      m.u = formation.Transform(m.v);
      m.range = (inst.truth.Transform(m.v) - m.u).norm();
      if (!(m.range > 0.0)) m.range = 1.0;
    }
    const SdWlsResult r = SolveSdWls(inst.measurements);
    if (r.status.ok()) {
      ASSERT_FALSE(r.stationary_points.empty());
      EXPECT_TRUE(std::isfinite(r.cost));
      EXPECT_TRUE(std::isfinite(r.pose.x) && std::isfinite(r.pose.y) &&
                  std::isfinite(r.pose.theta));
    } else {
      EXPECT_EQ(r.status.code(), StatusCode::kSolverFailure)
          << r.status.ToString();
      EXPECT_FALSE(r.status.message().empty());
    }
  }
}

TEST(DegenerateTest, ExtremeSigmasDoNotAbort) {
  for (double sigma : {1e-12, 1e-8, 10.0, 1e3}) {
    InstanceOptions opt;
    opt.num_measurements = 6;
    opt.sigma = sigma;
    opt.add_noise = false;
    const Instance inst = GenerateInstance(opt, 60000);
    const SdWlsResult r = SolveSdWls(inst.measurements);
    EXPECT_TRUE(r.status.ok() || r.status.code() == StatusCode::kSolverFailure)
        << "sigma " << sigma << ": " << r.status.ToString();
    if (r.status.ok()) {
      EXPECT_TRUE(std::isfinite(r.cost)) << sigma;
    }
  }
}

// N = 100000: the random walk takes the robots about a kilometre from their
// frames while the ranges stay 1-2 m, the hardest case for the lifted form.
// The real-root path (SdWlsOptions::real_roots_only: Hessenberg form,
// Hyman's determinant, Newton per bracket, with the full decomposition as
// fallback) against the full eigen-decomposition on the same M: the same
// stationary points. Noisy instances, and exact-data matrices whose
// eigenvalues cluster (the truth is a multiple root there). The fallback
// must run on some clustered case and give the full path's answer.
TEST(RealRootPathTest, SameStationaryPointsAsFullDecomposition) {
  int compared = 0, fallbacks = 0, fallbacks_exact = 0, points_total = 0;
  int mismatched = 0, extra = 0;
  for (int seed = 0; seed < 600; ++seed) {
    const bool exact = seed >= 300;
    InstanceOptions opt;
    opt.num_measurements = 3 + seed % 10;
    opt.geometry = seed % 2 == 0 ? Geometry::kWide : Geometry::kRandomWalk;
    opt.add_noise = !exact;
    opt.sigma = 0.05;
    const Instance inst = GenerateInstance(opt, 91000 + seed);
    Matrix8d M = Matrix8d::Zero();
    for (size_t i = 0; i < inst.measurements.size(); ++i) {
      const RangeMeasurement& m = inst.measurements[i];
      const double z = exact ? inst.true_distances(i) * inst.true_distances(i)
                             : m.range * m.range;
      const Vector8d row = LiftedResidualRow(m.u, m.v, z);
      M += row * row.transpose();
    }
    SdWlsOptions fast_options, full_options;
    fast_options.real_roots_only = true;
    full_options.real_roots_only = false;
    std::vector<SdWlsStationaryPoint> fast, full;
    bool fell_back = false, full_ran = false;
    const int fast_count =
        SdWlsStationaryPoints(M, fast_options, &fast, &fell_back);
    const int full_count =
        SdWlsStationaryPoints(M, full_options, &full, &full_ran);
    ASSERT_EQ(fast_count, full_count) << "seed " << seed;
    EXPECT_TRUE(full_ran);
    fallbacks += fell_back;
    fallbacks_exact += fell_back && exact;
    ++compared;
    points_total += static_cast<int>(full.size());
    const double scale = 1.0 + inst.truth.translation().norm();
    auto contains = [&](const std::vector<SdWlsStationaryPoint>& set,
                        const SdWlsStationaryPoint& p) {
      for (const SdWlsStationaryPoint& q : set) {
        if ((q.pose.translation() - p.pose.translation()).norm() <
                1e-6 * scale &&
            std::abs(WrapAngle(q.pose.theta - p.pose.theta)) < 1e-6) {
          return true;
        }
      }
      return false;
    };
    // Every point of the full decomposition is found; the fast path may
    // find more (each passed the same stationarity test, relative gradient
    // of (14) below 1e-8: the full decomposition's eigenvector was too
    // inaccurate there).
    bool same = true;
    for (const SdWlsStationaryPoint& p : full) same = same && contains(fast, p);
    for (const SdWlsStationaryPoint& p : fast) {
      if (!contains(full, p)) {
        ++extra;
        EXPECT_LT(p.polynomial_residual, fast_options.stationary_tolerance);
      }
    }
    if (!same) {
      ++mismatched;
      ADD_FAILURE() << "seed " << seed << (exact ? " exact" : " noisy")
                    << ": fast path " << fast.size() << " points (fallback "
                    << fell_back << "), full decomposition " << full.size();
    }
  }
  std::printf(
      "[ real roots ] %d matrices, %d stationary points, %d lost, %d extra; "
      "fallback to the full decomposition %d times (%d on exact data)\n",
      compared, points_total, mismatched, extra, fallbacks, fallbacks_exact);
  EXPECT_GT(fallbacks_exact, 0) << "no clustered case exercised the fallback";
}

TEST(LargeNoiseFreeTest, RecoversTruthAtOneHundredThousand) {
  for (Geometry geometry : {Geometry::kRandomWalk, Geometry::kWide}) {
    for (int seed = 0; seed < 2; ++seed) {
      InstanceOptions opt;
      opt.num_measurements = 100000;
      opt.geometry = geometry;
      opt.sigma = 0.01;
      opt.add_noise = false;
      opt.unbiased_squared_ranges = true;
      const Instance inst = GenerateInstance(opt, 7000 + seed);
      const SdWlsResult r = SolveSdWls(inst.measurements);
      ASSERT_TRUE(r.status.ok()) << r.status.ToString();
      const double scale = SceneScale(inst.measurements);
      EXPECT_LT(PositionError(r.pose, inst.truth) / scale, 1e-9)
          << "seed " << 7000 + seed;
      EXPECT_LT(HeadingError(r.pose, inst.truth), 1e-9)
          << "seed " << 7000 + seed;
      ASSERT_FALSE(r.stationary_points.empty());
      EXPECT_LT(r.stationary_points[0].polynomial_residual, 1e-8);
    }
  }
}

}  // namespace
}  // namespace rangepose

namespace rangepose {
namespace {

// Root-set corruptions for the self-check (SdWlsOptions::
// root_set_hook_for_testing): the action matrix "loses" roots.
void DropAllRoots(std::vector<SdWlsStationaryPoint>* roots) { roots->clear(); }
void KeepLastRoot(std::vector<SdWlsStationaryPoint>* roots) {
  if (roots->size() > 1) roots->erase(roots->begin(), roots->end() - 1);
}

// The self-check finds a lost global minimum and repairs it: with the root
// set emptied, or cut to one root, the answer is the uncorrupted solve's
// (checked against the brute force in sdwls_brute_force_test.cc).
TEST(SelfCheckTest, RepairsACorruptedRootSet) {
  int repaired = 0, instances = 0;
  for (int seed = 0; seed < 40; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 4 + seed % 6;
    opt.full_covariance = seed % 3 == 0;
    const Instance inst = GenerateInstance(opt, 900000 + seed);
    auto solve = [&](const SdWlsOptions& o) {
      return inst.full_covariance
                 ? SolveSdWls(inst.measurements, inst.range_covariance, o)
                 : SolveSdWls(inst.measurements, o);
    };
    const SdWlsResult clean = solve(SdWlsOptions());
    ASSERT_TRUE(clean.status.ok()) << clean.status.ToString();
    EXPECT_FALSE(clean.repaired) << "seed " << seed;
    const ReferenceSdWls ref(inst.measurements, inst.range_covariance);
    for (auto hook : {&DropAllRoots, &KeepLastRoot}) {
      SdWlsOptions o;
      o.root_set_hook_for_testing = hook;
      const SdWlsResult r = solve(o);
      ++instances;
      ASSERT_TRUE(r.status.ok())
          << "seed " << seed << ": " << r.status.ToString();
      repaired += r.repaired;
      EXPECT_LE(ref.Cost(r.pose),
                ref.Cost(clean.pose) * (1.0 + 1e-9) + 1e-20 * ref.CostUnit())
          << "seed " << seed;
      // An emptied root set can only be answered by the repair.
      if (hook == &DropAllRoots) {
        EXPECT_TRUE(r.repaired);
      }
    }
  }
  std::printf("[ self-check ] %d corrupted solves, %d repaired\n", instances,
              repaired);
  EXPECT_GE(repaired, 40);
}

// Without the repair, a root set that lost the global minimum is reported,
// never returned as ok.
TEST(SelfCheckTest, ReportsALostMinimumWithoutRepair) {
  int failures = 0;
  for (int seed = 0; seed < 40; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 4 + seed % 6;
    const Instance inst = GenerateInstance(opt, 910000 + seed);
    const SdWlsResult clean = SolveSdWls(inst.measurements);
    ASSERT_TRUE(clean.status.ok()) << clean.status.ToString();
    SdWlsOptions o;
    o.repair = false;
    o.root_set_hook_for_testing = &KeepLastRoot;
    const SdWlsResult r = SolveSdWls(inst.measurements, o);
    const ReferenceSdWls ref(inst.measurements, inst.range_covariance);
    if (r.status.ok()) {
      // Then the kept root was the global minimum.
      EXPECT_LE(ref.Cost(r.pose),
                ref.Cost(clean.pose) * (1.0 + 1e-9) + 1e-20 * ref.CostUnit())
          << "seed " << seed;
    } else {
      ++failures;
      EXPECT_EQ(r.status.code(), StatusCode::kSolverFailure);
      EXPECT_NE(r.status.message().find("self-check"), std::string::npos)
          << r.status.message();
    }
  }
  std::printf("[ self-check ] 40 solves cut to one root: %d reported\n",
              failures);
  EXPECT_GE(failures, 10);
}

// One very precise range among ordinary ones (weights spanning 2.5e21): the
// global minimum of (13), against the brute force's cost function.
TEST(SelfCheckTest, OnePreciseRangeAmongOrdinaryOnes) {
  for (int seed = 0; seed < 10; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 8;
    Instance inst = GenerateInstance(opt, 920000 + seed);
    inst.measurements[3].sigma = 1e-12;
    inst.measurements[3].range = inst.true_distances(3);
    const SdWlsResult r = SolveSdWls(inst.measurements);
    ASSERT_TRUE(r.status.ok())
        << "seed " << seed << ": " << r.status.ToString();
    // Near the truth, and the precise range is met.
    EXPECT_LT(PositionError(r.pose, inst.truth), 0.5) << "seed " << seed;
    EXPECT_LT(HeadingError(r.pose, inst.truth), 0.3) << "seed " << seed;
    const double d3 =
        (r.pose.Transform(inst.measurements[3].v) - inst.measurements[3].u)
            .norm();
    EXPECT_NEAR(d3, inst.measurements[3].range, 1e-9) << "seed " << seed;
  }
}

// The same instances: is_minimum of every stationary point against finite
// differences of (13) on the precise range's constraint surface. In the
// limit of its infinite weight a point is a minimum exactly when the other
// ranges' cost, restricted to the surface e_3 = 0, has a positive definite
// Hessian (its own Hessian, 1e21 times larger along e_3's gradient, is all
// rounding in the other directions).
TEST(SelfCheckTest, PreciseRangeClassifiesMinimaOnItsConstraint) {
  int checked = 0, minima = 0;
  for (int seed = 0; seed < 10; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 8;
    Instance inst = GenerateInstance(opt, 920000 + seed);
    const std::vector<RangeMeasurement>& ms = inst.measurements;
    inst.measurements[3].sigma = 1e-12;
    inst.measurements[3].range = inst.true_distances(3);
    const SdWlsResult r = SolveSdWls(ms);
    ASSERT_TRUE(r.status.ok()) << r.status.ToString();
    // e_i = |p + C v_i - u_i|^2 - (z_i^2 - sigma_i^2) (eq. 21) and its
    // gradient; (13) weighs it by 1 / (4 z^2 sigma^2 + 2 sigma^4) (eq. 22).
    auto error = [&ms](int i, const Eigen::Vector3d& x, Eigen::Vector3d* g) {
      const Pose2 pose{x(0), x(1), x(2)};
      const Eigen::Vector2d Cv = pose.rotation() * ms[i].v;
      const Eigen::Vector2d w = pose.translation() + Cv - ms[i].u;
      if (g != nullptr) *g << 2 * w, 2 * (w.y() * Cv.x() - w.x() * Cv.y());
      const double z = ms[i].range, s = ms[i].sigma;
      return w.squaredNorm() - (z * z - s * s);
    };
    auto others = [&](const Eigen::Vector3d& x) {
      double cost = 0.0;
      for (int i = 0; i < 8; ++i) {
        if (i == 3) continue;
        const double z = ms[i].range, s = ms[i].sigma;
        const double e = error(i, x, nullptr);
        cost += 0.5 * e * e / (4 * z * z * s * s + 2 * s * s * s * s);
      }
      return cost;
    };
    auto project = [&](Eigen::Vector3d x) {
      for (int it = 0; it < 6; ++it) {
        Eigen::Vector3d g;
        const double e = error(3, x, &g);
        x -= g * (e / g.squaredNorm());
      }
      return x;
    };
    for (const SdWlsStationaryPoint& sp : r.stationary_points) {
      const Eigen::Vector3d x0 =
          project(Eigen::Vector3d(sp.pose.x, sp.pose.y, sp.pose.theta));
      Eigen::Vector3d g;
      error(3, x0, &g);
      // An orthonormal basis (t1, t2) of the tangent plane.
      Eigen::Matrix3d basis = Eigen::Matrix3d::Identity();
      basis.col(0) = g.normalized();
      const Eigen::Matrix3d Q = basis.householderQr().householderQ();
      const Eigen::Vector3d t1 = Q.col(1), t2 = Q.col(2);
      const double h = 1e-4;
      auto f = [&](double a, double b) {
        return others(project(x0 + h * (a * t1 + b * t2)));
      };
      Eigen::Matrix2d H;
      H(0, 0) = f(1, 0) - 2 * f(0, 0) + f(-1, 0);
      H(1, 1) = f(0, 1) - 2 * f(0, 0) + f(0, -1);
      H(0, 1) = H(1, 0) = (f(1, 1) - f(1, -1) - f(-1, 1) + f(-1, -1)) / 4;
      const Eigen::Vector2d eig =
          Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(H / (h * h))
              .eigenvalues();
      if (std::abs(eig(0)) < 1e-3 * std::abs(eig(1))) continue;  // too flat
      ++checked;
      minima += eig(0) > 0.0;
      EXPECT_EQ(sp.is_minimum, eig(0) > 0.0)
          << "seed " << seed << " at " << Describe(sp.pose) << ", cost "
          << sp.cost << ": constrained Hessian eigenvalues " << eig.transpose();
    }
    EXPECT_TRUE(r.stationary_points.front().is_minimum) << "seed " << seed;
  }
  std::printf("[ precise range ] %d stationary points classified, %d minima\n",
              checked, minima);
  EXPECT_GE(checked, 20);
}

}  // namespace
}  // namespace rangepose
