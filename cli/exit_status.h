// How the hoverlab command reports an error that reached main(), and the exit
// status it returns (docs/architecture.md, "Errors and outputs"):
//   InputError, NumericalError  -> "hoverlab: error: ...", exit status 2 (bad input);
//   ExternalToolError           -> "hoverlab: error: ...", exit status 1 (QEMU or the
//                                  cross compiler failed);
//   InternalError               -> "hoverlab: internal error: FILE:LINE: precondition
//                                  'COND' failed: ...", a request to report the bug,
//                                  exit status 1;
//   any other exception         -> "hoverlab: internal error: ...", exit status 1.
// Usage errors (CLI::ParseError) need the CLI::App and stay in main().
#pragma once

#include <exception>
#include <ostream>

namespace hoverlab::cli {

// Writes the message for `error` (non-null) to `err` and returns the exit status.
int ReportFailure(const std::exception_ptr& error, std::ostream& err);

}  // namespace hoverlab::cli
