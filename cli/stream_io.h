// rangepose: the CLI's stream mode (docs/streams.md). A JSON document whose
// "robots" entries have an "odometry" object is a sensor stream: the
// program reads it (ParseStreamJson), runs EstimateStream and writes the
// team output (team_cli.h) plus "dropped_ranges" and, when estimated,
// "range_bias".
#ifndef RANGEPOSE_CLI_STREAM_IO_H_
#define RANGEPOSE_CLI_STREAM_IO_H_

#include <string>

#include "rangepose/core/status.h"
#include "rangepose/solvers/stream.h"
#include "team_cli.h"

namespace rangepose {
namespace cli {

// The optional fields of a stream document beyond the problem.
struct StreamDocumentOptions {
  StreamOptions stream;   // "max_odometry_gap", "increment_variance_floor"
  std::string reference;  // "reference": a robot id; empty: the first robot
};

// True when `text` is a JSON object whose "robots" array has an entry with
// an "odometry" object (other JSON inputs are left to the other modes).
bool IsStreamDocument(const std::string& text);

// Parses a stream document (schema in docs/streams.md). Errors name the
// field's path, e.g. "robots[1].odometry.t[7]: expected a number, got
// string". Values are checked by BuildTeamProblem, not here.
Status ParseStreamJson(const std::string& text, StreamProblem* problem,
                       StreamDocumentOptions* options);

// A stream document of `problem` (and the non-default fields of
// `options`, when given), numbers rounded to `decimals` decimals;
// ParseStreamJson reads it back.
std::string StreamDocumentJson(const StreamProblem& problem,
                               const StreamDocumentOptions* options,
                               int decimals = 9);

// The stream options of a run: the document's, then the command line's
// --max_odometry_gap, --reference (else the document's "reference") and
// --no_covariance. A bad value or an unknown robot id is kInvalidArgument;
// the message says which.
Status StreamOptionsFromFlags(const TeamFlags& flags,
                              const StreamDocumentOptions& document,
                              const StreamProblem& problem,
                              StreamOptions* options);

// The output document of a stream result (on success of BuildTeamProblem).
std::string StreamReportJson(const StreamResult& result);

// True when the command line's --input names a file holding a stream
// document (IsStreamDocument).
bool IsStreamInput(int argc, char** argv);

// Runs the stream mode: flags --input, --output, --reference,
// --max_odometry_gap, --no_covariance, --help. Exit codes as the team mode
// (cli::ExitCode): 0 every robot ok, 4 some ambiguous and none
// unobservable, 3 some unobservable, 2 bad input, 1 internal.
int RunStreamCli(int argc, char** argv);

}  // namespace cli
}  // namespace rangepose

#endif  // RANGEPOSE_CLI_STREAM_IO_H_
