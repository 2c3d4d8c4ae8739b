#include "rangepose/globalinit/linear_five_distance.h"

namespace rangepose {

LinearFiveDistanceResult SolveLinearFiveDistance(
    const std::vector<RangeMeasurement>& measurements) {
  (void)measurements;
  LinearFiveDistanceResult result;
  result.status = Status::Internal("not implemented yet");
  return result;
}

}  // namespace rangepose
