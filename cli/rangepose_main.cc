// rangepose: relative pose of two robots from range measurements (Trawny &
// Roumeliotis, ICRA 2010), from a JSON file to a JSON answer. See --help;
// docs/format.md is the reference for the flags, the JSON input and output
// and the exit codes.
#include <gflags/gflags.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "estimate_io.h"
#include "json_io.h"
#include "online_cli.h"
#include "rangepose/solvers/estimator.h"
#include "solve.h"
#include "stream_io.h"
#include "team_cli.h"

#ifndef RANGEPOSE_VERSION
#define RANGEPOSE_VERSION "unknown"
#endif

DEFINE_string(input, "", "Input JSON file, or - for standard input.");
DEFINE_string(output, "-", "Output JSON file, or - for standard output.");
DEFINE_string(init, "sdwls",
              "sdwls (global SD-WLS, N >= 3) or linear (Zhou & Roumeliotis "
              "5-distance method, N >= 5).");
DEFINE_string(refine, "ceres",
              "ceres (the outlier stage, the initializer, with odometry the "
              "relinearised SD-WLS pass, then Ceres refinement of the "
              "maximum-likelihood cost (5) from every SD-WLS minimum, with "
              "the marginal covariance and the observability and ambiguity "
              "checks) or none (the initializer's answer alone: one stage, "
              "no covariance).");
DEFINE_string(loss, "none",
              "Robust loss on the whitened range residuals of the Ceres "
              "refinement: none, huber or cauchy (needs --refine=ceres).");
DEFINE_string(loss_scale, "2",
              "Scale of --loss=huber|cauchy, in units of the whitened "
              "residual (sigmas); finite and > 0.");
DEFINE_bool(no_covariance, false,
            "Do not compute the covariance of the pose (the observability "
            "check still runs; needs --refine=ceres).");
DEFINE_bool(no_second_pass, false,
            "Skip the relinearised SD-WLS pass with odometry (stage "
            "sdwls_relinearized; needs --refine=ceres).");
DEFINE_bool(no_outlier_rejection, false,
            "Use every range: skip the outlier stage (stage "
            "outlier_rejection, which otherwise runs from 8 independent "
            "ranges, with or without odometry; needs --refine=ceres).");

