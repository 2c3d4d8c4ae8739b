// rangepose example: the relative pose of two robots of the UTIAS MRCLAM
// dataset (Leung et al., IJRR 2011) from their robot-to-robot ranges and
// odometry, compared with the Vicon ground truth.
//
// One window (the default: dataset 6, robots 3 and 4, 30 s from 411.9 s):
// the ranges both robots measured to each other in the window (bearings are
// ignored), each robot's odometry poses at those times dead-reckoned from
// its (v, w) with both odometry frames at the body frames of the first
// measurement, increment covariances from a noise model fitted to the data,
// rangepose::Estimate with a Huber loss, and the error against the truth
// T = GT_A(t_1)^-1 * GT_B(t_1) with the reported 3-sigma bounds.
//
//   build/bin/mrclam
//   build/bin/mrclam --robot_a=1 --robot_b=2 --start=352 --window=60
//   build/bin/mrclam --scenarios=DATA_DIR/scenarios/scenarios.json
//                    --table=docs/real_data.md
//
// The dataset is not in this repository. DATA_DIR (holding mrclam/ and
// scenarios/) is --data_dir, else the environment variable
// RANGEPOSE_DATA_DIR, else ../shared/data/real beside the repository, the
// default location of a local copy of the dataset.
//
// With --scenarios every window of scenarios.json is run twice: with the
// real odometry (MRCLAM: this reader and noise model; UPF: the scenario
// file's VIO poses) and with the ground-truth-derived positions of the
// scenario file held fixed (ranges are then the only error source). The
// markdown table goes to --table.
//
// Exit status: 0 ok; 1 a step failed (or, with --check, the truth is outside
// the 3-sigma bounds); 2 bad command line; 77 the data directory is missing.
#include "mrclam.h"

#include <gflags/gflags.h>
#include <sys/stat.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "example_flags.h"
#include "rangepose/globalinit/odometry.h"
#include "rangepose/solvers/estimator.h"
#include "rangepose/solvers/stream.h"
#include "stream_window.h"
#include "truth_comparison.h"

#ifndef RANGEPOSE_DEFAULT_DATA_DIR
#define RANGEPOSE_DEFAULT_DATA_DIR "../shared/data/real"
#endif

DEFINE_string(
    data_dir, "",
    "Data directory (holding mrclam/ and scenarios/). Empty: the "
    "environment variable RANGEPOSE_DATA_DIR, else "
    "../shared/data/real beside the repository (" RANGEPOSE_DEFAULT_DATA_DIR
    ").");
DEFINE_string(dataset, "MRCLAM_Dataset6",
              "MRCLAM dataset folder: a name under DATA_DIR/mrclam/ or a path "
              "(containing '/') to any folder with RobotN_*.dat[.gz] and "
              "Barcodes.dat[.gz].");
DEFINE_int32(robot_a, 3, "Robot 1 of the estimate (frame {1}), 1-5.");
DEFINE_int32(robot_b, 4, "Robot 2 of the estimate (frame {2}), 1-5.");
DEFINE_double(start, 411.9,
              "Window start: seconds after robot 1's first ground-truth "
              "sample, or a UNIX time when above 1e9.");
DEFINE_double(window, 30.0, "Window length, s (> 0).");
DEFINE_double(range_sigma, 0.15,
              "Range noise standard deviation, m. The data README measured "
              "0.11-0.15 m (range minus ground-truth distance) with a +3-4 cm "
              "median and rare outliers up to 3.5 m (hence the Huber loss).");
DEFINE_double(range_bias, 0.0,
              "Subtracted from every range, m (the measured median bias is "
              "+0.03-0.04 m; left at 0 so that no truth-derived calibration "
              "is used by default).");
DEFINE_string(loss, "huber",
              "Robust loss on the whitened range residuals: none, huber or "
              "cauchy.");
DEFINE_double(loss_scale, 2.0, "Loss scale, in sigmas of the range.");
DEFINE_double(odo_lag, 0.2,
              "Odometry time lag, s (added to the odometry time stamps).");
DEFINE_double(odo_along_var, 0.01,
              "Along-track variance per metre driven, m^2/m.");
DEFINE_double(odo_cross_var, 0.0025,
              "Cross-track variance per metre driven, m^2/m.");
DEFINE_double(odo_heading_var_per_rad, 0.025,
              "Heading variance per radian turned, rad^2/rad.");
DEFINE_double(odo_heading_var_per_m, 0.01,
              "Heading variance per metre driven, rad^2/m.");
DEFINE_string(odometry, "real",
              "Single window: real (dead-reckoned (v, w) with the noise "
              "model) or truth (the Vicon positions in the same frames, held "
              "fixed: only range errors remain).");
DEFINE_string(scenarios, "",
              "Run every window of this scenarios.json (real odometry and "
              "ground-truth positions) instead of one window.");
