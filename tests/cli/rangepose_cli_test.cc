// Runs the built `rangepose` executable and checks exit codes and output:
// the default Ceres pipeline (stages, covariance, observability) against
// independent computations of the WLS cost (5) and its Gauss-Newton
// covariance, and --refine=none (the SD-WLS answer alone).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "json_io.h"
#include "rangepose/core/types.h"
#include "rangepose/globalinit/squared_distance_model.h"

namespace rangepose {
namespace cli {
namespace {

using nlohmann::json;

const std::string kCli = RANGEPOSE_CLI_PATH;
const std::string kExamples = RANGEPOSE_EXAMPLES_DIR;

// Truth and SD-WLS (13) global minima of the bundled examples, computed by
// examples/data/generate_two_robots.py (multi-start Gauss-Newton in python,
// independent of the C++ solver); see examples/data/README.md.
const Pose2 kTruth{1.2, -0.9, 2.1};
const Pose2 kSdWlsTwoRobots{1.2689425938492067, -0.91384301513798227,
                            2.0928949353373536};
const double kSdWlsTwoRobotsCost = 1.6408417608661243;
const Pose2 kSdWlsCorrelated{1.1605948357014866, -0.88339301451309404,
                             2.1092949601363462};
const double kSdWlsCorrelatedCost = 1.6165455834180071;

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string Quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

struct RunResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = ::testing::TempDir() + "rangepose_cli_XXXXXX";
    std::vector<char> buf(tmpl.begin(), tmpl.end());
    buf.push_back('\0');
    ASSERT_NE(mkdtemp(buf.data()), nullptr);
    dir_ = buf.data();
  }
  void TearDown() override { std::system(("rm -rf " + Quote(dir_)).c_str()); }

  std::string Path(const std::string& name) const { return dir_ + "/" + name; }

  std::string Temp(const std::string& name, const std::string& text) const {
    WriteFile(Path(name), text);
    return Path(name);
  }

  // Runs the CLI with `args` (already shell-quoted as needed) and optional
  // standard input from a file.
  RunResult Run(const std::string& args,
                const std::string& stdin_path = "") const {
    const std::string out = Path("stdout.txt"), err = Path("stderr.txt");
    std::string cmd =
        Quote(kCli) + " " + args + " >" + Quote(out) + " 2>" + Quote(err);
    if (!stdin_path.empty()) cmd += " <" + Quote(stdin_path);
    const int status = std::system(cmd.c_str());
    RunResult r;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = ReadFile(out);
    r.err = ReadFile(err);
    return r;
  }

  // Expects exit code `code` and a status document with a message that is
  // also on stderr.
  json ExpectStatus(const RunResult& r, int code, const std::string& status,
                    const std::string& message_part = "") const {
    EXPECT_EQ(r.exit_code, code) << r.out << r.err;
    json doc = json::parse(r.out, nullptr, false);
    EXPECT_FALSE(doc.is_discarded()) << "not JSON: " << r.out;
    if (doc.is_discarded()) return doc;
    EXPECT_EQ(doc.value("status", ""), status) << r.out;
    const std::string message = doc.value("message", "");
    EXPECT_FALSE(message.empty()) << r.out;
    EXPECT_NE(r.err.find(message), std::string::npos)
        << "stderr: " << r.err << "\nmessage: " << message;
    if (!message_part.empty()) {
      EXPECT_NE(message.find(message_part), std::string::npos) << message;
    }
    return doc;
  }

