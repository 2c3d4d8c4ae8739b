// SD-WLS with N = 10^4 and 10^5 independent ranges (issue 17, item 1: the
// global minimum of (13) for N up to 10^5), near (D/M = 0.1) and far
// (D/M = 100, 1000), against a brute force written here; and the heap use of
// SolveSdWls at that size (counted by replacing the global operator new in
// this test binary).
//
// Brute force, from the measurements (no data matrix M, no code of
// globalinit/src/sdwls_profile.cc, which minimises F through a Lagrange
// multiplier):
//  1. With u, v centred (p' = p + C mean(v) - mean(u)), for a fixed heading
//     theta the squared-distance residual (eq. 21) is
//     e_i = |p'|^2 + 2 p'^T t_i + |t_i|^2 - z'_i, t_i = C v_i - u_i, i.e.
//     e = B(theta) [|p'|^2, x', y', 1]^T, B = B0 + cos(theta) Bc +
//     sin(theta) Bs, and (13) is the quartic 1/2 r^T K(theta) r in p',
//     K = B^T W B, W = diag(1 / (4 z_i^2 sigma_i^2 + 2 sigma_i^4)) (eq. 22).
//     The six 4 x 4 moments of K are summed once, in O(N).
//  2. On a grid of 720 headings the quartic is minimised by safeguarded
//     (saddle-free) Newton from several starts: the linear least-squares
//     solution in (|p'|^2, x', y'), the minima of the neighbouring heading
//     (sweeps in both directions), and every 8th heading a ring of points at
//     the mean range around p' = 0.
//  3. The lowest local minima of that heading profile are refined by a
//     3-variable Newton on (13) evaluated from the N residuals.
// Diagonal covariance only: the full-covariance API takes a dense N x N R
// (10^10 entries at N = 10^5); see docs/portability.md, "Large N".
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "rangepose/globalinit/sdwls_solver.h"
#include "rangepose/testing/instances.h"

// The replacements below pair malloc with free; GCC cannot see that the
// global operator new is one of them.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace {
std::atomic<long> g_allocations{0};
std::atomic<size_t> g_largest{0};
std::atomic<size_t> g_bytes{0};
}  // namespace

void* operator new(size_t size) {
  ++g_allocations;
  g_bytes += size;
  size_t largest = g_largest.load();
  while (size > largest && !g_largest.compare_exchange_weak(largest, size)) {
  }
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }

