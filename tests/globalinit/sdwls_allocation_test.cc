// Heap allocations of the SD-WLS solver, counted by replacing the global
// operator new in this test binary.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include "../../globalinit/src/sdwls_kernel.h"
#include "rangepose/core/validation.h"
#include "rangepose/globalinit/sdwls_solver.h"
#include "rangepose/globalinit/squared_distance_model.h"
#include "rangepose/testing/instances.h"

// The replacements below pair malloc with free; GCC cannot see that the
// global operator new is one of them.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace {
std::atomic<long> g_allocations{0};
std::atomic<size_t> g_largest{0};
}  // namespace

void* operator new(size_t size) {
  ++g_allocations;
  size_t largest = g_largest.load();
  while (size > largest && !g_largest.compare_exchange_weak(largest, size)) {
  }
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }

namespace rangepose {
namespace {

struct Counter {
  Counter() : start(g_allocations.load()) { g_largest = 0; }
  long count() const { return g_allocations.load() - start; }
  long start;
};

// The kernel (template fill, elimination, the real-root path and the full
// 28 x 28 eigen-decomposition) allocates nothing once its per-thread
// template storage exists.
TEST(AllocationTest, KernelMakesNoHeapAllocation) {
  constexpr int kN = internal::kSdWlsBasisSize;
  double re[kN], im[kN], vre[kN * kN], vim[kN * kN];
  for (const bool real_only : {true, false}) {
    // For the real-root path, an instance where it needs no fallback (so
    // that its own code runs to the end).
    Matrix8d M;
    bool full = real_only;  // enters the loop once at least
    for (int seed = 5; seed < 50 && full == real_only; ++seed) {
      testing::InstanceOptions opt;
      opt.num_measurements = 8;
      const testing::Instance inst = testing::GenerateInstance(opt, seed);
      M = SdWlsDataMatrix(inst.measurements);
      M /= M.cwiseAbs().maxCoeff();
      ASSERT_GT(internal::SdWlsActionRoots(M.data(), 5e-2, real_only, re, im,
                                           vre, vim, &full),
                0);
    }
    ASSERT_EQ(full, !real_only);
    const Counter counter;
    for (int k = 0; k < 10; ++k) {
      ASSERT_GT(internal::SdWlsActionRoots(M.data(), 5e-2, real_only, re, im,
                                           vre, vim, &full),
                0);
    }
    EXPECT_EQ(counter.count(), 0) << "real_only " << real_only;
  }
}

// SolveSdWls: no allocation reaches glibc's mmap threshold (128 KiB), so its
// time does not depend on the allocator's history; the small ones are
// counted (information).
TEST(AllocationTest, SolveSdWlsMakesNoLargeAllocation) {
  for (int n : {3, 5, 10, 100, 1000}) {
    testing::InstanceOptions opt;
    opt.num_measurements = n;
    const testing::Instance inst = testing::GenerateInstance(opt, 7);
    ASSERT_TRUE(SolveSdWls(inst.measurements).status.ok());
    const Counter counter;
    const SdWlsResult r = SolveSdWls(inst.measurements);
    ASSERT_TRUE(r.status.ok());
    std::printf("[ allocations ] N = %d: %ld allocations, largest %zu bytes\n",
                n, counter.count(), g_largest.load());
    EXPECT_LT(g_largest.load(), size_t{128} * 1024) << "N " << n;
  }
}

// Validation of valid input allocates nothing: its messages are built only
// on failure.
TEST(AllocationTest, ValidationMakesNoAllocation) {
  testing::InstanceOptions opt;
  opt.num_measurements = 1000;
  const testing::Instance inst = testing::GenerateInstance(opt, 11);
  const Counter counter;
  EXPECT_TRUE(ValidateMeasurements(inst.measurements).ok());
  EXPECT_TRUE(ValidateMeasurements(inst.measurements, 3, false).ok());
  EXPECT_TRUE(CheckRotationObservable(inst.measurements).ok());
  EXPECT_EQ(counter.count(), 0);
  // The messages are still there on failure.
  std::vector<RangeMeasurement> bad(inst.measurements);
  bad[7].sigma = 1e20;
  EXPECT_EQ(ValidateMeasurements(bad).message().rfind(
                "measurements[7].sigma: must be between ", 0),
            0u)
      << ValidateMeasurements(bad).message();
}

// SolveSdWls makes no per-measurement allocation: N = 1000 allocates about
// as often as N = 10 (the 2N validation strings are gone).
TEST(AllocationTest, SolveSdWlsAllocationsDoNotGrowWithN) {
  long counts[2];
  const int sizes[2] = {10, 1000};
  for (int k = 0; k < 2; ++k) {
    testing::InstanceOptions opt;
    opt.num_measurements = sizes[k];
    const testing::Instance inst = testing::GenerateInstance(opt, 13);
    ASSERT_TRUE(SolveSdWls(inst.measurements).status.ok());
    const Counter counter;
    ASSERT_TRUE(SolveSdWls(inst.measurements).status.ok());
    counts[k] = counter.count();
  }
  std::printf("[ allocations ] N = 10: %ld, N = 1000: %ld\n", counts[0],
              counts[1]);
  EXPECT_LT(counts[1], counts[0] + 20);
}

}  // namespace
}  // namespace rangepose
