// The SD-WLS solver's minimum is the global minimum of (13): checked against
// an independent brute-force search on hundreds of seeded noisy instances.
//
// Brute force (written here from the measurements, no data matrix M):
//  1. For a fixed heading theta, e_sd,i = |p|^2 + 2 p^T t_i + |t_i|^2 - z'_i
//     with t_i = C v_i - u_i, i.e. e = B(theta) [|p|^2, x, y, 1]^T with
//     B = B0 + cos(theta) Bc + sin(theta) Bs, so (13) is the quartic
//     1/2 r^T K(theta) r in p, K = B^T W B, W = R'^-1 (eq. 22).
//  2. On a grid of 720 headings, minimise the quartic by safeguarded Newton
//     from several starts: the linear least-squares solution in
//     (|p|^2, x, y) ignoring the constraint, the minima found at the
//     neighbouring heading (sweeps in both directions), and points around
//     the centroid alignment p0 = mean(u) - C mean(v).
//  3. Refine the lowest local minima of the heading profile with a
//     3-variable safeguarded Newton on (13) evaluated from the residuals.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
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

constexpr int kNumHeadings = 720;
constexpr int kNumRefined = 10;  // lowest profile minima refined in 3D.

using Matrix4d = Eigen::Matrix4d;
using Vector4d = Eigen::Vector4d;

// Symmetric 2 x 2 or 3 x 3 Newton step with negative / tiny curvatures
// replaced by their magnitude (saddle-free Newton), so it always descends.
template <int D>
Eigen::Matrix<double, D, 1> DescentStep(const Eigen::Matrix<double, D, D>& H,
                                        const Eigen::Matrix<double, D, 1>& g) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, D, D>> eig(H);
  Eigen::Matrix<double, D, 1> l = eig.eigenvalues().cwiseAbs();
  const double floor = 1e-12 * std::max(l.maxCoeff(), 1e-300);
  for (int k = 0; k < D; ++k) l(k) = std::max(l(k), floor);
  return -eig.eigenvectors() *
         (eig.eigenvectors().transpose() * g).cwiseQuotient(l);
}

