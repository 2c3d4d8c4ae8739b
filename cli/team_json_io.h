// rangepose: the team JSON input (docs/team.md, "Team JSON input"): a
// TeamProblem as JSON, read and written.
//
//   {"robots": [{"id": "A",
//                "poses": [[x, y, theta], ...],
//                "increment_covariances": [[9 numbers] or [[3], [3], [3]],
//                                          ...]},
//               ...],
//    "ranges": [{"from": "A", "from_node": 0, "to": "B", "to_node": 3,
//                "range": 2.1, "sigma": 0.1}, ...],
//    "reference": "A"}                                       (optional)
//
// poses[k] is node k in the robot's own odometry frame (poses[0] defines
// it); increment_covariances[k] is the covariance of the increment from
// node k to k + 1 in node k's frame (x, y, theta; one fewer than poses,
// may be left out for a single pose). Antenna offsets and the range bias
// flag of TeamProblem are not part of this format. Errors never throw: a Status
// whose message names the field's path (e.g. "robots[1].poses[3][2]").
#ifndef RANGEPOSE_CLI_TEAM_JSON_IO_H_
#define RANGEPOSE_CLI_TEAM_JSON_IO_H_

#include <string>

#include "rangepose/core/status.h"
#include "rangepose/solvers/team_estimator.h"

namespace rangepose {
namespace cli {

// True when `text` is a JSON object whose "robots" is an array of objects
// with "poses" (the team JSON; the two-robot JSON has no "robots"). Never
// throws.
bool IsTeamJson(const std::string& text);

// Parses the team JSON. `reference`: the "reference" id, or empty when not
// given (it must name a robot). Structural errors (types, counts, unknown
// fields, robot ids, node indices) are reported here; the values (SPD
// covariances, positive ranges and sigmas) by EstimateTeam's input checks,
// whose messages use the same indices.
Status ParseTeamJson(const std::string& text, TeamProblem* problem,
                     std::string* reference);

// The team JSON of `problem` (numbers with 17 significant digits, so
// ParseTeamJson gives the same problem back). `reference` may be empty.
std::string TeamProblemJson(const TeamProblem& problem,
                            const std::string& reference);

}  // namespace cli
}  // namespace rangepose

#endif  // RANGEPOSE_CLI_TEAM_JSON_IO_H_
