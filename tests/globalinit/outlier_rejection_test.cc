// Tests of the outlier rejection stage (RANSAC over three-range minimal
// solutions, MSAC scoring, SD-WLS refits; Trawny & Roumeliotis, ICRA 2010,
// Sec. V, footnote 2) in the paper's setting: the random-walk geometry of
// Sec. V, N = 20, sigma = 0.05 m, NLOS errors of +0.5..+3 m (10-60 sigma) on
// 0 %, 20 % and 40 % of the ranges. Measured over these seeds (1000 trials,
// examples/outlier_evaluation.cc): every corrupted range is found in 100 %
// (20 %) and 99.9 % (40 %) of the trials, and 0.13-0.23 % of the clean
// ranges are rejected (the test's nominal 1 - 0.999 = 0.1 %, plus the fit's
// noise); inlier_probability = 0.9999 rejects 0.04 % and finds as many
// corrupted ranges. The adaptive stopping rule ends after about 14 triples
// at 20 % outliers, 43 at 40 % and 183 at 60 %.
#include "rangepose/globalinit/outlier_rejection.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "rangepose/testing/instances.h"
#include "rangepose/testing/outlier_instances.h"

namespace rangepose {
namespace {

using testing::AddNlosOutliers;
using testing::GenerateInstance;
using testing::HeadingError;
using testing::Instance;
using testing::InstanceOptions;
using testing::NlosOptions;
using testing::PositionError;

struct Corrupted {
  Instance instance;
  std::vector<int> corrupted;  // ascending.
};

Corrupted MakeCorrupted(int n, double fraction, uint64_t seed,
                        double min_error = 0.5, double max_error = 3.0) {
  InstanceOptions opt;
  opt.num_measurements = n;
  opt.sigma = 0.05;
  Corrupted c;
  c.instance = GenerateInstance(opt, seed);
  NlosOptions nlos;
  nlos.fraction = fraction;
  nlos.min_error = min_error;
  nlos.max_error = max_error;
  c.corrupted = AddNlosOutliers(&c.instance.measurements, nlos, seed);
  return c;
}

// The result's invariants: inliers and outliers partition 0..N-1, the
// inliers are exactly the ranges within the threshold at `pose`, and there
// are at least the minimum support.
void ExpectConsistent(const std::vector<RangeMeasurement>& ms,
                      const OutlierRejectionOptions& options,
                      const OutlierRejectionResult& r) {
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  const int n = static_cast<int>(ms.size());
  std::vector<int> all = r.inliers;
  all.insert(all.end(), r.outliers.begin(), r.outliers.end());
  std::sort(all.begin(), all.end());
  ASSERT_EQ(static_cast<int>(all.size()), n);
  for (int i = 0; i < n; ++i) ASSERT_EQ(all[i], i);
  EXPECT_TRUE(std::is_sorted(r.inliers.begin(), r.inliers.end()));
  EXPECT_TRUE(std::is_sorted(r.outliers.begin(), r.outliers.end()));
  if (!r.ran) return;
  EXPECT_GE(static_cast<int>(r.inliers.size()),
            std::max(options.min_inliers,
                     static_cast<int>(
                         std::ceil(options.min_inlier_fraction * n - 1e-9))));
  ASSERT_EQ(static_cast<int>(r.whitened_residuals.size()), n);
  std::vector<bool> inlier(n, false);
  for (int i : r.inliers) inlier[i] = true;
  for (int i = 0; i < n; ++i) {
    const RangeMeasurement& m = ms[i];
    const double sigma = options.effective_sigmas.empty()
                             ? m.sigma
                             : options.effective_sigmas[i];
    const double res = (m.range - (r.pose.Transform(m.v) - m.u).norm()) / sigma;
    EXPECT_NEAR(r.whitened_residuals[i], res, 1e-9 * (1.0 + std::abs(res)));
    EXPECT_EQ(inlier[i], std::abs(res) <= r.threshold) << "measurement " << i;
  }
}

// Rates over `trials` seeded instances.
struct Rates {
  int trials = 0;
  int all_found = 0;  // every corrupted range flagged.
  int exact = 0;      // ... and no clean one.
  long corrupted = 0, detected = 0;
  long clean = 0, rejected_clean = 0;
  double worst_position = 0.0, worst_heading = 0.0;  // pose vs truth.
};

Rates Measure(int n, double fraction, int trials,
              const OutlierRejectionOptions& options, uint64_t first_seed,
              double min_error = 0.5, double max_error = 3.0) {
  Rates rates;
  for (int t = 0; t < trials; ++t) {
    const Corrupted c =
        MakeCorrupted(n, fraction, first_seed + t, min_error, max_error);
    const OutlierRejectionResult r =
        RejectOutliers(c.instance.measurements, options);
    ExpectConsistent(c.instance.measurements, options, r);
    if (!r.status.ok()) continue;
    ++rates.trials;
    std::vector<bool> flagged(n, false), bad(n, false);
    for (int i : r.outliers) flagged[i] = true;
    for (int i : c.corrupted) bad[i] = true;
    int missed = 0, false_rejections = 0;
    for (int i = 0; i < n; ++i) {
      if (bad[i]) {
        ++rates.corrupted;
        if (flagged[i])
          ++rates.detected;
        else
          ++missed;
      } else {
        ++rates.clean;
        if (flagged[i]) {
          ++rates.rejected_clean;
          ++false_rejections;
        }
      }
    }
    if (missed == 0) ++rates.all_found;
    if (missed == 0 && false_rejections == 0) ++rates.exact;
    rates.worst_position =
        std::max(rates.worst_position, PositionError(r.pose, c.instance.truth));
    rates.worst_heading =
        std::max(rates.worst_heading, HeadingError(r.pose, c.instance.truth));
  }
  std::printf(
      "N %d, %2.0f %% NLOS, %d trials: all found %d, exact %d, TPR %.4f, "
      "FPR %.5f, worst pose error %.3f m %.4f rad\n",
      n, 100 * fraction, rates.trials, rates.all_found, rates.exact,
      rates.corrupted > 0 ? double(rates.detected) / rates.corrupted : 1.0,
      double(rates.rejected_clean) / rates.clean, rates.worst_position,
      rates.worst_heading);
  return rates;
}

double FalseRejectionRate(const Rates& r) {
  return double(r.rejected_clean) / r.clean;
}

// ---------------------------------------------------------------------------

TEST(InlierThresholdTest, NormalQuantiles) {
  EXPECT_NEAR(InlierThresholdSigmas(0.999), 3.290526731, 1e-8);
  EXPECT_NEAR(InlierThresholdSigmas(0.99730020393674), 3.0, 1e-9);
  EXPECT_NEAR(InlierThresholdSigmas(0.682689492137), 1.0, 1e-9);
  EXPECT_NEAR(InlierThresholdSigmas(0.95), 1.959963985, 1e-8);
  for (double bad :
       {0.0, 1.0, -0.5, 2.0, std::numeric_limits<double>::quiet_NaN()}) {
    EXPECT_TRUE(std::isnan(InlierThresholdSigmas(bad))) << bad;
  }
}

TEST(OutlierRejectionOptionsTest, Validation) {
  std::string error;
  EXPECT_TRUE(OutlierRejectionOptions().IsValid(&error)) << error;
  auto invalid = [](auto change) {
    OutlierRejectionOptions o;
    change(&o);
    std::string message;
    EXPECT_FALSE(o.IsValid(&message));
    EXPECT_FALSE(message.empty());
    const Corrupted c = MakeCorrupted(20, 0.0, 1);
    const OutlierRejectionResult r = RejectOutliers(c.instance.measurements, o);
    EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  };
  invalid([](OutlierRejectionOptions* o) { o->min_measurements = 3; });
  invalid([](OutlierRejectionOptions* o) { o->inlier_probability = 1.0; });
  invalid([](OutlierRejectionOptions* o) { o->inlier_probability = 0.0; });
  invalid([](OutlierRejectionOptions* o) { o->confidence = 1.0; });
  invalid([](OutlierRejectionOptions* o) { o->min_iterations = -1; });
  invalid([](OutlierRejectionOptions* o) {
    o->min_iterations = 50;
    o->max_iterations = 10;
  });
  invalid([](OutlierRejectionOptions* o) { o->max_iterations = 0; });
  invalid([](OutlierRejectionOptions* o) { o->min_inliers = 3; });
  invalid([](OutlierRejectionOptions* o) { o->min_inlier_fraction = 1.5; });
  invalid([](OutlierRejectionOptions* o) { o->max_refits = -1; });
  invalid([](OutlierRejectionOptions* o) { o->effective_sigmas = {0.1, 0.0}; });
  invalid(
      [](OutlierRejectionOptions* o) { o->sdwls.max_polish_iterations = -1; });
}

TEST(OutlierRejectionTest, InvalidInput) {
  Corrupted c = MakeCorrupted(20, 0.0, 2);
  std::vector<RangeMeasurement> ms = c.instance.measurements;
  EXPECT_EQ(RejectOutliers({ms[0], ms[1]}).status.code(),
            StatusCode::kInvalidArgument);
  ms[3].sigma = 0.0;
  EXPECT_EQ(RejectOutliers(ms).status.code(), StatusCode::kInvalidArgument);
  ms[3].sigma = 0.05;
  ms[4].range = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(RejectOutliers(ms).status.code(), StatusCode::kInvalidArgument);
  ms[4].range = 1.0;
  OutlierRejectionOptions o;
  o.effective_sigmas.assign(ms.size() - 1, 0.05);  // one short.
  EXPECT_EQ(RejectOutliers(ms, o).status.code(), StatusCode::kInvalidArgument);
  // With effective sigmas the measurements' own sigmas are not needed.
  o.effective_sigmas.assign(ms.size(), 0.05);
  for (RangeMeasurement& m : ms) m.sigma = 0.0;
  const OutlierRejectionResult r = RejectOutliers(ms, o);
  EXPECT_TRUE(r.status.ok()) << r.status.ToString();
  EXPECT_TRUE(r.ran);
}

// Fewer than min_measurements, or disabled: every range is an inlier.
TEST(OutlierRejectionTest, SkippedStage) {
  const Corrupted small = MakeCorrupted(7, 0.3, 3);
  OutlierRejectionOptions o;
  OutlierRejectionResult r = RejectOutliers(small.instance.measurements, o);
  ExpectConsistent(small.instance.measurements, o, r);
  EXPECT_FALSE(r.ran);
  EXPECT_EQ(r.inliers.size(), 7u);
  EXPECT_TRUE(r.outliers.empty());
  EXPECT_EQ(r.hypotheses_tried, 0);

  const Corrupted c = MakeCorrupted(20, 0.2, 3);
  o.enabled = false;
  r = RejectOutliers(c.instance.measurements, o);
  ExpectConsistent(c.instance.measurements, o, r);
  EXPECT_FALSE(r.ran);
  EXPECT_EQ(r.inliers.size(), 20u);

  // min_measurements lowered: the stage runs on 7.
  o.enabled = true;
  o.min_measurements = 7;
  r = RejectOutliers(small.instance.measurements, o);
  EXPECT_TRUE(r.ran);
}

// Clean data: no range rejected beyond the expected false-rejection rate.
TEST(OutlierRejectionTest, CleanDataKeepsInliers) {
  const OutlierRejectionOptions o;
  const Rates r = Measure(20, 0.0, 300, o, 100);
  EXPECT_EQ(r.trials, 300);
  // Nominal 1 - 0.999 = 0.1 % (measured 0.13 % over 1000 trials).
  EXPECT_LE(FalseRejectionRate(r), 0.004);
  EXPECT_GE(r.exact, 285);  // >= 95 % of the trials keep every range.
  EXPECT_LT(r.worst_position, 0.2);
  EXPECT_LT(r.worst_heading, 0.1);
}

// 20 % and 40 % NLOS (10-60 sigma): every corrupted range is found.
TEST(OutlierRejectionTest, FindsNlosOutliers) {
  const OutlierRejectionOptions o;
  for (double fraction : {0.2, 0.4}) {
    const Rates r = Measure(20, fraction, 300, o, 200);
    EXPECT_EQ(r.trials, 300) << fraction;
    EXPECT_GE(r.all_found, 297) << fraction;  // measured: 300.
    EXPECT_GE(double(r.detected) / r.corrupted, 0.995) << fraction;
    EXPECT_LE(FalseRejectionRate(r), 0.005) << fraction;
    EXPECT_LT(r.worst_position, 0.2) << fraction;
    EXPECT_LT(r.worst_heading, 0.1) << fraction;
  }
}

// The options: Gauss-Newton refits, NLOS-aware scoring and N = 200 do as
// well.
TEST(OutlierRejectionTest, VariantsFindNlosOutliers) {
  OutlierRejectionOptions gn;
  gn.refit = OutlierRefit::kGaussNewton;
  OutlierRejectionOptions nlos;
  nlos.nlos_aware_scoring = true;
  for (const OutlierRejectionOptions& o : {gn, nlos}) {
    const Rates r = Measure(20, 0.4, 100, o, 300);
    EXPECT_GE(r.all_found, 99);
    EXPECT_LE(FalseRejectionRate(r), 0.005);
  }
  const Rates big = Measure(200, 0.2, 20, OutlierRejectionOptions(), 400);
  EXPECT_EQ(big.all_found, 20);
  EXPECT_LE(FalseRejectionRate(big), 0.004);
}

// Outliers of either sign (ranges 0.5-0.9 m too short, e.g. a wrong
// association): the symmetric test finds them; NLOS-aware scoring, which
// assumes every outlier is too long, is not meant for them.
TEST(OutlierRejectionTest, SymmetricTestFindsShortRanges) {
  const Rates r =
      Measure(20, 0.2, 100, OutlierRejectionOptions(), 500, -0.9, -0.5);
  EXPECT_GE(r.all_found, 99);
  EXPECT_LE(FalseRejectionRate(r), 0.005);
}

// Deterministic: the same input and seed give the same result; another
// seed the same classification here.
TEST(OutlierRejectionTest, Deterministic) {
  for (int t = 0; t < 20; ++t) {
    const Corrupted c = MakeCorrupted(20, 0.4, 600 + t);
    OutlierRejectionOptions o;
    const OutlierRejectionResult a = RejectOutliers(c.instance.measurements, o);
    const OutlierRejectionResult b = RejectOutliers(c.instance.measurements, o);
    ASSERT_TRUE(a.status.ok());
    EXPECT_EQ(a.inliers, b.inliers);
    EXPECT_EQ(a.hypotheses_tried, b.hypotheses_tried);
    EXPECT_EQ(a.poses_scored, b.poses_scored);
    EXPECT_EQ(a.pose.x, b.pose.x);
    EXPECT_EQ(a.pose.y, b.pose.y);
    EXPECT_EQ(a.pose.theta, b.pose.theta);
    EXPECT_EQ(a.hypothesis.theta, b.hypothesis.theta);
    o.seed = 12345;
    const OutlierRejectionResult other =
        RejectOutliers(c.instance.measurements, o);
    EXPECT_EQ(a.outliers, other.outliers);
    EXPECT_EQ(a.outliers, c.corrupted);
  }
}

// Too many outliers: no consensus of half the ranges, an error status (never
// a classification with too few inliers).
TEST(OutlierRejectionTest, ReportsInconsistentData) {
  int inconsistent = 0;
  for (int t = 0; t < 50; ++t) {
    const Corrupted c = MakeCorrupted(20, 0.7, 700 + t);
    const OutlierRejectionOptions o;
    const OutlierRejectionResult r = RejectOutliers(c.instance.measurements, o);
    if (r.status.ok()) {
      ExpectConsistent(c.instance.measurements, o, r);
      continue;
    }
    EXPECT_EQ(r.status.code(), StatusCode::kUnobservable);
    EXPECT_TRUE(r.inconsistent);
    EXPECT_NE(r.status.message().find("inconsistent"), std::string::npos);
    EXPECT_TRUE(r.inliers.empty());
    ++inconsistent;
  }
  EXPECT_GE(inconsistent, 48);
}

// Sigmas too small for the data (0.005 m told, 0.05 m real): the clean
// ranges fail the test and the data look inconsistent; the caller's
// effective sigmas (e.g. inflated by odometry uncertainty) restore them.
TEST(OutlierRejectionTest, EffectiveSigmas) {
  int inconsistent = 0, exact = 0;
  for (int t = 0; t < 20; ++t) {
    Corrupted c = MakeCorrupted(20, 0.2, 800 + t);
    for (RangeMeasurement& m : c.instance.measurements) m.sigma = 0.005;
    OutlierRejectionOptions o;
    if (!RejectOutliers(c.instance.measurements, o).status.ok()) {
      ++inconsistent;
    }
    o.effective_sigmas.assign(20, 0.05);
    const OutlierRejectionResult r = RejectOutliers(c.instance.measurements, o);
    ExpectConsistent(c.instance.measurements, o, r);
    if (r.status.ok() && r.outliers == c.corrupted) ++exact;
  }
  EXPECT_GE(inconsistent, 15);
  EXPECT_GE(exact, 19);
}

}  // namespace
}  // namespace rangepose
