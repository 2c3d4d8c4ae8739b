// The estimation pipeline, checked against references written here:
//  - noise-free input (with and without odometry) gives the truth with ~zero
//    cost;
//  - the 3 x 3 covariance is symmetric positive definite and equals the
//    marginal of (J^T J)^-1, J the finite-difference Jacobian of the
//    whitened residuals (ranges, and odometry increments when given), and
//    with noisy odometry the estimate is a stationary point of the joint
//    maximum-likelihood cost;
//  - covariance consistency (NEES) in the seed paper's setting (Sec. V);
//  - unobservable input gets a failure status, never a confident covariance;
//  - every EstimatorOptions knob does what its comment says.
// The global optimality of the refined pose (cost (5) against a brute-force
// search) is in estimator_wls_optimum_test.cc.
#include "rangepose/solvers/estimator.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <utility>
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

// ---------------------------------------------------------------------------
// Independent model of the estimator's cost: whitened residuals.

Eigen::MatrixXd InverseCholesky(const Eigen::MatrixXd& covariance) {
  const Eigen::MatrixXd L = covariance.llt().matrixL();
  return L.triangularView<Eigen::Lower>().solve(
      Eigen::MatrixXd::Identity(covariance.rows(), covariance.cols()));
}

// (5): r = L^-1 e with e_i = |p + C v_i - u_i| - z_i; L^-1 = diag(1/sigma_i)
// without a range covariance.
class RangeModel {
 public:
  explicit RangeModel(const EstimationProblem& problem)
      : ms_(problem.measurements) {
    const int n = static_cast<int>(ms_.size());
    if (problem.range_covariance.has_value()) {
      linv_ = InverseCholesky(*problem.range_covariance);
    } else {
      linv_ = Eigen::MatrixXd::Zero(n, n);
      for (int i = 0; i < n; ++i) linv_(i, i) = 1.0 / ms_[i].sigma;
    }
  }
  int size() const { return static_cast<int>(ms_.size()); }

  // With the robots' positions given (a_i for robot 1, b_i for robot 2).
  Eigen::VectorXd Residuals(const Pose2& pose,
                            const std::vector<Eigen::Vector2d>& a,
                            const std::vector<Eigen::Vector2d>& b) const {
    Eigen::VectorXd e(size());
    for (int i = 0; i < size(); ++i) {
      e(i) = (pose.Transform(b[i]) - a[i]).norm() - ms_[i].range;
    }
    return linv_ * e;
  }
  Eigen::VectorXd Residuals(const Pose2& pose) const {
    std::vector<Eigen::Vector2d> a, b;
    for (const RangeMeasurement& m : ms_) {
      a.push_back(m.u);
      b.push_back(m.v);
    }
    return Residuals(pose, a, b);
  }
  double Cost(const Pose2& pose) const {
    return 0.5 * Residuals(pose).squaredNorm();
  }

 private:
  std::vector<RangeMeasurement> ms_;
  Eigen::MatrixXd linv_;
};

// The joint problem with odometry: parameters x = [relative pose (3),
// robot-1 poses 1..N-1 (3 each), robot-2 poses 1..N-1 (3 each)] (the first
// poses are fixed), residuals = [ranges (N), robot-1 increments, robot-2
// increments (3 each)], each increment residual S (a^-1 b - m), angle
// wrapped, S^T S = Q^-1, m the measured increment.
class JointModel {
 public:
  explicit JointModel(const EstimationProblem& problem)
      : problem_(problem), ranges_(problem) {
    const OdometryData& odo = *problem.odometry;
    n_ = static_cast<int>(problem.measurements.size());
    for (int k = 1; k < n_; ++k) {
      m1_.push_back(
          odo.chains[0].poses[k - 1].Inverse().Compose(odo.chains[0].poses[k]));
      m2_.push_back(
          odo.chains[1].poses[k - 1].Inverse().Compose(odo.chains[1].poses[k]));
      s1_.push_back(
          InverseCholesky(odo.chains[0].increment_covariances[k - 1]));
      s2_.push_back(
          InverseCholesky(odo.chains[1].increment_covariances[k - 1]));
    }
  }
  int num_parameters() const { return 3 + 6 * (n_ - 1); }
  int num_residuals() const { return n_ + 6 * (n_ - 1); }

  // x at the relative pose `pose` with the robots' poses at the odometry.
  Eigen::VectorXd Initial(const Pose2& pose) const {
    Eigen::VectorXd x(num_parameters());
    x.head<3>() << pose.x, pose.y, pose.theta;
    for (int k = 1; k < n_; ++k) {
      const Pose2& p1 = problem_.odometry->chains[0].poses[k];
      const Pose2& p2 = problem_.odometry->chains[1].poses[k];
      x.segment<3>(3 * k) << p1.x, p1.y, p1.theta;
      x.segment<3>(3 * (n_ - 1) + 3 * k) << p2.x, p2.y, p2.theta;
    }
    return x;
  }

  Pose2 RobotPose(const Eigen::VectorXd& x, int robot, int k) const {
    if (k == 0) {
      return robot == 1 ? problem_.odometry->chains[0].poses[0]
                        : problem_.odometry->chains[1].poses[0];
    }
    const int at = 3 * k + (robot == 1 ? 0 : 3 * (n_ - 1));
    return Pose2{x(at), x(at + 1), x(at + 2)};
  }

  Eigen::VectorXd Residuals(const Eigen::VectorXd& x) const {
    Eigen::VectorXd r(num_residuals());
    std::vector<Eigen::Vector2d> a(n_), b(n_);
    for (int k = 0; k < n_; ++k) {
      a[k] = RobotPose(x, 1, k).translation();
      b[k] = RobotPose(x, 2, k).translation();
    }
    r.head(n_) = ranges_.Residuals(Pose2{x(0), x(1), x(2)}, a, b);
    for (int robot = 1; robot <= 2; ++robot) {
      for (int k = 1; k < n_; ++k) {
        const Pose2 pa = RobotPose(x, robot, k - 1);
        const Pose2 pb = RobotPose(x, robot, k);
        const Pose2& m = robot == 1 ? m1_[k - 1] : m2_[k - 1];
        const Eigen::Vector2d dp =
            pa.rotation().transpose() * (pb.translation() - pa.translation());
        const Eigen::Vector3d e(dp.x() - m.x, dp.y() - m.y,
                                WrapAngle(pb.theta - pa.theta - m.theta));
        const Eigen::Matrix3d& S = robot == 1 ? s1_[k - 1] : s2_[k - 1];
        r.segment<3>(n_ + 3 * (k - 1) + (robot == 1 ? 0 : 3 * (n_ - 1))) =
            S * e;
      }
    }
    return r;
  }

 private:
  const EstimationProblem& problem_;
  RangeModel ranges_;
  int n_ = 0;
  std::vector<Pose2> m1_, m2_;
  std::vector<Eigen::Matrix3d> s1_, s2_;
};

// Central-difference Jacobian of f at x (step h per parameter).
template <typename F>
Eigen::MatrixXd NumericJacobian(const F& f, const Eigen::VectorXd& x,
                                double h) {
  const Eigen::VectorXd f0 = f(x);
  Eigen::MatrixXd J(f0.size(), x.size());
  for (int j = 0; j < x.size(); ++j) {
    Eigen::VectorXd xp = x, xm = x;
    xp(j) += h;
    xm(j) -= h;
    J.col(j) = (f(xp) - f(xm)) / (2.0 * h);
  }
  return J;
}

// (J^T J)^-1, top-left 3 x 3 (the marginal covariance of the first three
// parameters).
Eigen::Matrix3d MarginalCovariance(const Eigen::MatrixXd& J) {
  const Eigen::MatrixXd H = J.transpose() * J;
  const Eigen::MatrixXd cov =
      H.ldlt().solve(Eigen::MatrixXd::Identity(H.rows(), H.cols()));
  return cov.topLeftCorner<3, 3>();
}

