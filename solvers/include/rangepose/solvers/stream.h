// rangepose: sensor streams as robots log them (docs/streams.md).
//
// Each robot logs its odometry (poses in its own odometry frame at its own
// times) and its antennas' lever arms; ranges come at other instants between
// two robots' antennas. BuildTeamProblem() interpolates every robot's pose at
// every range time (on SE(2), between the two neighbouring samples),
// propagates the increment covariances from the odometry noise model, and
// builds the team problem (team_estimator.h); EstimateStream() then solves
// it. A robot's frame in the answer is the one in which its pose at its
// first range is the identity.
//
// Usage:
//   rangepose::StreamProblem stream;
//   stream.robots = {robot_a, robot_b};     // odometry, noise, antennas
//   stream.ranges.push_back({12.30, "A", "B", "tag0", "tag0", 5.10, 0.10});
//   rangepose::StreamResult r = rangepose::EstimateStream(stream);
//   for (const auto& robot : r.team.robots) use(robot.frame, robot.covariance);
#ifndef RANGEPOSE_SOLVERS_STREAM_H_
#define RANGEPOSE_SOLVERS_STREAM_H_

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"
#include "rangepose/solvers/team_estimator.h"

namespace rangepose {

// Variance of an odometry increment of length ds and turn dtheta, in the
// earlier pose's frame: along-track along_per_m |ds| (m^2), cross-track
// cross_per_m |ds| (m^2), heading heading_per_rad |dtheta| + heading_per_m
// |ds| (rad^2). Defaults: wheel odometry of a small ground robot.
struct OdometryNoiseModel {
  double along_per_m = 0.01;       // m^2 / m
  double cross_per_m = 0.0025;     // m^2 / m
  double heading_per_rad = 0.025;  // rad^2 / rad
  double heading_per_m = 0.01;     // rad^2 / m
};

// Poses in the robot's odometry frame, t strictly increasing (s).
struct OdometryStream {
  std::vector<double> t, x, y, theta;
};

struct StreamRobot {
  std::string id;
  OdometryStream odometry;
  OdometryNoiseModel noise;
  // Named antennas and their positions in the robot's body frame (m).
  // Empty: ranges are between the robots' odometry origins.
  std::map<std::string, Eigen::Vector2d> antennas;
};

struct StreamRange {
  double t = 0.0;                        // s
  std::string from, to;                  // robot ids
  std::string from_antenna, to_antenna;  // empty: the robot's origin
  double range = 0.0;                    // m
  double sigma = 0.0;                    // m
};

struct StreamProblem {
  std::vector<StreamRobot> robots;  // M >= 2
  std::vector<StreamRange> ranges;
  bool estimate_range_bias = false;  // see TeamProblem
};

struct StreamOptions {
  // A range whose time lies in a gap longer than this (s) between two
  // odometry samples of either robot is bad input (a range exactly at a
  // sample time has no gap). Finite, > 0. Default 1.0.
  double max_odometry_gap = 1.0;
  // Added to the diagonal (m^2, m^2, rad^2) of every node-to-node increment
  // covariance, so that a robot standing still or turning on the spot
  // (whose model variance is zero in some direction) still gives the
  // positive definite covariance the odometry residuals need. Finite,
  // >= 0. Default 1e-8 (0.1 mm, 0.1 mrad standard deviation).
  double increment_variance_floor = 1e-8;
  // Options of the team estimation (the reference robot among them).
  TeamOptions team;
};

// A range left out of the problem, with the reason.
struct DroppedRange {
  int index = 0;  // into StreamProblem::ranges
  std::string reason;
};

// The team problem built from a stream and how it maps back.
struct StreamTeamProblem {
  TeamProblem team;
  // Per robot, the time of each of its nodes (team.robots[r].odometry
  // .poses[k] is the interpolated pose at node_times[r][k]).
  std::vector<std::vector<double>> node_times;
  // Per team range, its index in StreamProblem::ranges.
  std::vector<int> stream_range_index;
  std::vector<DroppedRange> dropped_ranges;
  // Robots none of whose ranges was kept (or that had none): they get one
  // node, the identity at their first odometry sample, and are answered
  // kUnobservable by EstimateStream.
  std::vector<int> robots_without_ranges;
};

// The pose at time t between samples (t0, a) and (t1, b), t0 <= t <= t1:
// a Exp(s Log(a^-1 b)) with s = (t - t0) / (t1 - t0), on SE(2).
Pose2 InterpolatePose(double t0, const Pose2& a, double t1, const Pose2& b,
                      double t);

// The covariance (x, y, theta in the earlier pose's frame) of an odometry
// increment under the noise model, with ds = |(increment.x, increment.y)|
// (the chord) and dtheta = increment.theta: along-track and cross-track are
// the directions along and across the chord (a chord of zero length has
// zero translation variance), uncorrelated with each other and with the
// heading.
Eigen::Matrix3d IncrementCovariance(const Pose2& increment,
                                    const OdometryNoiseModel& noise);

// Bad input (non-finite values, unsorted or repeated times, mismatched
// array lengths, duplicate or unknown robot ids, unknown antennas, a range
// from a robot to itself, negative noise parameters, range or sigma <= 0,
// a gap longer than max_odometry_gap around a range) returns
// kInvalidArgument naming the field and index. Ranges outside either
// robot's odometry time span are dropped and listed in dropped_ranges (not
// an error); when every range is dropped the status is kInvalidArgument
// and says so (dropped_ranges still filled).
//
// Each robot gets one node per distinct time of its kept ranges (ranges at
// exactly the same time share it), its pose interpolated with
// InterpolatePose and expressed in the frame of its first node (which is
// therefore the identity). The covariance of the increment between two
// consecutive nodes is propagated to first order (globalinit/odometry.h)
// through every odometry sample between them, each piece (whole sample
// steps, and the parts of the steps cut by the node times) getting
// IncrementCovariance of its own motion, plus increment_variance_floor.
// Antenna lever arms go into TeamRange::antenna_a/antenna_b (body frame).
// O(samples + ranges log samples).
Status BuildTeamProblem(const StreamProblem& stream,
                        const StreamOptions& options, StreamTeamProblem* out);

struct StreamResult {
  Status status;    // as TeamResult::status (kInvalidArgument on bad input)
  TeamResult team;  // empty robots on bad input
  std::vector<DroppedRange> dropped_ranges;
  // Per robot (input order), the times of its nodes (see
  // StreamTeamProblem::node_times); team.robots[r].poses[k] is at
  // node_times[r][k].
  std::vector<std::vector<double>> node_times;
};

// BuildTeamProblem, then EstimateTeam with options.team. A robot in
// robots_without_ranges is kUnobservable with a message saying it has no
// range (the others are still answered); a kInvalidArgument from
// EstimateTeam (e.g. antenna lever arms or range bias before the team
// estimator supports them) names the stream's range index, not the built
// problem's.
StreamResult EstimateStream(const StreamProblem& stream,
                            const StreamOptions& options = StreamOptions());

}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_STREAM_H_
