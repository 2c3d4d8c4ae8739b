// ChiSquareCdf / ChiSquareQuantile / TwoSidedNormal* against published table
// values and closed forms (not against the implementation's own formulas).
#include "rangepose/core/statistics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace rangepose {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

struct TableValue {
  int dof;
  double p;
  double quantile;  // printed tables, rounded to the digits shown
  double tolerance;
};

TEST(ChiSquareQuantileTest, MatchesTables) {
  // Reference values: the regularized incomplete gamma function inverted at
  // 40 digits (mpmath), rounded; the rougher ones as printed in tables.
  const TableValue kTable[] = {
      {1, 0.95, 3.8414588206941245, 1e-11},
      {1, 0.99, 6.6348966010212136, 1e-11},
      {1, 0.999, 10.827566170662731, 1e-10},
      {2, 0.95, 5.9914645471079802, 1e-11},  // -2 ln(0.05)
      {2, 0.99, 9.210340371976181, 1e-11},   // -2 ln(0.01)
      {3, 0.95, 7.814727903251178, 1e-11},
      {3, 0.99, 11.344867, 1e-6},  // table
      {3, 0.99, 11.34486673014437, 1e-10},
      {3, 0.9973, 14.1563, 1e-4},  // table
      {3, 0.9973, 14.1562525005409, 1e-10},
      {3, 0.999, 16.266236196238129, 1e-10},
      {4, 0.5, 3.3566939800333213, 1e-11},
      {10, 0.05, 3.9402991361190601, 1e-11},
      {10, 0.999, 29.5883, 1e-4},  // table
      {10, 0.999, 29.588298445074416, 1e-10},
      {30, 0.95, 43.772971825742184, 1e-10},
      {100, 0.99, 135.80672317102677, 1e-9},
      {1000, 0.5, 999.33341240338097, 1e-8},
      {1000, 0.99, 1106.97, 1e-2},  // table
      {1000, 0.99, 1106.9689943522173, 1e-8},
      {1000, 0.999, 1143.9170926196792, 1e-8},
  };
  for (const TableValue& v : kTable) {
    EXPECT_NEAR(ChiSquareQuantile(v.p, v.dof), v.quantile, v.tolerance)
        << "dof " << v.dof << ", p " << v.p;
  }
}

TEST(ChiSquareQuantileTest, TwoDofIsExponential) {
  // chi2_2 is exponential with mean 2: F(x) = 1 - exp(-x / 2).
  for (double p : {1e-6, 0.01, 0.3, 0.5, 0.9, 0.999, 1.0 - 1e-9}) {
    const double expected = -2.0 * std::log1p(-p);
    EXPECT_NEAR(ChiSquareQuantile(p, 2), expected, 1e-11 * expected) << p;
    EXPECT_NEAR(ChiSquareCdf(expected, 2), p, 1e-13) << p;
  }
}

TEST(ChiSquareQuantileTest, Tails) {
  // Far in either tail the quantile keeps its relative accuracy (mpmath at
  // 50 digits, for the double nearest each p).
  EXPECT_NEAR(ChiSquareQuantile(1.0 - 1e-12, 3), 58.919800665904698, 1e-9);
  EXPECT_NEAR(ChiSquareQuantile(1.0 - 1e-15, 10), 93.670536521655549, 1e-8);
  EXPECT_NEAR(ChiSquareQuantile(1e-10, 1), 1.5707963267948967e-20, 1e-31);
  EXPECT_NEAR(ChiSquareQuantile(1e-20, 5), 3.2334077955187368e-8, 1e-19);
}

TEST(ChiSquareCdfTest, ThreeDofClosedForm) {
  // F_3(x) = erf(sqrt(x / 2)) - sqrt(2 x / pi) exp(-x / 2).
  for (double x : {1e-4, 0.1, 0.5, 1.0, 2.5, 3.0, 4.5, 7.8, 11.3, 20.0, 45.0}) {
    const double expected = std::erf(std::sqrt(x / 2.0)) -
                            std::sqrt(2.0 * x / M_PI) * std::exp(-x / 2.0);
    EXPECT_NEAR(ChiSquareCdf(x, 3), expected, 1e-13) << x;
  }
}

TEST(ChiSquareCdfTest, OneDofIsTwoSidedNormal) {
  for (double q : {0.01, 0.5, 1.0, 1.96, 3.0, 5.0}) {
    EXPECT_NEAR(ChiSquareCdf(q * q, 1), std::erf(q / std::sqrt(2.0)), 1e-13)
        << q;
  }
}

