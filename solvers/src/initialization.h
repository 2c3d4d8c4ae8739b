// rangepose internal, pipeline stages "initialization" (pass 1) and "second
// pass" (docs/pipeline.md).
#ifndef RANGEPOSE_SOLVERS_SRC_INITIALIZATION_H_
#define RANGEPOSE_SOLVERS_SRC_INITIALIZATION_H_

#include <vector>

#include "rangepose/core/status.h"
#include "rangepose/solvers/estimator.h"

namespace rangepose {
namespace internal {

// Pass 1: the initial relative pose from options.initializer. kSdWls is the
// global optimum of (13) with range noise only (Sec. IV); when it fails
// numerically, or finds only saddles, the heading grid seeds the refinement
// (after the SD-WLS stage in the second case). kLinear, kGiven and kCustom
// give one pose, whose SD-WLS cost (13) is reported. Appends the stage(s)
// to `stages`; the last one holds the answer.
Status InitializePose(const EstimationProblem& problem,
                      const EstimatorOptions& options,
                      std::vector<EstimateStage>* stages);

// Pass 2 (Sec. VI): SD-WLS again with the odometry uncertainty propagated
// along both chains and folded into R'_eff, relinearised at `pose` (pass
// 1's answer). Stage "sdwls_relinearized"; false (and no stage) when it
// fails, and pass 1's answer stands.
bool SecondPass(const EstimationProblem& problem,
                const EstimatorOptions& options, const Pose2& pose,
                EstimateStage* stage);

// An SD-WLS result as a stage.
EstimateStage SdWlsStage(const char* name, const SdWlsResult& result,
                         double seconds);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_INITIALIZATION_H_
