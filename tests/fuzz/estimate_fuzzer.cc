// libFuzzer target: the CLI's JSON reader (cli/json_io.h) and, when the input
// parses, the pipeline the CLI runs on it (cli/estimate_io.h,
// rangepose::Estimate) and the JSON writer.
//
// Input: the CLI's JSON document, optionally preceded by one line of CLI
// flags when the first byte is '-', e.g.
//   --init=linear --loss=huber --loss_scale=3 --no_covariance
//   {"measurements": [...]}
// Flags: --init=sdwls|linear, --refine=ceres|none, --loss=none|huber|cauchy,
// --loss_scale=S, --no_covariance, --no_second_pass, --no_outlier_rejection
// (combinations the CLI
// rejects, e.g. --loss with --refine=none, are accepted and the extra flags
// ignored). A file replays with
//   tail -n +2 FILE | rangepose $(head -n 1 FILE) --input=-
// (without the flag line: rangepose --input=FILE). Run and RunEstimate
// mirror cli/rangepose_main.cc (SolveInitializerOnly, SolveWithCeres; the
// options and the reportable statuses come from cli/estimate_io.h): keep
// them in step.
//
// Crashes (abort) on what the headers promise never happens: a parse failure
// that is not kInvalidArgument or leaves the problem filled, a message that
// is not valid UTF-8 or too long, a kInternal status, an ok or unobservable
// result that ReportJson refuses (non-finite numbers), or output that is not
// valid JSON. ASan / UBSan and libFuzzer's leak and timeout checks do the
// rest.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "estimate_io.h"
#include "json_io.h"
#include "rangepose/core/status.h"
#include "rangepose/core/validation.h"
#include "rangepose/globalinit/linear_five_distance.h"
#include "rangepose/globalinit/sdwls_solver.h"
#include "rangepose/globalinit/squared_distance_model.h"
#include "rangepose/solvers/estimator.h"

namespace rangepose {
namespace cli {
namespace {

// Cap (time only): larger problems are parsed and checked but not solved.
// Estimate is O(N) (with a full range_covariance O(N^3)); under ASan + UBSan
// + coverage N = 256 with odometry stays well below a second, and larger N
// finds nothing that smaller N does not, only slower.
constexpr std::size_t kMaxSolvedMeasurements = 256;
// json_io.h: messages are "at most a few hundred bytes" (480 + "...").
constexpr std::size_t kMaxMessageBytes = 512;

[[noreturn]] void Fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "estimate_fuzzer: %s: %s\n", what, detail.c_str());
  std::fflush(stderr);
  std::abort();
}

void Check(bool ok, const char* what, const std::string& detail = "") {
  if (!ok) Fail(what, detail);
}

// RFC 3629 well-formed UTF-8.
bool IsValidUtf8(const std::string& s) {
  std::size_t i = 0;
  while (i < s.size()) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    std::size_t len = 0;
    unsigned int lo = 0x80, hi = 0xBF;
    if (c < 0x80) {
      len = 1;
    } else if (c >= 0xC2 && c <= 0xDF) {
      len = 2;
    } else if (c >= 0xE0 && c <= 0xEF) {
      len = 3;
      if (c == 0xE0) lo = 0xA0;
      if (c == 0xED) hi = 0x9F;
    } else if (c >= 0xF0 && c <= 0xF4) {
      len = 4;
      if (c == 0xF0) lo = 0x90;
      if (c == 0xF4) hi = 0x8F;
    } else {
      return false;
    }
    if (i + len > s.size()) return false;
    for (std::size_t k = 1; k < len; ++k) {
      const unsigned char b = static_cast<unsigned char>(s[i + k]);
      if (b < (k == 1 ? lo : 0x80) || b > (k == 1 ? hi : 0xBF)) return false;
    }
    i += len;
  }
  return true;
}