// Covariance of the relative pose without odometry, from the range
// residuals' finite-difference Jacobian at `pose`.
Eigen::Matrix3d ReferenceCovariance(const EstimationProblem& problem,
                                    const Pose2& pose) {
  const RangeModel model(problem);
  auto f = [&](const Eigen::VectorXd& x) {
    return model.Residuals(Pose2{x(0), x(1), x(2)});
  };
  return MarginalCovariance(
      NumericJacobian(f, Eigen::Vector3d(pose.x, pose.y, pose.theta), 1e-6));
}

double RelativeDifference(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return (a - b).norm() / b.norm();
}

bool IsSymmetricPositiveDefinite(const Eigen::Matrix3d& c) {
  if (!c.allFinite()) return false;
  if ((c - c.transpose()).cwiseAbs().maxCoeff() >
      1e-12 * c.cwiseAbs().maxCoeff())
    return false;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(c);
  return eig.eigenvalues()(0) > 0.0;
}

double Nees(const Pose2& pose, const Eigen::Matrix3d& covariance,
            const Pose2& truth) {
  const Eigen::Vector3d e(pose.x - truth.x, pose.y - truth.y,
                          WrapAngle(pose.theta - truth.theta));
  return e.dot(covariance.ldlt().solve(e));
}

double Nees(const EstimateResult& r, const Pose2& truth) {
  return Nees(r.pose, r.covariance, truth);
}

// Ok, or ambiguous with the answer listed first among the minima.
bool HasPose(const EstimateResult& r) {
  return r.status.ok() || r.status.code() == StatusCode::kAmbiguous;
}

EstimationProblem ProblemOf(const Instance& inst) {
  EstimationProblem problem;
  problem.measurements = inst.measurements;
  if (inst.full_covariance) {
    problem.range_covariance = inst.range_covariance;
  }
  return problem;
}

std::vector<std::string> StageNames(const EstimateResult& r) {
  std::vector<std::string> names;
  for (const EstimateStage& s : r.stages) names.push_back(s.name);
  return names;
}

// The stages after outlier rejection (which runs from 8 ranges).
std::vector<std::string> PipelineStages(const EstimateResult& r) {
  std::vector<std::string> names = StageNames(r);
  if (!names.empty() && names.front() == "outlier_rejection") {
    names.erase(names.begin());
  }
  return names;
}

// ---------------------------------------------------------------------------
// Odometry instances: each robot's true poses are its true positions with
// random headings; the odometry increments get N(0, Q_k) noise on their
// (x, y, theta) components (Q_k random SPD, correlated) and are integrated
// from the exact first pose. u_i, v_i are the odometry positions; the ranges
// use the true ones.

Eigen::Matrix3d RandomIncrementCovariance(std::mt19937_64& rng, double sigma_xy,
                                          double sigma_theta) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::Matrix3d B;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) B(i, j) = normal(rng);
  }
  Eigen::Matrix3d K = B * B.transpose() / 3.0 + Eigen::Matrix3d::Identity();
  const Eigen::Vector3d d = K.diagonal().cwiseSqrt().cwiseInverse();
  K = d.asDiagonal() * K * d.asDiagonal();
  const Eigen::Vector3d s(sigma_xy, sigma_xy, sigma_theta);
  const Eigen::Matrix3d Q = s.asDiagonal() * K * s.asDiagonal();
  return 0.5 * (Q + Q.transpose());
}

struct OdometryInstance {
  EstimationProblem problem;
  Pose2 truth;
};

OdometryInstance MakeOdometryInstance(const InstanceOptions& options,
                                      uint64_t seed, double sigma_xy,
                                      double sigma_theta, bool odometry_noise) {
  const Instance inst = GenerateInstance(options, seed);
  std::mt19937_64 rng(seed ^ 0x5eed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> heading(-M_PI, M_PI);
  const int n = static_cast<int>(inst.measurements.size());
  OdometryInstance out;
  out.truth = inst.truth;
  out.problem = ProblemOf(inst);
  OdometryData& odo = out.problem.odometry.emplace();
  for (int robot = 1; robot <= 2; ++robot) {
    std::vector<Pose2> truth(n), measured(n);
    std::vector<Eigen::Matrix3d> covariances;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d p =
          robot == 1 ? inst.measurements[i].u : inst.measurements[i].v;
      truth[i] = Pose2{p.x(), p.y(), heading(rng)};
    }
    measured[0] = truth[0];
    for (int k = 1; k < n; ++k) {
      const Eigen::Matrix3d Q =
          RandomIncrementCovariance(rng, sigma_xy, sigma_theta);
      covariances.push_back(Q);
      Pose2 d = truth[k - 1].Inverse().Compose(truth[k]);
      if (odometry_noise) {
        const Eigen::Vector3d g = testing::DrawVector3(normal, rng);
        const Eigen::Vector3d noise = Q.llt().matrixL() * g;
        d.x += noise(0);
        d.y += noise(1);
        d.theta += noise(2);
      }
      measured[k] = measured[k - 1].Compose(d);
    }
    for (int i = 0; i < n; ++i) {
      RangeMeasurement& m = out.problem.measurements[i];
      (robot == 1 ? m.u : m.v) = measured[i].translation();
    }
    (robot == 1 ? odo.chains[0].poses : odo.chains[1].poses) = measured;
    (robot == 1 ? odo.chains[0].increment_covariances
                : odo.chains[1].increment_covariances) = covariances;
  }
  return out;
}

// ---------------------------------------------------------------------------
// Noise-free input.

TEST(EstimatorTest, NoiseFreeRecoversTruthWithZeroCost) {
  for (int seed = 0; seed < 60; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 4 + seed % 7;
    opt.sigma = 0.05;
    opt.sigma_spread = seed % 2 ? 3.0 : 1.0;
    opt.add_noise = false;
    opt.full_covariance = seed % 3 == 1;
    opt.geometry = seed % 4 == 3 ? Geometry::kWide : Geometry::kRandomWalk;
    opt.attach_frames_at_first = seed % 5 != 4;
    const Instance inst = GenerateInstance(opt, 100 + seed);
    const EstimateResult r = Estimate(ProblemOf(inst));
    // A second minimum can sit close in cost to the zero-cost truth: then
    // the truth is the answer, listed first.
    ASSERT_TRUE(HasPose(r))
        << "seed " << 100 + seed << ": " << r.status.ToString();
    ASSERT_FALSE(r.minima.empty());
    EXPECT_EQ(r.minima[0].pose.x, r.pose.x);
    const double scale = testing::SceneScale(inst.measurements);
    EXPECT_LT(PositionError(r.pose, inst.truth) / scale, 1e-8)
        << "seed " << 100 + seed;
    EXPECT_LT(HeadingError(r.pose, inst.truth), 1e-8) << "seed " << 100 + seed;
    EXPECT_LT(r.cost, 1e-16) << "seed " << 100 + seed;
    // Outlier rejection runs from 8 independent ranges, and finds none here.
    const bool rejection = opt.num_measurements >= 8 && !inst.full_covariance;
    EXPECT_EQ(StageNames(r),
              rejection ? (std::vector<std::string>{"outlier_rejection",
                                                    "sdwls", "refine"})
                        : (std::vector<std::string>{"sdwls", "refine"}));
    EXPECT_TRUE(r.outliers.empty());
    ASSERT_TRUE(r.has_covariance);
    EXPECT_TRUE(IsSymmetricPositiveDefinite(r.covariance)) << r.covariance;
    EXPECT_LT(RelativeDifference(r.covariance,
                                 ReferenceCovariance(ProblemOf(inst), r.pose)),
              1e-6)
        << "seed " << 100 + seed;
    EXPECT_GT(r.pose.theta, -M_PI);
    EXPECT_LE(r.pose.theta, M_PI);
  }
}

