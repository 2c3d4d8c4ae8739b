// Estimate()'s refined pose is the maximum-likelihood (WLS) optimum: the
// global minimum of cost (5), 1/2 r^T r with r = L^-1 e, R = L L^T,
// e_i = |p + C v_i - u_i| - z_i, for diagonal and for full (correlated) R.
//
// Checked against an independent brute-force minimisation of (5) written
// here from the measurements (no Ceres, no SD-WLS):
//  1. On a grid of kNumHeadings headings, (5) is minimised over the
//     translation p by Levenberg-Marquardt in 2D from several starts: the
//     linear least-squares solution of the squared ranges in (|p|^2, x, y),
//     the minima found at the neighbouring heading (sweeps in both
//     directions), and, at every kRingEvery-th heading, rings of points
//     around the centroid of a_i = u_i - C v_i.
//  2. The lowest local minima of the heading profile (and the truth) are
//     polished by 3D Levenberg-Marquardt on (x, y, theta).
// Estimate() reaches the optimum when its cost (5), evaluated here, is within
// kTightTolerance (relative) of the brute force's; it fails when the brute
// force is lower by more than that.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "rangepose/solvers/estimator.h"
#include "rangepose/testing/instances.h"

namespace rangepose {
namespace {

using testing::GenerateInstance;
using testing::Geometry;
using testing::HeadingError;
using testing::Instance;
using testing::InstanceOptions;
using testing::PositionError;

constexpr int kNumHeadings = 360;
constexpr int kNumPolished = 8;  // lowest profile minima polished in 3D.
constexpr int kMaxMinimaPerHeading = 4;
constexpr int kRingEvery = 8;  // headings with the rings of starts.
// Estimate reached the optimum when |cost - brute force| <= this relative.
constexpr double kTightTolerance = 1e-9;
constexpr double kCostFloor = 1e-14;  // absolute, for near-zero costs.

// Fixed-capacity Eigen types (no heap allocation in the inner loops).
constexpr int kMaxN = 32;
using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxN, 1>;
template <int D>
using Jac = Eigen::Matrix<double, Eigen::Dynamic, D, 0, kMaxN, D>;
using Jac2 = Jac<2>;
using Jac3 = Jac<3>;
using MatN =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxN, kMaxN>;
using Mat2N = Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, kMaxN>;

std::string Describe(const Pose2& p) {
  std::ostringstream out;
  out.precision(17);
  out << "(" << p.x << ", " << p.y << ", " << p.theta << ")";
  return out.str();
}

// Cost (5) and its whitened residuals, from the measurements.
class WlsReference {
 public:
  // `covariance` null: R = diag(sigma_i^2).
  WlsReference(const std::vector<RangeMeasurement>& ms,
               const Eigen::MatrixXd* covariance)
      : n_(static_cast<int>(ms.size())), u_(2, n_), v_(2, n_), z_(n_) {
    for (int i = 0; i < n_; ++i) {
      u_.col(i) = ms[i].u;
      v_.col(i) = ms[i].v;
      z_(i) = ms[i].range;
    }
    if (covariance != nullptr) {
      full_ = true;
      const Eigen::MatrixXd L = covariance->llt().matrixL();
      linv_ = L.triangularView<Eigen::Lower>().solve(
          Eigen::MatrixXd::Identity(n_, n_));
    } else {
      inv_sigma_.resize(n_);
      for (int i = 0; i < n_; ++i) inv_sigma_(i) = 1.0 / ms[i].sigma;
    }
    Eigen::Vector2d cu = u_.rowwise().mean(), cv = v_.rowwise().mean();
    for (int i = 0; i < n_; ++i) {
      scale_ = std::max(
          {scale_, (u_.col(i) - cu).norm(), (v_.col(i) - cv).norm(), z_(i)});
    }
  }

  int size() const { return n_; }
  double scale() const { return scale_; }
  const Vec& ranges() const { return z_; }

  // Whitens e (n) and, when given, the rows of J (n x k) in place.
  template <typename M>
  void Whiten(Vec* e, M* J) const {
    if (full_) {
      *e = linv_.triangularView<Eigen::Lower>() * *e;
      if (J != nullptr) *J = linv_.triangularView<Eigen::Lower>() * *J;
    } else {
      *e = e->cwiseProduct(inv_sigma_);
      if (J != nullptr) *J = inv_sigma_.asDiagonal() * *J;
    }
  }

