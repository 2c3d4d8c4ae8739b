#include "rangepose/solvers/estimator.h"

#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "chain_smoother.h"
#include "loss.h"
#include "rangepose/cost_functions/correlated_range_residual.h"
#include "rangepose/cost_functions/odometry_residual.h"
#include "rangepose/cost_functions/pose2_manifold.h"
#include "rangepose/cost_functions/range_residual.h"
#include "rangepose/globalinit/linear_five_distance.h"
#include "rangepose/globalinit/odometry.h"
#include "rangepose/core/validation.h"

namespace rangepose {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Marginal information of the relative pose is rank deficient below this
// reciprocal condition number (after scaling translation by the data's length
// scale so the three directions are comparable).
constexpr double kMinReciprocalCondition = 1e-10;

// Above this many measurements with odometry, the covariance uses Ceres'
// SPARSE_QR instead of a dense SVD of the Jacobian (6 columns each).
constexpr size_t kMaxDenseCovariance = 20;

Status ValidateOdometry(const EstimationProblem& problem) {
  const OdometryData& odo = problem.odometry;
  const size_t n = problem.measurements.size();
  if (odo.chains[0].poses.size() != n || odo.chains[1].poses.size() != n) {
    return Status::InvalidArgument(
        "odometry: need one pose per measurement for each robot (got " +
        std::to_string(odo.chains[0].poses.size()) + " and " +
        std::to_string(odo.chains[1].poses.size()) + " for " + std::to_string(n) +
        " measurements)");
  }
  for (size_t i = 0; i < n; ++i) {
    const RangeMeasurement& m = problem.measurements[i];
    const double tol = 1e-9 * (1.0 + m.u.norm() + m.v.norm());
    if ((odo.chains[0].poses[i].translation() - m.u).norm() > tol ||
        (odo.chains[1].poses[i].translation() - m.v).norm() > tol) {
      return Status::InvalidArgument(
          "measurements[" + std::to_string(i) +
          "]: the odometry poses' positions must equal u and v");
    }
  }
  Status status =
      ValidateOdometryChain(odo.chains[0].poses, odo.chains[0].increment_covariances);
  if (!status.ok())
    return Status::InvalidArgument("robot 1 " + status.message());
  status =
      ValidateOdometryChain(odo.chains[1].poses, odo.chains[1].increment_covariances);
  if (!status.ok())
    return Status::InvalidArgument("robot 2 " + status.message());
  return Status::Ok();
}

EstimateStage SdWlsStage(const char* name, const SdWlsResult& r,
                         double seconds) {
  EstimateStage stage;
  stage.name = name;
  stage.pose = r.pose;
  stage.cost = r.cost;
  stage.candidates = r.stationary_points;
  stage.seconds = seconds;
  return stage;
}

// Headings of the fallback grid (HeadingGridStage).
constexpr int kGridHeadings = 12;
// Grid poses (lowest grid cost first) ranked with the SD-WLS minima, always
// up to kGridStartsUpTo measurements (see Refine).
constexpr size_t kGridStarts = 4;
constexpr int kGridStartsUpTo = 20;

// The 0.999 quantile of chi-square with k degrees of freedom
// (Wilson-Hilferty; within 1% for k >= 3, a few per cent below).
double ChiSquareQuantile999(int k) {
  constexpr double kZ = 3.0902;  // the standard normal's 0.999 quantile
  const double a = 2.0 / (9.0 * k);
  return k * std::pow(1.0 - a + kZ * std::sqrt(a), 3);
}

// The fallback when SD-WLS fails numerically (nearly degenerate motion):
// for each of kGridHeadings headings, the translation from the weighted
// linear least squares of the squared distances (eq. 2 squared),
// |p|^2 + 2 p^T w_i + |w_i|^2 = z_i^2 with w_i = C v_i - u_i, linear in
// (p, |p|^2). Stage "heading_grid"; its candidates are the grid poses.
EstimateStage HeadingGridStage(const EstimationProblem& problem) {
  const std::vector<RangeMeasurement>& ms = problem.measurements;
  const Eigen::Index n = static_cast<Eigen::Index>(ms.size());
  EstimateStage stage;
  stage.name = "heading_grid";
  double best = std::numeric_limits<double>::infinity();
  for (int h = 0; h < kGridHeadings; ++h) {
    const double theta = -M_PI + 2.0 * M_PI * (h + 0.5) / kGridHeadings;
    const Eigen::Matrix2d C = Eigen::Rotation2Dd(theta).toRotationMatrix();
    Eigen::MatrixXd A(n, 3);
    Eigen::VectorXd b(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::Vector2d w = C * ms[i].v - ms[i].u;
      const double weight = 1.0 /
                            (problem.has_range_covariance
                                 ? std::sqrt(problem.range_covariance(i, i))
                                 : ms[i].sigma) /
                            std::max(ms[i].range, 1e-9);
      A.row(i) << weight * 2.0 * w.transpose(), weight;
      b(i) = weight * (ms[i].range * ms[i].range - w.squaredNorm());
    }
    const Eigen::Vector3d x = A.colPivHouseholderQr().solve(b);
    if (!x.allFinite()) continue;
    SdWlsStationaryPoint point;
    point.pose = Pose2{x(0), x(1), theta};
    point.cost = 0.5 * (A * x - b).squaredNorm();
    point.is_minimum = true;
    stage.candidates.push_back(point);
    if (point.cost < best) {
      best = point.cost;
      stage.pose = point.pose;
      stage.cost = point.cost;
    }
  }
  std::sort(stage.candidates.begin(), stage.candidates.end(),
            [](const SdWlsStationaryPoint& a, const SdWlsStationaryPoint& b) {
              return a.cost < b.cost;
            });
  return stage;
}

// Pass 1: the initial relative pose.
Status Initialize(const EstimationProblem& problem,
                  const EstimatorOptions& options, EstimateResult* result) {
  const auto start = Clock::now();
  EstimateStage stage;
  switch (options.initializer) {
    case InitializerType::kSdWls: {
      const SdWlsResult r =
          problem.has_range_covariance
              ? SolveSdWls(problem.measurements, problem.range_covariance,
                           options.sdwls)
              : SolveSdWls(problem.measurements, options.sdwls);
      if (r.status.code() == StatusCode::kSolverFailure) {
        // Near-degenerate motion: seed the refinement from a heading grid;
        // its information matrix then decides observability.
        stage = HeadingGridStage(problem);
        if (stage.candidates.empty()) return r.status;
        stage.seconds = SecondsSince(start);
        break;
      }
      if (!r.status.ok()) return r.status;
      stage = SdWlsStage("sdwls", r, SecondsSince(start));
      const bool has_minimum = std::any_of(
          r.stationary_points.begin(), r.stationary_points.end(),
          [](const SdWlsStationaryPoint& p) { return p.is_minimum; });
      if (!has_minimum) {
        // Only saddles or maxima of (13) to precision: as above, the grid
        // adds starts (in a stage after the SD-WLS one).
        result->stages.push_back(stage);
        stage = HeadingGridStage(problem);
        stage.seconds = SecondsSince(start);
        if (stage.candidates.empty()) {
          stage = result->stages.back();
          result->stages.pop_back();
        }
      }
      break;
    }
    case InitializerType::kLinear: {
      const LinearFiveDistanceResult r =
          SolveLinearFiveDistance(problem.measurements);
      if (!r.status.ok()) return r.status;
      stage.name = "linear";
      stage.pose = r.pose;
      break;
    }
    case InitializerType::kGiven:
      stage.name = "given";
      stage.pose = options.initial_pose;
      break;
    case InitializerType::kCustom: {
      stage.name = "custom";
      const Status s =
          options.custom_initializer->Initialize(problem, &stage.pose);
      if (!s.ok()) return s;
      break;
    }
  }
  if (options.initializer != InitializerType::kSdWls) {
    Matrix8d M;
    if (problem.has_range_covariance) {
      if (SdWlsDataMatrix(problem.measurements, problem.range_covariance, &M)
              .ok()) {
        stage.cost = SdWlsCost(M, stage.pose);
      }
    } else {
      stage.cost = SdWlsCost(SdWlsDataMatrix(problem.measurements), stage.pose);
    }
    stage.seconds = SecondsSince(start);
  }
  result->pose = stage.pose;
  result->cost = stage.cost;
  result->stages.push_back(stage);
  return Status::Ok();
}

// Pass 2: SD-WLS with the odometry uncertainty folded into R'_eff.
void SecondPass(const EstimationProblem& problem,
                const EstimatorOptions& options, EstimateResult* result) {
  const auto start = Clock::now();
  const OdometryData& odo = problem.odometry;
  const OdometryChain robot1{odo.chains[0].poses,
                             odo.chains[0].increment_covariances};
  const OdometryChain robot2{odo.chains[1].poses,
                             odo.chains[1].increment_covariances};
  const SdWlsResult r = SolveSdWlsSecondPass(
      problem.measurements,
      problem.has_range_covariance ? &problem.range_covariance : nullptr,
      robot1, robot2, result->pose, options.sdwls);
  if (!r.status.ok()) return;  // keep pass 1's answer
  result->stages.push_back(
      SdWlsStage("sdwls_relinearized", r, SecondsSince(start)));
  result->pose = r.pose;
  result->cost = r.cost;
}

double LengthScale(const std::vector<RangeMeasurement>& measurements) {
  double sum = 0.0;
  for (const RangeMeasurement& m : measurements) sum += m.range * m.range;
  return std::sqrt(sum / std::max<size_t>(measurements.size(), 1));
}

// Problem blocks. Owned here; the problem owns cost, loss and manifold objects.
struct Blocks {
  double relative[3];
  std::vector<std::array<double, 3>> robot1, robot2;
};

// The problem over the first `count` measurements (all of them without
// odometry). With odometry, blocks->robot1 and robot2 hold `count` initial
// poses (ExtendChains).
Status BuildProblem(const EstimationProblem& input,
                    const EstimatorOptions& options, int count, Blocks* blocks,
                    ceres::Problem* problem) {
  const std::vector<RangeMeasurement>& ms = input.measurements;
  const int n = count;
  auto* manifold = new Pose2Manifold;  // owned by the problem once set
  problem->AddParameterBlock(blocks->relative, 3, manifold);
  ceres::LossFunction* loss =
      internal::MakeLoss(options.loss, options.loss_scale);
  if (!input.has_odometry) {
    if (input.has_range_covariance) {
      ceres::CostFunction* cost = nullptr;
      const Status s =
          CorrelatedRangeResidual::Create(ms, input.range_covariance, &cost);
      if (!s.ok()) return s;
      problem->AddResidualBlock(cost, loss, blocks->relative);
    } else {
      for (int i = 0; i < n; ++i) {
        ceres::CostFunction* cost = nullptr;
        const Status s = FixedPositionRangeResidual::Create(ms[i], &cost);
        if (!s.ok()) {
          return Status::InvalidArgument("measurements[" + std::to_string(i) +
                                         "]: " + s.message());
        }
        problem->AddResidualBlock(cost, loss, blocks->relative);
      }
    }
    return Status::Ok();
  }
  // Odometry: one pose block per robot per measurement.
  const OdometryData& odo = input.odometry;
  for (int i = 0; i < n; ++i) {
    problem->AddParameterBlock(blocks->robot1[i].data(), 3, manifold);
    problem->AddParameterBlock(blocks->robot2[i].data(), 3, manifold);
  }
  // The first poses define the robots' frames.
  problem->SetParameterBlockConstant(blocks->robot1[0].data());
  problem->SetParameterBlockConstant(blocks->robot2[0].data());
  for (int robot = 0; robot < 2; ++robot) {
    const std::vector<Pose2>& poses =
        robot == 0 ? odo.chains[0].poses : odo.chains[1].poses;
    const std::vector<Eigen::Matrix3d>& covariances =
        robot == 0 ? odo.chains[0].increment_covariances
                   : odo.chains[1].increment_covariances;
    std::vector<std::array<double, 3>>& b =
        robot == 0 ? blocks->robot1 : blocks->robot2;
    for (int k = 1; k < n; ++k) {
      ceres::CostFunction* cost = nullptr;
      const Status s = OdometryResidual::Create(Between(poses[k - 1], poses[k]),
                                                covariances[k - 1], &cost);
      if (!s.ok()) {
        return Status::InvalidArgument("robot " + std::to_string(robot + 1) +
                                       " odometry increment " +
                                       std::to_string(k) + ": " + s.message());
      }
      problem->AddResidualBlock(cost, nullptr, b[k - 1].data(), b[k].data());
    }
  }
  if (input.has_range_covariance) {
    Eigen::VectorXd ranges(n);
    for (int i = 0; i < n; ++i) ranges(i) = ms[i].range;
    ceres::CostFunction* cost = nullptr;
    const Status s = CorrelatedRangeRobotPoseResidual::Create(
        ranges, input.range_covariance.topLeftCorner(n, n), &cost);
    if (!s.ok()) return s;
    std::vector<double*> parameters = {blocks->relative};
    for (int i = 0; i < n; ++i) parameters.push_back(blocks->robot1[i].data());
    for (int i = 0; i < n; ++i) parameters.push_back(blocks->robot2[i].data());
    problem->AddResidualBlock(cost, loss, parameters);
  } else {
    for (int i = 0; i < n; ++i) {
      ceres::CostFunction* cost = nullptr;
      const Status s = RangeResidual::Create(ms[i].range, ms[i].sigma, &cost);
      if (!s.ok()) {
        return Status::InvalidArgument("measurements[" + std::to_string(i) +
                                       "]: " + s.message());
      }
      problem->AddResidualBlock(cost, loss, blocks->relative,
                                blocks->robot1[i].data(),
                                blocks->robot2[i].data());
    }
  }
  return Status::Ok();
}

// Marginal information of the relative pose from the problem's Jacobian:
// I_rr - I_rp I_pp^-1 I_pr over the sparse J^T J (the robot pose blocks form
// chains, so this is O(N)); the basis of the observability diagnosis. The
// relative pose's columns are multiplied by `relative_transform` first (the
// information in other coordinates of the relative pose, formed without
// cancellation).
bool MarginalInformation(ceres::Problem* problem, const Blocks& blocks,
                         const Eigen::Matrix3d& relative_transform,
                         Eigen::Matrix3d* information) {
  std::vector<double*> parameters = {const_cast<double*>(blocks.relative)};
  for (const auto* robot : {&blocks.robot1, &blocks.robot2}) {
    for (const auto& b : *robot) {
      if (!problem->IsParameterBlockConstant(b.data())) {
        parameters.push_back(const_cast<double*>(b.data()));
      }
    }
  }
  ceres::Problem::EvaluateOptions evaluate;
  evaluate.parameter_blocks = parameters;
  ceres::CRSMatrix crs;
  if (!problem->Evaluate(evaluate, nullptr, nullptr, nullptr, &crs)) {
    return false;
  }
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(crs.values.size());
  for (int r = 0; r < crs.num_rows; ++r) {
    Eigen::RowVector3d relative = Eigen::RowVector3d::Zero();
    bool touches_relative = false;
    for (int k = crs.rows[r]; k < crs.rows[r + 1]; ++k) {
      if (crs.cols[k] < 3) {
        relative(crs.cols[k]) = crs.values[k];
        touches_relative = true;
      } else {
        entries.emplace_back(r, crs.cols[k], crs.values[k]);
      }
    }
    if (touches_relative) {
      relative = relative * relative_transform;
      for (int c = 0; c < 3; ++c) entries.emplace_back(r, c, relative(c));
    }
  }
  Eigen::SparseMatrix<double> J(crs.num_rows, crs.num_cols);
  J.setFromTriplets(entries.begin(), entries.end());
  const Eigen::SparseMatrix<double> I = J.transpose() * J;
  const Eigen::Index rest = crs.num_cols - 3;
  Eigen::Matrix3d marginal = Eigen::MatrixXd(I.block(0, 0, 3, 3));
  if (rest > 0) {
    const Eigen::SparseMatrix<double> Ipp = I.block(3, 3, rest, rest);
    const Eigen::MatrixXd Ipr = Eigen::MatrixXd(I.block(3, 0, rest, 3));
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(Ipp);
    if (ldlt.info() != Eigen::Success) return false;
    marginal -= Ipr.transpose() * ldlt.solve(Ipr);
  }
  *information = 0.5 * (marginal + marginal.transpose());
  return information->allFinite();
}

// Stops Ceres once the relative pose block has stopped moving: with long
// odometry chains the far pose blocks converge slowly (Gauss-Newton is
// linear where ranges constrain them only tangentially), long after the
// relative pose has settled.
constexpr double kSettledMahalanobis2 = 1e-5;  // 0.3% of a sd
class RelativePoseConvergence : public ceres::IterationCallback {
 public:
  // `information` (may be nullptr): the relative pose's marginal
  // information; a step whose squared Mahalanobis length under it is below
  // kSettledMahalanobis2 also counts as small.
  RelativePoseConvergence(const double* relative, double length,
                          double tolerance, const Eigen::Matrix3d* information)
      : relative_(relative),
        length_(length),
        tolerance_(tolerance),
        information_(information) {
    std::copy(relative, relative + 3, previous_);
  }
  ceres::CallbackReturnType operator()(
      const ceres::IterationSummary& summary) override {
    if (!summary.step_is_successful) return ceres::SOLVER_CONTINUE;
    const double change =
        std::hypot(relative_[0] - previous_[0], relative_[1] - previous_[1]) /
            length_ +
        std::abs(WrapAngle(relative_[2] - previous_[2]));
    const Eigen::Vector3d step(relative_[0] - previous_[0],
                               relative_[1] - previous_[1],
                               WrapAngle(relative_[2] - previous_[2]));
    std::copy(relative_, relative_ + 3, previous_);
    if (summary.iteration == 0) return ceres::SOLVER_CONTINUE;
    const bool small = change < tolerance_ ||
                       (information_ != nullptr &&
                        step.dot(*information_ * step) < kSettledMahalanobis2);
    // Two small steps in a row, so one lucky step does not stop it.
    settled_ = small ? settled_ + 1 : 0;
    return settled_ >= 2 ? ceres::SOLVER_TERMINATE_SUCCESSFULLY
                         : ceres::SOLVER_CONTINUE;
  }

