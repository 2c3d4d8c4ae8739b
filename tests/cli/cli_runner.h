// Header-only test helper: runs the rangepose executable (RANGEPOSE_CLI_PATH,
// defined by tests/cli/CMakeLists.txt) with some flags and returns its exit
// code and output, through a scratch directory of the test process.
//
//   ASSERT_EQ(std::system(("mkdir -p " + cli_test::Dir()).c_str()), 0);
//   const cli_test::CliRun r = cli_test::RunCli("--input=" + path);
//   const cli_test::CliRun s = cli_test::RunCli("--input=-", path);  // stdin
#ifndef RANGEPOSE_TESTS_CLI_CLI_RUNNER_H_
#define RANGEPOSE_TESTS_CLI_CLI_RUNNER_H_

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

namespace rangepose {
namespace cli_test {

// $TMPDIR (or /tmp)/rangepose_cli_test_<pid>: one per test process, so test
// programs run in parallel (ctest -j) do not share it. The caller creates
// and removes it.
inline std::string Dir() {
  const char* tmp = std::getenv("TMPDIR");
  return std::string(tmp != nullptr ? tmp : "/tmp") + "/rangepose_cli_test_" +
         std::to_string(::getpid());
}

struct CliRun {
  int exit_code = -1;  // -1 when the program did not exit normally
  std::string output;  // what it wrote to --output (Dir()/out.json)
};

// Runs `RANGEPOSE_CLI_PATH flags --output=Dir()/out.json`, stderr
// discarded; with `stdin_path`, standard input is read from that file.
// `flags` goes through the shell: quote paths with spaces.
inline CliRun RunCli(const std::string& flags,
                     const std::string& stdin_path = "") {
  const std::string out = Dir() + "/out.json";
  std::string cmd = std::string(RANGEPOSE_CLI_PATH) + " " + flags +
                    " --output=" + out + " 2>/dev/null";
  if (!stdin_path.empty()) cmd += " <'" + stdin_path + "'";
  const int status = std::system(cmd.c_str());
  CliRun r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(out);
  std::stringstream ss;
  ss << in.rdbuf();
  r.output = ss.str();
  std::remove(out.c_str());
  return r;
}

}  // namespace cli_test
}  // namespace rangepose

#endif  // RANGEPOSE_TESTS_CLI_CLI_RUNNER_H_
