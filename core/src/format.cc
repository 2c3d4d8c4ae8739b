#include "rangepose/core/format.h"

#include <cstdio>
#include <cstdlib>

namespace rangepose {

std::string FormatNumber(double value) {
  char buffer[32];
  for (int precision = 15; precision <= 17; ++precision) {
    std::snprintf(buffer, sizeof(buffer), "%.*g", precision, value);
    if (std::strtod(buffer, nullptr) == value) break;
  }
  return buffer;
}

std::string FormatNumber(double value, int significant_digits) {
  char buffer[48];
  std::snprintf(buffer, sizeof(buffer), "%.*g", significant_digits, value);
  return buffer;
}

std::string FormatVector(const Eigen::Vector2d& v) {
  return "[" + FormatNumber(v.x()) + ", " + FormatNumber(v.y()) + "]";
}

}  // namespace rangepose
