#include "example_output.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <thread>

namespace rangepose {
namespace examples {
namespace {

uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

}  // namespace

uint64_t TrialSeed(uint64_t base_seed, int trial) {
  return SplitMix64(SplitMix64(base_seed) ^ static_cast<uint64_t>(trial));
}

double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const double pos = q * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] +
         (pos - static_cast<double>(lo)) * (values[hi] - values[lo]);
}

Quartiles ComputeQuartiles(const std::vector<double>& values) {
  Quartiles q;
  q.q25 = Quantile(values, 0.25);
  q.median = Quantile(values, 0.5);
  q.q75 = Quantile(values, 0.75);
  return q;
}

double Percent(int count, int total) {
  return total > 0 ? 100.0 * count / total
                   : std::numeric_limits<double>::quiet_NaN();
}

bool MakeDirectories(const std::string& path) {
  std::string partial;
  std::stringstream stream(path);
  std::string part;
  if (!path.empty() && path[0] == '/') partial = "/";
  while (std::getline(stream, part, '/')) {
    if (part.empty()) continue;
    partial += part + "/";
    if (::mkdir(partial.c_str(), 0755) != 0 && errno != EEXIST) return false;
  }
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

bool IsNonEmptyFile(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode) &&
         st.st_size > 0;
}

bool HasQuote(const std::string& s) {
  return s.find('\'') != std::string::npos || s.find('"') != std::string::npos;
}

bool GnuplotAvailable(const std::string& gnuplot) {
  if (gnuplot.find('/') != std::string::npos) {
    return ::access(gnuplot.c_str(), X_OK) == 0;
  }
  const std::string command = "command -v '" + gnuplot + "' >/dev/null 2>&1";
  return std::system(command.c_str()) == 0;
}

double RunInParallel(size_t total, int threads, bool progress, const char* unit,
                     const std::function<void(size_t)>& job) {
  std::atomic<size_t> next{0}, done{0};
  auto worker = [&]() {
    for (;;) {
      const size_t j = next.fetch_add(1);
      if (j >= total) return;
      job(j);
      done.fetch_add(1);
    }
  };
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::thread> pool;
  for (int k = 0; k < threads; ++k) pool.emplace_back(worker);

  const bool bar = progress && ::isatty(STDERR_FILENO);
  while (bar && done.load() < total) {
    const size_t d = done.load();
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
            .count();
    const int width = 40;
    const int filled = static_cast<int>(width * d / total);
    const std::string hashes(filled, '#'), dots(width - filled, '.');
    const double eta = d > 0 ? elapsed * (total - d) / d : 0.0;
    std::fprintf(stderr, "\r[%s%s] %3d%%  %zu/%zu %s  %.0f s, ETA %.0f s ",
                 hashes.c_str(), dots.c_str(),
                 static_cast<int>(100 * d / total), d, total, unit, elapsed,
                 eta);
    std::fflush(stderr);
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  for (std::thread& t : pool) t.join();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  if (bar) {
    std::fprintf(stderr, "\r[%s] 100%%  %zu/%zu %s  %.0f s%12s\n",
                 std::string(40, '#').c_str(), total, total, unit, seconds, "");
  }
  return seconds;
}

}  // namespace examples
}  // namespace rangepose
