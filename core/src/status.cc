#include "rangepose/core/status.h"

namespace rangepose {

const char* StatusCodeName(StatusCode code) {
  switch (code) {
    case StatusCode::kOk:
      return "ok";
    case StatusCode::kInvalidArgument:
      return "error";
    case StatusCode::kUnobservable:
      return "unobservable";
    case StatusCode::kAmbiguous:
      return "ambiguous";
    case StatusCode::kSolverFailure:
      return "solver_failure";
    case StatusCode::kInternal:
      return "internal_error";
  }
  return "unknown";
}

std::string Status::ToString() const {
  if (ok()) return "ok";
  return std::string(StatusCodeName(code_)) + ": " + message_;
}

}  // namespace rangepose
