#include "uncertainty.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <vector>

#include "range_noise.h"
#include "rangepose/core/format.h"
#include "rangepose/core/sigma_floor.h"
#include "tunables.h"

namespace rangepose {
namespace internal {
namespace {

// Marginal information of the relative pose from the problem's Jacobian:
// I_rr - I_rp I_pp^-1 I_pr over the sparse J^T J (the robot pose blocks form
// chains, so this is O(N)); the basis of the observability diagnosis. The
// relative pose's columns are multiplied by `relative_transform` first (the
// information in other coordinates of the relative pose, formed without
// cancellation).
//
// `sigma_floor` > 0 caps the weight of every range at 1 / sigma_floor^2
// (rangepose/core/sigma_floor.h): a range row's derivative in the relative
// translation is n^T with |n| = 1 / sigma (eq. 5), so the row is scaled by
// min(1, 1 / (|n| sigma_floor)). Odometry rows do not touch the relative
// pose and keep their weights.
bool MarginalInformation(ceres::Problem* problem, const Blocks& blocks,
                         const Eigen::Matrix3d& relative_transform,
                         double sigma_floor, Eigen::Matrix3d* information) {
  std::vector<double*> parameters = {const_cast<double*>(blocks.relative)};
  for (const auto& chain : blocks.chains) {
    for (const auto& b : chain) {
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
      }
    }
    double scale = 1.0;
    const double translation_norm = relative.head<2>().norm();
    if (touches_relative && sigma_floor > 0.0 &&
        translation_norm * sigma_floor > 1.0) {
      scale = 1.0 / (translation_norm * sigma_floor);
    }
    for (int k = crs.rows[r]; k < crs.rows[r + 1]; ++k) {
      if (crs.cols[k] >= 3) {
        entries.emplace_back(r, crs.cols[k], scale * crs.values[k]);
      }
    }
    if (touches_relative) {
      relative = scale * relative * relative_transform;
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

}  // namespace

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
  // Ranges far more precise than the others (rangepose/core/sigma_floor.h):
  // the true information is then legitimately ill-conditioned (one
  // direction known to the precise sigma), its inverse and J^T J lose the
  // other directions to rounding, and the rank test below would call it
  // unobservable. So the checks use the information with every range's
  // weight capped at the floor's (rank deficient exactly when the true one
  // is, as the weights are positive); the covariance keeps the true sigmas,
  // from Ceres' SVD of the Jacobian itself (rows sorted most precise first,
  // refinement_problem.cc), allowed the weights' extra spread in its
  // reciprocal condition number.
  const std::vector<double> sigmas = RangeSigmas(input);
  const bool precise_ranges =
      !input.range_covariance.has_value() && HasSigmaBelowFloor(sigmas);
  const double sigma_floor = precise_ranges ? RelativeSigmaFloor(sigmas) : 0.0;
  if (options.compute_covariance) {
    ceres::Covariance::Options covariance_options;
    if (precise_ranges) {
      const double spread =
          sigma_floor / *std::min_element(sigmas.begin(), sigmas.end());
      covariance_options.min_reciprocal_condition_number =
          std::max(covariance_options.min_reciprocal_condition_number /
                       (spread * spread),
                   tunables::kMinPreciseReciprocalCondition);
    }
    covariance_options.algorithm_type =
        input.odometry.has_value() &&
                input.measurements.size() > tunables::kMaxDenseCovariance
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
      if (precise_ranges) {
        covariance_from_ceres = u.covariance.allFinite();
      } else if (ldlt.info() == Eigen::Success && ldlt.isPositive()) {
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
        MarginalInformation(problem, blocks, A_inverse, sigma_floor, &centred);
  }
  bool covariance_failed = false;
  if (u.have_information) {
    u.information = A.transpose() * centred * A;
    if (options.compute_covariance && !covariance_from_ceres) {
      // Never the floored information's inverse: with precise ranges and no
      // covariance from Ceres there is none.
      covariance_failed = precise_ranges;
      Eigen::LDLT<Eigen::Matrix3d> ldlt(centred);
      covariance_failed = covariance_failed ||
                          !(ldlt.info() == Eigen::Success && ldlt.isPositive());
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
        rotation > tunables::kNamedDirectionShare ? "the rotation"
        : translation > tunables::kNamedDirectionShare
            ? "the translation"
            : "a combination of translation and rotation";
    const double max_sd = options.max_standard_deviation;
    if (!(weakest > tunables::kMinReciprocalCondition * top)) {
      u.observable = false;
      u.why = "the information matrix leaves " + direction + " undetermined";
    } else if (std::isfinite(max_sd) && weakest * max_sd * max_sd < 1.0) {
      u.observable = false;
      u.why = direction +
              " is only weakly determined: its standard deviation is " +
              FormatNumber(1.0 / std::sqrt(weakest), 3) +
              " (heading in rad, translation over the range RMS " +
              FormatNumber(length, 3) + " m), above max_standard_deviation " +
              FormatNumber(max_sd, 3);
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

}  // namespace internal
}  // namespace rangepose