class BruteForce {
 public:
  explicit BruteForce(const ReferenceSdWls& ref) : ref_(ref) {
    const std::vector<RangeMeasurement>& ms = ref.measurements();
    const int n = ref.size();
    Eigen::MatrixXd B0(n, 4), Bc(n, 4), Bs(n, 4);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d u = ms[i].u, v = ms[i].v;
      const double z_sq = ref.squared_ranges()(i);
      // t = -u + c v + s J v, |t|^2 = |u|^2 + |v|^2 - 2 u^T C v.
      B0.row(i) << 1.0, -2.0 * u.x(), -2.0 * u.y(),
          u.squaredNorm() + v.squaredNorm() - z_sq;
      Bc.row(i) << 0.0, 2.0 * v.x(), 2.0 * v.y(), -2.0 * u.dot(v);
      Bs.row(i) << 0.0, -2.0 * v.y(), 2.0 * v.x(),
          -2.0 * (u.y() * v.x() - u.x() * v.y());
    }
    const Eigen::MatrixXd& W = ref.weight();
    const Matrix4d k00 = B0.transpose() * W * B0;
    const Matrix4d k0c = B0.transpose() * W * Bc;
    const Matrix4d k0s = B0.transpose() * W * Bs;
    const Matrix4d kcc = Bc.transpose() * W * Bc;
    const Matrix4d kcs = Bc.transpose() * W * Bs;
    const Matrix4d kss = Bs.transpose() * W * Bs;
    k_[0] = k00;
    k_[1] = k0c + k0c.transpose();
    k_[2] = k0s + k0s.transpose();
    k_[3] = kcc;
    k_[4] = kcs + kcs.transpose();
    k_[5] = kss;
    Eigen::Vector2d cu = Eigen::Vector2d::Zero(), cv = Eigen::Vector2d::Zero();
    for (const RangeMeasurement& m : ms) {
      cu += m.u / n;
      cv += m.v / n;
    }
    u_mean_ = cu;
    v_mean_ = cv;
    length_ = SceneScale(ms);
  }

  Matrix4d K(double theta) const {
    const double c = std::cos(theta), s = std::sin(theta);
    return k_[0] + c * k_[1] + s * k_[2] + c * c * k_[3] + c * s * k_[4] +
           s * s * k_[5];
  }

  // Quartic f(p) = 1/2 r^T K r, r = [|p|^2, x, y, 1], with derivatives.
  static double Quartic(const Matrix4d& K, const Eigen::Vector2d& p,
                        Eigen::Vector2d* g, Eigen::Matrix2d* H) {
    const Vector4d r(p.squaredNorm(), p.x(), p.y(), 1.0);
    const Vector4d Kr = K * r;
    if (g != nullptr) {
      Eigen::Matrix<double, 4, 2> J;
      J << 2 * p.x(), 2 * p.y(), 1, 0, 0, 1, 0, 0;
      *g = J.transpose() * Kr;
      *H = J.transpose() * K * J + 2.0 * Kr(0) * Eigen::Matrix2d::Identity();
    }
    return 0.5 * r.dot(Kr);
  }

  // Safeguarded Newton on the quartic from `p`.
  Eigen::Vector2d MinimizeQuartic(const Matrix4d& K, Eigen::Vector2d p) const {
    Eigen::Vector2d g;
    Eigen::Matrix2d H;
    double f = Quartic(K, p, &g, &H);
    for (int it = 0; it < 100; ++it) {
      Eigen::Vector2d step = DescentStep<2>(H, g);
      if (!step.allFinite()) break;
      // Trust region of one scene size, then backtracking.
      const double len = step.norm();
      if (len > length_) step *= length_ / len;
      double f_new = Quartic(K, p + step, nullptr, nullptr);
      int halvings = 0;
      while (!(f_new <= f) && halvings < 40) {
        step *= 0.5;
        f_new = Quartic(K, p + step, nullptr, nullptr);
        ++halvings;
      }
      if (!(f_new <= f)) break;
      p += step;
      f = Quartic(K, p, &g, &H);
      if (step.norm() < 1e-15 * (length_ + p.norm())) break;
    }
    return p;
  }

  // Full cost (13) from the residuals, gradient and Hessian in
  // (x, y, theta).
  double Cost(const Pose2& pose, Eigen::Vector3d* g, Eigen::Matrix3d* H) const {
    const std::vector<RangeMeasurement>& ms = ref_.measurements();
    const int n = ref_.size();
    const Eigen::Matrix2d C = RotationMatrix(pose.theta);
    Eigen::Matrix2d Jrot;
    Jrot << 0, -1, 1, 0;
    Eigen::VectorXd e(n);
    Eigen::MatrixXd Je(n, 3);
    std::vector<Eigen::Vector2d> w(n), jcv(n);
    for (int i = 0; i < n; ++i) {
      w[i] = pose.translation() + C * ms[i].v - ms[i].u;
      jcv[i] = Jrot * C * ms[i].v;
      e(i) = w[i].squaredNorm() - ref_.squared_ranges()(i);
      Je.row(i) << 2 * w[i].x(), 2 * w[i].y(), 2 * w[i].dot(jcv[i]);
    }
    const Eigen::VectorXd We = ref_.weight() * e;
    if (g != nullptr) {
      *g = Je.transpose() * We;
      *H = Je.transpose() * ref_.weight() * Je;
      for (int i = 0; i < n; ++i) {
        // Second derivatives of e_i: 2 I, 2 J C v, 2 (|v|^2 - w^T C v).
        (*H)(0, 0) += 2 * We(i);
        (*H)(1, 1) += 2 * We(i);
        (*H)(0, 2) += 2 * We(i) * jcv[i].x();
        (*H)(1, 2) += 2 * We(i) * jcv[i].y();
        (*H)(2, 2) +=
            2 * We(i) * (ms[i].v.squaredNorm() - w[i].dot(C * ms[i].v));
      }
      (*H)(2, 0) = (*H)(0, 2);
      (*H)(2, 1) = (*H)(1, 2);
    }
    return 0.5 * e.dot(We);
  }

  Pose2 Refine(Pose2 pose) const {
    Eigen::Vector3d g;
    Eigen::Matrix3d H;
    double f = Cost(pose, &g, &H);
    const Eigen::Vector3d d(length_, length_, 1.0);  // uniform units.
    for (int it = 0; it < 200; ++it) {
      const Eigen::Matrix3d Hs = d.asDiagonal() * H * d.asDiagonal();
      Eigen::Vector3d step =
          d.cwiseProduct(DescentStep<3>(Hs, d.cwiseProduct(g)));
      if (!step.allFinite()) break;
      const double len = step.cwiseQuotient(d).norm();
      if (len > 0.3) step *= 0.3 / len;
      auto moved = [&](const Eigen::Vector3d& s) {
        return Pose2{pose.x + s(0), pose.y + s(1), pose.theta + s(2)};
      };
      double f_new = Cost(moved(step), nullptr, nullptr);
      int halvings = 0;
      while (!(f_new <= f) && halvings < 40) {
        step *= 0.5;
        f_new = Cost(moved(step), nullptr, nullptr);
        ++halvings;
      }
      if (!(f_new <= f)) break;
      pose = moved(step);
      f = Cost(pose, &g, &H);
      if (step.cwiseQuotient(d).norm() < 1e-15) break;
    }
    pose.theta = WrapAngle(pose.theta);
    return pose;
  }

  struct Minimum {
    Pose2 pose;
    double cost;
    bool is_minimum;  // converged, Hessian positive definite.
  };

  std::vector<Minimum> Run() const {
    std::vector<double> headings(kNumHeadings);
    std::vector<Matrix4d> ks(kNumHeadings);
    for (int k = 0; k < kNumHeadings; ++k) {
      headings[k] = -M_PI + 2.0 * M_PI * k / kNumHeadings;
      ks[k] = K(headings[k]);
    }
    std::vector<double> best(kNumHeadings, 1e300);
    std::vector<Eigen::Vector2d> best_p(kNumHeadings);
    std::vector<std::vector<Eigen::Vector2d>> minima(kNumHeadings);

    auto solve_heading = [&](int k, const std::vector<Eigen::Vector2d>& seeds,
                             bool box) {
      const Matrix4d& Kk = ks[k];
      std::vector<Eigen::Vector2d> starts = seeds;
      // Linear least squares in (|p|^2, x, y), ignoring the constraint.
      const Eigen::Vector3d r3 =
          Kk.topLeftCorner<3, 3>().fullPivLu().solve(-Kk.block<3, 1>(0, 3));
      if (r3.allFinite()) starts.push_back(r3.tail<2>());
      if (box) {
        const Eigen::Vector2d p0 =
            u_mean_ - RotationMatrix(headings[k]) * v_mean_;
        starts.push_back(p0);
        for (const Eigen::Vector2d& dir :
             {Eigen::Vector2d(1, 0), Eigen::Vector2d(-1, 0),
              Eigen::Vector2d(0, 1), Eigen::Vector2d(0, -1)}) {
          starts.push_back(p0 + length_ * dir);
        }
      }
      for (const Eigen::Vector2d& s : starts) {
        const Eigen::Vector2d p = MinimizeQuartic(Kk, s);
        const double f = Quartic(Kk, p, nullptr, nullptr);
        bool known = false;
        for (const Eigen::Vector2d& q : minima[k]) {
          if ((q - p).norm() < 1e-7 * length_) known = true;
        }
        if (!known) minima[k].push_back(p);
        if (f < best[k]) {
          best[k] = f;
          best_p[k] = p;
        }
      }
    };
    // Forward and backward sweeps, each continuing from its neighbour.
    for (int k = 0; k < kNumHeadings; ++k) {
      solve_heading(k, k > 0 ? minima[k - 1] : minima[kNumHeadings - 1],
                    k % 8 == 0);
    }
    for (int k = kNumHeadings - 1; k >= 0; --k) {
      solve_heading(k, minima[(k + 1) % kNumHeadings], false);
    }

    // Local minima of the heading profile, lowest first.
    std::vector<int> candidates;
    for (int k = 0; k < kNumHeadings; ++k) {
      const double prev = best[(k + kNumHeadings - 1) % kNumHeadings];
      const double next = best[(k + 1) % kNumHeadings];
      if (best[k] <= prev && best[k] <= next) candidates.push_back(k);
    }
    std::sort(candidates.begin(), candidates.end(),
              [&](int a, int b) { return best[a] < best[b]; });
    if (candidates.size() > kNumRefined) candidates.resize(kNumRefined);

    std::vector<Minimum> result;
    for (int k : candidates) {
      const Pose2 pose =
          Refine(Pose2{best_p[k].x(), best_p[k].y(), headings[k]});
      Eigen::Vector3d g;
      Eigen::Matrix3d H;
      const double f = Cost(pose, &g, &H);
      const Eigen::Vector3d d(length_, length_, 1.0);
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(d.asDiagonal() * H *
                                                         d.asDiagonal());
      const bool pd =
          eig.eigenvalues()(0) > 1e-9 * eig.eigenvalues().cwiseAbs().maxCoeff();
      const bool stationary = ref_.RelativeEq14(pose).maxCoeff() < 1e-9;
      bool known = false;
      for (const Minimum& m : result) {
        if (PositionError(m.pose, pose) < 1e-7 * length_ &&
            HeadingError(m.pose, pose) < 1e-7) {
          known = true;
        }
      }
      if (!known) result.push_back({pose, f, pd && stationary});
    }
    std::sort(
        result.begin(), result.end(),
        [](const Minimum& a, const Minimum& b) { return a.cost < b.cost; });
    return result;
  }

  double length() const { return length_; }

 private:
  const ReferenceSdWls& ref_;
  Matrix4d k_[6];
  Eigen::Vector2d u_mean_, v_mean_;
  double length_ = 1.0;
};

