// rangepose: relative pose of two robots from range measurements (Trawny &
// Roumeliotis, ICRA 2010), from a JSON file to a JSON answer. See --help.
#include <gflags/gflags.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "json_io.h"
#include "rangepose/globalinit/linear_five_distance.h"
#include "rangepose/globalinit/sdwls_solver.h"
#include "rangepose/globalinit/squared_distance_model.h"
#include "rangepose/globalinit/validation.h"

#ifndef RANGEPOSE_VERSION
#define RANGEPOSE_VERSION "unknown"
#endif

DEFINE_string(input, "", "Input JSON file, or - for standard input.");
DEFINE_string(output, "-", "Output JSON file, or - for standard output.");
DEFINE_string(init, "sdwls",
              "sdwls (global SD-WLS, N >= 3) or linear (Zhou & Roumeliotis "
              "5-distance method, N >= 5).");
DEFINE_string(refine, "none",
              "Refinement: none, or ceres (not built yet: rejected).");

namespace rangepose {
namespace cli {
namespace {

constexpr const char* kUsage =
    R"(estimates the pose of robot 2's frame in robot 1's frame
from robot-to-robot distances (Trawny & Roumeliotis, ICRA 2010).

Usage: rangepose --input=FILE|- [--output=FILE|-] [--init=sdwls|linear]
                 [--refine=none|ceres]

Input (JSON, metres and radians):
  {"measurements": [
     {"u": [x, y], "v": [x, y], "range": d, "sigma": s}, ...],
   "range_covariance": [[...N x N...]]}    optional; replaces the sigmas
  u: robot 1's position in frame {1}; v: robot 2's position in frame {2};
  range: measured distance; sigma: its standard deviation.
  A measurement may give "pose1": [x, y, theta] (robot 1 in {1}) instead of
  or as well as u (they must agree), likewise "pose2" for v, and
  "odom1_cov" / "odom2_cov": 3 x 3 covariance (x, y, theta) of that robot's
  odometry increment since the previous measurement, in the previous pose's
  frame (needs poseK on both; not allowed on the first measurement). They are
  checked but only used by --refine=ceres. Unknown fields are errors.

Output (JSON):
  {"status": "ok", "num_measurements": N,
   "pose": {"x", "y", "theta"}, "cost": SD-WLS cost (13),
   "stages": [{"name": "sdwls", "pose", "cost",
               "candidates": [{"x", "y", "theta", "cost", "is_minimum"}]}]}
  candidates: every real stationary point, lowest cost first.
  On failure: {"status": "error" | "unobservable" | ..., "message": "..."},
  with the message also on standard error.

Exit status: 0 ok, 2 bad input or usage, 3 pose not fully determined
(unobservable), 1 solver or internal failure.)";

const char* const kValueFlags[] = {"input", "output", "init", "refine"};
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
    if (!IsOneOf(name, kValueFlags)) {
      fail("unknown flag \"" + arg +
           "\" (flags: --input, --output, --init, "
           "--refine, --help)");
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
  std::printf("  --help\n      Print this message and exit 0.\n");
  std::printf("  --version\n      Print the version and exit 0.\n");
}

Status ReadInput(const std::string& path, std::string* text) {
  const bool is_stdin = path == "-";
  std::FILE* file = is_stdin ? stdin : std::fopen(path.c_str(), "rb");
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
  if (!is_stdin) std::fclose(file);
  const std::string name = is_stdin ? "standard input" : "\"" + path + "\"";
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

int Run(int argc, char** argv) {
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
  if (FLAGS_refine == "ceres") {
    return Fail(Status::InvalidArgument(
                    "--refine=ceres: the Ceres backend is not built yet; use "
                    "--refine=none"),
                output);
  }
  if (FLAGS_refine != "none") {
    return Fail(Status::InvalidArgument("--refine=" + FLAGS_refine +
                                        ": must be none or ceres"),
                output);
  }

  std::string text;
  Status status = ReadInput(FLAGS_input, &text);
  if (!status.ok()) return Fail(status, output);
  Problem problem;
  status = ParseProblemJson(text, &problem);
  if (!status.ok()) return Fail(status, output);
  const std::vector<RangeMeasurement>& ms = problem.measurements;
  status = CheckRotationObservable(ms);
  if (!status.ok()) return Fail(status, output);

  std::vector<Stage> stages;
  if (FLAGS_init == "sdwls") {
    const SdWlsResult result = problem.has_range_covariance
                                   ? SolveSdWls(ms, problem.range_covariance)
                                   : SolveSdWls(ms);
    if (!result.status.ok()) return Fail(result.status, output);
    stages.push_back(SdWlsStage(result));
  } else {
    const LinearFiveDistanceResult result = SolveLinearFiveDistance(ms);
    if (!result.status.ok()) return Fail(result.status, output);
    Matrix8d M;
    if (problem.has_range_covariance) {
      status = SdWlsDataMatrix(ms, problem.range_covariance, &M);
      if (!status.ok()) return Fail(status, output);
    } else {
      M = SdWlsDataMatrix(ms);
    }
    stages.push_back(LinearStage(result, SdWlsCost(M, result.pose)));
  }

  std::string json;
  status = ResultJson(static_cast<int>(ms.size()), stages, &json);
  if (!status.ok()) return Fail(status, output);
  status = WriteOutput(output, json);
  if (!status.ok()) {
    std::fprintf(stderr, "rangepose: %s\n", status.ToString().c_str());
    return ExitCode(status);
  }
  return 0;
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