  // a_i = u_i - C v_i for a fixed heading: e_i = |p - a_i| - z_i.
  Mat2N Anchors(double theta) const { return u_ - RotationMatrix(theta) * v_; }

  // Whitened residuals over p for fixed anchors; J: n x 2.
  double TranslationCost(const Mat2N& a, const Eigen::Vector2d& p, Vec* r,
                         Jac2* J) const {
    Vec e(n_);
    if (J != nullptr) J->resize(n_, 2);
    for (int i = 0; i < n_; ++i) {
      const Eigen::Vector2d w = p - a.col(i);
      const double d = w.norm();
      e(i) = d - z_(i);
      if (J != nullptr) {
        if (d > 0.0) {
          J->row(i) = w.transpose() / d;
        } else {
          J->row(i).setZero();
        }
      }
    }
    Whiten(&e, J);
    if (r != nullptr) *r = e;
    return 0.5 * e.squaredNorm();
  }

  // Whitened residuals over (x, y, theta); J: n x 3.
  double PoseCost(const Pose2& pose, Vec* r, Jac3* J) const {
    const Eigen::Matrix2d C = RotationMatrix(pose.theta);
    Vec e(n_);
    if (J != nullptr) J->resize(n_, 3);
    for (int i = 0; i < n_; ++i) {
      const Eigen::Vector2d cv = C * v_.col(i);
      const Eigen::Vector2d w = pose.translation() + cv - u_.col(i);
      const double d = w.norm();
      e(i) = d - z_(i);
      if (J != nullptr) {
        if (d > 0.0) {
          J->row(i) << w.x() / d, w.y() / d,
              (w.y() * cv.x() - w.x() * cv.y()) / d;
        } else {
          J->row(i).setZero();
        }
      }
    }
    Whiten(&e, J);
    if (r != nullptr) *r = e;
    return 0.5 * e.squaredNorm();
  }

  double Cost(const Pose2& pose) const {
    return PoseCost(pose, nullptr, nullptr);
  }

