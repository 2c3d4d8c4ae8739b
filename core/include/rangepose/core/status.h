// rangepose: status returned by every call that can fail on user or sensor
// input. Bad input never aborts the process; it produces a Status whose
// message says what is wrong and what to do.
#ifndef RANGEPOSE_CORE_STATUS_H_
#define RANGEPOSE_CORE_STATUS_H_

#include <string>
#include <utility>

namespace rangepose {

enum class StatusCode {
  kOk = 0,
  // The input is malformed or out of range (the message names the field).
  kInvalidArgument,
  // The input is valid but does not determine the full pose.
  kUnobservable,
  // Several poses explain the input almost equally well (the result lists
  // them, best first); the single best pose is not a safe answer.
  kAmbiguous,
  // A numerical solver failed on valid input.
  kSolverFailure,
  // A broken invariant inside rangepose; please report it.
  kInternal,
};

// Lower-case name used in JSON output: "ok", "error", "unobservable", ...
const char* StatusCodeName(StatusCode code);

class Status {
 public:
  Status() = default;  // OK.
  Status(StatusCode code, std::string message)
      : code_(code), message_(std::move(message)) {}

  static Status Ok() { return Status(); }
  static Status InvalidArgument(std::string message) {
    return Status(StatusCode::kInvalidArgument, std::move(message));
  }
  static Status Unobservable(std::string message) {
    return Status(StatusCode::kUnobservable, std::move(message));
  }
  static Status Ambiguous(std::string message) {
    return Status(StatusCode::kAmbiguous, std::move(message));
  }
  static Status SolverFailure(std::string message) {
    return Status(StatusCode::kSolverFailure, std::move(message));
  }
  static Status Internal(std::string message) {
    return Status(StatusCode::kInternal, std::move(message));
  }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "ok" or "<code name>: <message>".
  std::string ToString() const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

}  // namespace rangepose

#endif  // RANGEPOSE_CORE_STATUS_H_