 private:
  const double* relative_;
  double previous_[3];
  double length_, tolerance_;
  const Eigen::Matrix3d* information_;
  int settled_ = 0;
};

// Without odometry: Gauss-Newton on (5) with the positions fixed, from
// `pose`, in plain Eigen (a few microseconds per start, against a Ceres
// solve's set-up). Used only to rank the starts; the answer still comes
// from Ceres. `whitening` is L^-1 for R = L L^T (correlated ranges) or empty.
double PolishWls(const std::vector<RangeMeasurement>& ms,
                 const Eigen::MatrixXd& whitening, Pose2* pose) {
  const Eigen::Index n = static_cast<Eigen::Index>(ms.size());
  auto evaluate = [&](const Pose2& x, Eigen::VectorXd* r, Eigen::MatrixXd* J) {
    r->resize(n);
    J->resize(n, 3);
    const Eigen::Matrix2d C = x.rotation();
    Eigen::Matrix2d JC;
    JC << -C(1, 0), -C(1, 1), C(0, 0), C(0, 1);
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::Vector2d w = x.translation() + C * ms[i].v - ms[i].u;
      const double d = std::max(w.norm(), 1e-12);
      const double scale = whitening.size() > 0 ? 1.0 : 1.0 / ms[i].sigma;
      (*r)(i) = scale * (d - ms[i].range);
      J->row(i) << scale * w.transpose() / d, scale * w.dot(JC * ms[i].v) / d;
    }
    if (whitening.size() > 0) {
      *r = whitening * *r;
      *J = whitening * *J;
    }
    return 0.5 * r->squaredNorm();
  };
  Eigen::VectorXd r;
  Eigen::MatrixXd J;
  double cost = evaluate(*pose, &r, &J);
  for (int it = 0; it < 30; ++it) {
    const Eigen::Vector3d step =
        (J.transpose() * J).ldlt().solve(-J.transpose() * r);
    if (!step.allFinite()) break;
    bool improved = false;
    for (double fraction = 1.0; fraction > 1e-3 && !improved; fraction *= 0.5) {
      const Pose2 next{pose->x + fraction * step(0),
                       pose->y + fraction * step(1),
                       WrapAngle(pose->theta + fraction * step(2))};
      Eigen::VectorXd next_r;
      Eigen::MatrixXd next_J;
      const double next_cost = evaluate(next, &next_r, &next_J);
      if (next_cost < cost) {
        improved = true;
        const double decrease = cost - next_cost;
        *pose = next;
        cost = next_cost;
        r.swap(next_r);
        J.swap(next_J);
        if (decrease <= 1e-14 * (1.0 + cost)) return cost;
      }
    }
    if (!improved) break;
  }
  return cost;
}

