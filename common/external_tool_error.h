// A program hoverlab runs on the user's behalf failed or is missing (QEMU or
// the cross compiler of the processor-in-the-loop run): not bad input and not
// a bug in hoverlab. The CLI prints it as an error and exits with status 1
// (cli/exit_status.h).
#pragma once

#include <stdexcept>
#include <string>

namespace hoverlab {

class ExternalToolError : public std::runtime_error {
 public:
  explicit ExternalToolError(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace hoverlab