DEFINE_string(table, "",
              "With --scenarios: write the markdown table here (e.g. "
              "docs/real_data.md); otherwise it is printed.");
DEFINE_string(output_dir, "",
              "Write CSV files here (mrclam_window.csv and "
              "mrclam_summary.csv, or mrclam_scenarios.csv with "
              "--scenarios). The directory must exist.");
DEFINE_bool(check, false,
            "Exit with status 1 when the estimate fails or the truth is "
            "outside the 3-sigma bounds (used by the test).");

namespace {

constexpr const char* kUsage =
    R"(relative pose of two UTIAS MRCLAM robots (Leung et al., IJRR 2011)
from their robot-to-robot ranges and odometry, against the Vicon truth.

Usage: mrclam [--data_dir=DIR] [--dataset=MRCLAM_Dataset6] [--robot_a=3]
              [--robot_b=4] [--start=S] [--window=T] [--odometry=real|truth]
              [--range_sigma=M] [--loss=huber] [--output_dir=DIR] [--check]
       mrclam --scenarios=DIR/scenarios/scenarios.json [--table=FILE.md]

Ranges: every robot-to-robot range of the two robots in the window (both
directions, bearings ignored), sigma --range_sigma, Huber loss (outliers).
Odometry: (v, w) integrated at 100 Hz with a --odo_lag s delay from the
identity at the first measurement (both frames = body frames then). Noise
model per step of length ds and turn dtheta, independent, propagated to
first order: along-track variance odo_along_var*ds, cross-track
odo_cross_var*ds, heading odo_heading_var_per_rad*|dtheta| +
odo_heading_var_per_m*ds. MRCLAM's (v, w) are commanded velocities with gain
errors of several per cent and heading drift of tens of degrees per minute;
the defaults were fitted on random 10-60 s windows of datasets 6 and 7 (the
truth is inside 3 sigma in 99-100% of them).
Truth: T = GT_A(t_1)^-1 * GT_B(t_1). Reported: position and heading error,
3-sigma bounds of x, y, theta from the marginal covariance, whether the
truth is inside them, the status (ok / unobservable / error).
Exit status: 0 ok; 1 a step failed (or, with --check, the truth is outside
the 3-sigma bounds); 2 bad command line; 77 the data directory is missing.)";

constexpr double kPi = 3.14159265358979323846;
constexpr double kRadToDeg = 180.0 / kPi;
const double kNaN = std::nan("");

std::string DataDir() {
  return rangepose::examples::DataDirectory(FLAGS_data_dir,
                                            RANGEPOSE_DEFAULT_DATA_DIR);
}

rangepose::mrclam::OdometryNoiseModel NoiseModelFromFlags() {
  rangepose::mrclam::OdometryNoiseModel m;
  m.lag = FLAGS_odo_lag;
  m.along_variance_per_m = FLAGS_odo_along_var;
  m.cross_variance_per_m = FLAGS_odo_cross_var;
  m.heading_variance_per_rad = FLAGS_odo_heading_var_per_rad;
  m.heading_variance_per_m = FLAGS_odo_heading_var_per_m;
  return m;
}

// The VIO of the UPF_RPE TurtleBots (scenario files only): the data README
// measured a scale error of 14-23% (over-reported distance), heading drift of
// 1-3 deg per 30 s and position drift of 0.2-0.5 m per 30 s. One increment
// per 1 Hz row: along-track variance 0.1 m^2/m (a random walk that reaches
// the 20% scale error, 0.5 m, after 2.5 m), cross-track 0.01 m^2/m, heading
// 0.002 rad^2/rad + 0.0005 rad^2/m. Not fitted to data (unlike MRCLAM's).
struct IncrementNoise {
  double along = 0.1, cross = 0.01, heading_per_rad = 0.002,
         heading_per_m = 0.0005, floor = 1e-8;
};

// The result of one estimate against the truth.
struct CaseResult : rangepose::examples::TruthComparison {
  std::string scenario;
  std::string odometry;  // "real" or "truth"
};

CaseResult Solve(const rangepose::EstimationProblem& problem,
                 const rangepose::Pose2& truth) {
  rangepose::EstimatorOptions options;
  options.loss = rangepose::examples::LossFromName(FLAGS_loss);
  options.loss_scale = FLAGS_loss_scale;
  CaseResult c;
  static_cast<rangepose::examples::TruthComparison&>(c) =
      rangepose::examples::CompareWithTruth(problem, options, truth);
  return c;
}

