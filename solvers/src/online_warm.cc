// The warm path of the online estimator (online_warm.h): Newton on the
// team's joint problem (Gauss-Newton's J^T J plus the residuals' second
// derivatives, which make the convergence quadratic), residuals as
// team_joint.cc (range: the cost (5) of docs/math.md; odometry:
// cost_functions/odometry_residual.h), tangent as Pose2Manifold (additive x, y,
// theta).
#include "online_warm.h"

#include <glog/logging.h>

#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "rangepose/core/angle.h"
#include "rangepose/cost_functions/odometry_residual.h"
#include "rangepose/globalinit/odometry.h"

namespace rangepose {
namespace internal {
namespace {

// Newton steps until one is shorter than this many standard deviations (or
// the tolerance, when smaller).
constexpr double kNewtonSwitch = 0.1;

// To (-pi, pi] (as WrapAngle) for angles a few turns at most from it,
// without std::remainder's cost.
double Wrap(double a) {
  if (!(std::abs(a) < 64.0)) return WrapAngle(a);
  while (a > M_PI) a -= 2.0 * M_PI;
  while (a <= -M_PI) a += 2.0 * M_PI;
  return a;
}

std::vector<Eigen::Matrix2d> FrameRotations(const std::vector<Pose2>& frames) {
  std::vector<Eigen::Matrix2d> r;
  r.reserve(frames.size());
  for (const Pose2& f : frames) r.push_back(f.rotation());
  return r;
}

// d/dtheta C(theta) v = S C(theta) v with S the rotation by +90 degrees.
Eigen::Vector2d Perp(const Eigen::Vector2d& v) { return {-v.y(), v.x()}; }

struct OdometryTerm {
  int robot = 0;
  int k = 0;  // from node k - 1 to node k
  Pose2 increment;
  Eigen::Matrix3d sqrt_information;
};

// The linear system's layout: each free node and frame gets 3 columns.
// A bias gets a block of 3 columns too (the bias, then two padding
// columns with unit curvature and no coupling, which keep the block
// structure and change neither the step nor the inverse's other entries).
struct Layout {
  std::vector<std::vector<int>> node_column;  // -1 when fixed (k = 0)
  std::vector<int> frame_column;              // -1 for the reference
  std::vector<int> bias_column;               // after the frames
  int num_columns = 0;
  int first_frame_column = 0;
};

Layout MakeLayout(const TeamProblem& team, int reference,
                  const std::vector<std::vector<double>>& node_times,
                  int num_biases) {
  const int m = static_cast<int>(team.robots.size());
  Layout layout;
  layout.node_column.resize(m);
  struct Node {
    double t;
    int r, k;
  };
  std::vector<Node> nodes;
  for (int r = 0; r < m; ++r) {
    const int n = static_cast<int>(team.robots[r].odometry.poses.size());
    layout.node_column[r].assign(n, -1);
    for (int k = 1; k < n; ++k) nodes.push_back({node_times[r][k], r, k});
  }
  // Time order interleaves the robots' chains: the odometry terms and the
  // ranges (between nodes at one instant) then stay near the diagonal.
  std::stable_sort(nodes.begin(), nodes.end(),
                   [](const Node& a, const Node& b) { return a.t < b.t; });
  int c = 0;
  for (const Node& n : nodes) {
    layout.node_column[n.r][n.k] = c;
    c += 3;
  }
  layout.first_frame_column = c;
  layout.frame_column.assign(m, -1);
  for (int r = 0; r < m; ++r) {
    if (r == reference) continue;
    layout.frame_column[r] = c;
    c += 3;
  }
  layout.bias_column.resize(num_biases);
  for (int b = 0; b < num_biases; ++b) {
    layout.bias_column[b] = c;
    c += 3;
  }
  layout.num_columns = c;
  return layout;
}

struct RangeLinearization {
  double residual = 0.0;
  Eigen::RowVector3d j_frame_a, j_pose_a, j_frame_b, j_pose_b;
  Eigen::RowVector3d j_bias;  // (1 / sigma, 0, 0): the bias block's columns
  // r times the Hessian of r over (frame a, pose a, frame b, pose b): the
  // second-order term of the cost's Hessian that Gauss-Newton leaves out.
  Eigen::Matrix<double, 12, 12> curvature;
};

// r = (|q_a - q_b| + b - z) / sigma, q = t_F + C(phi) (p + C(theta)
// antenna), b the pair's bias (0 when not estimated).
RangeLinearization LinearizeRange(const TeamRange& range,
                                  const std::vector<Pose2>& frames,
                                  const std::vector<Eigen::Matrix2d>& rotations,
                                  const std::vector<std::vector<Pose2>>& poses,
                                  double bias, bool jacobians,
                                  bool second_order) {
  const Pose2& fa = frames[range.robot_a];
  const Pose2& fb = frames[range.robot_b];
  const Pose2& xa = poses[range.robot_a][range.node_a];
  const Pose2& xb = poses[range.robot_b][range.node_b];
  // (sin and cos are most of the cost: none for a zero lever arm, the
  // frames' rotations computed once per evaluation)
  const Eigen::Vector2d arm_a =
      range.antenna_a.isZero()
          ? Eigen::Vector2d::Zero()
          : Eigen::Vector2d(xa.rotation() * range.antenna_a);
  const Eigen::Vector2d arm_b =
      range.antenna_b.isZero()
          ? Eigen::Vector2d::Zero()
          : Eigen::Vector2d(xb.rotation() * range.antenna_b);
  const Eigen::Vector2d la = xa.translation() + arm_a;  // in a's frame
  const Eigen::Vector2d lb = xb.translation() + arm_b;
  const Eigen::Matrix2d& ca = rotations[range.robot_a];
  const Eigen::Matrix2d& cb = rotations[range.robot_b];
  const Eigen::Vector2d d =
      (fa.translation() + ca * la) - (fb.translation() + cb * lb);
  const double inv_sigma = 1.0 / range.sigma;
  RangeLinearization out;
  out.j_bias << inv_sigma, 0.0, 0.0;
  const double rho = d.norm();
  if (rho < 1e-12) {  // zero gradient at coincident positions, as the team
    out.residual = (bias - range.range) * inv_sigma;
    out.j_frame_a.setZero();
    out.j_pose_a.setZero();
    out.j_frame_b.setZero();
    out.j_pose_b.setZero();
    out.curvature.setZero();
    return out;
  }
  out.residual = (rho + bias - range.range) * inv_sigma;
  if (!jacobians) return out;
  const Eigen::RowVector2d u = d.transpose() / rho * inv_sigma;
  out.j_frame_a << u, u * Perp(ca * la);
  out.j_pose_a << u * ca, u * ca * Perp(arm_a);
  out.j_frame_b << -u, -u * Perp(cb * lb);
  out.j_pose_b << -u * cb, -u * cb * Perp(arm_b);
  if (!second_order) return out;
  // Hessian of rho: J_d^T (I - n n^T) J_d / rho + sum_k n_k d^2 d_k, n = d /
  // rho, J_d the 2 x 12 Jacobian of d; d^2 q / dphi^2 = -C(phi) l,
  // d^2 q / dphi dp = S C(phi), d^2 q / dphi dtheta = d^2 q / dtheta^2 =
  // -C(phi) C(theta) antenna.
  const Eigen::Vector2d n = d / rho;
  Eigen::Matrix<double, 2, 12> jd;
  jd.block<2, 2>(0, 0).setIdentity();
  jd.col(2) = Perp(ca * la);
  jd.block<2, 2>(0, 3) = ca;
  jd.col(5) = ca * Perp(arm_a);
  jd.block<2, 2>(0, 6) = -Eigen::Matrix2d::Identity();
  jd.col(8) = -Perp(cb * lb);
  jd.block<2, 2>(0, 9) = -cb;
  jd.col(11) = -cb * Perp(arm_b);
  // I - n n^T = s s^T with s = S n (in the plane): an outer product.
  const Eigen::Matrix<double, 12, 1> v = jd.transpose() * Perp(n);
  Eigen::Matrix<double, 12, 12> h = (v / rho) * v.transpose();
  const Eigen::RowVector2d ns(n.y(), -n.x());  // n^T S
  auto add = [&](int o, double sign, const Eigen::Matrix2d& c,
                 const Eigen::Vector2d& l, const Eigen::Vector2d& arm) {
    h(o + 2, o + 2) -= sign * n.dot(c * l);
    const Eigen::RowVector2d v = sign * ns * c;
    h(o + 2, o + 3) += v(0);
    h(o + 3, o + 2) += v(0);
    h(o + 2, o + 4) += v(1);
    h(o + 4, o + 2) += v(1);
    const double w = -sign * n.dot(c * arm);
    h(o + 2, o + 5) += w;
    h(o + 5, o + 2) += w;
    h(o + 5, o + 5) += w;
  };
  add(0, 1.0, ca, la, arm_a);
  add(6, -1.0, cb, lb, arm_b);
  out.curvature = (out.residual * inv_sigma) * h;
  return out;
}

// e = [C(th_a)^T (p_b - p_a) - m_t; wrap(th_b - th_a - m_th)], r = S e;
// trig = (cos th_a, sin th_a).
void LinearizeOdometry(const OdometryTerm& term, const Pose2& a, const Pose2& b,
                       const Eigen::Vector2d& trig, Eigen::Vector3d* r,
                       Eigen::Matrix3d* ja, Eigen::Matrix3d* jb,
                       Eigen::Matrix<double, 6, 6>* curvature = nullptr) {
  const double c = trig(0), s = trig(1);
  const double dx = b.x - a.x, dy = b.y - a.y;
  Eigen::Vector3d e(c * dx + s * dy - term.increment.x,
                    -s * dx + c * dy - term.increment.y,
                    Wrap(b.theta - a.theta - term.increment.theta));
  *r = term.sqrt_information * e;
  if (ja == nullptr) return;
  Eigen::Matrix3d da;
  da << -c, -s, -s * dx + c * dy,  //
      s, -c, -c * dx - s * dy,     //
      0, 0, -1;
  Eigen::Matrix3d db;
  db << c, s, 0,  //
      -s, c, 0,   //
      0, 0, 1;
  *ja = term.sqrt_information * da;
  *jb = term.sqrt_information * db;
  if (curvature == nullptr) return;
  // sum_i w_i Hessian(e_i), w = S^T r; only the rotation C(th_a)^T has
  // second derivatives (in th_a, and th_a with the positions).
  const Eigen::Vector3d w = term.sqrt_information.transpose() * *r;
  Eigen::Matrix<double, 6, 6>& h = *curvature;
  h.setZero();
  h(2, 2) = w(0) * (-c * dx - s * dy) + w(1) * (s * dx - c * dy);
  const double h20 = w(0) * s + w(1) * c, h21 = -w(0) * c + w(1) * s;
  h(2, 0) = h(0, 2) = h20;
  h(2, 1) = h(1, 2) = h21;
  h(2, 3) = h(3, 2) = -h20;
  h(2, 4) = h(4, 2) = -h21;
}

class WarmSystem {
 public:
  WarmSystem(const TeamProblem& team, int reference,
             const std::vector<bool>& use_range,
             const std::vector<std::vector<double>>& node_times,
             const std::vector<std::vector<Eigen::Matrix3d>>* sqrt_information,
             const std::vector<int>& bias_of_range, int num_biases)
      : team_(team),
        reference_(reference),
        use_range_(use_range),
        bias_of_range_(bias_of_range) {
    layout_ = MakeLayout(team, reference, node_times, num_biases);
    const int m = static_cast<int>(team.robots.size());
    for (int r = 0; r < m; ++r) {
      const OdometryChain& chain = team.robots[r].odometry;
      for (size_t k = 1; k < chain.poses.size(); ++k) {
        OdometryTerm term;
        term.robot = r;
        term.k = static_cast<int>(k);
        term.increment = Between(chain.poses[k - 1], chain.poses[k]);
        if (sqrt_information != nullptr) {
          term.sqrt_information = (*sqrt_information)[r][k];
        } else if (!OdometrySqrtInformation(chain.increment_covariances[k - 1],
                                            &term.sqrt_information)
                        .ok()) {
          valid_ = false;
        }
        odometry_.push_back(term);
      }
    }
    BuildPattern();
  }

