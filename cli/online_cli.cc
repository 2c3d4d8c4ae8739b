#include "online_cli.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "json_io.h"
#include "rangepose/solvers/online_replay.h"
#include "stream_io.h"
#include "team_cli.h"

namespace rangepose {
namespace cli {
namespace {

using nlohmann::json;

constexpr char kOnlineUsage[] =
    "rangepose --online --input=stream.json [--output=FILE|-] [--window=N]\n"
    "          [--reference=ID] [--max_odometry_gap=S] [--no_covariance]\n"
    "Online mode: replays a stream document (docs/streams.md) through the\n"
    "online estimator (docs/online.md) and writes one JSON line per range\n"
    "({\"t\", \"index\", \"status\", \"path\", \"robots\": [{\"id\", "
    "\"status\",\n"
    "\"pose\", \"covariance\", ...}]}), then the final answer's line\n"
    "(\"final\": true, with \"dropped_ranges\"). Exit status from the final\n"
    "answer: 0 all ok, 4 some ambiguous, 3 some unobservable, 2 bad input, 1\n"
    "internal.\n";

json Number(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

bool IsOnlineFlag(const std::string& arg) {
  return arg == "--online" || arg == "-online" || arg == "--online=true" ||
         arg == "--online=1";
}

}  // namespace

bool IsOnlineMode(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (IsOnlineFlag(argv[i])) return true;
  }
  return false;
}

std::string OnlineLineJson(const OnlineResult& result, int index) {
  json line;
  line["t"] = Number(result.t);
  line["index"] = index;
  line["status"] = StatusCodeName(result.status.code());
  if (!result.status.ok()) line["message"] = result.status.message();
  line["path"] = OnlinePathName(result.path);
  line["window_ranges"] = result.window_ranges;
  if (result.team.robots.empty()) {
    line["robots"] = json::array();
    return line.dump(-1, ' ', false, json::error_handler_t::replace);
  }
  // The team writer's robots, each with its anchor time.
  const json team = TeamReport(result.team);
  const int reference = result.team.reference;
  line["reference"] = result.team.robots[reference].id;
  if (reference < static_cast<int>(result.anchor_times.size())) {
    line["reference_anchor_time"] = Number(result.anchor_times[reference]);
  }
  json robots = team.contains("robots") ? team["robots"] : json::array();
  for (json& robot : robots) {
    for (size_t r = 0; r < result.team.robots.size(); ++r) {
      if (robot.value("id", "") == result.team.robots[r].id &&
          r < result.anchor_times.size()) {
        robot["anchor_time"] = Number(result.anchor_times[r]);
      }
    }
  }
  line["robots"] = robots;
  // With estimate_range_bias, as the stream mode's "range_bias".
  if (!result.team.range_biases.empty()) {
    line["range_bias"] = RangeBiasJson(result.team);
  }
  return line.dump(-1, ' ', false, json::error_handler_t::replace);
}

int RunOnlineCli(int argc, char** argv) {
  // The stream mode's flags without --online.
  std::vector<char*> args;
  std::string window;
  for (int i = 0; i < argc; ++i) {
    const std::string arg = argv[i];
    if (i > 0 && IsOnlineFlag(arg)) continue;
    if (i > 0 && arg.rfind("--window=", 0) == 0) {
      window = arg.substr(9);
      continue;
    }
    args.push_back(argv[i]);
  }
  TeamFlags flags;
  Status s = ParseTeamFlags(static_cast<int>(args.size()), args.data(),
                            TeamMode::kStream, &flags);
  if (flags.help) {
    std::printf("%s", kOnlineUsage);
    return 0;
  }
  if (!s.ok()) return FailReport(s, flags.output);
  const std::string name = InputName(flags.input);
  StreamProblem problem;
  StreamDocumentOptions document;
  s = ReadStreamInput(flags.input, &problem, &document);
  if (!s.ok()) return FailReport(s, flags.output);
  OnlineOptions options;
  if (!window.empty()) {
    char* end = nullptr;
    const long w = std::strtol(window.c_str(), &end, 10);
    if (end == window.c_str() || *end != '\0' || w < 3 || w > 1000000) {
      return FailReport(Status::InvalidArgument(
                            "--window=" + window +
                            ": give the number of ranges kept, 3..1000000"),
                        flags.output);
    }
    options.window = static_cast<int>(w);
  }
  s = StreamOptionsFromFlags(flags, document, problem, &options.stream);
  if (!s.ok()) return FailReport(s, flags.output);
  options.estimate_range_bias = problem.estimate_range_bias;
  std::unique_ptr<OnlineEstimator> online;
  s = OnlineEstimator::Create(OnlineRobots(problem), options, &online);
  if (!s.ok()) {
    return FailReport(Status::InvalidArgument(name + ": " + s.message()),
                      flags.output);
  }
  // Lines are written as they come (a SLAM backend may read them live).
  std::FILE* out = stdout;
  if (flags.output != "-") {
    out = std::fopen(flags.output.c_str(), "wb");
    if (out == nullptr) {
      return FailReport(Status::InvalidArgument("cannot write output file \"" +
                                                flags.output + "\""),
                        "-");
    }
  }
  auto write_line = [out](const std::string& line) {
    std::fputs(line.c_str(), out);
    std::fputc('\n', out);
    std::fflush(out);
  };
  // Sequence numbers of the estimator (dropped_ranges) follow the ranges in
  // time order; map them back to the document's indices.
  std::vector<int> order(problem.ranges.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return problem.ranges[a].t < problem.ranges[b].t;
  });
  OnlineResult last;
  s = ReplayStream(
      problem, online.get(),
      [&](int i, const OnlineResult& r) { write_line(OnlineLineJson(r, i)); },
      &last);
  if (!s.ok()) {
    const json error{{"status", "error"},
                     {"message", name + ": " + s.message()}};
    std::fprintf(stderr, "rangepose: %s: %s\n", name.c_str(),
                 s.message().c_str());
    write_line(error.dump(-1, ' ', false, json::error_handler_t::replace));
    if (out != stdout) std::fclose(out);
    return 2;
  }
  json final_line = json::parse(OnlineLineJson(last, -1));
  final_line["final"] = true;
  json dropped = json::array();
  for (const DroppedRange& d : online->dropped_ranges()) {
    const int index = d.index >= 0 && d.index < static_cast<int>(order.size())
                          ? order[d.index]
                          : d.index;
    dropped.push_back(json{{"index", index}, {"reason", d.reason}});
  }
  final_line["dropped_ranges"] = dropped;
  write_line(final_line.dump(-1, ' ', false, json::error_handler_t::replace));
  if (out != stdout) std::fclose(out);
  if (!last.status.ok()) {
    std::fprintf(stderr, "rangepose: %s\n", last.status.ToString().c_str());
  }
  return ExitCode(last.status);
}

}  // namespace cli
}  // namespace rangepose