  std::string dir_;
};

void ExpectPoseNear(const json& pose, const Pose2& expected, double tol_xy,
                    double tol_theta) {
  EXPECT_NEAR(pose.at("x").get<double>(), expected.x, tol_xy);
  EXPECT_NEAR(pose.at("y").get<double>(), expected.y, tol_xy);
  EXPECT_NEAR(WrapAngle(pose.at("theta").get<double>() - expected.theta), 0.0,
              tol_theta);
}

Pose2 ToPose(const json& pose) {
  return Pose2{pose.at("x").get<double>(), pose.at("y").get<double>(),
               pose.at("theta").get<double>()};
}

Eigen::Vector3d Difference(const Pose2& a, const Pose2& b) {
  return Eigen::Vector3d(a.x - b.x, a.y - b.y, WrapAngle(a.theta - b.theta));
}

// Parses the output strictly (nlohmann::json rejects NaN and Infinity).
json ParseStrict(const std::string& text) {
  const json doc = json::parse(text, nullptr, /*allow_exceptions=*/false);
  EXPECT_FALSE(doc.is_discarded()) << "not strict JSON: " << text;
  EXPECT_EQ(text.find("NaN"), std::string::npos);
  EXPECT_EQ(text.find("Infinity"), std::string::npos);
  return doc;
}

std::vector<std::string> StageNames(const json& out) {
  std::vector<std::string> names;
  for (const json& stage : out.at("stages")) {
    names.push_back(stage.at("name").get<std::string>());
  }
  return names;
}

// The "covariance" field; expects a 3 x 3 array of finite numbers that is
// symmetric positive definite.
Eigen::Matrix3d ExpectCovariance(const json& out) {
  Eigen::Matrix3d cov = Eigen::Matrix3d::Constant(std::nan(""));
  EXPECT_TRUE(out.contains("covariance")) << out.dump();
  if (!out.contains("covariance")) return cov;
  const json& c = out["covariance"];
  EXPECT_TRUE(c.is_array() && c.size() == 3) << c.dump();
  if (!c.is_array() || c.size() != 3) return cov;
  for (int r = 0; r < 3; ++r) {
    EXPECT_TRUE(c[r].is_array() && c[r].size() == 3) << c.dump();
    if (!c[r].is_array() || c[r].size() != 3) return cov;
    for (int k = 0; k < 3; ++k) {
      EXPECT_TRUE(c[r][k].is_number()) << c.dump();
      if (!c[r][k].is_number()) return cov;
      cov(r, k) = c[r][k].get<double>();
    }
  }
  EXPECT_TRUE(cov.allFinite());
  const double scale = cov.cwiseAbs().maxCoeff();
  EXPECT_LE((cov - cov.transpose()).cwiseAbs().maxCoeff(), 1e-12 * scale);
  const Eigen::Vector3d eig =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvalues();
  EXPECT_GT(eig(0), 0.0) << "not positive definite:\n" << cov;
  return cov;
}

// sqrt(e^T cov^-1 e).
double Mahalanobis(const Eigen::Vector3d& e, const Eigen::Matrix3d& cov) {
  return std::sqrt(e.dot(cov.ldlt().solve(e)));
}

// Whitened range residuals of the WLS cost (5) at `pose`, computed here
// independently of the library: ((|p + C v_i - u_i| - z_i) / sigma_i), or
// L^-1 (d - z) with R = L L^T for a full range covariance.
Eigen::VectorXd WhitenedResiduals(const Problem& problem, const Pose2& pose) {
  const std::vector<RangeMeasurement>& ms = problem.measurements;
  const int n = static_cast<int>(ms.size());
  Eigen::VectorXd e(n);
  for (int i = 0; i < n; ++i) {
    e(i) = (pose.Transform(ms[i].v) - ms[i].u).norm() - ms[i].range;
  }
  if (!problem.has_range_covariance) {
    for (int i = 0; i < n; ++i) e(i) /= ms[i].sigma;
    return e;
  }
  return problem.range_covariance.llt().matrixL().solve(e);
}

// 1/2 |r|^2, the Ceres convention that the "refine" stage reports.
double WlsCost(const Problem& problem, const Pose2& pose) {
  return 0.5 * WhitenedResiduals(problem, pose).squaredNorm();
}

// Central-difference Jacobian of the whitened residuals, N x 3.
Eigen::MatrixXd NumericJacobian(const Problem& problem, const Pose2& pose) {
  const double h = 1e-6;
  Eigen::MatrixXd J(problem.measurements.size(), 3);
  for (int k = 0; k < 3; ++k) {
    Pose2 plus = pose, minus = pose;
    double* p = k == 0 ? &plus.x : k == 1 ? &plus.y : &plus.theta;
    double* m = k == 0 ? &minus.x : k == 1 ? &minus.y : &minus.theta;
    *p += h;
    *m -= h;
    J.col(k) =
        (WhitenedResiduals(problem, plus) - WhitenedResiduals(problem, minus)) /
        (2 * h);
  }
  return J;
}

Problem ParseFile(const std::string& path) {
  Problem problem;
  const Status status = ParseProblemJson(ReadFile(path), &problem);
  EXPECT_TRUE(status.ok()) << path << ": " << status.ToString();
  return problem;
}

// Checks the ranges-only Ceres answer against an independent computation:
// the refine cost is (5) at the refine pose, no higher than (5) at the
// SD-WLS pose, a stationary point of (5), and the covariance is the
// Gauss-Newton (J^T J)^-1 at it.
void ExpectWlsOptimum(const Problem& problem, const json& out) {
  const json& stages = out["stages"];
  const json& sdwls = stages[stages[0]["name"] == "outlier_rejection" ? 1 : 0];
  const json& refine = out["stages"].back();
  const Pose2 pose = ToPose(refine["pose"]);
  const double cost = WlsCost(problem, pose);
  EXPECT_NEAR(refine["cost"].get<double>(), cost, 1e-9 * cost);
  EXPECT_LE(cost, WlsCost(problem, ToPose(sdwls["pose"])));
  const Eigen::MatrixXd J = NumericJacobian(problem, pose);
  const Eigen::Vector3d gradient =
      J.transpose() * WhitenedResiduals(problem, pose);
  const Eigen::Matrix3d information = J.transpose() * J;
  // The Newton step from the answer is negligible (in sigmas).
  const Eigen::Vector3d step = information.ldlt().solve(gradient);
  const Eigen::Matrix3d cov = ExpectCovariance(out);
  EXPECT_LT(Mahalanobis(step, cov), 1e-6) << step.transpose();
  const Eigen::Matrix3d expected = information.inverse();
  EXPECT_LE((cov - expected).norm(), 1e-5 * expected.norm())
      << "covariance\n"
      << cov << "\nexpected (J^T J)^-1\n"
      << expected;
}

// The first stage called `name`.
const json& StageNamed(const json& out, const std::string& name) {
  for (const json& stage : out["stages"]) {
    if (stage["name"] == name) return stage;
  }
  ADD_FAILURE() << "no stage " << name;
  static const json kEmpty = json::object();
  return kEmpty;
}

// The common shape of a successful Ceres run.
void ExpectRefineOutput(const json& out,
                        const std::vector<std::string>& names) {
  EXPECT_EQ(out["status"], "ok");
  ASSERT_EQ(StageNames(out), names);
  const json& refine = out["stages"].back();
  EXPECT_EQ(refine["pose"], out["pose"]);
  EXPECT_EQ(refine["cost"], out["cost"]);
  EXPECT_FALSE(refine.contains("candidates"));
  // Ceres converged, or the estimator's relative-pose tolerance stopped it.
  const std::string termination = refine["termination"].get<std::string>();
  EXPECT_TRUE(termination == "CONVERGENCE" || termination == "USER_SUCCESS")
      << termination;
  EXPECT_GE(refine["iterations"].get<int>(), 1);
  for (const json& stage : out["stages"]) {
    EXPECT_GE(stage["seconds"].get<double>(), 0.0) << stage["name"];
    const bool sdwls =
        stage["name"] == "sdwls" || stage["name"] == "sdwls_relinearized";
    if (sdwls) {
      ASSERT_TRUE(stage.contains("candidates")) << stage["name"];
      const json& c = stage["candidates"];
      ASSERT_GE(c.size(), 1u);
      EXPECT_EQ(c[0]["cost"], stage["cost"]);
      for (std::size_t i = 1; i < c.size(); ++i) {
        EXPECT_LE(c[i - 1]["cost"].get<double>(), c[i]["cost"].get<double>());
      }
    }
  }
}

// The SD-WLS candidates' costs are (13) at their poses.
void ExpectSdWlsCandidateCosts(const Problem& problem, const json& stage) {
  Matrix8d M;
  if (problem.has_range_covariance) {
    ASSERT_TRUE(
        SdWlsDataMatrix(problem.measurements, problem.range_covariance, &M)
            .ok());
  } else {
    M = SdWlsDataMatrix(problem.measurements);
  }
  for (const json& c : stage["candidates"]) {
    const Pose2 p = ToPose(c);
    EXPECT_NEAR(c["cost"].get<double>(), SdWlsCost(M, p),
                1e-9 * (1.0 + SdWlsCost(M, p)));
  }
}

// A noise-free problem in the paper's setting (N = 6). With `odometry`, the
// positions are given as poses (headings from the motion) with increment
// covariances.
const std::vector<Eigen::Vector2d> kU = {{0, 0},     {3.1, -1.2}, {5.0, 2.5},
                                         {1.5, 6.0}, {-2.5, 4.0}, {-1.0, -1.5}};
const std::vector<Eigen::Vector2d> kV = {{0, 0},     {-2.0, 3.5}, {1.0, 7.2},
                                         {5.5, 4.0}, {6.0, -1.0}, {2.0, -3.0}};

std::string NoiseFreeInput(const Pose2& truth, bool odometry = false) {
  json ms = json::array();
  for (std::size_t i = 0; i < kU.size(); ++i) {
    const double d = (truth.Transform(kV[i]) - kU[i]).norm();
    json m = {{"range", d}, {"sigma", 0.05}};
    if (!odometry) {
      m["u"] = {kU[i].x(), kU[i].y()};
      m["v"] = {kV[i].x(), kV[i].y()};
    } else {
      auto heading = [i](const std::vector<Eigen::Vector2d>& p) {
        if (i == 0) return 0.0;
        const Eigen::Vector2d step = p[i] - p[i - 1];
        return std::atan2(step.y(), step.x());
      };
      m["pose1"] = {kU[i].x(), kU[i].y(), heading(kU)};
      m["pose2"] = {kV[i].x(), kV[i].y(), heading(kV)};
      if (i > 0) {
        const json cov = {
            {0.004, 0.0, 0.0}, {0.0, 0.004, 0.0}, {0.0, 0.0, 0.001}};
        m["odom1_cov"] = cov;
        m["odom2_cov"] = cov;
      }
    }
    ms.push_back(m);
  }
  return json{{"measurements", ms}}.dump();
}

// Robot 2 is always due east of robot 1 (constant bearing in {1}): the
// ranges cannot fix the translation along that bearing. Noise-free.
std::string RigidFormationInput() {
  const Pose2 truth{1.2, -0.9, 2.1};
  const std::vector<double> d = {1.5, 2.0, 1.2, 1.8, 2.5, 1.1};
  json ms = json::array();
  for (std::size_t i = 0; i < kV.size(); ++i) {
    const Eigen::Vector2d u =
        truth.Transform(kV[i]) - Eigen::Vector2d(d[i], 0.0);
    ms.push_back({{"u", {u.x(), u.y()}},
                  {"v", {kV[i].x(), kV[i].y()}},
                  {"range", d[i]},
                  {"sigma", 0.05}});
  }
  return json{{"measurements", ms}}.dump();
}

TEST_F(CliTest, SolvesTheBundledExample) {
  const std::string path = kExamples + "/two_robots.json";
  const RunResult r = Run("--input=" + Quote(path));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const json out = ParseStrict(r.out);
  EXPECT_EQ(out["num_measurements"], 8);
  // Eight independent ranges: the outlier stage runs and keeps them all.
  ExpectRefineOutput(out, {"outlier_rejection", "sdwls", "refine"});
  EXPECT_EQ(out["outliers"], json::array());
  ASSERT_EQ(out["minima"].size(), 1u);
  EXPECT_EQ(out["minima"][0]["x"], out["pose"]["x"]);
  EXPECT_EQ(out["minima"][0]["covariance"], out["covariance"]);
  // Pass 1 is the SD-WLS global minimum found by the generator.
  const json& sdwls = StageNamed(out, "sdwls");
  ExpectPoseNear(sdwls["pose"], kSdWlsTwoRobots, 1e-6, 1e-6);
  EXPECT_NEAR(sdwls["cost"].get<double>(), kSdWlsTwoRobotsCost,
              1e-6 * kSdWlsTwoRobotsCost);
  const Problem problem = ParseFile(path);
  ExpectSdWlsCandidateCosts(problem, sdwls);
  // The refinement is the WLS (5) optimum, close to SD-WLS and the truth.
  ExpectWlsOptimum(problem, out);
  const Eigen::Matrix3d cov = ExpectCovariance(out);
  const Pose2 pose = ToPose(out["pose"]);
  EXPECT_LT(Mahalanobis(Difference(pose, ToPose(sdwls["pose"])), cov), 0.5);
  EXPECT_LT(Mahalanobis(Difference(pose, kTruth), cov), 3.0);
  ExpectPoseNear(out["pose"], kTruth, 0.15, 0.05);
}

TEST_F(CliTest, RefineNoneIsTheSdWlsAnswer) {
  const RunResult r =
      Run("--refine=none --input=" + Quote(kExamples + "/two_robots.json"));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const json out = ParseStrict(r.out);
  EXPECT_EQ(out["status"], "ok");
  EXPECT_EQ(out["num_measurements"], 8);
  EXPECT_FALSE(out.contains("covariance"));
  ExpectPoseNear(out["pose"], kSdWlsTwoRobots, 1e-6, 1e-6);
  ExpectPoseNear(out["pose"], kTruth, 0.15, 0.05);
  EXPECT_NEAR(out["cost"].get<double>(), kSdWlsTwoRobotsCost,
              1e-6 * kSdWlsTwoRobotsCost);
  ASSERT_EQ(StageNames(out), std::vector<std::string>{"sdwls"});
  const json& stage = out["stages"][0];
  EXPECT_EQ(stage["pose"], out["pose"]);
  EXPECT_EQ(stage["cost"], out["cost"]);
  EXPECT_EQ(stage["num_complex_solutions"], 28);
  EXPECT_GE(stage["seconds"].get<double>(), 0.0);
  EXPECT_FALSE(stage.contains("termination"));
  const json& candidates = stage["candidates"];
  ASSERT_GE(candidates.size(), 1u);
  for (std::size_t i = 1; i < candidates.size(); ++i) {
    EXPECT_LE(candidates[i - 1]["cost"].get<double>(),
              candidates[i]["cost"].get<double>());
  }
  EXPECT_EQ(candidates[0]["x"], out["pose"]["x"]);
  EXPECT_EQ(candidates[0]["cost"], out["cost"]);
  // The reported cost is (13) at the reported pose.
  ExpectSdWlsCandidateCosts(ParseFile(kExamples + "/two_robots.json"), stage);
}

TEST_F(CliTest, SolvesTheCorrelatedExample) {
  const std::string path = kExamples + "/two_robots_correlated.json";
  const RunResult r = Run("--input=" + Quote(path));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const json out = ParseStrict(r.out);
  ExpectRefineOutput(out, {"sdwls", "refine"});
  const json& sdwls = out["stages"][0];
  ExpectPoseNear(sdwls["pose"], kSdWlsCorrelated, 1e-6, 1e-6);
  EXPECT_NEAR(sdwls["cost"].get<double>(), kSdWlsCorrelatedCost,
              1e-6 * kSdWlsCorrelatedCost);
  const Problem problem = ParseFile(path);
  ASSERT_TRUE(problem.has_range_covariance);
  ExpectSdWlsCandidateCosts(problem, sdwls);
  // (5) with the full range covariance, and (J^T R^-1 J)^-1.
  ExpectWlsOptimum(problem, out);
  const Eigen::Matrix3d cov = ExpectCovariance(out);
  EXPECT_LT(
      Mahalanobis(Difference(ToPose(out["pose"]), ToPose(sdwls["pose"])), cov),
      0.5);
  ExpectPoseNear(out["pose"], kTruth, 0.15, 0.05);

  const RunResult none = Run("--refine=none --input=" + Quote(path));
  ASSERT_EQ(none.exit_code, 0) << none.out << none.err;
  const json only = ParseStrict(none.out);
  ExpectPoseNear(only["pose"], kSdWlsCorrelated, 1e-6, 1e-6);
  EXPECT_NEAR(only["cost"].get<double>(), kSdWlsCorrelatedCost,
              1e-6 * kSdWlsCorrelatedCost);
}

TEST_F(CliTest, OdometryExampleUsesTheOdometry) {
  const std::string path = kExamples + "/two_robots_odometry.json";
  const RunResult r = Run("--input=" + Quote(path));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const json out = ParseStrict(r.out);
  // The outlier stage runs with odometry too (8 measurements), and rejects
  // nothing here.
  ExpectRefineOutput(
      out, {"outlier_rejection", "sdwls", "sdwls_relinearized", "refine"});
  EXPECT_EQ(out["outliers"], json::array());
  // Pass 1 uses the ranges only: the same as two_robots.json.
  ExpectPoseNear(out["stages"][1]["pose"], kSdWlsTwoRobots, 1e-6, 1e-6);
  const Eigen::Matrix3d cov = ExpectCovariance(out);
  const Pose2 pose = ToPose(out["pose"]);
  for (int k = 1; k < 3; ++k) {
    SCOPED_TRACE(k);
    EXPECT_LT(
        Mahalanobis(Difference(pose, ToPose(out["stages"][k]["pose"])), cov),
        1.0);
  }
  EXPECT_LT(Mahalanobis(Difference(pose, kTruth), cov), 3.0);

  // Uncertain robot positions make the relative pose less certain than in
  // two_robots.json (same positions and ranges, positions exact).
  const RunResult plain =
      Run("--input=" + Quote(kExamples + "/two_robots.json"));
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  const Eigen::Matrix3d cov_plain = ExpectCovariance(ParseStrict(plain.out));
  for (int k = 0; k < 3; ++k) EXPECT_GT(cov(k, k), cov_plain(k, k)) << k;

  // --no_second_pass drops exactly the relinearised stage.
  const RunResult no_second = Run("--no_second_pass --input=" + Quote(path));
  ASSERT_EQ(no_second.exit_code, 0) << no_second.out << no_second.err;
  const json out2 = ParseStrict(no_second.out);
  ExpectRefineOutput(out2, {"outlier_rejection", "sdwls", "refine"});
  EXPECT_LT(Mahalanobis(Difference(ToPose(out2["pose"]), pose), cov), 0.1);
}

TEST_F(CliTest, OdometryExampleWithRefineNoneGivesTheSdWlsAnswer) {
  // Same u, v, ranges as two_robots.json; --refine=none ignores odometry.
  const RunResult r = Run("--refine=none --input=" +
                          Quote(kExamples + "/two_robots_odometry.json"));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const json out = ParseStrict(r.out);
  ExpectPoseNear(out["pose"], kSdWlsTwoRobots, 1e-6, 1e-6);
  EXPECT_EQ(StageNames(out), std::vector<std::string>{"sdwls"});
}

TEST_F(CliTest, PosesWithoutOdometryCovariancesAreExactPositions) {
  json doc = json::parse(ReadFile(kExamples + "/two_robots_odometry.json"));
  for (json& m : doc["measurements"]) {
    m.erase("odom1_cov");
    m.erase("odom2_cov");
  }
  const RunResult r = Run("--input=" + Quote(Temp("poses.json", doc.dump())));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const json out = ParseStrict(r.out);
  ExpectRefineOutput(out, {"outlier_rejection", "sdwls", "refine"});
  const RunResult plain =
      Run("--input=" + Quote(kExamples + "/two_robots.json"));
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  const json expected = ParseStrict(plain.out);
  ExpectPoseNear(out["pose"], ToPose(expected["pose"]), 1e-12, 1e-12);
  EXPECT_EQ(out["covariance"], expected["covariance"]);
}

TEST_F(CliTest, PartialOdometryExitsWithTwo) {
  const json good =
      json::parse(ReadFile(kExamples + "/two_robots_odometry.json"));
  json doc = good;
  doc["measurements"][5].erase("odom2_cov");
  const std::string input = Quote(Temp("partial.json", doc.dump()));
  ExpectStatus(Run("--input=" + input), 2, "error",
               "measurements[5].odom2_cov: missing");
  // --refine=none does not use the odometry.
  EXPECT_EQ(Run("--refine=none --input=" + input).exit_code, 0);

  doc = good;
  doc["measurements"][3]["odom1_cov"] = {
      {0.01, 0.0, 0.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 0.001}};  // singular.
  ExpectStatus(Run("--input=" + Quote(Temp("singular.json", doc.dump()))), 2,
               "error", "measurements[3].odom1_cov");
}

TEST_F(CliTest, LinearInitializer) {
  const std::string path = kExamples + "/two_robots.json";
  const RunResult r = Run("--init=linear --refine=none --input=" + Quote(path));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const json out = ParseStrict(r.out);
  const json& stage = out["stages"][0];
  EXPECT_EQ(stage["name"], "linear");
  ASSERT_EQ(stage["candidates"].size(), 1u);
  EXPECT_GT(stage["condition_number"].get<double>(), 1.0);
  ExpectPoseNear(out["pose"], kTruth, 0.3, 0.1);
  // Its cost is (13) at its pose, so never below the SD-WLS global minimum.
  const Problem problem = ParseFile(path);
  const double cost =
      SdWlsCost(SdWlsDataMatrix(problem.measurements), ToPose(out["pose"]));
  EXPECT_NEAR(out["cost"].get<double>(), cost, 1e-9 * cost);
  EXPECT_GE(cost, kSdWlsTwoRobotsCost * (1 - 1e-9));

  // Refined, it reaches the same WLS optimum as from SD-WLS.
  const RunResult refined = Run("--init=linear --input=" + Quote(path));
  ASSERT_EQ(refined.exit_code, 0) << refined.out << refined.err;
  const json ref = ParseStrict(refined.out);
  ExpectRefineOutput(ref, {"outlier_rejection", "linear", "refine"});
  EXPECT_EQ(StageNamed(ref, "linear")["pose"], stage["pose"]);
  EXPECT_EQ(StageNamed(ref, "linear")["condition_number"],
            stage["condition_number"]);
  ExpectWlsOptimum(problem, ref);
  const RunResult from_sdwls = Run("--input=" + Quote(path));
  ASSERT_EQ(from_sdwls.exit_code, 0) << from_sdwls.err;
  ExpectPoseNear(ref["pose"], ToPose(ParseStrict(from_sdwls.out)["pose"]), 1e-7,
                 1e-7);
}

TEST_F(CliTest, NoiseFreeInputRecoversTheTruth) {
  const Pose2 truth{-0.8, 1.1, -2.6};
  const std::string input = Temp("exact.json", NoiseFreeInput(truth));
  for (const char* init : {"sdwls", "linear"}) {
    SCOPED_TRACE(init);
    const RunResult r =
        Run(std::string("--init=") + init + " --input=" + Quote(input));
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    const json out = ParseStrict(r.out);
    ExpectRefineOutput(out, {init, "refine"});
    // The WLS (5) minimum is the truth: cost 0, error tiny in sigmas.
    const Eigen::Matrix3d cov = ExpectCovariance(out);
    const Eigen::Vector3d e = Difference(ToPose(out["pose"]), truth);
    EXPECT_LT(Mahalanobis(e, cov), 1e-6) << e.transpose();
    EXPECT_LT(out["cost"].get<double>(), 1e-12);
    // A 5 cm ranging noise over a few metres: centimetre-level sigmas.
    EXPECT_LT(cov.diagonal().maxCoeff(), 0.05 * 0.05 * 10);
  }
}

TEST_F(CliTest, NoiseFreeInputWithOdometryRecoversTheTruth) {
  const Pose2 truth{2.5, -1.5, 0.7};
  const std::string input = Temp("exact_odo.json", NoiseFreeInput(truth, true));
  const RunResult r = Run("--input=" + Quote(input));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const json out = ParseStrict(r.out);
  ExpectRefineOutput(out, {"sdwls", "sdwls_relinearized", "refine"});
  const Eigen::Matrix3d cov = ExpectCovariance(out);
  const Eigen::Vector3d e = Difference(ToPose(out["pose"]), truth);
  EXPECT_LT(Mahalanobis(e, cov), 1e-6) << e.transpose();
  EXPECT_LT(out["cost"].get<double>(), 1e-12);
}

TEST_F(CliTest, NoiseFreeInputWithRefineNone) {
  const Pose2 truth{-0.8, 1.1, -2.6};
  const std::string input = Temp("exact.json", NoiseFreeInput(truth));
  for (const char* init : {"sdwls", "linear"}) {
    SCOPED_TRACE(init);
    const RunResult r = Run(std::string("--refine=none --init=") + init +
                            " --input=" + Quote(input));
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    // SD-WLS subtracts sigma^2 from z^2 (eq. 21), so it is not exactly the
    // truth on noise-free ranges; the linear method is.
    const double tol = std::string(init) == "linear" ? 1e-6 : 5e-3;
    ExpectPoseNear(ParseStrict(r.out)["pose"], truth, tol, tol);
  }
}

TEST_F(CliTest, RobustLossAndOptions) {
  const std::string input = "--input=" + Quote(kExamples + "/two_robots.json");
  const json plain = ParseStrict(Run(input).out);
  // All residuals of this example are within 2 sigma: Huber changes nothing.
  RunResult r = Run(input + " --loss=huber");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  json out = ParseStrict(r.out);
  ExpectPoseNear(out["pose"], ToPose(plain["pose"]), 1e-9, 1e-9);
  // A Cauchy loss with a small scale changes the cost.
  r = Run(input + " --loss=cauchy --loss_scale=0.5");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  out = ParseStrict(r.out);
  ExpectRefineOutput(out, {"outlier_rejection", "sdwls", "refine"});
  EXPECT_LT(out["cost"].get<double>(), plain["cost"].get<double>());
  // --no_outlier_rejection: every range used, nothing listed; none is an
  // outlier here, so the same answer.
  r = Run(input + " --no_outlier_rejection");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  out = ParseStrict(r.out);
  ExpectRefineOutput(out, {"sdwls", "refine"});
  EXPECT_FALSE(out.contains("outliers"));
  ExpectPoseNear(out["pose"], ToPose(plain["pose"]), 1e-9, 1e-9);
  EXPECT_EQ(Run("--refine=none --no_outlier_rejection " + input).exit_code, 2);
  // --no_covariance: same answer, no covariance.
  r = Run(input + " --no_covariance");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  out = ParseStrict(r.out);
  EXPECT_FALSE(out.contains("covariance"));
  EXPECT_EQ(out["pose"], plain["pose"]);
  r = Run(input + " --no_covariance=false");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(ParseStrict(r.out).contains("covariance"));
}

TEST_F(CliTest, ReadsStandardInputAndWritesFiles) {
  const std::string example = kExamples + "/two_robots.json";
  const json expected = ParseStrict(Run("--input=" + Quote(example)).out);
  RunResult r = Run("--input=-", example);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(ParseStrict(r.out)["pose"], expected["pose"]);

  r = Run("--input - --output " + Quote(Path("out.json")), example);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.out.empty());
  const json written = ParseStrict(ReadFile(Path("out.json")));
  EXPECT_EQ(written["pose"], expected["pose"]);
  EXPECT_EQ(written["covariance"], expected["covariance"]);

