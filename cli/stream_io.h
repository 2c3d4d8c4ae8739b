// rangepose: the CLI's stream mode (docs/streams.md). A JSON document whose
// "robots" entries have an "odometry" object is a sensor stream: the
// program reads it (ParseStreamJson), runs EstimateStream and writes the
// team output (team_cli.h) plus "dropped_ranges" and, when estimated,
// "range_bias".
#ifndef RANGEPOSE_CLI_STREAM_IO_H_
#define RANGEPOSE_CLI_STREAM_IO_H_

#include <nlohmann/json.hpp>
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
// string". Values are checked by BuildTeamProblem, not here, except those
// of an "odometry_csv" file (ReadOdometryCsv), which is read from
// `csv_directory` when its path is relative (empty: the current folder).
Status ParseStreamJson(const std::string& text, StreamProblem* problem,
                       StreamDocumentOptions* options,
                       const std::string& csv_directory = "");

// Reads a robot's odometry from a CSV file (a robot's "odometry_csv"): a
// header line naming the columns t, x, y, theta (any order; other columns
// are ignored), then one row per sample, cells separated by commas;
// blank lines are skipped. A missing column, a row whose number of cells
// differs from the header's, a cell that is not a finite number, and a time
// not after the previous row's are kInvalidArgument naming "path:line".
Status ReadOdometryCsv(const std::string& path, OdometryStream* odometry);

// The text of the input `path`, or of standard input for "-". Standard
// input is read once and kept for the process, so that the mode detection
// (IsStreamInput) and the mode that then runs both see it. At most 256 MiB.
Status ReadInputText(const std::string& path, std::string* text);

// How messages name the input ("standard input" for "-"), and the folder
// its relative odometry_csv paths start from (empty, the current folder, for
// standard input).
std::string InputName(const std::string& path);
std::string InputDirectory(const std::string& path);

// ReadInputText, then ParseStreamJson with the input's folder for its
// odometry_csv paths; a parse error is prefixed with InputName(path).
Status ReadStreamInput(const std::string& path, StreamProblem* problem,
                       StreamDocumentOptions* options);

// The "range_bias" array of the stream and online outputs: per pair from,
// to, value, sigma, observable, known_geometry_sigma, motion_inflation
// (null when infinite or not estimated) and the message when there is one.
nlohmann::json RangeBiasJson(const TeamResult& team);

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

// True when the command line's --input names a file, or "-" standard input,
// holding a stream document (IsStreamDocument).
bool IsStreamInput(int argc, char** argv);

// Runs the stream mode: flags --input, --output, --reference,
// --max_odometry_gap, --no_covariance, --help. Exit codes as the team mode
// (cli::ExitCode): 0 every robot ok, 4 some ambiguous and none
// unobservable, 3 some unobservable, 2 bad input, 1 internal.
int RunStreamCli(int argc, char** argv);

}  // namespace cli
}  // namespace rangepose

#endif  // RANGEPOSE_CLI_STREAM_IO_H_
