// rangepose: the CLI's estimation on a parsed problem, shared by the
// `rangepose` program and the Python binding's estimate_json, so that both
// give the same answer for the same document and flags.
//
// Nothing here throws or aborts.
#ifndef RANGEPOSE_CLI_SOLVE_H_
#define RANGEPOSE_CLI_SOLVE_H_

#include <string>

#include "estimate_io.h"
#include "json_io.h"
#include "rangepose/core/status.h"

namespace rangepose {
namespace cli {

// The CLI's flags that choose what runs (docs/format.md, "Flags").
struct SolveOptions {
  InitializerType initializer = InitializerType::kSdWls;  // --init
  bool refine = true;        // --refine=ceres (false: --refine=none)
  RefineOptions refinement;  // --loss, --loss_scale, --no_* (refine only)
};

// --refine=ceres: Estimate; --refine=none: the initializer alone (one stage,
// no covariance). Returns the failure, or Ok with *report holding an ok,
// ambiguous or unobservable result (ReportJson writes it).
Status SolveProblem(const Problem& problem, const SolveOptions& options,
                    Report* report);

// The whole program on an input document: parses `text`, solves, and writes
// the output document into *json (a report, or StatusJson of the failure).
// Returns the status whose ExitCode the program exits with.
Status SolveDocument(const std::string& text, const SolveOptions& options,
                     std::string* json);

}  // namespace cli
}  // namespace rangepose

#endif  // RANGEPOSE_CLI_SOLVE_H_
