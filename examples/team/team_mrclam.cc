// examples/team: every robot's frame over windows of a pyfg team recording
// (UTIAS MRCLAM dataset 6 as a factor graph, 5 robots), against the truth of
// the file's vertex values, next to chaining the pairwise answers.
//
//   team_mrclam --input=DATA_DIR/pyfg/mrclam6.pyfg.gz [--window_seconds=60]
//               [--out_dir=DIR]
//
// Per window: the nodes whose timestamps fall in it (each robot's chain
// re-based at its first node there) and the ranges between them. Writes
// DIR/team_windows.md (one row per window and robot), DIR/team_summary.md
// (per robot), and for one window DIR/team_trajectories.dat and
// DIR/team_ellipses.dat for examples/team/plot_team.gp (window --plot_window).
// The docs/team.md table is team_summary.md.
#include <gflags/gflags.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <queue>
#include <string>
#include <vector>

#include "pyfg_io.h"
#include "rangepose/core/angle.h"
#include "rangepose/solvers/team_estimator.h"

DEFINE_string(input, "", "pyfg file (e.g. DATA_DIR/pyfg/mrclam6.pyfg.gz)");
DEFINE_double(window_seconds, 60.0, "window length, s");
DEFINE_string(out_dir, ".", "where the tables and plot data go");
DEFINE_int32(max_windows, 1000, "stop after this many windows");
DEFINE_int32(plot_window, 0, "the window written for the plot");
DEFINE_bool(write_windows, false,
            "also write each window as DIR/window_N.pyfg");

