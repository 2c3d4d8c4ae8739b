// Tests of the CLI's bridge to rangepose::Estimate (cli/estimate_io.h): how
// the JSON odometry fields become an EstimationProblem, and how an
// EstimateResult becomes the written report.
#include "estimate_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "rangepose/testing/instances.h"

namespace rangepose {
namespace cli {
namespace {

using nlohmann::json;

const std::string kExamples = RANGEPOSE_EXAMPLES_DIR;

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

json OdometryExample() {
  return json::parse(ReadFile(kExamples + "/two_robots_odometry.json"));
}

Problem Parse(const json& doc) {
  Problem problem;
  const Status status = ParseProblemJson(doc.dump(), &problem);
  EXPECT_TRUE(status.ok()) << status.ToString();
  return problem;
}

// Expects kInvalidArgument with every part in the message and *out reset.
void ExpectError(const json& doc, const std::vector<std::string>& parts) {
  const Problem problem = Parse(doc);
  EstimationProblem out;
  out.odometry.emplace();
  out.measurements.resize(2);
  const Status status = ToEstimationProblem(problem, &out);
  ASSERT_EQ(status.code(), StatusCode::kInvalidArgument) << status.ToString();
  for (const std::string& part : parts) {
    EXPECT_NE(status.message().find(part), std::string::npos)
        << "message: " << status.message() << "\nmissing: " << part;
  }
  EXPECT_FALSE(out.odometry.has_value());
  EXPECT_TRUE(out.measurements.empty());
}

TEST(ToEstimationProblem, PlainRanges) {
  const Problem problem =
      Parse(json::parse(ReadFile(kExamples + "/two_robots.json")));
  EstimationProblem out;
  ASSERT_TRUE(ToEstimationProblem(problem, &out).ok());
  ASSERT_EQ(out.measurements.size(), 8u);
  EXPECT_FALSE(out.odometry.has_value());
  EXPECT_FALSE(out.range_covariance.has_value());
  for (std::size_t i = 0; i < 8; ++i) {
    EXPECT_EQ(out.measurements[i].u, problem.measurements[i].u);
    EXPECT_EQ(out.measurements[i].v, problem.measurements[i].v);
    EXPECT_EQ(out.measurements[i].range, problem.measurements[i].range);
    EXPECT_EQ(out.measurements[i].sigma, problem.measurements[i].sigma);
  }
}

TEST(ToEstimationProblem, RangeCovariance) {
  const Problem problem =
      Parse(json::parse(ReadFile(kExamples + "/two_robots_correlated.json")));
  EstimationProblem out;
  ASSERT_TRUE(ToEstimationProblem(problem, &out).ok());
  ASSERT_TRUE(out.range_covariance.has_value());
  EXPECT_EQ(*out.range_covariance, problem.range_covariance);
  EXPECT_FALSE(out.odometry.has_value());
}

TEST(ToEstimationProblem, FullOdometry) {
  const json doc = OdometryExample();
  const Problem problem = Parse(doc);
  EstimationProblem out;
  ASSERT_TRUE(ToEstimationProblem(problem, &out).ok());
  ASSERT_TRUE(out.odometry.has_value());
  const OdometryData& odo = *out.odometry;
  ASSERT_EQ(odo.chains[0].poses.size(), 8u);
  ASSERT_EQ(odo.chains[1].poses.size(), 8u);
  ASSERT_EQ(odo.chains[0].increment_covariances.size(), 7u);
  ASSERT_EQ(odo.chains[1].increment_covariances.size(), 7u);
  for (std::size_t i = 0; i < 8; ++i) {
    const json& m = doc["measurements"][i];
    EXPECT_EQ(odo.chains[0].poses[i].x, m["pose1"][0].get<double>());
    EXPECT_EQ(odo.chains[0].poses[i].y, m["pose1"][1].get<double>());
    EXPECT_EQ(odo.chains[0].poses[i].theta, m["pose1"][2].get<double>());
    EXPECT_EQ(odo.chains[1].poses[i].theta, m["pose2"][2].get<double>());
    if (i == 0) continue;
    // Increment covariance k - 1 is the one given on measurement k.
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        EXPECT_EQ(odo.chains[0].increment_covariances[i - 1](r, c),
                  m["odom1_cov"][r][c].get<double>());
        EXPECT_EQ(odo.chains[1].increment_covariances[i - 1](r, c),
                  m["odom2_cov"][r][c].get<double>());
      }
    }
  }
}

TEST(ToEstimationProblem, PosesWithoutCovariancesAreExactPositions) {
  json doc = OdometryExample();
  for (json& m : doc["measurements"]) {
    m.erase("odom1_cov");
    m.erase("odom2_cov");
  }
  const Problem problem = Parse(doc);
  ASSERT_TRUE(problem.HasOdometry());  // poses are present ...
  EstimationProblem out;
  ASSERT_TRUE(ToEstimationProblem(problem, &out).ok());
  EXPECT_FALSE(
      out.odometry.has_value());  // ... but only their positions are used.
  EXPECT_EQ(out.measurements[3].u, problem.measurements[3].u);
}

TEST(ToEstimationProblem, PartialOdometryIsAnError) {
  json doc = OdometryExample();
  doc["measurements"][5].erase("odom2_cov");
  ExpectError(doc, {"measurements[5].odom2_cov: missing",
                    "measurements[1].odom1_cov was given"});

  doc = OdometryExample();
  doc["measurements"][7].erase("odom1_cov");
  ExpectError(doc, {"measurements[7].odom1_cov: missing"});

  // Only robot 1's odometry.
  doc = OdometryExample();
  for (json& m : doc["measurements"]) {
    m.erase("odom2_cov");
    m.erase("pose2");
    m["v"] = {0.0, 0.0};
  }
  doc["measurements"][3]["v"] = {1.0, 2.0};
  ExpectError(doc, {"measurements[0].pose2: missing"});

  // A single covariance somewhere turns odometry on.
  doc = json::parse(ReadFile(kExamples + "/two_robots.json"));
  for (int i = 2; i <= 3; ++i) {
    json& m = doc["measurements"][i];
    m["pose2"] = {m["v"][0], m["v"][1], 0.0};
  }
  doc["measurements"][3]["odom2_cov"] = {
      {0.01, 0.0, 0.0}, {0.0, 0.01, 0.0}, {0.0, 0.0, 0.001}};
  ExpectError(doc, {"measurements[0].pose1: missing",
                    "measurements[3].odom2_cov was given"});
}

TEST(ToEstimationProblem, SingularIncrementCovarianceIsAnError) {
  // The parser accepts positive semi-definite covariances; the refinement
  // needs positive definite ones.
  json doc = OdometryExample();
  doc["measurements"][4]["odom1_cov"][2][2] = 0.0;
  ExpectError(doc, {"measurements[4].odom1_cov", "positive definite"});
}

TEST(ToEstimationProblem, NullOutputIsAnError) {
  EXPECT_FALSE(ToEstimationProblem(Problem(), nullptr).ok());
}

TEST(EstimateReport, MapsStages) {
  EstimateResult result;
  result.status = Status::Ok();
  EstimateStage sdwls;
  sdwls.name = "sdwls";
  sdwls.pose = {1, 2, 3};
  sdwls.cost = 4;
  sdwls.seconds = 0.5;
  SdWlsStationaryPoint a, b;
  a.pose = {9, 9, 1};
  a.cost = 40;
  a.is_minimum = false;
  b.pose = {1, 2, 3};
  b.cost = 4;
  b.is_minimum = true;
  sdwls.candidates = {a, b};  // unsorted.
  EstimateStage relinearized = sdwls;
  relinearized.name = "sdwls_relinearized";
  EstimateStage refine;
  refine.name = "refine";
  refine.pose = {1.1, 2.1, 3.1};
  refine.cost = 2;
  refine.seconds = 0.25;
  result.stages = {sdwls, relinearized, refine};
  result.has_covariance = true;
  result.covariance = Eigen::Matrix3d::Identity() * 0.01;
  result.termination = ceres::NO_CONVERGENCE;
  result.iterations = 100;

  const Report report = EstimateReport(result, 8);
  EXPECT_TRUE(report.status.ok());
  EXPECT_EQ(report.num_measurements, 8);
  EXPECT_TRUE(report.has_covariance);
  EXPECT_EQ(report.covariance, result.covariance);
  ASSERT_EQ(report.stages.size(), 3u);
  for (int k = 0; k < 2; ++k) {
    const Stage& s = report.stages[k];
    EXPECT_EQ(s.name, k == 0 ? "sdwls" : "sdwls_relinearized");
    EXPECT_TRUE(s.has_candidates);
    ASSERT_EQ(s.candidates.size(), 2u);
    EXPECT_EQ(s.candidates[0].cost, 4.0);  // sorted.
    EXPECT_TRUE(s.candidates[0].is_minimum);
    EXPECT_EQ(s.candidates[1].pose.x, 9.0);
    EXPECT_FALSE(s.candidates[1].is_minimum);
  }
  const Stage& r = report.stages[2];
  EXPECT_EQ(r.name, "refine");
  EXPECT_FALSE(r.has_candidates);
  EXPECT_EQ(r.pose.theta, 3.1);
  EXPECT_EQ(r.cost, 2.0);

  std::string text;
  ASSERT_TRUE(ReportJson(report, &text).ok());
  const json out = json::parse(text);
  EXPECT_EQ(out["pose"]["x"].get<double>(), 1.1);
  EXPECT_EQ(out["stages"][0]["seconds"].get<double>(), 0.5);
  EXPECT_EQ(out["stages"][2]["seconds"].get<double>(), 0.25);
  EXPECT_EQ(out["stages"][2]["termination"], "NO_CONVERGENCE");
  EXPECT_EQ(out["stages"][2]["iterations"], 100);
  EXPECT_FALSE(out["stages"][2].contains("candidates"));
  EXPECT_EQ(out["covariance"][1][1].get<double>(), 0.01);
}

TEST(EstimateReport, LinearStageHasItsPoseAsTheCandidate) {
  EstimateResult result;
  EstimateStage linear;
  linear.name = "linear";
  linear.pose = {1, 2, 0.5};
  linear.cost = 7;
  result.stages = {linear};
  const Report report = EstimateReport(result, 5);
  ASSERT_EQ(report.stages.size(), 1u);
  ASSERT_EQ(report.stages[0].candidates.size(), 1u);
  EXPECT_EQ(report.stages[0].candidates[0].pose.theta, 0.5);
  EXPECT_EQ(report.stages[0].candidates[0].cost, 7.0);
}

TEST(EstimateReport, KeepsTheUnobservableStatus) {
  EstimateResult result;
  result.status = Status::Unobservable("the translation is undetermined");
  EstimateStage refine;
  refine.name = "refine";
  result.stages = {refine};
  const Report report = EstimateReport(result, 6);
  EXPECT_EQ(report.status.code(), StatusCode::kUnobservable);
  EXPECT_EQ(report.status.message(), "the translation is undetermined");
  EXPECT_FALSE(report.has_covariance);
}

// End to end: an ambiguous result of the paper's setting is written with
// status "ambiguous", every minimum with its own covariance (best first),
// and exit status 4; an outlier's index is written under "outliers".
TEST(EstimateReport, WritesAmbiguityAndOutliers) {
  int found = 0;
  for (uint64_t seed = 7000; seed < 7400 && found == 0; ++seed) {
    testing::InstanceOptions opt;
    EstimationProblem problem;
    problem.measurements = testing::GenerateInstance(opt, seed).measurements;
    const EstimateResult result = Estimate(problem);
    if (result.status.code() != StatusCode::kAmbiguous) continue;
    ++found;
    std::string text;
    ASSERT_TRUE(ReportJson(EstimateReport(result, 5), &text).ok());
    const json out = json::parse(text);
    EXPECT_EQ(out["status"], "ambiguous");
    EXPECT_NE(out["message"].get<std::string>().find("local minima"),
              std::string::npos);
    EXPECT_EQ(ExitCode(result.status), 4);
    ASSERT_EQ(out["minima"].size(), result.minima.size());
    ASSERT_GE(out["minima"].size(), 2u);
    EXPECT_EQ(out["minima"][0]["x"], out["pose"]["x"]);
    for (size_t k = 0; k < result.minima.size(); ++k) {
      const json& m = out["minima"][k];
      EXPECT_EQ(m["cost"].get<double>(), result.minima[k].cost);
      ASSERT_EQ(m["covariance"].size(), 3u);
      EXPECT_EQ(m["covariance"][2][2].get<double>(),
                result.minima[k].covariance(2, 2));
      if (k > 0) {
        EXPECT_GE(m["cost"].get<double>(),
                  out["minima"][k - 1]["cost"].get<double>());
      }
    }
  }
  EXPECT_EQ(found, 1);

  testing::InstanceOptions opt;
  opt.num_measurements = 12;
  EstimationProblem problem;
  problem.measurements = testing::GenerateInstance(opt, 4).measurements;
  problem.measurements[5].range += 1.5;
  const EstimateResult result = Estimate(problem);
  ASSERT_TRUE(result.status.ok()) << result.status.ToString();
  std::string text;
  ASSERT_TRUE(ReportJson(EstimateReport(result, 12), &text).ok());
  const json out = json::parse(text);
  EXPECT_EQ(out["outliers"], json::array({5}));
  EXPECT_EQ(out["stages"][0]["name"], "outlier_rejection");
  ASSERT_EQ(out["minima"].size(), 1u);
}

// End to end on the bundled odometry example: the estimator gets the
// odometry and runs the second pass.
TEST(EstimateReport, OdometryExampleRunsTheSecondPass) {
  EstimationProblem problem;
  ASSERT_TRUE(ToEstimationProblem(Parse(OdometryExample()), &problem).ok());
  const EstimateResult result = Estimate(problem);
  ASSERT_TRUE(result.status.ok()) << result.status.ToString();
  const Report report = EstimateReport(result, 8);
  ASSERT_EQ(report.stages.size(), 4u);
  EXPECT_EQ(report.stages[0].name, "outlier_rejection");  // 8 measurements
  EXPECT_EQ(report.stages[1].name, "sdwls");
  EXPECT_EQ(report.stages[2].name, "sdwls_relinearized");
  EXPECT_EQ(report.stages[3].name, "refine");
  EXPECT_TRUE(result.outliers.empty());
  EXPECT_TRUE(report.has_covariance);
}

}  // namespace
}  // namespace cli
}  // namespace rangepose