// First window of the refinement with odometry (see Refine).
constexpr int kFirstWindow = 64;

// Initial Dogleg trust region radius of the whole problem with odometry (in
// Ceres' Jacobian-scaled step units; see SolveWindow).
constexpr double kFullProblemTrustRegionRadius = 100.0;

// Initial values of the pose blocks from the current size up to `count`:
// the last one composed with the odometry increments (dead reckoning); the
// first pose is the odometry's own (exact).
void ExtendChains(const OdometryData& odometry, int count, Blocks* blocks) {
  for (int robot = 0; robot < 2; ++robot) {
    const std::vector<Pose2>& poses =
        robot == 0 ? odometry.chains[0].poses : odometry.chains[1].poses;
    std::vector<std::array<double, 3>>& b =
        robot == 0 ? blocks->robot1 : blocks->robot2;
    const int old = static_cast<int>(b.size());
    b.resize(count);
    for (int k = old; k < count; ++k) {
      Pose2 pose = poses[0];
      if (k > 0) {
        pose = Pose2{b[k - 1][0], b[k - 1][1], b[k - 1][2]}.Compose(
            Between(poses[k - 1], poses[k]));
      }
      b[k] = {pose.x, pose.y, pose.theta};
    }
  }
}

// One solved refinement problem; the problem points into the blocks.
struct RefinementSolution {
  std::unique_ptr<Blocks> blocks;
  std::unique_ptr<ceres::Problem> problem;  // destroyed before the blocks
  ceres::Solver::Summary summary;
};

// `relative_information` (may be nullptr): an estimate of the relative
// pose's marginal information for the stopping rule.
Status SolveWindow(const EstimationProblem& input,
                   const EstimatorOptions& options, int count,
                   std::unique_ptr<Blocks> blocks, RefinementSolution* out,
                   const Eigen::Matrix3d* relative_information = nullptr) {
  out->blocks = std::move(blocks);
  out->problem = std::make_unique<ceres::Problem>();
  const Status status = BuildProblem(input, options, count, out->blocks.get(),
                                     out->problem.get());
  if (!status.ok()) return status;
  ceres::Solver::Options solver_options = options.solver_options;
  if (input.has_odometry &&
      solver_options.linear_solver_type == ceres::DENSE_QR && count > 50) {
    solver_options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  }
  // The whole problem after the first window: left at the default
  // Levenberg-Marquardt from radius 1e12, the first Gauss-Newton steps from
  // the smoothed chains overshoot, the radius collapses (to ~1e6, damping the
  // weak directions of the far pose blocks) and then grows by only a few
  // percent per step, so the solve crawls and the relative pose is stopped
  // short of the optimum (up to a few percent of its standard deviation).
  // Dogleg bounds the step instead of damping it, and an unsuccessful step
  // costs only a residual evaluation (the factorisation is reused); from
  // radius 100 it stops closer to the optimum in fewer iterations (on the
  // benchmark's simulations: N = 1000 at the optimum, N = 10000 within 1% of
  // a standard deviation, with about half the iterations).
  if (input.has_odometry && count > kFirstWindow &&
      count == static_cast<int>(input.measurements.size()) &&
      solver_options.trust_region_strategy_type == ceres::LEVENBERG_MARQUARDT &&
      solver_options.initial_trust_region_radius ==
          EstimatorOptions::DefaultSolverOptions()
              .initial_trust_region_radius) {
    solver_options.trust_region_strategy_type = ceres::DOGLEG;
    solver_options.initial_trust_region_radius = kFullProblemTrustRegionRadius;
  }
  RelativePoseConvergence convergence(
      out->blocks->relative, LengthScale(input.measurements),
      options.relative_pose_tolerance, relative_information);
  if (input.has_odometry && options.relative_pose_tolerance > 0.0) {
    solver_options.update_state_every_iteration = true;
    solver_options.callbacks.push_back(&convergence);
  }
  ceres::Solve(solver_options, out->problem.get(), &out->summary);
  return Status::Ok();
}

// Local minima of the SD-WLS stage to start the refinement from: the WLS
// cost (5) can order nearby minima differently from (13).
constexpr int kMaxRefinementStarts = 12;

