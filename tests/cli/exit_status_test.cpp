// The exit status and message main() gives each kind of error
// (cli/exit_status.h): bad input 2, a broken precondition 1 with a request to
// report it, anything else 1. The InternalError comes from a real
// HOVERLAB_CHECK, so the test covers the macro and the mapping together.
#include <gtest/gtest.h>

#include <exception>
#include <sstream>
#include <stdexcept>
#include <string>

#include "cli/exit_status.h"
#include "common/errors.h"
#include "common/file_io.h"

namespace hoverlab::cli {
namespace {

struct Reported {
  int status;
  std::string message;
};

Reported Report(const std::exception_ptr& error) {
  std::ostringstream err;
  const int status = ReportFailure(error, err);
  return {status, err.str()};
}

constexpr int kCheckLine = __LINE__ + 2;  // the line of the check below
void RequireRotorCount(int rotors) {
  HOVERLAB_CHECK(rotors >= 1, "at least one rotor");
}

std::exception_ptr BrokenPrecondition() {
  try {
    RequireRotorCount(0);
  } catch (...) {
    return std::current_exception();
  }
  ADD_FAILURE() << "HOVERLAB_CHECK did not throw";
  return std::make_exception_ptr(std::runtime_error("not reached"));
}

TEST(ExitStatus, InternalErrorIsStatusOneAndAsksForABugReport) {
  const Reported r = Report(BrokenPrecondition());
  EXPECT_EQ(r.status, 1);
  const std::string first_line = std::string("hoverlab: internal error: ") + __FILE__ + ":" +
                                 std::to_string(kCheckLine) +
                                 ": precondition 'rotors >= 1' failed: at least one rotor\n";
  EXPECT_EQ(r.message.substr(0, first_line.size()), first_line) << r.message;
  EXPECT_NE(r.message.find("please report it"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find(std::string("hoverlab ") + Version()), std::string::npos) << r.message;
}

TEST(ExitStatus, InputErrorIsStatusTwo) {
  const Reported r =
      Report(std::make_exception_ptr(InputError("f450.toml", 7, "rotors[2].thrust_coefficient", "must be > 0")));
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.message, "hoverlab: error: f450.toml:7: key 'rotors[2].thrust_coefficient': must be > 0\n");
}

TEST(ExitStatus, NumericalErrorIsStatusTwo) {
  const Reported r =
      Report(std::make_exception_ptr(NumericalError("not_stabilizable", "(A, B)", "mode 3 is uncontrollable")));
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.message, "hoverlab: error: (A, B): not_stabilizable: mode 3 is uncontrollable\n");
}

TEST(ExitStatus, OtherExceptionIsStatusOneWithoutABugReportRequest) {
  // E.g. gnuplot missing: a failure, but not necessarily a bug in hoverlab.
  const Reported r = Report(std::make_exception_ptr(std::runtime_error("gnuplot failed (status 127)")));
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.message, "hoverlab: internal error: gnuplot failed (status 127)\n");
}

TEST(ExitStatus, NonStandardExceptionIsStatusOne) {
  const Reported r = Report(std::make_exception_ptr(42));
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.message.rfind("hoverlab: internal error: ", 0), 0u) << r.message;
}

}  // namespace
}  // namespace hoverlab::cli