namespace rangepose {
namespace cli {
namespace {

constexpr const char* kUsage =
    R"(estimates the pose of robot 2's frame in robot 1's frame
from robot-to-robot distances and odometry (Trawny & Roumeliotis, ICRA 2010).

Usage: rangepose --input=FILE|- [--output=FILE|-] [--init=sdwls|linear]
                 [--refine=ceres|none] [--loss=none|huber|cauchy]
                 [--loss_scale=S] [--no_covariance] [--no_second_pass]
                 [--no_outlier_rejection]
       rangepose --help | --version

docs/format.md in the source tree describes the flags, the input and the
output completely, docs/pipeline.md the stages and statuses. In short:

Input (JSON, metres and radians; the answer is frame {2} in frame {1}):
  {"measurements": [
     {"u": [x, y], "v": [x, y], "range": d, "sigma": s}, ...],    N >= 3
   "range_covariance": [[...N x N...]]}    optional; replaces the sigmas
                                 (leave them out, or sqrt of its diagonal)
  u: robot 1's position in frame {1}; v: robot 2's position in frame {2};
  range: measured distance; sigma: its standard deviation.
  A measurement may give "pose1": [x, y, theta] (robot 1 in {1}) instead of
  or as well as u (they must agree), likewise "pose2" for v, and
  "odom1_cov" / "odom2_cov": 3 x 3 covariance (x, y, theta) of that robot's
  odometry increment since the previous measurement, in the previous pose's
  frame (needs poseK on both; not allowed on the first measurement).
  Odometry is used by --refine=ceres when any odomK_cov is given: then every
  measurement needs pose1 and pose2 and every one after the first both
  odom1_cov and odom2_cov (positive definite). With poses but no odomK_cov
  the positions are taken as exact and the headings are unused.
  Unknown and duplicate fields are errors.

Output (JSON; never NaN or infinity):
  {"status": "ok", "num_measurements": N,
   "pose": {"x", "y", "theta"}, "cost": the last stage's cost,
   "covariance": [[3 x 3]]  (x, y, theta; not with --refine=none or
                             --no_covariance),
   "outliers": [indices of the ranges rejected as outliers]  (when the
               outlier stage ran: --refine=ceres and 8 or more independent
               ranges, with or without odometry),
   "minima": [{"x", "y", "theta", "cost", "covariance"}]  (--refine=ceres:
               the refined local minima, best first; one when ok),
   "stages": [{"name", "pose", "cost", "seconds", ...}]}
  Stages, in order: "outlier_rejection" (when it ran), "sdwls" (or
  "heading_grid" when SD-WLS fails numerically, or "linear"),
  "sdwls_relinearized" (with odometry), "refine" ("termination",
  "iterations"). The SD-WLS and linear stages list "candidates": every real
  stationary point of (13) found, lowest cost first, each with its cost and
  "is_minimum". --refine=none gives the first stage only ("sdwls" also has
  "num_complex_solutions", "linear" has "condition_number" with either).
  SD-WLS costs are (13); the refine cost is 1/2 sum of squared whitened
  residuals of (5), including the odometry residuals.
  Several poses fit about equally well: {"status": "ambiguous", "message",
  then as for ok, with every such minimum under "minima"}, exit status 4.
  Pose not determined: {"status": "unobservable", "message": "...", then the
  pose, cost and stages that were found, without covariance}, exit status 3;
  only {"status", "message"} when found before any stage ran.
  Other failures: {"status": "error" | "solver_failure" | "internal_error",
  "message": "..."}. The message is also on standard error.

Exit status: 0 ok, 2 bad input or usage ("error"), 3 pose not fully
determined ("unobservable"), 4 several poses fit ("ambiguous"), 1 solver
failure or internal error.)";

const char* const kValueFlags[] = {"input",  "output", "init",
                                   "refine", "loss",   "loss_scale"};
const char* const kBoolFlags[] = {"no_covariance", "no_second_pass",
                                  "no_outlier_rejection"};
const char* const kHelpFlags[] = {"help", "helpshort", "helpfull", "h", "?"};

template <std::size_t N>
bool IsOneOf(const std::string& s, const char* const (&names)[N]) {
  for (const char* name : names) {
    if (s == name) return true;
  }
  return false;
}

// The command line after the pre-scan: flags in gflags' "--name=value" form.
struct CommandLine {
  Status status;  // first usage error, if any.
  bool help = false;
  bool version = false;
  std::string output = "-";  // where to write, even for usage errors.
  std::vector<std::string> normalized;
};

// gflags exits with status 1 on an unknown flag or a missing value; the
// documented status is 2, so the command line is checked here first and
// gflags only ever sees well-formed flags it knows.
CommandLine PreScan(int argc, char** argv) {
  CommandLine cl;
  auto fail = [&cl](const std::string& message) {
    if (cl.status.ok()) cl.status = Status::InvalidArgument(message);
  };
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg.size() < 2 || arg[0] != '-' || arg == "--") {
      fail("unexpected argument \"" + arg +
           "\": give flags as --name=value (see --help)");
      continue;
    }
    const std::string body = arg.substr(arg[1] == '-' ? 2 : 1);
    const std::size_t eq = body.find('=');
    const std::string name = body.substr(0, eq);
    if (IsOneOf(name, kHelpFlags) || name == "version") {
      if (eq != std::string::npos) {
        fail("--" + name + " takes no value");
      } else if (name == "version") {
        cl.version = true;
      } else {
        cl.help = true;
      }
      continue;
    }
    if (IsOneOf(name, kBoolFlags)) {
      // "--name" or "--name=true|false"; gflags always gets the "=" form.
      std::string value = "true";
      if (eq != std::string::npos) value = body.substr(eq + 1);
      if (value == "1") value = "true";
      if (value == "0") value = "false";
      if (value != "true" && value != "false") {
        fail("--" + name + "=" + value + ": give --" + name +
             " alone, or =true or =false");
        continue;
      }
      cl.normalized.push_back("--" + name + "=" + value);
      continue;
    }
    if (!IsOneOf(name, kValueFlags)) {
      fail("unknown flag \"" + arg +
           "\" (flags: --input, --output, --init, --refine, --loss, "
           "--loss_scale, --no_covariance, --no_second_pass, "
           "--no_outlier_rejection, --help, --version)");
      continue;
    }
    std::string value;
    if (eq != std::string::npos) {
      value = body.substr(eq + 1);
    } else if (i + 1 < argc) {
      value = argv[++i];
    } else {
      fail("--" + name + " needs a value (see --help)");
      continue;
    }
    if (name == "output") cl.output = value.empty() ? "-" : value;
    cl.normalized.push_back("--" + name + "=" + value);
  }
  return cl;
}