TEST(EstimatorTest, NoiseFreeWithOdometryRecoversTruthAndMarginalCovariance) {
  for (int seed = 0; seed < 40; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 4 + seed % 5;
    opt.sigma = 0.05;
    opt.add_noise = false;
    opt.full_covariance = seed % 2 == 1;
    const OdometryInstance oi =
        MakeOdometryInstance(opt, 2000 + seed, 0.05, 0.02, false);
    const EstimateResult r = Estimate(oi.problem);
    ASSERT_TRUE(HasPose(r))
        << "seed " << 2000 + seed << ": " << r.status.ToString();
    EXPECT_LT(PositionError(r.pose, oi.truth), 1e-7) << "seed " << 2000 + seed;
    EXPECT_LT(HeadingError(r.pose, oi.truth), 1e-7) << "seed " << 2000 + seed;
    EXPECT_LT(r.cost, 1e-14) << "seed " << 2000 + seed;
    std::vector<std::string> stages = {"sdwls", "sdwls_relinearized", "refine"};
    if (opt.num_measurements >= 8 && !opt.full_covariance) {  // runs
      stages.insert(stages.begin(), "outlier_rejection");
    }
    EXPECT_EQ(StageNames(r), stages);
    EXPECT_TRUE(r.outliers.empty());
    ASSERT_TRUE(r.has_covariance);
    EXPECT_TRUE(IsSymmetricPositiveDefinite(r.covariance)) << r.covariance;
    // At the truth every residual is zero: the marginal of (J^T J)^-1 over
    // the relative pose and all free robot poses.
    const JointModel model(oi.problem);
    const Eigen::MatrixXd J = NumericJacobian(
        [&](const Eigen::VectorXd& x) { return model.Residuals(x); },
        model.Initial(oi.truth), 1e-6);
    const Eigen::Matrix3d reference = MarginalCovariance(J);
    EXPECT_LT(RelativeDifference(r.covariance, reference), 1e-5)
        << "seed " << 2000 + seed << "\nEstimate:\n"
        << r.covariance << "\nreference:\n"
        << reference;
    // Odometry uncertainty can only widen the covariance of the ranges-only
    // problem (same positions, no odometry).
    EstimationProblem ranges_only = oi.problem;
    ranges_only.odometry.reset();
    const Eigen::Matrix3d fixed = ReferenceCovariance(ranges_only, oi.truth);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(r.covariance - fixed);
    EXPECT_GT(eig.eigenvalues()(0), -1e-9 * fixed.norm());
  }
}

// ---------------------------------------------------------------------------
// Covariance.

TEST(EstimatorTest, CovarianceMatchesFiniteDifferenceInformation) {
  double worst = 0.0;
  int count = 0;
  for (int seed = 0; seed < 200; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 4 + seed % 12;
    opt.sigma = 0.01 + 0.02 * (seed % 5);
    opt.sigma_spread = seed % 2 ? 3.0 : 1.0;
    opt.full_covariance = seed % 2 == 0;
    opt.geometry = seed % 5 == 0 ? Geometry::kWide : Geometry::kRandomWalk;
    const Instance inst = GenerateInstance(opt, 3000 + seed);
    const EstimationProblem problem = ProblemOf(inst);
    // The covariance of (5) over all ranges: no outlier rejection.
    EstimatorOptions options;
    options.outlier_rejection.enabled = false;
    const EstimateResult r = Estimate(problem, options);
    ASSERT_TRUE(HasPose(r))
        << "seed " << 3000 + seed << ": " << r.status.ToString();
    ASSERT_TRUE(r.has_covariance);
    EXPECT_TRUE(IsSymmetricPositiveDefinite(r.covariance)) << r.covariance;
    const Eigen::Matrix3d reference = ReferenceCovariance(problem, r.pose);
    const double diff = RelativeDifference(r.covariance, reference);
    worst = std::max(worst, diff);
    ++count;
    EXPECT_LT(diff, 1e-6) << "seed " << 3000 + seed << "\nEstimate:\n"
                          << r.covariance << "\nreference:\n"
                          << reference;
    // The reported information eigenvalues are those of the (scaled)
    // inverse covariance: all positive.
    EXPECT_GT(r.information_eigenvalues(0), 0.0);
  }
  std::printf(
      "[ covariance ] %d instances: worst relative difference from (J^T J)^-1 "
      "%.3g\n",
      count, worst);
}

// Noisy ranges and odometry: the estimate is a stationary point of the joint
// maximum-likelihood cost (robot poses re-optimised here), its covariance is
// the marginal of (J^T J)^-1 there, and the NEES is consistent.
TEST(EstimatorTest, NoisyOdometryIsTheJointOptimumWithConsistentCovariance) {
  std::vector<double> nees;
  double worst_cov = 0.0, worst_step = 0.0;
  for (int seed = 0; seed < 300; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 5 + seed % 4;
    opt.sigma = 0.05;
    opt.full_covariance = seed % 3 == 2;
    const OdometryInstance oi =
        MakeOdometryInstance(opt, 4000 + seed, 0.03, 0.01, true);
    const EstimateResult r = Estimate(oi.problem);
    if (!HasPose(r)) {
      ADD_FAILURE() << "seed " << 4000 + seed << ": " << r.status.ToString();
      continue;
    }
    ASSERT_TRUE(r.has_covariance);
    EXPECT_TRUE(IsSymmetricPositiveDefinite(r.covariance)) << r.covariance;
    nees.push_back(Nees(r, oi.truth));
    if (seed >= 60) continue;  // the finite-difference check on a subset
    const JointModel model(oi.problem);
    auto f = [&](const Eigen::VectorXd& x) { return model.Residuals(x); };
    // Gauss-Newton over the robot poses with the relative pose held at the
    // estimate.
    Eigen::VectorXd x = model.Initial(r.pose);
    const int m = model.num_parameters() - 3;
    for (int it = 0; it < 30; ++it) {
      const Eigen::MatrixXd J = NumericJacobian(f, x, 1e-7);
      const Eigen::MatrixXd Jn = J.rightCols(m);
      const Eigen::VectorXd step =
          (Jn.transpose() * Jn).ldlt().solve(-Jn.transpose() * f(x));
      x.tail(m) += step;
      if (step.norm() < 1e-12) break;
    }
    const Eigen::MatrixXd J = NumericJacobian(f, x, 1e-6);
    const Eigen::MatrixXd H = J.transpose() * J;
    const Eigen::VectorXd newton = H.ldlt().solve(-J.transpose() * f(x));
    const Eigen::Matrix3d reference = MarginalCovariance(J);
    const Eigen::Vector3d sd = reference.diagonal().cwiseSqrt();
    const double step =
        newton.head<3>().cwiseQuotient(sd).cwiseAbs().maxCoeff();
    const double cov = RelativeDifference(r.covariance, reference);
    worst_step = std::max(worst_step, step);
    worst_cov = std::max(worst_cov, cov);
    EXPECT_LT(step, 1e-4) << "seed " << 4000 + seed
                          << ": a Newton step on the joint cost moves the "
                             "relative pose by this many sigmas";
    EXPECT_LT(cov, 1e-4) << "seed " << 4000 + seed << "\nEstimate:\n"
                         << r.covariance << "\nreference:\n"
                         << reference;
  }
  ASSERT_GE(nees.size(), 295u);
  std::vector<double> sorted = nees;
  std::sort(sorted.begin(), sorted.end());
  const double median = sorted[sorted.size() / 2];
  const double inside = std::count_if(nees.begin(), nees.end(),
                                      [](double v) { return v < 7.81; }) /
                        static_cast<double>(nees.size());
  std::printf(
      "[ odometry ] %zu trials: NEES median %.3f, inside 7.81: %.1f%%; joint "
      "optimum: worst Newton step %.3g sigma, worst covariance difference "
      "%.3g\n",
      nees.size(), median, 100.0 * inside, worst_step, worst_cov);
  EXPECT_GE(median, 1.9);
  EXPECT_LE(median, 3.3);
  EXPECT_GE(inside, 0.85);
}