// chi2_3^-1(p): bisection on F(x) = erf(sqrt(x/2)) - sqrt(2x/pi) exp(-x/2).
double ChiSquare3Quantile(double p) {
  double lo = 0.0, hi = 200.0;
  for (int it = 0; it < 100; ++it) {
    const double x = 0.5 * (lo + hi);
    const double cdf = std::erf(std::sqrt(0.5 * x)) -
                       std::sqrt(2.0 * x / M_PI) * std::exp(-0.5 * x);
    (cdf < p ? lo : hi) = x;
  }
  return 0.5 * (lo + hi);
}

// The 3-sigma region of a 3-dof Gaussian: chi2_3^-1(0.9973).
constexpr double kThreeSigmaMahalanobis2 = 14.16;

// Two refined poses are the same minimum when they agree to this (translation
// over the ranges' RMS plus heading in radians).
constexpr double kSameMinimum = 1e-5;

double PoseDistance(const Pose2& a, const Pose2& b, double length) {
  return std::hypot(a.x - b.x, a.y - b.y) / length +
         std::abs(WrapAngle(a.theta - b.theta));
}

Pose2 RelativePose(const Blocks& blocks) {
  return Pose2{blocks.relative[0], blocks.relative[1],
               WrapAngle(blocks.relative[2])};
}

// Rigid formation: the best rigid fit u_i ~ R v_i + t (2-D Procrustes). Its
// RMS residual is returned; when it is ~0 every range is |t' + R' v_i - u_i|
// for one circle of poses (R' = R, t' on a circle around t), and the ranges
// cannot tell them apart.
double RigidFormationResidual(const std::vector<RangeMeasurement>& ms) {
  Eigen::Vector2d mean_u = Eigen::Vector2d::Zero(),
                  mean_v = Eigen::Vector2d::Zero();
  for (const RangeMeasurement& m : ms) {
    mean_u += m.u;
    mean_v += m.v;
  }
  mean_u /= static_cast<double>(ms.size());
  mean_v /= static_cast<double>(ms.size());
  double dot = 0.0, cross = 0.0;
  for (const RangeMeasurement& m : ms) {
    const Eigen::Vector2d a = m.u - mean_u, b = m.v - mean_v;
    dot += a.dot(b);
    cross += a.y() * b.x() - a.x() * b.y();
  }
  const Eigen::Matrix2d R =
      Eigen::Rotation2Dd(std::atan2(cross, dot)).toRotationMatrix();
  double sum = 0.0;
  for (const RangeMeasurement& m : ms) {
    sum += (m.u - mean_u - R * (m.v - mean_v)).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(ms.size()));
}

Status CheckRigidFormation(const EstimationProblem& problem,
                           const EstimatorOptions& options) {
  if (!(options.rigid_formation_sigmas > 0.0)) return Status::Ok();
  const std::vector<RangeMeasurement>& ms = problem.measurements;
  double variance = 0.0;
  for (size_t i = 0; i < ms.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    variance += problem.has_range_covariance ? problem.range_covariance(k, k)
                                             : ms[i].sigma * ms[i].sigma;
  }
  const double sigma = std::sqrt(variance / static_cast<double>(ms.size()));
  const double residual = RigidFormationResidual(ms);
  if (residual < options.rigid_formation_sigmas * sigma) {
    char buffer[160];
    std::snprintf(buffer, sizeof(buffer),
                  "the robots moved in rigid formation (u_i = R v_i + t up to "
                  "%.3g m RMS, below %.3g range sigmas of %.3g m)",
                  residual, options.rigid_formation_sigmas, sigma);
    return Status::Unobservable(
        std::string(buffer) +
        ": the ranges do not determine the translation (the bearing from "
        "robot 1 to robot 2 is lost); the robots must move differently from "
        "each other between measurements");
  }
  return Status::Ok();
}

// Measurements repeated at the same pair of places (u_i, v_i) carry one
// equation between them; fewer than three distinct pairs leave a family of
// poses (the SD-WLS system (13) is then singular).
Status CheckDistinctPlaces(const std::vector<RangeMeasurement>& ms) {
  double scale = 0.0;
  for (const RangeMeasurement& m : ms) {
    scale = std::max({scale, m.u.cwiseAbs().maxCoeff(),
                      m.v.cwiseAbs().maxCoeff(), std::abs(m.range)});
  }
  const double tol = 1e-9 * std::max(scale, 1e-300);
  std::vector<size_t> distinct;
  for (size_t i = 0; i < ms.size() && distinct.size() < 3; ++i) {
    bool known = false;
    for (size_t j : distinct) {
      known = known || ((ms[i].u - ms[j].u).norm() <= tol &&
                        (ms[i].v - ms[j].v).norm() <= tol);
    }
    if (!known) distinct.push_back(i);
  }
  if (distinct.size() >= 3) return Status::Ok();
  return Status::Unobservable(
      "the measurements were taken at only " + std::to_string(distinct.size()) +
      " distinct pairs of places (u_i, v_i): each pair gives one distance "
      "equation, so the translation and rotation are not determined; "
      "measure at three or more places along more varied motion");
}

// What is known about one refined minimum: its marginal covariance and
// information, and whether they determine the pose.
struct Uncertainty {
  bool has_covariance = false;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  bool have_information = false;
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero();
  Eigen::Vector3d eigenvalues = Eigen::Vector3d::Zero();  // scaled, ascending
  bool observable = true;
  std::string why;  // when not observable
};

// Covariance from Ceres; the observability check uses its inverse, the
// marginal information of the relative pose. When there is no covariance
// (switched off, or Ceres finds the Jacobian rank deficient) the marginal
// information is formed from the sparse Jacobian instead.
Uncertainty ComputeUncertainty(const EstimationProblem& input,
                               const EstimatorOptions& options,
                               const RefinementSolution& solution) {
  Uncertainty u;
  const Blocks& blocks = *solution.blocks;
  ceres::Problem* problem = solution.problem.get();
  const double length = LengthScale(input.measurements);
  // The checks are made on x' = (p + C v_mean, theta), the pose of robot
  // 2's mean position: in (p, theta) about a frame origin far from the data
  // the heading and translation are nearly collinear and the matrices lose
  // digits as (distance / spread)^2. A = dx'/dx.
  Eigen::Vector2d v_mean = Eigen::Vector2d::Zero();
  for (const RangeMeasurement& m : input.measurements) v_mean += m.v;
  v_mean /= static_cast<double>(input.measurements.size());
  const Eigen::Vector2d Cv =
      Eigen::Rotation2Dd(blocks.relative[2]).toRotationMatrix() * v_mean;
  Eigen::Matrix3d A = Eigen::Matrix3d::Identity();
  A(0, 2) = -Cv.y();
  A(1, 2) = Cv.x();
  Eigen::Matrix3d A_inverse = Eigen::Matrix3d::Identity();
  A_inverse(0, 2) = Cv.y();
  A_inverse(1, 2) = -Cv.x();
  Eigen::Matrix3d centred;  // information in x'
  bool covariance_from_ceres = false;
  if (options.compute_covariance) {
    ceres::Covariance::Options covariance_options;
    covariance_options.algorithm_type =
        input.has_odometry && input.measurements.size() > kMaxDenseCovariance
            ? ceres::SPARSE_QR
            : ceres::DENSE_SVD;
    ceres::Covariance covariance(covariance_options);
    std::vector<std::pair<const double*, const double*>> pairs = {
        {blocks.relative, blocks.relative}};
    if (covariance.Compute(pairs, problem)) {
      double c[9];
      covariance.GetCovarianceBlockInTangentSpace(blocks.relative,
                                                  blocks.relative, c);
      u.covariance =
          Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(c);
      u.covariance = 0.5 * (u.covariance + u.covariance.transpose());
      const Eigen::Matrix3d P = A * u.covariance * A.transpose();
      Eigen::LDLT<Eigen::Matrix3d> ldlt(P);
      if (ldlt.info() == Eigen::Success && ldlt.isPositive()) {
        centred = ldlt.solve(Eigen::Matrix3d::Identity());
        centred = 0.5 * (centred + centred.transpose());
        covariance_from_ceres = u.have_information = centred.allFinite();
      }
    }
  }
  // Otherwise (switched off, or Ceres finds the Jacobian too ill-conditioned
  // in x) from the sparse Jacobian in x'.
  if (!u.have_information) {
    u.have_information =
        MarginalInformation(problem, blocks, A_inverse, &centred);
  }
  bool covariance_failed = false;
  if (u.have_information) {
    u.information = A.transpose() * centred * A;
    if (options.compute_covariance && !covariance_from_ceres) {
      Eigen::LDLT<Eigen::Matrix3d> ldlt(centred);
      covariance_failed = !(ldlt.info() == Eigen::Success && ldlt.isPositive());
      if (!covariance_failed) {
        u.covariance = A_inverse * ldlt.solve(Eigen::Matrix3d::Identity()) *
                       A_inverse.transpose();
        u.covariance = 0.5 * (u.covariance + u.covariance.transpose());
      }
    }
    u.has_covariance = options.compute_covariance && !covariance_failed &&
                       u.covariance.allFinite();
  } else {
    covariance_failed = true;
  }
  u.observable = !covariance_failed;
  if (u.have_information) {
    // Scaled so that translation (over L) and heading are comparable; the
    // scaled covariance is the inverse of D I' D.
    const Eigen::Matrix3d D = Eigen::Vector3d(length, length, 1.0).asDiagonal();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(D * centred * D);
    u.eigenvalues = eig.eigenvalues();
    const double top = std::max(u.eigenvalues(2), 1e-300);
    const double weakest = u.eigenvalues(0);
    const Eigen::Vector3d v = eig.eigenvectors().col(0);
    const double translation = v.head<2>().norm(), rotation = std::abs(v(2));
    const std::string direction =
        rotation > 0.9      ? "the rotation"
        : translation > 0.9 ? "the translation"
                            : "a combination of translation and rotation";
    const double max_sd = options.max_standard_deviation;
    if (!(weakest > kMinReciprocalCondition * top)) {
      u.observable = false;
      u.why = "the information matrix leaves " + direction + " undetermined";
    } else if (std::isfinite(max_sd) && weakest * max_sd * max_sd < 1.0) {
      u.observable = false;
      char buffer[200];
      std::snprintf(buffer, sizeof(buffer),
                    " is only weakly determined: its standard deviation is "
                    "%.3g (heading in rad, translation over the range RMS "
                    "%.3g m), above max_standard_deviation %.3g",
                    1.0 / std::sqrt(weakest), length, max_sd);
      u.why = direction + buffer;
    }
  } else if (!u.observable) {
    u.why = "the information matrix leaves some direction undetermined";
  }
  if (!u.observable) {
    u.has_covariance = false;
    u.covariance.setZero();
  }
  return u;
}

