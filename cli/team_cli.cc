#include "team_cli.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <vector>

#include "json_io.h"
#include "team_json_io.h"

namespace rangepose {
namespace cli {
namespace {

using nlohmann::json;

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

json Number(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

json PoseJson(const Pose2& p) {
  return json{
      {"x", Number(p.x)}, {"y", Number(p.y)}, {"theta", Number(p.theta)}};
}

json MatrixJson(const Eigen::Matrix3d& m) {
  json rows = json::array();
  for (int i = 0; i < 3; ++i) {
    rows.push_back(
        json::array({Number(m(i, 0)), Number(m(i, 1)), Number(m(i, 2))}));
  }
  return rows;
}

const char kTeamUsage[] =
    "rangepose --input=FILE.pyfg[.gz] [--output=FILE|-] [--reference=ID]\n"
    "          [--skip_landmark_ranges] [--vertices_as_initial_guess]\n"
    "          [--no_covariance] [--write_team_json=FILE]\n"
    "rangepose --input=TEAM.json|- [--team] [--output=FILE|-]\n"
    "          [--reference=ID] [--no_covariance]\n"
    "Team mode: every robot's odometry frame in the reference robot's frame\n"
    "(docs/team.md). A JSON input whose robots have \"poses\" is a team\n"
    "JSON; --team reads standard input as one. Exit status: 0 all ok, 4\n"
    "some ambiguous, 3 some unobservable (the others answered), 2 bad\n"
    "input, 1 internal.\n";

// Reads a whole file, or standard input for "-".
Status ReadText(const std::string& path, std::string* text) {
  if (path == "-") {
    text->assign(std::istreambuf_iterator<char>(std::cin),
                 std::istreambuf_iterator<char>());
    return Status::Ok();
  }
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error)) {
    return Status::InvalidArgument("cannot open input file \"" + path +
                                   "\" (not a regular file)");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return Status::InvalidArgument("cannot open input file \"" + path + "\"");
  }
  try {  // libstdc++'s filebuf throws on some read errors
    text->assign(std::istreambuf_iterator<char>(in),
                 std::istreambuf_iterator<char>());
  } catch (const std::exception&) {
    return Status::InvalidArgument("cannot read input file \"" + path + "\"");
  }
  if (in.bad()) {
    return Status::InvalidArgument("cannot read input file \"" + path + "\"");
  }
  return Status::Ok();
}

bool IsPyfgPath(const std::string& path) {
  return EndsWith(path, ".pyfg") || EndsWith(path, ".pyfg.gz");
}

}  // namespace

Status ParseTeamFlags(int argc, char** argv, TeamMode mode, TeamFlags* f) {
  const bool pyfg = mode == TeamMode::kPyfg;
  // Where to write, even when another flag is bad.
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg.rfind("--output=", 0) == 0) f->output = arg.substr(9);
    if (arg == "--output" && i + 1 < argc) f->output = argv[i + 1];
  }
  if (f->output.empty()) f->output = "-";
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg.size() < 2 || arg[0] != '-') {
      return Status::InvalidArgument("unexpected argument \"" + arg + "\"");
    }
    const std::string body = arg.substr(arg[1] == '-' ? 2 : 1);
    const size_t eq = body.find('=');
    const std::string name = body.substr(0, eq);
    auto value = [&](std::string* out) -> Status {
      if (eq != std::string::npos) {
        *out = body.substr(eq + 1);
      } else if (i + 1 < argc) {
        *out = argv[++i];
      } else {
        return Status::InvalidArgument("--" + name + " needs a value");
      }
      return Status::Ok();
    };
    auto flag = [&](bool* out) -> Status {
      const std::string v =
          eq == std::string::npos ? "true" : body.substr(eq + 1);
      if (v != "true" && v != "false" && v != "1" && v != "0") {
        return Status::InvalidArgument("--" + name + "=" + v +
                                       ": give true or false");
      }
      *out = v == "true" || v == "1";
      return Status::Ok();
    };
    Status s;
    if (name == "input") {
      s = value(&f->input);
    } else if (name == "output") {
      s = value(&f->output);
    } else if (name == "reference") {
      s = value(&f->reference);
    } else if (pyfg && name == "skip_landmark_ranges") {
      s = flag(&f->skip_landmark_ranges);
    } else if (pyfg && name == "vertices_as_initial_guess") {
      s = flag(&f->vertices);
    } else if (!pyfg && name == "max_odometry_gap") {
      s = value(&f->max_odometry_gap);
    } else if (name == "no_covariance") {
      s = flag(&f->no_covariance);
    } else if (pyfg && name == "team") {
      s = flag(&f->team);
    } else if (pyfg && name == "write_team_json") {
      s = value(&f->write_team_json);
    } else if (name == "help" || name == "h") {
      f->help = true;
    } else {
      s = Status::InvalidArgument(
          "unknown flag \"" + arg +
          (pyfg ? "\" in team mode (flags: --input, --output, --reference, "
                  "--skip_landmark_ranges, --vertices_as_initial_guess, "
                  "--no_covariance, --write_team_json, --team, --help)"
                : "\" in stream mode (flags: --input, --output, --reference, "
                  "--max_odometry_gap, --no_covariance, --help)"));
    }
    if (!s.ok()) return s;
  }
  if (f->output.empty()) f->output = "-";
  return Status::Ok();
}

