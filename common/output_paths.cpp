#include "common/output_paths.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <vector>

#include "common/errors.h"
#include "common/file_io.h"

namespace hoverlab {

namespace fs = std::filesystem;

namespace {

// ---- interrupt cleanup: a fixed table the signal handler can read safely ----

constexpr int kCleanupSlots = 16;
constexpr std::size_t kCleanupPathMax = 4096;
char cleanup_paths[kCleanupSlots][kCleanupPathMax];
std::atomic<int> cleanup_state[kCleanupSlots];  // 0 free, 1 being written, 2 live
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler reads these atomics");

void RemoveTree(char* path) {
  // fork and execv are async-signal-safe; rm -rf is the one tool that removes
  // a tree without allocating in this process.
  const pid_t child = ::fork();
  if (child == 0) {
    char rm[] = "rm", flags[] = "-rf", end[] = "--";
    char* argv[] = {rm, flags, end, path, nullptr};
    ::execv("/bin/rm", argv);
    ::_exit(127);
  }
  if (child > 0) {
    int status = 0;
    while (::waitpid(child, &status, 0) < 0 && errno == EINTR) {
    }
  }
}

void OnInterrupt(int signal_number) {
  const int saved_errno = errno;
  for (int i = 0; i < kCleanupSlots; ++i) {
    if (cleanup_state[i].load() == 2) RemoveTree(cleanup_paths[i]);
  }
  errno = saved_errno;
  // SA_RESETHAND restored the default action; SA_NODEFER lets it act now.
  ::raise(signal_number);
}

// RAII: SIGINT and SIGTERM held back while a swap is half done.
class InterruptsHeld {
 public:
  InterruptsHeld() {
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set, &previous_);
  }
  ~InterruptsHeld() { pthread_sigmask(SIG_SETMASK, &previous_, nullptr); }
  InterruptsHeld(const InterruptsHeld&) = delete;
  InterruptsHeld& operator=(const InterruptsHeld&) = delete;

 private:
  sigset_t previous_;
};

// ---- ownership ----

[[noreturn]] void Refuse(const fs::path& target, const std::string& option, const std::string& why) {
  throw InputError(target.string(), 0, option, why);
}

// Relative paths of everything under `dir` (directories end with '/').
std::vector<std::string> Entries(const fs::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, fs::directory_options::none, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    std::string rel = fs::relative(it->path(), dir, ec).generic_string();
    if (it->is_directory(ec) && !it->is_symlink(ec)) rel += "/";
    out.push_back(rel);
  }
  if (ec) throw std::system_error(ec);
  std::sort(out.begin(), out.end());
  return out;
}

// The entries a marker lists (one per line after the header lines); empty
// set with `valid` false when the file is not a marker.
std::set<std::string> MarkerEntries(const fs::path& marker, bool& valid, std::string* kind = nullptr) {
  std::ifstream in(marker);
  std::string line;
  valid = static_cast<bool>(std::getline(in, line)) && line.rfind("hoverlab-output 1", 0) == 0;
  std::set<std::string> out;
  while (valid && std::getline(in, line)) {
    if (line.rfind("  ", 0) == 0) out.insert(line.substr(2));
    if (kind != nullptr && line.rfind("kind: ", 0) == 0) *kind = line.substr(6);
  }
  return out;
}