// Sorts by cost and drops repeats of the same minimum.
void SortAndMerge(std::vector<RefinementSolution>* solutions, double length) {
  std::sort(solutions->begin(), solutions->end(),
            [](const RefinementSolution& a, const RefinementSolution& b) {
              return a.summary.final_cost < b.summary.final_cost;
            });
  std::vector<RefinementSolution> merged;
  for (RefinementSolution& s : *solutions) {
    bool known = false;
    for (const RefinementSolution& m : merged) {
      known =
          known || PoseDistance(RelativePose(*s.blocks),
                                RelativePose(*m.blocks), length) < kSameMinimum;
    }
    if (!known) merged.push_back(std::move(s));
  }
  *solutions = std::move(merged);
}

// Keeps the solutions whose cost is within the ambiguity threshold of the
// first (the best) one; 2 dJ < threshold, with J = 1/2 sum r^2.
template <typename T, typename Cost>
void KeepNearOptimal(double threshold, Cost cost, std::vector<T>* items) {
  if (items->empty()) return;
  const double best = cost(items->front());
  std::vector<T> kept;
  for (T& item : *items) {
    if (kept.empty() || 2.0 * (cost(item) - best) < threshold) {
      kept.push_back(std::move(item));
    }
  }
  *items = std::move(kept);
}

// Ranges rejected by the outlier stage with odometry (see
// EstimateWithOutlierRejection): kept in the problem with an inflated sigma,
// and readmitted when the refined solution fits them within `bound` of
// their own sigma (the RANSAC classification judges them at dead-reckoned
// positions, so it also rejects a few clean ranges, often the early,
// informative ones).
struct Readmission {
  std::vector<int> rejected;   // ascending
  std::vector<double> sigmas;  // their own sigmas
  double bound = 0.0;          // |whitened residual| for an inlier
};

// The rejected ranges that the solution fits within the bound.
std::vector<int> Readmitted(const EstimationProblem& input,
                            const Readmission& readmission,
                            const Blocks& blocks) {
  std::vector<int> readmitted;
  if (blocks.robot1.size() != input.measurements.size()) return readmitted;
  const Eigen::Vector2d p(blocks.relative[0], blocks.relative[1]);
  const Eigen::Matrix2d C =
      Eigen::Rotation2Dd(blocks.relative[2]).toRotationMatrix();
  for (size_t k = 0; k < readmission.rejected.size(); ++k) {
    const int i = readmission.rejected[k];
    const Eigen::Vector2d u(blocks.robot1[i][0], blocks.robot1[i][1]);
    const Eigen::Vector2d v(blocks.robot2[i][0], blocks.robot2[i][1]);
    const double r = (input.measurements[i].range - (p + C * v - u).norm()) /
                     readmission.sigmas[k];
    if (std::abs(r) <= readmission.bound) readmitted.push_back(i);
  }
  return readmitted;
}

