// rangepose::mrclam: a reader for the UTIAS Multi-Robot Cooperative
// Localization and Mapping dataset (MRCLAM; Leung, Halpern, Barfoot, Liu,
// IJRR 30(8), 2011) and the two-robot relative-pose windows built from it.
// Shared by examples/mrclam.cc and its test (CMake target rangepose_mrclam).
//
// Files of one dataset folder (plain text or gzip; "X.dat" is looked up as
// X.dat, then X.dat.gz):
//   RobotN_Odometry.dat     time [s]  v [m/s]  w [rad/s]       (~100 Hz)
//   RobotN_Measurement.dat  time [s]  barcode  range [m]  bearing [rad]
//   RobotN_Groundtruth.dat  time [s]  x [m]  y [m]  theta [rad] (Vicon)
//   Barcodes.dat            subject  barcode
// Lines starting with '#' and blank lines are skipped. A malformed line (too
// few or too many numbers, text, non-finite values, time going backwards), an
// empty or missing file gives a Status whose message names the file and the
// line ("path:line: ..."). Nothing aborts.
//
// A window (BuildWindow): the robot-to-robot ranges of robots A and B between
// `start` and `start + duration` (A observing B and B observing A; bearings
// are ignored), each robot's pose at every measurement time dead-reckoned
// from its (v, w) with both odometry frames at the body frames of the first
// measurement, the increment covariances of OdometryNoiseModel, and the true
// relative pose GT_A(t_1)^-1 * GT_B(t_1) from the ground-truth files.
//
// Usage:
//   rangepose::mrclam::Dataset d;
//   Status s = rangepose::mrclam::LoadDataset(dir, {3, 4}, &d);
//   rangepose::mrclam::WindowOptions o;  o.robot_a = 3; o.robot_b = 4;
//   o.start = t; o.duration = 30;
//   rangepose::mrclam::Window w;
//   if (s.ok()) s = rangepose::mrclam::BuildWindow(d, o, &w);
//   if (s.ok()) r = rangepose::Estimate(w.problem);  // compare w.truth
#ifndef RANGEPOSE_EXAMPLES_COMMON_MRCLAM_H_
#define RANGEPOSE_EXAMPLES_COMMON_MRCLAM_H_

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"
#include "rangepose/solvers/estimator.h"
#include "rangepose/solvers/stream.h"

