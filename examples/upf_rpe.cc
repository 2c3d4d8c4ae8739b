// rangepose example: the relative pose of two TurtleBot4s of y2d2/UPF_RPE
// (Durodie et al., VUB) from their UWB ranges and VIO odometry, compared with
// the Vicon truth. The dataset is not in this repository: the program reads
// DATA_DIR/upf_rpe/*_10hz.csv (format: examples/common/upf_rpe.h), DATA_DIR
// being --data_dir, else the environment variable RANGEPOSE_DATA_DIR, else
// ../shared/data/real beside the repository, the default location of a local
// copy of the dataset.
//
// One window (the default: exp4_los, 30 s from 145 s at 1 Hz, which is the
// upf_exp4_30s_1hz scenario): every 10th 10 Hz row of the window; at each
// row the UWB range (sigma --range_sigma, Huber loss) and each robot's VIO
// position re-anchored at the first row (each odometry frame is the robot's
// VIO body frame at t_1, heading = the planar yaw of the camera's forward
// axis); increments between consecutive rows with the VIO noise model below;
// rangepose::Estimate; the error against T = Vicon_A(t_1)^-1 * Vicon_B(t_1)
// with the reported 3-sigma bounds. Windows where either robot's VIO is
// invalid (the file's validity flag is 0 at any 10 Hz row of the window) are
// rejected.
//
//   build/bin/upf_rpe
//   build/bin/upf_rpe --file=exp2_los_10hz.csv --start=90 --window=60
//   build/bin/upf_rpe --sweep --sweep_window=30 --table=docs/upf_rpe.md
//
// With --sweep every non-overlapping window of --sweep_window seconds of all
// six files is run, with the VIO (real) and with the Vicon poses in the same
// frames held fixed (truth: ranges are then the only error source); the
// summary table goes to --table (markdown) or stdout.
//
// Exit status: 0 ok; 1 a step failed (or, with --check, the truth is outside
// the 3-sigma bounds); 2 bad command line; 77 the data are missing.
#include "upf_rpe.h"

#include <gflags/gflags.h>
#include <sys/stat.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "example_flags.h"
#include "rangepose/solvers/estimator.h"
#include "truth_comparison.h"

#ifndef RANGEPOSE_DEFAULT_DATA_DIR
#define RANGEPOSE_DEFAULT_DATA_DIR "../shared/data/real"
#endif

DEFINE_string(data_dir, "",
              "Data directory (holding upf_rpe/). Empty: the environment "
              "variable RANGEPOSE_DATA_DIR, else ../shared/data/real beside "
              "the repository (" RANGEPOSE_DEFAULT_DATA_DIR ").");
DEFINE_string(file, "exp4_los_10hz.csv",
              "The 10 Hz CSV: a name under DATA_DIR/upf_rpe/ or a path "
              "(containing '/').");
DEFINE_string(robot_a, "tb2",
              "Robot 1 of the estimate (frame {1}): tb2 or "
              "tb3.");
DEFINE_string(robot_b, "tb3", "Robot 2 of the estimate (frame {2}).");
DEFINE_double(start, 145.0, "Window start, s after the file's first row.");
DEFINE_double(window, 30.0, "Window length, s (> 0).");
DEFINE_double(rate, 1.0,
              "Measurement rate, Hz: every (10 / rate)-th 10 Hz row is used "
              "(10 must be a multiple of the rate's period in rows: 10, 5, "
              "2, 1, 0.5, ...).");
DEFINE_double(range_sigma, 0.2,
              "UWB range noise standard deviation, m. The data README "
              "measured sd 0.09-0.24 m against the Vicon centre distance, "
              "median 9 cm short, with occasional spikes (hence the Huber "
              "loss).");
DEFINE_double(range_bias, 0.0,
              "Subtracted from every range, m (the measured median is "
              "-0.09 m; left at 0 so that no truth-derived calibration is "
              "used by default).");
DEFINE_string(loss, "huber",
              "Robust loss on the whitened range residuals: none, huber or "
              "cauchy.");
DEFINE_double(loss_scale, 2.0, "Loss scale, in sigmas of the range.");
DEFINE_double(vio_along_var, 0.1,
              "VIO along-track variance per metre driven, m^2/m.");