void CheckReplaceableDirectory(const fs::path& target, const std::string& option, const std::string& kind) {
  std::error_code ec;
  const fs::file_status status = fs::symlink_status(target, ec);
  if (status.type() == fs::file_type::not_found) return;
  if (ec) Refuse(target, option, "cannot inspect the output path: " + ec.message());
  if (status.type() == fs::file_type::symlink) {
    Refuse(target, option,
           "is a symbolic link; hoverlab does not replace links: give the path of a new directory");
  }
  if (status.type() != fs::file_type::directory) {
    Refuse(target, option,
           "exists and is a file, not a directory hoverlab made; refusing to replace it (it is left as it was): "
           "give the path of a new directory");
  }
  // Top level first: a user's directory (perhaps their home) is never walked.
  std::vector<std::string> top;
  for (auto it = fs::directory_iterator(target, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) {
    top.push_back(it->path().filename().string());
  }
  if (ec) Refuse(target, option, "cannot read the existing directory: " + ec.message());
  if (top.empty()) return;
  bool valid = false;
  std::string made_by;
  const std::set<std::string> ours = MarkerEntries(target / kOutputMarker, valid, &made_by);
  if (valid && made_by != kind) {
    Refuse(target, option,
           "was written by hoverlab as a '" + made_by + "' output; this command writes a '" + kind +
               "' output and replaces only its own kind (it is left as it was): give another path");
  }
  if (!valid) {
    std::sort(top.begin(), top.end());
    std::string sample;
    for (std::size_t i = 0; i < top.size() && i < 3; ++i) sample += (i ? ", '" : "'") + top[i] + "'";
    Refuse(target, option,
           "exists, holds " + std::to_string(top.size()) + " entr" + (top.size() == 1 ? "y" : "ies") + " (" +
               sample + (top.size() > 3 ? ", ..." : "") + ") and no " + kOutputMarker +
               " marker: hoverlab did not make this directory and will not replace it (it is left as it was); "
               "give the path of a new or empty directory, or one an earlier hoverlab run wrote");
  }
  std::vector<std::string> entries;
  try {
    entries = Entries(target);
  } catch (const std::system_error& e) {
    Refuse(target, option, std::string("cannot read the existing directory: ") + e.code().message());
  }
  for (const std::string& e : entries) {
    if (e == kOutputMarker || ours.count(e)) continue;
    Refuse(target, option,
           "was written by hoverlab but now also holds '" + e +
               "', which hoverlab did not write; refusing to replace the directory (it is left as it was): "
               "move that file out, or give another path");
  }
}

void WriteMarker(const fs::path& dir, const std::string& kind, bool final_list) {
  std::ostringstream text;
  text << "hoverlab-output 1\n"
       << "kind: " << kind << "\n"
       << "Written by hoverlab " << Version()
       << ". hoverlab replaces this directory whole on its next run with this path;\n"
       << "it refuses to if the directory holds anything not listed below. Entries:\n";
  if (final_list) {
    for (const std::string& e : Entries(dir)) {
      if (e != kOutputMarker) text << "  " << e << "\n";
    }
  }
  std::ofstream out(dir / kOutputMarker, std::ios::binary | std::ios::trunc);
  out << text.str();
  out.close();
  if (!out) throw InputError((dir / kOutputMarker).string(), 0, "", "cannot write the output marker");
}

// Hidden staging (".NAME.tmp.PID") and old (".NAME.old.PID") siblings of
// processes that no longer run (killed by SIGKILL, power loss) are removed.
void RemoveStaleSiblings(const fs::path& parent, const std::string& name) {
  std::error_code ec;
  for (auto it = fs::directory_iterator(parent, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) {
    const std::string n = it->path().filename().string();
    for (const char* infix : {".tmp.", ".old."}) {
      const std::string prefix = std::string(".").append(name).append(infix);
      if (n.rfind(prefix, 0) != 0) continue;
      const std::string digits = n.substr(prefix.size());
      if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos || digits.size() > 9) continue;
      const pid_t pid = static_cast<pid_t>(std::stol(digits));
      if (pid == ::getpid() || ::kill(pid, 0) == 0 || errno != ESRCH) continue;
      bool valid = false;
      MarkerEntries(it->path() / kOutputMarker, valid);
      if (valid) fs::remove_all(it->path(), ec);
    }
  }
}

// ".NAME<infix>PID" beside `target` (appended piecewise: operator+ chains
// trip a GCC 12 -Wrestrict false positive).
fs::path Sibling(const fs::path& target, const char* infix) {
  std::string name(".");
  name.append(target.filename().string()).append(infix).append(std::to_string(::getpid()));
  return target.parent_path() / name;
}

}  // namespace

fs::path NormalOutputPath(const std::string& path) {
  if (path.empty()) throw InputError("", 0, "", "empty output path");
  fs::path p = fs::absolute(fs::path(path)).lexically_normal();
  while (!p.has_filename() && p != p.root_path()) p = p.parent_path();
  return p;
}

OutputDirectory::OutputDirectory(const std::string& path, const std::string& option, const std::string& kind,
                                 const std::vector<std::string>& inputs)
    : option_(option), kind_(kind) {
  if (path.empty()) throw InputError("", 0, option, "the output path is empty");
  target_ = NormalOutputPath(path);
  if (target_ == target_.root_path()) Refuse(target_, option, "the file-system root cannot be an output directory");
  for (const std::string& input : inputs) {
    // An input inside the output would be deleted with the old output.
    const fs::path in = NormalOutputPath(input);
    const auto [end, ignored] = std::mismatch(target_.begin(), target_.end(), in.begin(), in.end());
    if (end == target_.end()) {
      Refuse(target_, option,
             (in == target_ ? "is " : "holds ") + input +
                 ", which this command reads: the output would replace its own input (it is left as it was); "
                 "give another output path");
    }
  }
  CheckReplaceableDirectory(target_, option, kind);
  const fs::path parent = target_.parent_path();
  std::error_code ec;
  for (fs::path p = parent; !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
    created_parent_ = p;
    if (p == p.root_path()) break;
  }
  fs::create_directories(parent, ec);
  if (ec || !fs::is_directory(parent)) {
    Refuse(target_, option, "cannot create the parent directory " + parent.string() + ": " +
                                (ec ? ec.message() : std::string("not a directory")));
  }
  RemoveStaleSiblings(parent, target_.filename().string());
  staging_ = Sibling(target_, ".tmp.");
  fs::remove_all(staging_, ec);
  if (!fs::create_directory(staging_, ec) || ec) {
    const std::string reason = ec ? ec.message() : std::string("exists");
    if (!created_parent_.empty()) fs::remove_all(created_parent_, ec);
    Refuse(target_, option, "cannot write in " + parent.string() + ": " + reason);
  }
  slot_ = RegisterInterruptCleanup(staging_.string());
  try {
    WriteMarker(staging_, kind, false);
  } catch (...) {
    fs::remove_all(staging_, ec);
    UnregisterInterruptCleanup(slot_);
    throw;
  }
}

