// rangepose examples: command-line handling shared by the example programs.
//
// The examples define their flags with gflags' DEFINE_* macros but parse
// them here, so that a bad command line exits with status 2 (gflags' own
// parser exits with 1 and would also accept glog's flags), and --help lists
// only the program's own flags.
//
// Usage, in main():
//   bool help = false;
//   if (!rangepose::examples::ParseFlags(argc, argv, __FILE__, &help))
//     return 2;
//   if (help) {
//     rangepose::examples::PrintHelp("my_example", kUsage, __FILE__);
//     return 0;
//   }
#ifndef RANGEPOSE_EXAMPLES_COMMON_EXAMPLE_FLAGS_H_
#define RANGEPOSE_EXAMPLES_COMMON_EXAMPLE_FLAGS_H_

namespace rangepose {
namespace examples {

// Sets the flags defined in `source_file` (pass __FILE__) from the command
// line: "--name=value", "--name value", "--bool_flag", "--nobool_flag";
// "-h", "--help" and the like set *help. Prints the problem to stderr and
// returns false on an unknown flag, a missing or invalid value, or a
// positional argument.
bool ParseFlags(int argc, char** argv, const char* source_file, bool* help);

// "program: usage" then every flag defined in `source_file` with its type,
// description and default.
void PrintHelp(const char* program, const char* usage, const char* source_file);

}  // namespace examples
}  // namespace rangepose

#endif  // RANGEPOSE_EXAMPLES_COMMON_EXAMPLE_FLAGS_H_
