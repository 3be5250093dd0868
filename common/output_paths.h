// Output paths hoverlab may write: it replaces only what it made.
//
// A directory output (a report, generated headers, `run`'s whole set) is
// built in a hidden staging directory beside the target and swapped in whole
// by Commit(), with SIGINT and SIGTERM blocked for the two renames. Before
// any work starts, the target must be absent, an empty directory, or a
// directory that carries hoverlab's marker file (kOutputMarker) from an
// earlier run; anything else (a user's directory, a regular file, a symbolic
// link) is refused with InputError and left byte for byte. An interrupted
// run (Ctrl-C, SIGTERM) removes its staging directory and leaves the
// previous outputs as they were (InstallInterruptCleanup).
//
// A file output (gains.json, a linearised model) may replace only a JSON
// file hoverlab wrote (it carries "hoverlab_version"); CheckReplaceableFile
// refuses anything else before the work starts.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace hoverlab {

// The marker file in every directory hoverlab writes whole.
inline constexpr const char* kOutputMarker = ".hoverlab-output";

// Removes trailing separators and makes the path absolute and lexically
// normal, so "report/", "./report" and "/abs/report" name the same target.
std::filesystem::path NormalOutputPath(const std::string& path);

class OutputDirectory {
 public:
  // Checks that `path` may be replaced (see above) and creates the staging
  // directory; `option` names the command-line option in messages
  // ("--report"), `kind` is written into the marker ("report", "codegen",
  // "run"). A directory of another kind is refused too (codegen does not
  // replace a run's set), and so is one that holds any of `inputs`, the
  // files the command reads. Throws InputError (exit 2) when the target
  // belongs to someone else or cannot be created.
  OutputDirectory(const std::string& path, const std::string& option, const std::string& kind,
                  const std::vector<std::string>& inputs = {});
  // Removes the staging directory (and any parent directories the
  // constructor created) unless Commit() succeeded.
  ~OutputDirectory();
  OutputDirectory(const OutputDirectory&) = delete;
  OutputDirectory& operator=(const OutputDirectory&) = delete;

  // Where to write the new contents (exists, empty but for the marker).
  const std::filesystem::path& staging() const { return staging_; }
  const std::filesystem::path& target() const { return target_; }

  // Swaps the staging directory in place of the target and removes the old
  // contents. Re-checks ownership first (the target may have changed during
  // the run). Throws InputError when the swap cannot be made; the previous
  // target is then back in place.
  void Commit();

 private:
  std::filesystem::path target_, staging_;
  std::string option_, kind_;
  std::filesystem::path created_parent_;  // outermost parent we created, empty if none
  int slot_ = -1;                         // interrupt-cleanup registration
  bool committed_ = false;
};

// Throws InputError (naming `option` and `path`) unless `path` is absent in
// an existing directory, or a regular JSON file written by hoverlab.
void CheckReplaceableFile(const std::string& path, const std::string& option);

// The same for a text output (a flight-stack parameter file): replaceable when absent or when its
// first 4 KiB contain `marker`, the line hoverlab writes into its header. `example` is a file
// name suggested in messages.
void CheckReplaceableTextFile(const std::string& path, const std::string& option, const std::string& marker,
                              const std::string& example);

// Installs SIGINT/SIGTERM handlers that remove every live staging directory
// (and temporary file of WriteFileAtomic) and then end the process with the
// signal's usual status. Call once, early in main().
void InstallInterruptCleanup();

// Registers a path the interrupt handler removes (rm -rf); returns a slot
// for UnregisterInterruptCleanup, or -1 when the table is full (then the
// path is simply not cleaned on interrupt). Paths longer than the handler's
// buffer are not registered.
int RegisterInterruptCleanup(const std::string& path);
void UnregisterInterruptCleanup(int slot);

}  // namespace hoverlab
