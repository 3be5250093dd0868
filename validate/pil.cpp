#include "validate/pil.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unordered_map>

#include "codegen/header_writer.h"
#include "common/errors.h"
#include "common/external_tool_error.h"
#include "pil_toolchain.h"

namespace hoverlab::validate {

namespace fs = std::filesystem;

namespace {

// The record protocol of firmware/targets/pil.cpp.
constexpr uint32_t kHello = 0x50494c31u, kInit = 1, kArm = 2, kStep = 3, kQuit = 4, kError = 0xeu;
constexpr int kRequestWords = 22;

std::string ReadText(const fs::path& path, std::size_t limit = 4000) {
  std::ifstream in(path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (text.size() > limit) text = text.substr(0, limit) + "\n[...]";
  return text;
}

// fork + exec of argv with stdin from /dev/null and stdout and stderr into `log`, in `cwd`
// (empty: unchanged). The child's pid, or -1 when fork fails.
pid_t Spawn(const std::vector<std::string>& argv, const std::string& log, const std::string& cwd = "") {
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t pid = fork();
  if (pid != 0) return pid;
  if (!cwd.empty() && chdir(cwd.c_str()) != 0) _exit(126);
  const int null_in = open("/dev/null", O_RDONLY);
  const int out = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (null_in < 0 || out < 0) _exit(126);
  dup2(null_in, 0);
  dup2(out, 1);
  dup2(out, 2);
  execv(args[0], args.data());
  _exit(127);
}

int WaitExit(pid_t pid) {
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return -1;
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

std::string Joined(const std::vector<std::string>& argv) {
  std::string out;
  for (const std::string& a : argv) out += (out.empty() ? "" : " ") + a;
  return out;
}

void Append(std::vector<std::string>& out, const char* const* list) {
  for (; *list; ++list) out.emplace_back(*list);
}

// Runs the commands side by side; ExternalToolError naming the first that fails, with its output.
void RunAll(const std::vector<std::vector<std::string>>& commands, const std::vector<std::string>& logs) {
  std::vector<pid_t> pids;
  for (std::size_t i = 0; i < commands.size(); ++i) pids.push_back(Spawn(commands[i], logs[i]));
  std::string failure;
  for (std::size_t i = 0; i < commands.size(); ++i) {
    const int rc = pids[i] < 0 ? -1 : WaitExit(pids[i]);
    if (rc != 0 && failure.empty()) {
      failure = "processor-in-the-loop image: `" + Joined(commands[i]) + "` failed (exit status " +
                std::to_string(rc) + (rc == 127 ? ": the program could not be run" : "") + "):\n" +
                ReadText(logs[i]);
    }
  }
  if (!failure.empty()) throw ExternalToolError(failure);
}

std::vector<std::string> Output(const std::vector<std::string>& command, const fs::path& log) {
  RunAll({command}, {log.string()});
  std::vector<std::string> lines;
  std::istringstream in(ReadText(log, std::string::npos));
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

bool Executable(const char* path) { return path && *path && access(path, X_OK) == 0; }

}  // namespace

PilTarget ParsePilTarget(const std::string& text) {
  if (text == "m4f") return PilTarget::kM4f;
  if (text == "m0") return PilTarget::kM0;
  throw InputError("", 0, "--pil", "must be m4f (Cortex-M4F, mps2-an386) or m0 (Cortex-M0, microbit), got \"" +
                                       text + "\"");
}

const char* PilTargetName(PilTarget target) { return target == PilTarget::kM4f ? "m4f" : "m0"; }

double PilClockHz(PilTarget target) { return target == PilTarget::kM4f ? 168e6 : 48e6; }

PilImage BuildPilImage(const codegen::GainsFile& gains, Numeric numeric, PilTarget target,
                       const std::string& dir) {
  namespace tc = pil_toolchain;
  if (!tc::kAvailable || !Executable(tc::kGcc) || !Executable(tc::kGxx)) {
    throw ExternalToolError(
        "processor-in-the-loop needs the arm-none-eabi cross compiler, which this build of hoverlab "
        "did not find (Debian: apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi, then "
        "re-run cmake)");
  }
  if (!Executable(tc::kSize) || !Executable(tc::kNm)) {
    throw ExternalToolError("processor-in-the-loop needs arm-none-eabi-size and arm-none-eabi-nm "
                            "(Debian: binutils-arm-none-eabi)");
  }
  const fs::path root = fs::absolute(dir);
  const fs::path gains_dir = root / "gains";
  fs::create_directories(gains_dir);
  codegen::WriteCodegenInto(codegen::RenderCodegen(gains, codegen::ParseNumeric(NumericName(numeric))),
                            gains_dir.string());

  const bool m4f = target == PilTarget::kM4f;
  std::vector<std::vector<std::string>> compiles;
  std::vector<std::string> logs, objects;
  for (const char* const* source = tc::kSources; *source; ++source) {
    const fs::path src(*source);
    const bool c = src.extension() == ".c";
    std::vector<std::string> cmd{c ? tc::kGcc : tc::kGxx};
    Append(cmd, m4f ? tc::kCpuM4f : tc::kCpuM0);
    Append(cmd, m4f ? tc::kTuneM4f : tc::kTuneM0);
    Append(cmd, tc::kCommonFlags);
    Append(cmd, c ? tc::kCFlags : tc::kCxxFlags);
    const std::string object = (root / (src.stem().string() + ".o")).string();
    cmd.insert(cmd.end(), {"-I" + gains_dir.string(), "-DHL_CORE_DIMENSIONS_FROM_GAINS", "-c", src.string(),
                           "-o", object});
    compiles.push_back(cmd);
    logs.push_back((root / (src.stem().string() + ".log")).string());
    objects.push_back(object);
  }
  RunAll(compiles, logs);

  PilImage image;
  image.target = target;
  image.numeric = numeric;
  image.machine = m4f ? tc::kMachineM4f : tc::kMachineM0;
  image.elf = (root / "pil.elf").string();
  std::vector<std::string> link{tc::kGcc};
  Append(link, m4f ? tc::kCpuM4f : tc::kCpuM0);
  link.insert(link.end(), {"-nostartfiles", "-T", m4f ? tc::kLinkerScriptM4f : tc::kLinkerScriptM0,
                           "-Wl,--gc-sections", "-Wl,-Map=" + (root / "pil.map").string(), "--specs=nano.specs"});
  link.insert(link.end(), objects.begin(), objects.end());
  link.insert(link.end(), {"-lgcc", "-o", image.elf});
  RunAll({link}, {(root / "link.log").string()});

  // Berkeley format: "text data bss dec hex filename", then the numbers.
  const std::vector<std::string> size = Output({tc::kSize, image.elf}, root / "size.txt");
  uint64_t text = 0, data = 0, bss = 0;
  if (size.size() < 2 || !(std::istringstream(size[1]) >> text >> data >> bss)) {
    throw ExternalToolError("processor-in-the-loop image: cannot read the output of arm-none-eabi-size on " +
                            image.elf);
  }
  image.flash_bytes = text + data;
  image.ram_bytes = data + bss;
  for (const std::string& line : Output({tc::kNm, image.elf}, root / "nm.txt")) {
    std::istringstream in(line);
    std::string address, kind, name;
    if (!(in >> address >> kind >> name)) continue;
    if (name == "hl_pil_step_begin") image.step_begin = static_cast<uint32_t>(std::stoul(address, nullptr, 16));
    if (name == "hl_pil_step_end") image.step_end = static_cast<uint32_t>(std::stoul(address, nullptr, 16));
  }
  if (image.step_begin == 0 || image.step_end == 0) {
    throw ExternalToolError("processor-in-the-loop image " + image.elf + " has no step marks");
  }
  // What stays: the image, its map and the header it was built from.
  for (const fs::directory_entry& entry : fs::directory_iterator(root)) {
    const std::string ext = entry.path().extension().string();
    if (ext == ".o" || ext == ".log" || ext == ".txt") fs::remove(entry.path());
  }
  return image;
}

PilStepCounts SummariseCounts(std::string scenario, std::string controller, const std::vector<uint32_t>& counts,
                              double loop_rate_hz) {
  PilStepCounts out;
  out.scenario = std::move(scenario);
  out.controller = std::move(controller);
  out.steps = counts.size();
  if (counts.empty()) return out;
  const auto max = std::max_element(counts.begin(), counts.end());
  out.max = *max;
  out.max_step = static_cast<std::size_t>(max - counts.begin());
  out.max_time_s = loop_rate_hz > 0 ? static_cast<double>(out.max_step) / loop_rate_hz : 0;
  std::vector<uint32_t> sorted = counts;
  const auto middle = sorted.begin() + static_cast<std::ptrdiff_t>((sorted.size() - 1) / 2);
  std::nth_element(sorted.begin(), middle, sorted.end());
  out.median = *middle;
  return out;
}

// ---- the running image ------------------------------------------------------

namespace {

// Parses QEMU's execution log as it arrives: translated blocks (their first
// address and instruction count) and block executions (their address), and
// sums the instructions of the blocks between the two marks.
class LogCounter {
 public:
  LogCounter(uint32_t begin, uint32_t end, std::vector<uint32_t>& counts) : begin_(begin), end_(end), counts_(counts) {}

  void Feed(const char* data, std::size_t size) {
    for (std::size_t i = 0; i < size; ++i) {
      if (data[i] != '\n') {
        line_.push_back(data[i]);
        continue;
      }
      Line();
      line_.clear();
    }
  }

 private:
  uint32_t begin_, end_;
  std::vector<uint32_t>& counts_;
  std::string line_;
  std::unordered_map<uint32_t, uint32_t> block_size_;
  bool in_block_ = false;
  uint32_t block_pc_ = 0, block_count_ = 0;
  bool inside_ = false;
  uint64_t sum_ = 0;

  static bool Hex(const char* p, const char* end, uint32_t& value) {
    value = 0;
    const char* start = p;
    for (; p < end && std::isxdigit(static_cast<unsigned char>(*p)); ++p) {
      value = value * 16 + static_cast<uint32_t>(std::isdigit(static_cast<unsigned char>(*p)) ? *p - '0'
                                                                                            : (*p | 0x20) - 'a' + 10);
    }
    return p > start;
  }

  void Line() {
    const char* p = line_.data();
    const char* end = p + line_.size();
    if (line_.rfind("IN:", 0) == 0) {
      in_block_ = true;
      block_count_ = 0;
      return;
    }
    if (in_block_) {
      uint32_t address = 0;
      if (line_.rfind("0x", 0) == 0 && Hex(p + 2, end, address)) {
        if (block_count_ == 0) block_pc_ = address;
        ++block_count_;
        return;
      }
      if (block_count_ > 0) block_size_[block_pc_] = block_count_;
      in_block_ = false;
    }
    if (line_.rfind("Trace ", 0) == 0) {
      // "Trace 0: 0xHOST [CS_BASE/PC/FLAGS/CFLAGS] symbol"
      const char* slash = static_cast<const char*>(std::memchr(p, '/', line_.size()));
      uint32_t pc = 0;
      if (!slash || !Hex(slash + 1, end, pc)) return;
      if (pc == begin_) {
        inside_ = true;
        sum_ = 0;
      } else if (pc == end_) {
        if (inside_) counts_.push_back(static_cast<uint32_t>(std::min<uint64_t>(sum_, UINT32_MAX)));
        inside_ = false;
      } else if (inside_) {
        const auto it = block_size_.find(pc);
        sum_ += it == block_size_.end() ? 0 : it->second;
      }
    }
  }
};

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

}  // namespace

PilLink::PilLink(PilImage image, double answer_timeout_s) : image_(std::move(image)), timeout_s_(answer_timeout_s) {
  const char* override_qemu = std::getenv("HOVERLAB_QEMU");
  const std::string qemu_path = override_qemu && *override_qemu ? override_qemu : pil_toolchain::kQemu;
  if (!Executable(qemu_path.c_str())) {
    throw ExternalToolError(override_qemu && *override_qemu
                                ? "processor-in-the-loop: HOVERLAB_QEMU=" + qemu_path + " is not an executable"
                                : std::string("processor-in-the-loop needs qemu-system-arm, which this build of "
                                              "hoverlab did not find (Debian: apt-get install qemu-system-arm, then "
                                              "re-run cmake; or set HOVERLAB_QEMU)"));
  }
  std::string pattern = (fs::temp_directory_path() / "hoverlab-pil-XXXXXX").string();
  if (!mkdtemp(pattern.data())) throw ExternalToolError("processor-in-the-loop: cannot create a temporary directory");
  dir_ = pattern;
  for (const char* name : {"pil.in", "pil.out", "pil.log"}) {
    if (mkfifo((fs::path(dir_) / name).c_str(), 0600) != 0) {
      Stop();
      throw ExternalToolError("processor-in-the-loop: cannot create the pipe " + (fs::path(dir_) / name).string());
    }
  }
  // A write to an image that has died must fail with EPIPE (reported with the step), not end
  // the process: hoverlab ignores SIGPIPE from here on (a closed stdout then fails its writes
  // instead of ending the process).
  signal(SIGPIPE, SIG_IGN);
  // Readers first, so that QEMU's opens for writing (the log, pil.out) find them.
  const int log_fd = open((fs::path(dir_) / "pil.log").c_str(), O_RDONLY | O_NONBLOCK);
  from_image_ = open((fs::path(dir_) / "pil.out").c_str(), O_RDONLY | O_NONBLOCK);
  const std::vector<std::string> argv{qemu_path, "-M", image_.machine, "-display", "none", "-monitor",
                                      "none", "-serial", "none", "-semihosting-config", "enable=on,target=native",
                                      "-kernel", image_.elf, "-d", "in_asm,exec,nochain", "-D", "pil.log"};
  pid_ = Spawn(argv, (fs::path(dir_) / "qemu.txt").string(), dir_);
  if (log_fd < 0 || from_image_ < 0 || pid_ < 0) {
    if (log_fd >= 0) close(log_fd);
    Stop();
    throw ExternalToolError("processor-in-the-loop: cannot start " + Joined(argv));
  }
  log_reader_ = std::thread([this, log_fd] {
    LogCounter counter(image_.step_begin, image_.step_end, counts_);
    std::vector<char> buffer(1 << 16);
    for (;;) {
      pollfd fd{log_fd, POLLIN, 0};
      poll(&fd, 1, 100);
      const ssize_t got = read(log_fd, buffer.data(), buffer.size());
      if (got > 0) {
        counter.Feed(buffer.data(), static_cast<std::size_t>(got));
      } else if (got == 0 || (errno != EAGAIN && errno != EINTR)) {
        if (finished_) break;  // QEMU has exited and closed the log
        if (got == 0) std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
    }
    close(log_fd);
  });
  // The image opens pil.in for reading after start-up; the write end opens once it has.
  const auto start = std::chrono::steady_clock::now();
  while ((to_image_ = open((fs::path(dir_) / "pil.in").c_str(), O_WRONLY | O_NONBLOCK)) < 0) {
    int status = 0;
    if (errno != ENXIO || waitpid(pid_, &status, WNOHANG) == pid_ || Seconds(start) > timeout_s_) {
      if (waitpid(pid_, &status, WNOHANG) == pid_) pid_ = -1;
      const std::string qemu = ReadText(fs::path(dir_) / "qemu.txt");
      Stop();
      throw ExternalToolError("processor-in-the-loop: the image " + image_.elf + " did not open its link under `" +
                              Joined(argv) + "`" + (qemu.empty() ? "" : ":\n" + qemu));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  fcntl(to_image_, F_SETFL, fcntl(to_image_, F_GETFL) & ~O_NONBLOCK);
  uint32_t hello[4];
  Exchange(nullptr, hello, 4, "the greeting");
  if (hello[0] != kHello || hello[2] < 1 || hello[2] > HL_MAX_ROTORS || hello[3] < 1 || hello[3] > 16) {
    Fail("the greeting", "this is not a hoverlab processor-in-the-loop image");
  }
  rotor_count_ = static_cast<int>(hello[2]);
  std::vector<uint32_t> names(4 * static_cast<std::size_t>(hello[3]));
  Exchange(nullptr, names.data(), names.size(), "the greeting");
  for (uint32_t k = 0; k < hello[3]; ++k) {
    char name[17] = {0};
    std::memcpy(name, &names[4 * k], 16);
    controllers_.emplace_back(name);
  }
}

PilLink::~PilLink() { Stop(); }

int PilLink::IndexOf(const std::string& controller) const {
  const auto it = std::find(controllers_.begin(), controllers_.end(), controller);
  return it == controllers_.end() ? -1 : static_cast<int>(it - controllers_.begin());
}

std::string PilLink::Describe(const char* what) const {
  std::string out = std::string("processor-in-the-loop (") + PilTargetName(image_.target) + " image, " +
                    NumericName(image_.numeric) + "): " + what;
  if (!context_.empty()) out += " (" + context_ + ")";
  return out;
}

// Writes `words` (a request; nullptr: none) and reads `count` answer words.
void PilLink::Exchange(const uint32_t* words, uint32_t* answer, std::size_t count, const char* what) {
  if (finished_ || pid_ < 0) throw ExternalToolError(Describe("the image is no longer running"));
  if (words) {
    const char* p = reinterpret_cast<const char*>(words);
    std::size_t left = kRequestWords * 4;
    while (left > 0) {
      const ssize_t put = write(to_image_, p, left);
      if (put < 0 && errno == EINTR) continue;
      if (put <= 0) Fail(what, "the image has stopped reading");
      p += put;
      left -= static_cast<std::size_t>(put);
    }
  }
  char* p = reinterpret_cast<char*>(answer);
  std::size_t left = 4 * count;
  const auto start = std::chrono::steady_clock::now();
  while (left > 0) {
    const double remaining = timeout_s_ - Seconds(start);
    if (remaining <= 0) Fail(what, "no answer within " + std::to_string(static_cast<int>(timeout_s_)) + " s");
    pollfd fd{from_image_, POLLIN, 0};
    const int ready = poll(&fd, 1, static_cast<int>(remaining * 1000) + 1);
    if (ready < 0 && errno == EINTR) continue;
    if (ready == 0) continue;  // the deadline is checked above
    const ssize_t got = read(from_image_, p, left);
    if (got > 0) {
      p += got;
      left -= static_cast<std::size_t>(got);
      continue;
    }
    if (got < 0 && (errno == EAGAIN || errno == EINTR)) continue;
    // The link closed: QEMU has exited (give it a moment to be reaped) or the image closed it.
    int status = 0;
    const auto closed = std::chrono::steady_clock::now();
    bool exited = false;
    while (!(exited = waitpid(pid_, &status, WNOHANG) == pid_) && Seconds(closed) < 1.0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (exited) {
      pid_ = -1;
      Fail(what, "the image stopped (QEMU exited" +
                     (WIFSIGNALED(status) ? " on signal " + std::to_string(WTERMSIG(status))
                                          : " with status " + std::to_string(WEXITSTATUS(status))) + ")");
    }
    // The write end closed while QEMU runs: the image has closed its link.
    Fail(what, "the image closed its link");
  }
  if (words && answer[0] != words[0]) {
    Fail(what, "the image refused the request (answer " + std::to_string(answer[0]) + ")");
  }
}

void PilLink::Fail(const char* what, const std::string& reason) {
  const std::string qemu = dir_.empty() ? "" : ReadText(fs::path(dir_) / "qemu.txt");
  Stop();
  throw ExternalToolError(Describe((std::string(what) + ": " + reason + (qemu.empty() ? "" : ":\n" + qemu)).c_str()));
}

uint32_t PilLink::Init(int controller) {
  uint32_t request[kRequestWords] = {kInit, static_cast<uint32_t>(controller)};
  std::vector<uint32_t> answer(2 + static_cast<std::size_t>(rotor_count_));
  Exchange(request, answer.data(), answer.size(), "hl_init");
  selected_ = controller;
  step_in_context_ = 0;
  return answer[1];
}

uint32_t PilLink::Arm() {
  uint32_t request[kRequestWords] = {kArm};
  std::vector<uint32_t> answer(2 + static_cast<std::size_t>(rotor_count_));
  Exchange(request, answer.data(), answer.size(), "hl_arm");
  return answer[1];
}

uint32_t PilLink::Step(const uint32_t* input_words, uint32_t* motor_words, int record) {
  uint32_t request[kRequestWords] = {kStep};
  std::memcpy(&request[1], input_words, kInputWords * sizeof(uint32_t));
  uint32_t answer[2 + HL_MAX_ROTORS];
  const std::string what = "step " + std::to_string(step_in_context_);
  Exchange(request, answer, 2 + static_cast<std::size_t>(rotor_count_), what.c_str());
  ++step_in_context_;
  step_records_.push_back(record);
  for (int i = 0; i < rotor_count_; ++i) motor_words[i] = answer[2 + i];
  return answer[1];
}

std::vector<std::vector<uint32_t>> PilLink::Finish(int records) {
  if (!finished_ && pid_ >= 0) {
    const uint32_t request[kRequestWords] = {kQuit};
    if (write(to_image_, request, sizeof request) == static_cast<ssize_t>(sizeof request)) {
      // The image exits; QEMU closes the log after its last line.
      const auto start = std::chrono::steady_clock::now();
      int status = 0;
      while (waitpid(pid_, &status, WNOHANG) != pid_ && Seconds(start) < timeout_s_) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
      if (Seconds(start) >= timeout_s_) kill(pid_, SIGKILL), waitpid(pid_, &status, 0);
      pid_ = -1;
    }
  }
  Stop();
  std::vector<std::vector<uint32_t>> out(static_cast<std::size_t>(records));
  if (counts_.size() != step_records_.size() + 1) {
    throw ExternalToolError(Describe(("the execution log holds " + std::to_string(counts_.size()) +
                                      " step brackets for " + std::to_string(step_records_.size()) +
                                      " steps and the empty one").c_str()));
  }
  const uint32_t empty = counts_[0];
  for (std::size_t k = 0; k < step_records_.size(); ++k) {
    const int r = step_records_[k];
    if (r >= 0 && r < records) out[static_cast<std::size_t>(r)].push_back(counts_[k + 1] - std::min(empty, counts_[k + 1]));
  }
  return out;
}

void PilLink::Stop() noexcept {
  if (pid_ > 0) {
    kill(pid_, SIGKILL);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
  }
  finished_ = true;
  if (log_reader_.joinable()) log_reader_.join();
  if (to_image_ >= 0) close(to_image_), to_image_ = -1;
  if (from_image_ >= 0) close(from_image_), from_image_ = -1;
  if (!dir_.empty()) {
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
    dir_.clear();
  }
}

}  // namespace hoverlab::validate
