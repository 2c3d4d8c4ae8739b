// Range factors in a caller's own problem: the same answer as Estimate() on
// the same data (with and without odometry, with its outlier decision), the
// weight and lever-arm models against direct evaluation, and a table of
// every misuse Ceres would CHECK: each returns kInvalidArgument naming the
// argument and adds nothing (run under ASan/LSan in CI: no leaks).
#include "rangepose/solvers/slam_factors.h"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "rangepose/cost_functions/odometry_residual.h"
#include "rangepose/cost_functions/pose2_manifold.h"
#include "rangepose/globalinit/odometry.h"
#include "rangepose/solvers/estimator.h"
#include "rangepose/testing/instances.h"
#include "rangepose/testing/two_robot_simulation.h"

namespace rangepose {
namespace {

using Block = std::array<double, 3>;

ceres::Solver::Options TightOptions() {
  ceres::Solver::Options options;
  options.function_tolerance = 1e-15;
  options.gradient_tolerance = 1e-15;
  options.parameter_tolerance = 1e-15;
  options.max_num_iterations = 200;
  return options;
}

TEST(SlamFactorsTest, RangesOnlyMatchEstimate) {
  int compared = 0;
  for (int seed = 0; seed < 20; ++seed) {
    testing::InstanceOptions opt;
    opt.num_measurements = 6;
    opt.sigma = 0.05;
    const testing::Instance inst = testing::GenerateInstance(opt, 700 + seed);
    EstimationProblem input;
    input.measurements = inst.measurements;
    const EstimateResult reference = Estimate(input);
    ASSERT_TRUE(reference.status.ok() ||
                reference.status.code() == StatusCode::kAmbiguous)
        << reference.status.ToString();
    ASSERT_EQ(reference.ranges.size(), inst.measurements.size());

    // The caller's graph: constant robot poses at the measured positions.
    ceres::Problem problem;
    std::vector<Block> x1, x2;
    for (const RangeMeasurement& m : inst.measurements) {
      x1.push_back({m.u.x(), m.u.y(), 0.3});
      x2.push_back({m.v.x(), m.v.y(), -1.0});
    }
    std::vector<double*> p1, p2;
    for (Block& b : x1) p1.push_back(b.data());
    for (Block& b : x2) p2.push_back(b.data());
    std::vector<RangeFactor> factors;
    ASSERT_TRUE(
        RangeFactorsFromEstimate(input, reference, p1, p2, &factors).ok());
    double relative[3] = {reference.stages[0].pose.x,
                          reference.stages[0].pose.y,
                          reference.stages[0].pose.theta};
    std::vector<ceres::ResidualBlockId> ids;
    ASSERT_TRUE(AddRangeFactors(factors, relative, &problem, &ids).ok());
    EXPECT_EQ(ids.size(), inst.measurements.size());
    for (double* b : p1) problem.SetParameterBlockConstant(b);
    for (double* b : p2) problem.SetParameterBlockConstant(b);
    ceres::Solver::Summary summary;
    ceres::Solve(TightOptions(), &problem, &summary);
    // Estimate() may pick a lower minimum from another SD-WLS start.
    EXPECT_GE(summary.final_cost, reference.cost - 1e-9);
    if (std::abs(summary.final_cost - reference.cost) < 1e-9) {
      ++compared;
      EXPECT_NEAR(relative[0], reference.pose.x, 1e-6);
      EXPECT_NEAR(relative[1], reference.pose.y, 1e-6);
      EXPECT_NEAR(WrapAngle(relative[2] - reference.pose.theta), 0.0, 1e-6);
      // Estimate's whitened residuals, evaluated independently.
      for (size_t i = 0; i < ids.size(); ++i) {
        double r = 0.0;
        problem.EvaluateResidualBlock(ids[i], false, nullptr, &r, nullptr);
        EXPECT_NEAR(r, reference.ranges[i].whitened_residual, 1e-5);
      }
    }
  }
  EXPECT_GE(compared, 15);
}

// A backend with both pose chains, odometry factors and Estimate's range
// factors (its outliers left out) reaches Estimate's answer and chains.
TEST(SlamFactorsTest, OdometryBackendMatchesEstimate) {
  for (uint64_t seed : {3u, 11u, 12u}) {
    sim::TwoRobotSimulationOptions options;
    options.num_measurements = 25;
    options.record_trajectories = false;
    std::mt19937_64 rng(seed);
    sim::TwoRobotSimulation s;
    ASSERT_TRUE(sim::SimulateTwoRobots(options, &rng, &s).ok());
    EstimationProblem input = s.problem;
    for (RangeMeasurement& m : input.measurements) {
      m.u.setZero();  // taken from the odometry poses
      m.v.setZero();
    }
    const EstimateResult reference = Estimate(input);
    ASSERT_TRUE(reference.status.ok()) << reference.status.ToString();
    ASSERT_TRUE(reference.refined_chains.has_value());
    const size_t n = input.measurements.size();
    ASSERT_EQ((*reference.refined_chains)[0].size(), n);

    std::vector<Block> x[2];
    std::vector<double*> p[2];
    ceres::Problem problem;
    for (int r = 0; r < 2; ++r) {
      const OdometryChain& chain = input.odometry->chains[r];
      for (const Pose2& pose : chain.poses) {
        x[r].push_back({pose.x, pose.y, pose.theta});
      }
      for (Block& b : x[r]) p[r].push_back(b.data());
      for (size_t k = 1; k < n; ++k) {
        problem.AddResidualBlock(
            OdometryResidual::Create(
                Between(chain.poses[k - 1], chain.poses[k]),
                chain.increment_covariances[k - 1]),
            nullptr, p[r][k - 1], p[r][k]);
      }
      problem.SetParameterBlockConstant(p[r][0]);
    }
    std::vector<RangeFactor> factors;
    ASSERT_TRUE(
        RangeFactorsFromEstimate(input, reference, p[0], p[1], &factors).ok());
    double relative[3] = {reference.pose.x, reference.pose.y,
                          reference.pose.theta};
    ASSERT_TRUE(AddRangeFactors(factors, relative, &problem).ok());
    ceres::Solver::Summary summary;
    ceres::Solve(TightOptions(), &problem, &summary);
    EXPECT_NEAR(relative[0], reference.pose.x, 1e-4) << seed;
    EXPECT_NEAR(relative[1], reference.pose.y, 1e-4) << seed;
    EXPECT_NEAR(WrapAngle(relative[2] - reference.pose.theta), 0.0, 1e-4);
    for (int r = 0; r < 2; ++r) {
      for (size_t k = 0; k < n; ++k) {
        const Pose2& refined = (*reference.refined_chains)[r][k];
        EXPECT_NEAR(x[r][k][0], refined.x, 1e-3) << seed << " " << r << k;
        EXPECT_NEAR(x[r][k][1], refined.y, 1e-3) << seed << " " << r << k;
      }
    }
  }
}

// The residual of one factor, evaluated by the problem.
double FactorResidual(const RangeFactor& f, double* relative, bool loss) {
  ceres::Problem problem;
  std::vector<ceres::ResidualBlockId> ids;
  EXPECT_TRUE(AddRangeFactors({f}, relative, &problem, &ids).ok());
  double r = 0.0;
  problem.EvaluateResidualBlock(ids[0], loss, nullptr, &r, nullptr);
  return r;
}

TEST(SlamFactorsTest, AntennasWeightsAndLossAgainstDirectEvaluation) {
  double relative[3] = {1.2, -0.7, 0.9};
  Block x1 = {0.4, 2.0, 0.6}, x2 = {-1.1, 0.3, -2.2};
  RangeFactor f;
  f.range = 2.5;
  f.sigma = 0.1;
  f.robot1_pose = x1.data();
  f.robot2_pose = x2.data();
  f.antenna1 = Eigen::Vector2d(0.2, -0.1);
  f.antenna2 = Eigen::Vector2d(-0.3, 0.15);
  // Direct: u = t1 + C(th1) a1, v = t2 + C(th2) a2, w = p + C(phi) v - u.
  const Eigen::Vector2d u =
      Eigen::Vector2d(x1[0], x1[1]) + RotationMatrix(x1[2]) * f.antenna1;
  const Eigen::Vector2d v =
      Eigen::Vector2d(x2[0], x2[1]) + RotationMatrix(x2[2]) * f.antenna2;
  const double d = (Eigen::Vector2d(relative[0], relative[1]) +
                    RotationMatrix(relative[2]) * v - u)
                       .norm();
  EXPECT_NEAR(FactorResidual(f, relative, false), (d - f.range) / f.sigma,
              1e-12);
  f.weight = 0.25;
  EXPECT_NEAR(FactorResidual(f, relative, false), 0.5 * (d - f.range) / f.sigma,
              1e-12);
  // Without antennas: the positions are the blocks'.
  f.antenna1.setZero();
  f.antenna2.setZero();
  f.weight = 1.0;
  const double d0 =
      (Eigen::Vector2d(relative[0], relative[1]) +
       RotationMatrix(relative[2]) * Eigen::Vector2d(x2[0], x2[1]) -
       Eigen::Vector2d(x1[0], x1[1]))
          .norm();
  EXPECT_NEAR(FactorResidual(f, relative, false), (d0 - f.range) / f.sigma,
              1e-12);
  // The per-factor loss: Huber at 2 sigma gives sqrt(2 rho(r^2)).
  f.loss = RobustLossType::kHuber;
  f.loss_scale = 2.0;
  const double r = (d0 - f.range) / f.sigma;
  ASSERT_GT(std::abs(r), 2.0);
  ceres::Problem problem;
  std::vector<ceres::ResidualBlockId> ids;
  ASSERT_TRUE(AddRangeFactors({f}, relative, &problem, &ids).ok());
  double cost = 0.0;
  problem.EvaluateResidualBlock(ids[0], true, &cost, nullptr, nullptr);
  EXPECT_NEAR(cost, 0.5 * (2.0 * 2.0 * std::abs(r) - 4.0), 1e-9);
}

TEST(SlamFactorsTest, ZeroWeightLeavesTheFactorOutAndKeepsAnExistingManifold) {
  double relative[3] = {0.0, 0.0, 0.0};
  Block a = {0, 0, 0}, b = {1, 0, 0}, c = {2, 0, 0};
  ceres::Problem problem;
  // The caller's own manifold on the relative pose stays.
  ceres::Manifold* own = new ceres::SubsetManifold(3, {2});
  problem.AddParameterBlock(relative, 3, own);
  RangeFactor f;
  f.range = 1.0;
  f.sigma = 0.1;
  f.robot1_pose = a.data();
  f.robot2_pose = b.data();
  RangeFactor g = f;
  g.robot2_pose = c.data();
  g.weight = 0.0;
  g.loss = RobustLossType::kCauchy;  // never created: nothing to leak
  std::vector<ceres::ResidualBlockId> ids;
  ASSERT_TRUE(AddRangeFactors({f, g}, relative, &problem, &ids).ok());
  ASSERT_EQ(ids.size(), 2u);
  EXPECT_NE(ids[0], nullptr);
  EXPECT_EQ(ids[1], nullptr);
  EXPECT_EQ(problem.NumResidualBlocks(), 1);
  EXPECT_EQ(problem.GetManifold(relative), own);
  // No factors with a loss: nothing created, nothing leaks.
  f.loss = RobustLossType::kHuber;
  EXPECT_TRUE(AddRangeFactors({}, relative, &problem).ok());
  EXPECT_EQ(problem.NumResidualBlocks(), 1);
}

// --- The misuse table. ---------------------------------------------------

// A valid call that each case breaks in one way: 4 factors between blocks
// a[i] and b[i]; `existing` blocks are already in the problem (sizes 3, 5).
struct Call {
  Call() {
    problem.AddParameterBlock(existing3.data(), 3);
    problem.AddParameterBlock(existing5.data(), 5);
    for (int i = 0; i < 4; ++i) {
      a[i] = {0.5 * i, 1.0, 0.1};
      b[i] = {1.0, -0.5 * i, 0.2};
      RangeFactor f;
      f.range = 1.0 + 0.1 * i;
      f.sigma = 0.05;
      f.robot1_pose = a[i].data();
      f.robot2_pose = b[i].data();
      factors.push_back(f);
    }
  }
  Status Add() {
    return AddRangeFactors(factors, relative_ptr, problem_ptr, &ids);
  }