void PrintCase(const CaseResult& c) {
  std::printf("  %-26s %-5s N=%3d status %-12s", c.scenario.c_str(),
              c.odometry.c_str(), c.num_measurements, c.status.c_str());
  if (c.has_pose) {
    std::printf(" pos err %.3f m, heading err %6.2f deg", c.position_error,
                c.heading_error * kRadToDeg);
  }
  if (c.has_covariance) {
    std::printf(", 3 sigma x %.3f y %.3f m th %.2f deg, %s", c.bound3(0),
                c.bound3(1), c.bound3(2) * kRadToDeg,
                c.inside ? "inside" : "OUTSIDE");
  }
  if (!c.message.empty()) std::printf(" (%s)", c.message.c_str());
  std::printf("\n");
}

// --- One MRCLAM window. ---

std::string DatasetDir(const std::string& data_dir,
                       const std::string& dataset) {
  if (dataset.find('/') != std::string::npos) return dataset;
  return rangepose::examples::JoinPath(
      rangepose::examples::JoinPath(data_dir, "mrclam"), dataset);
}

// The ground-truth variant of a window: the Vicon poses in the same frames,
// held fixed (no odometry uncertainty).
rangepose::EstimationProblem TruthPositionsProblem(
    const rangepose::mrclam::Window& w) {
  rangepose::EstimationProblem p;
  for (size_t k = 0; k < w.times.size(); ++k) {
    if (!std::isfinite(w.robot_a_true_poses[k].x) ||
        !std::isfinite(w.robot_b_true_poses[k].x)) {
      continue;  // ground-truth gap
    }
    rangepose::RangeMeasurement m = w.problem.measurements[k];
    m.u = w.robot_a_true_poses[k].translation();
    m.v = w.robot_b_true_poses[k].translation();
    p.measurements.push_back(m);
  }
  return p;
}

bool WriteWindowCsv(const std::string& path, const rangepose::mrclam::Window& w,
                    const rangepose::EstimationProblem& problem,
                    const CaseResult& c) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f,
               "t_rel_s,t_abs_s,observer,range_m,range_gt_m,ua_x,ua_y,vb_x,"
               "vb_y,a_gt_x,a_gt_y,b_gt_x,b_gt_y,range_at_estimate_m\n");
  for (size_t k = 0; k < w.times.size() && k < problem.measurements.size();
       ++k) {
    const rangepose::RangeMeasurement& m = problem.measurements[k];
    const double predicted =
        c.has_pose ? (c.estimate.Transform(m.v) - m.u).norm() : kNaN;
    std::fprintf(f,
                 "%.3f,%.3f,%d,%.4f,%.4f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,"
                 "%.5f,%.5f,%.4f\n",
                 w.times[k] - w.t0, w.times[k], w.observers[k], w.raw_ranges[k],
                 w.true_ranges[k], m.u.x(), m.u.y(), m.v.x(), m.v.y(),
                 w.robot_a_true_poses[k].x, w.robot_a_true_poses[k].y,
                 w.robot_b_true_poses[k].x, w.robot_b_true_poses[k].y,
                 predicted);
  }
  std::fclose(f);
  return true;
}

void WriteSummaryHeader(FILE* f) {
  std::fprintf(f,
               "scenario,odometry,n,status,x,y,theta,truth_x,truth_y,"
               "truth_theta,position_error_m,heading_error_rad,bound3_x_m,"
               "bound3_y_m,bound3_theta_rad,inside_3sigma,nees,"
               "range_outliers\n");
}

void WriteSummaryRow(FILE* f, const CaseResult& c) {
  std::fprintf(f,
               "%s,%s,%d,%s,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,"
               "%.6f,%d,%.4f,%d\n",
               c.scenario.c_str(), c.odometry.c_str(), c.num_measurements,
               c.status.c_str(), c.has_pose ? c.estimate.x : kNaN,
               c.has_pose ? c.estimate.y : kNaN,
               c.has_pose ? c.estimate.theta : kNaN, c.truth.x, c.truth.y,
               c.truth.theta, c.position_error, c.heading_error, c.bound3(0),
               c.bound3(1), c.bound3(2), c.inside ? 1 : 0, c.nees, c.outliers);
}

double RobotGtStart(const rangepose::mrclam::Dataset& d) {
  const auto it = d.robots.find(1);
  if (it != d.robots.end() && !it->second.ground_truth.empty()) {
    return it->second.ground_truth.front().time;
  }
  return kNaN;
}

