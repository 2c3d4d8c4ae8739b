// rangepose internal: the heading-grid initializer. For each of
// tunables::kGridHeadings headings, the translation from the weighted linear
// least squares of the squared distances (docs/math.md, eq. 2 squared):
// |p|^2 + 2 p^T w_i + |w_i|^2 = z_i^2 with w_i = C v_i - u_i, linear in
// (p, |p|^2). It seeds the refinement when SD-WLS fails numerically on
// nearly degenerate motion, and backs up the polynomial solver in start
// selection.
#ifndef RANGEPOSE_SOLVERS_SRC_HEADING_GRID_H_
#define RANGEPOSE_SOLVERS_SRC_HEADING_GRID_H_

#include "rangepose/solvers/estimator.h"

namespace rangepose {
namespace internal {

// Stage "heading_grid": its candidates are the grid poses, lowest grid cost
// first (all marked as minima); pose and cost are the best one's. No
// candidates when no heading gave a finite solution. `seconds` is left 0.
EstimateStage HeadingGridStage(const EstimationProblem& problem);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_HEADING_GRID_H_