void Refine(const EstimationProblem& input, const EstimatorOptions& options,
            const Readmission* readmission, EstimateResult* result) {
  // With readmitted ranges, the problem with their own sigmas back.
  EstimationProblem restored;
  const EstimationProblem* problem_in_use = &input;
  if (readmission != nullptr) result->outliers = readmission->rejected;
  bool readmission_done = false;
  // Readmits the rejected ranges that `at` fits; true when any was.
  auto readmit = [&](const Blocks& at) {
    readmission_done = true;
    const std::vector<int> readmitted = Readmitted(input, *readmission, at);
    result->outliers.clear();
    std::set_difference(readmission->rejected.begin(),
                        readmission->rejected.end(), readmitted.begin(),
                        readmitted.end(), std::back_inserter(result->outliers));
    if (readmitted.empty()) return false;
    restored = input;
    for (size_t k = 0; k < readmission->rejected.size(); ++k) {
      const int i = readmission->rejected[k];
      if (std::binary_search(readmitted.begin(), readmitted.end(), i)) {
        restored.measurements[i].sigma = readmission->sigmas[k];
      }
    }
    problem_in_use = &restored;
    return true;
  };
  const auto start = Clock::now();
  const double length = LengthScale(input.measurements);
  // 2 dJ below this: a minimum the data cannot reject (0: only exact ties).
  const double threshold =
      options.ambiguity_probability > 0.0
          ? ChiSquare3Quantile(options.ambiguity_probability)
          : 0.0;
  // Starts: the last stage's answer, then the local minima of every SD-WLS
  // stage, latest stage first (the relinearised pass can prefer a wrong
  // minimum when odometry has drifted; pass 1's are then still tried).
  std::vector<Pose2> starts = {result->pose};
  for (auto stage = result->stages.rbegin(); stage != result->stages.rend();
       ++stage) {
    for (const SdWlsStationaryPoint& sp : stage->candidates) {
      if (static_cast<int>(starts.size()) >= kMaxRefinementStarts) break;
      if (!sp.is_minimum) continue;
      bool known = false;
      for (const Pose2& q : starts) {
        known = known || PoseDistance(sp.pose, q, 1.0) < 1e-9;
      }
      if (!known) starts.push_back(sp.pose);
    }
  }

  // Without odometry and robust loss, the starts are ranked by a cheap
  // polish on (5), and Ceres refines only the distinct minima within the
  // ambiguity threshold of the best (ties within 1e-6 when it is off).
  //
  // A safety net for the polynomial solver: on near-degenerate instances
  // (little motion, noise-free data) its roots cluster and it can miss the
  // global minimum without failing; with heavy noise the minimum of (13) can
  // lead to a non-global one of (5). The best kGridStarts poses of the
  // heading grid are ranked too when N <= kGridStartsUpTo, or when the best
  // polished SD-WLS minimum fits worse than chance (2 J above the 0.999
  // chi-square quantile with N - 3 degrees of freedom).
  if (!input.has_odometry && options.loss == RobustLossType::kNone) {
    Eigen::MatrixXd whitening;
    if (input.has_range_covariance) {
      const Eigen::Index m = input.range_covariance.rows();
      whitening = input.range_covariance.llt().matrixL().solve(
          Eigen::MatrixXd::Identity(m, m));
    }
    std::vector<std::pair<double, Pose2>> ranked;
    auto rank = [&](Pose2 p) {
      const double cost = PolishWls(input.measurements, whitening, &p);
      if (!std::isfinite(cost)) return;
      for (const auto& r : ranked) {
        if (PoseDistance(r.second, p, length) < kSameMinimum) return;
      }
      ranked.emplace_back(cost, p);
    };
    for (const Pose2& p : starts) rank(p);
    const int n = static_cast<int>(input.measurements.size());
    double best = std::numeric_limits<double>::infinity();
    for (const auto& r : ranked) best = std::min(best, r.first);
    const bool grid_seeded = std::any_of(
        result->stages.begin(), result->stages.end(),
        [](const EstimateStage& s) { return s.name == "heading_grid"; });
    if (options.initializer == InitializerType::kSdWls && !grid_seeded &&
        (n <= kGridStartsUpTo ||
         !(2.0 * best <= ChiSquareQuantile999(std::max(n - 3, 1))))) {
      const EstimateStage grid = HeadingGridStage(input);
      for (size_t k = 0; k < grid.candidates.size() && k < kGridStarts; ++k) {
        rank(grid.candidates[k].pose);
      }
    }
    std::sort(ranked.begin(), ranked.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    if (!ranked.empty()) {
      const double keep = std::max(threshold, 2e-6 * ranked.front().first);
      KeepNearOptimal(
          keep, [](const auto& r) { return r.first; }, &ranked);
      starts.clear();
      for (const auto& r : ranked) starts.push_back(r.second);
    }
  }

  // With odometry the chains would start from dead reckoning, which over
  // many measurements drifts far from the optimum (Gauss-Newton can then end
  // in a wrong local minimum). So the starts are compared on the first
  // kFirstWindow measurements (dead reckoning is close there); then the
  // whole problem is solved from the best ones, with the chains initialised
  // by a Kalman smoother that holds the relative pose fixed.
  const int n = static_cast<int>(input.measurements.size());
  const int count = input.has_odometry ? std::min(n, kFirstWindow) : n;
  std::vector<RefinementSolution> solutions;
  int iterations = 0;
  std::string failure;
  // Keeps a solve whose solution Ceres calls usable.
  auto keep_usable = [&](RefinementSolution&& solved,
                         std::vector<RefinementSolution>* kept) {
    iterations += static_cast<int>(solved.summary.iterations.size());
    if (!solved.summary.IsSolutionUsable()) {
      failure = solved.summary.message;
      return;
    }
    kept->push_back(std::move(solved));
  };
  // Best first, repeats merged, only those within the ambiguity threshold.
  auto rank_solutions = [&](std::vector<RefinementSolution>* ranked) {
    SortAndMerge(ranked, length);
    KeepNearOptimal(
        threshold,
        [](const RefinementSolution& s) { return s.summary.final_cost; },
        ranked);
  };
  for (const Pose2& initial : starts) {
    auto blocks = std::make_unique<Blocks>();
    blocks->relative[0] = initial.x;
    blocks->relative[1] = initial.y;
    blocks->relative[2] = initial.theta;
    if (input.has_odometry) ExtendChains(input.odometry, count, blocks.get());
    RefinementSolution candidate;
    result->status =
        SolveWindow(input, options, count, std::move(blocks), &candidate);
    if (!result->status.ok()) return;
    keep_usable(std::move(candidate), &solutions);
  }
  rank_solutions(&solutions);
  if (!solutions.empty() && count < n) {
    std::vector<double> variances(n);
    for (int i = 0; i < n; ++i) {
      const RangeMeasurement& m = input.measurements[i];
      variances[i] = input.has_range_covariance ? input.range_covariance(i, i)
                                                : m.sigma * m.sigma;
    }
    std::vector<double> sigmas(n);
    for (int i = 0; i < n; ++i) sigmas[i] = std::sqrt(variances[i]);
    const std::unique_ptr<ceres::LossFunction> loss(
        internal::MakeLoss(options.loss, options.loss_scale));
    std::vector<RefinementSolution> full_solutions;
    for (const RefinementSolution& window : solutions) {
      auto blocks = std::make_unique<Blocks>();
      std::copy(window.blocks->relative, window.blocks->relative + 3,
                blocks->relative);
      std::vector<Pose2> robot1, robot2;
      internal::SmoothOdometryChains(
          input, variances, RelativePose(*window.blocks), &robot1, &robot2);
      // Then the O(N) Levenberg-Marquardt on the chains and the relative
      // pose (independent ranges only); its estimate of the relative pose's
      // marginal information lets the Ceres solve stop once the relative
      // pose moves by less than 0.3% of a standard deviation per step.
      Eigen::Matrix3d chain_information;
      bool have_chain_information = false;
      if (!input.has_range_covariance) {
        internal::ChainRefinementOptions chain_options;
        chain_options.relative_pose_tolerance = options.relative_pose_tolerance;
        if (!(options.relative_pose_tolerance > 0.0)) {
          chain_options.relative_pose_mahalanobis_tolerance = 0.0;
        }
        chain_options.length_scale = length;
        Pose2 relative = RelativePose(*window.blocks);
        const internal::ChainRefinementSummary chains =
            internal::RefineOdometryChains(input, sigmas, loss.get(),
                                           chain_options, &relative, &robot1,
                                           &robot2);
        if (chains.ok) {
          blocks->relative[0] = relative.x;
          blocks->relative[1] = relative.y;
          blocks->relative[2] = relative.theta;
          chain_information = chains.relative_information;
          have_chain_information = chains.has_relative_information;
        }
      }
      for (int k = 0; k < n; ++k) {
        blocks->robot1.push_back({robot1[k].x, robot1[k].y, robot1[k].theta});
        blocks->robot2.push_back({robot2[k].x, robot2[k].y, robot2[k].theta});
      }
      // Readmission at the best window's chain solve (near the optimum).
      if (readmission != nullptr && !readmission_done) readmit(*blocks);
      RefinementSolution full;
      result->status =
          SolveWindow(*problem_in_use, options, n, std::move(blocks), &full,
                      have_chain_information ? &chain_information : nullptr);
      if (!result->status.ok()) return;
      keep_usable(std::move(full), &full_solutions);
    }
    solutions = std::move(full_solutions);
    rank_solutions(&solutions);
  }
  // Readmission without a chain solve (N <= kFirstWindow): the ranges the
  // best solution fits go back in with their own sigmas, and every solution
  // is solved again from where it is.
  if (readmission != nullptr && !readmission_done && !solutions.empty() &&
      readmit(*solutions.front().blocks)) {
    std::vector<RefinementSolution> resolved;
    for (const RefinementSolution& solution : solutions) {
      RefinementSolution again;
      result->status =
          SolveWindow(*problem_in_use, options, n,
                      std::make_unique<Blocks>(*solution.blocks), &again);
      if (!result->status.ok()) return;
      keep_usable(std::move(again), &resolved);
    }
    solutions = std::move(resolved);
    rank_solutions(&solutions);
  }
  if (solutions.empty()) {
    result->status = Status::SolverFailure(
        "Ceres refinement failed from every start: " + failure);
    return;
  }
  const RefinementSolution& best = solutions.front();
  const ceres::Solver::Summary& summary = best.summary;
  result->termination = summary.termination_type;
  result->iterations = iterations;
  result->ceres_brief_report = summary.BriefReport();
  result->pose = RelativePose(*best.blocks);
  result->cost = summary.final_cost;  // 1/2 sum of squared whitened residuals
  EstimateStage stage;
  stage.name = "refine";
  stage.pose = result->pose;
  stage.cost = result->cost;

  // The best minimum's uncertainty, then the alternatives': those inside the
  // best one's 3-sigma region are the same answer.
  const Uncertainty u = ComputeUncertainty(*problem_in_use, options, best);
  result->has_covariance = u.has_covariance;
  result->covariance = u.covariance;
  result->information_eigenvalues = u.eigenvalues;
  result->minima.push_back(
      {result->pose, result->cost, u.has_covariance, u.covariance});
  std::string unobservable = u.observable ? "" : u.why;
  for (size_t k = 1; k < solutions.size(); ++k) {
    const Pose2 pose = RelativePose(*solutions[k].blocks);
    if (u.have_information && u.observable) {
      Eigen::Vector3d d(pose.x - result->pose.x, pose.y - result->pose.y,
                        WrapAngle(pose.theta - result->pose.theta));
      if (d.dot(u.information * d) < kThreeSigmaMahalanobis2) continue;
    }
    const Uncertainty alternative =
        ComputeUncertainty(*problem_in_use, options, solutions[k]);
    if (!alternative.observable && unobservable.empty()) {
      unobservable =
          "at a near-optimal alternative minimum, " + alternative.why;
    }
    result->minima.push_back({pose, solutions[k].summary.final_cost,
                              alternative.has_covariance,
                              alternative.covariance});
  }
  if (!unobservable.empty()) {
    result->has_covariance = false;
    result->covariance.setZero();
    for (EstimateMinimum& m : result->minima) {
      m.has_covariance = false;
      m.covariance.setZero();
    }
    result->status = Status::Unobservable(
        "the pose is not fully observable: " + unobservable +
        "; the robots must move more (both of them, not in rigid formation) "
        "between measurements");
  } else if (result->minima.size() > 1) {
    char buffer[200];
    std::snprintf(buffer, sizeof(buffer),
                  "%zu local minima explain the ranges about equally well (2 "
                  "dJ = %.3g to the next, below %.3g, the chi-square "
                  "quantile at ambiguity_probability %.3g)",
                  result->minima.size(),
                  2.0 * (result->minima[1].cost - result->minima[0].cost),
                  threshold, options.ambiguity_probability);
    result->status = Status::Ambiguous(
        std::string(buffer) +
        "; see the minima, best first, each with its covariance; more "
        "measurements or more motion will separate them");
  }
  stage.seconds = SecondsSince(start);
  result->stages.push_back(stage);
}
bool IsDiagonal(const Eigen::MatrixXd& R) {
  return (R - Eigen::MatrixXd(R.diagonal().asDiagonal()))
             .cwiseAbs()
             .maxCoeff() == 0.0;
}

EstimateResult EstimateWithReadmission(const EstimationProblem& problem,
                                       const EstimatorOptions& options,
                                       const Readmission* readmission);

// With odometry the positions u_i, v_i are dead-reckoned, and over a long
// run they drift far beyond the range noise. So the ranges are judged window
// by window (kOutlierWindow consecutive measurements), each in the robots'
// frames at the window's first measurement: there the dead-reckoned
// positions are precise, and the window's own relative pose absorbs the
// drift before it. Each range is judged against sigma_eff,i^2 = sigma_i^2 +
// lmax(P_u,i) + lmax(P_v,i), the most that the position covariances
// (propagated from the window's first pose, odometry.h) can add along any
// range direction. O(N). `pose` is the first window's (frames {1}, {2}).
// Shorter windows judge late ranges against less drift (at 3 s per range,
// 10% NLOS over 300 ranges: 87% found with 64, 93% with 32, 98% with 16),
// longer ones give RANSAC more ranges and motion per window.
constexpr int kOutlierWindow = 32;

// `unjudged_windows`: windows without a consensus, whose ranges all stay.
OutlierRejectionResult RejectOutliersAlongChains(
    const OdometryData& odo, const std::vector<RangeMeasurement>& ms,
    const OutlierRejectionOptions& options, int* unjudged_windows) {
  *unjudged_windows = 0;
  const int n = static_cast<int>(ms.size());
  OutlierRejectionResult merged;
  merged.ran = true;
  merged.whitened_residuals.assign(n, 0.0);
  for (int a = 0; a < n;) {
    int b = std::min(n, a + kOutlierWindow);
    if (n - b < kOutlierWindow / 2) b = n;  // no short last window
    std::vector<RangeMeasurement> window(ms.begin() + a, ms.begin() + b);
    OutlierRejectionOptions window_options = options;
    window_options.effective_sigmas.clear();
    for (int robot = 0; robot < 2; ++robot) {
      const std::vector<Pose2>& poses =
          robot == 0 ? odo.chains[0].poses : odo.chains[1].poses;
      const std::vector<Eigen::Matrix3d>& covariances =
          robot == 0 ? odo.chains[0].increment_covariances
                     : odo.chains[1].increment_covariances;
      const Pose2 anchor_inverse = poses[a].Inverse();
      Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
      for (int k = a; k < b; ++k) {
        RangeMeasurement& m = window[k - a];
        Eigen::Vector2d& position = robot == 0 ? m.u : m.v;
        position = anchor_inverse.Transform(position);
        if (robot == 0) {
          window_options.effective_sigmas.push_back(
              options.effective_sigmas.empty() ? m.sigma
                                               : options.effective_sigmas[k]);
        }
        if (k > a) {
          const Eigen::Matrix3d F =
              OdometryErrorTransition(poses[k - 1], poses[k]);
          const Eigen::Matrix3d G = OdometryNoiseInput(poses[k - 1]);
          P = F * P * F.transpose() + G * covariances[k - 1] * G.transpose();
          P = 0.5 * (P + P.transpose()).eval();
          const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(
              P.topLeftCorner<2, 2>(), Eigen::EigenvaluesOnly);
          double& sigma = window_options.effective_sigmas[k - a];
          sigma =
              std::sqrt(sigma * sigma + std::max(eig.eigenvalues()(1), 0.0));
        }
      }
    }
    // Position covariances too large to propagate: these ranges cannot be
    // judged against dead reckoning, and all stay.
    const bool judgeable = std::all_of(
        window_options.effective_sigmas.begin(),
        window_options.effective_sigmas.end(),
        [](double sigma) { return std::isfinite(sigma) && sigma > 0.0; });
    if (!judgeable) {
      for (int k = a; k < b; ++k) merged.inliers.push_back(k);
      a = b;
      continue;
    }
    const OutlierRejectionResult r = RejectOutliers(window, window_options);
    if (!r.status.ok() && r.inconsistent) {
      // No consensus in this window: too little motion in it for the
      // minimal solutions, or many outliers. The ranges cannot be judged
      // here; all stay, and the caller bounds their influence with a robust
      // loss (a whole run is not refused for one window).
      for (int k = a; k < b; ++k) merged.inliers.push_back(k);
      ++*unjudged_windows;
      a = b;
      continue;
    }
    if (!r.status.ok()) {
      merged.status =
          Status(r.status.code(), "measurements " + std::to_string(a) + " to " +
                                      std::to_string(b - 1) + ": " +
                                      r.status.message());
      return merged;
    }
    if (a == 0) {
      merged.hypothesis = r.hypothesis;
      merged.pose = r.pose;
      merged.threshold = r.threshold;
    }
    for (int i : r.inliers) merged.inliers.push_back(a + i);
    for (int i : r.outliers) merged.outliers.push_back(a + i);
    if (r.ran) {
      for (int k = a; k < b; ++k) {
        merged.whitened_residuals[k] = r.whitened_residuals[k - a];
      }
    }
    merged.hypotheses_tried += r.hypotheses_tried;
    merged.degenerate_subsets += r.degenerate_subsets;
    merged.poses_scored += r.poses_scored;
    merged.refits += r.refits;
    a = b;
  }
  std::sort(merged.inliers.begin(), merged.inliers.end());
  std::sort(merged.outliers.begin(), merged.outliers.end());
  merged.threshold = InlierThresholdSigmas(options.inlier_probability);
  return merged;
}

// With odometry a rejected range keeps its place in the pose chains (the
// first pose defines the frame, and the chains need a pose at every
// measurement time) but its sigma becomes this many times the largest
// range sigma: a weight 1e-6 of any inlier's, nothing to the estimate.
constexpr double kRejectedSigmaFactor = 1e3;

// Outlier rejection, then the pipeline on the inliers (see
// EstimatorOptions::outlier_rejection). Input already validated.
EstimateResult EstimateWithOutlierRejection(const EstimationProblem& problem,
                                            const EstimatorOptions& options) {
  const auto start = Clock::now();
  std::vector<RangeMeasurement> ms = problem.measurements;
  if (problem.has_range_covariance) {
    for (size_t i = 0; i < ms.size(); ++i) {
      const Eigen::Index k = static_cast<Eigen::Index>(i);
      ms[i].sigma = std::sqrt(problem.range_covariance(k, k));
    }
  }
  int unjudged_windows = 0;
  const OutlierRejectionResult rejection =
      problem.has_odometry ? RejectOutliersAlongChains(
                                 problem.odometry, ms,
                                 options.outlier_rejection, &unjudged_windows)
                           : RejectOutliers(ms, options.outlier_rejection);
  EstimateResult result;
  if (!rejection.status.ok() && rejection.inconsistent &&
      rejection.poses_scored == 0) {
    // No triple has a real minimal solution: degenerate motion rather than
    // outliers; the pipeline's own checks say what is wrong.
    EstimatorOptions inner = options;
    inner.outlier_rejection.enabled = false;
    return Estimate(problem, inner);
  }
  if (!rejection.status.ok()) {
    result.status = Status(rejection.status.code(),
                           "outlier rejection: " + rejection.status.message());
    return result;
  }
  EstimateStage stage;
  stage.name = "outlier_rejection";
  stage.pose = rejection.pose;
  for (int i : rejection.inliers) {
    const double r = rejection.whitened_residuals[i];
    stage.cost += 0.5 * r * r;
  }
  stage.seconds = SecondsSince(start);

  EstimationProblem inliers;
  if (problem.has_odometry) {
    inliers = problem;
    inliers.has_range_covariance = false;  // diagonal: the sigmas in ms
    inliers.range_covariance.resize(0, 0);
    inliers.measurements = ms;
    double largest = 0.0;
    for (const RangeMeasurement& m : ms) largest = std::max(largest, m.sigma);
    for (int i : rejection.outliers) {
      inliers.measurements[i].sigma = kRejectedSigmaFactor * largest;
    }
  } else {
    for (int i : rejection.inliers) inliers.measurements.push_back(ms[i]);
  }
  EstimatorOptions inner = options;
  inner.outlier_rejection.enabled = false;
  // Checked on all the ranges with their own sigmas already; the inflated
  // sigmas would swamp its RMS sigma.
  if (problem.has_odometry) inner.rigid_formation_sigmas = 0.0;
  // Without odometry the rejected ranges are dropped and a robust loss
  // guards against any that were missed. With odometry they stay in with
  // weight 1e-6 and are readmitted when the solution fits them: over long
  // runs clean ranges are rejected at the nominal rate (0.1%), so some
  // always are, and a robust loss would change the estimator on clean data;
  // only windows without a consensus (unjudged) bring the robust loss in.
  if (((!problem.has_odometry && !rejection.outliers.empty()) ||
       unjudged_windows > 0) &&
      inner.loss == RobustLossType::kNone) {
    inner.loss = RobustLossType::kHuber;
  }
  if (problem.has_odometry && !rejection.outliers.empty()) {
    Readmission readmission;
    readmission.rejected = rejection.outliers;
    for (int i : rejection.outliers) readmission.sigmas.push_back(ms[i].sigma);
    readmission.bound = rejection.threshold;
    result = EstimateWithReadmission(inliers, inner, &readmission);
    // Refine leaves the ranges still rejected in result.outliers.
    if (!options.refine) result.outliers = rejection.outliers;
  } else {
    result = Estimate(rejection.outliers.empty() ? problem : inliers, inner);
    result.outliers = rejection.outliers;
  }
  result.stages.insert(result.stages.begin(), stage);
  return result;
}

}  // namespace