int RunWindow() {
  const std::string data_dir = DataDir();
  const std::string dir = DatasetDir(data_dir, FLAGS_dataset);
  if (!rangepose::examples::IsDirectory(dir)) {
    std::fprintf(stderr,
                 "mrclam: dataset folder %s not found (set --data_dir, "
                 "--dataset or RANGEPOSE_DATA_DIR; MRCLAM is at "
                 "http://asrl.utias.utoronto.ca/datasets/mrclam/)\n",
                 dir.c_str());
    return 77;
  }
  std::vector<int> ids = {FLAGS_robot_a, FLAGS_robot_b};
  if (FLAGS_start < 1e9) ids.push_back(1);  // start is relative to robot 1
  rangepose::mrclam::Dataset dataset;
  rangepose::Status s = rangepose::mrclam::LoadDataset(dir, ids, &dataset);
  if (!s.ok()) {
    std::fprintf(stderr, "mrclam: %s\n", s.ToString().c_str());
    return 1;
  }
  rangepose::mrclam::WindowOptions options;
  options.robot_a = FLAGS_robot_a;
  options.robot_b = FLAGS_robot_b;
  options.start =
      FLAGS_start < 1e9 ? RobotGtStart(dataset) + FLAGS_start : FLAGS_start;
  options.duration = FLAGS_window;
  options.range_sigma = FLAGS_range_sigma;
  options.range_bias = FLAGS_range_bias;
  options.odometry = NoiseModelFromFlags();
  rangepose::mrclam::Window w;
  s = rangepose::mrclam::BuildWindow(dataset, options, &w);
  if (!s.ok()) {
    std::fprintf(stderr, "mrclam: %s\n", s.ToString().c_str());
    return 1;
  }
  // Range error against the ground-truth distance (for information only).
  std::vector<double> errors;
  for (size_t k = 0; k < w.times.size(); ++k) {
    if (std::isfinite(w.true_ranges[k])) {
      errors.push_back(w.raw_ranges[k] - w.true_ranges[k]);
    }
  }
  std::sort(errors.begin(), errors.end());
  std::printf(
      "mrclam: %s, robots %d and %d, window %.3f + %.1f s (%.1f s after "
      "robot 1's first ground truth): %zu ranges (%s)\n",
      dir.c_str(), FLAGS_robot_a, FLAGS_robot_b, options.start, FLAGS_window,
      options.start - RobotGtStart(dataset), w.times.size(),
      FLAGS_odometry == "real" ? "real odometry" : "ground-truth positions");
  if (!errors.empty()) {
    std::printf(
        "  range minus ground-truth distance: median %+.3f m, min %+.3f, max "
        "%+.3f (information only; not used)\n",
        errors[errors.size() / 2], errors.front(), errors.back());
  }
  const rangepose::EstimationProblem problem =
      FLAGS_odometry == "real" ? w.problem : TruthPositionsProblem(w);
  CaseResult c = Solve(problem, w.truth);
  c.scenario = "window";
  c.odometry = FLAGS_odometry;
  std::printf(
      "  truth  x %9.4f  y %9.4f  theta %8.4f (frame {2} = robot %d's body "
      "at t_1 in robot %d's)\n",
      w.truth.x, w.truth.y, w.truth.theta, FLAGS_robot_b, FLAGS_robot_a);
  if (c.has_pose) {
    std::printf("  estimate x %7.4f  y %9.4f  theta %8.4f\n", c.estimate.x,
                c.estimate.y, c.estimate.theta);
  }
  PrintCase(c);
  if (c.has_covariance) {
    std::printf(
        "  NEES %.2f (chi-square, 3 dof: 95%% below 7.81); %d of %d ranges "
        "more than 3 sigma from the estimate\n",
        c.nees, c.outliers, c.num_measurements);
  }
  std::printf("truth inside all 3-sigma bounds: %s\n", c.inside ? "yes" : "no");
  if (!FLAGS_output_dir.empty()) {
    const std::string window_path =
        rangepose::examples::JoinPath(FLAGS_output_dir, "mrclam_window.csv");
    const std::string summary_path =
        rangepose::examples::JoinPath(FLAGS_output_dir, "mrclam_summary.csv");
    FILE* f = std::fopen(summary_path.c_str(), "w");
    if (f == nullptr || !WriteWindowCsv(window_path, w, problem, c)) {
      if (f != nullptr) std::fclose(f);
      std::fprintf(stderr, "mrclam: cannot write to %s\n",
                   FLAGS_output_dir.c_str());
      return 1;
    }
    WriteSummaryHeader(f);
    WriteSummaryRow(f, c);
    std::fclose(f);
    std::printf("wrote %s and %s\n", window_path.c_str(), summary_path.c_str());
  }
  if (FLAGS_check && !c.inside) {
    std::fprintf(stderr, "--check: no estimate inside the 3-sigma bounds\n");
    return 1;
  }
  return 0;
}

// --- All scenarios. ---

// Re-anchors scenario poses (frames at the scenario's t0) at the first row:
// p'(t) = p(t_1)^-1 p(t), and the truth T' = pA(t_1)^-1 T pB(t_1).
struct AnchoredRows {
  std::vector<rangepose::Pose2> a, b;
};

AnchoredRows Reanchor(const std::vector<rangepose::Pose2>& a,
                      const std::vector<rangepose::Pose2>& b) {
  AnchoredRows r;
  for (size_t k = 0; k < a.size(); ++k) {
    r.a.push_back(rangepose::Between(a.front(), a[k]));
    r.b.push_back(rangepose::Between(b.front(), b[k]));
  }
  return r;
}

