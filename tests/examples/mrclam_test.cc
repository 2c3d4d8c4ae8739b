// Tests of the MRCLAM reader (examples/common/mrclam.{h,cc}): malformed files
// give errors naming file and line, and on the real data the reader
// reproduces the scenario files' ground-truth ranges, computed here
// independently from the ground-truth files. The data are not in this
// repository: those tests skip unless the data directory (the environment
// variable RANGEPOSE_DATA_DIR, else ../shared/data/real beside the
// repository, the default location of a local copy) holds them.
#include "mrclam.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#ifndef RANGEPOSE_DEFAULT_DATA_DIR
#define RANGEPOSE_DEFAULT_DATA_DIR "../shared/data/real"
#endif

namespace rangepose {
namespace mrclam {
namespace {

std::string DataDir() {
  const char* env = std::getenv("RANGEPOSE_DATA_DIR");
  if (env != nullptr && env[0] != '\0') return env;
  return RANGEPOSE_DEFAULT_DATA_DIR;
}

bool Exists(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0;
}

class TempDir {
 public:
  TempDir() {
    char pattern[] = "/tmp/mrclam_test_XXXXXX";
    const char* dir = mkdtemp(pattern);
    path_ = dir != nullptr ? dir : "/tmp";
  }
  ~TempDir() {
    for (const std::string& f : files_) std::remove(f.c_str());
    rmdir(path_.c_str());
  }
  std::string Write(const std::string& name, const std::string& content) {
    const std::string file = path_ + "/" + name;
    std::ofstream(file) << content;
    files_.push_back(file);
    return file;
  }
  std::string WriteGzip(const std::string& name, const std::string& content,
                        size_t keep_bytes = std::string::npos) {
    const std::string file = path_ + "/" + name;
    const std::string tmp = file + ".full";
    gzFile gz = gzopen(tmp.c_str(), "wb");
    gzwrite(gz, content.data(), static_cast<unsigned>(content.size()));
    gzclose(gz);
    std::ifstream in(tmp, std::ios::binary);
    std::stringstream bytes;
    bytes << in.rdbuf();
    std::string data = bytes.str();
    if (keep_bytes < data.size()) data.resize(keep_bytes);
    std::ofstream(file, std::ios::binary) << data;
    std::remove(tmp.c_str());
    files_.push_back(file);
    return file;
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::vector<std::string> files_;
};

const char kHeader[] =
    "# UTIAS Multi-Robot Cooperative Localization and Mapping Dataset\n"
    "# Time [s]    forward velocity [m/s]    angular velocity[rad/s]\n";

TEST(MrclamReaderTest, ReadsPlainAndGzip) {
  TempDir dir;
  const std::string content = std::string(kHeader) +
                              "1248444187.156 \t  0.086 \t -0.398 \n"
                              "\n"
                              "1248444187.186 \t  0.090 \t -0.400 \n";
  for (const std::string& path :
       {dir.Write("Robot1_Odometry.dat", content),
        dir.WriteGzip("Robot2_Odometry.dat.gz", content)}) {
    std::vector<OdometrySample> samples;
    const Status s = ReadOdometry(path, &samples);
    ASSERT_TRUE(s.ok()) << s.ToString();
    ASSERT_EQ(samples.size(), 2u);
    EXPECT_DOUBLE_EQ(samples[1].time, 1248444187.186);
    EXPECT_DOUBLE_EQ(samples[1].v, 0.090);
    EXPECT_DOUBLE_EQ(samples[1].w, -0.400);
  }
  std::string found;
  ASSERT_TRUE(FindDataFile(dir.path(), "Robot2_Odometry.dat", &found).ok());
  EXPECT_EQ(found, dir.path() + "/Robot2_Odometry.dat.gz");
}

// The error must name the file and the (1-based) line.
void ExpectErrorAt(const Status& s, const std::string& file_and_line) {
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  EXPECT_NE(s.message().find(file_and_line), std::string::npos)
      << "message \"" << s.message() << "\" does not contain \""
      << file_and_line << "\"";
}

TEST(MrclamReaderTest, TruncatedLine) {
  TempDir dir;
  const std::string path = dir.Write(
      "odo.dat", std::string(kHeader) + "1.0 0.1 0.2\n2.0 0.1\n3.0 0.1 0.2\n");
  std::vector<OdometrySample> samples;
  ExpectErrorAt(ReadOdometry(path, &samples), path + ":4:");
}

TEST(MrclamReaderTest, NonNumericField) {
  TempDir dir;
  const std::string path =
      dir.Write("meas.dat", "# c\n1.0 14 3.2 0.1\n2.0 14 abc 0.1\n");
  std::vector<Observation> observations;
  const Status s = ReadMeasurements(path, &observations);
  ExpectErrorAt(s, path + ":3:");
  EXPECT_NE(s.message().find("abc"), std::string::npos);
}

TEST(MrclamReaderTest, NonFiniteAndExtraFields) {
  TempDir dir;
  const std::string nan_path = dir.Write("gt1.dat", "1.0 1 2 nan\n");
  std::vector<GroundTruthSample> gt;
  ExpectErrorAt(ReadGroundTruth(nan_path, &gt), nan_path + ":1:");
  const std::string extra_path = dir.Write("gt2.dat", "1.0 1 2 3\n2 1 2 3 4\n");
  ExpectErrorAt(ReadGroundTruth(extra_path, &gt), extra_path + ":2:");
}

TEST(MrclamReaderTest, TimeGoingBackwards) {
  TempDir dir;
  const std::string path = dir.Write("gt.dat", "2.0 1 2 3\n1.0 1 2 3\n");
  std::vector<GroundTruthSample> gt;
  ExpectErrorAt(ReadGroundTruth(path, &gt), path + ":2:");
}

TEST(MrclamReaderTest, EmptyAndCommentOnlyFiles) {
  TempDir dir;
  std::vector<OdometrySample> samples;
  const std::string empty = dir.Write("empty.dat", "");
  Status s = ReadOdometry(empty, &samples);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find(empty), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("no data"), std::string::npos) << s.message();
  const std::string comments = dir.Write("comments.dat", kHeader);
  s = ReadOdometry(comments, &samples);
  EXPECT_NE(s.message().find("no data"), std::string::npos) << s.message();
}

TEST(MrclamReaderTest, MissingFile) {
  TempDir dir;
  const std::string path = dir.path() + "/Robot9_Odometry.dat";
  std::vector<OdometrySample> samples;
  const Status s = ReadOdometry(path, &samples);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find(path), std::string::npos) << s.message();
  std::string found;
  EXPECT_FALSE(FindDataFile(dir.path(), "Robot9_Odometry.dat", &found).ok());
  Dataset dataset;
  const Status load = LoadDataset(dir.path(), {1}, &dataset);
  EXPECT_FALSE(load.ok());
  EXPECT_NE(load.message().find("Barcodes.dat"), std::string::npos);
}

TEST(MrclamReaderTest, TruncatedGzip) {
  TempDir dir;
  std::string content = kHeader;
  for (int i = 0; i < 2000; ++i) {
    content += std::to_string(1000.0 + 0.01 * i) + " 0.1 " +
               std::to_string(0.001 * (i % 97)) + "\n";
  }
  const std::string path = dir.WriteGzip("odo.dat.gz", content, 200);
  std::vector<OdometrySample> samples;
  const Status s = ReadOdometry(path, &samples);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find(path), std::string::npos) << s.message();
}

TEST(MrclamOdometryTest, IntegratesAStraightLineAndACircle) {
  // 1 m/s for 2 s then a quarter circle of radius 1 m (w = 1 rad/s).
  std::vector<OdometrySample> odo;
  for (int i = 0; i <= 400; ++i) {
    const double t = 0.01 * i;
    odo.push_back(OdometrySample{t, 1.0, t >= 2.0 ? 1.0 : 0.0});
  }
  OdometryNoiseModel model;
  model.lag = 0.0;
  std::vector<Pose2> poses;
  std::vector<Eigen::Matrix3d> covariances;
  const Status s = IntegrateOdometry(odo, 0.5, {0.5, 2.0, 2.0 + M_PI / 2},
                                     model, &poses, &covariances);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ASSERT_EQ(poses.size(), 3u);
  ASSERT_EQ(covariances.size(), 2u);
  EXPECT_NEAR(poses[0].x, 0.0, 1e-12);
  EXPECT_NEAR(poses[1].x, 1.5, 1e-9);
  EXPECT_NEAR(poses[1].y, 0.0, 1e-9);
  EXPECT_NEAR(poses[2].x, 2.5, 1e-6);
  EXPECT_NEAR(poses[2].y, 1.0, 1e-6);
  EXPECT_NEAR(poses[2].theta, M_PI / 2, 1e-6);
  // Straight 1.5 m: along-track variance 0.015, cross-track 0.00375 plus
  // what the heading noise adds.
  EXPECT_NEAR(covariances[0](0, 0), 0.015 + model.floor_variance, 1e-9);
  EXPECT_GT(covariances[0](1, 1), 0.0025 * 1.5);
  EXPECT_NEAR(covariances[0](2, 2), 0.01 * 1.5 + model.floor_variance, 1e-9);
  EXPECT_NEAR(covariances[1](2, 2),
              (0.025 + 0.01) * M_PI / 2 + model.floor_variance, 1e-6);
}

// --- Real data. ---

TEST(MrclamDataTest, ReproducesScenarioGroundTruthRanges) {
  const std::string data = DataDir();
  const std::string json = data + "/scenarios/scenarios.json";
  if (!Exists(json)) {
    GTEST_SKIP() << "MRCLAM data not found at " << data
                 << " (set RANGEPOSE_DATA_DIR to ../shared/data/real)";
  }
  std::vector<ScenarioInfo> scenarios;
  Status s = ReadScenarios(json, &scenarios);
  ASSERT_TRUE(s.ok()) << s.ToString();
  int checked = 0;
  for (const ScenarioInfo& info : scenarios) {
    if (!info.is_mrclam()) continue;
    SCOPED_TRACE(info.id);
    std::vector<ScenarioRow> rows;
    s = ReadScenarioCsv(data + "/" + info.file, &rows);
    ASSERT_TRUE(s.ok()) << s.ToString();
    const int a = std::atoi(info.robot_a.c_str());
    const int b = std::atoi(info.robot_b.c_str());
    const std::string dir = data + "/mrclam/" + info.dataset;
    Dataset dataset;
    s = LoadDataset(dir, {a, b}, &dataset);
    ASSERT_TRUE(s.ok()) << s.ToString();
    WindowOptions options;
    options.robot_a = a;
    options.robot_b = b;
    options.start = info.t0;
    options.duration = info.duration;
    Window window;
    s = BuildWindow(dataset, options, &window);
    ASSERT_TRUE(s.ok()) << s.ToString();
    ASSERT_EQ(window.times.size(), rows.size());
    EXPECT_EQ(static_cast<int>(rows.size()), info.num_measurements);

    // Independently of the reader: parse the two ground-truth files here
    // with plain gzip + sscanf, and interpolate linearly at the first
    // measurement's time.
    auto true_position = [&](int robot, double t, double* x, double* y) {
      const std::string path =
          dir + "/Robot" + std::to_string(robot) + "_Groundtruth.dat.gz";
      gzFile gz = gzopen(path.c_str(), "rb");
      ASSERT_NE(gz, nullptr) << path;
      char line[256];
      double t0 = 0, x0 = 0, y0 = 0, th = 0;
      bool have_previous = false, done = false;
      while (!done && gzgets(gz, line, sizeof(line)) != nullptr) {
        if (line[0] == '#') continue;
        double t1, x1, y1;
        if (std::sscanf(line, "%lf %lf %lf %lf", &t1, &x1, &y1, &th) != 4) {
          continue;
        }
        if (have_previous && t1 >= t) {
          const double f = (t - t0) / (t1 - t0);
          *x = x0 + f * (x1 - x0);
          *y = y0 + f * (y1 - y0);
          done = true;
        }
        t0 = t1;
        x0 = x1;
        y0 = y1;
        have_previous = true;
      }
      gzclose(gz);
      ASSERT_TRUE(done);
    };
    for (size_t k : {size_t{0}, rows.size() / 2}) {
      double xa, ya, xb, yb;
      true_position(a, rows[k].t_abs, &xa, &ya);
      true_position(b, rows[k].t_abs, &xb, &yb);
      const double independent = std::hypot(xa - xb, ya - yb);
      EXPECT_NEAR(independent, rows[k].true_range, 1e-3) << "row " << k;
      EXPECT_NEAR(window.true_ranges[k], independent, 1e-6) << "row " << k;
      EXPECT_NEAR(window.times[k], rows[k].t_abs, 1e-6);
      EXPECT_NEAR(window.raw_ranges[k], rows[k].range, 1e-9);
    }
    // The truth at the first measurement (frames there) equals the
    // scenario's truth (frames at t0) re-anchored with its own poses.
    const Pose2 expected = rows.front()
                               .a_true.Inverse()
                               .Compose(info.truth)
                               .Compose(rows.front().b_true);
    EXPECT_NEAR(window.truth.x, expected.x, 2e-3);
    EXPECT_NEAR(window.truth.y, expected.y, 2e-3);
    EXPECT_NEAR(WrapAngle(window.truth.theta - expected.theta), 0.0, 2e-3);
    // The dead-reckoned odometry is close to the scenario file's (which was
    // integrated independently, from the window start and without lag).
    const Pose2 a_file =
        rows.front().a_odometry.Inverse().Compose(rows.back().a_odometry);
    const Pose2& a_ours = window.problem.odometry->chains[0].poses.back();
    EXPECT_LT((a_file.translation() - a_ours.translation()).norm(), 0.2);
    ++checked;
  }
  EXPECT_EQ(checked, 5);
}

// The window now goes through the stream API (VelocityPoses ->
// BuildTeamProblem); the old dead reckoning, IntegrateOdometry, stays as
// the independent reference: the same poses, and increment covariances
// that differ only by the along/cross axes (chord vs body frame, a fraction
// of a degree at 100 Hz).
TEST(MrclamStreamWindowTest, MatchesIntegrateOdometry) {
  Dataset d;
  d.barcode_to_subject = {{11, 1}, {12, 2}};
  for (int robot = 1; robot <= 2; ++robot) {
    RobotData& r = d.robots[robot];
    for (int k = 0; k <= 2000; ++k) {  // 20 s at 100 Hz, one repeated time
      const double t = 1000.0 + 0.01 * k - (k == 700 ? 0.01 : 0.0);
      r.odometry.push_back({t, 0.3 + 0.1 * std::sin(0.3 * t + robot),
                            0.5 * std::cos(0.2 * t * robot)});
      r.ground_truth.push_back({t, Pose2{0.01 * k, robot * 1.0, 0.0}});
    }
    for (int k = 0; k < 60; ++k) {
      r.observations.push_back(
          {1002.0 + 0.25 * k + 0.003 * robot, robot == 1 ? 12 : 11, 2.0, 0.0});
    }
  }
  WindowOptions options;
  options.robot_a = 1;
  options.robot_b = 2;
  options.start = 1001.0;
  options.duration = 15.0;
  Window w;
  const Status s = BuildWindow(d, options, &w);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ASSERT_EQ(w.problem.measurements.size(), w.times.size());
  ASSERT_GT(w.times.size(), 100u);
  for (int r = 0; r < 2; ++r) {
    std::vector<Pose2> poses;
    std::vector<Eigen::Matrix3d> covariances;
    ASSERT_TRUE(IntegrateOdometry(d.robots[r + 1].odometry, w.t0, w.times,
                                  options.odometry, &poses, &covariances)
                    .ok());
    const OdometryChain& chain = w.problem.odometry->chains[r];
    ASSERT_EQ(chain.poses.size(), poses.size());
    for (size_t k = 0; k < poses.size(); ++k) {
      EXPECT_NEAR(chain.poses[k].x, poses[k].x, 1e-9) << k;
      EXPECT_NEAR(chain.poses[k].y, poses[k].y, 1e-9) << k;
      EXPECT_NEAR(chain.poses[k].theta, poses[k].theta, 1e-9) << k;
      if (k == 0) continue;
      const Eigen::Matrix3d& a = chain.increment_covariances[k - 1];
      const Eigen::Matrix3d& b = covariances[k - 1];
      for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(a(i, i) / b(i, i), 1.0, 0.02) << k << " " << i;
      }
    }
    const Eigen::Vector2d u =
        r == 0 ? w.problem.measurements[5].u : w.problem.measurements[5].v;
    EXPECT_NEAR((u - chain.poses[5].translation()).norm(), 0.0, 0.0);
  }
}

}  // namespace
}  // namespace mrclam
}  // namespace rangepose