 private:
  int n_;
  Mat2N u_, v_;
  Vec z_;
  bool full_ = false;
  MatN linv_;
  Vec inv_sigma_;
  double scale_ = 0.0;
};

// Levenberg-Marquardt (Marquardt's diagonal scaling) on a least-squares
// problem of D variables. `cost(x, r, J)` returns 1/2 |r|^2.
template <int D, typename CostFn, typename PlusFn>
Eigen::Matrix<double, D, 1> LevenbergMarquardt(
    const CostFn& cost, const PlusFn& plus, Eigen::Matrix<double, D, 1> x,
    int max_iterations, double tolerance, double* final_cost) {
  using VecD = Eigen::Matrix<double, D, 1>;
  using Mat = Eigen::Matrix<double, D, D>;
  Vec r;
  Jac<D> J;
  double f = cost(x, &r, &J);
  double lambda = 1e-4;
  for (int it = 0; it < max_iterations; ++it) {
    const Mat H = J.transpose() * J;
    const VecD g = J.transpose() * r;
    if (!(g.squaredNorm() > 0.0)) break;
    bool accepted = false;
    while (lambda < 1e16) {
      Mat A = H;
      for (int k = 0; k < D; ++k) {
        A(k, k) += lambda * std::max(H(k, k), 1e-300);
      }
      const VecD step = A.ldlt().solve(-g);
      if (!step.allFinite()) {
        lambda *= 10.0;
        continue;
      }
      const VecD x_new = plus(x, step);
      Vec r_new;
      Jac<D> J_new;
      const double f_new = cost(x_new, &r_new, &J_new);
      if (f_new < f) {
        const bool tiny = f - f_new <= tolerance * f ||
                          step.norm() <= tolerance * (1.0 + x.norm());
        x = x_new;
        r = r_new;
        J = J_new;
        f = f_new;
        lambda = std::max(lambda / 4.0, 1e-14);
        accepted = !tiny;
        break;
      }
      lambda *= 4.0;
    }
    if (!accepted) break;
  }
  *final_cost = f;
  return x;
}

struct BruteForceResult {
  Pose2 pose;
  double cost = 1e300;
};

// 3D Levenberg-Marquardt on (5) over (x, y, theta) from `start`.
BruteForceResult Polish(const WlsReference& ref, const Pose2& start) {
  auto cost = [&](const Eigen::Vector3d& x, Vec* r, Jac3* J) {
    return ref.PoseCost(Pose2{x(0), x(1), x(2)}, r, J);
  };
  auto plus = [](const Eigen::Vector3d& x, const Eigen::Vector3d& d) {
    Eigen::Vector3d y = x + d;
    y(2) = WrapAngle(y(2));
    return y;
  };
  BruteForceResult result;
  const Eigen::Vector3d x = LevenbergMarquardt<3>(
      cost, plus, Eigen::Vector3d(start.x, start.y, start.theta), 500, 0.0,
      &result.cost);
  result.pose = Pose2{x(0), x(1), WrapAngle(x(2))};
  return result;
}

BruteForceResult BruteForce(const WlsReference& ref, const Pose2& truth) {
  const int n = ref.size();
  const double length = ref.scale();
  std::vector<Mat2N> anchors(kNumHeadings);
  std::vector<double> headings(kNumHeadings);
  for (int k = 0; k < kNumHeadings; ++k) {
    headings[k] = -M_PI + 2.0 * M_PI * k / kNumHeadings;
    anchors[k] = ref.Anchors(headings[k]);
  }
  std::vector<double> best(kNumHeadings, 1e300);
  std::vector<Eigen::Vector2d> best_p(kNumHeadings);
  std::vector<std::vector<Eigen::Vector2d>> minima(kNumHeadings);
  const double mean_range = ref.ranges().mean();

  auto solve_heading = [&](int k, const std::vector<Eigen::Vector2d>& seeds,
                           bool ring) {
    const Mat2N& a = anchors[k];
    std::vector<Eigen::Vector2d> starts = seeds;
    // |p|^2 - 2 a_i^T p = z_i^2 - |a_i|^2, linear in (|p|^2, x, y).
    Eigen::MatrixXd A(n, 3);
    Eigen::VectorXd b(n);
    for (int i = 0; i < n; ++i) {
      A.row(i) << 1.0, -2.0 * a(0, i), -2.0 * a(1, i);
      b(i) = ref.ranges()(i) * ref.ranges()(i) - a.col(i).squaredNorm();
    }
    const Eigen::Vector3d lin = A.colPivHouseholderQr().solve(b);
    if (lin.allFinite()) starts.push_back(lin.tail<2>());
    const Eigen::Vector2d centroid = a.rowwise().mean();
    starts.push_back(centroid);
    if (ring) {
      for (double radius : {0.5 * mean_range, mean_range, 2.0 * mean_range}) {
        for (int j = 0; j < 8; ++j) {
          const double phi = 2.0 * M_PI * j / 8;
          starts.push_back(centroid + radius * Eigen::Vector2d(std::cos(phi),
                                                               std::sin(phi)));
        }
      }
    }
    auto cost = [&](const Eigen::Vector2d& p, Vec* r, Jac2* J) {
      return ref.TranslationCost(a, p, r, J);
    };
    auto plus = [](const Eigen::Vector2d& p, const Eigen::Vector2d& d) {
      return Eigen::Vector2d(p + d);
    };
    for (const Eigen::Vector2d& s : starts) {
      double f = 0.0;
      const Eigen::Vector2d p =
          LevenbergMarquardt<2>(cost, plus, s, 50, 1e-10, &f);
      bool known = false;
      for (const Eigen::Vector2d& q : minima[k]) {
        if ((q - p).norm() < 1e-4 * length) known = true;
      }
      if (!known && static_cast<int>(minima[k].size()) < kMaxMinimaPerHeading)
        minima[k].push_back(p);
      if (f < best[k]) {
        best[k] = f;
        best_p[k] = p;
      }
    }
  };
  for (int k = 0; k < kNumHeadings; ++k) {
    solve_heading(k, minima[(k + kNumHeadings - 1) % kNumHeadings],
                  k % kRingEvery == 0);
  }
  for (int k = kNumHeadings - 1; k >= 0; --k) {
    solve_heading(k, minima[(k + 1) % kNumHeadings], false);
  }

  // Local minima of the heading profile, lowest first, plus the truth.
  std::vector<int> candidates;
  for (int k = 0; k < kNumHeadings; ++k) {
    const double prev = best[(k + kNumHeadings - 1) % kNumHeadings];
    const double next = best[(k + 1) % kNumHeadings];
    if (best[k] <= prev && best[k] <= next) candidates.push_back(k);
  }
  std::sort(candidates.begin(), candidates.end(),
            [&](int x, int y) { return best[x] < best[y]; });
  if (static_cast<int>(candidates.size()) > kNumPolished)
    candidates.resize(kNumPolished);
  std::vector<Eigen::Vector3d> starts;
  for (int k : candidates) {
    starts.emplace_back(best_p[k].x(), best_p[k].y(), headings[k]);
  }
  starts.emplace_back(truth.x, truth.y, truth.theta);

  BruteForceResult result;
  for (const Eigen::Vector3d& x : starts) {
    const BruteForceResult polished = Polish(ref, Pose2{x(0), x(1), x(2)});
    if (polished.cost < result.cost) result = polished;
  }
  return result;
}

struct Tally {
  int instances = 0;
  int estimate_errors = 0;
  int reached = 0;            // |Estimate - brute force| within tolerance
  int brute_force_lower = 0;  // Estimate is not the global optimum
  int estimate_lower = 0;     // the brute force missed the optimum
  int not_local_minimum = 0;  // polishing Estimate's pose lowers (5)
  int cost_mismatch = 0;      // reported cost != (5) at the reported pose
  double worst_gap = 0.0;     // max (Estimate - brute force) / cost
  double worst_negative_gap = 0.0;
  std::vector<uint64_t> missed_seeds;
};

// sigma log-uniform in [sigma_lo, sigma_hi] m, half the instances with
// sigma_i spread over [sigma, 3 sigma]; ranges are 1-2 m in kRandomWalk.
InstanceOptions RandomOptions(std::mt19937_64& rng, bool full, double sigma_lo,
                              double sigma_hi) {
  static const int kSizes[] = {4, 4, 5, 5, 5, 6, 7, 8, 10, 12, 15, 20};
  InstanceOptions opt;
  opt.num_measurements = kSizes[std::uniform_int_distribution<int>(0, 11)(rng)];
  opt.sigma = std::exp(std::uniform_real_distribution<double>(
      std::log(sigma_lo), std::log(sigma_hi))(rng));
  opt.sigma_spread = std::uniform_int_distribution<int>(0, 1)(rng) ? 3.0 : 1.0;
  opt.geometry = std::uniform_int_distribution<int>(0, 4)(rng) == 0
                     ? Geometry::kWide
                     : Geometry::kRandomWalk;
  opt.attach_frames_at_first = std::uniform_int_distribution<int>(0, 3)(rng);
  opt.full_covariance = full;
  return opt;
}

void CheckInstance(const Instance& inst, uint64_t seed, bool report_missed,
                   Tally* tally) {
  ++tally->instances;
  ASSERT_LE(static_cast<int>(inst.measurements.size()), kMaxN);
  EstimationProblem problem;
  problem.measurements = inst.measurements;
  if (inst.full_covariance) {
    problem.range_covariance = inst.range_covariance;
  }
  // The claim is about (5) over all the ranges: outlier rejection (which
  // drops a clean range now and then, by design) is off, and so is the
  // refusal of weakly determined poses (the optimum is still the optimum).
  // An ambiguous result still has its best minimum first.
  EstimatorOptions options;
  options.outlier_rejection.enabled = false;
  options.max_standard_deviation = std::numeric_limits<double>::infinity();
  const EstimateResult r = Estimate(problem, options);
  if (!r.status.ok() && r.status.code() != StatusCode::kAmbiguous) {
    ++tally->estimate_errors;
    ADD_FAILURE() << "seed " << seed << ": " << r.status.ToString();
    return;
  }
  const WlsReference ref(inst.measurements, inst.full_covariance
                                                ? &inst.range_covariance
                                                : nullptr);
  const double cost = ref.Cost(r.pose);
  if (std::abs(cost - r.cost) > 1e-9 * cost + kCostFloor) {
    ++tally->cost_mismatch;
    ADD_FAILURE() << "seed " << seed << ": reported cost " << r.cost
                  << " but (5) at the reported pose is " << cost;
  }
  const double local = Polish(ref, r.pose).cost;
  if (cost - local > kTightTolerance * local + kCostFloor) {
    ++tally->not_local_minimum;
    ADD_FAILURE() << "seed " << seed << ": Estimate " << Describe(r.pose)
                  << " cost " << cost
                  << " is not a local minimum of (5): polishing it gives "
                  << local;
  }
  const BruteForceResult bf = BruteForce(ref, inst.truth);
  const double threshold = kTightTolerance * bf.cost + kCostFloor;
  const double gap = (cost - bf.cost) / (bf.cost + kCostFloor);
  tally->worst_gap = std::max(tally->worst_gap, gap);
  tally->worst_negative_gap = std::min(tally->worst_negative_gap, gap);
  if (cost - bf.cost > threshold) {
    ++tally->brute_force_lower;
    tally->missed_seeds.push_back(seed);
    if (report_missed) {
      ADD_FAILURE() << "seed " << seed << " N " << ref.size()
                    << (inst.full_covariance ? " full R" : " diagonal R")
                    << ": brute force found " << Describe(bf.pose) << " cost "
                    << bf.cost << " < Estimate " << Describe(r.pose) << " cost "
                    << cost << " (truth " << Describe(inst.truth) << ")";
    }
  } else if (bf.cost - cost > threshold) {
    ++tally->estimate_lower;
  } else {
    ++tally->reached;
  }
}

// `min_reached`: the fraction of instances on which Estimate must reach the
// brute-force optimum (1: every one, each miss is reported).
void RunBatch(const char* name, bool full, int full_count, uint64_t first_seed,
              double sigma_lo, double sigma_hi, double min_reached) {
  const int count = testing::ScaledTrialCount(full_count, 50);
  Tally tally;
  for (int k = 0; k < count; ++k) {
    const uint64_t seed = first_seed + k;
    std::mt19937_64 rng(seed);
    const InstanceOptions opt = RandomOptions(rng, full, sigma_lo, sigma_hi);
    CheckInstance(GenerateInstance(opt, seed), seed, min_reached >= 1.0,
                  &tally);
  }
  std::string missed;
  for (uint64_t seed : tally.missed_seeds) missed += " " + std::to_string(seed);
  std::printf(
      "[ wls optimum ] %s, %s covariance, sigma %.2f-%.2f m: %d instances, "
      "Estimate errors %d; reached the brute-force optimum (within %.0e "
      "relative) %d (%.1f%%); brute force lower %d%s%s; Estimate lower than "
      "the brute force %d; worst gap (Estimate - brute force) / cost %.3g, "
      "most negative %.3g; not a local minimum %d; reported cost mismatches "
      "%d\n",
      name, full ? "full" : "diagonal", sigma_lo, sigma_hi, tally.instances,
      tally.estimate_errors, kTightTolerance, tally.reached,
      100.0 * tally.reached / std::max(tally.instances, 1),
      tally.brute_force_lower, missed.empty() ? "" : " (seeds", missed.c_str(),
      tally.estimate_lower, tally.worst_gap, tally.worst_negative_gap,
      tally.not_local_minimum, tally.cost_mismatch);
  if (!missed.empty()) std::printf(")\n");
  EXPECT_EQ(tally.estimate_errors, 0);
  EXPECT_EQ(tally.cost_mismatch, 0);
  EXPECT_EQ(tally.not_local_minimum, 0);
  if (min_reached >= 1.0) {
    EXPECT_EQ(tally.brute_force_lower, 0);
  } else {
    EXPECT_GE(tally.reached, min_reached * count);
  }
  // The reference is strong enough to be meaningful: it reaches Estimate's
  // optimum (or a lower one) nearly always.
  EXPECT_LE(tally.estimate_lower, count / 100);
}

// Far field (issue 17, item 6): robots spread over +-M = 10 m in their own
// frames, D = ratio x M apart, clean ranges (sigma 0.05 m), N = 8..20, with
// the default options (outlier stage on, final readmission). Every instance
// must reach the brute-force optimum of (5) over all the ranges, and the
// final inlier flags may mark at most 1% of all ranges as outliers.
Instance FarFieldInstance(double ratio, int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  constexpr double kHalfWidth = 10.0;
  const double sigma = 0.05;
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  std::uniform_real_distribution<double> box(-kHalfWidth, kHalfWidth);
  std::normal_distribution<double> normal(0.0, sigma);
  Instance inst;
  const double bearing = angle(rng), theta = angle(rng);
  const double distance = ratio * kHalfWidth;
  inst.truth =
      Pose2{distance * std::cos(bearing), distance * std::sin(bearing), theta};
  inst.measurements.resize(n);
  inst.true_distances.resize(n);
  for (int i = 0; i < n; ++i) {
    RangeMeasurement& m = inst.measurements[i];
    m.u = Eigen::Vector2d(box(rng), box(rng));
    m.v = Eigen::Vector2d(box(rng), box(rng));
    m.sigma = sigma;
    inst.true_distances(i) = (inst.truth.Transform(m.v) - m.u).norm();
    m.range = inst.true_distances(i) + normal(rng);
  }
  return inst;
}

struct FarFieldTally {
  int instances = 0, ranges = 0, rejected = 0, errors = 0, missed = 0;
  double worst_gap = 0.0;
};

void CheckFarField(const Instance& inst, double ratio, uint64_t seed,
                   FarFieldTally* tally) {
  ++tally->instances;
  EstimationProblem problem;
  problem.measurements = inst.measurements;
  const EstimateResult r = Estimate(problem, EstimatorOptions());
  const int n = static_cast<int>(inst.measurements.size());
  tally->ranges += n;
  if (!r.status.ok() && r.status.code() != StatusCode::kAmbiguous) {
    ++tally->errors;
    ADD_FAILURE() << "D/M " << ratio << " seed " << seed << " N " << n << ": "
                  << r.status.ToString();
    return;
  }
  for (const EstimateRange& range : r.ranges) tally->rejected += !range.inlier;
  const WlsReference ref(inst.measurements, nullptr);
  const double cost = ref.Cost(r.pose);
  const BruteForceResult bf = BruteForce(ref, inst.truth);
  const double gap = (cost - bf.cost) / (bf.cost + kCostFloor);
  tally->worst_gap = std::max(tally->worst_gap, gap);
  if (cost - bf.cost > kTightTolerance * bf.cost + kCostFloor) {
    ++tally->missed;
    ADD_FAILURE() << "D/M " << ratio << " seed " << seed << " N " << n
                  << ": Estimate " << Describe(r.pose) << " cost (5) " << cost
                  << " (" << r.outliers.size()
                  << " ranges rejected), brute force " << Describe(bf.pose)
                  << " cost " << bf.cost;
  }
}

// `per_ratio` instances at each D / M; prints one line per ratio.
void RunFarFieldSweep(const std::vector<double>& ratios, int per_ratio) {
  FarFieldTally total;
  for (double ratio : ratios) {
    FarFieldTally tally;
    for (int k = 0; k < per_ratio; ++k) {
      const uint64_t seed = 700000 + 1000 * static_cast<uint64_t>(ratio) + k;
      const int n = 8 + static_cast<int>(seed % 13);  // 8..20
      CheckFarField(FarFieldInstance(ratio, n, seed), ratio, seed, &tally);
    }
    std::printf(
        "[ far field ] D/M %6.0f: %d instances, %d ranges, %d rejected "
        "(%.2f%%), %d misses of the optimum of (5), %d errors, worst gap "
        "%.3g\n",
        ratio, tally.instances, tally.ranges, tally.rejected,
        100.0 * tally.rejected / std::max(tally.ranges, 1), tally.missed,
        tally.errors, tally.worst_gap);
    total.ranges += tally.ranges;
    total.rejected += tally.rejected;
  }
  EXPECT_LE(total.rejected, 0.01 * total.ranges)
      << total.rejected << " of " << total.ranges << " clean ranges rejected";
}

TEST(EstimatorWlsOptimumTest, FarFieldPipeline) {
  RunFarFieldSweep({100.0, 300.0, 1000.0}, testing::ScaledTrialCount(20, 5));
}

// The larger sweep (opt-in): RANGEPOSE_FAR_FIELD_INSTANCES=200 runs that
// many instances per D / M from 100 to 1000.
TEST(EstimatorWlsOptimumTest, FarFieldPipelineLargeSweep) {
  const char* text = std::getenv("RANGEPOSE_FAR_FIELD_INSTANCES");
  if (text == nullptr) {
    GTEST_SKIP() << "set RANGEPOSE_FAR_FIELD_INSTANCES=N to run";
  }
  RunFarFieldSweep({100.0, 200.0, 300.0, 500.0, 1000.0},
                   std::max(1, std::atoi(text)));
}

// Range noise up to 0.3 m (sigma_i <= 3 x 0.1 m) on 1-2 m ranges: Estimate
// must reach the global optimum of (5) every time.
TEST(EstimatorWlsOptimumTest, DiagonalCovariance) {
  RunBatch("moderate noise", false, 250, 700000, 0.01, 0.1, 1.0);
}

TEST(EstimatorWlsOptimumTest, FullCovariance) {
  RunBatch("moderate noise", true, 250, 800000, 0.01, 0.1, 1.0);
}

// Heavy noise, sigma_i up to 0.9 m on 1-2 m ranges: (5) then often has
// several minima. Estimate ranks the SD-WLS minima and the best heading-grid
// poses; without the grid poses it landed in a non-global minimum in about
// 2% of these instances. A rate, not a guarantee.
TEST(EstimatorWlsOptimumTest, DiagonalCovarianceHeavyNoise) {
  RunBatch("heavy noise", false, 150, 750000, 0.1, 0.3, 0.97);
}

TEST(EstimatorWlsOptimumTest, FullCovarianceHeavyNoise) {
  RunBatch("heavy noise", true, 150, 850000, 0.1, 0.3, 0.97);
}

// Former misses (sigma_i up to 0.84 m on 0.5-2.4 m ranges): SD-WLS returned
// a single minimum and the Ceres refinement from it stopped in a local
// minimum of (5), above the brute force's near the truth:
//  - seed 700131, diagonal R, N = 10: cost 6.0822 at (-1.239, 0.180, 1.345)
//    against 5.9057 at (-1.327, -0.472, 1.603);
//  - seed 800223, full R, N = 5: cost 0.22741 at (-0.684, 1.784, -1.018)
//    against 0.11591 at (-1.814, 0.572, -0.896).
// The heading-grid starts ranked with the SD-WLS minima now reach both.
TEST(EstimatorWlsOptimumTest, FormerHeavyNoiseMisses) {
  for (const auto& [seed, full] : {std::pair<uint64_t, bool>{700131, false},
                                   std::pair<uint64_t, bool>{800223, true}}) {
    Tally tally;
    std::mt19937_64 rng(seed);
    const InstanceOptions opt = RandomOptions(rng, full, 0.01, 0.3);
    CheckInstance(GenerateInstance(opt, seed), seed, true, &tally);
    EXPECT_EQ(tally.brute_force_lower, 0) << "seed " << seed;
  }
}

// The reference itself finds the truth of noise-free instances with zero
// cost, from a start far from it (so a pass above is not a weak reference).
TEST(EstimatorWlsOptimumTest, ReferenceFindsNoiseFreeTruth) {
  const int count = testing::ScaledTrialCount(30, 10);
  for (int seed = 0; seed < count; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 4 + seed % 7;
    opt.add_noise = false;
    opt.full_covariance = seed % 2;
    opt.geometry = seed % 3 == 0 ? Geometry::kWide : Geometry::kRandomWalk;
    const Instance inst = GenerateInstance(opt, 900000 + seed);
    const WlsReference ref(inst.measurements, inst.full_covariance
                                                  ? &inst.range_covariance
                                                  : nullptr);
    // Start the polish from the antipodal heading instead of the truth.
    Pose2 away = inst.truth;
    away.x += 5.0;
    away.theta = WrapAngle(away.theta + M_PI);
    const BruteForceResult bf = BruteForce(ref, away);
    EXPECT_LT(bf.cost, 1e-20) << "seed " << 900000 + seed;
    EXPECT_LT(PositionError(bf.pose, inst.truth) / ref.scale(), 1e-8)
        << "seed " << 900000 + seed << " got " << Describe(bf.pose) << " truth "
        << Describe(inst.truth);
    EXPECT_LT(HeadingError(bf.pose, inst.truth), 1e-8);
  }
}

// The reference detects a pose that is not the optimum: perturbing the
// optimum raises (5) above the tolerance.
TEST(EstimatorWlsOptimumTest, ToleranceDetectsAPerturbedPose) {
  InstanceOptions opt;
  opt.num_measurements = 6;
  opt.sigma = 0.05;
  const Instance inst = GenerateInstance(opt, 42);
  const WlsReference ref(inst.measurements, nullptr);
  const BruteForceResult bf = BruteForce(ref, inst.truth);
  for (const Eigen::Vector3d& d :
       {Eigen::Vector3d(1e-4, 0, 0), Eigen::Vector3d(0, 1e-4, 0),
        Eigen::Vector3d(0, 0, 1e-4)}) {
    const Pose2 p{bf.pose.x + d(0), bf.pose.y + d(1), bf.pose.theta + d(2)};
    EXPECT_GT(ref.Cost(p) - bf.cost, kTightTolerance * bf.cost + kCostFloor);
  }
}

}  // namespace
}  // namespace rangepose
