// FormatNumber / FormatVector: shortest round-trip text and %.<n>g.
#include "rangepose/core/format.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <random>
#include <string>

namespace rangepose {
namespace {

TEST(FormatNumberTest, ShortestText) {
  EXPECT_EQ(FormatNumber(0.1), "0.1");
  EXPECT_EQ(FormatNumber(1.0), "1");
  EXPECT_EQ(FormatNumber(-2.5), "-2.5");
  EXPECT_EQ(FormatNumber(0.0), "0");
  EXPECT_EQ(FormatNumber(1e15), "1e+15");
  EXPECT_EQ(FormatNumber(1e-15), "1e-15");
  EXPECT_EQ(FormatNumber(0.3), "0.3");
  EXPECT_EQ(FormatNumber(1e-300), "1e-300");
  EXPECT_EQ(FormatNumber(0.1 + 0.2), "0.30000000000000004");
  EXPECT_EQ(FormatNumber(-0.10000000000000001), "-0.1");
  EXPECT_EQ(FormatNumber(1.0 / 3.0), "0.3333333333333333");  // 16 digits
  EXPECT_EQ(FormatNumber(123456789.0), "123456789");
}

TEST(FormatNumberTest, NonFinite) {
  EXPECT_EQ(FormatNumber(std::numeric_limits<double>::infinity()), "inf");
  EXPECT_EQ(FormatNumber(-std::numeric_limits<double>::infinity()), "-inf");
  const std::string nan = FormatNumber(std::nan(""));
  EXPECT_NE(nan.find("nan"), std::string::npos) << nan;
}

TEST(FormatNumberTest, RoundTripsRandomDoubles) {
  std::mt19937_64 rng(1234);
  int checked = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    // Random bit patterns: every exponent and mantissa.
    const uint64_t bits = rng();
    double value;
    std::memcpy(&value, &bits, sizeof(value));
    if (!std::isfinite(value)) continue;
    const std::string text = FormatNumber(value);
    EXPECT_EQ(std::strtod(text.c_str(), nullptr), value) << text;
    // No more than the 17 significant digits a double needs.
    EXPECT_LE(text.size(), 24u) << text;
    ++checked;
  }
  EXPECT_GT(checked, 19000);
  std::uniform_real_distribution<double> uniform(-100.0, 100.0);
  for (int trial = 0; trial < 20000; ++trial) {
    const double value = uniform(rng);
    EXPECT_EQ(std::strtod(FormatNumber(value).c_str(), nullptr), value);
  }
}

// Significant digits of a %g text ("-1.25e-07" -> 3).
int SignificantDigits(const std::string& text) {
  int digits = 0;
  bool leading = true;
  for (char ch : text) {
    if (ch == 'e') break;
    if (ch < '0' || ch > '9') continue;
    if (leading && ch == '0') continue;
    leading = false;
    ++digits;
  }
  return digits;
}

TEST(FormatNumberTest, IsShortest) {
  // When more than 15 digits are used, one fewer does not read back.
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  int longer = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const double value = uniform(rng);
    const std::string text = FormatNumber(value);
    const int digits = SignificantDigits(text);
    EXPECT_LE(digits, 17) << text;
    if (digits <= 15) continue;
    ++longer;
    char buffer[512];
    std::snprintf(buffer, sizeof(buffer), "%.*g", digits - 1, value);
    EXPECT_NE(std::strtod(buffer, nullptr), value) << text << " " << buffer;
  }
  EXPECT_GT(longer, 1000);  // most doubles need 16 or 17 digits
}

TEST(FormatNumberTest, SignificantDigits) {
  EXPECT_EQ(FormatNumber(3.14159265, 3), "3.14");
  EXPECT_EQ(FormatNumber(2.0 / 3.0, 3), "0.667");
  EXPECT_EQ(FormatNumber(12345.678, 3), "1.23e+04");
  EXPECT_EQ(FormatNumber(0.000123456, 3), "0.000123");
  EXPECT_EQ(FormatNumber(-1.0, 3), "-1");
  EXPECT_EQ(FormatNumber(1e300, 2), "1e+300");
  EXPECT_EQ(FormatNumber(3.290526731, 5), "3.2905");
  EXPECT_EQ(FormatNumber(0.1, 17), "0.10000000000000001");
}

TEST(FormatVectorTest, Brackets) {
  EXPECT_EQ(FormatVector(Eigen::Vector2d(0.1, -2.0)), "[0.1, -2]");
  EXPECT_EQ(FormatVector(Eigen::Vector2d(1.0 / 3.0, 1e15)),
            "[0.3333333333333333, 1e+15]");
}

}  // namespace
}  // namespace rangepose
