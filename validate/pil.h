// Processor-in-the-loop (docs/firmware.md, "Processor in the loop"): the
// Cortex-M image of a vehicle's gains, built with the same cross toolchain and
// flags as the build's own images, run under qemu-system-arm and closed around
// the simulation one control period at a time. SilController sends each step
// to it instead of calling the host library (sil_controller.h); everything
// else in the validation is unchanged.
//
// Link: two named pipes in a private temporary directory, which the image
// opens by semihosting (firmware/targets/pil.cpp has the record layout).
// Lockstep: the host writes a request and waits for its answer; the image
// waits for the next request. Instruction count: QEMU logs every translated
// block (-d in_asm: its instructions) and every execution of one (-d
// exec,nochain) to a third pipe, which a thread of the link reads; the
// instructions of the blocks run between the image's two step marks, less
// those of an empty bracket, are the step's count.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "codegen/gains_file.h"
#include "firmware/hl_controller.h"
#include "validate/sil_controller.h"

namespace hoverlab::validate {

enum class PilTarget { kM4f, kM0 };

// "m4f" or "m0"; InputError (key "--pil") otherwise.
PilTarget ParsePilTarget(const std::string& text);
const char* PilTargetName(PilTarget target);
// The clock the report states the loop budget at: 168 MHz (M4F), 48 MHz (M0).
double PilClockHz(PilTarget target);

struct PilImage {
  PilTarget target = PilTarget::kM4f;
  Numeric numeric = Numeric::kFloat;
  std::string elf;        // absolute path
  std::string machine;    // QEMU machine
  uint64_t flash_bytes = 0;  // text + data (arm-none-eabi-size)
  uint64_t ram_bytes = 0;    // data + bss
  uint32_t step_begin = 0, step_end = 0;  // addresses of hl_pil_step_begin / _end
};

// Writes the gains header of `gains` for `numeric` into DIR/gains, compiles
// the core and the PIL program into DIR and links DIR/pil.elf. Throws
// ExternalToolError (exit status 1) when the cross toolchain is missing or a
// step of the build fails (its output in the message), InputError when codegen
// refuses the gains.
PilImage BuildPilImage(const codegen::GainsFile& gains, Numeric numeric, PilTarget target,
                       const std::string& dir);

// The instruction counts of one flight on the image (the steps after arming).
struct PilStepCounts {
  std::string scenario, controller;
  std::size_t steps = 0;
  uint32_t median = 0, max = 0;  // median: the lower middle of an even count
  std::size_t max_step = 0;      // first step (0-based, after arming) with the max
  double max_time_s = 0;         // its time in the flight: max_step / loop rate
};

// What the report says of a processor-in-the-loop run.
struct PilSummary {
  std::string target, numeric, machine, elf;
  double clock_hz = 0, loop_rate_hz = 0;
  double period_cycles = 0;      // clock / loop rate: the budget of a step
  uint64_t flash_bytes = 0, ram_bytes = 0;
  std::vector<PilStepCounts> runs;
};

PilStepCounts SummariseCounts(std::string scenario, std::string controller, const std::vector<uint32_t>& counts,
                              double loop_rate_hz);

// One running image. Not thread-safe: one caller at a time, one controller
// selected at a time (Init selects).
class PilLink {
 public:
  // Starts QEMU on the image and reads its greeting. ExternalToolError when
  // QEMU is missing, does not start, or the image does not greet within
  // `answer_timeout_s` (every later answer has the same limit). QEMU is the
  // qemu-system-arm the build found, or $HOVERLAB_QEMU when set.
  explicit PilLink(PilImage image, double answer_timeout_s = 20.0);
  ~PilLink();
  PilLink(const PilLink&) = delete;
  PilLink& operator=(const PilLink&) = delete;

  const PilImage& image() const { return image_; }
  int rotor_count() const { return rotor_count_; }
  const std::vector<std::string>& controllers() const { return controllers_; }
  // The controller's index in the image, or -1.
  int IndexOf(const std::string& controller) const;

  // What the messages of a failure name (e.g. "scenario hover-noise, controller lqr").
  void SetContext(std::string context) { context_ = std::move(context); }

  uint32_t Init(int controller);  // hl_init (hl_q15_init, hl_q31_init): its status
  uint32_t Arm();                 // hl_arm (hl_qarm): its status
  // One control period. input_words: the core's input as kInputWords words
  // (float: the bits of the 12 state and 6 setpoint floats, now_us,
  // estimate_time_us, 0; fixed point: the hl_qinput the caller converted,
  // valid last). Returns the flags; motor_words gets rotor_count words (float
  // bits, or the Q command word). `record` >= 0 files the step's instruction
  // count under that record (Finish); -1 counts it nowhere.
  static constexpr int kInputWords = 21;
  uint32_t Step(const uint32_t* input_words, uint32_t* motor_words, int record);

  // Stops the image (it exits on the quit request) and returns, per record
  // 0..records-1, the instruction counts of its steps in order. Throws
  // ExternalToolError when the execution log does not hold one count per step.
  std::vector<std::vector<uint32_t>> Finish(int records);

 private:
  PilImage image_;
  double timeout_s_;
  std::string dir_;  // private temporary directory with the pipes
  int pid_ = -1;
  int to_image_ = -1, from_image_ = -1;
  int rotor_count_ = 0;
  std::vector<std::string> controllers_;
  std::string context_;
  int selected_ = -1;
  long step_in_context_ = 0;
  std::vector<int> step_records_;   // per step request, in order: its record or -1
  std::thread log_reader_;
  std::vector<uint32_t> counts_;    // per bracket, in order (the first: the empty one)
  std::string log_error_;
  std::atomic<bool> finished_{false};

  void Exchange(const uint32_t* words, uint32_t* answer, std::size_t count, const char* what);
  [[noreturn]] void Fail(const char* what, const std::string& reason);
  std::string Describe(const char* what) const;
  void Stop() noexcept;
};

}  // namespace hoverlab::validate
