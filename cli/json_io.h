// rangepose: the JSON input and output of the `rangepose` command-line
// program. docs/format.md is the reference for both documents (every field,
// the validation rules and limits, the stages, the exit codes); keep it in
// step with this file, json_io.cc and estimate_io.cc.
//
// In short:
//   - ParseProblemJson reads {"measurements": [{"u", "v", "range", "sigma",
//     "pose1", "pose2", "odom1_cov", "odom2_cov"}, ...], "range_covariance"}
//     (metres, radians; strict UTF-8 JSON of at most kMaxInputBytes) in one
//     pass, and validates it (ValidateMeasurements, ValidateRangeCovariance,
//     the odometry fields' own rules). Unknown and duplicate fields are
//     rejected.
//   - ReportJson writes a result: "status" ("ok", "ambiguous" or
//     "unobservable"), "message" (when not ok), "num_measurements", "pose",
//     "cost", then when present "covariance", "outliers", "minima", and
//     "stages". No NaN or infinity is ever written as a number.
//   - StatusJson writes every other failure as {"status", "message"}.
//   - ExitCode maps a status to the CLI's exit code.
//
// Nothing here throws or aborts: every failure is a Status whose message
// names the field and the 0-based measurement index, e.g.
//   "measurements[2].range: expected a number, got string".
// Messages are always valid UTF-8 and at most a few hundred bytes.
#ifndef RANGEPOSE_CLI_JSON_IO_H_
#define RANGEPOSE_CLI_JSON_IO_H_

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"
#include "rangepose/globalinit/linear_five_distance.h"
#include "rangepose/globalinit/sdwls_solver.h"

namespace rangepose {
namespace cli {

// Inputs larger than this (256 MiB) are rejected.
constexpr std::size_t kMaxInputBytes = std::size_t{256} << 20;

// A "range_covariance" with more rows or columns than this is rejected: it is
// dense, and the solvers' work with it grows as N^3 (a few seconds at
// N = 2000; the 256 MiB input limit alone would allow N = 11000, tens of
// minutes). Independent ranges ("sigma") have no such limit.
constexpr std::size_t kMaxRangeCovarianceSize = 2000;

// Optional per-measurement odometry (Sec. VI); all flags false by default.
struct MeasurementOdometry {
  bool has_pose1 = false;
  Pose2 pose1;  // robot 1 in frame {1} at this measurement.
  bool has_pose2 = false;
  Pose2 pose2;  // robot 2 in frame {2} at this measurement.
  // Covariance (x, y, theta; m^2, m rad, rad^2) of robot K's increment from the
  // previous measurement's pose to this one, in the previous pose's frame.
  bool has_odom1_cov = false;
  Eigen::Matrix3d odom1_cov = Eigen::Matrix3d::Zero();
  bool has_odom2_cov = false;
  Eigen::Matrix3d odom2_cov = Eigen::Matrix3d::Zero();
};

struct Problem {
  // u and v are filled from "pose1" / "pose2" when only those are given.
  std::vector<RangeMeasurement> measurements;
  bool has_range_covariance = false;
  Eigen::MatrixXd range_covariance;  // N x N, m^2 (when the flag is set).
  std::vector<MeasurementOdometry> odometry;  // one per measurement.

  // True when any measurement carries a pose or an odometry covariance.
  bool HasOdometry() const;
};

// Parses and validates (ValidateMeasurements, ValidateRangeCovariance) the
// input document. On failure returns kInvalidArgument and resets *problem.
Status ParseProblemJson(const std::string& text, Problem* problem);

// One candidate (stationary point or single estimate) of a stage.
struct Candidate {
  Pose2 pose;
  double cost = 0.0;
  bool is_minimum = true;
};

// One stage of the pipeline: "outlier_rejection", "sdwls", "heading_grid",
// "linear", "sdwls_relinearized" or "refine" (docs/format.md, "Stages").
struct Stage {
  std::string name;
  Pose2 pose;
  // The stage's own cost: the SD-WLS cost (13) for "sdwls",
  // "sdwls_relinearized" (with R'_eff) and "linear" (13 at its pose); for
  // "outlier_rejection" 1/2 sum of squared whitened residuals of the inliers
  // at its pose; for "heading_grid" the grid's weighted linear least-squares
  // cost; for "refine" the Ceres cost 1/2 sum of squared whitened residuals
  // of (5) (ranges, plus odometry increments when given; robustified with
  // --loss).
  double cost = 0.0;
  // Whether "candidates" is written (SD-WLS and linear stages).
  bool has_candidates = true;
  std::vector<Candidate> candidates;  // lowest cost first.
  // Extra numbers written into the stage object, e.g. condition_number,
  // seconds; whole numbers as integers, non-finite values as null.
  std::vector<std::pair<std::string, double>> extras;
  // Extra strings written into the stage object, e.g. termination.
  std::vector<std::pair<std::string, std::string>> labels;
};

// The "sdwls" stage from a successful SolveSdWls result: pose, cost and
// every real stationary point as a candidate (lowest cost first).
Stage SdWlsStage(const SdWlsResult& result);

// The "linear" stage from a successful SolveLinearFiveDistance result, with
// `sdwls_cost` the SD-WLS cost (13) at its pose; one candidate.
Stage LinearStage(const LinearFiveDistanceResult& result, double sdwls_cost);

// One local minimum of the refined cost, written under "minima".
struct Minimum {
  Pose2 pose;
  double cost = 0.0;
  bool has_covariance = false;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // (x, y, theta).
};

// A result to write: an "ok" answer, an "ambiguous" one (every near-optimal
// minimum under "minima", best first), or an "unobservable" one with what was
// found before the observability check failed.
struct Report {
  Status status;  // Ok, kAmbiguous or kUnobservable.
  int num_measurements = 0;
  std::vector<Stage> stages;  // the last stage is the final answer.
  bool has_covariance = false;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // (x, y, theta).
  // Written as "minima" (best first, each {x, y, theta, cost, covariance})
  // when not empty; an ambiguous result lists every near-optimal one.
  std::vector<Minimum> minima;
  // Written as "outliers" (measurement indices) when the outlier stage ran.
  bool has_outliers = false;
  std::vector<int> outliers;
};

// Writes the document described at the top. Fails with kInternal (and leaves
// *json untouched) when there is no stage, a pose, cost, candidate or
// covariance entry is not finite, or the status is not ok, ambiguous or
// unobservable (write the others with StatusJson).
Status ReportJson(const Report& report, std::string* json);

// ReportJson of an "ok" report without covariance.
Status ResultJson(int num_measurements, const std::vector<Stage>& stages,
                  std::string* json);

// {"status": StatusCodeName(code), "message": ...}, pretty printed.
std::string StatusJson(const Status& status);

// Exit status of the CLI (docs/format.md, "Exit codes"):
//   0  ok;
//   1  solver failure or internal error (also output that cannot be written);
//   2  invalid argument: bad input or usage ("error");
//   3  unobservable: the input does not determine the pose;
//   4  ambiguous: several poses fit about equally well.
int ExitCode(const Status& status);

}  // namespace cli
}  // namespace rangepose

#endif  // RANGEPOSE_CLI_JSON_IO_H_