namespace rangepose {
namespace mrclam {

// --- Raw records. ---
struct OdometrySample {
  double time = 0.0;  // UNIX epoch, s
  double v = 0.0;     // forward speed, m/s
  double w = 0.0;     // yaw rate, rad/s
};

struct Observation {
  double time = 0.0;
  int barcode = 0;       // map to a subject with Dataset::barcode_to_subject
  double range = 0.0;    // m
  double bearing = 0.0;  // rad, in the observer's body frame (unused here)
};

struct GroundTruthSample {
  double time = 0.0;
  Pose2 pose;  // world frame
};

// --- Low-level reader. ---
// Reads a whitespace-separated numeric table (plain or gzip, detected from
// the content) with exactly `num_columns` numbers per data line. Comment
// ('#') and blank lines are skipped. Fails with "path:line: ..." on a
// malformed line, "path: cannot open" when missing and "path: no data
// lines" when empty. `line_numbers` (optional) receives each row's line.
Status ReadNumericTable(const std::string& path, int num_columns,
                        std::vector<std::vector<double>>* rows,
                        std::vector<int>* line_numbers = nullptr);

// The typed files. Times of odometry and ground truth must not decrease.
Status ReadOdometry(const std::string& path,
                    std::vector<OdometrySample>* samples);
Status ReadMeasurements(const std::string& path,
                        std::vector<Observation>* observations);
Status ReadGroundTruth(const std::string& path,
                       std::vector<GroundTruthSample>* samples);
// Barcodes.dat: barcode -> subject (1-5 robots, 6-20 landmarks).
Status ReadBarcodes(const std::string& path, std::map<int, int>* to_subject);

// "dir/name" if it exists, else "dir/name.gz"; fails naming both.
Status FindDataFile(const std::string& dir, const std::string& name,
                    std::string* path);

// --- A dataset folder. ---
struct RobotData {
  std::vector<OdometrySample> odometry;
  std::vector<Observation> observations;
  std::vector<GroundTruthSample> ground_truth;
};

struct Dataset {
  std::string dir;
  std::map<int, int> barcode_to_subject;
  std::map<int, RobotData> robots;  // by robot (subject) id
};

// Reads Barcodes.dat and the three files of each robot in `robot_ids`.
Status LoadDataset(const std::string& dir, const std::vector<int>& robot_ids,
                   Dataset* dataset);

// Ground truth at time t, interpolated linearly (heading along the shorter
// arc). Fails when t is outside the samples or the bracketing samples are
// more than `max_gap` seconds apart.
Status GroundTruthAt(const std::vector<GroundTruthSample>& samples, double t,
                     double max_gap, Pose2* pose);

// --- Odometry noise model. ---
// MRCLAM's (v, w) look like commanded velocities (README of the data: lag
// about 0.2 s, speed gain 0.93-0.97, yaw-rate gain 0.87-0.94). Each 100 Hz
// step of length ds and turn dtheta gets independent noise with variances
//   along-track  along_variance_per_m * ds,
//   cross-track  cross_variance_per_m * ds,
//   heading      heading_variance_per_rad * |dtheta|
//                + heading_variance_per_m * ds,
// propagated to first order along the step chain, plus `floor_variance` on
// each diagonal entry of every increment covariance (so that standing still
// or two measurements at the same time still give a valid covariance). The
// defaults were fitted on ~440 random 10, 30, 60 s windows of datasets 6, 7
// (all robots; docs/real_data.md): the truth is inside the 3-sigma bounds in
// 99-100% of them and the mean NEES is about 1 for position and 0.4-0.9 for
// heading (conservative on short windows).
struct OdometryNoiseModel {
  double lag = 0.2;                         // s, added to odometry times
  double along_variance_per_m = 0.01;       // m^2 / m (10 cm after 1 m)
  double cross_variance_per_m = 0.0025;     // m^2 / m (5 cm after 1 m)
  double heading_variance_per_rad = 0.025;  // rad^2 / rad (9 deg / sqrt(rad))
  double heading_variance_per_m = 0.01;     // rad^2 / m (5.7 deg / sqrt(m))
  double floor_variance = 1e-8;             // m^2 and rad^2
};

// Dead-reckons (v, w) from the identity at time `t0` (zero-order hold:
// sample i holds from time_i + lag to time_{i+1} + lag, zero speed before
// the first sample and after the last) to every time in `times` (sorted,
// all >= t0). Returns the poses and the N - 1 covariances of the increments
// between consecutive poses (in the earlier pose's frame).
Status IntegrateOdometry(const std::vector<OdometrySample>& odometry, double t0,
                         const std::vector<double>& times,
                         const OdometryNoiseModel& model,
                         std::vector<Pose2>* poses,
                         std::vector<Eigen::Matrix3d>* increment_covariances);

// --- Two-robot windows. ---
struct WindowOptions {
  int robot_a = 3;            // robot 1 of rangepose (frame {1})
  int robot_b = 4;            // robot 2 of rangepose (frame {2})
  double start = 0.0;         // UNIX epoch, s
  double duration = 30.0;     // s; measurements with start <= t <= start + d
  double range_sigma = 0.15;  // m, written into every measurement
  double range_bias = 0.0;    // m, subtracted from every range
  // Ranges outside [min_range, max_range] are dropped (m).
  double min_range = 0.05;
  double max_range = 1e3;
  double max_ground_truth_gap = 0.5;  // s, see GroundTruthAt
  // A range in a gap between odometry samples longer than this (s) makes
  // the window bad input (StreamOptions::max_odometry_gap). Default 1.5:
  // the MRCLAM odometry files have gaps of about 1 s (dataset 6, robot 3:
  // 1.005 s), over which the robot's last (v, w) is held.
  double max_odometry_gap = 1.5;
  OdometryNoiseModel odometry;
};

struct Window {
  // Per measurement, in time order.
  std::vector<double> times;       // UNIX epoch, s
  std::vector<int> observers;      // robot_a or robot_b
  std::vector<double> raw_ranges;  // as in the file (before range_bias), m
  // Distances between the robots' ground-truth positions (NaN where the
  // ground truth has a gap), m.
  std::vector<double> true_ranges;
  // Ground-truth poses of A and B in their odometry frames (the "perfect
  // odometry"); NaN where the ground truth has a gap.
  std::vector<Pose2> robot_a_true_poses;
  std::vector<Pose2> robot_b_true_poses;
  double t0 = 0.0;  // time of the first measurement: the odometry frames
  Pose2 truth;      // frame {2} (B's odometry) in frame {1} (A's)
  Pose2 ground_truth_a_t0, ground_truth_b_t0;  // world poses at t0
  EstimationProblem problem;                   // with odometry
};

// The odometry of the window goes through the stream API
// (rangepose/solvers/stream.h, examples/common/stream_window.h): the (v, w)
// samples become poses (VelocityPoses), the ranges A -> B or B -> A at their
// times, and BuildTeamProblem interpolates the poses at the range times and
// propagates the increment covariances with the noise model (the chord's
// frame, stream.h) plus floor_variance.
Status BuildWindow(const Dataset& dataset, const WindowOptions& options,
                   Window* window);

// The (v, w) samples as odometry poses (stream.h): the pose, from the
// identity at `from`, at every time a sample takes effect (time + lag)
// within [from, to], plus `from` and `to` themselves; between them the
// robot moves on the constant-twist arc of the holding sample (zero-order
// hold as IntegrateOdometry: zero speed before the first sample and after
// the last). Samples at the same time: the later one holds.
Status VelocityPoses(const std::vector<OdometrySample>& odometry, double lag,
                     double from, double to, OdometryStream* poses);

// --- scenarios/ (DATA_DIR/scenarios, see examples/mrclam.cc). ---
struct ScenarioInfo {
  std::string id;
  std::string dataset;           // "MRCLAM_Dataset6", ... or "exp4_los", ...
  std::string file;              // relative to the data directory
  std::string robot_a, robot_b;  // "3" or "tb2"
  double t0 = 0.0;               // t0_abs
  double duration = 0.0;         // s
  int num_measurements = 0;
  Pose2 truth;  // T_oA_oB_gt: B's odometry frame in A's, frames at t0
  bool is_mrclam() const { return dataset.rfind("MRCLAM", 0) == 0; }
};

// Reads scenarios.json (a JSON array of objects). Never throws.
Status ReadScenarios(const std::string& path,
                     std::vector<ScenarioInfo>* scenarios);

// One row of a scenario CSV (see the data README). Frames at the
// scenario's t0 (not at the first row).
struct ScenarioRow {
  double t_abs = 0.0;
  std::string measured_by;
  double range = 0.0;
  Pose2 a_odometry, b_odometry;  // real odometry
  Pose2 a_true, b_true;          // ground truth in the same frames
  double true_range = 0.0;
};

// Reads a scenario CSV: two '#' lines, a header, then the rows. Errors name
// the file and line.
Status ReadScenarioCsv(const std::string& path, std::vector<ScenarioRow>* rows);

}  // namespace mrclam
}  // namespace rangepose

#endif  // RANGEPOSE_EXAMPLES_COMMON_MRCLAM_H_
