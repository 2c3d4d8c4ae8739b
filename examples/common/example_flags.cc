#include "example_flags.h"

#include <gflags/gflags.h>

#include <cstdio>
#include <string>
#include <vector>

namespace rangepose {
namespace examples {
namespace {

// Our own flags (not glog's or gflags' built-in ones).
bool IsOurFlag(const std::string& name, const char* source_file,
               gflags::CommandLineFlagInfo* info) {
  return gflags::GetCommandLineFlagInfo(name.c_str(), info) &&
         info->filename == source_file;
}

}  // namespace

void PrintHelp(const char* program, const char* usage,
               const char* source_file) {
  std::printf("%s: %s\n\nFlags:\n", program, usage);
  std::vector<gflags::CommandLineFlagInfo> flags;
  gflags::GetAllFlags(&flags);
  for (const gflags::CommandLineFlagInfo& info : flags) {
    if (info.filename != source_file) continue;
    std::string default_value = info.default_value;
    if (info.type == "double") {
      char buffer[32];
      std::snprintf(buffer, sizeof(buffer), "%g",
                    std::stod(info.default_value));
      default_value = buffer;
    }
    std::printf("  --%s (%s)\n      %s Default: %s.\n", info.name.c_str(),
                info.type.c_str(), info.description.c_str(),
                default_value.c_str());
  }
}

namespace {

bool IsHelpFlag(const std::string& arg) {
  for (const char* name : {"-h", "-help", "--help", "-helpshort", "--helpshort",
                           "-helpfull", "--helpfull", "-?"}) {
    if (arg == name) return true;
  }
  return false;
}

}  // namespace

bool ParseFlags(int argc, char** argv, const char* source_file, bool* help) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (IsHelpFlag(arg)) {
      *help = true;
      continue;
    }
    if (arg.size() < 2 || arg[0] != '-' || arg == "--") {
      std::fprintf(stderr, "unexpected argument \"%s\" (see --help)\n",
                   arg.c_str());
      return false;
    }
    const std::string body = arg.substr(arg[1] == '-' ? 2 : 1);
    const size_t eq = body.find('=');
    std::string name = body.substr(0, eq);
    gflags::CommandLineFlagInfo info;
    bool negated = false;
    if (!IsOurFlag(name, source_file, &info)) {
      if (eq == std::string::npos && name.rfind("no", 0) == 0 &&
          IsOurFlag(name.substr(2), source_file, &info) &&
          info.type == "bool") {
        negated = true;
        name = name.substr(2);
      } else {
        std::fprintf(stderr, "unknown flag \"%s\" (see --help)\n", arg.c_str());
        return false;
      }
    }
    std::string value;
    if (eq != std::string::npos) {
      value = body.substr(eq + 1);
    } else if (info.type == "bool") {
      value = negated ? "false" : "true";
    } else if (i + 1 < argc) {
      value = argv[++i];
    } else {
      std::fprintf(stderr, "--%s needs a value (see --help)\n", name.c_str());
      return false;
    }
    if (gflags::SetCommandLineOption(name.c_str(), value.c_str()).empty()) {
      std::fprintf(stderr, "--%s=%s: not a valid %s\n", name.c_str(),
                   value.c_str(), info.type.c_str());
      return false;
    }
  }
  return true;
}

}  // namespace examples
}  // namespace rangepose
