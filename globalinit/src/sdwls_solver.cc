// placeholder, being written
#include "rangepose/globalinit/sdwls_solver.h"
namespace rangepose {
bool SdWlsOptions::IsValid(std::string*) const { return true; }
SdWlsResult SolveSdWls(const std::vector<RangeMeasurement>&, const SdWlsOptions&) { SdWlsResult r; r.status = Status::Internal("not implemented yet"); return r; }
SdWlsResult SolveSdWls(const std::vector<RangeMeasurement>&, const Eigen::MatrixXd&, const SdWlsOptions&) { SdWlsResult r; r.status = Status::Internal("not implemented yet"); return r; }
int SdWlsStationaryPoints(const Matrix8d&, const SdWlsOptions&, std::vector<SdWlsStationaryPoint>*) { return -1; }
}