Status WriteOutput(const std::string& output, const std::string& text) {
  if (output == "-") {
    std::fwrite(text.data(), 1, text.size(), stdout);
    std::fflush(stdout);
    return Status::Ok();
  }
  std::ofstream out(output, std::ios::binary);
  out << text;
  out.close();
  if (!out) {
    return Status::InvalidArgument("cannot write output file \"" + output +
                                   "\"");
  }
  return Status::Ok();
}

int FailReport(const Status& status, const std::string& output,
               const json& extra) {
  std::fprintf(stderr, "rangepose: %s\n", status.ToString().c_str());
  json j{{"status", status.code() == StatusCode::kInvalidArgument
                        ? "error"
                        : StatusCodeName(status.code())},
         {"message", status.message()}};
  for (const auto& [key, value] : extra.items()) j[key] = value;
  WriteOutput(output, DumpReport(j));
  return ExitCode(status);
}

std::string DumpReport(const json& report) {
  return report.dump(2, ' ', false, json::error_handler_t::replace) + "\n";
}

bool IsTeamInput(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    std::string value;
    for (const char* prefix : {"--input=", "-input="}) {
      if (arg.rfind(prefix, 0) == 0) value = arg.substr(std::strlen(prefix));
    }
    if ((arg == "--input" || arg == "-input") && i + 1 < argc) {
      value = argv[i + 1];
    }
    if (arg == "--team" || arg == "-team" || arg == "--team=true" ||
        arg == "--team=1") {
      return true;
    }
    if (IsPyfgPath(value)) return true;
    // A JSON file whose robots have "poses" (team_json_io.h).
    std::string text;
    if (!value.empty() && value != "-" && ReadText(value, &text).ok() &&
        IsTeamJson(text)) {
      return true;
    }
  }
  return false;
}

std::string TeamReportJson(const TeamProblem& problem, const TeamResult& result,
                           const PyfgFile* file) {
  (void)problem;  // the ids are also in result.robots
  json j = TeamReport(result);
  if (file != nullptr) {
    json warnings = json::array();
    for (const std::string& w : file->Warnings()) warnings.push_back(w);
    j["warnings"] = warnings;
  }
  return DumpReport(j);
}

json TeamReport(const TeamResult& result) {
  json j;
  j["status"] = StatusCodeName(result.status.code());
  if (!result.status.ok()) j["message"] = result.status.message();
  j["reference"] = result.robots[result.reference].id;
  j["cost"] = Number(result.cost);
  json robots = json::array();
  for (size_t r = 0; r < result.robots.size(); ++r) {
    if (static_cast<int>(r) == result.reference) continue;
    const TeamRobotResult& robot = result.robots[r];
    json o;
    o["id"] = robot.id;
    o["status"] = StatusCodeName(robot.status.code());
    if (!robot.status.ok()) o["message"] = robot.status.message();
    o["num_ranges"] = robot.num_ranges;
    json minima = json::array();
    if (!robot.minima.empty()) {
      o["pose"] = PoseJson(robot.frame);
      if (robot.has_covariance) o["covariance"] = MatrixJson(robot.covariance);
      for (const TeamMinimum& m : robot.minima) {
        json mj{{"pose", PoseJson(m.frame)}, {"cost", Number(m.cost)}};
        if (m.has_covariance) mj["covariance"] = MatrixJson(m.covariance);
        minima.push_back(mj);
      }
    }
    o["minima"] = minima;
    if (!robot.lost_direction.isZero()) {
      o["lost_direction"] = json::array({Number(robot.lost_direction(0)),
                                         Number(robot.lost_direction(1)),
                                         Number(robot.lost_direction(2))});
    }
    robots.push_back(o);
  }
  j["robots"] = robots;
  json pairs = json::array();
  for (const TeamPairResult& p : result.pairs) {
    json pj{{"robots", json::array({result.robots[p.robot_a].id,
                                    result.robots[p.robot_b].id})},
            {"num_ranges", p.num_ranges},
            {"solved", p.solved},
            {"weak", p.weak},
            {"used_in_initialization", p.used_in_initialization},
            {"consistent_cycles", p.consistent_cycles},
            {"inconsistent_cycles", p.inconsistent_cycles},
            {"dropped", p.dropped}};
    if (p.pairwise_ran) {
      pj["pairwise_status"] = StatusCodeName(p.pairwise_status.code());
      if (!p.pairwise_status.ok()) {
        pj["pairwise_message"] = p.pairwise_status.message();
      }
    }
    if (p.solved) pj["relative_pose"] = PoseJson(p.relative);
    pairs.push_back(pj);
  }
  j["pairs"] = pairs;
  json stages = json::array();
  for (const TeamStage& s : result.stages) {
    stages.push_back(json{{"name", s.name},
                          {"cost", Number(s.cost)},
                          {"seconds", Number(s.seconds)}});
  }
  j["stages"] = stages;
  return j;
}