namespace rangepose {
namespace {

constexpr double kHalfWidth = 10.0;  // M, metres.
constexpr double kSigma = 0.05;      // metres.
constexpr int kNumHeadings = 720;
constexpr int kNumRefined = 4;  // lowest profile minima refined in 3D.

using Matrix4d = Eigen::Matrix4d;
using Vector4d = Eigen::Vector4d;

std::string Describe(const Pose2& p) {
  std::ostringstream out;
  out.precision(17);
  out << "(" << p.x << ", " << p.y << ", " << p.theta << ")";
  return out.str();
}

// Robots spread over +-M in their own frames, D = ratio M apart, sigma =
// 0.05 m, independent Gaussian range noise.
std::vector<RangeMeasurement> FarFieldRanges(double ratio, int n, uint64_t seed,
                                             Pose2* truth) {
  std::mt19937_64 rng(seed);
  const double bearing = testing::Uniform(rng, -M_PI, M_PI);
  const double theta = testing::Uniform(rng, -M_PI, M_PI);
  const double distance = ratio * kHalfWidth;
  *truth =
      Pose2{distance * std::cos(bearing), distance * std::sin(bearing), theta};
  std::normal_distribution<double> normal(0.0, kSigma);
  std::vector<RangeMeasurement> ms(n);
  for (RangeMeasurement& m : ms) {
    const double ux = testing::Uniform(rng, -kHalfWidth, kHalfWidth);
    const double uy = testing::Uniform(rng, -kHalfWidth, kHalfWidth);
    const double vx = testing::Uniform(rng, -kHalfWidth, kHalfWidth);
    const double vy = testing::Uniform(rng, -kHalfWidth, kHalfWidth);
    m.u = Eigen::Vector2d(ux, uy);
    m.v = Eigen::Vector2d(vx, vy);
    m.sigma = kSigma;
    const double noise = normal(rng);
    m.range = std::abs((truth->Transform(m.v) - m.u).norm() + noise);
  }
  return ms;
}

// Symmetric Newton step with negative / tiny curvatures replaced by their
// magnitude (saddle-free Newton), so it always descends.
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

class DiagonalBruteForce {
 public:
  explicit DiagonalBruteForce(const std::vector<RangeMeasurement>& ms)
      : ms_(ms) {
    const int n = static_cast<int>(ms.size());
    for (const RangeMeasurement& m : ms) {
      u_mean_ += m.u / n;
      v_mean_ += m.v / n;
    }
    weight_.resize(n);
    z_sq_.resize(n);
    for (Matrix4d& k : k_) k.setZero();
    Matrix4d k0c = Matrix4d::Zero(), k0s = Matrix4d::Zero(),
             kcs = Matrix4d::Zero();
    double mean_range = 0.0;
    for (int i = 0; i < n; ++i) {
      const double z = ms[i].range, var = ms[i].sigma * ms[i].sigma;
      z_sq_[i] = z * z - var;                                // z'_i, eq. 21.
      weight_[i] = 1.0 / (var * (4.0 * z * z + 2.0 * var));  // eq. 22.
      mean_range += z / n;
      const Eigen::Vector2d u = ms[i].u - u_mean_, v = ms[i].v - v_mean_;
      // t = -u + c v + s J v, |t|^2 = |u|^2 + |v|^2 - 2 u^T C v.
      const Vector4d b0(1.0, -2.0 * u.x(), -2.0 * u.y(),
                        u.squaredNorm() + v.squaredNorm() - z_sq_[i]);
      const Vector4d bc(0.0, 2.0 * v.x(), 2.0 * v.y(), -2.0 * u.dot(v));
      const Vector4d bs(0.0, -2.0 * v.y(), 2.0 * v.x(),
                        -2.0 * (u.y() * v.x() - u.x() * v.y()));
      const double w = weight_[i];
      k_[0] += w * b0 * b0.transpose();
      k0c += w * b0 * bc.transpose();
      k0s += w * b0 * bs.transpose();
      k_[3] += w * bc * bc.transpose();
      kcs += w * bc * bs.transpose();
      k_[5] += w * bs * bs.transpose();
    }
    k_[1] = k0c + k0c.transpose();
    k_[2] = k0s + k0s.transpose();
    k_[4] = kcs + kcs.transpose();
    mean_range_ = mean_range;
    length_ = std::max(mean_range, testing::SceneScale(ms));
  }

  Matrix4d K(double theta) const {
    const double c = std::cos(theta), s = std::sin(theta);
    return k_[0] + c * k_[1] + s * k_[2] + c * c * k_[3] + c * s * k_[4] +
           s * s * k_[5];
  }

  // Quartic f(p') = 1/2 r^T K r, r = [|p'|^2, x', y', 1], with derivatives.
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

