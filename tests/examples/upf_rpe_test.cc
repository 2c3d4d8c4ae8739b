// Tests of the UPF_RPE reader (examples/common/upf_rpe.{h,cc}): columns are
// found by name, malformed files give errors naming file, line and column,
// and on the real data the reader reproduces a Vicon-derived range computed
// here independently and the scenario file's truth. The data are not in this
// repository: those tests skip unless the data directory (the environment
// variable RANGEPOSE_DATA_DIR, else ../shared/data/real beside the
// repository, the default location of a local copy) holds upf_rpe/.
#include "upf_rpe.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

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
namespace upf_rpe {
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
    char pattern[] = "/tmp/upf_rpe_test_XXXXXX";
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

 private:
  std::string path_;
  std::vector<std::string> files_;
};

// A small file with the columns in another order than the real files, an
// extra column and the twist columns left out.
const char kHeader[] =
    "extra,tb3_vicon_yaw,t_s,tb2_vio_x,tb2_vio_y,tb2_vio_yaw,tb2_vio_valid,"
    "tb2_vicon_x,tb2_vicon_y,tb2_vicon_yaw,uwb_range_m,tb3_vio_x,tb3_vio_y,"
    "tb3_vio_yaw,tb3_vio_valid,tb3_vicon_x,tb3_vicon_y\n";

std::string GoodRow(double t, double range, int valid3 = 1) {
  std::ostringstream s;
  // extra, tb3_vicon_yaw, t_s, tb2 vio x y yaw valid, tb2 vicon x y yaw,
  // range, tb3 vio x y yaw valid, tb3 vicon x y
  s << "text," << 0.3 << "," << t << ",1.5,-2,0.25,1,3,4,-0.5," << range
    << ",0.1,0.2,0.7," << valid3 << ",6,8\n";
  return s.str();
}

TEST(UpfRpeReaderTest, FindsColumnsByName) {
  TempDir dir;
  const std::string path =
      dir.Write("ok.csv", std::string(kHeader) + GoodRow(100.0, 5.0) +
                              GoodRow(100.1, 5.5, 0) + "\n");
  Recording rec;
  const Status s = ReadCsv(path, &rec);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ASSERT_EQ(rec.rows.size(), 2u);
  const Row& r = rec.rows[0];
  EXPECT_EQ(r.line, 2);
  EXPECT_DOUBLE_EQ(r.time, 100.0);
  EXPECT_DOUBLE_EQ(r.range, 5.0);
  EXPECT_DOUBLE_EQ(r.robots[0].vio.x, 1.5);
  EXPECT_DOUBLE_EQ(r.robots[0].vio.y, -2.0);
  EXPECT_DOUBLE_EQ(r.robots[0].vio.theta, 0.25);
  EXPECT_TRUE(r.robots[0].vio_valid);
  EXPECT_DOUBLE_EQ(r.robots[0].vicon.x, 3.0);
  EXPECT_DOUBLE_EQ(r.robots[0].vicon.y, 4.0);
  EXPECT_DOUBLE_EQ(r.robots[0].vicon.theta, -0.5);
  EXPECT_DOUBLE_EQ(r.robots[1].vio.x, 0.1);
  EXPECT_DOUBLE_EQ(r.robots[1].vio.theta, 0.7);
  EXPECT_DOUBLE_EQ(r.robots[1].vicon.x, 6.0);
  EXPECT_DOUBLE_EQ(r.robots[1].vicon.y, 8.0);
  EXPECT_DOUBLE_EQ(r.robots[1].vicon.theta, 0.3);
  EXPECT_TRUE(r.robots[1].vio_valid);
  EXPECT_FALSE(rec.rows[1].robots[1].vio_valid);
}

// Replaces field `column` (0-based) of the second data row.
std::string WithCell(int column, const std::string& value) {
  std::string row = GoodRow(100.1, 5.5);
  std::vector<std::string> fields;
  std::stringstream stream(row.substr(0, row.size() - 1));
  std::string f;
  while (std::getline(stream, f, ',')) fields.push_back(f);
  fields[column] = value;
  std::string out;
  for (size_t i = 0; i < fields.size(); ++i) {
    out += (i ? "," : "") + fields[i];
  }
  return std::string(kHeader) + GoodRow(100.0, 5.0) + out + "\n";
}

TEST(UpfRpeReaderTest, MalformedCellsNameFileLineAndColumn) {
  TempDir dir;
  struct Case {
    int column;  // 0-based
    std::string value;
    std::string expected;  // in the message
  };
  const std::vector<Case> cases = {
      {10, "nan", ":3:11 (uwb_range_m): \"nan\" is not a finite number"},
      {10, "", ":3:11 (uwb_range_m): empty cell"},
      {3, "1.2x", ":3:4 (tb2_vio_x): \"1.2x\" is not a number"},
      {7, "inf", ":3:8 (tb2_vicon_x): \"inf\" is not a finite number"},
      {6, "2", ":3:7 (tb2_vio_valid): validity flag must be 0 or 1"},
      {2, "99", ":3:3 (t_s): time 99 is not after"},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    const std::string path =
        dir.Write("bad" + std::to_string(i) + ".csv",
                  WithCell(cases[i].column, cases[i].value));
    Recording rec;
    const Status s = ReadCsv(path, &rec);
    EXPECT_FALSE(s.ok()) << cases[i].value;
    EXPECT_NE(s.message().find(path + cases[i].expected), std::string::npos)
        << s.message();
  }
  // The extra (unread) column may hold anything.
  Recording rec;
  EXPECT_TRUE(ReadCsv(dir.Write("extra.csv", WithCell(0, "nan")), &rec).ok());
}

