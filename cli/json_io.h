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
//     It must be finite, symmetric and positive semi-definite.
//   - Unknown and duplicate fields are rejected, so a typo cannot be ignored.
//
// Nothing here throws or aborts: every failure is a Status whose message
// names the field and the 0-based measurement index, e.g.
//   "measurements[2].range: expected a number, got string".
// Messages are always valid UTF-8 and at most a few hundred bytes.
//
// Output: {"status": "ok", "num_measurements": N, "pose": {x, y, theta},
//          "cost": .., "stages": [{"name", "pose", "cost", "candidates"}]}
// or {"status": "error" | "unobservable" | ..., "message": "..."}.
#ifndef RANGEPOSE_CLI_JSON_IO_H_
#define RANGEPOSE_CLI_JSON_IO_H_

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "rangepose/globalinit/linear_five_distance.h"
#include "rangepose/globalinit/sdwls_solver.h"
#include "rangepose/globalinit/status.h"
#include "rangepose/globalinit/types.h"

namespace rangepose {
namespace cli {

// Inputs larger than this (256 MiB) are rejected.
constexpr std::size_t kMaxInputBytes = std::size_t{256} << 20;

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

// One stage of the pipeline ("sdwls", "linear", later "ceres").
struct Stage {
  std::string name;
  Pose2 pose;
  double cost = 0.0;  // SD-WLS cost (13) at pose, or the stage's own cost.
  std::vector<Candidate> candidates;  // lowest cost first.
  // Extra numbers written into the stage object, e.g. condition_number.
  std::vector<std::pair<std::string, double>> extras;
};

// The "sdwls" stage from a successful SolveSdWls result: pose, cost and
// every real stationary point as a candidate (lowest cost first).
Stage SdWlsStage(const SdWlsResult& result);

// The "linear" stage from a successful SolveLinearFiveDistance result, with
// `sdwls_cost` the SD-WLS cost (13) at its pose; one candidate.
Stage LinearStage(const LinearFiveDistanceResult& result, double sdwls_cost);

// Writes the "ok" document: the last stage is the final answer. Fails with
// kInternal (and leaves *json untouched) when there is no stage or a number
// is not finite.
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
