// rangepose: the CLI's team mode (docs/team.md, "Command line"). A
// `--input` ending in .pyfg or .pyfg.gz runs EstimateTeam on the file and
// writes the team JSON; the two-robot JSON input and output are untouched.
#ifndef RANGEPOSE_CLI_TEAM_CLI_H_
#define RANGEPOSE_CLI_TEAM_CLI_H_

#include <nlohmann/json.hpp>
#include <string>

#include "pyfg_io.h"
#include "rangepose/solvers/team_estimator.h"

namespace rangepose {
namespace cli {

// True when the command line's --input names a .pyfg or .pyfg.gz file.
bool IsTeamInput(int argc, char** argv);

// Runs the team mode: parses its flags (--input, --output, --reference,
// --skip_landmark_ranges, --vertices_as_initial_guess, --no_covariance,
// --help), reads the file, estimates, writes the JSON. Returns the exit
// code: 0 every robot ok; 4 some robot ambiguous and none unobservable;
// 3 some robot unobservable (the others still answered); 2 bad input or
// usage; 1 solver failure or internal error.
int RunTeamCli(int argc, char** argv);

// The team JSON of a result (robot names from `problem`).
std::string TeamReportJson(const TeamProblem& problem, const TeamResult& result,
                           const PyfgFile* file);

// --- shared with the stream mode (stream_io.h) ---

// The team output object (status, reference, cost, robots, pairs, stages;
// robot names from result.robots[r].id), to which a mode adds its fields.
nlohmann::json TeamReport(const TeamResult& result);
// Indented JSON text (invalid UTF-8 replaced) with a final newline.
std::string DumpReport(const nlohmann::json& report);

// The team-mode flags. `extra` lists the flags only some modes accept.
struct TeamFlags {
  std::string input, output = "-", reference;
  bool skip_landmark_ranges = false;  // pyfg only
  bool vertices = false;              // pyfg only
  bool no_covariance = false;
  std::string max_odometry_gap;  // stream only; empty: the file's or 1 s
  bool help = false;
};
enum class TeamMode { kPyfg, kStream };
Status ParseTeamFlags(int argc, char** argv, TeamMode mode, TeamFlags* flags);

// Writes `text` to `output` ("-": stdout).
Status WriteOutput(const std::string& output, const std::string& text);
// Prints the failure to stderr, writes {"status", "message"} (plus `extra`'s
// fields) to `output`, and returns its exit code.
int FailReport(const Status& status, const std::string& output,
               const nlohmann::json& extra = nlohmann::json::object());

}  // namespace cli
}  // namespace rangepose

#endif  // RANGEPOSE_CLI_TEAM_CLI_H_