// The seed paper's simulation (Sec. V): N = 5, sigma = 0.05 m, robot-to-robot
// distances 1-2 m, robot 1 moving 3-6 m between measurements. For a
// consistent estimator the NEES of (x, y, theta) is chi-square with 3
// degrees of freedom: median 2.37, 95% below 7.81.
TEST(EstimatorTest, CovarianceIsConsistentInThePapersSetting) {
  constexpr int kTrials = 1000;
  // all: the answer (minima[0]) of every trial with a pose; ok: the trials
  // reported ok.
  std::vector<double> all, ok;
  int failures = 0, ambiguous = 0, ambiguous_covered = 0;
  for (int seed = 0; seed < kTrials; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 5;
    opt.sigma = 0.05;
    opt.min_distance = 1.0;
    opt.max_distance = 2.0;
    opt.min_step = 3.0;
    opt.max_step = 6.0;
    const Instance inst = GenerateInstance(opt, 5000 + seed);
    const EstimateResult r = Estimate(ProblemOf(inst));
    if (!HasPose(r) || !r.has_covariance) {
      ++failures;
      continue;
    }
    EXPECT_TRUE(IsSymmetricPositiveDefinite(r.covariance))
        << "seed " << 5000 + seed << "\n"
        << r.covariance;
    all.push_back(Nees(r, inst.truth));
    if (r.status.ok()) {
      EXPECT_EQ(r.minima.size(), 1u);
      ok.push_back(all.back());
      continue;
    }
    // Ambiguous: every minimum has its own covariance; the truth should be
    // in the 3-sigma region (chi2_3 at 0.9973) of one of them.
    ++ambiguous;
    EXPECT_GE(r.minima.size(), 2u);
    bool covered = false;
    for (size_t k = 0; k < r.minima.size(); ++k) {
      const EstimateMinimum& m = r.minima[k];
      ASSERT_TRUE(m.has_covariance) << "seed " << 5000 + seed;
      EXPECT_TRUE(IsSymmetricPositiveDefinite(m.covariance));
      if (k > 0) {
        EXPECT_GE(m.cost, r.minima[k - 1].cost);
      }
      covered = covered || Nees(m.pose, m.covariance, inst.truth) < 14.16;
    }
    ambiguous_covered += covered;
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  auto fraction = [](const std::vector<double>& v, auto predicate) {
    return std::count_if(v.begin(), v.end(), predicate) /
           static_cast<double>(v.size());
  };
  auto inside = [](double v) { return v < 7.81; };
  auto wild = [](double v) { return v > 100.0; };
  std::printf(
      "[ nees ] paper setting: %d trials, %d without an estimate, %d "
      "ambiguous (truth within 3 sigma of a listed minimum in %d)\n"
      "[ nees ] every answer: median %.3f, inside 7.81: %.1f%%\n"
      "[ nees ] ok answers: %zu, median %.3f, inside 7.81: %.1f%%, above 100: "
      "%.2f%%\n",
      kTrials, failures, ambiguous, ambiguous_covered, median(all),
      100.0 * fraction(all, inside), ok.size(), median(ok),
      100.0 * fraction(ok, inside), 100.0 * fraction(ok, wild));
  // The answer's covariance is consistent over every trial.
  EXPECT_LE(failures, kTrials / 200);
  EXPECT_GE(all.size(), 500u);
  EXPECT_GE(median(all), 1.9);
  EXPECT_LE(median(all), 2.9);
  EXPECT_GE(fraction(all, inside), 0.88);
  // With ambiguity reported, the ok answers are consistent and
  // almost never wildly wrong; ambiguity is flagged in a few per cent.
  EXPECT_GE(fraction(ok, inside), 0.92);
  EXPECT_LT(fraction(ok, wild), 0.005);
  EXPECT_LE(ambiguous, kTrials / 10);
  EXPECT_GE(ambiguous_covered, 0.95 * ambiguous);
}

// ---------------------------------------------------------------------------
// Unobservable input.

// Odometry for measurements whose robots sit at the given positions (the
// poses' positions are u, v; headings and increment covariances arbitrary).
void AddOdometry(uint64_t seed, EstimationProblem* problem) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> heading(-M_PI, M_PI);
  OdometryData& odo = problem->odometry.emplace();
  const int n = static_cast<int>(problem->measurements.size());
  for (int i = 0; i < n; ++i) {
    const RangeMeasurement& m = problem->measurements[i];
    odo.chains[0].poses.push_back(Pose2{m.u.x(), m.u.y(), heading(rng)});
    odo.chains[1].poses.push_back(Pose2{m.v.x(), m.v.y(), heading(rng)});
    if (i > 0) {
      odo.chains[0].increment_covariances.push_back(
          RandomIncrementCovariance(rng, 0.03, 0.01));
      odo.chains[1].increment_covariances.push_back(
          RandomIncrementCovariance(rng, 0.03, 0.01));
    }
  }
}

enum class Lost { kRotation, kTranslation, kAny };

// Status codes (and the direction named) per case.
using CodeTally = std::map<std::string, std::map<std::string, int>>;

// The smallest-information direction of (5) at `pose` (ranges only), from
// the finite-difference Jacobian, translation scaled by the RMS range.
Eigen::Vector3d WeakestDirection(const EstimationProblem& problem,
                                 const Pose2& pose) {
  const RangeModel model(problem);
  auto f = [&](const Eigen::VectorXd& x) {
    return model.Residuals(Pose2{x(0), x(1), x(2)});
  };
  const Eigen::MatrixXd J =
      NumericJacobian(f, Eigen::Vector3d(pose.x, pose.y, pose.theta), 1e-6);
  double length = 0.0;
  for (const RangeMeasurement& m : problem.measurements) {
    length += m.range * m.range;
  }
  length = std::sqrt(length / problem.measurements.size());
  const Eigen::Matrix3d D = Eigen::Vector3d(length, length, 1.0).asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(D * J.transpose() * J * D);
  return eig.eigenvectors().col(0);
}

// The input does not determine the pose: a failure status, no covariance.
// The status is kUnobservable (never a solver failure). A message naming the
// lost direction must name the right one. Run from the SD-WLS initializer and,
// for noise-free input, from a given start next to the truth (which skips
// SD-WLS, so the information-matrix check decides).
void ExpectUnobservable(const EstimationProblem& problem, const Pose2& truth,
                        bool noisy, Lost lost, const std::string& name,
                        const std::string& tag, CodeTally* tally) {
  for (InitializerType init :
       {InitializerType::kSdWls, InitializerType::kGiven})
    for (bool covariance : {true, false}) {
      if (noisy && init == InitializerType::kGiven) continue;
      EstimatorOptions options;
      options.compute_covariance = covariance;
      options.initializer = init;
      options.initial_pose =
          Pose2{truth.x + 0.02, truth.y - 0.02, truth.theta + 0.01};
      const bool given = init == InitializerType::kGiven;
      const EstimateResult r = Estimate(problem, options);
      SCOPED_TRACE(name + tag + (given ? ", given start" : "") +
                   (covariance ? "" : ", compute_covariance = false") + ": " +
                   r.status.ToString());
      EXPECT_FALSE(r.status.ok());
      EXPECT_FALSE(r.has_covariance);
      EXPECT_TRUE(r.covariance.isZero());
      const std::string& message = r.status.message();
      if (covariance) {
        std::string key = StatusCodeName(r.status.code());
        if (r.status.code() == StatusCode::kUnobservable) {
          key += message.find("leaves the rotation") != std::string::npos
                     ? " (information: rotation)"
                 : message.find("leaves the translation") != std::string::npos
                     ? " (information: translation)"
                 : message.find("leaves a combination") != std::string::npos
                     ? " (information: combination)"
                 : message.find("coincide") != std::string::npos
                     ? " (pre-check: rotation)"
                 : message.find("distinct pairs") != std::string::npos
                     ? " (pre-check: places)"
                 : message.find("rigid formation (u_i") != std::string::npos
                     ? " (pre-check: rigid formation)"
                     : " (other)";
        }
        ++(*tally)[name + (given ? ", given start" : ", SD-WLS start")][key];
      }
      EXPECT_EQ(r.status.code(), StatusCode::kUnobservable);
      if (lost == Lost::kRotation) {
        EXPECT_NE(message.find("rotation"), std::string::npos);
      }
      if (lost == Lost::kTranslation) {
        EXPECT_NE(message.find("the translation"), std::string::npos);
        EXPECT_EQ(message.find("leaves the rotation"), std::string::npos);
      }
      // A direction named from the information matrix is the one that the
      // finite-difference information leaves (nearly) unconstrained.
      if (!problem.odometry.has_value() &&
          message.find("leaves the") != std::string::npos) {
        const Eigen::Vector3d weak = WeakestDirection(problem, r.pose);
        if (message.find("leaves the translation") != std::string::npos) {
          EXPECT_GT(weak.head<2>().norm(), 0.7) << weak.transpose();
        }
        if (message.find("leaves the rotation") != std::string::npos) {
          EXPECT_GT(std::abs(weak(2)), 0.7) << weak.transpose();
        }
      }
    }
}