std::string Describe(const Pose2& p) {
  std::ostringstream out;
  out.precision(17);
  out << "(" << p.x << ", " << p.y << ", " << p.theta << ")";
  return out.str();
}

struct Tally {
  int instances = 0;
  int solver_errors = 0;
  int brute_force_lower = 0;  // the count the test asserts is zero.
  int solver_lower = 0;       // the brute force missed the global minimum.
  int missed_minima = 0;      // brute-force minima not among the solver's.
  int brute_force_minima = 0;
  // max (solver - brute force) / (cost + floor); fails above 1e-9.
  double worst_gap = 0.0;
  int solver_minima = 0;
  int solver_minima_unmatched = 0;  // not reached by the brute force.
};

void CheckInstance(const Instance& inst, uint64_t seed, Tally* tally) {
  const int n = static_cast<int>(inst.measurements.size());
  ++tally->instances;
  const SdWlsResult r = inst.full_covariance ? SolveSdWls(inst.measurements,
                                                          inst.range_covariance)
                                             : SolveSdWls(inst.measurements);
  if (!r.status.ok()) {
    ++tally->solver_errors;
    ADD_FAILURE() << "seed " << seed << " N " << n << ": "
                  << r.status.ToString();
    return;
  }
  const ReferenceSdWls ref(inst.measurements, inst.range_covariance);
  const BruteForce bf(ref);
  const std::vector<BruteForce::Minimum> minima = bf.Run();
  ASSERT_FALSE(minima.empty()) << "seed " << seed;

  // Both costs from the residuals. Beyond 1e-9 relative, a floor of 1e-20
  // of the cost unit for zero-cost minima (N = 3), whose values are
  // rounding noise: it corresponds to relative residuals of 1e-10.
  const double solver_cost = ref.Cost(r.pose);
  const double bf_cost = minima.front().cost;
  const double threshold = 1e-9 * solver_cost + 1e-20 * ref.CostUnit();
  tally->worst_gap =
      std::max(tally->worst_gap, 1e-9 * (solver_cost - bf_cost) / threshold);
  if (solver_cost - bf_cost > threshold) {
    ++tally->brute_force_lower;
    std::ostringstream pts;
    for (const SdWlsStationaryPoint& sp : r.stationary_points) {
      pts << " " << Describe(sp.pose) << " reported " << sp.cost << " direct "
          << ref.Cost(sp.pose) << (sp.is_minimum ? " min" : "") << ";";
    }
    ADD_FAILURE() << "seed " << seed << " N " << n
                  << (inst.full_covariance ? " full R" : " diagonal R")
                  << " sigma " << inst.measurements[0].sigma
                  << ": brute force found " << Describe(minima.front().pose)
                  << " cost " << bf_cost << " < solver " << Describe(r.pose)
                  << " cost " << solver_cost << " (reported " << r.cost
                  << "); solver's stationary points:" << pts.str();
  } else if (bf_cost - solver_cost > threshold) {
    ++tally->solver_lower;
  }

  // Every brute-force local minimum is one of the solver's points.
  for (const BruteForce::Minimum& m : minima) {
    if (!m.is_minimum) continue;
    ++tally->brute_force_minima;
    bool found = false;
    for (const SdWlsStationaryPoint& sp : r.stationary_points) {
      if (PositionError(sp.pose, m.pose) < 1e-6 * bf.length() &&
          HeadingError(sp.pose, m.pose) < 1e-6) {
        found = true;
      }
    }
    if (!found) {
      ++tally->missed_minima;
      ADD_FAILURE() << "seed " << seed << " N " << n
                    << (inst.full_covariance ? " full R" : " diagonal R")
                    << ": brute-force local minimum " << Describe(m.pose)
                    << " cost " << m.cost << " is not among the solver's "
                    << r.num_real_solutions << " stationary points";
    }
  }
  // Information only: the brute force refines the profile's lowest minima,
  // so it cannot see a minimum hidden under a lower branch.
  for (const SdWlsStationaryPoint& sp : r.stationary_points) {
    if (!sp.is_minimum) continue;
    ++tally->solver_minima;
    bool found = false;
    for (const BruteForce::Minimum& m : minima) {
      if (PositionError(sp.pose, m.pose) < 1e-6 * bf.length() &&
          HeadingError(sp.pose, m.pose) < 1e-6) {
        found = true;
      }
    }
    if (!found) ++tally->solver_minima_unmatched;
  }
}