rangepose::Pose2 ReanchorTruth(const rangepose::Pose2& truth,
                               const rangepose::Pose2& a1,
                               const rangepose::Pose2& b1) {
  rangepose::Pose2 t = a1.Inverse().Compose(truth).Compose(b1);
  t.theta = rangepose::WrapAngle(t.theta);
  return t;
}

// Ranges and fixed positions from the scenario file (ground-truth variant),
// or its real-odometry poses with IncrementNoise through the stream API
// (UPF).
rangepose::EstimationProblem ScenarioProblem(
    const std::vector<rangepose::mrclam::ScenarioRow>& rows, bool truth,
    rangepose::Pose2* anchored_truth, const rangepose::Pose2& scenario_truth) {
  std::vector<rangepose::Pose2> a, b, a_true, b_true;
  for (const rangepose::mrclam::ScenarioRow& row : rows) {
    a.push_back(row.a_odometry);
    b.push_back(row.b_odometry);
    a_true.push_back(row.a_true);
    b_true.push_back(row.b_true);
  }
  *anchored_truth =
      ReanchorTruth(scenario_truth, a_true.front(), b_true.front());
  const AnchoredRows anchored =
      truth ? Reanchor(a_true, b_true) : Reanchor(a, b);
  rangepose::EstimationProblem p;
  for (size_t k = 0; k < rows.size(); ++k) {
    rangepose::RangeMeasurement m;
    m.u = anchored.a[k].translation();
    m.v = anchored.b[k].translation();
    m.range = rows[k].range - FLAGS_range_bias;
    m.sigma = FLAGS_range_sigma;
    p.measurements.push_back(m);
  }
  if (!truth) {
    // The real odometry through the stream API (rangepose/solvers/stream.h):
    // the rows' VIO poses as samples, a range at every row.
    rangepose::StreamProblem stream;
    stream.robots.resize(2);
    const IncrementNoise n;
    for (int r = 0; r < 2; ++r) {
      rangepose::StreamRobot& robot = stream.robots[r];
      robot.id = r == 0 ? "A" : "B";
      for (size_t k = 0; k < rows.size(); ++k) {
        const rangepose::Pose2& q =
            r == 0 ? rows[k].a_odometry : rows[k].b_odometry;
        robot.odometry.t.push_back(rows[k].t_abs);
        robot.odometry.x.push_back(q.x);
        robot.odometry.y.push_back(q.y);
        robot.odometry.theta.push_back(q.theta);
      }
      robot.noise.along_per_m = n.along;
      robot.noise.cross_per_m = n.cross;
      robot.noise.heading_per_rad = n.heading_per_rad;
      robot.noise.heading_per_m = n.heading_per_m;
    }
    for (size_t k = 0; k < rows.size(); ++k) {
      stream.ranges.push_back({rows[k].t_abs, "A", "B", "", "",
                               rows[k].range - FLAGS_range_bias,
                               FLAGS_range_sigma});
    }
    rangepose::StreamOptions options;
    options.increment_variance_floor = n.floor;
    rangepose::examples::StreamWindow window;
    const rangepose::Status s =
        rangepose::examples::BuildStreamWindow(stream, options, &window);
    if (!s.ok() || window.problem.measurements.size() != rows.size()) {
      std::fprintf(stderr, "mrclam: scenario odometry: %s\n",
                   s.ok() ? "a range was dropped" : s.ToString().c_str());
      p.measurements.clear();  // Estimate refuses it: an error row
      return p;
    }
    p = std::move(window.problem);
  }
  return p;
}

std::string Fixed(double value, int digits) {
  if (!std::isfinite(value)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, value);
  return buffer;
}

std::string TableRow(const CaseResult& c) {
  std::string row = "| " + c.scenario + " | " + c.odometry + " | " +
                    std::to_string(c.num_measurements) + " | ";
  row += Fixed(c.position_error, 3) + " | " +
         Fixed(c.heading_error * kRadToDeg, 1) + " | ";
  if (c.has_covariance) {
    row += Fixed(c.bound3(0), 2) + " / " + Fixed(c.bound3(1), 2) + " | " +
           Fixed(c.bound3(2) * kRadToDeg, 1) + " | " +
           (c.inside ? "yes" : "**no**") + " | ";
  } else {
    row += "- | - | - | ";
  }
  // rangepose's status is about rank; mark a full-rank but useless answer
  // (3-sigma heading beyond 180 deg or position beyond 5 m) as weak.
  const bool weak = c.has_covariance &&
                    (c.bound3(2) > kPi || c.bound3.head<2>().maxCoeff() > 5.0);
  row += c.status + (weak ? " (weak)" : "") + " |";
  return row;
}

