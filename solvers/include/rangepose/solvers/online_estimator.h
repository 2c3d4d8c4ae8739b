// rangepose: the online team estimator for SLAM backends (docs/streams.md,
// "Online").
//
// OnlineEstimator takes each robot's odometry samples and the ranges as they
// arrive and, on each Update(), returns the current team answer (the frames
// of team_estimator.h, with covariance, status and minima). It keeps a
// window of the most recent ranges and the odometry they need; older ranges
// and odometry samples are dropped, never marginalized (so the answer is the
// batch answer on the window's data, with that data's covariance).
//
// Each update takes one of two paths:
//   full: EstimateStream (stream.h) on the window, i.e. the whole team
//     pipeline with its global initializer (SD-WLS in every pair), cycle
//     tests, joint problem, covariance and ambiguity checks;
//   warm: Newton on the joint maximum-likelihood problem of the
//     window (the cost (5) summed over all ranges, plus the odometry
//     residuals: frames and every node pose), started from the last answer,
//     with the frames' marginal covariance from the same factorization.
// The warm path is taken only while the last answer was ok for every robot;
// it falls back to the full path in the same update when the status it
// finds differs (a covariance wider than TeamOptions::max_standard_deviation,
// a rank-deficient problem, no convergence) or when the ranges that entered
// the window since the last update do not fit its minimum: the sum of their
// squared whitened residuals at the warm optimum exceeds
// chi2_n^-1(refit_probability), n their number.
// While the answer is not ok, the full path runs again once
// `retry_ranges` new ranges have arrived; updates in between return the last
// answer (path kHeld).
//
// Usage:
//   std::unique_ptr<rangepose::OnlineEstimator> online;
//   Status s = rangepose::OnlineEstimator::Create(robots, options, &online);
//   online->AddOdometry("A", t, pose);          // as samples arrive
//   online->AddRange({t, "A", "B", "", "", 5.1, 0.1});
//   rangepose::OnlineResult r = online->Update();
//   ...
//   rangepose::OnlineResult last = online->Finish();  // == EstimateStream
#ifndef RANGEPOSE_SOLVERS_ONLINE_ESTIMATOR_H_
#define RANGEPOSE_SOLVERS_ONLINE_ESTIMATOR_H_

#include <Eigen/Core>
#include <deque>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"
#include "rangepose/solvers/stream.h"
#include "rangepose/solvers/team_estimator.h"

namespace rangepose {
namespace internal {
class OnlineWindowProblem;  // online_window.h
// One kept odometry sample: the pose in the robot's odometry frame at t.
struct OnlineSample {
  double t;
  Pose2 pose;
};
}  // namespace internal

// A robot's static configuration: StreamRobot without the odometry samples.
struct OnlineRobot {
  std::string id;
  OdometryNoiseModel noise;
  // Named antennas and their positions in the robot's body frame (m).
  std::map<std::string, Eigen::Vector2d> antennas;
};

struct OnlineOptions {
  // The window: at most this many of the most recent ranges (>= 3).
  // Default 200.
  int window = 200;
  // Ranges older than the newest range by more than this (s) also leave the
  // window, which bounds the odometry kept when ranges are sparse (> 0).
  // Default 60.
  double window_seconds = 60.0;
  // Odometry is kept back to the window's first range, and at least this
  // long (s) before each robot's newest sample, for ranges that arrive late;
  // a range older than a robot's oldest kept sample is dropped (> 0).
  // Default 5.
  double odometry_history_seconds = 5.0;
  // Ranges at times a robot's odometry has not reached yet are held; when
  // more than this many are held, the oldest is dropped (>= 1). Default 100.
  int max_pending_ranges = 100;
  // The window's stream problem is built and solved with these
  // (stream.h: max_odometry_gap, the increment variance floor, and the team
  // options: the reference, and max_standard_deviation which the warm path
  // checks too). A range whose time lies in a gap longer than
  // stream.max_odometry_gap between two odometry samples of either robot
  // is dropped (the batch calls it bad input). Default StreamOptions().
  StreamOptions stream;
  // The warm path's misfit test (see above), in (0, 1). Default 0.999
  // (one new range: |r| > 3.29 sigma).
  double refit_probability = 0.999;
  // While the answer is not ok, the full path runs again after this many
  // new ranges (>= 1). Default 10.
  int retry_ranges = 10;
  // Newton iterations of the warm path (>= 1). Default 10.
  int warm_iterations = 10;
  // The warm path converges when its last step's length in standard
  // deviations (sqrt(step^T H step), over all frames and poses) is below
  // this (> 0); the step before it was a Newton step (quadratic
  // convergence), so the answer is then within a fraction of that of the
  // optimum. Default 0.05.
  double warm_tolerance = 0.05;
  // Estimate one constant range bias per pair of robots (as
  // StreamProblem::estimate_range_bias: WindowProblem() carries it), on
  // both paths; OnlineResult::team.range_biases then holds each pair's
  // value, sigma and whether it is separable from the geometry
  // (team_estimator.h), and the frames' covariances are the marginals with
  // the biases estimated. Default false.
  bool estimate_range_bias = false;