OutlierRejectionOptions EstimatorOptions::DefaultOutlierRejection() {
  OutlierRejectionOptions o;
  o.refit = OutlierRefit::kGaussNewton;
  return o;
}

ceres::Solver::Options EstimatorOptions::DefaultSolverOptions() {
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.max_num_iterations = 100;
  o.function_tolerance = 1e-12;
  o.gradient_tolerance = 1e-12;
  o.parameter_tolerance = 1e-12;
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  o.num_threads = 1;
  // Start as Gauss-Newton: the initial pose is already near the optimum,
  // and Ceres' default (1e4) damps the weak directions of long odometry
  // chains for tens of iterations. Failed steps still shrink the region.
  o.initial_trust_region_radius = 1e12;
  return o;
}

bool EstimatorOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& message) {
    if (error != nullptr) *error = message;
    return false;
  };
  if (initializer == InitializerType::kCustom &&
      custom_initializer == nullptr) {
    return fail("initializer is kCustom but custom_initializer is null");
  }
  if (initializer == InitializerType::kGiven &&
      (!std::isfinite(initial_pose.x) || !std::isfinite(initial_pose.y) ||
       !std::isfinite(initial_pose.theta))) {
    return fail("initial_pose is not finite");
  }
  if (!(ambiguity_probability >= 0.0 && ambiguity_probability < 1.0)) {
    return fail("ambiguity_probability must be in [0, 1)");
  }
  if (!(max_standard_deviation > 0.0)) {
    return fail("max_standard_deviation must be > 0 (inf to switch it off)");
  }
  if (!(rigid_formation_sigmas >= 0.0 &&
        std::isfinite(rigid_formation_sigmas))) {
    return fail("rigid_formation_sigmas must be finite and >= 0");
  }
  if (!(relative_pose_tolerance >= 0.0)) {
    return fail("relative_pose_tolerance must be >= 0");
  }
  if (loss != RobustLossType::kNone &&
      !(loss_scale > 0.0 && std::isfinite(loss_scale))) {
    return fail("loss_scale must be finite and > 0");
  }
  std::string sdwls_error;
  if (!sdwls.IsValid(&sdwls_error)) return fail("sdwls: " + sdwls_error);
  std::string rejection_error;
  if (!outlier_rejection.IsValid(&rejection_error)) {
    return fail("outlier_rejection: " + rejection_error);
  }
  std::string ceres_error;
  if (!solver_options.IsValid(&ceres_error)) {
    return fail("solver_options: " + ceres_error);
  }
  return true;
}

