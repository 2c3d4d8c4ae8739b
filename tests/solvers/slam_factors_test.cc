// Range factors added to a caller's own problem give the same answer as
// Estimate() on the same data, and bad input adds nothing.
#include "rangepose/solvers/slam_factors.h"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <array>
#include <vector>

#include "rangepose/solvers/estimator.h"
#include "rangepose/testing/instances.h"

namespace rangepose {
namespace {

TEST(SlamFactorsTest, CallersProblemMatchesEstimate) {
  for (int seed = 0; seed < 20; ++seed) {
    testing::InstanceOptions opt;
    opt.num_measurements = 6;
    opt.sigma = 0.05;
    const testing::Instance inst = testing::GenerateInstance(opt, 700 + seed);
    EstimationProblem input;
    input.measurements = inst.measurements;
    const EstimateResult reference = Estimate(input);
    // Ambiguous results still give the best minimum as the answer.
    ASSERT_TRUE(reference.status.ok() ||
                reference.status.code() == StatusCode::kAmbiguous)
        << reference.status.ToString();

    // The caller's graph: constant robot poses at the measured positions.
    ceres::Problem problem;
    std::vector<std::array<double, 3>> x1, x2;
    for (const RangeMeasurement& m : inst.measurements) {
      x1.push_back({m.u.x(), m.u.y(), 0.0});
      x2.push_back({m.v.x(), m.v.y(), 0.0});
    }
    std::vector<double*> p1, p2;
    for (auto& b : x1) p1.push_back(b.data());
    for (auto& b : x2) p2.push_back(b.data());
    double relative[3] = {reference.stages[0].pose.x,
                          reference.stages[0].pose.y,
                          reference.stages[0].pose.theta};
    std::vector<ceres::ResidualBlockId> ids;
    ASSERT_TRUE(AddRangeFactors(inst.measurements, relative, p1, p2, &problem,
                                RangeFactorOptions(), &ids)
                    .ok());
    EXPECT_EQ(ids.size(), inst.measurements.size());
    for (double* b : p1) problem.SetParameterBlockConstant(b);
    for (double* b : p2) problem.SetParameterBlockConstant(b);
    ceres::Solver::Options options;
    options.function_tolerance = 1e-14;
    options.gradient_tolerance = 1e-14;
    options.parameter_tolerance = 1e-14;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    // Estimate() may pick a lower minimum from another SD-WLS start.
    EXPECT_GE(summary.final_cost, reference.cost - 1e-9);
    if (std::abs(summary.final_cost - reference.cost) < 1e-9) {
      EXPECT_NEAR(relative[0], reference.pose.x, 1e-6);
      EXPECT_NEAR(relative[1], reference.pose.y, 1e-6);
      EXPECT_NEAR(WrapAngle(relative[2] - reference.pose.theta), 0.0, 1e-6);
    }
  }
}

TEST(SlamFactorsTest, BadInputAddsNothing) {
  testing::InstanceOptions opt;
  opt.num_measurements = 4;
  const testing::Instance inst = testing::GenerateInstance(opt, 1);
  std::vector<RangeMeasurement> ms = inst.measurements;
  ms[2].sigma = 0.0;
  ceres::Problem problem;
  std::array<double, 3> blocks[8] = {};
  std::vector<double*> p1 = {blocks[0].data(), blocks[1].data(),
                             blocks[2].data(), blocks[3].data()};
  std::vector<double*> p2 = {blocks[4].data(), blocks[5].data(),
                             blocks[6].data(), blocks[7].data()};
  double relative[3] = {0, 0, 0};
  const Status s = AddRangeFactors(ms, relative, p1, p2, &problem);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("measurements[2]"), std::string::npos);
  EXPECT_EQ(problem.NumResidualBlocks(), 0);
  p2.pop_back();
  EXPECT_FALSE(
      AddRangeFactors(inst.measurements, relative, p1, p2, &problem).ok());
  EXPECT_EQ(problem.NumResidualBlocks(), 0);
}

}  // namespace
}  // namespace rangepose