  bool IsValid(std::string* error) const;
};

enum class OnlinePath {
  kNone,  // nothing to solve yet (no range in the window)
  kHeld,  // the last answer returned unchanged (see retry_ranges)
  kWarm,  // Newton from the last answer
  kFull,  // EstimateStream on the window
};
const char* OnlinePathName(OnlinePath path);  // "none", "held", ...

struct OnlineResult {
  // The time of the newest range in the window (s); 0 when there is none.
  double t = 0.0;
  // As TeamResult::status; kUnobservable before any range.
  Status status;
  // The team answer on the window (team_estimator.h). A robot's frame is
  // the one in which its pose at its first range in the window (at
  // anchor_times[r]) is the identity, so it moves with the window. On the
  // warm path `pairs` are those of the last full solve and `stages` holds
  // one "online_warm" stage.
  TeamResult team;
  std::vector<double> anchor_times;  // per robot; NaN when it has no range
  OnlinePath path = OnlinePath::kNone;
  int window_ranges = 0;  // ranges in the window
  int new_ranges = 0;     // ranges that entered the window since last update
  // Warm path: the misfit statistic (sum of squared whitened residuals of
  // the new ranges at the warm optimum) and its bound; Newton
  // iterations. Zero otherwise.
  double refit_statistic = 0.0;
  double refit_bound = 0.0;
  int warm_iterations = 0;
  // Why the full path ran (empty otherwise): "first solve", "retry",
  // "status change: ...", "misfit", "window re-anchored a new robot", ...
  std::string full_reason;
};

class OnlineEstimator {
 public:
  // Fails (kInvalidArgument, naming the field) unless there are >= 2
  // robots with unique non-empty ids, finite non-negative noise parameters,
  // finite antennas with non-empty names, and valid options.
  static Status Create(const std::vector<OnlineRobot>& robots,
                       const OnlineOptions& options,
                       std::unique_ptr<OnlineEstimator>* out);
  ~OnlineEstimator();

  // One odometry sample of robot `id` (its pose in its own odometry frame at
  // time t). Bad input (unknown robot, non-finite values, t not after the
  // robot's previous sample) returns kInvalidArgument and changes nothing.
  Status AddOdometry(const std::string& id, double t, const Pose2& pose);

  // One range. Bad input (unknown robots or antennas, the same robot twice,
  // non-finite values, range or sigma <= 0, t before the previous range's)
  // returns kInvalidArgument and changes nothing. A valid range is given
  // the next sequence number (0, 1, ...: DroppedRange::index) and is held
  // until both robots' odometry covers its time, then enters the window;
  // it is dropped, with the reason in dropped_ranges(), when it is older
  // than a robot's kept odometry, lies in a gap longer than
  // max_odometry_gap, or waits behind more than max_pending_ranges.
  Status AddRange(const StreamRange& range);