TEST(ChiSquareCdfTest, Limits) {
  EXPECT_EQ(ChiSquareCdf(0.0, 3), 0.0);
  EXPECT_EQ(ChiSquareCdf(-1.0, 3), 0.0);
  EXPECT_EQ(ChiSquareCdf(kInf, 3), 1.0);
  EXPECT_TRUE(std::isnan(ChiSquareCdf(kNaN, 3)));
  EXPECT_TRUE(std::isnan(ChiSquareCdf(1.0, 0)));
  EXPECT_TRUE(std::isnan(ChiSquareCdf(1.0, -2)));
}

TEST(ChiSquareQuantileTest, RoundTrip) {
  for (int dof : {1, 2, 3, 5, 10, 57, 300, 1000}) {
    for (double p :
         {1e-4, 0.01, 0.1, 0.5, 0.9, 0.95, 0.99, 0.9973, 0.999, 0.999999}) {
      const double q = ChiSquareQuantile(p, dof);
      ASSERT_TRUE(std::isfinite(q)) << dof << " " << p;
      EXPECT_NEAR(ChiSquareCdf(q, dof), p, 1e-12) << dof << " " << p;
    }
  }
}

TEST(ChiSquareQuantileTest, IncreasingInPAndDof) {
  for (int dof : {1, 3, 10}) {
    double previous = 0.0;
    for (double p = 0.05; p < 1.0; p += 0.05) {
      const double q = ChiSquareQuantile(p, dof);
      EXPECT_GT(q, previous) << dof << " " << p;
      previous = q;
    }
  }
  EXPECT_LT(ChiSquareQuantile(0.99, 3), ChiSquareQuantile(0.99, 4));
}

TEST(ChiSquareQuantileTest, NaNOutsideDomain) {
  for (double p : {0.0, 1.0, -0.1, 1.5, kNaN, kInf, -kInf}) {
    EXPECT_TRUE(std::isnan(ChiSquareQuantile(p, 3))) << p;
  }
  EXPECT_TRUE(std::isnan(ChiSquareQuantile(0.5, 0)));
  EXPECT_TRUE(std::isnan(ChiSquareQuantile(0.5, -1)));
}

TEST(TwoSidedNormalQuantileTest, KnownValues) {
  // sqrt(2) erfinv(p) at 40 digits (mpmath).
  EXPECT_NEAR(TwoSidedNormalQuantile(0.99730020393674), 3.0, 1e-9);
  EXPECT_NEAR(TwoSidedNormalQuantile(0.682689492137086), 1.0, 1e-9);
  EXPECT_NEAR(TwoSidedNormalQuantile(0.95), 1.9599639845400539, 1e-12);
  EXPECT_NEAR(TwoSidedNormalQuantile(0.99), 2.5758293035489005, 1e-12);
  EXPECT_NEAR(TwoSidedNormalQuantile(0.999), 3.2905267314918945, 1e-12);
  EXPECT_NEAR(TwoSidedNormalQuantile(0.5), 0.67448975019608174, 1e-12);
}

TEST(TwoSidedNormalQuantileTest, SquareIsOneDofChiSquare) {
  for (double p : {0.1, 0.5, 0.9, 0.99, 0.999}) {
    const double q = TwoSidedNormalQuantile(p);
    EXPECT_NEAR(q * q, ChiSquareQuantile(p, 1), 1e-10 * q * q) << p;
  }
}

TEST(TwoSidedNormalQuantileTest, InvertsProbability) {
  for (double q : {0.001, 0.3, 1.0, 2.0, 3.0, 4.5, 6.0}) {
    EXPECT_NEAR(TwoSidedNormalQuantile(TwoSidedNormalProbability(q)), q,
                1e-9 * q)
        << q;
  }
  EXPECT_NEAR(TwoSidedNormalProbability(1.0), 0.682689492137086, 1e-15);
  EXPECT_NEAR(TwoSidedNormalProbability(3.0), 0.997300203936740, 1e-15);
  EXPECT_EQ(TwoSidedNormalProbability(0.0), 0.0);
}

TEST(TwoSidedNormalQuantileTest, NaNOutsideDomain) {
  for (double p : {0.0, 1.0, -0.5, 2.0, kNaN, kInf}) {
    EXPECT_TRUE(std::isnan(TwoSidedNormalQuantile(p))) << p;
  }
}

}  // namespace
}  // namespace rangepose