DEFINE_double(vio_cross_var, 0.01,
              "VIO cross-track variance per metre driven, m^2/m.");
DEFINE_double(vio_heading_var_per_rad, 0.002,
              "VIO heading variance per radian turned, rad^2/rad.");
DEFINE_double(vio_heading_var_per_m, 0.0005,
              "VIO heading variance per metre driven, rad^2/m.");
DEFINE_string(odometry, "real",
              "Single window: real (the VIO with the noise model) or truth "
              "(the Vicon positions in the same frames, held fixed: only "
              "range errors remain).");
DEFINE_bool(sweep, false,
            "Run every non-overlapping --sweep_window s window of all six "
            "files instead of one window.");
DEFINE_double(sweep_window, 30.0, "Window length of --sweep, s (> 0).");
DEFINE_string(table, "",
              "With --sweep: write the markdown page here (e.g. "
              "docs/upf_rpe.md); otherwise the table is printed.");
DEFINE_string(output_dir, "",
              "Write CSV files here (upf_rpe_window.csv and "
              "upf_rpe_summary.csv, or upf_rpe_sweep.csv with --sweep). The "
              "directory must exist.");
DEFINE_bool(check, false,
            "Exit with status 1 when the estimate fails or the truth is "
            "outside the 3-sigma bounds (single window).");