// The cases for one base instance (noisy or not).
void CheckUnobservableCases(const Instance& inst, uint64_t seed,
                            CodeTally* tally) {
  const std::vector<RangeMeasurement>& ms = inst.measurements;
  const int n = static_cast<int>(ms.size());
  bool noisy = false;
  for (int i = 0; i < n; ++i) {
    if (ms[i].range != inst.true_distances(i)) noisy = true;
  }
  for (bool odometry : {false, true}) {
    const std::string tag = " (seed " + std::to_string(seed) +
                            (odometry ? ", with odometry)" : ")");
    auto finish = [&](EstimationProblem* p) {
      if (inst.full_covariance) {
        p->range_covariance = inst.range_covariance;
      }
      if (odometry) AddOdometry(seed, p);
    };
    auto consistent_ranges = [&](EstimationProblem* p) {
      // Ranges of the truth for the modified positions (plus the instance's
      // noise, so noisy instances stay noisy).
      for (int i = 0; i < n; ++i) {
        RangeMeasurement& m = p->measurements[i];
        const double noise = ms[i].range - inst.true_distances(i);
        m.range =
            std::max((inst.truth.Transform(m.v) - m.u).norm() + noise, 1e-3);
      }
    };
    {  // robot 2 never moves in {2}
      EstimationProblem p;
      p.measurements = ms;
      for (RangeMeasurement& m : p.measurements) m.v = ms[0].v;
      consistent_ranges(&p);
      finish(&p);
      ExpectUnobservable(p, inst.truth, noisy, Lost::kRotation,
                         "robot 2 never moves", tag, tally);
    }
    {  // robot 1 never moves in {1}
      EstimationProblem p;
      p.measurements = ms;
      for (RangeMeasurement& m : p.measurements) m.u = ms[0].u;
      consistent_ranges(&p);
      finish(&p);
      ExpectUnobservable(p, inst.truth, noisy, Lost::kRotation,
                         "robot 1 never moves", tag, tally);
    }
    {  // every measurement at one place by both
      EstimationProblem p;
      p.measurements = ms;
      for (RangeMeasurement& m : p.measurements) {
        m.u = ms[0].u;
        m.v = ms[0].v;
      }
      consistent_ranges(&p);
      finish(&p);
      ExpectUnobservable(p, inst.truth, noisy, Lost::kAny, "one place for all",
                         tag, tally);
    }
    {  // only two distinct places (the robots shuttle between them)
      EstimationProblem p;
      p.measurements = ms;
      for (int i = 0; i < n; ++i) {
        p.measurements[i].u = ms[i % 2].u;
        p.measurements[i].v = ms[i % 2].v;
      }
      consistent_ranges(&p);
      finish(&p);
      ExpectUnobservable(p, inst.truth, noisy, Lost::kAny,
                         "two distinct places", tag, tally);
    }
    {  // rigid formation on a straight line: the ranges are all equal and
       // the translation perpendicular to the offset is lost
      EstimationProblem p;
      p.measurements = ms;
      const Eigen::Vector2d offset = inst.truth.Transform(ms[0].v) - ms[0].u;
      const Eigen::Vector2d direction(0.6, 0.8);
      for (int i = 0; i < n; ++i) {
        RangeMeasurement& m = p.measurements[i];
        m.u = ms[0].u + 3.0 * i * direction;
        m.v = inst.truth.Inverse().Transform(m.u + offset);
      }
      consistent_ranges(&p);
      finish(&p);
      ExpectUnobservable(p, inst.truth, noisy, Lost::kTranslation,
                         "rigid straight line", tag, tally);
    }
  }
}

TEST(EstimatorTest, UnobservableInputNeverGetsACovariance) {
  CodeTally tally;
  for (int seed = 0; seed < 12; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 5 + seed % 4;
    opt.sigma = 0.05;
    opt.add_noise = seed % 2 == 1;
    opt.full_covariance = seed % 4 >= 2;
    const Instance inst = GenerateInstance(opt, 6000 + seed);
    CheckUnobservableCases(inst, 6000 + seed, &tally);
  }
  for (const auto& [name, codes] : tally) {
    std::string line;
    for (const auto& [code, count] : codes) {
      line += " " + code + " x" + std::to_string(count) + ";";
    }
    std::printf("[ unobservable ] %s:%s\n", name.c_str(), line.c_str());
  }
}

// Robot 2 keeps a constant offset from robot 1 in {1} (rigid translational
// formation) along robot 1's random walk: every pose T' = (shift by t) T
// with |d + t| = |d| explains the ranges exactly, a circle of solutions. The
// estimator must not report a confident covariance. Fails today (8 of 100
// noise-free instances, e.g. seed 146: status ok, cost 215, sd 3 cm, 0.7 m
// from the truth; and the noisy straight-line formation from a given start,
// see UnobservableInputNeverGetsACovariance): the observability check is
// local, at the estimate, and a spurious isolated minimum of (5) looks well
// conditioned. Run with --gtest_also_run_disabled_tests.
TEST(EstimatorTest, RigidFormationNeverGetsAConfidentCovariance) {
  int confident = 0, total = 0;
  std::mt19937_64 rng(17);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int noisy = 0; noisy < 2; ++noisy) {
    for (int seed = 100; seed < 200; ++seed) {
      InstanceOptions opt;
      opt.num_measurements = 6;
      opt.sigma = 0.05;
      opt.add_noise = false;
      const Instance inst = GenerateInstance(opt, seed);
      EstimationProblem problem;
      problem.measurements = inst.measurements;
      const Eigen::Vector2d d =
          inst.truth.Transform(inst.measurements[0].v) - inst.measurements[0].u;
      for (RangeMeasurement& m : problem.measurements) {
        m.v = inst.truth.Inverse().Transform(m.u + d);
        m.range = d.norm() + (noisy ? 0.05 * normal(rng) : 0.0);
      }
      const EstimateResult r = Estimate(problem);
      ++total;
      if (r.status.ok() && r.has_covariance &&
          std::sqrt(std::max(r.covariance(0, 0), r.covariance(1, 1))) < 0.3) {
        ++confident;
        ADD_FAILURE() << "seed " << seed << (noisy ? " noisy" : " noise-free")
                      << ": " << r.status.ToString() << ", cost " << r.cost
                      << ", position sd " << std::sqrt(r.covariance(0, 0))
                      << ", " << std::sqrt(r.covariance(1, 1)) << " m, error "
                      << PositionError(r.pose, inst.truth) << " m";
      }
    }
  }
  // Straight-line formation with noisy ranges, from a start at the truth.
  for (int seed = 0; seed < 12; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 5 + seed % 4;
    opt.sigma = 0.05;
    const Instance inst = GenerateInstance(opt, 6100 + seed);
    EstimationProblem problem;
    problem.measurements = inst.measurements;
    const Eigen::Vector2d d =
        inst.truth.Transform(inst.measurements[0].v) - inst.measurements[0].u;
    for (int i = 0; i < opt.num_measurements; ++i) {
      RangeMeasurement& m = problem.measurements[i];
      m.u = inst.measurements[0].u + 3.0 * i * Eigen::Vector2d(0.6, 0.8);
      m.v = inst.truth.Inverse().Transform(m.u + d);
      m.range = d.norm() + inst.measurements[i].range - inst.true_distances(i);
    }
    EstimatorOptions given;
    given.initializer = InitializerType::kGiven;
    given.initial_pose = inst.truth;
    const EstimateResult r = Estimate(problem, given);
    ++total;
    if (r.status.ok() && r.has_covariance &&
        std::sqrt(std::max(r.covariance(0, 0), r.covariance(1, 1))) < 0.3) {
      ++confident;
      ADD_FAILURE() << "straight line, seed " << 6100 + seed << ": cost "
                    << r.cost << ", position sd "
                    << std::sqrt(r.covariance(0, 0)) << ", "
                    << std::sqrt(r.covariance(1, 1)) << " m";
    }
  }
  std::printf("[ rigid formation ] %d of %d confident\n", confident, total);
}