void CheckMessage(const Status& status) {
  const std::string& m = status.message();
  Check(IsValidUtf8(m), "status message is not valid UTF-8", m);
  Check(m.size() <= kMaxMessageBytes, "status message too long", m);
}

// The JSON written for a failure, as the CLI prints it.
void CheckStatusJson(const Status& status) {
  const std::string text = StatusJson(status);
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  Check(j.is_object() && j.contains("status") && j.contains("message"),
        "StatusJson wrote invalid JSON", text);
}

// A failure of the pipeline: anything but kInternal is a legitimate answer.
void CheckFailure(const Status& status) {
  Check(status.code() != StatusCode::kInternal, "internal error",
        status.ToString());
  CheckMessage(status);
  CheckStatusJson(status);
}

// The result the CLI writes (ok, ambiguous or unobservable): ReportJson must
// accept it (it refuses non-finite numbers), and the text must be JSON.
void CheckReport(const Report& report) {
  std::string text;
  const Status written = ReportJson(report, &text);
  Check(written.ok(), "ReportJson refused the result", written.ToString());
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  Check(j.is_object() && j.contains("pose") && j.contains("stages"),
        "ReportJson wrote invalid JSON", text);
  if (!report.status.ok()) CheckMessage(report.status);
}

struct Flags {
  bool linear = false;
  bool refine = true;
  RefineOptions ceres;  // the flags that tune --refine=ceres
};

// One flag as the CLI accepts it; false for anything it would reject.
bool ParseFlag(const std::string& flag, Flags* flags) {
  if (flag == "--init=sdwls") return flags->linear = false, true;
  if (flag == "--init=linear") return flags->linear = true, true;
  if (flag == "--refine=ceres") return flags->refine = true, true;
  if (flag == "--refine=none") return flags->refine = false, true;
  if (flag == "--loss=none")
    return flags->ceres.loss = RobustLossType::kNone, true;
  if (flag == "--loss=huber")
    return flags->ceres.loss = RobustLossType::kHuber, true;
  if (flag == "--loss=cauchy") {
    return flags->ceres.loss = RobustLossType::kCauchy, true;
  }
  if (flag == "--no_covariance")
    return flags->ceres.compute_covariance = false, true;
  if (flag == "--no_second_pass") return flags->ceres.second_pass = false, true;
  if (flag == "--no_outlier_rejection") {
    return flags->ceres.outlier_rejection = false, true;
  }
  const std::string prefix = "--loss_scale=";
  if (flag.compare(0, prefix.size(), prefix) == 0) {
    const std::string value = flag.substr(prefix.size());
    char* end = nullptr;
    const double scale = std::strtod(value.c_str(), &end);
    if (value.empty() || end != value.c_str() + value.size() ||
        !std::isfinite(scale) || !(scale > 0.0)) {
      return false;
    }
    flags->ceres.loss_scale = scale;
    return true;
  }
  return false;
}

bool ParseFlagLine(const std::string& line, Flags* flags) {
  std::size_t i = 0;
  while (i < line.size()) {
    if (line[i] == ' ') {
      ++i;
      continue;
    }
    const std::size_t end = std::min(line.find(' ', i), line.size());
    if (!ParseFlag(line.substr(i, end - i), flags)) return false;
    i = end;
  }
  return true;
}

// --refine=none (rangepose_main.cc, SolveInitializerOnly).
void RunInitializerOnly(const Problem& problem, const Flags& flags) {
  const std::vector<RangeMeasurement>& ms = problem.measurements;
  Status status = CheckRotationObservable(ms);
  if (!status.ok()) return CheckFailure(status);
  Report report;
  report.num_measurements = static_cast<int>(ms.size());
  if (!flags.linear) {
    const SdWlsResult result = problem.has_range_covariance
                                   ? SolveSdWls(ms, problem.range_covariance)
                                   : SolveSdWls(ms);
    if (!result.status.ok()) return CheckFailure(result.status);
    report.stages.push_back(SdWlsStage(result));
  } else {
    const LinearFiveDistanceResult result = SolveLinearFiveDistance(ms);
    if (!result.status.ok()) return CheckFailure(result.status);
    Matrix8d M;
    if (problem.has_range_covariance) {
      status = SdWlsDataMatrix(ms, problem.range_covariance, &M);
      if (!status.ok()) return CheckFailure(status);
    } else {
      M = SdWlsDataMatrix(ms);
    }
    report.stages.push_back(LinearStage(result, SdWlsCost(M, result.pose)));
  }
  CheckReport(report);
}