// docs/real_data.md: what was run, the noise models, the table and the
// reader's cross-checks against the scenario files.
std::string TableDocument(const std::string& table,
                          const std::vector<std::string>& notes) {
  char settings[512];
  std::snprintf(
      settings, sizeof(settings),
      "Settings of this run: range sigma %.3f m, range bias %.3f m, loss %s "
      "(scale %.1f sigma); MRCLAM odometry lag %.2f s, along-track %.4g "
      "m^2/m, cross-track %.4g m^2/m, heading %.4g rad^2/rad + %.4g rad^2/m.",
      FLAGS_range_sigma, FLAGS_range_bias, FLAGS_loss.c_str(), FLAGS_loss_scale,
      FLAGS_odo_lag, FLAGS_odo_along_var, FLAGS_odo_cross_var,
      FLAGS_odo_heading_var_per_rad, FLAGS_odo_heading_var_per_m);
  std::string doc =
      "# rangepose on real data\n\n"
      "<!-- Generated by examples/mrclam (build/bin/mrclam --scenarios=... "
      "--table=docs/real_data.md); do not edit by hand. -->\n\n"
      "Every window of `../shared/data/real/scenarios/scenarios.json` (see "
      "`../shared/data/real/README.md`), estimated twice with "
      "`rangepose::Estimate`:\n\n"
      "- **real**: the robots' own odometry. MRCLAM: the raw "
      "`RobotN_Odometry.dat` (v, w) turned into pose samples (constant-twist "
      "arcs, `VelocityPoses` in `examples/common/mrclam.{h,cc}`) and given "
      "with the ranges to the stream API (`rangepose::BuildTeamProblem`, "
      "[streams.md](streams.md)), which interpolates the poses at the range "
      "times, propagates the increment covariances and puts both odometry "
      "frames at the body frames of the first range in the window (a range "
      "in an odometry gap longer than 1.5 s would be refused; the longest "
      "gap in these windows is 1.005 s). UPF_RPE "
      "(TurtleBot4, UWB + VIO): the scenario file's VIO poses.\n"
      "- **truth**: the ground-truth (Vicon) positions the scenario file "
      "carries, in the same frames, held fixed. Only range errors remain, "
      "so the two rows tell range errors from odometry errors.\n\n"
      "Reproduce (the data are not in this repository; MRCLAM comes from "
      "http://asrl.utias.utoronto.ca/datasets/mrclam/):\n\n"
      "```sh\n"
      "build/bin/mrclam --scenarios=../shared/data/real/scenarios/"
      "scenarios.json --table=docs/real_data.md\n"
      "```\n\n"
      "The truth is `T = GT_A(t_1)^-1 * GT_B(t_1)` with `t_1` the first range "
      "of the window (the scenario file's `T_oA_oB`, anchored at the "
      "window start, re-anchored to `t_1`). Position error is the distance "
      "between estimated and true translation; the 3σ bounds are 3 times the "
      "square roots of the diagonal of the reported marginal covariance; "
      "\"inside\" means all of x, y and θ are within their bounds. Status "
      "`unobservable` means rangepose refused to give a covariance: the "
      "robots moved in rigid formation (no pose is then reported, `-`), the "
      "information matrix is rank-deficient, or a standard deviation "
      "exceeds `max_standard_deviation` (0.5 rad in heading, or 0.5 x the "
      "ranges' RMS in translation); the pose is then the refined one, "
      "without bounds. `ambiguous` means another local minimum explains "
      "the ranges about as well (the errors are the best minimum's; the "
      "bounds and \"inside\" are those of the first listed minimum whose 3σ "
      "region holds the truth, else the best's). `ok (weak)` marks "
      "a full-rank answer whose 3σ heading bound exceeds 180° or position "
      "bound 5 m.\n\n"
      "## Noise models\n\n"
      "- **Ranges**: independent, sigma 0.15 m for both datasets (MRCLAM "
      "camera ranges: range minus ground-truth distance has sd 0.11-0.15 m "
      "and a +3-4 cm median; UPF UWB: sd 0.09-0.24 m, about 9 cm short). "
      "Huber loss at 2 sigma on the whitened residuals, because MRCLAM "
      "dataset 6 has outliers up to 3.5 m and UWB has spikes. No bias is "
      "subtracted (that would need the ground truth).\n"
      "- **MRCLAM odometry**: (v, w) are commanded velocities (lag about "
      "0.2 s, speed gain 0.93-0.97, yaw-rate gain 0.87-0.94). They are "
      "integrated at their own rate (about 100 Hz) 0.2 s late. Each step of "
      "length ds and turn dθ adds independent noise: along-track variance "
      "0.01 m²/m, cross-track 0.0025 m²/m, heading 0.025 rad²/rad·|dθ| + "
      "0.01 rad²/m·ds, propagated to first order. A gain error is "
      "systematic, not a random walk; these random-walk variances were "
      "chosen so that the predicted spread matches what dead reckoning "
      "actually does over 10-60 s: on about 440 random 10, 30 and 60 s windows "
      "of datasets 6 and 7 "
      "(all five robots; median 30 s window: 1.9 m driven, 140° turned, "
      "0.18 m and 7° drift, 90th percentile 0.36 m and 22°) the truth is "
      "inside the 3σ position and heading bounds in 99-100% of the windows, "
      "with mean NEES about 1 for position and 0.4-0.9 for heading "
      "(conservative on short windows). These windows include the "
      "scenario windows' robots and times, so the model is fitted, not "
      "validated, on this data.\n"
      "- **UPF VIO** (one increment per 1 Hz row): along-track variance "
      "0.1 m²/m (a random walk that reaches the measured 14-23% scale error "
      "after about 2.5 m), cross-track 0.01 m²/m, heading 0.002 rad²/rad + "
      "0.0005 rad²/m; taken from the data README's drift figures, not "
      "fitted.\n\n"
      "## Results\n\n";
  doc += std::string(settings) + "\n\n";
  doc += table;
  doc += "\n## Reader cross-checks (MRCLAM)\n\n";
  for (const std::string& note : notes) doc += "- " + note + "\n";
  return doc;
}

