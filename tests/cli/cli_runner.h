// Runs the built hoverlab binary (HOVERLAB_CLI) for end-to-end tests and
// captures its exit status, stdout and stderr.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "tests/test_support.h"

namespace hoverlab::testing {

struct CliRun {
  int exit_status = -1;
  std::string out;
  std::string err;
};


// A scratch path unique to this test process.
inline std::string TempPath(const std::string& stem) {
  const char* dir = std::getenv("TMPDIR");
  return std::string(dir != nullptr ? dir : "/tmp") + "/hoverlab_cli_test_" + stem + "_" +
         std::to_string(::getpid());
}

// Any shell command line (for one that starts hoverlab itself, as mpirun does).
inline CliRun RunCommand(const std::string& command_line) {
  const std::string out_path = TempPath("stdout");
  const std::string err_path = TempPath("stderr");
  const std::string command = command_line + " >" + out_path + " 2>" + err_path;
  const int raw = std::system(command.c_str());
  CliRun run;
  run.exit_status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  run.out = Slurp(out_path);
  run.err = Slurp(err_path);
  std::remove(out_path.c_str());
  std::remove(err_path.c_str());
  return run;
}

inline CliRun RunCli(const std::string& arguments) { return RunCommand(std::string(HOVERLAB_CLI) + " " + arguments); }

}  // namespace hoverlab::testing