InstanceOptions RandomOptions(std::mt19937_64& rng, bool full) {
  static const int kSizes[] = {3, 3,  4,  4,  5,  5,  6, 7,
                               8, 10, 12, 15, 20, 30, 50};
  InstanceOptions opt;
  opt.num_measurements = kSizes[std::uniform_int_distribution<int>(0, 14)(rng)];
  // sigma log-uniform in [0.01, 0.5] m.
  opt.sigma = std::exp(std::uniform_real_distribution<double>(
      std::log(0.01), std::log(0.5))(rng));
  opt.sigma_spread = std::uniform_int_distribution<int>(0, 1)(rng) ? 3.0 : 1.0;
  opt.geometry = std::uniform_int_distribution<int>(0, 4)(rng) == 0
                     ? Geometry::kWide
                     : Geometry::kRandomWalk;
  opt.full_covariance = full;
  return opt;
}

void RunBatch(bool full, int full_count, uint64_t first_seed) {
  const int count = testing::ScaledTrialCount(full_count, 30);
  Tally tally;
  for (int k = 0; k < count; ++k) {
    const uint64_t seed = first_seed + k;
    std::mt19937_64 rng(seed);
    const InstanceOptions opt = RandomOptions(rng, full);
    CheckInstance(GenerateInstance(opt, seed), seed, &tally);
  }
  std::printf(
      "[ brute force ] %s covariance: %d instances; brute force lower than "
      "the solver by > 1e-9 relative: %d; solver lower than brute force: %d; "
      "solver errors: %d; brute-force local minima %d, of which not among "
      "the solver's stationary points: %d; worst relative gap %.3g; solver "
      "minima %d, not reached by the brute force %d\n",
      full ? "full" : "diagonal", tally.instances, tally.brute_force_lower,
      tally.solver_lower, tally.solver_errors, tally.brute_force_minima,
      tally.missed_minima, tally.worst_gap, tally.solver_minima,
      tally.solver_minima_unmatched);
  EXPECT_EQ(tally.brute_force_lower, 0);
  EXPECT_EQ(tally.solver_errors, 0);
  EXPECT_EQ(tally.missed_minima, 0);
}