namespace {

// Estimate, with the outlier stage's rejected ranges up for readmission
// (nullptr: none).
EstimateResult EstimateWithReadmission(const EstimationProblem& problem,
                                       const EstimatorOptions& options,
                                       const Readmission* readmission) {
  EstimateResult result;
  std::string error;
  if (!options.IsValid(&error)) {
    result.status = Status::InvalidArgument("EstimatorOptions: " + error);
    return result;
  }
  result.status = ValidateMeasurements(problem.measurements, 3,
                                       !problem.has_range_covariance);
  if (result.status.ok() && problem.has_range_covariance) {
    result.status =
        ValidateRangeCovariance(problem.range_covariance,
                                static_cast<int>(problem.measurements.size()));
  }
  if (result.status.ok() && problem.has_odometry) {
    result.status = ValidateOdometry(problem);
  }
  if (result.status.ok()) {
    result.status = CheckRotationObservable(problem.measurements);
  }
  if (result.status.ok()) {
    result.status = CheckDistinctPlaces(problem.measurements);
  }
  if (result.status.ok()) result.status = CheckRigidFormation(problem, options);
  if (!result.status.ok()) return result;
  const size_t n = problem.measurements.size();
  const OutlierRejectionOptions& rejection = options.outlier_rejection;
  if (rejection.enabled &&
      n >= static_cast<size_t>(rejection.min_measurements) &&
      (!problem.has_range_covariance || IsDiagonal(problem.range_covariance))) {
    return EstimateWithOutlierRejection(problem, options);
  }
  if (problem.has_range_covariance && options.loss != RobustLossType::kNone) {
    // A robust loss acts on single ranges. A diagonal covariance is the
    // same as sigmas; correlated ranges are whitened together, and a loss on
    // their joint residual would not down-weight any one range.
    const Eigen::MatrixXd& R = problem.range_covariance;
    if (!IsDiagonal(R)) {
      result.status = Status::InvalidArgument(
          "a robust loss needs independent ranges: range_covariance has "
          "off-diagonal entries (correlated ranges are whitened together, so "
          "a loss could not down-weight one range); use the sigmas, or no "
          "loss");
      return result;
    }
    EstimationProblem independent = problem;
    independent.has_range_covariance = false;
    independent.range_covariance.resize(0, 0);
    for (size_t i = 0; i < independent.measurements.size(); ++i) {
      independent.measurements[i].sigma = std::sqrt(
          R(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(i)));
    }
    return EstimateWithReadmission(independent, options, readmission);
  }

  result.status = Initialize(problem, options, &result);
  if (!result.status.ok()) return result;
  if (problem.has_odometry && options.second_pass) {
    SecondPass(problem, options, &result);
  }
  if (options.refine) Refine(problem, options, readmission, &result);
  return result;
}

}  // namespace

EstimateResult Estimate(const EstimationProblem& problem,
                        const EstimatorOptions& options) {
  return EstimateWithReadmission(problem, options, nullptr);
}

}  // namespace rangepose