void PrintHelp() {
  std::printf("rangepose %s\n", gflags::ProgramUsage());
  std::printf("\nFlags:\n");
  for (const char* name : kValueFlags) {
    gflags::CommandLineFlagInfo info;
    if (gflags::GetCommandLineFlagInfo(name, &info)) {
      std::printf("  --%s=VALUE\n      %s Default: \"%s\".\n", name,
                  info.description.c_str(), info.default_value.c_str());
    }
  }
  for (const char* name : kBoolFlags) {
    gflags::CommandLineFlagInfo info;
    if (gflags::GetCommandLineFlagInfo(name, &info)) {
      std::printf("  --%s\n      %s Default: off.\n", name,
                  info.description.c_str());
    }
  }
  std::printf("  --help\n      Print this message and exit 0.\n");
  std::printf("  --version\n      Print the version and exit 0.\n");
}

Status ReadInput(const std::string& path, std::string* text) {
  // Standard input may already have been read by the stream mode's
  // detection (IsStreamInput), which keeps it.
  if (path == "-") return ReadInputText(path, text);
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) {
    return Status::InvalidArgument("cannot open input file \"" + path +
                                   "\": " + std::strerror(errno));
  }
  text->clear();
  std::vector<char> buffer(1 << 16);
  bool too_large = false;
  while (true) {
    const std::size_t got = std::fread(buffer.data(), 1, buffer.size(), file);
    if (got == 0) break;
    if (text->size() + got > kMaxInputBytes) {
      too_large = true;
      break;
    }
    text->append(buffer.data(), got);
  }
  const bool read_error = std::ferror(file) != 0;
  const int read_errno = errno;
  std::fclose(file);
  const std::string name = "\"" + path + "\"";
  if (too_large) {
    return Status::InvalidArgument("input " + name +
                                   " is larger than the limit of 256 MiB");
  }
  if (read_error) {
    return Status::InvalidArgument("cannot read input " + name + ": " +
                                   std::strerror(read_errno));
  }
  return Status::Ok();
}

Status WriteOutput(const std::string& path, const std::string& text) {
  const bool is_stdout = path == "-";
  std::FILE* file = is_stdout ? stdout : std::fopen(path.c_str(), "wb");
  if (file == nullptr) {
    return Status::InvalidArgument("cannot open output file \"" + path +
                                   "\": " + std::strerror(errno));
  }
  bool ok = std::fwrite(text.data(), 1, text.size(), file) == text.size() &&
            std::fputc('\n', file) != EOF;
  ok = (is_stdout ? std::fflush(file) == 0 : std::fclose(file) == 0) && ok;
  if (!ok) {
    return Status::Internal("cannot write output " +
                            (is_stdout ? std::string("to standard output")
                                       : "file \"" + path + "\""));
  }
  return Status::Ok();
}

// Reports a failure: message on stderr, status JSON as the output.
int Fail(const Status& status, const std::string& output) {
  std::fprintf(stderr, "rangepose: %s\n", status.ToString().c_str());
  const Status written = WriteOutput(output, StatusJson(status));
  if (!written.ok()) {
    std::fprintf(stderr, "rangepose: %s\n", written.ToString().c_str());
  }
  return ExitCode(status);
}

bool IsDefault(const char* flag) {
  gflags::CommandLineFlagInfo info;
  return !gflags::GetCommandLineFlagInfo(flag, &info) || info.is_default;
}

Status ParseRefineOptions(bool refine, RefineOptions* options) {
  if (!refine) {
    const char* flag = FLAGS_loss != "none"         ? "--loss"
                       : !IsDefault("loss_scale")   ? "--loss_scale"
                       : FLAGS_no_covariance        ? "--no_covariance"
                       : FLAGS_no_second_pass       ? "--no_second_pass"
                       : FLAGS_no_outlier_rejection ? "--no_outlier_rejection"
                                                    : nullptr;
    if (flag != nullptr) {
      return Status::InvalidArgument(std::string(flag) +
                                     " needs --refine=ceres");
    }
    return Status::Ok();
  }
  if (FLAGS_loss == "none") {
    options->loss = RobustLossType::kNone;
  } else if (FLAGS_loss == "huber") {
    options->loss = RobustLossType::kHuber;
  } else if (FLAGS_loss == "cauchy") {
    options->loss = RobustLossType::kCauchy;
  } else {
    return Status::InvalidArgument("--loss=" + FLAGS_loss +
                                   ": must be none, huber or cauchy");
  }
  const std::string& scale = FLAGS_loss_scale;
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(scale.c_str(), &end);
  if (scale.empty() || end != scale.c_str() + scale.size() || errno != 0 ||
      !std::isfinite(value) || !(value > 0.0)) {
    return Status::InvalidArgument(
        "--loss_scale=" + scale +
        ": must be a finite number > 0 (in sigmas of the whitened residual)");
  }
  if (options->loss == RobustLossType::kNone && !IsDefault("loss_scale")) {
    return Status::InvalidArgument(
        "--loss_scale needs --loss=huber or --loss=cauchy");
  }
  options->loss_scale = value;
  options->compute_covariance = !FLAGS_no_covariance;
  options->second_pass = !FLAGS_no_second_pass;
  options->outlier_rejection = !FLAGS_no_outlier_rejection;
  return Status::Ok();
}