  bool valid() const { return valid_; }
  const Layout& layout() const { return layout_; }

  // Also writes, per odometry term, (cos, sin) of its first pose's heading
  // at s, which Linearize at the same state then reuses.
  double Cost(const WarmSolution& s, std::vector<Eigen::Vector2d>* trig) const {
    const std::vector<Eigen::Matrix2d> rotations = FrameRotations(s.frames);
    double cost = 0.0;
    for (size_t i = 0; i < team_.ranges.size(); ++i) {
      if (!use_range_[i]) continue;
      const double r = LinearizeRange(team_.ranges[i], s.frames, rotations,
                                      s.poses, Bias(s, i), false, false)
                           .residual;
      cost += 0.5 * r * r;
    }
    trig->resize(odometry_.size());
    for (size_t i = 0; i < odometry_.size(); ++i) {
      const OdometryTerm& t = odometry_[i];
      const Pose2& a = s.poses[t.robot][t.k - 1];
      (*trig)[i] = Eigen::Vector2d(std::cos(a.theta), std::sin(a.theta));
      Eigen::Vector3d r;
      LinearizeOdometry(t, a, s.poses[t.robot][t.k], (*trig)[i], &r, nullptr,
                        nullptr);
      cost += 0.5 * r.squaredNorm();
    }
    return cost;
  }

