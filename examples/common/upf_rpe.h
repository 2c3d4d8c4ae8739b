// rangepose::upf_rpe: a reader for the two-TurtleBot UWB + VIO recordings of
// y2d2/UPF_RPE (Durodie et al., VUB; GPL-3.0 repository) as resampled to
// 10 Hz CSV files (DATA_DIR/upf_rpe, see examples/upf_rpe.cc; the data are
// not in this repository), and the two-robot relative-pose windows built from
// them. Shared by examples/upf_rpe.cc and its test (CMake target
// rangepose_upf_rpe).
//
// File format: one header row of column names, then one row per 10 Hz sample,
// comma separated. Columns are found by name (their order does not matter,
// other columns are ignored); the ones read are
//   t_s                       common time base, ROS epoch s (must increase)
//   uwb_range_m               UWB two-way range between the robots, m
//   R_vio_x, R_vio_y          position in R's VIO odometry frame (z up), m
//   R_vio_yaw                 heading of the camera's forward axis, rad
//   R_vio_valid               1 when the VIO is tracking, 0 during
//                             (re)initialisation
//   R_vicon_x, R_vicon_y,     Vicon pose in the world frame (body x forward)
//   R_vicon_yaw
// for R = tb2 and tb3. A missing file, a missing column, an empty, NaN,
// infinite or malformed cell, a row with the wrong number of fields, a flag
// other than 0/1 or time not increasing gives a Status whose message names
// the place: "path:line:column (name): ...". Nothing aborts.
//
// A window (BuildWindow): every `stride`-th 10 Hz row (stride 10 = 1 Hz) from
// `start` seconds after the file's first row for `duration` seconds; at each
// of these times one range and each robot's VIO pose re-anchored at the first
// one, p(t) = vio(t_1)^-1 * vio(t) (so each odometry frame is the robot's VIO
// body frame at t_1), the increment covariances of VioNoiseModel propagated
// through every 10 Hz VIO sample between two measurements (the stream API,
// rangepose/solvers/stream.h: every 10 Hz pose of the window is a sample,
// the measurements are ranges at their rows), and the
// truth T = vicon_A(t_1)^-1 * vicon_B(t_1). A window in which either robot's
// VIO is invalid at any 10 Hz row between its first and last measurement is
// rejected (StatusCode::kInvalidArgument, message starting "invalid VIO").
//
// Usage:
//   rangepose::upf_rpe::Recording rec;
//   Status s = rangepose::upf_rpe::ReadCsv(path, &rec);
//   rangepose::upf_rpe::WindowOptions o;  o.start = 145; o.duration = 30;
//   rangepose::upf_rpe::Window w;
//   if (s.ok()) s = rangepose::upf_rpe::BuildWindow(rec, o, &w);
//   if (s.ok()) r = rangepose::Estimate(w.problem);  // compare w.truth
#ifndef RANGEPOSE_EXAMPLES_COMMON_UPF_RPE_H_
#define RANGEPOSE_EXAMPLES_COMMON_UPF_RPE_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"
#include "rangepose/solvers/estimator.h"

namespace rangepose {
namespace upf_rpe {

// The two robots of the recordings.
constexpr int kNumRobots = 2;
const char* RobotName(int robot);         // 0 -> "tb2", 1 -> "tb3", else ""
int RobotIndex(const std::string& name);  // "tb2" -> 0, "tb3" -> 1, else -1

// --- Raw records. ---
struct RobotSample {
  Pose2 vio;  // planar VIO pose in the robot's VIO odometry frame
  bool vio_valid = false;
  Pose2 vicon;  // world frame
};

struct Row {
  int line = 0;        // line number in the file (the header is line 1)
  double time = 0.0;   // t_s, s
  double range = 0.0;  // uwb_range_m, m
  RobotSample robots[kNumRobots];  // tb2, tb3
};

struct Recording {
  std::string path;
  std::vector<Row> rows;  // time order
};

// Reads one 10 Hz CSV (see the top of this file).
Status ReadCsv(const std::string& path, Recording* recording);

// --- VIO noise model. ---
// One increment of length d (m) and turn a (rad) between consecutive
// measurement times gets independent noise along and across its chord and in
// heading with variances
//   along    along_variance_per_m * d,
//   cross    cross_variance_per_m * d,
//   heading  heading_variance_per_rad * |a| + heading_variance_per_m * d,
// plus `floor_variance` on every diagonal entry. The defaults are the "UPF
// VIO" model of docs/real_data.md, chosen from the data README's drift
// figures (VIO scale 1.14-1.23, heading drift 1-3 deg and position drift
// 0.2-0.5 m per 30 s); they were not fitted. The along-track term is a random
// walk that reaches the ~20% scale error (0.5 m) after about 2.5 m; the scale
// error is really systematic, so the model is crude on long windows.
struct VioNoiseModel {
  double along_variance_per_m = 0.1;        // m^2 / m
  double cross_variance_per_m = 0.01;       // m^2 / m
  double heading_variance_per_rad = 0.002;  // rad^2 / rad
  double heading_variance_per_m = 0.0005;   // rad^2 / m
  double floor_variance = 1e-8;             // m^2 and rad^2
};

// The covariance of one increment (in the earlier pose's frame, x, y, theta).
Eigen::Matrix3d IncrementCovariance(const Pose2& increment,
                                    const VioNoiseModel& model);

// --- Two-robot windows. ---
struct WindowOptions {
  std::string robot_a = "tb2";  // robot 1 of rangepose (frame {1})
  std::string robot_b = "tb3";  // robot 2 of rangepose (frame {2})
  double start = 0.0;           // s after the file's first row
  double duration = 30.0;  // s; rows with start <= t - t_first <= start + d
  int stride = 10;         // take every stride-th row (10 Hz / stride)
  // UWB: the data README measured the range about 9 cm short of the Vicon
  // centre distance (median), sd 0.09-0.24 m, occasional spikes.
  double range_sigma = 0.2;  // m, written into every measurement
  double range_bias = 0.0;   // m, subtracted from every range
  VioNoiseModel vio;
};

struct Window {
  // Per measurement, in time order.
  std::vector<int> rows;            // indices into Recording::rows
  std::vector<double> times;        // t_s, s
  std::vector<double> raw_ranges;   // as in the file (before range_bias), m
  std::vector<double> true_ranges;  // Vicon centre distance, m
  // Vicon poses of A and B in their odometry frames ("perfect odometry").
  std::vector<Pose2> robot_a_true_poses;
  std::vector<Pose2> robot_b_true_poses;
  double t0 = 0.0;  // time of the first measurement (the odometry frames)
  Pose2 truth;      // frame {2} (B's VIO body at t0) in frame {1} (A's)
  Pose2 vicon_a_t0, vicon_b_t0;  // world poses at t0
  EstimationProblem problem;     // with odometry
};

Status BuildWindow(const Recording& recording, const WindowOptions& options,
                   Window* window);

}  // namespace upf_rpe
}  // namespace rangepose

#endif  // RANGEPOSE_EXAMPLES_COMMON_UPF_RPE_H_