  // The current answer (see the class comment for the paths).
  OnlineResult Update();

  // Every held range whose time the odometry covers enters the window, the
  // others are dropped ("odometry never reached it"), then the full path
  // runs: the answer equals EstimateStream(WindowProblem(), ...). The
  // estimator remains usable.
  OnlineResult Finish();

  // The window as a stream problem: each robot's kept odometry and the
  // window's ranges.
  StreamProblem WindowProblem() const;
  StreamOptions WindowStreamOptions() const;
  // The window's team problem, the same (to the bit) as
  // BuildTeamProblem(WindowProblem(), WindowStreamOptions()), from the
  // nodes kept between updates: each node's interpolated pose and increment
  // covariance are computed once, when its first range enters the window
  // (O(window) per call instead of the propagation over every odometry
  // sample of the window).
  Status WindowTeamProblem(StreamTeamProblem* out) const;

  // Memory: ranges in the window, held ranges, kept odometry samples of
  // robot r, and every range dropped so far (sequence number, reason; the
  // list is capped at the 1000 most recent).
  int num_window_ranges() const { return static_cast<int>(window_.size()); }
  int num_pending_ranges() const { return static_cast<int>(pending_.size()); }
  int num_odometry_samples(int r) const;
  const std::deque<DroppedRange>& dropped_ranges() const { return dropped_; }
  const OnlineOptions& options() const { return options_; }

 private:
  using Sample = internal::OnlineSample;
  struct Range {
    int index;  // sequence number
    int a, b;   // robot indices
    StreamRange range;
  };
  // The last answer's state for warm starts: per robot, its node times and
  // refined poses (in its frame of that answer) and its frame.
  struct WarmState {
    bool valid = false;
    std::vector<std::vector<double>> node_times;
    std::vector<std::vector<Pose2>> poses;
    std::vector<Pose2> frames;
    std::vector<std::pair<int, int>> dropped_pairs;  // by the pair fit test
    // With estimate_range_bias: each pair's (a < b) last bias value.
    std::map<std::pair<int, int>, double> biases;
  };

  OnlineEstimator(const std::vector<OnlineRobot>& robots,
                  const OnlineOptions& options);
  int RobotIndex(const std::string& id) const;
  void Drop(int index, std::string reason);
  // Moves covered held ranges into the window (in order), drops what must
  // be dropped, trims the window and the odometry.
  void Flush(bool final_flush);
  void Trim();
  OnlineResult FullSolve(const std::string& reason, int new_ranges);
  bool WarmSolve(int new_ranges, OnlineResult* result, std::string* why_not);
  // WindowTeamProblem, and per robot and node k >= 1 the square-root
  // information of its increment (ok false when not computed).
  Status BuildWindowTeamProblem(
      StreamTeamProblem* out,
      std::vector<std::vector<Eigen::Matrix3d>>* sqrt_information,
      bool* sqrt_information_ok) const;

  std::vector<OnlineRobot> robots_;
  OnlineOptions options_;
  std::vector<std::deque<Sample>> odometry_;
  std::deque<Range> pending_;
  std::deque<Range> window_;
  std::deque<DroppedRange> dropped_;
  int next_index_ = 0;
  bool have_range_time_ = false;
  double last_range_time_ = 0.0;
  int new_ranges_ = 0;         // entered the window since the last update
  int ranges_since_full_ = 0;  // entered the window since the last full path
  OnlineResult last_;
  bool have_last_ = false;
  WarmState warm_;
  // The window's nodes (interpolated poses, increment covariances) kept
  // between updates; the warm path builds its problem from them.
  std::unique_ptr<internal::OnlineWindowProblem> window_problem_;
};

}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_ONLINE_ESTIMATOR_H_
