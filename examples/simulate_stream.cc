// examples/simulate_stream: writes a simulated sensor log
// (testing/stream_simulation.h) as a stream document for
// `rangepose --input=FILE` (docs/streams.md), and the true frames to stderr.
// The bundled examples/data/stream_three_robots.json is
//   build/bin/simulate_stream --seed=16 --robots=3 --duration=8
//       --output=examples/data/stream_three_robots.json
#include <gflags/gflags.h>

#include <cstdio>
#include <fstream>
#include <random>

#include "example_flags.h"
#include "rangepose/testing/stream_simulation.h"
#include "stream_io.h"

DEFINE_int32(seed, 16, "random seed");
DEFINE_int32(robots, 3, "number of robots (2..26)");
DEFINE_double(duration, 8.0, "seconds of odometry per robot");
DEFINE_double(odometry_rate, 50.0, "odometry rate, Hz");
DEFINE_double(range_rate, 10.0, "range rate, Hz");
DEFINE_double(range_sigma, 0.05, "range noise standard deviation, m");
DEFINE_double(antenna_offset, 0.0,
              "every robot has one antenna \"tag\" this far ahead, m");
DEFINE_double(range_bias, 0.0, "every pair's range bias, m");
DEFINE_string(output, "-", "output file, - for stdout");

namespace {
const char kUsage[] = "writes a simulated stream document";
}

int main(int argc, char** argv) {
  bool help = false;
  if (!rangepose::examples::ParseFlags(argc, argv, __FILE__, &help)) return 2;
  if (help) {
    rangepose::examples::PrintHelp("simulate_stream", kUsage, __FILE__);
    return 0;
  }
  rangepose::sim::StreamSimulationOptions options;
  options.num_robots = FLAGS_robots;
  options.duration = FLAGS_duration;
  options.odometry_rate = FLAGS_odometry_rate;
  options.range_rate = FLAGS_range_rate;
  options.range_sigma = FLAGS_range_sigma;
  options.range_bias = FLAGS_range_bias;
  if (FLAGS_antenna_offset != 0.0) {
    options.antennas.assign(
        FLAGS_robots, {{"tag", Eigen::Vector2d(FLAGS_antenna_offset, 0.0)}});
  }
  std::mt19937_64 rng(FLAGS_seed);
  rangepose::sim::StreamSimulation sim;
  const rangepose::Status s = SimulateStream(options, &rng, &sim);
  if (!s.ok()) {
    std::fprintf(stderr, "simulate_stream: %s\n", s.ToString().c_str());
    return 2;
  }
  const std::string text =
      rangepose::cli::StreamDocumentJson(sim.problem, nullptr, 6);
  if (FLAGS_output == "-") {
    std::fwrite(text.data(), 1, text.size(), stdout);
  } else {
    std::ofstream out(FLAGS_output, std::ios::binary);
    out << text;
    if (!out) {
      std::fprintf(stderr, "simulate_stream: cannot write %s\n",
                   FLAGS_output.c_str());
      return 1;
    }
  }
  for (int r = 1; r < FLAGS_robots; ++r) {
    const rangepose::Pose2 f = sim.TrueFrame(0, r);
    std::fprintf(stderr, "true frame of %s in %s: x %.4f y %.4f theta %.4f\n",
                 sim.problem.robots[r].id.c_str(),
                 sim.problem.robots[0].id.c_str(), f.x, f.y, f.theta);
  }
  return 0;
}