  ceres::Problem problem;
  ceres::Problem* problem_ptr = &problem;
  std::array<double, 8> relative = {0.3, 0.2, 0.1, 0, 0, 0, 0, 0};
  double* relative_ptr = relative.data();
  std::array<double, 3> existing3 = {0, 0, 0};
  std::array<double, 5> existing5 = {0, 0, 0, 0, 0};
  std::array<Block, 4> a, b;
  std::array<double, 12> buffer = {};  // for overlapping blocks
  std::vector<RangeFactor> factors;
  std::vector<ceres::ResidualBlockId> ids;
};

struct Misuse {
  std::string name;
  std::function<Status(Call*)> run;  // breaks the call, then makes it
  std::vector<std::string> parts;    // in the message
};

std::vector<Misuse> MisuseTable() {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  // A case that changes the call and then adds the factors.
  auto add = [](std::function<void(Call*)> f) {
    return [f](Call* c) {
      f(c);
      return c->Add();
    };
  };
  std::vector<Misuse> t;
  t.push_back({"null problem",
               add([](Call* c) { c->problem_ptr = nullptr; }),
               {"problem"}});
  t.push_back({"null relative_pose",
               add([](Call* c) { c->relative_ptr = nullptr; }),
               {"relative_pose"}});
  for (int k = 0; k < 3; ++k) {
    for (double bad : {nan, inf}) {
      t.push_back(
          {"relative_pose[" + std::to_string(k) + "] " + std::to_string(bad),
           add([k, bad](Call* c) { c->relative[k] = bad; }),
           {"relative_pose", "non-finite"}});
    }
  }
  t.push_back({"null robot1_pose",
               add([](Call* c) { c->factors[1].robot1_pose = nullptr; }),
               {"factors[1].robot1_pose", "null"}});
  t.push_back({"null robot2_pose",
               add([](Call* c) { c->factors[3].robot2_pose = nullptr; }),
               {"factors[3].robot2_pose", "null"}});
  t.push_back({"robot1 == robot2",
               add([](Call* c) {
                 c->factors[2].robot2_pose = c->factors[2].robot1_pose;
               }),
               {"factors[2]", "same block"}});
  t.push_back(
      {"robot1 == relative_pose",
       add([](Call* c) { c->factors[0].robot1_pose = c->relative_ptr; }),
       {"factors[0].robot1_pose", "relative_pose"}});
  t.push_back(
      {"robot2 == relative_pose",
       add([](Call* c) { c->factors[3].robot2_pose = c->relative_ptr; }),
       {"factors[3].robot2_pose", "relative_pose"}});
  for (double bad : {nan, inf, -inf}) {
    t.push_back({"robot1 value " + std::to_string(bad),
                 add([bad](Call* c) { c->a[2][2] = bad; }),
                 {"factors[2].robot1_pose", "non-finite"}});
    t.push_back({"robot2 value " + std::to_string(bad),
                 add([bad](Call* c) { c->b[1][0] = bad; }),
                 {"factors[1].robot2_pose", "non-finite"}});
    t.push_back({"range " + std::to_string(bad),
                 add([bad](Call* c) { c->factors[2].range = bad; }),
                 {"factors[2].range"}});
    t.push_back({"sigma " + std::to_string(bad),
                 add([bad](Call* c) { c->factors[1].sigma = bad; }),
                 {"factors[1].sigma"}});
    t.push_back({"weight " + std::to_string(bad),
                 add([bad](Call* c) { c->factors[0].weight = bad; }),
                 {"factors[0].weight"}});
    t.push_back({"antenna1 " + std::to_string(bad),
                 add([bad](Call* c) { c->factors[3].antenna1.y() = bad; }),
                 {"factors[3]", "antenna"}});
    t.push_back({"antenna2 " + std::to_string(bad),
                 add([bad](Call* c) { c->factors[0].antenna2.x() = bad; }),
                 {"factors[0]", "antenna"}});
  }
  for (double bad : {0.0, -1.0}) {
    t.push_back({"range " + std::to_string(bad),
                 add([bad](Call* c) { c->factors[1].range = bad; }),
                 {"factors[1].range"}});
    t.push_back({"sigma " + std::to_string(bad),
                 add([bad](Call* c) { c->factors[2].sigma = bad; }),
                 {"factors[2].sigma"}});
  }
  t.push_back({"weight -1",
               add([](Call* c) { c->factors[3].weight = -1.0; }),
               {"factors[3].weight"}});
  t.push_back({"sigma / sqrt(weight) overflows",
               add([](Call* c) {
                 c->factors[1].sigma = 1e300;
                 c->factors[1].weight = 1e-300;
               }),
               {"factors[1]", "sigma / sqrt(weight)"}});
  for (RobustLossType loss :
       {RobustLossType::kHuber, RobustLossType::kCauchy}) {
    for (double bad : {0.0, -2.0, nan, inf}) {
      t.push_back({"loss_scale " + std::to_string(bad),
                   add([loss, bad](Call* c) {
                     c->factors[2].loss = loss;
                     c->factors[2].loss_scale = bad;
                   }),
                   {"factors[2].loss_scale"}});
    }
  }
  t.push_back({"relative_pose in the problem with size 5",
               add([](Call* c) { c->relative_ptr = c->existing5.data(); }),
               {"relative_pose", "size 5"}});
  t.push_back({"relative_pose in the problem with size 8",
               add([](Call* c) {
                 c->problem.AddParameterBlock(c->relative.data(), 8);
               }),
               {"relative_pose", "size 8"}});
  t.push_back({"robot1 block in the problem with size 5",
               add([](Call* c) {
                 c->existing5[0] = 0.0;
                 c->factors[1].robot1_pose = c->existing5.data();
               }),
               {"factors[1].robot1_pose", "size 5"}});
  t.push_back(
      {"robot2 block in the problem with size 2",
       add([](Call* c) { c->problem.AddParameterBlock(c->b[2].data(), 2); }),
       {"factors[2].robot2_pose", "size 2"}});
  t.push_back(
      {"robot1 overlaps relative_pose",
       add([](Call* c) { c->factors[0].robot1_pose = c->relative.data() + 1; }),
       {"overlap", "relative_pose"}});
  t.push_back({"robot2 overlaps a block in the problem",
               add([](Call* c) {
                 c->factors[1].robot2_pose = c->existing5.data() + 1;
               }),
               {"factors[1].robot2_pose", "overlap",
                "a block already in the problem"}});
  t.push_back({"relative_pose overlaps a block in the problem",
               add([](Call* c) { c->relative_ptr = c->existing5.data() + 1; }),
               {"relative_pose", "overlap"}});
  t.push_back({"two new robot blocks overlap",
               add([](Call* c) {
                 c->factors[0].robot1_pose = c->buffer.data();
                 c->factors[3].robot1_pose = c->buffer.data() + 2;
               }),
               {"overlap", "factors[0].robot1_pose"}});
  t.push_back({"robot1 block overlaps robot2 block",
               add([](Call* c) {
                 c->factors[2].robot1_pose = c->buffer.data();
                 c->factors[2].robot2_pose = c->buffer.data() + 1;
               }),
               {"overlap", "factors[2]"}});
  // RangeFactorsFromEstimate.
  auto from = [](std::function<void(EstimationProblem*, EstimateResult*,
                                    std::vector<double*>*)>
                     f,
                 bool null_out = false) {
    return [f, null_out](Call* c) {
      EstimationProblem p;
      EstimateResult r;
      std::vector<double*> blocks1, blocks2;
      for (int i = 0; i < 4; ++i) {
        RangeMeasurement m;
        m.range = 1.0;
        m.sigma = 0.05;
        p.measurements.push_back(m);
        r.ranges.emplace_back();
        blocks1.push_back(c->a[i].data());
        blocks2.push_back(c->b[i].data());
      }
      f(&p, &r, &blocks1);
      return RangeFactorsFromEstimate(p, r, blocks1, blocks2,
                                      null_out ? nullptr : &c->factors);
    };
  };
  t.push_back(
      {"from estimate: null factors",
       from([](EstimationProblem*, EstimateResult*, std::vector<double*>*) {},
            true),
       {"factors"}});
  t.push_back({"from estimate: result of another problem",
               from([](EstimationProblem*, EstimateResult* r,
                       std::vector<double*>*) { r->ranges.pop_back(); }),
               {"result", "3 ranges for 4"}});
  t.push_back({"from estimate: one block too few",
               from([](EstimationProblem*, EstimateResult*,
                       std::vector<double*>* b) { b->pop_back(); }),
               {"robot1_poses", "3 and 4"}});
  t.push_back(
      {"from estimate: correlated ranges",
       from([](EstimationProblem* p, EstimateResult*, std::vector<double*>*) {
         Eigen::MatrixXd cov = 0.0025 * Eigen::MatrixXd::Identity(4, 4);
         cov(0, 1) = cov(1, 0) = 1e-4;
         p->range_covariance = cov;
       }),
       {"range_covariance", "off-diagonal"}});
  return t;
}

TEST(SlamFactorsTest, EveryMisuseIsAStatusAndAddsNothing) {
  const std::vector<Misuse> table = MisuseTable();
  for (const Misuse& m : table) {
    SCOPED_TRACE(m.name);
    Call call;
    const int blocks = call.problem.NumParameterBlocks();
    const std::vector<RangeFactor> before = call.factors;
    const Status s = m.run(&call);
    ASSERT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
    for (const std::string& part : m.parts) {
      EXPECT_NE(s.message().find(part), std::string::npos)
          << "message: " << s.message() << "\nmissing: " << part;
    }
    // Nothing added (one case adds a block of its own first).
    EXPECT_EQ(call.problem.NumResidualBlocks(), 0);
    EXPECT_LE(call.problem.NumParameterBlocks(), blocks + 1);
    EXPECT_TRUE(call.ids.empty());
  }
  // The table's size, reported in the closing note.
  std::printf("misuse table: %zu cases\n", table.size());
  // The valid call itself succeeds.
  Call ok;
  EXPECT_TRUE(ok.Add().ok());
  EXPECT_EQ(ok.problem.NumResidualBlocks(), 4);
}

}  // namespace
}  // namespace rangepose