int RunTeamCli(int argc, char** argv) {
  TeamFlags flags;
  Status s = ParseTeamFlags(argc, argv, TeamMode::kPyfg, &flags);
  if (flags.help) {
    std::printf("%s", kTeamUsage);
    return 0;
  }
  if (!s.ok()) return FailReport(s, flags.output);
  if (flags.input.empty()) {
    return FailReport(
        Status::InvalidArgument(
            "missing --input=FILE (.pyfg, .pyfg.gz or a team JSON; "
            "- reads a team JSON from standard input)"),
        flags.output);
  }
  PyfgFile file;
  const bool pyfg = IsPyfgPath(flags.input);
  std::string json_reference;
  if (pyfg) {
    PyfgReadOptions read_options;
    read_options.skip_landmark_ranges = flags.skip_landmark_ranges;
    s = ReadPyfgFile(flags.input, read_options, &file);
    if (!s.ok()) return FailReport(s, flags.output);
    for (const std::string& w : file.Warnings()) {
      std::fprintf(stderr, "rangepose: warning: %s: %s\n", flags.input.c_str(),
                   w.c_str());
    }
    if (!flags.write_team_json.empty()) {
      s = WriteOutput(flags.write_team_json, TeamProblemJson(file.problem, ""));
      if (!s.ok()) return FailReport(s, flags.output);
    }
  } else {
    if (flags.skip_landmark_ranges || flags.vertices ||
        !flags.write_team_json.empty()) {
      return FailReport(
          Status::InvalidArgument(
              "--skip_landmark_ranges, --vertices_as_initial_guess "
              "and --write_team_json apply to pyfg input only"),
          flags.output);
    }
    std::string text;
    s = ReadText(flags.input, &text);
    if (s.ok()) s = ParseTeamJson(text, &file.problem, &json_reference);
    if (!s.ok()) {
      return FailReport(
          Status::InvalidArgument(
              (flags.input == "-" ? "standard input" : flags.input) + ": " +
              s.message()),
          flags.output);
    }
    if (flags.reference.empty()) flags.reference = json_reference;
  }
  TeamOptions options;
  if (!flags.reference.empty()) {
    options.reference = -1;
    for (size_t r = 0; r < file.problem.robots.size(); ++r) {
      if (file.problem.robots[r].id == flags.reference) {
        options.reference = static_cast<int>(r);
      }
    }
    if (options.reference < 0) {
      return FailReport(
          Status::InvalidArgument("--reference=" + flags.reference +
                                  ": no robot of that id in " + flags.input),
          flags.output);
    }
  }
  if (file.problem.robots.size() < 2) {
    return FailReport(
        Status::InvalidArgument(
            flags.input + ": " + std::to_string(file.problem.robots.size()) +
            " robot(s) found; team mode needs at least 2 robots with "
            "VERTEX_SE2 nodes"),
        flags.output);
  }
  options.compute_covariance = !flags.no_covariance;
  if (flags.vertices) {
    options.initial_frames = FramesFromVertices(file, options.reference);
  }
  const TeamResult result = EstimateTeam(file.problem, options);
  if (result.robots.empty()) return FailReport(result.status, flags.output);
  if (!result.status.ok()) {
    std::fprintf(stderr, "rangepose: %s\n", result.status.ToString().c_str());
  }
  s = WriteOutput(flags.output,
                  TeamReportJson(file.problem, result, pyfg ? &file : nullptr));
  if (!s.ok()) return FailReport(s, "-");
  return ExitCode(result.status);
}

}  // namespace cli
}  // namespace rangepose
