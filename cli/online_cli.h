// rangepose: the CLI's online mode (docs/online.md, "Command line").
// `rangepose --online --input=stream.json` replays a stream document
// (stream_io.h) through OnlineEstimator (solvers/online_estimator.h) and
// writes one JSON line per range, then the final answer's line.
#ifndef RANGEPOSE_CLI_ONLINE_CLI_H_
#define RANGEPOSE_CLI_ONLINE_CLI_H_

#include <string>
#include <vector>

#include "rangepose/solvers/online_estimator.h"

namespace rangepose {
namespace cli {

// True when the command line has --online (or --online=true).
bool IsOnlineMode(int argc, char** argv);

// One output line (compact JSON, no newline): t, index (the range's index
// in the document, -1 for the final line), status, path, window_ranges,
// reference, reference_anchor_time, and the team output's robots (id,
// status, message, num_ranges, pose, covariance, minima, lost_direction)
// each with its anchor_time.
std::string OnlineLineJson(const OnlineResult& result, int index);

// Runs the online mode: flags --online, --window (OnlineOptions::window,
// default 200), and those of the stream mode: --input, --output,
// --reference, --max_odometry_gap, --no_covariance, --help. Exit
// codes from the final answer, as the stream mode: 0 every robot ok, 4 some
// ambiguous and none unobservable, 3 some unobservable, 2 bad input (after
// the lines already written, a line {"status": "error", "message"}), 1
// internal.
int RunOnlineCli(int argc, char** argv);

}  // namespace cli
}  // namespace rangepose

#endif  // RANGEPOSE_CLI_ONLINE_CLI_H_