// --refine=ceres (rangepose_main.cc, SolveWithCeres).
void RunEstimate(const Problem& problem, const Flags& flags) {
  EstimationProblem estimation;
  const Status status = ToEstimationProblem(problem, &estimation);
  if (!status.ok()) {
    Check(status.code() == StatusCode::kInvalidArgument,
          "ToEstimationProblem: not kInvalidArgument", status.ToString());
    Check(estimation.measurements.empty() && !estimation.odometry,
          "ToEstimationProblem did not reset its output");
    return CheckFailure(status);
  }
  const EstimateResult result = Estimate(
      estimation, ToEstimatorOptions(flags.linear ? InitializerType::kLinear
                                                  : InitializerType::kSdWls,
                                     flags.ceres));
  if (!IsReportable(result)) return CheckFailure(result.status);
  Report report =
      EstimateReport(result, static_cast<int>(problem.measurements.size()));
  if (flags.linear) {
    const LinearFiveDistanceResult linear =
        SolveLinearFiveDistance(problem.measurements);
    for (Stage& stage : report.stages) {
      if (stage.name == "linear" && linear.status.ok()) {
        stage.extras.emplace_back("condition_number", linear.condition_number);
      }
    }
  }
  CheckReport(report);
}

void Run(const std::uint8_t* data, std::size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  Flags flags;
  if (!text.empty() && text[0] == '-') {
    const std::size_t eol = std::min(text.find('\n'), text.size());
    // The CLI would stop with a usage error before reading the input.
    if (!ParseFlagLine(text.substr(0, eol), &flags)) return;
    text.erase(0, eol);
  }

  Problem problem;
  const Status parsed = ParseProblemJson(text, &problem);
  if (!parsed.ok()) {
    Check(parsed.code() == StatusCode::kInvalidArgument,
          "ParseProblemJson: not kInvalidArgument", parsed.ToString());
    Check(problem.measurements.empty() && problem.odometry.empty() &&
              !problem.has_range_covariance &&
              problem.range_covariance.size() == 0,
          "ParseProblemJson did not reset the problem");
    CheckMessage(parsed);
    CheckStatusJson(parsed);
    return;
  }
  const std::size_t n = problem.measurements.size();
  Check(n >= 3, "ParseProblemJson accepted N < 3", std::to_string(n));
  Check(problem.odometry.size() == n, "odometry entries != measurements");
  if (problem.has_range_covariance) {
    Check(problem.range_covariance.rows() == static_cast<Eigen::Index>(n) &&
              problem.range_covariance.cols() == static_cast<Eigen::Index>(n),
          "range_covariance is not N x N");
  }
  if (n > kMaxSolvedMeasurements) return;

  if (flags.refine) {
    RunEstimate(problem, flags);
  } else {
    RunInitializerOnly(problem, flags);
  }
}

}  // namespace
}  // namespace cli
}  // namespace rangepose

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data,
                                      std::size_t size) {
  // The CLI turns an escaping exception into "internal_error" (exit 1): a bug.
  try {
    rangepose::cli::Run(data, size);
  } catch (const std::exception& e) {
    rangepose::cli::Fail("uncaught exception", e.what());
  } catch (...) {
    rangepose::cli::Fail("uncaught exception", "unknown type");
  }
  return 0;
}