// The rotation pre-check names the robot and the rotation.
TEST(EstimatorTest, RobotThatNeverMovesIsNamed) {
  InstanceOptions opt;
  opt.num_measurements = 6;
  const Instance inst = GenerateInstance(opt, 1);
  EstimationProblem problem;
  problem.measurements = inst.measurements;
  for (RangeMeasurement& m : problem.measurements) m.v = inst.measurements[0].v;
  EstimateResult r = Estimate(problem);
  EXPECT_EQ(r.status.code(), StatusCode::kUnobservable);
  EXPECT_NE(r.status.message().find("robot 2"), std::string::npos);
  EXPECT_NE(r.status.message().find("rotation"), std::string::npos);
  problem.measurements = inst.measurements;
  for (RangeMeasurement& m : problem.measurements) m.u = inst.measurements[0].u;
  r = Estimate(problem);
  EXPECT_EQ(r.status.code(), StatusCode::kUnobservable);
  EXPECT_NE(r.status.message().find("robot 1"), std::string::npos);
  EXPECT_NE(r.status.message().find("rotation"), std::string::npos);
}

// Nearly unobservable (robot 2 moves within 1 mm): an answer is allowed,
// but its covariance must say the heading is poorly known, never a
// confident one. Run from SD-WLS and from a start at the truth.
TEST(EstimatorTest, NearlyUnobservableGivesAWideCovariance) {
  int answered = 0, refused = 0;
  double min_sd = std::numeric_limits<double>::infinity();
  for (int seed = 0; seed < 10; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 6;
    opt.sigma = 0.05;
    opt.add_noise = seed % 2 == 1;
    const Instance inst = GenerateInstance(opt, 11 + seed);
    EstimationProblem problem;
    problem.measurements = inst.measurements;
    std::mt19937_64 rng(3 + seed);
    std::uniform_real_distribution<double> jitter(-1e-3, 1e-3);
    for (int i = 0; i < opt.num_measurements; ++i) {
      RangeMeasurement& m = problem.measurements[i];
      m.v = inst.measurements[0].v + testing::DrawVector2(jitter, rng);
      m.range = (inst.truth.Transform(m.v) - m.u).norm() +
                inst.measurements[i].range - inst.true_distances(i);
    }
    for (InitializerType init :
         {InitializerType::kSdWls, InitializerType::kGiven}) {
      EstimatorOptions options;
      options.initializer = init;
      options.initial_pose = inst.truth;
      const EstimateResult r = Estimate(problem, options);
      ++(*(r.status.ok() ? &answered : &refused));
      if (r.status.ok()) {
        ASSERT_TRUE(r.has_covariance);
        min_sd = std::min(min_sd, std::sqrt(r.covariance(2, 2)));
        EXPECT_GT(std::sqrt(r.covariance(2, 2)), 1.0)
            << "seed " << 11 + seed << "\n"
            << r.covariance;
      } else {
        EXPECT_FALSE(r.has_covariance);
      }
      // The verdict does not depend on whether the covariance is wanted.
      options.compute_covariance = false;
      EXPECT_EQ(Estimate(problem, options).status.code(), r.status.code())
          << "seed " << 11 + seed;
    }
  }
  std::printf(
      "[ nearly unobservable ] %d answers (smallest heading sd %.3g rad), %d "
      "failure statuses\n",
      answered, min_sd, refused);
}

// ---------------------------------------------------------------------------
// Bad input.

TEST(EstimatorTest, BadInputGetsInvalidArgument) {
  InstanceOptions opt;
  opt.num_measurements = 6;
  const Instance inst = GenerateInstance(opt, 1);
  EstimationProblem problem;
  problem.measurements = inst.measurements;
  problem.measurements[2].sigma = -1.0;
  EstimateResult r = Estimate(problem);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("measurements[2].sigma"),
            std::string::npos);

  problem.measurements = inst.measurements;
  problem.measurements.resize(2);
  EXPECT_EQ(Estimate(problem).status.code(), StatusCode::kInvalidArgument);

  // Full covariance: wrong size, not positive definite.
  problem.measurements = inst.measurements;
  problem.range_covariance = Eigen::MatrixXd::Identity(5, 5);
  EXPECT_EQ(Estimate(problem).status.code(), StatusCode::kInvalidArgument);
  problem.range_covariance = -Eigen::MatrixXd::Identity(6, 6);
  EXPECT_EQ(Estimate(problem).status.code(), StatusCode::kInvalidArgument);

  // Odometry: positions must equal u, v; one pose per measurement; increment
  // covariances 3 x 3 positive definite.
  InstanceOptions nf = opt;
  nf.add_noise = false;
  const OdometryInstance oi = MakeOdometryInstance(nf, 7, 0.03, 0.01, false);
  ASSERT_TRUE(Estimate(oi.problem).status.ok());
  EstimationProblem bad = oi.problem;
  bad.odometry->chains[1].poses[3].x += 0.1;
  r = Estimate(bad);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("measurements[3]"), std::string::npos);
  bad = oi.problem;
  bad.odometry->chains[0].poses.pop_back();
  EXPECT_EQ(Estimate(bad).status.code(), StatusCode::kInvalidArgument);
  bad = oi.problem;
  bad.odometry->chains[0].increment_covariances[1] =
      -Eigen::Matrix3d::Identity();
  EXPECT_EQ(Estimate(bad).status.code(), StatusCode::kInvalidArgument);
  bad = oi.problem;
  bad.odometry->chains[1].increment_covariances.pop_back();
  EXPECT_EQ(Estimate(bad).status.code(), StatusCode::kInvalidArgument);
  bad = oi.problem;
  bad.odometry->chains[1].increment_covariances[0](0, 1) += 1e-3;  // asymmetric
  EXPECT_EQ(Estimate(bad).status.code(), StatusCode::kInvalidArgument);
}

// ---------------------------------------------------------------------------
// Options.

TEST(EstimatorOptionsTest, IsValidRejectsBadOptions) {
  std::string error;
  EXPECT_TRUE(EstimatorOptions().IsValid(&error)) << error;
  EXPECT_TRUE(EstimatorOptions().IsValid(nullptr));
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();

  std::vector<std::pair<std::string, EstimatorOptions>> bad;
  EstimatorOptions o;
  o.initializer = InitializerType::kCustom;  // no custom_initializer
  bad.emplace_back("kCustom with null initializer", o);
  for (const Pose2& p : {Pose2{nan, 0, 0}, Pose2{0, inf, 0}, Pose2{0, 0, nan},
                         Pose2{0, 0, -inf}}) {
    o = EstimatorOptions();
    o.initializer = InitializerType::kGiven;
    o.initial_pose = p;
    bad.emplace_back("non-finite given pose", o);
  }
  for (RobustLossType loss :
       {RobustLossType::kHuber, RobustLossType::kCauchy}) {
    for (double scale : {0.0, -1.0, nan, inf}) {
      o = EstimatorOptions();
      o.loss = loss;
      o.loss_scale = scale;
      bad.emplace_back("loss scale " + std::to_string(scale), o);
    }
  }
  o = EstimatorOptions();
  o.sdwls.max_polish_iterations = -1;
  bad.emplace_back("bad sdwls options", o);
  o = EstimatorOptions();
  o.sdwls.real_root_tolerance = 2.0;
  bad.emplace_back("bad sdwls tolerance", o);
  o = EstimatorOptions();
  o.solver_options.max_num_iterations = -1;
  bad.emplace_back("bad ceres options", o);
  o = EstimatorOptions();
  o.solver_options.num_threads = 0;
  bad.emplace_back("bad ceres threads", o);

  InstanceOptions opt;
  opt.num_measurements = 6;
  const Instance inst = GenerateInstance(opt, 2);
  for (const auto& [what, options] : bad) {
    error.clear();
    EXPECT_FALSE(options.IsValid(&error)) << what;
    EXPECT_FALSE(error.empty()) << what;
    EXPECT_FALSE(options.IsValid(nullptr)) << what;
    const EstimateResult r = Estimate(ProblemOf(inst), options);
    EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument) << what;
    EXPECT_NE(r.status.message().find("EstimatorOptions"), std::string::npos)
        << what << ": " << r.status.message();
    EXPECT_FALSE(r.has_covariance) << what;
  }

  // A given pose of any finite value is valid (headings are wrapped).
  o = EstimatorOptions();
  o.initializer = InitializerType::kGiven;
  o.initial_pose = Pose2{1e3, -1e3, 40.0};
  EXPECT_TRUE(o.IsValid(&error)) << error;
}

