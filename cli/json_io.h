// rangepose: the JSON input and output of the `rangepose` command-line
// program.
//
// Input (metres, radians; strict JSON, UTF-8, at most kMaxInputBytes):
//   {"measurements": [
//      {"u": [x, y], "v": [x, y], "range": d, "sigma": s},
//      ...],
//    "range_covariance": [[...N x N...]]}   optional; replaces the sigmas
// A measurement may give "pose1": [x, y, theta] (robot 1's pose in frame {1})
// instead of, or as well as, "u" (they must then agree), and likewise
// "pose2" for "v" (robot 2 in frame {2}). "odom1_cov" / "odom2_cov" are the
// 3 x 3 covariances (order x, y, theta) of that robot's odometry increment
// from the previous measurement's pose to this one, in the previous pose's
// frame. Rules:
//   - "sigma" is required unless "range_covariance" is given (it is then
//     parsed but not used).
//   - "odomK_cov" needs "poseK" on this and on the previous measurement; it
//     is rejected on the first measurement (there is no previous pose).
//     It must be finite, symmetric and positive semi-definite, with
//     variances of 0 or within [kMinLength^2, kMaxLength^2] (validation.h).
//   - Lengths and (range) variances outside validation.h's kMinLength ..
//     kMaxLength (1e-15 .. 1e15 m) are rejected (ValidateMeasurements).
//   - Unknown and duplicate fields are rejected, so a typo cannot be ignored.
//   - Ill-formed UTF-8 is rejected with its byte offset; nesting deeper than
//     the format needs, a measurement with more values than its fields can
//     hold, and a range_covariance larger than kMaxRangeCovarianceSize are
//     rejected as soon as they are seen. The document is read in one pass
//     without building it in memory, so the memory needed is about that of
//     the Problem (N measurements) plus the text.
//
// Nothing here throws or aborts: every failure is a Status whose message
// names the field and the 0-based measurement index, e.g.
//   "measurements[2].range: expected a number, got string".
// Messages are always valid UTF-8 and at most a few hundred bytes.
//
// How the CLI hands these to rangepose::Estimate (cli/estimate_io.h, the
// default --refine=ceres): with no "odom1_cov" / "odom2_cov" anywhere, the
// positions u, v (from "pose1" / "pose2" when given) are taken as exact and
// the headings are not used; once any "odomK_cov" is given, the odometry of
// both robots is used, so every measurement needs "pose1" and "pose2" and
// every measurement after the first both "odom1_cov" and "odom2_cov",
// positive definite. --refine=none uses the positions only.
//
// Output (strict JSON: no NaN or infinity is ever written as a number;
// ReportJson fails instead):
//   {"status": "ok",                    or "unobservable" (see below)
//    "num_measurements": N,
//    "pose": {"x", "y", "theta"},       the final answer: the last stage's
//    "cost": ..,                        the last stage's cost
//    "covariance": [[xx, xy, xt],       marginal covariance of (x, y, theta)
//                   [yx, yy, yt],       (m^2, m rad, rad^2), row-major, when
//                   [tx, ty, tt]],      it was computed (--refine=ceres
//                                       without --no_covariance)
//    "stages": [                        in pipeline order
//      {"name": "sdwls" | "linear" | "sdwls_relinearized" | "refine",
//       "pose": {...}, "cost": .. (see Stage::cost),
//       "seconds": wall time of the stage,
//       "candidates": [{"x", "y", "theta", "cost", "is_minimum"}],
//                                       SD-WLS and linear stages only,
//                                       lowest cost first
//       "termination", "iterations":    "refine" only (Ceres' termination
//                                       type, e.g. "CONVERGENCE")
//       "num_complex_solutions":        "sdwls" with --refine=none
//       "condition_number":             "linear"}]}
// Stages: --refine=ceres gives "sdwls" (or "linear"), then
// "sdwls_relinearized" when odometry is used (unless --no_second_pass), then
// "refine"; --refine=none gives the first stage alone.
// An "unobservable" result has "message" right after "status" and no
// "covariance"; pose, cost and stages are what was found before the
// observability check failed (exit status 3). Every other failure, and an
// unobservable input found before any stage ran (e.g. all v equal), is
//   {"status": "error" | "unobservable" | "solver_failure" |
//              "internal_error", "message": "..."}   (StatusJson).
#ifndef RANGEPOSE_CLI_JSON_IO_H_
#define RANGEPOSE_CLI_JSON_IO_H_

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "rangepose/globalinit/linear_five_distance.h"
#include "rangepose/globalinit/sdwls_solver.h"
#include "rangepose/core/status.h"
#include "rangepose/core/types.h"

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
  // Covariance (x, y, theta; m^2, rad^2) of robot K's increment from the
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

// One stage of the pipeline ("sdwls", "linear", "sdwls_relinearized",
// "refine").
struct Stage {
  std::string name;
  Pose2 pose;
  // The stage's own cost: the SD-WLS cost (13) for "sdwls",
  // "sdwls_relinearized" (with R'_eff) and "linear" (13 at its pose); for
  // "refine" the Ceres cost 1/2 sum of squared whitened residuals of (5)
  // (ranges, plus odometry increments when given; robustified with --loss).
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

// A result to write: an "ok" answer, or an "unobservable" one with what was
// found before the observability check failed.
// One local minimum of the refined cost, written under "minima".
struct Minimum {
  Pose2 pose;
  double cost = 0.0;
  bool has_covariance = false;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // (x, y, theta).
};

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

// Exit status of the CLI: 0 ok, 2 invalid argument, 3 unobservable,
// 1 solver failure or internal error.
int ExitCode(const Status& status);

}  // namespace cli
}  // namespace rangepose

#endif  // RANGEPOSE_CLI_JSON_IO_H_
