// The online team estimator (online_estimator.h, docs/streams.md "Online"):
// input checks, the held ranges and the window, and the choice between the
// warm path (online_warm.h) and the full path (EstimateStream).
#include "rangepose/solvers/online_estimator.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>
#include <utility>

#include "online_warm.h"
#include "online_window.h"
#include "rangepose/core/statistics.h"
#include "rangepose/globalinit/odometry.h"
#include "stopwatch.h"
#include "team_internal.h"

namespace rangepose {
namespace {

constexpr size_t kMaxDroppedListed = 1000;

bool Finite(double v) { return std::isfinite(v); }

std::string Num(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

// Index of the exact time t in sorted times, or -1.
int FindTime(const std::vector<double>& times, double t) {
  auto it = std::lower_bound(times.begin(), times.end(), t);
  if (it == times.end() || *it != t) return -1;
  return static_cast<int>(it - times.begin());
}

}  // namespace

const char* OnlinePathName(OnlinePath path) {
  switch (path) {
    case OnlinePath::kNone:
      return "none";
    case OnlinePath::kHeld:
      return "held";
    case OnlinePath::kWarm:
      return "warm";
    case OnlinePath::kFull:
      return "full";
  }
  return "unknown";
}

bool OnlineOptions::IsValid(std::string* error) const {
  std::string message;
  if (window < 3) {
    message =
        "OnlineOptions.window must be >= 3; got " + std::to_string(window);
  } else if (!(window_seconds > 0.0)) {
    message =
        "OnlineOptions.window_seconds must be > 0; got " + Num(window_seconds);
  } else if (!(odometry_history_seconds > 0.0) ||
             !Finite(odometry_history_seconds)) {
    message =
        "OnlineOptions.odometry_history_seconds must be finite and > 0; "
        "got " +
        Num(odometry_history_seconds);
  } else if (!(Finite(stream.max_odometry_gap) &&
               stream.max_odometry_gap > 0.0)) {
    message =
        "OnlineOptions.stream.max_odometry_gap must be finite and > 0; "
        "got " +
        Num(stream.max_odometry_gap);
  } else if (max_pending_ranges < 1) {
    message = "OnlineOptions.max_pending_ranges must be >= 1; got " +
              std::to_string(max_pending_ranges);
  } else if (!(refit_probability > 0.0 && refit_probability < 1.0)) {
    message = "OnlineOptions.refit_probability must be in (0, 1); got " +
              Num(refit_probability);
  } else if (retry_ranges < 1) {
    message = "OnlineOptions.retry_ranges must be >= 1; got " +
              std::to_string(retry_ranges);
  } else if (warm_iterations < 1) {
    message = "OnlineOptions.warm_iterations must be >= 1; got " +
              std::to_string(warm_iterations);
  } else if (!(warm_tolerance > 0.0)) {
    message =
        "OnlineOptions.warm_tolerance must be > 0; got " + Num(warm_tolerance);
  } else if (!stream.team.IsValid(&message)) {
    message = "OnlineOptions.stream.team: " + message;
  }
  if (message.empty()) return true;
  if (error != nullptr) *error = message;
  return false;
}

Status OnlineEstimator::Create(const std::vector<OnlineRobot>& robots,
                               const OnlineOptions& options,
                               std::unique_ptr<OnlineEstimator>* out) {
  if (out == nullptr) return Status::InvalidArgument("out is null");
  std::string error;
  if (!options.IsValid(&error)) return Status::InvalidArgument(error);
  const int m = static_cast<int>(robots.size());
  if (m < 2) {
    return Status::InvalidArgument(
        "the online estimator needs at least 2 robots; got " +
        std::to_string(m));
  }
  if (options.stream.team.reference < 0 || options.stream.team.reference >= m) {
    return Status::InvalidArgument(
        "OnlineOptions.stream.team.reference = " +
        std::to_string(options.stream.team.reference) +
        " is not a robot index (0.." + std::to_string(m - 1) + ")");
  }
  for (int r = 0; r < m; ++r) {
    const OnlineRobot& robot = robots[r];
    const std::string where = "robots[" + std::to_string(r) + "]";
    if (robot.id.empty()) {
      return Status::InvalidArgument(where +
                                     ".id is empty; give every robot "
                                     "a name");
    }
    for (int q = 0; q < r; ++q) {
      if (robots[q].id == robot.id) {
        return Status::InvalidArgument(where + ".id '" + robot.id +
                                       "' repeats robots[" + std::to_string(q) +
                                       "].id");
      }
    }
    const OdometryNoiseModel& n = robot.noise;
    const std::pair<const char*, double> fields[] = {
        {"along_per_m", n.along_per_m},
        {"cross_per_m", n.cross_per_m},
        {"heading_per_rad", n.heading_per_rad},
        {"heading_per_m", n.heading_per_m}};
    for (const auto& [name, value] : fields) {
      if (!(Finite(value) && value >= 0.0)) {
        return Status::InvalidArgument(where + " ('" + robot.id + "').noise." +
                                       name + " must be finite and >= 0; got " +
                                       Num(value));
      }
    }
    for (const auto& [name, arm] : robot.antennas) {
      if (name.empty()) {
        return Status::InvalidArgument(where + " ('" + robot.id +
                                       "').antennas has an empty name");
      }
      if (!arm.allFinite()) {
        return Status::InvalidArgument(where + " ('" + robot.id +
                                       "').antennas['" + name +
                                       "'] is not finite");
      }
    }
  }
  out->reset(new OnlineEstimator(robots, options));
  return Status::Ok();
}

OnlineEstimator::OnlineEstimator(const std::vector<OnlineRobot>& robots,
                                 const OnlineOptions& options)
    : robots_(robots), options_(options), odometry_(robots.size()) {
  std::vector<OdometryNoiseModel> noise;
  for (const OnlineRobot& robot : robots) noise.push_back(robot.noise);
  window_problem_ = std::make_unique<internal::OnlineWindowProblem>(
      noise, options.stream.increment_variance_floor);
}

OnlineEstimator::~OnlineEstimator() = default;

int OnlineEstimator::RobotIndex(const std::string& id) const {
  for (size_t r = 0; r < robots_.size(); ++r) {
    if (robots_[r].id == id) return static_cast<int>(r);
  }
  return -1;
}

int OnlineEstimator::num_odometry_samples(int r) const {
  if (r < 0 || r >= static_cast<int>(odometry_.size())) return 0;
  return static_cast<int>(odometry_[r].size());
}

Status OnlineEstimator::AddOdometry(const std::string& id, double t,
                                    const Pose2& pose) {
  const int r = RobotIndex(id);
  if (r < 0) {
    return Status::InvalidArgument("odometry sample for unknown robot '" + id +
                                   "'; the robots are those given to Create");
  }
  const std::string where =
      "odometry sample of robot '" + id + "' at t = " + Num(t);
  if (!Finite(t)) {
    return Status::InvalidArgument("odometry sample of robot '" + id +
                                   "': t is not finite");
  }
  if (!(Finite(pose.x) && Finite(pose.y) && Finite(pose.theta))) {
    return Status::InvalidArgument(where +
                                   ": the pose (x, y, theta) is not "
                                   "finite");
  }
  const std::deque<Sample>& samples = odometry_[r];
  if (!samples.empty() && !(t > samples.back().t)) {
    return Status::InvalidArgument(
        where + " is not after the robot's previous sample (t = " +
        Num(samples.back().t) +
        "): odometry must be given in strictly increasing time");
  }
  odometry_[r].push_back({t, pose});
  Flush(false);
  return Status::Ok();
}

Status OnlineEstimator::AddRange(const StreamRange& range) {
  const std::string where =
      "range " + std::to_string(next_index_) + " (t = " + Num(range.t) + ")";
  const int a = RobotIndex(range.from);
  const int b = RobotIndex(range.to);
  if (a < 0) {
    return Status::InvalidArgument(where + ": unknown robot from = '" +
                                   range.from + "'");
  }
  if (b < 0) {
    return Status::InvalidArgument(where + ": unknown robot to = '" + range.to +
                                   "'");
  }
  if (a == b) {
    return Status::InvalidArgument(
        where + ": from and to are the same robot '" + range.from + "'");
  }
  if (!range.from_antenna.empty() &&
      robots_[a].antennas.count(range.from_antenna) == 0) {
    return Status::InvalidArgument(where + ": robot '" + range.from +
                                   "' has no antenna from_antenna = '" +
                                   range.from_antenna + "'");
  }
  if (!range.to_antenna.empty() &&
      robots_[b].antennas.count(range.to_antenna) == 0) {
    return Status::InvalidArgument(where + ": robot '" + range.to +
                                   "' has no antenna to_antenna = '" +
                                   range.to_antenna + "'");
  }
  if (!Finite(range.t)) {
    return Status::InvalidArgument("range " + std::to_string(next_index_) +
                                   ": t is not finite");
  }
  if (!(Finite(range.range) && range.range > 0.0)) {
    return Status::InvalidArgument(where +
                                   ": range must be finite and > 0; "
                                   "got " +
                                   Num(range.range));
  }
  if (!(Finite(range.sigma) && range.sigma > 0.0)) {
    return Status::InvalidArgument(where +
                                   ": sigma must be finite and > 0; "
                                   "got " +
                                   Num(range.sigma));
  }
  if (have_range_time_ && range.t < last_range_time_) {
    return Status::InvalidArgument(
        where + " is before the previous range (t = " + Num(last_range_time_) +
        "): ranges must be given in non-decreasing time");
  }
  have_range_time_ = true;
  last_range_time_ = range.t;
  pending_.push_back({next_index_++, a, b, range});
  Flush(false);
  return Status::Ok();
}

void OnlineEstimator::Drop(int index, std::string reason) {
  dropped_.push_back({index, std::move(reason)});
  while (dropped_.size() > kMaxDroppedListed) dropped_.pop_front();
}

void OnlineEstimator::Flush(bool final_flush) {
  double newest_odometry = -std::numeric_limits<double>::infinity();
  for (const auto& samples : odometry_) {
    if (!samples.empty()) {
      newest_odometry = std::max(newest_odometry, samples.back().t);
    }
  }
  while (!pending_.empty()) {
    const Range& p = pending_.front();
    const double t = p.range.t;
    bool wait = false;
    std::string reason;
    for (int r : {p.a, p.b}) {
      const std::deque<Sample>& s = odometry_[r];
      const std::string& id = robots_[r].id;
      if (!s.empty() && s.front().t > t) {
        reason = "before robot '" + id +
                 "''s oldest kept odometry sample (t = " + Num(s.front().t) +
                 ")";
        break;
      }
      if (s.empty() || s.back().t < t) {
        if (final_flush) {
          reason = "robot '" + id + "''s odometry never reached it";
          break;
        }
        if (newest_odometry - t > options_.odometry_history_seconds) {
          reason = "robot '" + id +
                   "''s odometry did not reach it within "
                   "odometry_history_seconds (" +
                   Num(options_.odometry_history_seconds) +
                   " s) of the other robots' newest sample";
          break;
        }
        wait = true;
        continue;
      }
      // The samples around t: the gap between them.
      auto hi =
          std::lower_bound(s.begin(), s.end(), t,
                           [](const Sample& x, double v) { return x.t < v; });
      if (hi->t != t) {
        const double gap = hi->t - std::prev(hi)->t;
        if (gap > options_.stream.max_odometry_gap) {
          reason = "in a gap of " + Num(gap) + " s between robot '" + id +
                   "''s odometry samples (max_odometry_gap " +
                   Num(options_.stream.max_odometry_gap) + " s)";
          break;
        }
      }
    }
    if (!reason.empty()) {
      Drop(p.index, reason);
      pending_.pop_front();
      continue;
    }
    if (wait) break;
    window_.push_back(p);
    {
      auto antenna = [&](int r, const std::string& name) -> Eigen::Vector2d {
        if (name.empty()) return Eigen::Vector2d::Zero();
        return robots_[r].antennas.at(name);
      };
      window_problem_->Push(t, p.a, p.b, antenna(p.a, p.range.from_antenna),
                            antenna(p.b, p.range.to_antenna), p.range.range,
                            p.range.sigma, odometry_[p.a], odometry_[p.b]);
    }
    pending_.pop_front();
    ++new_ranges_;
    ++ranges_since_full_;
  }
  while (static_cast<int>(pending_.size()) > options_.max_pending_ranges) {
    Drop(pending_.front().index,
         "held behind more than max_pending_ranges (" +
             std::to_string(options_.max_pending_ranges) +
             ") ranges whose odometry had not arrived");
    pending_.pop_front();
  }
  Trim();
}

void OnlineEstimator::Trim() {
  while (static_cast<int>(window_.size()) > options_.window) {
    window_.pop_front();
    window_problem_->Pop();
  }
  while (!window_.empty() && window_.back().range.t - window_.front().range.t >
                                 options_.window_seconds) {
    window_.pop_front();
    window_problem_->Pop();
  }
  // Odometry back to the first range that may still need it, and
  // odometry_history_seconds before the newest sample; the last sample at or
  // before that time stays (it brackets the range).
  double keep_from = std::numeric_limits<double>::infinity();
  if (!window_.empty()) keep_from = window_.front().range.t;
  if (!pending_.empty())
    keep_from = std::min(keep_from, pending_.front().range.t);
  for (auto& s : odometry_) {
    if (s.empty()) continue;
    const double from =
        std::min(keep_from, s.back().t - options_.odometry_history_seconds);
    while (s.size() >= 2 && s[1].t <= from) s.pop_front();
  }
}

StreamProblem OnlineEstimator::WindowProblem() const {
  StreamProblem p;
  for (size_t r = 0; r < robots_.size(); ++r) {
    StreamRobot robot;
    robot.id = robots_[r].id;
    robot.noise = robots_[r].noise;
    robot.antennas = robots_[r].antennas;
    for (const Sample& s : odometry_[r]) {
      robot.odometry.t.push_back(s.t);
      robot.odometry.x.push_back(s.pose.x);
      robot.odometry.y.push_back(s.pose.y);
      robot.odometry.theta.push_back(s.pose.theta);
    }
    p.robots.push_back(std::move(robot));
  }
  for (const Range& r : window_) p.ranges.push_back(r.range);
  p.estimate_range_bias = options_.estimate_range_bias;
  return p;
}

StreamOptions OnlineEstimator::WindowStreamOptions() const {
  return options_.stream;
}

Status OnlineEstimator::WindowTeamProblem(StreamTeamProblem* out) const {
  if (out == nullptr) return Status::InvalidArgument("out must not be null");
  std::vector<std::vector<Eigen::Matrix3d>> sqrt_information;
  bool sqrt_information_ok = false;
  return BuildWindowTeamProblem(out, &sqrt_information, &sqrt_information_ok);
}

Status OnlineEstimator::BuildWindowTeamProblem(
    StreamTeamProblem* out,
    std::vector<std::vector<Eigen::Matrix3d>>* sqrt_information,
    bool* sqrt_information_ok) const {
  *sqrt_information_ok = false;
  sqrt_information->clear();
  if (window_.empty() || !window_problem_->EveryRobotHasANode()) {
    // No range, or a robot without one (BuildTeamProblem gives it a node at
    // its first odometry sample): from the stream.
    return BuildTeamProblem(WindowProblem(), WindowStreamOptions(), out);
  }
  std::vector<std::string> ids;
  ids.reserve(robots_.size());
  for (const OnlineRobot& robot : robots_) ids.push_back(robot.id);
  window_problem_->Build(ids, options_.estimate_range_bias, out,
                         sqrt_information, sqrt_information_ok);
  return Status::Ok();
}

OnlineResult OnlineEstimator::Update() {
  Flush(false);
  const int n = new_ranges_;
  new_ranges_ = 0;
  if (window_.empty()) {
    OnlineResult r;
    r.status = Status::Unobservable("no range has entered the window yet");
    r.path = OnlinePath::kNone;
    r.anchor_times.assign(robots_.size(),
                          std::numeric_limits<double>::quiet_NaN());
    return r;
  }
  if (!have_last_) return FullSolve("first solve", n);
  if (n == 0) {
    OnlineResult r = last_;
    r.path = OnlinePath::kHeld;
    r.new_ranges = 0;
    r.full_reason.clear();
    return r;
  }
  if (last_.status.ok() && warm_.valid) {
    OnlineResult r;
    std::string why_not;
    if (WarmSolve(n, &r, &why_not)) {
      last_ = r;
      return r;
    }
    return FullSolve(why_not, n);
  }
  if (ranges_since_full_ >= options_.retry_ranges) {
    return FullSolve("retry after " + std::to_string(ranges_since_full_) +
                         " new ranges (the last answer was " +
                         StatusCodeName(last_.status.code()) + ")",
                     n);
  }
  OnlineResult r = last_;
  r.path = OnlinePath::kHeld;
  r.t = window_.back().range.t;
  r.new_ranges = n;
  r.window_ranges = num_window_ranges();
  r.full_reason.clear();
  return r;
}

OnlineResult OnlineEstimator::Finish() {
  Flush(true);
  const int n = new_ranges_;
  new_ranges_ = 0;
  if (window_.empty()) {
    OnlineResult r;
    r.status = Status::Unobservable("no range has entered the window");
    r.anchor_times.assign(robots_.size(),
                          std::numeric_limits<double>::quiet_NaN());
    return r;
  }
  return FullSolve("finish", n);
}

OnlineResult OnlineEstimator::FullSolve(const std::string& reason,
                                        int new_ranges) {
  const StreamProblem problem = WindowProblem();
  const StreamOptions stream_options = WindowStreamOptions();
  OnlineResult result;
  result.path = OnlinePath::kFull;
  result.full_reason = reason;
  result.t = window_.back().range.t;
  result.window_ranges = num_window_ranges();
  result.new_ranges = new_ranges;
  StreamResult stream = EstimateStream(problem, stream_options);
  result.status = stream.status;
  result.team = std::move(stream.team);
  for (const DroppedRange& d : stream.dropped_ranges) {
    if (d.index >= 0 && d.index < static_cast<int>(window_.size())) {
      Drop(window_[d.index].index, d.reason);
    }
  }
  StreamTeamProblem built;
  const Status built_status = BuildTeamProblem(problem, stream_options, &built);
  const int m = static_cast<int>(robots_.size());
  result.anchor_times.assign(m, std::numeric_limits<double>::quiet_NaN());
  warm_ = WarmState();
  if (built_status.ok()) {
    for (int r = 0; r < m && r < static_cast<int>(built.node_times.size());
         ++r) {
      if (!built.node_times[r].empty()) {
        result.anchor_times[r] = built.node_times[r][0];
      }
    }
  }
  // The warm path starts from an answer with every robot ok.
  if (built_status.ok() && result.status.ok() &&
      static_cast<int>(result.team.robots.size()) == m) {
    warm_.valid = true;
    warm_.node_times = built.node_times;
    for (int r = 0; r < m; ++r) {
      const TeamRobotResult& robot = result.team.robots[r];
      if (robot.poses.size() != built.team.robots[r].odometry.poses.size() ||
          robot.poses.empty()) {
        warm_.valid = false;
        break;
      }
      warm_.poses.push_back(robot.poses);
      warm_.frames.push_back(robot.frame);
    }
    for (const TeamPairResult& p : result.team.pairs) {
      if (p.dropped) warm_.dropped_pairs.emplace_back(p.robot_a, p.robot_b);
    }
    for (const TeamRangeBias& b : result.team.range_biases) {
      warm_.biases[{std::min(b.robot_a, b.robot_b),
                    std::max(b.robot_a, b.robot_b)}] = b.value;
    }
  }
  ranges_since_full_ = 0;
  last_ = result;
  have_last_ = true;
  return result;
}

bool OnlineEstimator::WarmSolve(int new_ranges, OnlineResult* result,
                                std::string* why_not) {
  internal::Stopwatch watch;
  // The window's problem from the nodes kept between updates (the same as
  // BuildTeamProblem(WindowProblem()), online_window.h); rebuilt from the
  // stream when a robot has no range in the window.
  StreamTeamProblem built;
  std::vector<std::vector<Eigen::Matrix3d>> sqrt_information;
  bool sqrt_information_ok = false;
  const Status built_status =
      BuildWindowTeamProblem(&built, &sqrt_information, &sqrt_information_ok);
  if (!built_status.ok()) {
    *why_not = "the window's problem: " + built_status.message();
    return false;
  }
  if (!built.dropped_ranges.empty()) {
    *why_not = "the window's problem dropped ranges";
    return false;
  }
  const TeamProblem& team = built.team;
  const int m = static_cast<int>(robots_.size());
  const int reference = options_.stream.team.reference;
  // The last answer re-expressed in the window's frames: robot r's new frame
  // is its pose at its first node in the window (time tau_r), so
  // G_r = F_r x_r(tau_r) in the old reference frame, F'_r = G_ref^-1 G_r,
  // x'_r(t) = x_r(tau_r)^-1 x_r(t); new nodes are dead-reckoned.
  internal::WarmSolution s;
  s.frames.resize(m);
  s.poses.resize(m);
  std::vector<Pose2> g(m);
  for (int r = 0; r < m; ++r) {
    const std::vector<double>& times = built.node_times[r];
    const OdometryChain& chain = team.robots[r].odometry;
    if (times.empty() || chain.poses.empty()) {
      *why_not = "robot '" + robots_[r].id + "' has no range in the window";
      return false;
    }
    const Pose2& p0 = chain.poses[0];
    if (std::abs(p0.x) + std::abs(p0.y) + std::abs(p0.theta) > 1e-12) {
      *why_not = "the window's first pose of robot '" + robots_[r].id +
                 "' is not the identity";
      return false;
    }
    const int j = FindTime(warm_.node_times[r], times[0]);
    if (j < 0) {
      *why_not = "robot '" + robots_[r].id +
                 "''s first node in the window is new (no warm start)";
      return false;
    }
    const Pose2 anchor = warm_.poses[r][j];
    const Pose2 anchor_inverse = anchor.Inverse();
    g[r] = warm_.frames[r].Compose(anchor);
    s.poses[r].resize(times.size());
    s.poses[r][0] = Pose2();
    for (size_t k = 1; k < times.size(); ++k) {
      const int old = FindTime(warm_.node_times[r], times[k]);
      if (old >= 0) {
        s.poses[r][k] = anchor_inverse.Compose(warm_.poses[r][old]);
      } else {
        s.poses[r][k] = s.poses[r][k - 1].Compose(
            Between(chain.poses[k - 1], chain.poses[k]));
      }
    }
  }
  const Pose2 g_ref_inverse = g[reference].Inverse();
  for (int r = 0; r < m; ++r) {
    s.frames[r] = r == reference ? Pose2() : g_ref_inverse.Compose(g[r]);
  }
  std::vector<bool> use(team.ranges.size(), true);
  for (size_t i = 0; i < team.ranges.size(); ++i) {
    const int a = std::min(team.ranges[i].robot_a, team.ranges[i].robot_b);
    const int b = std::max(team.ranges[i].robot_a, team.ranges[i].robot_b);
    for (const auto& p : warm_.dropped_pairs) {
      if (p.first == a && p.second == b) use[i] = false;
    }
  }
  // The biases (as EstimateTeam: one per pair, in (a, b) order, for pairs
  // with at least min_pair_ranges ranges in the window; here only those with
  // a range in the problem), started from the last answer's.
  struct BiasPair {
    int a, b;
    int ranges = 0, used = 0;
    double information = 0.0;  // sum of 1 / sigma^2 of its used ranges
    int bias = -1;             // index in s.biases
  };
  std::vector<BiasPair> bias_pairs;
  if (options_.estimate_range_bias) {
    std::map<std::pair<int, int>, int> pair_of;
    std::vector<int> range_pair(team.ranges.size());
    for (size_t i = 0; i < team.ranges.size(); ++i) {
      const int a = std::min(team.ranges[i].robot_a, team.ranges[i].robot_b);
      const int b = std::max(team.ranges[i].robot_a, team.ranges[i].robot_b);
      pair_of.emplace(std::make_pair(a, b), 0);
    }
    for (auto& [key, index] : pair_of) {
      index = static_cast<int>(bias_pairs.size());
      BiasPair p;
      p.a = key.first;
      p.b = key.second;
      bias_pairs.push_back(p);
    }
    for (size_t i = 0; i < team.ranges.size(); ++i) {
      const int a = std::min(team.ranges[i].robot_a, team.ranges[i].robot_b);
      const int b = std::max(team.ranges[i].robot_a, team.ranges[i].robot_b);
      range_pair[i] = pair_of[{a, b}];
      BiasPair& p = bias_pairs[range_pair[i]];
      ++p.ranges;
      if (use[i]) {
        ++p.used;
        p.information += 1.0 / (team.ranges[i].sigma * team.ranges[i].sigma);
      }
    }
    for (BiasPair& p : bias_pairs) {
      if (p.ranges < options_.stream.team.min_pair_ranges || p.used == 0) {
        continue;
      }
      p.bias = static_cast<int>(s.biases.size());
      const auto last = warm_.biases.find({p.a, p.b});
      s.biases.push_back(last != warm_.biases.end() ? last->second : 0.0);
    }
    s.bias_of_range.assign(team.ranges.size(), -1);
    for (size_t i = 0; i < team.ranges.size(); ++i) {
      s.bias_of_range[i] = bias_pairs[range_pair[i]].bias;
    }
  }
  const Status solved =
      internal::SolveWarm(team, reference, use, built.node_times,
                          options_.warm_iterations, options_.warm_tolerance, &s,
                          sqrt_information_ok ? &sqrt_information : nullptr);
  if (!solved.ok()) {
    *why_not = "status change: " + solved.message();
    return false;
  }
  if (!s.converged) {
    *why_not = "the warm path did not converge in " +
               std::to_string(options_.warm_iterations) + " iterations";
    return false;
  }
  // Misfit: the new ranges' whitened residuals at the warm optimum.
  const int first_new = num_window_ranges() - new_ranges;
  double statistic = 0.0;
  int used_new = 0;
  std::vector<double> sum_sq(m, 0.0);
  std::vector<int> count(m, 0);
  for (size_t i = 0; i < team.ranges.size(); ++i) {
    if (!use[i]) continue;
    const TeamRange& range = team.ranges[i];
    for (int r : {range.robot_a, range.robot_b}) {
      sum_sq[r] += range.range * range.range;
      ++count[r];
    }
    if (built.stream_range_index[i] < first_new) continue;
    const double res = internal::WarmRangeResidual(
        range, s.frames, s.poses,
        s.bias_of_range.empty() || s.bias_of_range[i] < 0
            ? 0.0
            : s.biases[s.bias_of_range[i]]);
    statistic += res * res;
    ++used_new;
  }
  result->refit_statistic = statistic;
  result->refit_bound =
      used_new > 0 ? ChiSquareQuantile(options_.refit_probability, used_new)
                   : 0.0;
  result->warm_iterations = s.iterations;
  if (used_new > 0 && statistic > result->refit_bound) {
    *why_not = "misfit: the " + std::to_string(used_new) +
               " new ranges' sum of squared whitened residuals " +
               Num(statistic) + " exceeds chi2^-1(" +
               Num(options_.refit_probability) + ", " +
               std::to_string(used_new) + ") = " + Num(result->refit_bound);
    return false;
  }
  // Status: the observability check of EstimateTeam on the warm covariance
  // (translation over the robot's RMS range, heading in radians).
  if (!s.has_covariance) {
    *why_not = "status change: no covariance on the warm path";
    return false;
  }
  for (int r = 0; r < m; ++r) {
    if (r == reference) continue;
    const double L = count[r] > 0 ? std::sqrt(sum_sq[r] / count[r]) : 1.0;
    Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
    d(0, 0) = d(1, 1) = 1.0 / L;
    const Eigen::Matrix3d c = s.frame_covariance.block<3, 3>(3 * r, 3 * r);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(d * c * d);
    const double widest = std::sqrt(std::max(0.0, eig.eigenvalues()(2)));
    if (!(widest <= options_.stream.team.max_standard_deviation)) {
      *why_not = "status change: robot '" + robots_[r].id +
                 "''s standard deviation " + Num(widest) +
                 " exceeds max_standard_deviation";
      return false;
    }
  }
  // The answer.
  result->path = OnlinePath::kWarm;
  result->t = window_.back().range.t;
  result->window_ranges = num_window_ranges();
  result->new_ranges = new_ranges;
  result->status = Status::Ok();
  result->anchor_times.resize(m);
  for (int r = 0; r < m; ++r) result->anchor_times[r] = built.node_times[r][0];
  TeamResult& out = result->team;
  out = last_.team;  // ids, reference, the last full solve's pairs
  out.status = Status::Ok();
  out.cost = s.cost;
  out.iterations = s.iterations;
  out.range_biases.clear();
  // As EstimateTeam reports them (team_estimator.h, TeamRangeBias), with its
  // separability test (internal::BiasMotionInflation) at the warm optimum.
  std::vector<double> motion;
  if (!s.biases.empty()) {
    internal::TeamState state;
    state.frames.resize(m);
    state.poses.resize(m);
    for (int r = 0; r < m; ++r) {
      state.frames[r] = {s.frames[r].x, s.frames[r].y, s.frames[r].theta};
      for (const Pose2& q : s.poses[r]) {
        state.poses[r].push_back({q.x, q.y, q.theta});
      }
    }
    state.biases = s.biases;
    internal::TeamJointSetup setup;
    setup.reference = reference;
    setup.active_robots.assign(m, true);  // each has a range in the window
    setup.active_ranges = use;
    setup.bias_of_range = s.bias_of_range;
    motion = internal::BiasMotionInflation(team, setup, state);
  }
  for (const BiasPair& p : bias_pairs) {
    if (p.information == 0.0) continue;
    TeamRangeBias b;
    b.robot_a = p.a;
    b.robot_b = p.b;
    b.known_geometry_sigma = 1.0 / std::sqrt(p.information);
    const std::string pair =
        "range bias of ('" + robots_[p.a].id + "', '" + robots_[p.b].id + "')";
    if (p.bias < 0) {
      b.value = 0.0;
      b.sigma = std::numeric_limits<double>::quiet_NaN();
      b.variance_inflation = std::numeric_limits<double>::quiet_NaN();
      b.observable = false;
      b.message = pair + ": not estimated (fewer than min_pair_ranges = " +
                  std::to_string(options_.stream.team.min_pair_ranges) +
                  " ranges); taken as 0";
    } else {
      const double variance = s.bias_variances[p.bias];
      const bool has_variance = std::isfinite(variance) && variance >= 0.0;
      b.value = s.biases[p.bias];
      b.sigma = has_variance ? std::sqrt(variance)
                             : std::numeric_limits<double>::quiet_NaN();
      b.variance_inflation = variance * p.information;
      b.motion_inflation = motion[p.bias];
      internal::JudgeBiasSeparability(
          pair, options_.stream.team.max_bias_variance_inflation, &b);
    }
    out.range_biases.push_back(b);
  }
  out.has_joint_covariance = true;
  out.joint_covariance = s.frame_covariance;
  for (int r = 0; r < m; ++r) {
    TeamRobotResult& robot = out.robots[r];
    robot.num_ranges = count[r];
    robot.poses = s.poses[r];
    if (r == reference) continue;  // ok, the identity, zero covariance
    robot.status = Status::Ok();
    robot.frame = s.frames[r];
    robot.lost_direction.setZero();
    robot.minima.clear();
    robot.has_covariance = true;
    robot.covariance = s.frame_covariance.block<3, 3>(3 * r, 3 * r);
    TeamMinimum best;
    best.frame = robot.frame;
    best.cost = s.cost;
    best.has_covariance = true;
    best.covariance = robot.covariance;
    robot.minima.push_back(best);
  }
  out.stages.clear();
  out.stages.push_back({"online_warm", s.cost, watch.Seconds()});
  warm_.node_times = built.node_times;
  warm_.poses = s.poses;
  warm_.frames = s.frames;
  for (const BiasPair& p : bias_pairs) {
    if (p.bias >= 0) warm_.biases[{p.a, p.b}] = s.biases[p.bias];
  }
  return true;
}

}  // namespace rangepose
