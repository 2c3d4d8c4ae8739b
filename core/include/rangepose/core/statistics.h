// rangepose: the distribution quantiles behind the pipeline's tests
// (inlier bounds, goodness of fit, ambiguity, 3-sigma regions).
#ifndef RANGEPOSE_CORE_STATISTICS_H_
#define RANGEPOSE_CORE_STATISTICS_H_

namespace rangepose {

// P(X <= x) for X ~ chi-square with `dof` >= 1 degrees of freedom: the
// regularized lower incomplete gamma function P(dof / 2, x / 2).
double ChiSquareCdf(double x, int dof);

// The p-quantile of chi-square with `dof` >= 1 degrees of freedom, p in
// (0, 1), to a relative accuracy of about 1e-12. NaN outside that domain.
double ChiSquareQuantile(double p, int dof);

// q with P(|X| <= q) = p for a standard normal X (the two-sided bound of a
// whitened residual), p in (0, 1); NaN outside.
double TwoSidedNormalQuantile(double p);

// P(|X| <= q) for a standard normal X: erf(q / sqrt(2)).
double TwoSidedNormalProbability(double q);

}  // namespace rangepose

#endif  // RANGEPOSE_CORE_STATISTICS_H_
