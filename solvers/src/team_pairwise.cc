// Pairs of a team: grouping, the two-robot problem of a pair, the cycle
// test (docs/team.md, "Pairs" and "Cycles").
#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <tuple>
#include <utility>

#include "rangepose/core/angle.h"
#include "rangepose/core/statistics.h"
#include "team_internal.h"

namespace rangepose {
namespace internal {

std::vector<TeamPairRanges> GroupTeamPairs(const TeamProblem& problem) {
  std::map<std::pair<int, int>, std::vector<int>> groups;
  for (int i = 0; i < static_cast<int>(problem.ranges.size()); ++i) {
    const TeamRange& r = problem.ranges[i];
    groups[{std::min(r.robot_a, r.robot_b), std::max(r.robot_a, r.robot_b)}]
        .push_back(i);
  }
  std::vector<TeamPairRanges> pairs;
  pairs.reserve(groups.size());
  for (auto& [key, ranges] : groups) {
    TeamPairRanges p;
    p.robot_a = key.first;
    p.robot_b = key.second;
    p.ranges = std::move(ranges);
    pairs.push_back(std::move(p));
  }
  return pairs;
}

void ComposeIncrements(const OdometryChain& chain, int i, int j,
                       Pose2* increment, Eigen::Matrix3d* covariance) {
  Pose2 d;
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  for (int k = i + 1; k <= j; ++k) {
    const Pose2 previous = d;
    d = Between(chain.poses[i], chain.poses[k]);
    const Eigen::Matrix3d F = OdometryErrorTransition(previous, d);
    const Eigen::Matrix3d G = OdometryNoiseInput(previous);
    s = F * s * F.transpose() +
        G * chain.increment_covariances[k - 1] * G.transpose();
  }
  *increment = d;
  *covariance = 0.5 * (s + s.transpose());
}

namespace {

struct Merged {
  int node_a = 0;
  int node_b = 0;
  Eigen::Vector2d antenna_a = Eigen::Vector2d::Zero();
  Eigen::Vector2d antenna_b = Eigen::Vector2d::Zero();
  double weight = 0.0;  // sum of 1 / sigma^2
  double weighted_range = 0.0;
};

}  // namespace

EstimationProblem PairProblem(const TeamProblem& problem,
                              const TeamPairRanges& pair, int min_ranges) {
  const OdometryChain& chain_a = problem.robots[pair.robot_a].odometry;
  const OdometryChain& chain_b = problem.robots[pair.robot_b].odometry;
  // Ranges between the same two antenna positions (nodes and lever arms)
  // are merged; distinct antennas at one node are distinct places.
  using Key = std::tuple<int, int, double, double, double, double>;
  std::map<Key, Merged> merged;
  bool antennas = false;
  for (int index : pair.ranges) {
    const TeamRange& r = problem.ranges[index];
    const bool flip = r.robot_a != pair.robot_a;
    const int na = flip ? r.node_b : r.node_a;
    const int nb = flip ? r.node_a : r.node_b;
    const Eigen::Vector2d& aa = flip ? r.antenna_b : r.antenna_a;
    const Eigen::Vector2d& ab = flip ? r.antenna_a : r.antenna_b;
    antennas = antennas || !aa.isZero(0.0) || !ab.isZero(0.0);
    Merged& m = merged[Key{na, nb, aa.x(), aa.y(), ab.x(), ab.y()}];
    m.node_a = na;
    m.node_b = nb;
    m.antenna_a = aa;
    m.antenna_b = ab;
    const double w = 1.0 / (r.sigma * r.sigma);
    m.weight += w;
    m.weighted_range += w * r.range;
  }
  std::vector<Merged> list;
  list.reserve(merged.size());
  for (const auto& [key, m] : merged) list.push_back(m);  // sorted by (a, b)
  // A subsequence increasing in both nodes (greedy) carries odometry.
  std::vector<int> ordered;
  for (int i = 0; i < static_cast<int>(list.size()); ++i) {
    if (ordered.empty() || (list[i].node_a > list[ordered.back()].node_a &&
                            list[i].node_b > list[ordered.back()].node_b)) {
      ordered.push_back(i);
    }
  }
  EstimationProblem out;
  const bool odometry = static_cast<int>(ordered.size()) >= min_ranges;
  std::vector<int> use(list.size());
  std::iota(use.begin(), use.end(), 0);
  if (odometry) use = ordered;
  if (odometry) out.odometry.emplace();
  for (size_t k = 0; k < use.size(); ++k) {
    const Merged& m = list[use[k]];
    RangeMeasurement rm;
    rm.u = antennas ? chain_a.poses[m.node_a].Transform(m.antenna_a)
                    : chain_a.poses[m.node_a].translation();
    rm.v = antennas ? chain_b.poses[m.node_b].Transform(m.antenna_b)
                    : chain_b.poses[m.node_b].translation();
    rm.range = m.weighted_range / m.weight;
    rm.sigma = 1.0 / std::sqrt(m.weight);
    out.measurements.push_back(rm);
    if (!odometry) continue;
    out.odometry->chains[0].poses.push_back(chain_a.poses[m.node_a]);
    out.odometry->chains[1].poses.push_back(chain_b.poses[m.node_b]);
    if (antennas) {  // OdometryData::antennas: the lever arms per range
      out.odometry->antennas[0].push_back(m.antenna_a);
      out.odometry->antennas[1].push_back(m.antenna_b);
    }
    if (k == 0) continue;
    const Merged& previous = list[use[k - 1]];
    Pose2 increment;
    Eigen::Matrix3d covariance;
    ComposeIncrements(chain_a, previous.node_a, m.node_a, &increment,
                      &covariance);
    out.odometry->chains[0].increment_covariances.push_back(covariance);
    ComposeIncrements(chain_b, previous.node_b, m.node_b, &increment,
                      &covariance);
    out.odometry->chains[1].increment_covariances.push_back(covariance);
  }
  return out;
}

namespace {

// x, y, theta of a pose as a vector and back.
Eigen::Vector3d Vec(const Pose2& p) {
  return Eigen::Vector3d(p.x, p.y, p.theta);
}
Pose2 FromVec(const Eigen::Vector3d& v) { return Pose2{v(0), v(1), v(2)}; }

// T_ac^-1 T_ab T_bc as (x, y, wrapped theta): zero on a consistent cycle.
Eigen::Vector3d CycleError(const Eigen::Matrix<double, 9, 1>& v) {
  const Pose2 ab = FromVec(v.segment<3>(0));
  const Pose2 bc = FromVec(v.segment<3>(3));
  const Pose2 ac = FromVec(v.segment<3>(6));
  const Pose2 e = ac.Inverse().Compose(ab.Compose(bc));
  return Eigen::Vector3d(e.x, e.y, WrapAngle(e.theta));
}

// Mahalanobis^2 of the cycle error under the three answers' covariances
// (first order, central differences).
double CycleChiSquare(const TeamPairResult& ab, const TeamPairResult& bc,
                      const TeamPairResult& ac) {
  Eigen::Matrix<double, 9, 1> v;
  v << Vec(ab.relative), Vec(bc.relative), Vec(ac.relative);
  Eigen::Matrix<double, 3, 9> J;
  for (int k = 0; k < 9; ++k) {
    const double h = 1e-6 * std::max(1.0, std::abs(v(k)));
    Eigen::Matrix<double, 9, 1> plus = v, minus = v;
    plus(k) += h;
    minus(k) -= h;
    Eigen::Vector3d d = CycleError(plus) - CycleError(minus);
    d(2) = WrapAngle(d(2));
    J.col(k) = d / (2.0 * h);
  }
  Eigen::Matrix<double, 9, 9> S = Eigen::Matrix<double, 9, 9>::Zero();
  S.block<3, 3>(0, 0) = ab.covariance;
  S.block<3, 3>(3, 3) = bc.covariance;
  S.block<3, 3>(6, 6) = ac.covariance;
  Eigen::Matrix3d C = J * S * J.transpose();
  C += 1e-12 * (1.0 + C.trace()) * Eigen::Matrix3d::Identity();
  const Eigen::Vector3d e = CycleError(v);
  Eigen::LDLT<Eigen::Matrix3d> ldlt(C);
  if (ldlt.info() != Eigen::Success) return INFINITY;
  return e.dot(ldlt.solve(e));
}

}  // namespace

std::vector<bool> ConnectedRobots(int num_robots, int reference,
                                  const std::vector<TeamPairResult>& pairs,
                                  const std::vector<bool>& usable) {
  std::vector<bool> seen(num_robots, false);
  seen[reference] = true;
  bool grew = true;
  while (grew) {  // O(M * pairs): M is small
    grew = false;
    for (size_t p = 0; p < pairs.size(); ++p) {
      if (!usable[p]) continue;
      const int a = pairs[p].robot_a, b = pairs[p].robot_b;
      if (seen[a] != seen[b]) {
        seen[a] = seen[b] = true;
        grew = true;
      }
    }
  }
  return seen;
}

std::vector<bool> CycleConsistentPairs(int num_robots,
                                       const std::vector<bool>& excluded,
                                       double probability,
                                       std::vector<TeamPairResult>* pairs) {
  const int n = static_cast<int>(pairs->size());
  std::vector<bool> usable(n, false);
  std::map<std::pair<int, int>, int> index;
  for (int p = 0; p < n; ++p) {
    TeamPairResult& r = (*pairs)[p];
    r.consistent_cycles = r.inconsistent_cycles = 0;
    usable[p] = (r.solved || r.weak) && !excluded[p];
    if (r.solved && !excluded[p]) index[{r.robot_a, r.robot_b}] = p;
  }
  const double bound = ChiSquareQuantile(probability, 3);
  auto find = [&](int a, int b) {
    auto it = index.find({a, b});
    return it == index.end() ? -1 : it->second;
  };
  for (int a = 0; a < num_robots; ++a) {
    for (int b = a + 1; b < num_robots; ++b) {
      const int ab = find(a, b);
      if (ab < 0) continue;
      for (int c = b + 1; c < num_robots; ++c) {
        const int bc = find(b, c), ac = find(a, c);
        if (bc < 0 || ac < 0) continue;
        const bool ok =
            CycleChiSquare((*pairs)[ab], (*pairs)[bc], (*pairs)[ac]) < bound;
        for (int p : {ab, bc, ac}) {
          (ok ? (*pairs)[p].consistent_cycles
              : (*pairs)[p].inconsistent_cycles)++;
        }
      }
    }
  }
  // Candidates: more failed than passed triangles; worst margin first, then
  // fewer ranges (less evidence) first.
  std::vector<int> candidates;
  for (int p = 0; p < n; ++p) {
    const TeamPairResult& r = (*pairs)[p];
    if (usable[p] && r.solved && r.inconsistent_cycles > r.consistent_cycles) {
      candidates.push_back(p);
    }
  }
  std::stable_sort(candidates.begin(), candidates.end(), [&](int x, int y) {
    const TeamPairResult& rx = (*pairs)[x];
    const TeamPairResult& ry = (*pairs)[y];
    const int mx = rx.inconsistent_cycles - rx.consistent_cycles;
    const int my = ry.inconsistent_cycles - ry.consistent_cycles;
    if (mx != my) return mx > my;
    return rx.num_ranges < ry.num_ranges;
  });
  for (int p : candidates) {
    const TeamPairResult& r = (*pairs)[p];
    // Still failing once the pairs already left out are gone?
    int consistent = 0, inconsistent = 0;
    for (int c = 0; c < num_robots; ++c) {
      if (c == r.robot_a || c == r.robot_b) continue;
      const int x = find(std::min(r.robot_a, c), std::max(r.robot_a, c));
      const int y = find(std::min(r.robot_b, c), std::max(r.robot_b, c));
      if (x < 0 || y < 0 || !usable[x] || !usable[y]) continue;
      // Re-test this triangle in (a, b, c) order.
      int t[3] = {r.robot_a, r.robot_b, c};
      std::sort(t, t + 3);
      const int pab = find(t[0], t[1]), pbc = find(t[1], t[2]),
                pac = find(t[0], t[2]);
      const bool ok =
          CycleChiSquare((*pairs)[pab], (*pairs)[pbc], (*pairs)[pac]) < bound;
      (ok ? consistent : inconsistent)++;
    }
    if (inconsistent <= consistent) continue;
    usable[p] = false;
    const std::vector<bool> after =
        ConnectedRobots(num_robots, r.robot_a, *pairs, usable);
    if (!after[r.robot_b]) usable[p] = true;  // would cut a robot off
  }
  return usable;
}

}  // namespace internal
}  // namespace rangepose