OutputDirectory::~OutputDirectory() {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);
  UnregisterInterruptCleanup(slot_);
  // Parents we created stay only if something else now lives in them.
  for (fs::path p = staging_.parent_path(); !created_parent_.empty(); p = p.parent_path()) {
    if (!fs::remove(p, ec) || p == created_parent_ || p == p.root_path()) break;
  }
}

void OutputDirectory::Commit() {
  if (committed_) return;
  WriteMarker(staging_, kind_, true);
  CheckReplaceableDirectory(target_, option_, kind_);
  const fs::path old = Sibling(target_, ".old.");
  std::error_code ec;
  const InterruptsHeld held;
  fs::remove_all(old, ec);
  const bool had_target = fs::symlink_status(target_, ec).type() != fs::file_type::not_found;
  if (had_target) {
    fs::rename(target_, old, ec);
    if (ec) Refuse(target_, option_, "cannot replace the previous output: " + ec.message());
  }
  fs::rename(staging_, target_, ec);
  if (ec) {
    const std::string reason = ec.message();
    if (had_target) fs::rename(old, target_, ec);
    Refuse(target_, option_, "cannot move the new output into place: " + reason);
  }
  committed_ = true;
  UnregisterInterruptCleanup(slot_);
  if (had_target) fs::remove_all(old, ec);
}

namespace {

// The checks every replaceable file passes: not a directory, link or special file; the parent
// exists. Returns the file's bytes, or nullopt when it does not exist yet.
std::optional<std::string> ExistingFileBytes(const std::string& path, const std::string& option,
                                             const std::string& example) {
  if (path.back() == '/') {
    throw InputError(path, 0, option, "ends with '/', which names a directory: give a file name (for example " +
                                          path + example + ")");
  }
  const fs::path p = fs::absolute(fs::path(path)).lexically_normal();
  std::error_code ec;
  const fs::file_status status = fs::symlink_status(p, ec);
  if (status.type() == fs::file_type::not_found) {
    if (!fs::is_directory(p.parent_path(), ec)) {
      throw InputError(path, 0, option, "the directory " + p.parent_path().string() + " does not exist");
    }
    return std::nullopt;
  }
  if (status.type() == fs::file_type::directory) {
    throw InputError(path, 0, option, "is a directory: give a file path (for example " +
                                          (fs::path(path) / example).string() + ")");
  }
  if (status.type() == fs::file_type::symlink) {
    throw InputError(path, 0, option, "is a symbolic link; hoverlab does not replace links: give a file path");
  }
  if (status.type() != fs::file_type::regular) {
    throw InputError(path, 0, option, "exists and is not a regular file; refusing to replace it");
  }
  try {
    return ReadFile(p.string());
  } catch (const InputError&) {
    throw InputError(path, 0, option, "exists and cannot be read; refusing to replace it");
  }
}

}  // namespace

void CheckReplaceableFile(const std::string& path, const std::string& option) {
  if (path.empty()) return;
  const std::optional<std::string> bytes = ExistingFileBytes(path, option, "gains.json");
  if (!bytes) return;
  const nlohmann::json j = nlohmann::json::parse(*bytes, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("hoverlab_version")) {
    throw InputError(path, 0, option,
                     "exists and is not a file hoverlab wrote (no \"hoverlab_version\" in it): refusing to "
                     "overwrite it (it is left as it was); choose another path or remove it yourself");
  }
}

void CheckReplaceableTextFile(const std::string& path, const std::string& option, const std::string& marker,
                              const std::string& example) {
  if (path.empty()) return;
  const std::optional<std::string> bytes = ExistingFileBytes(path, option, example);
  if (!bytes) return;
  if (bytes->substr(0, 4096).find(marker) == std::string::npos) {
    throw InputError(path, 0, option,
                     "exists and is not a file hoverlab wrote (no '" + marker + "' in its header): refusing to "
                     "overwrite it (it is left as it was); choose another path or remove it yourself");
  }
}

void InstallInterruptCleanup() {
  struct sigaction action {};
  action.sa_handler = OnInterrupt;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESETHAND | SA_NODEFER;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

int RegisterInterruptCleanup(const std::string& path) {
  if (path.size() + 1 > kCleanupPathMax) return -1;
  for (int i = 0; i < kCleanupSlots; ++i) {
    int expected = 0;
    if (cleanup_state[i].compare_exchange_strong(expected, 1)) {
      std::memcpy(cleanup_paths[i], path.c_str(), path.size() + 1);
      cleanup_state[i].store(2);
      return i;
    }
  }
  return -1;
}

void UnregisterInterruptCleanup(int slot) {
  if (slot >= 0 && slot < kCleanupSlots) cleanup_state[slot].store(0);
}

}  // namespace hoverlab
