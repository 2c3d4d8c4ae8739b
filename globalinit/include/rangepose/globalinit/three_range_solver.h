// rangepose: the minimal problem, three ranges (Trawny & Roumeliotis, ICRA
// 2010, after eq. 2: with N = 3 the noise-free system (2a-b) has a discrete
// set of 6 possibly complex solutions; docs/math.md, "Minimal problem").
//
// SolveThreeRanges returns every real pose (p, theta) of frame {2} in frame
// {1} that satisfies the three range equations (eq. 1, 3) exactly,
//   |p + C(theta) v_i - u_i| = z_i,  i = 1, 2, 3.
// Eliminating p (Cramer's rule on the differences of the squared equations
// 2a) leaves a real trigonometric polynomial f of degree 3 in theta, i.e. a
// degree-6 polynomial in e^{i theta}. Its real roots are found as those of a
// degree-6 polynomial in t = tan((theta - theta_0) / 2), with theta_0 + pi
// placed where |f| is largest, so no heading (theta = pi included) is
// singular. At most kMaxThreeRangeSolutions = 6 real poses. Each root is
// polished by Newton steps on the three equations and kept only if they hold
// to a relative 1e-9. The sigmas are not used (the equations are exact). The
// derivation is in src/three_range_solver.cc.
// This is the hypothesis generator of the outlier rejection stage
// (outlier_rejection.h; the paper's Sec. V, footnote 2: RANSAC with the
// solutions of the minimal problem).
//
// Usage:
//   std::vector<rangepose::Pose2> poses;
//   rangepose::Status s =
//       rangepose::SolveThreeRanges(ms[i], ms[j], ms[k], &poses);
//   if (s.ok()) for (const rangepose::Pose2& pose : poses) Score(pose);
#ifndef RANGEPOSE_GLOBALINIT_THREE_RANGE_SOLVER_H_
#define RANGEPOSE_GLOBALINIT_THREE_RANGE_SOLVER_H_

#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"

namespace rangepose {

// The number of complex solutions of the generic three-range problem (the
// degree of the polynomial in e^{i theta}); never more real ones.
constexpr int kMaxThreeRangeSolutions = 6;

// Clears *poses and fills it with every real solution (0 to 6, distinct,
// headings wrapped to (-pi, pi]). Returns ok even when there is no real
// solution (inconsistent ranges, e.g. from noise or an outlier).
// Errors (then *poses is empty, never NaN):
//  - kInvalidArgument: poses is null, a u or v is not finite, or a range is
//    not finite and > 0;
//  - kUnobservable: the heading is not determined: one robot's three
//    positions coincide, or the eliminated polynomial vanishes identically
//    (a continuum of solutions);
//  - kSolverFailure: degenerate geometry for this elimination: the
//    differences of the squared range equations (second minus first, third
//    minus first) are linearly dependent in p for every heading (e.g. both
//    robots' positions collinear with the same spacing ratios); the solutions,
//    if finite, are not computed.
Status SolveThreeRanges(const RangeMeasurement& a, const RangeMeasurement& b,
                        const RangeMeasurement& c, std::vector<Pose2>* poses);

}  // namespace rangepose

#endif  // RANGEPOSE_GLOBALINIT_THREE_RANGE_SOLVER_H_
