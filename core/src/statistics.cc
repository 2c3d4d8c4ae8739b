#include "rangepose/core/statistics.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace rangepose {
namespace {

// P(a, x) and Q(a, x) = 1 - P(a, x): the power series of P (x < a + 1) or
// the continued fraction of Q (modified Lentz), both to double precision;
// the other is one minus it. The direct one is the smaller (or about
// 1/2), so each is accurate relative to its own size where it matters: P
// in the lower tail, Q in the upper one.
void RegularizedGamma(double a, double x, double* lower, double* upper) {
  if (!(x > 0.0)) {
    *lower = 0.0;
    *upper = 1.0;
    return;
  }
  if (std::isinf(x)) {
    *lower = 1.0;
    *upper = 0.0;
    return;
  }
  const double log_prefix = a * std::log(x) - x - std::lgamma(a);
  constexpr double kEpsilon = 1e-16;
  if (x < a + 1.0) {
    double term = 1.0 / a, sum = term;
    for (int k = 1; k < 10000; ++k) {
      term *= x / (a + k);
      sum += term;
      if (std::abs(term) < kEpsilon * std::abs(sum)) break;
    }
    *lower = std::min(1.0, sum * std::exp(log_prefix));
    *upper = 1.0 - *lower;
    return;
  }
  constexpr double kTiny = 1e-300;
  double b = x + 1.0 - a, c = 1.0 / kTiny, d = 1.0 / b, h = d;
  for (int k = 1; k < 10000; ++k) {
    const double an = -k * (k - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < kTiny) d = kTiny;
    c = b + an / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1.0) < kEpsilon) break;
  }
  *upper = std::min(1.0, std::exp(log_prefix) * h);
  *lower = std::max(0.0, 1.0 - std::exp(log_prefix) * h);
}

// Q(dof / 2, x / 2) = P(X > x).
double ChiSquareSurvival(double x, int dof) {
  double lower, upper;
  RegularizedGamma(0.5 * dof, 0.5 * x, &lower, &upper);
  return upper;
}

}  // namespace

double ChiSquareCdf(double x, int dof) {
  if (dof < 1 || std::isnan(x)) return std::numeric_limits<double>::quiet_NaN();
  double lower, upper;
  RegularizedGamma(0.5 * dof, 0.5 * x, &lower, &upper);
  return lower;
}

double ChiSquareQuantile(double p, int dof) {
  if (dof < 1 || !(p > 0.0 && p < 1.0)) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  // Bracket, then bisect: the CDF is monotone. Above the median the test is
  // on the upper tail, Q(x) > 1 - p (1 - p is exact there), which keeps the
  // relative accuracy for p near 1, where P(x) has run out of digits.
  const bool upper_tail = p > 0.5;
  const double tail = 1.0 - p;
  auto below = [&](double x) {
    return upper_tail ? ChiSquareSurvival(x, dof) > tail
                      : ChiSquareCdf(x, dof) < p;
  };
  double lo = 0.0, hi = dof + 10.0 * std::sqrt(2.0 * dof) + 10.0;
  while (below(hi)) {
    lo = hi;
    hi *= 2.0;
  }
  // Up to 1100 halvings: enough to reach the smallest double from hi.
  for (int it = 0; it < 1100 && hi - lo > 1e-14 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (below(mid) ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double TwoSidedNormalProbability(double q) {
  return std::erf(q / std::sqrt(2.0));
}

double TwoSidedNormalQuantile(double p) {
  if (!(p > 0.0 && p < 1.0)) return std::numeric_limits<double>::quiet_NaN();
  // erf(q / sqrt(2)) = p is monotone in q; 200 halvings reach machine
  // precision from [0, 40].
  double lo = 0.0, hi = 40.0;
  for (int it = 0; it < 200 && hi - lo > 0.0; ++it) {
    const double mid = 0.5 * (lo + hi);
    (TwoSidedNormalProbability(mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace rangepose