  // Errors go to the output file too.
  r = Run("--input=" + Quote(Temp("empty.json", "")) +
          " --output=" + Quote(Path("err.json")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.out.empty());
  const json err = json::parse(ReadFile(Path("err.json")));
  EXPECT_EQ(err["status"], "error");
  EXPECT_NE(r.err.find(err["message"].get<std::string>()), std::string::npos);
}

TEST_F(CliTest, BadInputExitsWithTwo) {
  const std::string good = ReadFile(kExamples + "/two_robots.json");
  ASSERT_FALSE(good.empty());
  struct Case {
    const char* name;
    std::string text;
    const char* message_part;
  };
  std::string typo = good;
  typo.replace(typo.find("\"sigma\""), 7, "\"sigmaa\"");
  std::string wrong_type = good;
  wrong_type.replace(wrong_type.find("1.607523"), 8, "\"1.6\"");
  const std::vector<Case> cases = {
      {"empty", "", "empty"},
      {"truncated", good.substr(0, good.size() / 2), "invalid JSON"},
      {"non-UTF-8", "{\"measurements\": [\"\xff\xfe\"]}", "invalid JSON"},
      {"binary", std::string("\0\x01\x02\x03", 4), "invalid JSON"},
      {"unknown field", typo, "measurements[0]: unknown field \"sigmaa\""},
      {"wrong type", wrong_type,
       "measurements[4].range: expected a number, got string"},
      {"too few", "{\"measurements\": []}", "need at least 3"},
      {"overflow", "{\"measurements\": [{\"range\": 1e400}]}", "overflow"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const RunResult r = Run("--input=" + Quote(Temp("bad.json", c.text)));
    ExpectStatus(r, 2, "error", c.message_part);
  }
  ExpectStatus(Run("--input=" + Quote(Path("does_not_exist.json"))), 2, "error",
               "cannot open input file");
  ExpectStatus(Run("--input=" + Quote(dir_)), 2, "error", "cannot read");
}

TEST_F(CliTest, UsageErrorsExitWithTwo) {
  const std::string input = "--input=" + Quote(kExamples + "/two_robots.json");
  ExpectStatus(Run(""), 2, "error", "missing --input");
  ExpectStatus(Run(input + " --bogus=1"), 2, "error", "unknown flag");
  ExpectStatus(Run(input + " --nohelp"), 2, "error", "unknown flag");
  ExpectStatus(Run(input + " --flagfile=/dev/null"), 2, "error",
               "unknown flag");
  ExpectStatus(Run(input + " --v=2"), 2, "error", "unknown flag");
  ExpectStatus(Run(input + " extra.json"), 2, "error", "unexpected argument");
  ExpectStatus(Run(input + " -"), 2, "error", "unexpected argument");
  ExpectStatus(Run("--input"), 2, "error", "needs a value");
  ExpectStatus(Run(input + " --init=ransac"), 2, "error", "sdwls or linear");
  ExpectStatus(Run(input + " --refine=lm"), 2, "error", "ceres or none");
  ExpectStatus(Run(input + " --help=yes"), 2, "error", "takes no value");
  ExpectStatus(Run(input + " --loss=l1"), 2, "error", "none, huber or cauchy");
  for (const char* scale :
       {"0", "-1", "abc", "inf", "nan", "1e999", "2x", ""}) {
    SCOPED_TRACE(scale);
    ExpectStatus(Run(input + " --loss=huber --loss_scale=" + scale), 2, "error",
                 "--loss_scale");
  }
  ExpectStatus(Run(input + " --loss_scale=3"), 2, "error",
               "needs --loss=huber or --loss=cauchy");
  ExpectStatus(Run(input + " --no_covariance=maybe"), 2, "error",
               "--no_covariance");
  for (const char* flag : {"--loss=huber", "--loss_scale=1", "--no_covariance",
                           "--no_second_pass"}) {
    SCOPED_TRACE(flag);
    ExpectStatus(Run(input + " --refine=none " + flag), 2, "error",
                 "needs --refine=ceres");
  }
  // --init=linear needs N >= 5, with or without refinement.
  std::string four = ReadFile(kExamples + "/two_robots.json");
  json doc = json::parse(four);
  doc["measurements"].erase(doc["measurements"].begin() + 4,
                            doc["measurements"].end());
  const std::string four_path = Quote(Temp("four.json", doc.dump()));
  for (const char* refine : {"ceres", "none"}) {
    SCOPED_TRACE(refine);
    ExpectStatus(Run(std::string("--init=linear --refine=") + refine +
                     " --input=" + four_path),
                 2, "error", "need at least 5");
  }
}

// The usage of --help and of README.md name exactly the flags the program
// defines (the DEFINE_* lines of cli/rangepose_main.cc, plus --help and
// --version), and README.md's output sample names every field and stage of
// the program's real output.
std::string SourceDir() {
  const char* dir = std::getenv("RANGEPOSE_SOURCE_DIR");
  return dir != nullptr ? dir : kExamples + "/../..";
}

std::set<std::string> FlagNames(const std::string& text) {
  std::set<std::string> names;
  const std::regex flag("--([a-z_]+)");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), flag);
       it != std::sregex_iterator(); ++it) {
    names.insert((*it)[1]);
  }
  return names;
}