  // H = J^T J (upper triangle) and g = J^T r at s; with second_order the
  // ranges' second-order terms are added to H (Newton's Hessian of the range
  // terms). H's sparsity pattern is fixed (built in the constructor, the
  // same with and without the second-order terms): only its values are
  // written, at precomputed positions.
  // trig: as Cost wrote it at s.
  const Eigen::SparseMatrix<double>& Linearize(
      const WarmSolution& s, const std::vector<Eigen::Vector2d>& trig,
      bool second_order, Eigen::VectorXd* g) {
    double* v = h_.valuePtr();
    std::fill(v, v + h_.nonZeros(), 0.0);
    ComputeRotations(s.frames, &rotations_);
    g->setZero(layout_.num_columns);
    for (size_t i = 0; i < team_.ranges.size(); ++i) {
      if (!use_range_[i]) continue;
      const TeamRange& range = team_.ranges[i];
      const RangeLinearization lin = LinearizeRange(
          range, s.frames, rotations_, s.poses, Bias(s, i), true, second_order);
      const RangeSlots& slots = range_slots_[i];
      const Eigen::RowVector3d* jac[5] = {&lin.j_frame_a, &lin.j_pose_a,
                                          &lin.j_frame_b, &lin.j_pose_b,
                                          &lin.j_bias};
      for (int p = 0; p < 5; ++p) {
        if (slots.cols[p] < 0) continue;
        g->segment<3>(slots.cols[p]) += jac[p]->transpose() * lin.residual;
        for (int q = 0; q < 5; ++q) {
          if (slots.cols[q] < 0 || slots.cols[q] > slots.cols[p]) continue;
          Eigen::Matrix3d b = jac[p]->transpose() * *jac[q];
          // (the bias enters linearly: no second-order term with it)
          if (second_order && p < 4 && q < 4) {
            b += lin.curvature.block<3, 3>(3 * p, 3 * q);
          }
          AddBlock(slots.start[p][q], slots.cols[p] == slots.cols[q], b, v);
        }
      }
    }
    for (size_t i = 0; i < odometry_.size(); ++i) {
      const OdometryTerm& t = odometry_[i];
      const OdometrySlots& slots = odometry_slots_[i];
      Eigen::Vector3d r;
      Eigen::Matrix3d ja, jb;
      Eigen::Matrix<double, 6, 6> curvature;
      LinearizeOdometry(t, s.poses[t.robot][t.k - 1], s.poses[t.robot][t.k],
                        trig[i], &r, &ja, &jb,
                        second_order ? &curvature : nullptr);
      if (!second_order) curvature.setZero();
      const int ca = layout_.node_column[t.robot][t.k - 1];
      const int cb = layout_.node_column[t.robot][t.k];
      if (ca >= 0) {
        g->segment<3>(ca) += ja.transpose() * r;
        AddBlock(slots.aa, true,
                 ja.transpose() * ja + curvature.block<3, 3>(0, 0), v);
      }
      g->segment<3>(cb) += jb.transpose() * r;
      AddBlock(slots.bb, true,
               jb.transpose() * jb + curvature.block<3, 3>(3, 3), v);
      if (ca >= 0) {
        if (cb > ca) {
          AddBlock(slots.ab, false,
                   jb.transpose() * ja + curvature.block<3, 3>(3, 0), v);
        } else {
          AddBlock(slots.ab, false,
                   ja.transpose() * jb + curvature.block<3, 3>(0, 3), v);
        }
      }
    }
    // The bias blocks' padding columns.
    for (const Slot& slot : bias_slots_) {
      v[slot.start[1] + 1] += 1.0;
      v[slot.start[2] + 2] += 1.0;
    }
    return h_;
  }

