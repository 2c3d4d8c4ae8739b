// rangepose: the linear 5-distance method of Zhou & Roumeliotis (T-RO 2008),
// the baseline of Trawny & Roumeliotis (ICRA 2010).
//
// With the frames shifted so that u_1 = v_1 = 0, |p| = z_1 and
// p = z_1 [cos t, sin t]. Each measurement i >= 2 gives one equation linear in
//   y = [cos phi, sin phi, cos t, sin t, cos(t - phi), sin(t - phi), 1].
// N = 5: the 4 x 7 system has a 3-dimensional null space; N > 5: the null
// space is taken from the three smallest right singular vectors of the
// stacked (N - 1) x 7 system. Writing y = l1 b1 + l2 b2 + l3 b3 with the last
// entry 1, the five constraints on y (three unit-norm pairs and the
// cos/sin identities of t - phi) are linear in [l1^2, l2^2, l1 l2, l1, l2]:
// one 5 x 5 linear solve. Exact without noise; with noise it neither weights
// the data nor minimises a statistical cost (the sigmas are not used).
#ifndef RANGEPOSE_GLOBALINIT_LINEAR_FIVE_DISTANCE_H_
#define RANGEPOSE_GLOBALINIT_LINEAR_FIVE_DISTANCE_H_

#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/core/types.h"

namespace rangepose {

struct LinearFiveDistanceResult {
  Status status;
  Pose2 pose;  // frame {2} in frame {1} (valid when status ok).
  // Condition number of the 5 x 5 solve; large means the geometry is weak.
  double condition_number = 0.0;
};

// Needs N >= 5 measurements; the first one anchors the shifted frames.
LinearFiveDistanceResult SolveLinearFiveDistance(
    const std::vector<RangeMeasurement>& measurements);

}  // namespace rangepose

#endif  // RANGEPOSE_GLOBALINIT_LINEAR_FIVE_DISTANCE_H_