// The text from `begin` up to `end` (exclusive); empty when not found.
std::string Between(const std::string& text, const std::string& begin,
                    const std::string& end) {
  const size_t a = text.find(begin);
  if (a == std::string::npos) return "";
  const size_t b = text.find(end, a + begin.size());
  return b == std::string::npos ? "" : text.substr(a, b - a);
}

TEST_F(CliTest, UsageAndReadmeMatchTheProgram) {
  const std::string source = ReadFile(SourceDir() + "/cli/rangepose_main.cc");
  const std::string readme = ReadFile(SourceDir() + "/README.md");
  ASSERT_FALSE(source.empty());
  ASSERT_FALSE(readme.empty());
  std::set<std::string> defined = {"help", "version"};
  const std::regex define("DEFINE_[a-z0-9]+\\(([a-z_]+),");
  for (auto it = std::sregex_iterator(source.begin(), source.end(), define);
       it != std::sregex_iterator(); ++it) {
    defined.insert((*it)[1]);
  }
  ASSERT_GE(defined.size(), 10u);

  const RunResult help = Run("--help");
  ASSERT_EQ(help.exit_code, 0);
  const std::string usage = Between(help.out, "Usage: rangepose", "\n\n");
  ASSERT_FALSE(usage.empty()) << help.out;
  EXPECT_EQ(FlagNames(usage), defined) << usage;
  for (const std::string& name : defined) {
    if (name == "help" || name == "version") continue;
    // gflags' own list of flags in --help.
    EXPECT_NE(help.out.find("-" + name), std::string::npos) << name;
  }

  const std::string readme_usage =
      Between(readme, "```\nrangepose --input", "```\n");
  ASSERT_FALSE(readme_usage.empty());
  EXPECT_EQ(FlagNames(readme_usage), defined) << readme_usage;
  for (const std::string& name : defined) {
    EXPECT_NE(readme.find("`--" + name), std::string::npos)
        << "README.md does not describe --" << name;
  }

  // The output sample.
  const std::string sample =
      Between(readme, "```json\n{\n  \"status\": \"ok\"", "```\n");
  ASSERT_FALSE(sample.empty());
  const RunResult run = Run("--input=" + kExamples + "/two_robots.json");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json out = json::parse(run.out);
  for (auto it = out.begin(); it != out.end(); ++it) {
    EXPECT_NE(sample.find("\"" + it.key() + "\":"), std::string::npos)
        << "README.md's output sample lacks \"" << it.key() << "\"";
  }
  for (const json& stage : out["stages"]) {
    const std::string name = stage["name"].get<std::string>();
    EXPECT_NE(sample.find("\"name\": \"" + name + "\""), std::string::npos)
        << "README.md's output sample lacks stage " << name;
  }
}

