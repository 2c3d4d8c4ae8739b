// rangepose: reading and writing pyfg factor-graph files (the text format
// range-aided SLAM work shares its data in; docs/team.md, "pyfg files").
//
// One record a line, whitespace-separated; blank lines and lines starting
// with '#' are ignored:
//   VERTEX_SE2 t id x y theta      a robot's pose node (id: robot letter +
//                                  index, e.g. A0, B12)
//   EDGE_SE2 t id1 id2 dx dy dth c_xx c_xy c_xt c_yy c_yt c_tt
//                                  odometry from id1 to id2 in id1's frame,
//                                  covariance upper triangle row by row
//   EDGE_RANGE t id1 id2 range variance
//                                  a distance between two nodes
// Other record types (VERTEX_XY, EDGE_SE2_XY, ...) are skipped and counted
// per type in PyfgFile::skipped.
//
// A robot is the set of nodes with one letter ('L' is reserved for
// landmarks); robots are sorted by letter, a robot's nodes by timestamp (then
// index). Its odometry frame is the one in which its earliest node is the
// identity, and its chain is its EDGE_SE2 edges between consecutive nodes
// (each consecutive pair needs exactly one, from the earlier node to the
// later); other EDGE_SE2 edges (loop closures, between robots) are skipped
// and counted. Vertex values are NOT measurements (in shared files they are
// ground truth): they are kept in PyfgFile::vertex_poses for evaluation, or
// as the initial frames with FramesFromVertices when the user asks.
// Ranges to landmarks are refused (kInvalidArgument naming the line) unless
// PyfgReadOptions::skip_landmark_ranges; ranges between two nodes of one
// robot are skipped and counted.
//
// Errors never abort: a Status whose message starts "path:line: ".
#ifndef RANGEPOSE_CLI_PYFG_IO_H_
#define RANGEPOSE_CLI_PYFG_IO_H_

#include <map>
#include <string>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/solvers/team_estimator.h"

namespace rangepose {
namespace cli {

struct PyfgReadOptions {
  // Skip (and count) ranges to landmarks instead of refusing the file.
  // Default false.
  bool skip_landmark_ranges = false;
};

struct PyfgFile {
  // The estimation input: robots "A", "B", ... in letter order.
  TeamProblem problem;
  // Per robot, per node (sorted as problem's poses): timestamp, the node's
  // index in its id (B12 -> 12) and its vertex value (file's frame).
  std::vector<std::vector<double>> times;
  std::vector<std::vector<int>> node_indices;
  std::vector<std::vector<Pose2>> vertex_poses;
  // Skipped records: "VERTEX_XY" -> count, "EDGE_SE2 (not a chain link)",
  // "EDGE_RANGE (landmark)", "EDGE_RANGE (same robot)", ...
  std::map<std::string, int> skipped;
  // One line per skipped kind, e.g. "skipped 15 VERTEX_XY records".
  std::vector<std::string> Warnings() const;
};

// Reads a plain or gzip-compressed file (zlib detects which).
Status ReadPyfgFile(const std::string& path, const PyfgReadOptions& options,
                    PyfgFile* file);
// Parses text; `name` is used in the messages.
Status ParsePyfg(const std::string& text, const std::string& name,
                 const PyfgReadOptions& options, PyfgFile* file);

// Writes `file` (gzip when the path ends in ".gz"): VERTEX_SE2 lines with
// times and vertex_poses (the chain poses when vertex_poses is empty), then
// each chain's EDGE_SE2 and the EDGE_RANGE lines (variance sigma^2). Robot
// ids must be single letters other than 'L'. Numbers with 9 decimals.
Status WritePyfgFile(const PyfgFile& file, const std::string& path);
std::string FormatPyfg(const PyfgFile& file, Status* status);

// The frames (robot r's odometry frame in robot `reference`'s) implied by
// the vertex values of each robot's earliest node; for the initial guess
// (TeamOptions::initial_frames) or for evaluation.
std::vector<Pose2> FramesFromVertices(const PyfgFile& file, int reference);

}  // namespace cli
}  // namespace rangepose

#endif  // RANGEPOSE_CLI_PYFG_IO_H_