namespace {

using rangepose::Pose2;
using rangepose::cli::PyfgFile;

// The nodes with t in [t0, t1): each robot's chain re-based at its first
// node in the window; ranges between kept nodes.
PyfgFile Window(const PyfgFile& f, double t0, double t1) {
  PyfgFile w;
  const size_t m = f.problem.robots.size();
  std::vector<std::vector<int>> map(m);
  for (size_t r = 0; r < m; ++r) {
    rangepose::TeamRobot robot;
    robot.id = f.problem.robots[r].id;
    const rangepose::OdometryChain& chain = f.problem.robots[r].odometry;
    map[r].assign(chain.poses.size(), -1);
    w.times.emplace_back();
    w.node_indices.emplace_back();
    w.vertex_poses.emplace_back();
    int first = -1;
    for (size_t k = 0; k < chain.poses.size(); ++k) {
      const double t = f.times[r][k];
      if (t < t0 || t >= t1) continue;
      if (first < 0) first = static_cast<int>(k);
      map[r][k] = static_cast<int>(robot.odometry.poses.size());
      robot.odometry.poses.push_back(
          rangepose::Between(chain.poses[first], chain.poses[k]));
      if (static_cast<int>(k) > first) {
        robot.odometry.increment_covariances.push_back(
            chain.increment_covariances[k - 1]);
      }
      w.times.back().push_back(t);
      w.node_indices.back().push_back(f.node_indices[r][k]);
      w.vertex_poses.back().push_back(f.vertex_poses[r][k]);
    }
    w.problem.robots.push_back(robot);
  }
  for (const rangepose::TeamRange& g : f.problem.ranges) {
    const int a = map[g.robot_a][g.node_a], b = map[g.robot_b][g.node_b];
    if (a < 0 || b < 0) continue;
    rangepose::TeamRange h = g;
    h.node_a = a;
    h.node_b = b;
    w.problem.ranges.push_back(h);
  }
  return w;
}

// Chained pairwise answers: from the reference along a breadth-first tree
// of solved pairs, the pair with the most ranges first.
std::vector<int> ChainFrames(const rangepose::TeamResult& r, int m,
                             std::vector<Pose2>* frames) {
  frames->assign(m, Pose2());
  std::vector<int> depth(m, -1);
  depth[r.reference] = 0;
  std::queue<int> queue;
  queue.push(r.reference);
  std::vector<const rangepose::TeamPairResult*> pairs;
  for (const auto& p : r.pairs) {
    if (p.solved) pairs.push_back(&p);
  }
  std::stable_sort(pairs.begin(), pairs.end(), [](auto* x, auto* y) {
    return x->num_ranges > y->num_ranges;
  });
  while (!queue.empty()) {
    const int a = queue.front();
    queue.pop();
    for (const auto* p : pairs) {
      int b = -1;
      Pose2 rel;
      if (p->robot_a == a) {
        b = p->robot_b;
        rel = p->relative;
      } else if (p->robot_b == a) {
        b = p->robot_a;
        rel = p->relative.Inverse();
      }
      if (b < 0 || depth[b] >= 0) continue;
      depth[b] = depth[a] + 1;
      (*frames)[b] = (*frames)[a].Compose(rel);
      queue.push(b);
    }
  }
  return depth;
}

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  gflags::SetUsageMessage("team_mrclam --input=FILE.pyfg[.gz]");
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress, window by window
  if (FLAGS_input.empty()) {
    std::fprintf(stderr, "team_mrclam: give --input=FILE.pyfg[.gz]\n");
    return 2;
  }
  PyfgFile file;
  const rangepose::Status s =
      rangepose::cli::ReadPyfgFile(FLAGS_input, {}, &file);
  if (!s.ok()) {
    std::fprintf(stderr, "team_mrclam: %s\n", s.ToString().c_str());
    return 2;
  }
  double t_begin = INFINITY, t_end = -INFINITY;
  for (const auto& times : file.times) {
    if (times.empty()) continue;
    t_begin = std::min(t_begin, times.front());
    t_end = std::max(t_end, times.back());
  }
  const int m = static_cast<int>(file.problem.robots.size());
  std::ofstream rows(FLAGS_out_dir + "/team_windows.md");
  rows << "| window | robot | ranges | status | team error (m, deg) | "
          "team NEES | chained pairwise error (m, deg) | pairwise hops |\n"
          "|---|---|---|---|---|---|---|---|\n";
  struct Stats {
    std::vector<double> team_pos, team_deg, chain_pos, chain_deg, nees;
    int ok = 0, ambiguous = 0, unobservable = 0, inside = 0, chained = 0;
    // Over the robot-windows answered ok only.
    std::vector<double> ok_pos, ok_deg;
    int ok_inside = 0;
  };
  std::vector<Stats> stats(m);
  std::map<std::string, int> pair_statuses;  // two-robot answers by status
  // Why the two-robot answers are unobservable (from their messages).
  std::map<std::string, int> pair_reasons;
  // Chained pairwise vs team on the robot-windows where pairs answer.
  std::vector<double> both_chain_pos, both_chain_deg, both_team_pos,
      both_team_deg;
  int both_chain_inside = 0, both_team_inside = 0;
  int window = 0;
  for (double t0 = t_begin;
       t0 + 0.5 * FLAGS_window_seconds < t_end && window < FLAGS_max_windows;
       t0 += FLAGS_window_seconds, ++window) {
    const PyfgFile w = Window(file, t0, t0 + FLAGS_window_seconds);
    bool all_nodes = true;
    for (const auto& robot : w.problem.robots) {
      all_nodes = all_nodes && !robot.odometry.poses.empty();
    }
    if (!all_nodes) {
      std::printf("window %d: a robot has no nodes, skipped\n", window);
      continue;
    }
    if (FLAGS_write_windows) {
      rangepose::cli::WritePyfgFile(
          w, FLAGS_out_dir + "/window_" + std::to_string(window) + ".pyfg");
    }
    const rangepose::TeamResult r = rangepose::EstimateTeam(w.problem);
    if (r.robots.empty()) {
      std::printf("window %d: %s\n", window, r.status.ToString().c_str());
      continue;
    }
    for (const auto& p : r.pairs) {
      if (p.pairwise_ran) {
        ++pair_statuses[rangepose::StatusCodeName(p.pairwise_status.code())];
        if (p.pairwise_status.code() == rangepose::StatusCode::kUnobservable) {
          const std::string& msg = p.pairwise_status.message();
          const char* reason = "other";
          // The input check's message (the diagnosis' own advice also
          // mentions "rigid formation").
          if (msg.find("moved in rigid formation (u_i") != std::string::npos) {
            reason = "rigid formation";
          } else if (msg.find("max_standard_deviation") != std::string::npos) {
            reason = msg.find("the rotation") != std::string::npos
                         ? "heading sd above max_standard_deviation"
                     : msg.find("the translation") != std::string::npos
                         ? "translation sd above max_standard_deviation"
                         : "combined sd above max_standard_deviation";
          } else if (msg.find("distinct pairs of places") !=
                     std::string::npos) {
            reason = "fewer than 3 distinct places";
          } else if (msg.find("undetermined") != std::string::npos) {
            reason = "rank deficient";
          }
          ++pair_reasons[reason];
        }
      } else if (p.num_ranges > 0) {
        ++pair_reasons["fewer than min_pair_ranges ranges (not run)"];
      }
    }
    const std::vector<Pose2> truth = rangepose::cli::FramesFromVertices(w, 0);
    std::vector<Pose2> chain;
    const std::vector<int> hops = ChainFrames(r, m, &chain);
    double seconds = 0.0;
    for (const auto& st : r.stages) seconds += st.seconds;
    std::printf("window %d [%.0f s, %.0f s): %zu ranges, %s, %.2f s\n", window,
                t0 - t_begin, t0 - t_begin + FLAGS_window_seconds,
                w.problem.ranges.size(), r.status.ToString().c_str(), seconds);
    for (int k = 1; k < m; ++k) {
      const rangepose::TeamRobotResult& robot = r.robots[k];
      Stats& st = stats[k];
      char cell[512];
      std::string team = "-", nees = "-", chained = "-";
      if (robot.status.ok()) ++st.ok;
      if (robot.status.code() == rangepose::StatusCode::kAmbiguous) {
        ++st.ambiguous;
      }
      if (robot.status.code() == rangepose::StatusCode::kUnobservable) {
        ++st.unobservable;
      }
      if (!robot.minima.empty()) {
        const Eigen::Vector3d d(
            robot.frame.x - truth[k].x, robot.frame.y - truth[k].y,
            rangepose::WrapAngle(robot.frame.theta - truth[k].theta));
        st.team_pos.push_back(d.head<2>().norm());
        st.team_deg.push_back(std::abs(d(2)) * 180.0 / M_PI);
        std::snprintf(cell, sizeof(cell), "%.3f, %.2f", st.team_pos.back(),
                      st.team_deg.back());
        team = cell;
        if (robot.has_covariance) {
          const double e = d.dot(robot.covariance.ldlt().solve(d));
          st.nees.push_back(e);
          st.inside += e < 14.16;
          std::snprintf(cell, sizeof(cell), "%.2f", e);
          nees = cell;
          if (robot.status.ok()) st.ok_inside += e < 14.16;
        }
        if (robot.status.ok()) {
          st.ok_pos.push_back(st.team_pos.back());
          st.ok_deg.push_back(st.team_deg.back());
        }
      }
      if (hops[k] > 0 && !robot.minima.empty()) {
        // Where pairs answer: chained pairs against the team estimate;
        // "inside" uses the team's covariance for both (chained pairs have
        // no covariance of their own).
        const double dp =
            std::hypot(chain[k].x - truth[k].x, chain[k].y - truth[k].y);
        both_chain_pos.push_back(dp);
        both_chain_deg.push_back(
            std::abs(rangepose::WrapAngle(chain[k].theta - truth[k].theta)) *
            180.0 / M_PI);
        both_team_pos.push_back(st.team_pos.back());
        both_team_deg.push_back(st.team_deg.back());
        if (robot.has_covariance) {
          const Eigen::Vector3d dc(
              chain[k].x - truth[k].x, chain[k].y - truth[k].y,
              rangepose::WrapAngle(chain[k].theta - truth[k].theta));
          both_chain_inside +=
              dc.dot(robot.covariance.ldlt().solve(dc)) < 14.16;
          both_team_inside += st.nees.empty() ? 0 : st.nees.back() < 14.16;
        }
      }
      if (hops[k] > 0) {
        const double dp =
            std::hypot(chain[k].x - truth[k].x, chain[k].y - truth[k].y);
        const double dd =
            std::abs(rangepose::WrapAngle(chain[k].theta - truth[k].theta)) *
            180.0 / M_PI;
        st.chain_pos.push_back(dp);
        st.chain_deg.push_back(dd);
        ++st.chained;
        std::snprintf(cell, sizeof(cell), "%.3f, %.2f", dp, dd);
        chained = cell;
      }
      rows << "| " << window << " | " << robot.id << " | " << robot.num_ranges
           << " | " << rangepose::StatusCodeName(robot.status.code()) << " | "
           << team << " | " << nees << " | " << chained << " | "
           << (hops[k] > 0 ? std::to_string(hops[k]) : "-") << " |\n";
    }
    if (window == FLAGS_plot_window) {
      // Trajectories in the reference frame: estimate and truth; 3-sigma
      // ellipses of each frame's origin.
      std::ofstream traj(FLAGS_out_dir + "/team_trajectories.dat");
      std::ofstream ell(FLAGS_out_dir + "/team_ellipses.dat");
      const Pose2 ref_inverse = w.vertex_poses[0][0].Inverse();
      for (int k = 0; k < m; ++k) {
        const rangepose::TeamRobotResult& robot = r.robots[k];
        traj << "# robot " << robot.id << "\n";
        for (size_t n = 0; n < w.vertex_poses[k].size(); ++n) {
          const Pose2 t = ref_inverse.Compose(w.vertex_poses[k][n]);
          if (!robot.poses.empty()) {
            const Pose2 e = robot.frame.Compose(robot.poses[n]);
            traj << e.x << " " << e.y << " " << t.x << " " << t.y << "\n";
          }
        }
        traj << "\n\n";
        ell << "# robot " << robot.id << "\n";
        if (k == 0 || !robot.has_covariance) {
          ell << "0 0\n";  // keeps one data block per robot
        } else {
          Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(
              robot.covariance.topLeftCorner<2, 2>());
          for (int a = 0; a <= 72; ++a) {
            const double phi = 2.0 * M_PI * a / 72.0;
            const Eigen::Vector2d p =
                Eigen::Vector2d(robot.frame.x, robot.frame.y) +
                3.0 * eig.eigenvectors() *
                    Eigen::Vector2d(
                        std::sqrt(std::max(0.0, eig.eigenvalues()(0))) *
                            std::cos(phi),
                        std::sqrt(std::max(0.0, eig.eigenvalues()(1))) *
                            std::sin(phi));
            ell << p.x() << " " << p.y() << "\n";
          }
        }
        ell << "\n\n";
      }
    }
  }
  std::ofstream summary(FLAGS_out_dir + "/team_summary.md");
  summary << "| robot | windows ok / ambiguous / unobservable | median team "
             "error (m, deg) | truth inside 3 sigma | median NEES | median "
             "chained pairwise error (m, deg) |\n|---|---|---|---|---|---|\n";
  for (int k = 1; k < m; ++k) {
    const Stats& st = stats[k];
    char line[512];
    std::snprintf(line, sizeof(line),
                  "| %s | %d / %d / %d | %.3f, %.2f | %d of %zu | %.2f | %.3f, "
                  "%.2f (%d windows) |\n",
                  file.problem.robots[k].id.c_str(), st.ok, st.ambiguous,
                  st.unobservable, Median(st.team_pos), Median(st.team_deg),
                  st.inside, st.nees.size(), Median(st.nees),
                  Median(st.chain_pos), Median(st.chain_deg), st.chained);
    summary << line;
  }
  summary << "\nOnly the robot-windows answered ok:\n\n| robot | ok | median "
             "error (m, deg) | truth inside 3 sigma |\n|---|---|---|---|\n";
  for (int k = 1; k < m; ++k) {
    const Stats& st = stats[k];
    char line[256];
    std::snprintf(line, sizeof(line), "| %s | %d | %.3f, %.2f | %d of %d |\n",
                  file.problem.robots[k].id.c_str(), st.ok, Median(st.ok_pos),
                  Median(st.ok_deg), st.ok_inside, st.ok);
    summary << line;
  }
  summary << "\nTwo-robot answers of the pairs with enough ranges:";
  for (const auto& [name, count] : pair_statuses) {
    summary << " " << count << " " << name << ";";
  }
  summary << "\n\nWhy pairs give no answer (pair-windows):";
  for (const auto& [name, count] : pair_reasons) {
    summary << " " << count << " " << name << ";";
  }
  {
    char line[512];
    std::snprintf(line, sizeof(line),
                  "\n\nRobot-windows where chained pairs answer: %zu; "
                  "median error chained pairs %.3f m, %.2f deg, team %.3f m, "
                  "%.2f deg; truth inside the team's 3-sigma region: chained "
                  "%d, team %d\n",
                  both_chain_pos.size(), Median(both_chain_pos),
                  Median(both_chain_deg), Median(both_team_pos),
                  Median(both_team_deg), both_chain_inside, both_team_inside);
    summary << line;
  }
  summary.close();
  std::printf("wrote %s/team_windows.md and team_summary.md\n",
              FLAGS_out_dir.c_str());
  return 0;
}