int RunScenarios() {
  const std::string data_dir = DataDir();
  std::vector<rangepose::mrclam::ScenarioInfo> scenarios;
  rangepose::Status s =
      rangepose::mrclam::ReadScenarios(FLAGS_scenarios, &scenarios);
  if (!s.ok()) {
    std::fprintf(stderr, "mrclam: %s\n", s.ToString().c_str());
    return rangepose::examples::IsDirectory(data_dir) ? 1 : 77;
  }
  // Scenario files are relative to the folder above scenarios/.
  std::string scenario_root = FLAGS_scenarios;
  for (int up = 0; up < 2; ++up) {
    const size_t slash = scenario_root.find_last_of('/');
    scenario_root =
        slash == std::string::npos ? "." : scenario_root.substr(0, slash);
  }
  std::map<std::string, std::unique_ptr<rangepose::mrclam::Dataset>> datasets;
  std::vector<CaseResult> results;
  std::vector<std::string> notes;
  for (const rangepose::mrclam::ScenarioInfo& info : scenarios) {
    std::fprintf(stderr, "mrclam: scenario %s ...\n", info.id.c_str());
    std::vector<rangepose::mrclam::ScenarioRow> rows;
    s = rangepose::mrclam::ReadScenarioCsv(
        rangepose::examples::JoinPath(scenario_root, info.file), &rows);
    if (!s.ok()) {
      std::fprintf(stderr, "mrclam: %s\n", s.ToString().c_str());
      return 1;
    }
    // Real odometry.
    CaseResult real;
    rangepose::Pose2 anchored_truth;
    if (info.is_mrclam()) {
      auto& d = datasets[info.dataset];
      const int a = std::atoi(info.robot_a.c_str());
      const int b = std::atoi(info.robot_b.c_str());
      if (!d || !d->robots.count(a) || !d->robots.count(b)) {
        std::vector<int> ids = {a, b};
        if (d) {
          for (const auto& entry : d->robots) ids.push_back(entry.first);
        }
        d = std::make_unique<rangepose::mrclam::Dataset>();
        s = rangepose::mrclam::LoadDataset(DatasetDir(data_dir, info.dataset),
                                           ids, d.get());
        if (!s.ok()) {
          std::fprintf(stderr, "mrclam: %s\n", s.ToString().c_str());
          return rangepose::examples::IsDirectory(data_dir) ? 1 : 77;
        }
      }
      rangepose::mrclam::WindowOptions options;
      options.robot_a = a;
      options.robot_b = b;
      options.start = info.t0;
      options.duration = info.duration;
      options.range_sigma = FLAGS_range_sigma;
      options.range_bias = FLAGS_range_bias;
      options.odometry = NoiseModelFromFlags();
      rangepose::mrclam::Window w;
      s = rangepose::mrclam::BuildWindow(*d, options, &w);
      if (!s.ok()) {
        real.status = "error";
        real.message = s.message();
      } else {
        real = Solve(w.problem, w.truth);
        // Cross-check the reader against the scenario file: the same
        // measurements, and the same truth once re-anchored.
        const rangepose::Pose2 expected =
            ReanchorTruth(info.truth, rows.front().a_true, rows.front().b_true);
        char note[512];
        std::snprintf(
            note, sizeof(note),
            "%s: reader found %zu ranges (scenario file %zu); truth at the "
            "first range from the ground-truth files vs the scenario file "
            "re-anchored: %.1f mm, %.3f deg",
            info.id.c_str(), w.times.size(), rows.size(),
            1e3 * (w.truth.translation() - expected.translation()).norm(),
            rangepose::WrapAngle(w.truth.theta - expected.theta) * kRadToDeg);
        notes.push_back(note);
      }
    } else {
      real = Solve(ScenarioProblem(rows, false, &anchored_truth, info.truth),
                   anchored_truth);
    }
    real.scenario = info.id;
    real.odometry = "real";
    PrintCase(real);
    results.push_back(real);
    // Ground-truth-derived positions from the scenario file.
    CaseResult truth =
        Solve(ScenarioProblem(rows, true, &anchored_truth, info.truth),
              anchored_truth);
    truth.scenario = info.id;
    truth.odometry = "truth";
    PrintCase(truth);
    results.push_back(truth);
  }
  for (const std::string& note : notes) std::printf("%s\n", note.c_str());

  // The table.
  int ok = 0, inside = 0, weak = 0;
  for (const CaseResult& c : results) {
    ok += c.status == "ok";
    inside += c.inside;
    weak += TableRow(c).find("(weak)") != std::string::npos;
  }
  std::string table;
  table +=
      "| scenario | odometry | N | position error (m) | heading error (deg) "
      "| 3σ x / y (m) | 3σ θ (deg) | truth inside 3σ | status |\n";
  table += "|---|---|---|---|---|---|---|---|---|\n";
  for (const CaseResult& c : results) table += TableRow(c) + "\n";
  char summary[256];
  std::snprintf(summary, sizeof(summary),
                "\n%d runs: %d with status ok (%d of them weak), %d with the "
                "truth inside all three 3-sigma bounds.\n",
                static_cast<int>(results.size()), ok, weak, inside);
  table += summary;
  if (FLAGS_table.empty()) {
    std::printf("\n%s", table.c_str());
  } else {
    FILE* f = std::fopen(FLAGS_table.c_str(), "w");
    if (f == nullptr) {
      std::fprintf(stderr, "mrclam: cannot write %s\n", FLAGS_table.c_str());
      return 1;
    }
    std::fputs(TableDocument(table, notes).c_str(), f);
    std::fclose(f);
    std::printf("%swrote %s\n", summary, FLAGS_table.c_str());
  }
  if (!FLAGS_output_dir.empty()) {
    const std::string path =
        rangepose::examples::JoinPath(FLAGS_output_dir, "mrclam_scenarios.csv");
    FILE* f = std::fopen(path.c_str(), "w");
    if (f == nullptr) {
      std::fprintf(stderr, "mrclam: cannot write %s\n", path.c_str());
      return 1;
    }
    WriteSummaryHeader(f);
    for (const CaseResult& c : results) WriteSummaryRow(f, c);
    std::fclose(f);
    std::printf("wrote %s\n", path.c_str());
  }
  if (FLAGS_check && inside < static_cast<int>(results.size())) return 1;
  return 0;
}