TEST(UpfRpeReaderTest, MalformedFiles) {
  TempDir dir;
  Recording rec;
  const std::string missing = dir.Write("x", "") + "_missing.csv";
  Status s = ReadCsv(missing, &rec);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find(missing + ": cannot open"), std::string::npos)
      << s.message();

  const std::string empty = dir.Write("empty.csv", "");
  s = ReadCsv(empty, &rec);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find(empty), std::string::npos) << s.message();

  const std::string header_only = dir.Write("header.csv", kHeader);
  s = ReadCsv(header_only, &rec);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find(header_only + ":1: no data rows"),
            std::string::npos)
      << s.message();

  std::string no_range = kHeader;
  no_range.replace(no_range.find("uwb_range_m"), 11, "uwb_range");
  const std::string missing_column =
      dir.Write("column.csv", no_range + GoodRow(1, 2));
  s = ReadCsv(missing_column, &rec);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find(missing_column +
                             ":1: header has no column \"uwb_range_m\""),
            std::string::npos)
      << s.message();

  std::string short_row = GoodRow(100.1, 5.5);
  short_row = short_row.substr(0, short_row.rfind(',')) + "\n";
  const std::string truncated = dir.Write(
      "short.csv", std::string(kHeader) + GoodRow(100.0, 5.0) + short_row);
  s = ReadCsv(truncated, &rec);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find(truncated + ":3: expected 17 fields"),
            std::string::npos)
      << s.message();
  // A trailing comma is one field too many.
  std::string long_row = GoodRow(100.1, 5.5);
  long_row.insert(long_row.size() - 1, ",");
  const std::string too_long = dir.Write(
      "long.csv", std::string(kHeader) + GoodRow(100.0, 5.0) + long_row);
  s = ReadCsv(too_long, &rec);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(
      s.message().find(too_long +
                       ":3: expected 17 fields (as in the header), found 18"),
      std::string::npos)
      << s.message();
}

TEST(UpfRpeWindowTest, ReanchorsAndRejectsInvalidVio) {
  TempDir dir;
  // 21 rows at 10 Hz; A drives along its heading, B turns in place.
  std::string content =
      "t_s,uwb_range_m,tb2_vio_x,tb2_vio_y,tb2_vio_yaw,tb2_vio_valid,"
      "tb2_vicon_x,tb2_vicon_y,tb2_vicon_yaw,tb3_vio_x,tb3_vio_y,tb3_vio_yaw,"
      "tb3_vio_valid,tb3_vicon_x,tb3_vicon_y,tb3_vicon_yaw\n";
  for (int i = 0; i <= 20; ++i) {
    const double s = 0.1 * i;
    std::ostringstream row;
    row.precision(17);
    row << 50 + 0.1 * i << "," << 3.0 << "," << 1 + s * std::cos(0.5) << ","
        << 2 + s * std::sin(0.5) << ",0.5,1," << s << ",0,0," << 4 << "," << 5
        << "," << 0.1 * s << "," << (i == 15 ? 0 : 1) << ",0,3,"
        << 1.0 + 0.1 * s << "\n";
    content += row.str();
  }
  const std::string path = dir.Write("w.csv", content);
  Recording rec;
  ASSERT_TRUE(ReadCsv(path, &rec).ok());
  WindowOptions o;
  o.start = 0.0;
  o.duration = 1.0;
  o.stride = 5;
  Window w;
  Status s = BuildWindow(rec, o, &w);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ASSERT_EQ(w.times.size(), 3u);  // rows 0, 5, 10
  EXPECT_NEAR(w.problem.measurements[2].u.x(), 1.0, 1e-9);
  EXPECT_NEAR(w.problem.measurements[2].u.y(), 0.0, 1e-9);
  EXPECT_NEAR(w.problem.odometry->chains[1].poses[2].theta, 0.1, 1e-9);
  EXPECT_NEAR(w.problem.odometry->chains[1].poses[2].x, 0.0, 1e-9);
  EXPECT_EQ(w.problem.odometry->chains[0].increment_covariances.size(), 2u);
  // Truth: A at the origin with heading 0, B at (0, 3) with heading 1.
  EXPECT_NEAR(w.truth.x, 0.0, 1e-12);
  EXPECT_NEAR(w.truth.y, 3.0, 1e-12);
  EXPECT_NEAR(w.truth.theta, 1.0, 1e-12);
  EXPECT_NEAR(w.true_ranges[0], 3.0, 1e-12);
  // The invalid row 15 lies between measurement rows 10 and 20.
  o.start = 0.0;
  o.duration = 2.0;
  o.stride = 10;
  s = BuildWindow(rec, o, &w);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.message().rfind("invalid VIO: tb3 at " + path + ":17", 0), 0u)
      << s.message();
  o.start = 5.0;
  EXPECT_FALSE(BuildWindow(rec, o, &w).ok());  // past the end
}