TEST(BruteForceTest, DiagonalCovariance) { RunBatch(false, 300, 100000); }

TEST(BruteForceTest, FullCovariance) { RunBatch(true, 200, 200000); }

// Far field (issue: SD-WLS that holds in every geometry): robots spread over
// +-M in their own frames, D apart, for D / M from 0.1 to 1000. Generated
// here: p = D (cos b, sin b), u_i, v_i uniform in [-M, M]^2.
Instance FarFieldInstance(double ratio, int n, bool full, uint64_t seed) {
  std::mt19937_64 rng(seed);
  constexpr double kHalfWidth = 10.0;  // M, metres.
  const double sigma = 0.05;
  Instance inst;
  const double bearing = testing::Uniform(rng, -M_PI, M_PI);
  const double theta = testing::Uniform(rng, -M_PI, M_PI);
  const double distance = ratio * kHalfWidth;
  inst.truth =
      Pose2{distance * std::cos(bearing), distance * std::sin(bearing), theta};
  std::normal_distribution<double> normal(0.0, 1.0);
  inst.measurements.resize(n);
  inst.true_distances.resize(n);
  for (int i = 0; i < n; ++i) {
    RangeMeasurement& m = inst.measurements[i];
    const double ux = testing::Uniform(rng, -kHalfWidth, kHalfWidth);
    const double uy = testing::Uniform(rng, -kHalfWidth, kHalfWidth);
    const double vx = testing::Uniform(rng, -kHalfWidth, kHalfWidth);
    const double vy = testing::Uniform(rng, -kHalfWidth, kHalfWidth);
    m.u = Eigen::Vector2d(ux, uy);
    m.v = Eigen::Vector2d(vx, vy);
    m.sigma = sigma;
    inst.true_distances(i) = (inst.truth.Transform(m.v) - m.u).norm();
  }
  inst.full_covariance = full;
  Eigen::MatrixXd R = sigma * sigma * Eigen::MatrixXd::Identity(n, n);
  if (full) {
    // R = sigma^2 (0.5 I + 0.5 K), K a correlation matrix.
    Eigen::MatrixXd G(n, n);
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) G(i, j) = normal(rng);
    }
    Eigen::MatrixXd K = G * G.transpose();
    const Eigen::VectorXd d = K.diagonal().cwiseSqrt().cwiseInverse();
    K = d.asDiagonal() * K * d.asDiagonal();
    R = sigma * sigma * (0.5 * Eigen::MatrixXd::Identity(n, n) + 0.5 * K);
  }
  inst.range_covariance = R;
  const Eigen::LLT<Eigen::MatrixXd> llt(R);
  Eigen::VectorXd noise(n);
  for (int i = 0; i < n; ++i) noise(i) = normal(rng);
  noise = llt.matrixL() * noise;
  for (int i = 0; i < n; ++i) {
    inst.measurements[i].range = std::abs(inst.true_distances(i) + noise(i));
  }
  return inst;
}