namespace {

constexpr const char* kUsage =
    R"(relative pose of two TurtleBot4s of y2d2/UPF_RPE from their UWB ranges
and VIO odometry, against the Vicon truth.

Usage: upf_rpe [--data_dir=DIR] [--file=exp4_los_10hz.csv] [--start=S]
               [--window=T] [--rate=HZ] [--robot_a=tb2] [--robot_b=tb3]
               [--odometry=real|truth] [--range_sigma=M] [--loss=huber]
               [--output_dir=DIR] [--check]
       upf_rpe --sweep [--sweep_window=T] [--table=docs/upf_rpe.md]

Measurements: every (10/rate)-th 10 Hz row from --start for --window s; the
UWB range with sigma --range_sigma and a Huber loss; u, v = each robot's VIO
position re-anchored at the first row (odometry frame = VIO body frame at
t_1, heading = planar yaw of the camera forward axis). VIO noise model per
increment between measurements, of chord length d and turn a, independent:
along-track variance vio_along_var*d, cross-track vio_cross_var*d, heading
vio_heading_var_per_rad*|a| + vio_heading_var_per_m*d (the "UPF VIO" model of
docs/real_data.md, from the README's drift figures; not fitted). Windows in
which a robot's VIO is invalid at any 10 Hz row are rejected.
Truth: T = Vicon_A(t_1)^-1 * Vicon_B(t_1). Reported: position and heading
error, 3-sigma bounds of x, y, theta from the marginal covariance, whether the
truth is inside them, the status (ok / unobservable / error).
Exit status: 0 ok; 1 a step failed (or, with --check, the truth is outside
the 3-sigma bounds); 2 bad command line; 77 the data are missing.)";

constexpr double kPi = 3.14159265358979323846;
constexpr double kRadToDeg = 180.0 / kPi;
const double kNaN = std::nan("");

const char* const kFiles[] = {
    "exp1_los_10hz.csv", "exp2_los_10hz.csv", "exp3_los_10hz.csv",
    "exp4_los_10hz.csv", "exp5_los_10hz.csv", "exp1_unobservable_10hz.csv"};

std::string DataDir() {
  return rangepose::examples::DataDirectory(FLAGS_data_dir,
                                            RANGEPOSE_DEFAULT_DATA_DIR);
}

std::string CsvPath(const std::string& file) {
  if (file.find('/') != std::string::npos) return file;
  return rangepose::examples::JoinPath(
      rangepose::examples::JoinPath(DataDir(), "upf_rpe"), file);
}

int Stride() { return static_cast<int>(std::lround(10.0 / FLAGS_rate)); }

rangepose::upf_rpe::WindowOptions OptionsFromFlags() {
  rangepose::upf_rpe::WindowOptions o;
  o.robot_a = FLAGS_robot_a;
  o.robot_b = FLAGS_robot_b;
  o.start = FLAGS_start;
  o.duration = FLAGS_window;
  o.stride = Stride();
  o.range_sigma = FLAGS_range_sigma;
  o.range_bias = FLAGS_range_bias;
  o.vio.along_variance_per_m = FLAGS_vio_along_var;
  o.vio.cross_variance_per_m = FLAGS_vio_cross_var;
  o.vio.heading_variance_per_rad = FLAGS_vio_heading_var_per_rad;
  o.vio.heading_variance_per_m = FLAGS_vio_heading_var_per_m;
  return o;
}

// The result of one estimate against the truth.
struct CaseResult : rangepose::examples::TruthComparison {
  std::string file;
  double start = 0.0;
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

// The Vicon variant of a window: the Vicon poses in the same frames, held
// fixed (no odometry uncertainty).
rangepose::EstimationProblem TruthPositionsProblem(
    const rangepose::upf_rpe::Window& w) {
  rangepose::EstimationProblem p;
  for (size_t k = 0; k < w.times.size(); ++k) {
    rangepose::RangeMeasurement m = w.problem.measurements[k];
    m.u = w.robot_a_true_poses[k].translation();
    m.v = w.robot_b_true_poses[k].translation();
    p.measurements.push_back(m);
  }
  return p;
}

void PrintCase(const CaseResult& c) {
  std::printf("  %-27s %6.1f s %-5s N=%3d status %-12s", c.file.c_str(),
              c.start, c.odometry.c_str(), c.num_measurements,
              c.status.c_str());
  if (c.has_pose) {
    std::printf(" pos err %.3f m, heading err %6.2f deg", c.position_error,
                c.heading_error * kRadToDeg);
  }
  if (c.has_covariance) {
    std::printf(", 3 sigma x %.3f y %.3f m th %.2f deg, %s%s", c.bound3(0),
                c.bound3(1), c.bound3(2) * kRadToDeg,
                c.inside ? "inside" : "OUTSIDE", c.weak ? " (weak)" : "");
  }
  if (!c.message.empty()) std::printf(" (%s)", c.message.c_str());
  std::printf("\n");
}

void WriteSummaryHeader(FILE* f) {
  std::fprintf(f,
               "file,start_s,odometry,n,status,x,y,theta,truth_x,truth_y,"
               "truth_theta,position_error_m,heading_error_rad,bound3_x_m,"
               "bound3_y_m,bound3_theta_rad,inside_3sigma,weak,nees,"
               "range_outliers\n");
}

void WriteSummaryRow(FILE* f, const CaseResult& c) {
  std::fprintf(f,
               "%s,%.1f,%s,%d,%s,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,"
               "%.6f,%.6f,%d,%d,%.4f,%d\n",
               c.file.c_str(), c.start, c.odometry.c_str(), c.num_measurements,
               c.status.c_str(), c.has_pose ? c.estimate.x : kNaN,
               c.has_pose ? c.estimate.y : kNaN,
               c.has_pose ? c.estimate.theta : kNaN, c.truth.x, c.truth.y,
               c.truth.theta, c.position_error, c.heading_error, c.bound3(0),
               c.bound3(1), c.bound3(2), c.inside ? 1 : 0, c.weak ? 1 : 0,
               c.nees, c.outliers);
}

bool WriteWindowCsv(const std::string& path,
                    const rangepose::upf_rpe::Window& w,
                    const rangepose::EstimationProblem& problem,
                    const CaseResult& c) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f,
               "t_rel_s,t_abs_s,range_m,range_vicon_m,ua_x,ua_y,vb_x,vb_y,"
               "a_vicon_x,a_vicon_y,b_vicon_x,b_vicon_y,range_at_estimate_m\n");
  for (size_t k = 0; k < w.times.size() && k < problem.measurements.size();
       ++k) {
    const rangepose::RangeMeasurement& m = problem.measurements[k];
    const double predicted =
        c.has_pose ? (c.estimate.Transform(m.v) - m.u).norm() : kNaN;
    std::fprintf(f,
                 "%.3f,%.4f,%.4f,%.4f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,"
                 "%.5f,%.4f\n",
                 w.times[k] - w.t0, w.times[k], w.raw_ranges[k],
                 w.true_ranges[k], m.u.x(), m.u.y(), m.v.x(), m.v.y(),
                 w.robot_a_true_poses[k].x, w.robot_a_true_poses[k].y,
                 w.robot_b_true_poses[k].x, w.robot_b_true_poses[k].y,
                 predicted);
  }
  std::fclose(f);
  return true;
}