 private:
  // Where block (row, col), row >= col, of the lower triangle is stored:
  // as the upper triangle (the natural-ordering factorization then uses the
  // matrix without a copy), column row + i holds rows col + j (j <= i when
  // row == col) at valuePtr()[start[i] + j].
  struct Slot {
    int start[3] = {0, 0, 0};
  };
  struct RangeSlots {
    // frame a, pose a, frame b, pose b, bias
    int cols[5] = {-1, -1, -1, -1, -1};
    Slot start[5][5];  // [p][q] with cols[q] <= cols[p]
  };

  double Bias(const WarmSolution& s, size_t i) const {
    if (bias_of_range_.empty() || bias_of_range_[i] < 0) return 0.0;
    return s.biases[bias_of_range_[i]];
  }
  struct OdometrySlots {
    Slot aa, bb, ab;  // ab: the off-diagonal block
  };

  static void ComputeRotations(const std::vector<Pose2>& frames,
                               std::vector<Eigen::Matrix2d>* r) {
    r->resize(frames.size());
    for (size_t i = 0; i < frames.size(); ++i) (*r)[i] = frames[i].rotation();
  }

  static void AddBlock(const Slot& slot, bool diagonal,
                       const Eigen::Matrix3d& b, double* v) {
    for (int i = 0; i < 3; ++i) {
      const int n = diagonal ? i + 1 : 3;
      for (int j = 0; j < n; ++j) v[slot.start[i] + j] += b(i, j);
    }
  }