// The global minimum of (13) over a sweep of D / M, several N, both
// covariance kinds, against the brute force above.
TEST(BruteForceTest, FarFieldSweep) {
  static const double kRatios[] = {0.1, 1.0, 10.0, 30.0, 100.0, 300.0, 1000.0};
  static const int kSizes[] = {3, 4, 5, 8, 10, 20, 50};
  const int per_ratio = testing::ScaledTrialCount(40, 8);
  int total_misses = 0;
  for (double ratio : kRatios) {
    int misses = 0, errors = 0;
    for (int k = 0; k < per_ratio; ++k) {
      const uint64_t seed = 400000 + 1000 * static_cast<uint64_t>(ratio) + k;
      const int n = kSizes[k % 7];
      const bool full = (k / 7) % 2 == 1;
      const Instance inst = FarFieldInstance(ratio, n, full, seed);
      const SdWlsResult r =
          full ? SolveSdWls(inst.measurements, inst.range_covariance)
               : SolveSdWls(inst.measurements);
      const ReferenceSdWls ref(inst.measurements, inst.range_covariance);
      const std::vector<BruteForce::Minimum> minima = BruteForce(ref).Run();
      ASSERT_FALSE(minima.empty());
      const double bf_cost = minima.front().cost;
      if (!r.status.ok()) {
        ++errors;
        ADD_FAILURE() << "D/M " << ratio << " seed " << seed << " N " << n
                      << ": " << r.status.ToString();
        continue;
      }
      const double solver_cost = ref.Cost(r.pose);
      if (solver_cost - bf_cost > 1e-9 * solver_cost + 1e-20 * ref.CostUnit()) {
        ++misses;
        ADD_FAILURE() << "D/M " << ratio << " seed " << seed << " N " << n
                      << (full ? " full R" : " diagonal R") << ": solver "
                      << Describe(r.pose) << " cost " << solver_cost
                      << ", brute force " << Describe(minima.front().pose)
                      << " cost " << bf_cost;
      }
    }
    std::printf("[ far field ] D/M %7.1f: %d instances, %d misses, %d errors\n",
                ratio, per_ratio, misses, errors);
    total_misses += misses + errors;
  }
  EXPECT_EQ(total_misses, 0);
}

// The brute force itself finds the truth of noise-free instances (so a
// failure above is not a weakness of the reference).
TEST(BruteForceTest, ReferenceFindsNoiseFreeTruth) {
  const int count = testing::ScaledTrialCount(20, 10);
  for (int seed = 0; seed < count; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 5 + seed % 6;
    opt.add_noise = false;
    opt.unbiased_squared_ranges = true;
    opt.full_covariance = seed % 2;
    const Instance inst = GenerateInstance(opt, 300000 + seed);
    const ReferenceSdWls ref(inst.measurements, inst.range_covariance);
    const BruteForce bf(ref);
    const std::vector<BruteForce::Minimum> minima = bf.Run();
    ASSERT_FALSE(minima.empty());
    EXPECT_LT(PositionError(minima[0].pose, inst.truth) / bf.length(), 1e-9)
        << "seed " << 300000 + seed << " got " << Describe(minima[0].pose)
        << " truth " << Describe(inst.truth);
    EXPECT_LT(HeadingError(minima[0].pose, inst.truth), 1e-9);
  }
}

}  // namespace
}  // namespace rangepose
