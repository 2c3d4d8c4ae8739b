// WrapAngle: the double version and the template (the form autodiff
// functors use) on doubles.
#include "rangepose/core/angle.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace rangepose {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The template, forced (a double argument picks the non-template overload).
double WrapTemplate(double angle) { return WrapAngle<double>(angle); }

TEST(WrapAngleTest, KnownValues) {
  EXPECT_EQ(WrapAngle(0.0), 0.0);
  EXPECT_EQ(WrapAngle(1.0), 1.0);
  EXPECT_EQ(WrapAngle(-1.0), -1.0);
  EXPECT_NEAR(WrapAngle(2.0 * M_PI + 0.5), 0.5, 1e-15);
  EXPECT_NEAR(WrapAngle(-2.0 * M_PI - 0.5), -0.5, 1e-15);
  EXPECT_NEAR(WrapAngle(3.0 * M_PI / 2.0), -M_PI / 2.0, 1e-15);
  EXPECT_NEAR(WrapAngle(-3.0 * M_PI / 2.0), M_PI / 2.0, 1e-15);
  EXPECT_NEAR(WrapAngle(101.0), 101.0 - 16.0 * 2.0 * M_PI, 1e-13);
  EXPECT_NEAR(WrapTemplate(101.0), 101.0 - 16.0 * 2.0 * M_PI, 1e-13);
}

TEST(WrapAngleTest, PiMapsToPi) {
  EXPECT_EQ(WrapAngle(M_PI), M_PI);
  EXPECT_EQ(WrapAngle(-M_PI), M_PI);
  EXPECT_EQ(WrapAngle(3.0 * M_PI), M_PI);
  EXPECT_EQ(WrapTemplate(M_PI), M_PI);
  EXPECT_EQ(WrapTemplate(-M_PI), M_PI);
  // Just inside the interval on either side.
  const double below_pi = std::nextafter(M_PI, 0.0);
  const double above_minus_pi = std::nextafter(-M_PI, 0.0);
  EXPECT_EQ(WrapAngle(below_pi), below_pi);
  EXPECT_EQ(WrapAngle(above_minus_pi), above_minus_pi);
  EXPECT_EQ(WrapTemplate(below_pi), below_pi);
  EXPECT_EQ(WrapTemplate(above_minus_pi), above_minus_pi);
}

TEST(WrapAngleTest, RangeAndPeriodicity) {
  std::mt19937 rng(99);
  std::uniform_real_distribution<double> angle(-1000.0, 1000.0);
  for (int trial = 0; trial < 10000; ++trial) {
    const double a = angle(rng);
    for (double wrapped : {WrapAngle(a), WrapTemplate(a)}) {
      EXPECT_GT(wrapped, -M_PI) << a;
      EXPECT_LE(wrapped, M_PI) << a;
      // a - wrapped is a whole number of turns.
      const double turns = (a - wrapped) / (2.0 * M_PI);
      EXPECT_NEAR(turns, std::round(turns), 1e-12) << a;
    }
  }
}

TEST(WrapAngleTest, TemplateAgreesAwayFromTheBoundary) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> angle(-50.0, 50.0);
  for (int trial = 0; trial < 10000; ++trial) {
    const double a = angle(rng);
    const double wrapped = WrapAngle(a);
    if (M_PI - std::abs(wrapped) < 1e-9) continue;
    EXPECT_NEAR(WrapTemplate(a), wrapped, 1e-14) << a;
    // Within one turn both are exact (the subtraction of 2 pi is).
    if (std::abs(a) < 3.0 * M_PI) {
      EXPECT_EQ(WrapTemplate(a), wrapped) << a;
    }
  }
}

TEST(WrapAngleTest, NonFinitePassesThrough) {
  EXPECT_TRUE(std::isnan(WrapAngle(std::nan(""))));
  EXPECT_EQ(WrapAngle(kInf), kInf);
  EXPECT_EQ(WrapAngle(-kInf), -kInf);
  EXPECT_TRUE(std::isnan(WrapTemplate(std::nan(""))));
}

}  // namespace
}  // namespace rangepose