  Eigen::Vector2d MinimizeQuartic(const Matrix4d& K, Eigen::Vector2d p) const {
    Eigen::Vector2d g;
    Eigen::Matrix2d H;
    double f = Quartic(K, p, &g, &H);
    for (int it = 0; it < 100; ++it) {
      Eigen::Vector2d step = DescentStep<2>(H, g);
      if (!step.allFinite()) break;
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

  // (13) from the N residuals (original coordinates), with gradient and
  // Hessian in (x, y, theta) when g is not null.
  double Cost(const Pose2& pose, Eigen::Vector3d* g, Eigen::Matrix3d* H) const {
    const Eigen::Matrix2d C = RotationMatrix(pose.theta);
    const Eigen::Vector2d p = pose.translation();
    double f = 0.0;
    Eigen::Vector3d grad = Eigen::Vector3d::Zero();
    Eigen::Matrix3d hess = Eigen::Matrix3d::Zero();
    for (size_t i = 0; i < ms_.size(); ++i) {
      const Eigen::Vector2d cv = C * ms_[i].v;
      const Eigen::Vector2d w = p + cv - ms_[i].u;
      const double e = w.squaredNorm() - z_sq_[i];
      const double we = weight_[i] * e;
      f += 0.5 * e * we;
      if (g == nullptr) continue;
      const Eigen::Vector2d jcv(-cv.y(), cv.x());  // J C v.
      const Eigen::Vector3d de(2.0 * w.x(), 2.0 * w.y(), 2.0 * w.dot(jcv));
      grad += we * de;
      hess += weight_[i] * de * de.transpose();
      // Second derivatives of e_i: 2 I, 2 J C v, 2 (|v|^2 - w^T C v).
      hess(0, 0) += 2.0 * we;
      hess(1, 1) += 2.0 * we;
      hess(0, 2) += 2.0 * we * jcv.x();
      hess(1, 2) += 2.0 * we * jcv.y();
      hess(2, 2) += 2.0 * we * (cv.squaredNorm() - w.dot(cv));
    }
    if (g != nullptr) {
      hess(2, 0) = hess(0, 2);
      hess(2, 1) = hess(1, 2);
      *g = grad;
      *H = hess;
    }
    return f;
  }

  Pose2 Refine(Pose2 pose) const {
    Eigen::Vector3d g;
    Eigen::Matrix3d H;
    double f = Cost(pose, &g, &H);
    const Eigen::Vector3d d(length_, length_, 1.0);  // uniform units.
    for (int it = 0; it < 100; ++it) {
      const Eigen::Matrix3d Hs = d.asDiagonal() * H * d.asDiagonal();
      const Eigen::Vector3d ds = DescentStep<3>(Hs, d.cwiseProduct(g));
      Eigen::Vector3d step = d.cwiseProduct(ds);
      if (!step.allFinite()) break;
      // Converged: the model's decrease is below rounding of f.
      if (-0.5 * ds.dot(d.cwiseProduct(g)) < 1e-15 * f) break;
      const double len = ds.norm();
      if (len > 0.3) step *= 0.3 / len;
      auto moved = [&](const Eigen::Vector3d& s) {
        return Pose2{pose.x + s(0), pose.y + s(1), pose.theta + s(2)};
      };
      double f_new = Cost(moved(step), nullptr, nullptr);
      int halvings = 0;
      while (!(f_new <= f) && halvings < 30) {
        step *= 0.5;
        f_new = Cost(moved(step), nullptr, nullptr);
        ++halvings;
      }
      if (!(f_new <= f)) break;
      pose = moved(step);
      f = Cost(pose, &g, &H);
    }
    pose.theta = WrapAngle(pose.theta);
    return pose;
  }

  struct Minimum {
    Pose2 pose;
    double cost;
  };

  // The refined minima of the heading profile, lowest first.
  std::vector<Minimum> Run() const {
    std::vector<double> headings(kNumHeadings), best(kNumHeadings, 1e300);
    std::vector<Matrix4d> ks(kNumHeadings);
    for (int k = 0; k < kNumHeadings; ++k) {
      headings[k] = -M_PI + 2.0 * M_PI * k / kNumHeadings;
      ks[k] = K(headings[k]);
    }
    std::vector<Eigen::Vector2d> best_p(kNumHeadings);
    std::vector<std::vector<Eigen::Vector2d>> minima(kNumHeadings);
    auto solve_heading = [&](int k, const std::vector<Eigen::Vector2d>& seeds,
                             bool ring) {
      const Matrix4d& Kk = ks[k];
      std::vector<Eigen::Vector2d> starts = seeds;
      const Eigen::Vector3d r3 =
          Kk.topLeftCorner<3, 3>().fullPivLu().solve(-Kk.block<3, 1>(0, 3));
      if (r3.allFinite()) starts.push_back(r3.tail<2>());
      if (ring) {
        starts.push_back(Eigen::Vector2d::Zero());
        for (int j = 0; j < 8; ++j) {
          const double a = 2.0 * M_PI * j / 8;
          starts.push_back(mean_range_ *
                           Eigen::Vector2d(std::cos(a), std::sin(a)));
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
    for (int k = 0; k < kNumHeadings; ++k) {
      solve_heading(k, k > 0 ? minima[k - 1] : minima[kNumHeadings - 1],
                    k % 8 == 0);
    }
    for (int k = kNumHeadings - 1; k >= 0; --k) {
      solve_heading(k, minima[(k + 1) % kNumHeadings], false);
    }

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
      // Back from the centred translation: p = p' - C mean(v) + mean(u).
      const Eigen::Vector2d p =
          best_p[k] - RotationMatrix(headings[k]) * v_mean_ + u_mean_;
      const Pose2 pose = Refine(Pose2{p.x(), p.y(), headings[k]});
      result.push_back({pose, Cost(pose, nullptr, nullptr)});
    }
    std::sort(
        result.begin(), result.end(),
        [](const Minimum& a, const Minimum& b) { return a.cost < b.cost; });
    return result;
  }

  double length() const { return length_; }

 private:
  const std::vector<RangeMeasurement>& ms_;
  std::vector<double> weight_, z_sq_;
  Matrix4d k_[6];
  Eigen::Vector2d u_mean_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d v_mean_ = Eigen::Vector2d::Zero();
  double mean_range_ = 0.0;
  double length_ = 1.0;
};

struct Case {
  double ratio;  // D / M.
  int n;
};

// The global minimum of (13) at N = 10^4 and 10^5, D/M = 0.1, 100, 1000.
// RANGEPOSE_TEST_SCALE < 1 (the sanitizer CI) keeps the N = 10^4 cases and
// one N = 10^5 case.
TEST(LargeNTest, GlobalMinimumAgainstBruteForce) {
  static const Case kCases[] = {{0.1, 10000},    {100.0, 10000},
                                {1000.0, 10000}, {1000.0, 100000},
                                {0.1, 100000},   {100.0, 100000}};
  const int count = testing::ScaledTrialCount(6, 4);
  int misses = 0;
  for (int k = 0; k < count; ++k) {
    const Case& c = kCases[k];
    const uint64_t seed = 700000 + k;
    Pose2 truth;
    const std::vector<RangeMeasurement> ms =
        FarFieldRanges(c.ratio, c.n, seed, &truth);
    const SdWlsResult r = SolveSdWls(ms);
    ASSERT_TRUE(r.status.ok())
        << "D/M " << c.ratio << " N " << c.n << ": " << r.status.ToString();
    const DiagonalBruteForce bf(ms);
    const std::vector<DiagonalBruteForce::Minimum> minima = bf.Run();
    ASSERT_FALSE(minima.empty());
    const DiagonalBruteForce::Minimum& best = minima.front();
    const double solver_cost = bf.Cost(r.pose, nullptr, nullptr);
    const bool miss = solver_cost - best.cost > 1e-9 * solver_cost;
    misses += miss;
    std::printf(
        "[ large N ] D/M %6.1f N %6d: solver cost %.12g (reported %.12g), "
        "brute force %.12g, relative gap %.2e, |p - p_bf| %.2e m, heading "
        "%.2e rad, truth error %.3f m%s\n",
        c.ratio, c.n, solver_cost, r.cost, best.cost,
        (solver_cost - best.cost) / solver_cost,
        testing::PositionError(r.pose, best.pose),
        testing::HeadingError(r.pose, best.pose),
        testing::PositionError(r.pose, truth), r.repaired ? " (repaired)" : "");
    EXPECT_FALSE(miss) << "D/M " << c.ratio << " N " << c.n << " seed " << seed
                       << ": solver " << Describe(r.pose) << " cost "
                       << solver_cost << ", brute force " << Describe(best.pose)
                       << " cost " << best.cost;
    // The solver's answer is the brute force's minimum, not only as low.
    EXPECT_LT(testing::PositionError(r.pose, best.pose), 1e-6 * bf.length());
    EXPECT_LT(testing::HeadingError(r.pose, best.pose), 1e-6);
    // The reported cost is (13) at the pose, to the rounding of its terms.
    EXPECT_NEAR(r.cost, solver_cost, 1e-6 * solver_cost);
  }
  EXPECT_EQ(misses, 0);
}

// Heap use at N = 10^5: SolveSdWls copies the measurements into per-call
// vectors (O(N) bytes, above glibc's 128 KiB mmap threshold for N >~ 2000),
// never an N x N matrix, and the number of allocations does not grow with N.
TEST(LargeNTest, HeapUseIsLinearInN) {
  long counts[3];
  const int sizes[3] = {10, 10000, 100000};
  for (int k = 0; k < 3; ++k) {
    Pose2 truth;
    const std::vector<RangeMeasurement> ms =
        FarFieldRanges(100.0, sizes[k], 710000 + k, &truth);
    ASSERT_TRUE(SolveSdWls(ms).status.ok());
    const long start = g_allocations.load();
    g_largest = 0;
    g_bytes = 0;
    ASSERT_TRUE(SolveSdWls(ms).status.ok());
    counts[k] = g_allocations.load() - start;
    std::printf(
        "[ allocations ] N = %6d: %ld allocations, %zu bytes in all, largest "
        "%zu bytes (%.1f per range)\n",
        sizes[k], counts[k], g_bytes.load(), g_largest.load(),
        static_cast<double>(g_largest.load()) / sizes[k]);
    // O(N): at most a few doubles per range in one block (an N x N block at
    // N = 10^4 would be 800 MB).
    EXPECT_LT(g_largest.load(), size_t{64} * sizes[k] + 256 * 1024)
        << "N " << sizes[k];
    EXPECT_LT(g_bytes.load(), size_t{512} * sizes[k] + 4 * 1024 * 1024)
        << "N " << sizes[k];
  }
  EXPECT_LT(counts[2], counts[0] + 20);
}

}  // namespace
}  // namespace rangepose
