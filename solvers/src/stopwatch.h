// rangepose internal: wall-clock seconds for the stages' diagnostics.
#ifndef RANGEPOSE_SOLVERS_SRC_STOPWATCH_H_
#define RANGEPOSE_SOLVERS_SRC_STOPWATCH_H_

#include <chrono>

namespace rangepose {
namespace internal {

class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  // Seconds since construction.
  double Seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                         start_)
        .count();
  }

 private:
  std::chrono::steady_clock::time_point start_;
};

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_SOLVERS_SRC_STOPWATCH_H_