// Path length of a pose chain, m.
double PathLength(const std::vector<rangepose::Pose2>& poses) {
  double length = 0.0;
  for (size_t k = 1; k < poses.size(); ++k) {
    length += (poses[k].translation() - poses[k - 1].translation()).norm();
  }
  return length;
}

int RunWindow() {
  const std::string path = CsvPath(FLAGS_file);
  if (!rangepose::examples::IsRegularFile(path)) {
    std::fprintf(stderr,
                 "upf_rpe: %s not found (set --data_dir, --file or "
                 "RANGEPOSE_DATA_DIR; the data are described in "
                 "../shared/data/real/README.md)\n",
                 path.c_str());
    return 77;
  }
  rangepose::upf_rpe::Recording rec;
  rangepose::Status s = rangepose::upf_rpe::ReadCsv(path, &rec);
  if (!s.ok()) {
    std::fprintf(stderr, "upf_rpe: %s\n", s.ToString().c_str());
    return 1;
  }
  const rangepose::upf_rpe::WindowOptions options = OptionsFromFlags();
  rangepose::upf_rpe::Window w;
  s = rangepose::upf_rpe::BuildWindow(rec, options, &w);
  if (!s.ok()) {
    std::fprintf(stderr, "upf_rpe: %s\n", s.ToString().c_str());
    return 1;
  }
  std::vector<double> errors;
  for (size_t k = 0; k < w.times.size(); ++k) {
    errors.push_back(w.raw_ranges[k] - w.true_ranges[k]);
  }
  std::sort(errors.begin(), errors.end());
  std::printf(
      "upf_rpe: %s, %s (A) and %s (B), window %.1f + %.1f s at %.2f Hz: %zu "
      "ranges (%s)\n",
      path.c_str(), FLAGS_robot_a.c_str(), FLAGS_robot_b.c_str(), FLAGS_start,
      FLAGS_window, 10.0 / options.stride, w.times.size(),
      FLAGS_odometry == "real" ? "VIO" : "Vicon positions");
  std::printf(
      "  range minus Vicon distance: median %+.3f m, min %+.3f, max %+.3f "
      "(information only; not used)\n",
      errors[errors.size() / 2], errors.front(), errors.back());
  std::printf("  path length (Vicon): A %.2f m, B %.2f m\n",
              PathLength(w.robot_a_true_poses),
              PathLength(w.robot_b_true_poses));
  const rangepose::EstimationProblem problem =
      FLAGS_odometry == "real" ? w.problem : TruthPositionsProblem(w);
  CaseResult c = Solve(problem, w.truth);
  c.file = FLAGS_file;
  c.start = FLAGS_start;
  c.odometry = FLAGS_odometry;
  std::printf(
      "  truth    x %8.4f  y %8.4f  theta %8.4f (frame {2} = %s's body at "
      "t_1 in %s's)\n",
      w.truth.x, w.truth.y, w.truth.theta, FLAGS_robot_b.c_str(),
      FLAGS_robot_a.c_str());
  if (c.has_pose) {
    std::printf("  estimate x %8.4f  y %8.4f  theta %8.4f\n", c.estimate.x,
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
        rangepose::examples::JoinPath(FLAGS_output_dir, "upf_rpe_window.csv");
    const std::string summary_path =
        rangepose::examples::JoinPath(FLAGS_output_dir, "upf_rpe_summary.csv");
    FILE* f = std::fopen(summary_path.c_str(), "w");
    if (f == nullptr || !WriteWindowCsv(window_path, w, problem, c)) {
      if (f != nullptr) std::fclose(f);
      std::fprintf(stderr, "upf_rpe: cannot write to %s\n",
                   FLAGS_output_dir.c_str());
      return 1;
    }
    WriteSummaryHeader(f);
    WriteSummaryRow(f, c);
    std::fclose(f);
    std::printf("wrote %s and %s\n", window_path.c_str(), summary_path.c_str());
  }
  if (FLAGS_check && !c.inside) {
    std::fprintf(stderr,
                 "--check: the truth is not inside the 3-sigma "
                 "bounds\n");
    return 1;
  }
  return 0;
}

// --- The sweep. ---

double Median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct FileSummary {
  std::string file;
  std::string odometry;
  int windows = 0;
  int rejected = 0;  // invalid VIO
  int ok = 0, weak = 0, unobservable = 0, failed = 0;
  int with_covariance = 0, inside = 0;
  std::vector<double> position_errors, heading_errors;  // ok results
};

std::string Fmt(const char* format, double value) {
  if (!std::isfinite(value)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

std::string SummaryTable(const std::vector<FileSummary>& summaries) {
  std::string t =
      "| file | odometry | windows | rejected (invalid VIO) | ok (weak) | "
      "unobservable | other failures | median position error (m) | median "
      "heading error (deg) | truth inside 3σ |\n"
      "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const FileSummary& s : summaries) {
    std::vector<double> abs_heading;
    for (double h : s.heading_errors) abs_heading.push_back(std::abs(h));
    t += "| " + s.file + " | " + s.odometry + " | " +
         std::to_string(s.windows) + " | " + std::to_string(s.rejected) +
         " | " + std::to_string(s.ok) + " (" + std::to_string(s.weak) + ") | " +
         std::to_string(s.unobservable) + " | " + std::to_string(s.failed) +
         " | " + Fmt("%.3f", Median(s.position_errors)) + " | " +
         Fmt("%.1f", Median(abs_heading) * kRadToDeg) + " | " +
         std::to_string(s.inside) + " / " + std::to_string(s.with_covariance) +
         " |\n";
  }
  return t;
}

std::string SettingsLine() {
  char buffer[512];
  std::snprintf(
      buffer, sizeof(buffer),
      "Settings: %.0f s non-overlapping windows from 0 s, %.2f Hz "
      "(every %d-th 10 Hz row), robots %s (A) and %s (B); UWB sigma %.3f m, "
      "bias %.3f m, loss %s (scale %.1f sigma); VIO along-track %.4g "
      "m^2/m, cross-track %.4g m^2/m, heading %.4g rad^2/rad + %.4g "
      "rad^2/m (not fitted).",
      FLAGS_sweep_window, 10.0 / Stride(), Stride(), FLAGS_robot_a.c_str(),
      FLAGS_robot_b.c_str(), FLAGS_range_sigma, FLAGS_range_bias,
      FLAGS_loss.c_str(), FLAGS_loss_scale, FLAGS_vio_along_var,
      FLAGS_vio_cross_var, FLAGS_vio_heading_var_per_rad,
      FLAGS_vio_heading_var_per_m);
  return buffer;
}

std::string Page(const std::string& table, const std::string& notes) {
  return "# UPF_RPE: two TurtleBot4s, UWB ranges + VIO odometry\n\n"
         "Relative pose of two TurtleBot4s of y2d2/UPF_RPE (Durodié et al., "
         "VUB; GPL-3.0 data, not in this repository) from their UWB ranges "
         "and VIO odometry, against Vicon. The 10 Hz CSVs are described in "
         "`../shared/data/real/README.md`, section 2. Reader: "
         "`examples/common/upf_rpe.{h,cc}`; example: `examples/upf_rpe.cc`.\n"
         "\n"
         "Reproduce this page (from the repository root, with the data in "
         "`../shared/data/real` or `RANGEPOSE_DATA_DIR`):\n\n"
         "```\nbuild/bin/upf_rpe --sweep --sweep_window=30 "
         "--table=docs/upf_rpe.md\n```\n\n"
         "One window: `build/bin/upf_rpe --file=exp4_los_10hz.csv --start=145 "
         "--window=30` (the default; the `upf_exp4_30s_1hz` scenario).\n\n"
         "## Problem\n\n"
         "- Measurements: every 10th 10 Hz row (1 Hz, `--rate`). Range: "
         "`uwb_range_m`, sigma 0.2 m (the README measured sd 0.09-0.24 m and "
         "a median 9 cm short against the Vicon centre distance, with "
         "spikes), no bias correction, Huber loss at 2 sigma.\n"
         "- Odometry: each robot's VIO pose re-anchored at the window's first "
         "row, `p(t) = vio(t_1)^-1 * vio(t)` with the planar yaw "
         "`_vio_yaw` (direction of the camera's forward axis). The odometry "
         "frames are the VIO body frames at t_1.\n"
         "- Built with the stream API (`rangepose::BuildTeamProblem`, "
         "[streams.md](streams.md)): every 10 Hz VIO pose of the window is an "
         "odometry sample and the measurements are ranges at their rows, so "
         "the covariance of the increment between two measurements is "
         "propagated through the ten 10 Hz VIO steps between them (before "
         "this, one straight chord per 1 s increment).\n"
         "- VIO noise model per 10 Hz step "
         "(chord length d, turn a; independent along/cross-track and "
         "heading): along-track 0.1 m²/m · d, cross-track 0.01 m²/m · d, "
         "heading 0.002 rad²/rad · |a| + 0.0005 rad²/m · d. This is the "
         "\"UPF VIO\" model of `docs/real_data.md`, chosen from the README's "
         "drift figures (scale 1.14-1.23, 0.2-0.5 m and 1-3° per 30 s); "
         "**not fitted**. The along-track random walk stands in for the "
         "VIO's systematic 14-23% scale error.\n"
         "- Invalid VIO: a window in which either robot's `_vio_valid` is 0 "
         "at any 10 Hz row between its first and last measurement is "
         "**rejected** (not estimated) and counted in the table.\n"
         "- Truth: `T = Vicon_A(t_1)^-1 * Vicon_B(t_1)` in SE(2).\n\n"
         "## Frames: VIO body vs Vicon body\n\n"
         "The VIO yaw is the heading of the camera's forward axis. Checked on "
         "all files (1 s increments with more than 0.15 m of Vicon motion): "
         "the direction of motion in the VIO body frame has a median of "
         "-0.8° to +0.6°, so the VIO heading is the driving direction. In the "
         "Vicon body frame it is -0.2° to +0.4° for tb2 but +1.5° to +1.9° "
         "for tb3: tb3's Vicon body x axis is about 2° off its driving "
         "direction. The truth heading (and so the heading error) therefore "
         "carries a systematic error of about 2° (uncorrected, since the "
         "correction would be derived from the truth). The VIO over-reports "
         "distance by a median factor of 1.12-1.19 on these increments.\n\n"
         "## Sweep\n\n" +
         SettingsLine() + "\n\n" + table + "\n" + notes;
}

int RunSweep() {
  const std::string dir = rangepose::examples::JoinPath(DataDir(), "upf_rpe");
  for (const char* file : kFiles) {
    if (!rangepose::examples::IsRegularFile(
            rangepose::examples::JoinPath(dir, file))) {
      std::fprintf(stderr,
                   "upf_rpe: %s not found (set --data_dir or "
                   "RANGEPOSE_DATA_DIR)\n",
                   rangepose::examples::JoinPath(dir, file).c_str());
      return 77;
    }
  }
  std::vector<FileSummary> summaries;
  std::vector<CaseResult> all;
  for (const char* file : kFiles) {
    rangepose::upf_rpe::Recording rec;
    rangepose::Status s = rangepose::upf_rpe::ReadCsv(
        rangepose::examples::JoinPath(dir, file), &rec);
    if (!s.ok()) {
      std::fprintf(stderr, "upf_rpe: %s\n", s.ToString().c_str());
      return 1;
    }
    const double length = rec.rows.back().time - rec.rows.front().time;
    FileSummary real, truth;
    real.file = truth.file = file;
    real.odometry = "real";
    truth.odometry = "truth";
    // The rows cover length + 0.1 s (10 Hz).
    for (double start = 0.0; start + FLAGS_sweep_window <= length + 0.1 + 0.01;
         start += FLAGS_sweep_window) {
      rangepose::upf_rpe::WindowOptions options = OptionsFromFlags();
      options.start = start;
      // Non-overlapping: the last row of one window is not the first of the
      // next.
      options.duration = FLAGS_sweep_window - 0.1;
      rangepose::upf_rpe::Window w;
      s = rangepose::upf_rpe::BuildWindow(rec, options, &w);
      ++real.windows;
      ++truth.windows;
      if (!s.ok()) {
        const bool invalid = s.message().rfind("invalid VIO", 0) == 0;
        real.rejected += invalid;
        truth.rejected += invalid;
        real.failed += !invalid;
        truth.failed += !invalid;
        std::printf("  %-27s %6.1f s rejected: %s\n", file, start,
                    s.message().c_str());
        continue;
      }
      for (FileSummary* summary : {&real, &truth}) {
        const bool is_real = summary == &real;
        CaseResult c =
            Solve(is_real ? w.problem : TruthPositionsProblem(w), w.truth);
        c.file = file;
        c.start = start;
        c.odometry = summary->odometry;
        PrintCase(c);
        if (c.status == "ok") {
          ++summary->ok;
          summary->weak += c.weak;
          summary->position_errors.push_back(c.position_error);
          summary->heading_errors.push_back(c.heading_error);
        } else if (c.status == "unobservable") {
          ++summary->unobservable;
        } else {
          ++summary->failed;
        }
        if (c.has_covariance) {
          ++summary->with_covariance;
          summary->inside += c.inside;
        }
        all.push_back(c);
      }
    }
    summaries.push_back(real);
    summaries.push_back(truth);
  }
  const std::string table = SummaryTable(summaries);
  // Notes on the unobservable file (tb2 never moves).
  std::string notes =
      "Columns: `windows` non-overlapping windows per file; `rejected` "
      "windows with invalid VIO (not estimated); `ok (weak)` full-rank "
      "answers, weak = a 3σ heading bound beyond 180° or a 3σ position "
      "bound beyond 5 m; median errors over the ok answers (heading: "
      "absolute); `truth inside 3σ` counts answers with x, y and θ all "
      "inside their 3σ bounds, over those with a covariance. `real` uses the "
      "VIO with the noise model; `truth` holds the Vicon positions in the "
      "same frames fixed, so that only range errors remain.\n\n"
      "Unobservable file (`exp1_unobservable_10hz.csv`, tb2 static): ";
  int unob_ok = 0, unob_unobservable = 0, unob_other = 0, unob_weak = 0;
  for (const CaseResult& c : all) {
    if (c.file != "exp1_unobservable_10hz.csv" || c.odometry != "real") {
      continue;
    }
    if (c.status == "ok") {
      ++unob_ok;
      unob_weak += c.weak;
    } else if (c.status == "unobservable") {
      ++unob_unobservable;
    } else {
      ++unob_other;
    }
  }
  std::string outside, unobservable_lines;
  for (const CaseResult& c : all) {
    char line[256];
    if (c.has_covariance && !c.inside) {
      std::snprintf(line, sizeof(line),
                    "- %s from %.0f s (%s): position error %.2f m, heading "
                    "error %.1f°, outside its 3σ bounds.\n",
                    c.file.c_str(), c.start, c.odometry.c_str(),
                    c.position_error, c.heading_error * kRadToDeg);
      outside += line;
    }
    if (c.file == "exp1_unobservable_10hz.csv") {
      std::snprintf(line, sizeof(line), "- from %.0f s (%s): status ", c.start,
                    c.odometry.c_str());
      unobservable_lines += std::string(line) + c.status +
                            (c.message.empty() ? "" : ": " + c.message) + "\n";
    }
  }
  notes = "Answers outside their 3σ bounds:\n\n" +
          (outside.empty() ? std::string("- none\n") : outside) + "\n" + notes;
  notes += "with the VIO, " + std::to_string(unob_unobservable) +
           " window(s) unobservable, " + std::to_string(unob_ok) + " ok (" +
           std::to_string(unob_weak) + " weak), " + std::to_string(unob_other) +
           " other statuses; windows with invalid tb3 VIO (rows 0-23 and "
           "335-358) are rejected. With A static the ranges constrain B's "
           "trajectory only up to a rotation about A, so the heading is not "
           "determined.\n\n" +
           unobservable_lines;
  if (FLAGS_table.empty()) {
    std::printf("\n%s\n%s\n%s", SettingsLine().c_str(), table.c_str(),
                notes.c_str());
  } else {
    FILE* f = std::fopen(FLAGS_table.c_str(), "w");
    if (f == nullptr) {
      std::fprintf(stderr, "upf_rpe: cannot write %s\n", FLAGS_table.c_str());
      return 1;
    }
    const std::string page = Page(table, notes);
    std::fputs(page.c_str(), f);
    std::fclose(f);
    std::printf("\n%s\nwrote %s\n", table.c_str(), FLAGS_table.c_str());
  }
  if (!FLAGS_output_dir.empty()) {
    const std::string path =
        rangepose::examples::JoinPath(FLAGS_output_dir, "upf_rpe_sweep.csv");
    FILE* f = std::fopen(path.c_str(), "w");
    if (f == nullptr) {
      std::fprintf(stderr, "upf_rpe: cannot write %s\n", path.c_str());
      return 1;
    }
    WriteSummaryHeader(f);
    for (const CaseResult& c : all) WriteSummaryRow(f, c);
    std::fclose(f);
    std::printf("wrote %s\n", path.c_str());
  }
  return 0;
}

bool ValidateFlags() {
  bool ok = true;
  auto fail = [&ok](const char* message) {
    std::fprintf(stderr, "upf_rpe: %s (see --help)\n", message);
    ok = false;
  };
  if (!(FLAGS_window > 0)) fail("--window must be > 0");
  if (!(FLAGS_sweep_window > 0)) fail("--sweep_window must be > 0");
  if (!(FLAGS_start >= 0)) fail("--start must be >= 0");
  if (!(FLAGS_rate > 0 && FLAGS_rate <= 10)) {
    fail("--rate must be in (0, 10] Hz");
  } else if (std::abs(10.0 / FLAGS_rate - Stride()) > 1e-6) {
    fail("--rate must be 10 Hz divided by a whole number of rows");
  }
  if (!(FLAGS_range_sigma > 0)) fail("--range_sigma must be > 0");
  if (!std::isfinite(FLAGS_range_bias)) fail("--range_bias must be finite");
  if (FLAGS_loss != "none" && FLAGS_loss != "huber" && FLAGS_loss != "cauchy") {
    fail("--loss must be none, huber or cauchy");
  }
  if (!(FLAGS_loss_scale > 0)) fail("--loss_scale must be > 0");
  if (!(FLAGS_vio_along_var >= 0 && FLAGS_vio_cross_var >= 0 &&
        FLAGS_vio_heading_var_per_rad >= 0 &&
        FLAGS_vio_heading_var_per_m >= 0)) {
    fail("the --vio_*_var flags must be >= 0");
  }
  if (FLAGS_odometry != "real" && FLAGS_odometry != "truth") {
    fail("--odometry must be real or truth");
  }
  if (rangepose::upf_rpe::RobotIndex(FLAGS_robot_a) < 0 ||
      rangepose::upf_rpe::RobotIndex(FLAGS_robot_b) < 0 ||
      FLAGS_robot_a == FLAGS_robot_b) {
    fail("--robot_a and --robot_b must be tb2 and tb3 (either order)");
  }
  if (!FLAGS_table.empty() && !FLAGS_sweep) fail("--table needs --sweep");
  return ok;
}

}  // namespace

int main(int argc, char** argv) {
  gflags::SetUsageMessage(kUsage);
  bool help = false;
  if (!rangepose::examples::ParseFlags(argc, argv, __FILE__, &help)) return 2;
  if (help) {
    rangepose::examples::PrintHelp("upf_rpe", kUsage, __FILE__);
    return 0;
  }
  if (!ValidateFlags()) return 2;
  return FLAGS_sweep ? RunSweep() : RunWindow();
}