class FixedInitializer : public RelativePoseInitializer {
 public:
  FixedInitializer(Pose2 pose, Status status)
      : pose_(pose), status_(std::move(status)) {}
  Status Initialize(const EstimationProblem& problem,
                    Pose2* pose) const override {
    ++calls_;
    last_size_ = problem.measurements.size();
    *pose = pose_;
    return status_;
  }
  mutable int calls_ = 0;
  mutable size_t last_size_ = 0;

 private:
  Pose2 pose_;
  Status status_;
};

// Every initializer leads to the same refined optimum from a nearby start.
TEST(EstimatorOptionsTest, GivenLinearAndCustomInitializersWork) {
  int linear_same = 0, total = 0;
  for (int seed = 0; seed < 60; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 5 + seed % 4;
    opt.sigma = 0.03;
    opt.full_covariance = seed % 3 == 0;
    const Instance inst = GenerateInstance(opt, 7000 + seed);
    const EstimationProblem problem = ProblemOf(inst);
    // The initializers alone, on every range (no outlier rejection).
    EstimatorOptions base;
    base.outlier_rejection.enabled = false;
    const EstimateResult reference = Estimate(problem, base);
    ASSERT_TRUE(reference.status.ok());
    auto same = [&](const EstimateResult& r) {
      // 1e-6 m and rad (sigma is 3 cm): Ceres stops on the cost, and the
      // minimum is flat to 1e-13 relative over ~1e-7 m.
      return r.status.ok() && PositionError(r.pose, reference.pose) < 1e-6 &&
             HeadingError(r.pose, reference.pose) < 1e-6 &&
             std::abs(r.cost - reference.cost) <= 1e-9 * (1.0 + reference.cost);
    };
    const Pose2 nearby{reference.pose.x + 0.05, reference.pose.y - 0.05,
                       reference.pose.theta + 0.03};

    EstimatorOptions given = base;
    given.initializer = InitializerType::kGiven;
    given.initial_pose = nearby;
    given.initial_pose.theta += 2.0 * M_PI;  // wrapped by the estimator
    const EstimateResult g = Estimate(problem, given);
    EXPECT_TRUE(same(g)) << "seed " << 7000 + seed << ": "
                         << g.status.ToString() << " position difference "
                         << PositionError(g.pose, reference.pose)
                         << " heading difference "
                         << HeadingError(g.pose, reference.pose) << " costs "
                         << g.cost << " vs " << reference.cost;
    ASSERT_FALSE(g.stages.empty());
    EXPECT_EQ(PipelineStages(g), (std::vector<std::string>{"given", "refine"}));
    EXPECT_EQ(g.stages[g.stages.size() - 2].pose.x, given.initial_pose.x);
    EXPECT_GT(g.pose.theta, -M_PI);
    EXPECT_LE(g.pose.theta, M_PI);

    FixedInitializer custom(nearby, Status::Ok());
    EstimatorOptions co = base;
    co.initializer = InitializerType::kCustom;
    co.custom_initializer = &custom;
    const EstimateResult c = Estimate(problem, co);
    EXPECT_TRUE(same(c)) << "seed " << 7000 + seed << ": "
                         << c.status.ToString();
    EXPECT_EQ(custom.calls_, 1);
    EXPECT_EQ(custom.last_size_, inst.measurements.size());
    EXPECT_EQ(PipelineStages(c),
              (std::vector<std::string>{"custom", "refine"}));

    EstimatorOptions lo = base;
    lo.initializer = InitializerType::kLinear;
    const EstimateResult l = Estimate(problem, lo);
    ASSERT_TRUE(l.status.ok()) << l.status.ToString();
    EXPECT_EQ(PipelineStages(l),
              (std::vector<std::string>{"linear", "refine"}));
    ++total;
    if (same(l)) ++linear_same;
  }
  std::printf(
      "[ initializers ] kLinear reached the kSdWls optimum in %d / %d\n",
      linear_same, total);
  EXPECT_GE(linear_same, 0.9 * total);
}

TEST(EstimatorOptionsTest, LinearInitializerIsExactWithoutNoiseAndNeedsFive) {
  InstanceOptions opt;
  opt.num_measurements = 6;
  opt.add_noise = false;
  const Instance inst = GenerateInstance(opt, 8);
  EstimatorOptions lo;
  lo.initializer = InitializerType::kLinear;
  lo.refine = false;
  EstimateResult r = Estimate(ProblemOf(inst), lo);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  EXPECT_LT(PositionError(r.pose, inst.truth), 1e-8);
  EXPECT_LT(HeadingError(r.pose, inst.truth), 1e-8);
  EXPECT_EQ(StageNames(r), (std::vector<std::string>{"linear"}));
  EstimationProblem four = ProblemOf(inst);
  four.measurements.resize(4);
  r = Estimate(four, lo);
  EXPECT_FALSE(r.status.ok());
  EXPECT_FALSE(r.has_covariance);
}

TEST(EstimatorOptionsTest, FailingCustomInitializerPropagatesItsStatus) {
  InstanceOptions opt;
  opt.num_measurements = 6;
  const Instance inst = GenerateInstance(opt, 9);
  FixedInitializer failing(Pose2{}, Status::SolverFailure("custom says no"));
  EstimatorOptions o;
  o.initializer = InitializerType::kCustom;
  o.custom_initializer = &failing;
  const EstimateResult r = Estimate(ProblemOf(inst), o);
  EXPECT_EQ(r.status.code(), StatusCode::kSolverFailure);
  EXPECT_NE(r.status.message().find("custom says no"), std::string::npos);
  EXPECT_FALSE(r.has_covariance);
  EXPECT_EQ(failing.calls_, 1);
}

TEST(EstimatorOptionsTest, RefineFalseReturnsTheSdWlsAnswer) {
  for (int seed = 0; seed < 20; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 5 + seed % 5;
    opt.full_covariance = seed % 2;
    const Instance inst = GenerateInstance(opt, 7100 + seed);
    EstimatorOptions o;
    o.outlier_rejection.enabled = false;  // pass 1 on every range
    o.refine = false;
    const EstimateResult r = Estimate(ProblemOf(inst), o);
    ASSERT_TRUE(r.status.ok()) << r.status.ToString();
    const SdWlsResult sd =
        inst.full_covariance
            ? SolveSdWls(inst.measurements, inst.range_covariance)
            : SolveSdWls(inst.measurements);
    ASSERT_TRUE(sd.status.ok());
    EXPECT_EQ(r.pose.x, sd.pose.x);
    EXPECT_EQ(r.pose.y, sd.pose.y);
    EXPECT_EQ(r.pose.theta, sd.pose.theta);
    EXPECT_EQ(r.cost, sd.cost);
    EXPECT_EQ(StageNames(r), (std::vector<std::string>{"sdwls"}));
    EXPECT_EQ(r.stages[0].candidates.size(), sd.stationary_points.size());
    EXPECT_FALSE(r.has_covariance);
    // Refinement moves the pose and lowers (5).
    EstimatorOptions all;
    all.outlier_rejection.enabled = false;
    const EstimateResult refined = Estimate(ProblemOf(inst), all);
    const RangeModel model(ProblemOf(inst));
    EXPECT_LE(model.Cost(refined.pose), model.Cost(r.pose) + 1e-12);
  }
}

