// rangepose: numbers in messages and text output.
#ifndef RANGEPOSE_CORE_FORMAT_H_
#define RANGEPOSE_CORE_FORMAT_H_

#include <Eigen/Core>
#include <string>

namespace rangepose {

// The shortest of %.15g, %.16g and %.17g that reads back as `value` (so a
// message quotes exactly the number it was given).
std::string FormatNumber(double value);

// %.<significant_digits>g, for measured quantities in messages.
std::string FormatNumber(double value, int significant_digits);

// "[x, y]", each as FormatNumber(double).
std::string FormatVector(const Eigen::Vector2d& v);

}  // namespace rangepose

#endif  // RANGEPOSE_CORE_FORMAT_H_