bool ValidateFlags() {
  bool ok = true;
  auto fail = [&ok](const char* message) {
    std::fprintf(stderr, "mrclam: %s (see --help)\n", message);
    ok = false;
  };
  if (!(FLAGS_window > 0)) fail("--window must be > 0");
  if (!(FLAGS_range_sigma > 0)) fail("--range_sigma must be > 0");
  if (!std::isfinite(FLAGS_range_bias)) fail("--range_bias must be finite");
  if (FLAGS_loss != "none" && FLAGS_loss != "huber" && FLAGS_loss != "cauchy") {
    fail("--loss must be none, huber or cauchy");
  }
  if (!(FLAGS_loss_scale > 0)) fail("--loss_scale must be > 0");
  if (!(FLAGS_odo_along_var >= 0 && FLAGS_odo_cross_var >= 0 &&
        FLAGS_odo_heading_var_per_rad >= 0 &&
        FLAGS_odo_heading_var_per_m >= 0)) {
    fail("the --odo_*_var flags must be >= 0");
  }
  if (!std::isfinite(FLAGS_odo_lag)) fail("--odo_lag must be finite");
  if (FLAGS_odometry != "real" && FLAGS_odometry != "truth") {
    fail("--odometry must be real or truth");
  }
  if (FLAGS_robot_a < 1 || FLAGS_robot_b < 1 ||
      FLAGS_robot_a == FLAGS_robot_b) {
    fail("--robot_a and --robot_b must be two different robot ids >= 1");
  }
  if (!FLAGS_table.empty() && FLAGS_scenarios.empty()) {
    fail("--table needs --scenarios");
  }
  return ok;
}

}  // namespace

int main(int argc, char** argv) {
  gflags::SetUsageMessage(kUsage);
  bool help = false;
  if (!rangepose::examples::ParseFlags(argc, argv, __FILE__, &help)) return 2;
  if (help) {
    rangepose::examples::PrintHelp("mrclam", kUsage, __FILE__);
    return 0;
  }
  if (!ValidateFlags()) return 2;
  return FLAGS_scenarios.empty() ? RunWindow() : RunScenarios();
}