TEST(EstimatorOptionsTest, ComputeCovarianceFalseGivesNoCovariance) {
  InstanceOptions opt;
  opt.num_measurements = 7;
  const Instance inst = GenerateInstance(opt, 12);
  const EstimateResult with = Estimate(ProblemOf(inst));
  EstimatorOptions o;
  o.compute_covariance = false;
  const EstimateResult without = Estimate(ProblemOf(inst), o);
  ASSERT_TRUE(with.status.ok());
  ASSERT_TRUE(without.status.ok());
  EXPECT_TRUE(with.has_covariance);
  EXPECT_FALSE(without.has_covariance);
  EXPECT_TRUE(without.covariance.isZero());
  EXPECT_EQ(without.pose.x, with.pose.x);
  EXPECT_EQ(without.pose.y, with.pose.y);
  EXPECT_EQ(without.pose.theta, with.pose.theta);
  EXPECT_EQ(without.cost, with.cost);
}

TEST(EstimatorOptionsTest, SecondPassFalseSkipsTheRelinearizedStage) {
  for (int seed = 0; seed < 10; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 6;
    opt.sigma = 0.05;
    const OdometryInstance oi =
        MakeOdometryInstance(opt, 7200 + seed, 0.03, 0.01, true);
    const EstimateResult two = Estimate(oi.problem);
    EstimatorOptions o;
    o.second_pass = false;
    const EstimateResult one = Estimate(oi.problem, o);
    ASSERT_TRUE(two.status.ok()) << two.status.ToString();
    ASSERT_TRUE(one.status.ok()) << one.status.ToString();
    EXPECT_EQ(StageNames(two), (std::vector<std::string>{
                                   "sdwls", "sdwls_relinearized", "refine"}));
    EXPECT_EQ(StageNames(one), (std::vector<std::string>{"sdwls", "refine"}));
    // Both refine to the same maximum-likelihood optimum.
    EXPECT_LT(PositionError(one.pose, two.pose), 1e-6) << "seed " << seed;
    EXPECT_LT(HeadingError(one.pose, two.pose), 1e-6) << "seed " << seed;
  }
}

// Robust losses run; with a large scale they change nothing; with an
// outlier they pull the estimate towards the truth.
TEST(EstimatorOptionsTest, RobustLossesRunAndResistAnOutlier) {
  int huber_better = 0, cauchy_better = 0, total = 0;
  for (int seed = 0; seed < 40; ++seed) {
    InstanceOptions opt;
    opt.num_measurements = 10;
    opt.sigma = 0.05;
    const Instance inst = GenerateInstance(opt, 7300 + seed);
    const EstimationProblem clean = ProblemOf(inst);
    // The losses alone: no outlier rejection before them.
    EstimatorOptions base;
    base.outlier_rejection.enabled = false;
    const EstimateResult plain = Estimate(clean, base);
    ASSERT_TRUE(plain.status.ok());
    for (RobustLossType loss :
         {RobustLossType::kHuber, RobustLossType::kCauchy}) {
      EstimatorOptions o = base;
      o.loss = loss;
      // Every residual (a few sigmas) far inside the quadratic region. (Not
      // 1e6: Ceres' CauchyLoss evaluates log(1 + s / b), which loses all
      // but 4 digits at b = 1e12.)
      o.loss_scale = 1e3;
      const EstimateResult wide = Estimate(clean, o);
      ASSERT_TRUE(wide.status.ok()) << wide.status.ToString();
      EXPECT_LT(PositionError(wide.pose, plain.pose), 1e-5);
      EXPECT_LT(HeadingError(wide.pose, plain.pose), 1e-5);
      ASSERT_TRUE(wide.has_covariance);
      EXPECT_LT(RelativeDifference(wide.covariance, plain.covariance), 1e-4);
    }
    EstimationProblem outlier = clean;
    outlier.measurements[seed % 10].range += 2.0;  // 40 sigma
    const EstimateResult none = Estimate(outlier, base);
    EstimatorOptions ho = base;
    ho.loss = RobustLossType::kHuber;
    const EstimateResult huber = Estimate(outlier, ho);
    EstimatorOptions cauchy_options = base;
    cauchy_options.loss = RobustLossType::kCauchy;
    const EstimateResult cauchy = Estimate(outlier, cauchy_options);
    ASSERT_TRUE(none.status.ok());
    ASSERT_TRUE(huber.status.ok()) << huber.status.ToString();
    ASSERT_TRUE(cauchy.status.ok()) << cauchy.status.ToString();
    EXPECT_TRUE(huber.has_covariance);
    EXPECT_TRUE(cauchy.has_covariance);
    const double e_none = PositionError(none.pose, inst.truth);
    ++total;
    if (PositionError(huber.pose, inst.truth) < e_none) ++huber_better;
    if (PositionError(cauchy.pose, inst.truth) < e_none) ++cauchy_better;
  }
  std::printf(
      "[ robust ] one 2 m outlier in 10 ranges: Huber closer to the truth "
      "than no loss in %d / %d, Cauchy in %d / %d\n",
      huber_better, total, cauchy_better, total);
  EXPECT_GE(huber_better, 0.8 * total);
  EXPECT_GE(cauchy_better, 0.8 * total);
}

// A diagonal range_covariance is the same problem as the sigmas, so every
// loss must give the same answer. Fails today: with a range covariance the
// estimator puts all N ranges in one CorrelatedRangeResidual block, so the
// loss acts on the block's total squared norm: a monotone function of (5)
// that leaves the minimiser unchanged (no robustness) and rescales the
// covariance. Run with --gtest_also_run_disabled_tests.
TEST(EstimatorOptionsTest, RobustLossWithARangeCovarianceActsPerRange) {
  InstanceOptions opt;
  opt.num_measurements = 10;
  opt.sigma = 0.05;
  const Instance inst = GenerateInstance(opt, 7);
  EstimationProblem sigmas;
  sigmas.measurements = inst.measurements;
  sigmas.measurements[3].range += 3.0;
  EstimationProblem matrix = sigmas;
  matrix.range_covariance = inst.range_covariance;  // diag(sigma_i^2)
  for (RobustLossType loss : {RobustLossType::kNone, RobustLossType::kHuber,
                              RobustLossType::kCauchy}) {
    EstimatorOptions o;
    o.loss = loss;
    const EstimateResult a = Estimate(sigmas, o);
    const EstimateResult b = Estimate(matrix, o);
    ASSERT_TRUE(a.status.ok());
    ASSERT_TRUE(b.status.ok());
    EXPECT_LT(PositionError(a.pose, b.pose), 1e-6)
        << "loss " << static_cast<int>(loss);
    EXPECT_LT(HeadingError(a.pose, b.pose), 1e-6)
        << "loss " << static_cast<int>(loss);
    EXPECT_LT(RelativeDifference(b.covariance, a.covariance), 1e-4)
        << "loss " << static_cast<int>(loss);
  }
  // Correlated ranges cannot take a per-range loss: an error, not a silent
  // no-op.
  (*matrix.range_covariance)(2, 5) = (*matrix.range_covariance)(5, 2) = 1e-4;
  EstimatorOptions huber;
  huber.loss = RobustLossType::kHuber;
  const EstimateResult r = Estimate(matrix, huber);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("independent ranges"), std::string::npos)
      << r.status.message();
  EXPECT_TRUE(Estimate(matrix).status.ok());
}

}  // namespace
}  // namespace rangepose