// --- The real data. ---

// Reads the real file independently: the header's column indices, then the
// fields of data row `row` (0-based).
bool ReadFieldsIndependently(const std::string& path, int row,
                             std::vector<std::string>* header,
                             std::vector<std::string>* fields) {
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) return false;
  auto split = [](const std::string& l) {
    std::vector<std::string> out;
    std::stringstream s(l);
    std::string f;
    while (std::getline(s, f, ',')) out.push_back(f);
    return out;
  };
  *header = split(line);
  for (int i = 0; i <= row; ++i) {
    if (!std::getline(in, line)) return false;
  }
  *fields = split(line);
  return true;
}

double Field(const std::vector<std::string>& header,
             const std::vector<std::string>& fields, const std::string& name) {
  for (size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return std::stod(fields[i]);
  }
  ADD_FAILURE() << "no column " << name;
  return std::nan("");
}

TEST(UpfRpeRealDataTest, ReproducesViconRangeAndScenarioTruth) {
  const std::string path = DataDir() + "/upf_rpe/exp4_los_10hz.csv";
  if (!Exists(path)) {
    GTEST_SKIP() << path
                 << " not found (set RANGEPOSE_DATA_DIR to the directory "
                    "holding upf_rpe/)";
  }
  Recording rec;
  const Status s = ReadCsv(path, &rec);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ASSERT_EQ(rec.rows.size(), 2200u);
  // Row 1450 (145 s): the first row of the upf_exp4_30s_1hz scenario.
  const int row = 1450;
  std::vector<std::string> header, fields;
  ASSERT_TRUE(ReadFieldsIndependently(path, row, &header, &fields));
  const double dx = Field(header, fields, "tb2_vicon_x") -
                    Field(header, fields, "tb3_vicon_x");
  const double dy = Field(header, fields, "tb2_vicon_y") -
                    Field(header, fields, "tb3_vicon_y");
  const double vicon_range = std::hypot(dx, dy);
  // The scenario file's range_gt_m at its first row (t_abs 1696524011.089).
  EXPECT_NEAR(vicon_range, 4.405117, 1e-5);
  EXPECT_NEAR(rec.rows[row].time, Field(header, fields, "t_s"), 1e-6);
  EXPECT_NEAR(rec.rows[row].time, 1696524011.089, 1e-3);

  WindowOptions o;
  o.start = 145.0;
  o.duration = 30.0;
  Window w;
  const Status b = BuildWindow(rec, o, &w);
  ASSERT_TRUE(b.ok()) << b.ToString();
  EXPECT_EQ(w.times.size(), 31u);  // as in scenarios.json
  EXPECT_EQ(w.rows.front(), row);
  EXPECT_NEAR(w.true_ranges.front(), vicon_range, 1e-9);
  EXPECT_NEAR(w.raw_ranges.front(), Field(header, fields, "uwb_range_m"),
              1e-12);
  // scenarios.json: T_oA_oB_gt of upf_exp4_30s_1hz.
  EXPECT_NEAR(w.truth.x, 1.043357, 1e-4);
  EXPECT_NEAR(w.truth.y, 4.279774, 1e-4);
  EXPECT_NEAR(WrapAngle(w.truth.theta - (-2.31236)), 0.0, 1e-4);
  // Every row's Vicon range is consistent with the truth and the Vicon
  // poses in the odometry frames.
  for (size_t k = 0; k < w.times.size(); ++k) {
    const Eigen::Vector2d pb =
        w.truth.Transform(w.robot_b_true_poses[k].translation());
    EXPECT_NEAR((pb - w.robot_a_true_poses[k].translation()).norm(),
                w.true_ranges[k], 1e-9);
  }
}

TEST(UpfRpeRealDataTest, RejectsTheKnownInvalidVioStretch) {
  const std::string path = DataDir() + "/upf_rpe/exp1_los_10hz.csv";
  if (!Exists(path)) {
    GTEST_SKIP() << path << " not found (set RANGEPOSE_DATA_DIR)";
  }
  Recording rec;
  ASSERT_TRUE(ReadCsv(path, &rec).ok());
  // The README: exp1 tb3 VIO is invalid for samples 1548-1677.
  EXPECT_FALSE(rec.rows[1548].robots[1].vio_valid);
  EXPECT_FALSE(rec.rows[1677].robots[1].vio_valid);
  EXPECT_TRUE(rec.rows[1547].robots[1].vio_valid);
  EXPECT_TRUE(rec.rows[1678].robots[1].vio_valid);
  WindowOptions o;
  o.start = 150.0;
  o.duration = 30.0;
  Window w;
  const Status s = BuildWindow(rec, o, &w);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.message().rfind("invalid VIO: tb3", 0), 0u) << s.message();
  o.start = 90.0;
  EXPECT_TRUE(BuildWindow(rec, o, &w).ok());
}

}  // namespace
}  // namespace upf_rpe
}  // namespace rangepose