  // The pattern of H: every block that a range or odometry term touches,
  // then each term's slots in it.
  void BuildPattern() {
    // The blocks (row, col <= row) in 3-column units, by block row.
    std::vector<std::vector<int>> blocks(layout_.num_columns / 3);
    for (std::vector<int>& b : blocks) b.reserve(8);
    auto pattern = [&](int row, int col) {
      blocks[row / 3].push_back(col / 3);
    };
    range_slots_.assign(team_.ranges.size(), RangeSlots());
    for (size_t i = 0; i < team_.ranges.size(); ++i) {
      if (!use_range_[i]) continue;
      const TeamRange& range = team_.ranges[i];
      RangeSlots& slots = range_slots_[i];
      slots.cols[0] = layout_.frame_column[range.robot_a];
      slots.cols[1] = layout_.node_column[range.robot_a][range.node_a];
      slots.cols[2] = layout_.frame_column[range.robot_b];
      slots.cols[3] = layout_.node_column[range.robot_b][range.node_b];
      if (!bias_of_range_.empty() && bias_of_range_[i] >= 0) {
        slots.cols[4] = layout_.bias_column[bias_of_range_[i]];
      }
      for (int p = 0; p < 5; ++p) {
        for (int q = 0; q < 5; ++q) {
          if (slots.cols[p] < 0 || slots.cols[q] < 0 ||
              slots.cols[q] > slots.cols[p]) {
            continue;
          }
          pattern(slots.cols[p], slots.cols[q]);
        }
      }
    }
    odometry_slots_.assign(odometry_.size(), OdometrySlots());
    for (const OdometryTerm& t : odometry_) {
      const int ca = layout_.node_column[t.robot][t.k - 1];
      const int cb = layout_.node_column[t.robot][t.k];
      if (ca >= 0) pattern(ca, ca);
      pattern(cb, cb);
      if (ca >= 0) pattern(std::max(ca, cb), std::min(ca, cb));
    }
    // Column row + i of the upper triangle: rows col .. col + 2 of each
    // block, and row .. row + i of the diagonal block.
    int nnz = 0;
    for (std::vector<int>& b : blocks) {
      std::sort(b.begin(), b.end());
      b.erase(std::unique(b.begin(), b.end()), b.end());
      nnz += 3 * (3 * static_cast<int>(b.size()));
    }
    h_.resize(layout_.num_columns, layout_.num_columns);
    h_.resizeNonZeros(nnz);
    int* outer = h_.outerIndexPtr();
    int* inner = h_.innerIndexPtr();
    int at = 0;
    for (size_t p = 0; p < blocks.size(); ++p) {
      for (int i = 0; i < 3; ++i) {
        outer[3 * p + i] = at;
        for (int q : blocks[p]) {
          const int n = q == static_cast<int>(p) ? i + 1 : 3;
          for (int j = 0; j < n; ++j) inner[at++] = 3 * q + j;
        }
      }
    }
    outer[layout_.num_columns] = at;
    h_.resizeNonZeros(at);
    std::fill(h_.valuePtr(), h_.valuePtr() + at, 0.0);
    auto slot = [&](int row, int col) {
      Slot out;
      // Block col / 3 is the b-th of its block row: 3 b entries before it
      // in each of the row's columns (the diagonal block is the last).
      const std::vector<int>& row_blocks = blocks[row / 3];
      const auto at =
          std::lower_bound(row_blocks.begin(), row_blocks.end(), col / 3);
      CHECK(at != row_blocks.end() && *at == col / 3);
      const int b = static_cast<int>(at - row_blocks.begin());
      for (int i = 0; i < 3; ++i) {
        out.start[i] = h_.outerIndexPtr()[row + i] + 3 * b;
        CHECK_EQ(h_.innerIndexPtr()[out.start[i]], col);
      }
      return out;
    };
    for (size_t i = 0; i < team_.ranges.size(); ++i) {
      if (!use_range_[i]) continue;
      RangeSlots& slots = range_slots_[i];
      for (int p = 0; p < 5; ++p) {
        for (int q = 0; q < 5; ++q) {
          if (slots.cols[p] < 0 || slots.cols[q] < 0 ||
              slots.cols[q] > slots.cols[p]) {
            continue;
          }
          slots.start[p][q] = slot(slots.cols[p], slots.cols[q]);
        }
      }
    }
    for (size_t i = 0; i < odometry_.size(); ++i) {
      const OdometryTerm& t = odometry_[i];
      const int ca = layout_.node_column[t.robot][t.k - 1];
      const int cb = layout_.node_column[t.robot][t.k];
      OdometrySlots& slots = odometry_slots_[i];
      if (ca >= 0) slots.aa = slot(ca, ca);
      slots.bb = slot(cb, cb);
      if (ca >= 0) slots.ab = slot(std::max(ca, cb), std::min(ca, cb));
    }
    bias_slots_.clear();
    for (int c : layout_.bias_column) bias_slots_.push_back(slot(c, c));
  }

