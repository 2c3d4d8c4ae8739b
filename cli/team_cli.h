// rangepose: the CLI's team mode (docs/team.md, "Command line"). A
// `--input` ending in .pyfg or .pyfg.gz, or a JSON file whose "robots"
// have "poses" (the team JSON, team_json_io.h), or any input with --team,
// runs EstimateTeam and writes the team result JSON; the two-robot JSON
// input and output are untouched.
#ifndef RANGEPOSE_CLI_TEAM_CLI_H_
#define RANGEPOSE_CLI_TEAM_CLI_H_

#include <string>

#include "pyfg_io.h"
#include "rangepose/solvers/team_estimator.h"

namespace rangepose {
namespace cli {

// True when the command line's --input names a .pyfg or .pyfg.gz file or a
// team JSON file (it is read to tell), or --team is given.
bool IsTeamInput(int argc, char** argv);

// Runs the team mode: parses its flags (--input, --output, --reference,
// --skip_landmark_ranges, --vertices_as_initial_guess, --no_covariance,
// --write_team_json, --team, --help), reads the file, estimates, writes the
// JSON. Returns the exit
// code: 0 every robot ok; 4 some robot ambiguous and none unobservable;
// 3 some robot unobservable (the others still answered); 2 bad input or
// usage; 1 solver failure or internal error.
int RunTeamCli(int argc, char** argv);

// The team JSON of a result (robot names from `problem`); `file` (may be
// null) adds the pyfg reader's warnings.
std::string TeamReportJson(const TeamProblem& problem, const TeamResult& result,
                           const PyfgFile* file);

}  // namespace cli
}  // namespace rangepose

#endif  // RANGEPOSE_CLI_TEAM_CLI_H_