TEST_F(CliTest, HelpAndVersion) {
  for (const char* flag : {"--help", "-help", "--helpshort", "-h"}) {
    SCOPED_TRACE(flag);
    const RunResult r = Run(flag);
    EXPECT_EQ(r.exit_code, 0);
    EXPECT_NE(r.out.find("Usage: rangepose --input=FILE"), std::string::npos);
    EXPECT_NE(r.out.find("Exit status"), std::string::npos);
    for (const char* name :
         {"--refine=VALUE", "--loss=VALUE", "--loss_scale=VALUE",
          "--no_covariance\n", "--no_second_pass\n", "Default: \"ceres\"",
          "covariance", "sdwls_relinearized", "unobservable"}) {
      EXPECT_NE(r.out.find(name), std::string::npos) << name << "\n" << r.out;
    }
  }
  const RunResult r = Run("--version");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.out.rfind("rangepose ", 0), 0u) << r.out;
}

TEST_F(CliTest, UnobservableExitsWithThree) {
  // Robot 2 never moves in its frame: the rotation is undetermined. Found
  // before any solve, so there is no stage to report.
  const std::string text = R"({"measurements": [
      {"u": [0, 0], "v": [1, 1], "range": 1.5, "sigma": 0.05},
      {"u": [3, 1], "v": [1, 1], "range": 2.0, "sigma": 0.05},
      {"u": [1, 4], "v": [1, 1], "range": 3.0, "sigma": 0.05},
      {"u": [-2, 2], "v": [1, 1], "range": 2.5, "sigma": 0.05},
      {"u": [4, -3], "v": [1, 1], "range": 4.0, "sigma": 0.05}]})";
  const std::string input = Quote(Temp("still.json", text));
  for (const char* refine : {"ceres", "none"}) {
    for (const char* init : {"sdwls", "linear"}) {
      SCOPED_TRACE(std::string(refine) + " " + init);
      const json out =
          ExpectStatus(Run(std::string("--init=") + init +
                           " --refine=" + refine + " --input=" + input),
                       3, "unobservable", "all v coincide");
      EXPECT_EQ(out.size(), 2u) << out.dump();
    }
  }
}