  const TeamProblem& team_;
  int reference_;
  const std::vector<bool>& use_range_;
  const std::vector<int>& bias_of_range_;
  Layout layout_;
  std::vector<Slot> bias_slots_;  // each bias block's diagonal block
  std::vector<OdometryTerm> odometry_;
  std::vector<RangeSlots> range_slots_;
  std::vector<OdometrySlots> odometry_slots_;
  Eigen::SparseMatrix<double> h_;
  std::vector<Eigen::Matrix2d> rotations_;
  bool valid_ = true;
};

// Cholesky H = L L^T in the envelope (profile) of H: row i of L is stored
// densely from H's first nonzero column in row i, f(i), to the diagonal (no
// fill outside the envelope). In the time order the node rows' envelopes are
// a band of about 3M columns and the frames' rows (last) are full, so this
// does what a sparse Cholesky does, with dense inner loops.
class EnvelopeCholesky {
 public:
  // h: the upper triangle in CSC, i.e. column c holds row c of the lower
  // triangle.
  void Analyze(const Eigen::SparseMatrix<double>& h) {
    n_ = static_cast<int>(h.cols());
    first_.resize(n_);
    offset_.resize(n_ + 1);
    offset_[0] = 0;
    for (int c = 0; c < n_; ++c) {
      const int begin = h.outerIndexPtr()[c], end = h.outerIndexPtr()[c + 1];
      first_[c] = begin < end ? std::min(c, h.innerIndexPtr()[begin]) : c;
      offset_[c + 1] = offset_[c] + (c - first_[c] + 1);
    }
    l_.resize(offset_[n_]);
  }

  // False when H is not positive definite (a pivot <= 0, as Eigen's
  // SimplicialLLT reports NumericalIssue).
  bool Factorize(const Eigen::SparseMatrix<double>& h) {
    std::fill(l_.begin(), l_.end(), 0.0);
    for (int c = 0; c < n_; ++c) {
      double* row = Row(c);
      for (int p = h.outerIndexPtr()[c]; p < h.outerIndexPtr()[c + 1]; ++p) {
        row[h.innerIndexPtr()[p]] = h.valuePtr()[p];
      }
    }
    for (int i = 0; i < n_; ++i) {
      double* li = Row(i);
      const int fi = first_[i];
      for (int j = fi; j < i; ++j) {
        const double* lj = Row(j);
        double sum = li[j];
        for (int k = std::max(fi, first_[j]); k < j; ++k) sum -= li[k] * lj[k];
        li[j] = sum / lj[j];
      }
      double d = li[i];
      for (int k = fi; k < i; ++k) d -= li[k] * li[k];
      if (d <= 0.0) return false;
      li[i] = std::sqrt(d);
    }
    return true;
  }