int Run(int argc, char** argv) {
  // Team mode: a .pyfg or .pyfg.gz input, or a team JSON (its "robots"
  // have "poses"), or --team (team_cli.h, docs/team.md).
  if (IsTeamInput(argc, argv)) return RunTeamCli(argc, argv);
  // Online mode: --online replays a stream document (online_cli.h,
  // docs/online.md).
  if (IsOnlineMode(argc, argv)) return RunOnlineCli(argc, argv);
  // Stream mode: a JSON document whose robots have "odometry" (stream_io.h,
  // docs/streams.md).
  if (IsStreamInput(argc, argv)) return RunStreamCli(argc, argv);
  gflags::SetUsageMessage(kUsage);
  gflags::SetVersionString(RANGEPOSE_VERSION);
  const CommandLine cl = PreScan(argc, argv);
  if (cl.help) {
    PrintHelp();
    return 0;
  }
  if (cl.version) {
    std::printf("rangepose %s\n", RANGEPOSE_VERSION);
    return 0;
  }
  if (!cl.status.ok()) return Fail(cl.status, cl.output);

  // Only well-formed, known flags reach gflags, so this cannot exit.
  std::vector<std::string> args = {argc > 0 ? argv[0] : "rangepose"};
  args.insert(args.end(), cl.normalized.begin(), cl.normalized.end());
  std::vector<char*> gargv;
  for (std::string& a : args) gargv.push_back(&a[0]);
  gargv.push_back(nullptr);
  int gargc = static_cast<int>(args.size());
  char** gargv_ptr = gargv.data();
  gflags::ParseCommandLineNonHelpFlags(&gargc, &gargv_ptr, true);
  const std::string output = FLAGS_output.empty() ? "-" : FLAGS_output;

  if (FLAGS_input.empty()) {
    return Fail(Status::InvalidArgument(
                    "missing --input=FILE (or --input=- for standard input); "
                    "see --help"),
                output);
  }
  if (FLAGS_init != "sdwls" && FLAGS_init != "linear") {
    return Fail(Status::InvalidArgument("--init=" + FLAGS_init +
                                        ": must be sdwls or linear"),
                output);
  }
  if (FLAGS_refine != "ceres" && FLAGS_refine != "none") {
    return Fail(Status::InvalidArgument("--refine=" + FLAGS_refine +
                                        ": must be ceres or none"),
                output);
  }
  const bool refine = FLAGS_refine == "ceres";
  RefineOptions refine_options;
  Status status = ParseRefineOptions(refine, &refine_options);
  if (!status.ok()) return Fail(status, output);

  std::string text;
  status = ReadInput(FLAGS_input, &text);
  if (!status.ok()) return Fail(status, output);
  Problem problem;
  status = ParseProblemJson(text, &problem);
  if (!status.ok()) return Fail(status, output);

  SolveOptions solve;
  solve.initializer = FLAGS_init == "linear" ? InitializerType::kLinear
                                             : InitializerType::kSdWls;
  solve.refine = refine;
  solve.refinement = refine_options;
  Report report;
  status = SolveProblem(problem, solve, &report);
  if (!status.ok()) return Fail(status, output);

  std::string json;
  status = ReportJson(report, &json);
  if (!status.ok()) return Fail(status, output);
  if (!report.status.ok()) {
    // Unobservable: the stages found so far are the output.
    std::fprintf(stderr, "rangepose: %s\n", report.status.ToString().c_str());
  }
  status = WriteOutput(output, json);
  if (!status.ok()) {
    std::fprintf(stderr, "rangepose: %s\n", status.ToString().c_str());
    return ExitCode(status);
  }
  return ExitCode(report.status);
}

}  // namespace
}  // namespace cli
}  // namespace rangepose

int main(int argc, char** argv) {
  try {
    return rangepose::cli::Run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rangepose: internal_error: %s\n", e.what());
  } catch (...) {
    std::fprintf(stderr, "rangepose: internal_error: unknown exception\n");
  }
  return 1;
}