TEST_F(CliTest, RigidFormationIsUnobservableWithTheStagesFound) {
  // The robots keep a constant bearing: SD-WLS and the refinement run, and
  // the observability check of the refinement fails.
  const std::string input = Quote(Temp("rigid.json", RigidFormationInput()));
  for (const char* extra : {"", " --no_covariance"}) {
    SCOPED_TRACE(extra);
    const RunResult r = Run("--input=" + input + extra);
    const json out = ExpectStatus(r, 3, "unobservable", "translation");
    ParseStrict(r.out);
    EXPECT_FALSE(out.contains("covariance"));
    ASSERT_EQ(StageNames(out), (std::vector<std::string>{"sdwls", "refine"}));
    EXPECT_EQ(out["num_measurements"], 6);
    EXPECT_EQ(out["pose"], out["stages"][1]["pose"]);
    EXPECT_GE(out["stages"][0]["candidates"].size(), 1u);
    // The (unique up to the lost direction) pose that was found fits.
    EXPECT_LT(out["cost"].get<double>(), 1e-6);
  }
  // --refine=none has no observability check beyond "all u / v coincide".
  EXPECT_EQ(Run("--refine=none --input=" + input).exit_code, 0);
}

}  // namespace
}  // namespace cli
}  // namespace rangepose