  // Rows and columns start.. of L, dense (zero outside the envelope).
  Eigen::MatrixXd TrailingBlock(int start) const {
    const int n = n_ - start;
    Eigen::MatrixXd l = Eigen::MatrixXd::Zero(n, n);
    for (int i = start; i < n_; ++i) {
      const double* li = Row(i);
      for (int j = std::max(start, first_[i]); j <= i; ++j) {
        l(i - start, j - start) = li[j];
      }
    }
    return l;
  }

  // b := H^-1 b.
  void SolveInPlace(double* b) const {
    for (int i = 0; i < n_; ++i) {
      const double* li = Row(i);
      double sum = b[i];
      for (int k = first_[i]; k < i; ++k) sum -= li[k] * b[k];
      b[i] = sum / li[i];
    }
    for (int i = n_ - 1; i >= 0; --i) {
      const double* li = Row(i);
      b[i] /= li[i];
      const double x = b[i];
      for (int k = first_[i]; k < i; ++k) b[k] -= li[k] * x;
    }
  }

 private:
  // Row i, indexed by column (valid from first_[i] to i).
  double* Row(int i) { return l_.data() + offset_[i] - first_[i]; }
  const double* Row(int i) const { return l_.data() + offset_[i] - first_[i]; }

  int n_ = 0;
  std::vector<int> first_, offset_;
  std::vector<double> l_;
};

void ApplyStep(const Layout& layout, const Eigen::VectorXd& step, double scale,
               WarmSolution* s) {
  auto add = [&](int col, Pose2* p) {
    if (col < 0) return;
    p->x += scale * step(col);
    p->y += scale * step(col + 1);
    p->theta = Wrap(p->theta + scale * step(col + 2));
  };
  for (size_t r = 0; r < s->poses.size(); ++r) {
    add(layout.frame_column[r], &s->frames[r]);
    for (size_t k = 0; k < s->poses[r].size(); ++k) {
      add(layout.node_column[r][k], &s->poses[r][k]);
    }
  }
  for (size_t b = 0; b < layout.bias_column.size(); ++b) {
    s->biases[b] += scale * step(layout.bias_column[b]);
  }
}

}  // namespace

double WarmRangeResidual(const TeamRange& range,
                         const std::vector<Pose2>& frames,
                         const std::vector<std::vector<Pose2>>& poses,
                         double bias) {
  return LinearizeRange(range, frames, FrameRotations(frames), poses, bias,
                        false, false)
      .residual;
}

Status SolveWarm(
    const TeamProblem& team, int reference, const std::vector<bool>& use_range,
    const std::vector<std::vector<double>>& node_times, int max_iterations,
    double tolerance, WarmSolution* s,
    const std::vector<std::vector<Eigen::Matrix3d>>* sqrt_information) {
  if (!s->bias_of_range.empty() &&
      s->bias_of_range.size() != team.ranges.size()) {
    return Status::InvalidArgument(
        "warm path: bias_of_range has " +
        std::to_string(s->bias_of_range.size()) + " entries for " +
        std::to_string(team.ranges.size()) + " ranges");
  }
  const int num_biases =
      s->bias_of_range.empty() ? 0 : static_cast<int>(s->biases.size());
  WarmSystem system(team, reference, use_range, node_times, sqrt_information,
                    s->bias_of_range, num_biases);
  if (!system.valid()) {
    return Status::SolverFailure(
        "warm path: an odometry increment covariance is not SPD");
  }
  const Layout& layout = system.layout();
  EnvelopeCholesky llt;
  Eigen::VectorXd g;
  s->iterations = 0;
  s->converged = false;
  s->has_covariance = false;
  // (cos, sin) of the odometry terms' headings at *s and at the trial.
  std::vector<Eigen::Vector2d> trig, trial_trig;
  double cost = system.Cost(*s, &trig);
  bool analyzed = false;
  for (int it = 0; it < max_iterations; ++it) {
    // Newton on the range terms (quadratic convergence near the minimum);
    // Gauss-Newton when that Hessian is not positive definite.
    const Eigen::SparseMatrix<double>* h =
        &system.Linearize(*s, trig, true, &g);
    if (!analyzed) {
      llt.Analyze(*h);
      analyzed = true;
    }
    bool factorized = llt.Factorize(*h);
    if (!factorized) {
      h = &system.Linearize(*s, trig, false, &g);
      factorized = llt.Factorize(*h);
    }
    if (!factorized) {
      return Status::SolverFailure(
          "warm path: the normal equations are singular (some frame or pose "
          "is not determined)");
    }
    Eigen::VectorXd step = -g;
    llt.SolveInPlace(step.data());
    if (!step.allFinite()) {
      return Status::SolverFailure("warm path: the step is not finite");
    }
    ++s->iterations;
    // Step halving keeps the cost from rising far from the minimum.
    double scale = 1.0;
    WarmSolution trial = *s;
    double trial_cost = 0.0;
    for (int halving = 0; halving < 6; ++halving, scale *= 0.5) {
      trial.frames = s->frames;
      trial.poses = s->poses;
      trial.biases = s->biases;
      ApplyStep(layout, step, scale, &trial);
      trial_cost = system.Cost(trial, &trial_trig);
      if (trial_cost <= cost * (1.0 + 1e-12) + 1e-12) break;
    }
    const bool decreased = trial_cost <= cost * (1.0 + 1e-12) + 1e-12;
    if (decreased) {
      s->frames = std::move(trial.frames);
      s->poses = std::move(trial.poses);
      s->biases = std::move(trial.biases);
      cost = trial_cost;
      trig.swap(trial_trig);
    }
    // The step's length in standard deviations: sqrt(step^T H step), with
    // H step = -g. Once below kNewtonSwitch the remaining error is about its
    // square: the Gauss-Newton factorization below, which the covariance
    // needs anyway, takes the last step.
    const double sigmas = std::sqrt(std::max(0.0, -g.dot(step)));
    if (!decreased || scale * sigmas < std::min(kNewtonSwitch, tolerance)) {
      break;
    }
  }
  // The frames' marginal covariance: the frame rows of (J^T J)^-1 (as
  // ceres::Covariance), here at the last iterate, and a last Gauss-Newton
  // step from it (converged when that step is below `tolerance`; the
  // covariance at the point it leaves differs to second order).
  const Eigen::SparseMatrix<double>& h = system.Linearize(*s, trig, false, &g);
  if (!analyzed) llt.Analyze(h);
  if (!llt.Factorize(h)) {
    return Status::SolverFailure(
        "warm path: the normal equations are singular at the optimum");
  }
  {
    Eigen::VectorXd step = -g;
    llt.SolveInPlace(step.data());
    const double sigmas = std::sqrt(std::max(0.0, -g.dot(step)));
    if (step.allFinite() && sigmas < 1.0) {
      WarmSolution trial = *s;
      ApplyStep(layout, step, 1.0, &trial);
      const double trial_cost = system.Cost(trial, &trial_trig);
      if (trial_cost <= cost) {
        s->frames = std::move(trial.frames);
        s->poses = std::move(trial.poses);
        s->biases = std::move(trial.biases);
        cost = trial_cost;
      }
    }
    s->converged = step.allFinite() && sigmas < tolerance;
  }
  s->cost = cost;
  const int m = static_cast<int>(team.robots.size());
  // The frames and biases are the last variables: their block of H^-1 is
  // the inverse of their Schur complement, L22 L22^T with L22 the factor's
  // trailing block, i.e. L22^-T L22^-1 (no solve over the whole window).
  const int nf = layout.num_columns - layout.first_frame_column;
  const Eigen::MatrixXd l22 = llt.TrailingBlock(layout.first_frame_column);
  const Eigen::MatrixXd l22_inverse = l22.triangularView<Eigen::Lower>().solve(
      Eigen::MatrixXd::Identity(nf, nf));
  const Eigen::MatrixXd frames = l22_inverse.transpose() * l22_inverse;
  s->frame_covariance.setZero(3 * m, 3 * m);
  for (int a = 0; a < m; ++a) {
    for (int b = 0; b < m; ++b) {
      const int ca = layout.frame_column[a], cb = layout.frame_column[b];
      if (ca < 0 || cb < 0) continue;
      s->frame_covariance.block<3, 3>(3 * a, 3 * b) = frames.block<3, 3>(
          ca - layout.first_frame_column, cb - layout.first_frame_column);
    }
  }
  s->frame_covariance =
      0.5 * (s->frame_covariance + s->frame_covariance.transpose());
  s->bias_variances.assign(layout.bias_column.size(), 0.0);
  for (size_t b = 0; b < layout.bias_column.size(); ++b) {
    const int c = layout.bias_column[b] - layout.first_frame_column;
    s->bias_variances[b] = frames(c, c);
  }
  s->has_covariance = s->frame_covariance.allFinite();
  return Status::Ok();
}

}  // namespace internal
}  // namespace rangepose
