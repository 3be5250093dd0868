// libFuzzer target for the bench-log readers of `hoverlab identify
// rotor` and `identify pendulum`: any input either parses or throws InputError, and a parsed stand log has
// one value per row in every column it carries and non-decreasing time.
// Every accepted log also goes through the sweep fit (as a sweep, when it has
// thrust and torque) and the step fit, which may refuse it with InputError
// only. The same bytes go through the gyro reader of `identify pendulum` and,
// when accepted, the pendulum fit (InputError only, and a finite period).
// Any other exception, a crash or a sanitizer report is a bug.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "common/errors.h"
#include "identify/gyro_log.h"
#include "identify/pendulum_fit.h"
#include "identify/stand_log.h"
#include "identify/step_fit.h"
#include "identify/sweep_fit.h"

namespace {

void CheckShape(const hoverlab::identify::StandLog& log) {
  const size_t n = log.time_s.size();
  if (n < 2 || log.command.size() != n || log.speed_rad_s.size() != n || log.line.size() != n) __builtin_trap();
  if (!log.thrust_n.empty() && log.thrust_n.size() != n) __builtin_trap();
  if (!log.torque_n_m.empty() && log.torque_n_m.size() != n) __builtin_trap();
  for (size_t i = 1; i < n; ++i) {
    if (log.time_s[i] < log.time_s[i - 1] || log.line[i] <= log.line[i - 1]) __builtin_trap();
  }
}

void Pendulum(const std::string& text) {
  try {
    const hoverlab::identify::GyroLog log = hoverlab::identify::ParseGyroLog(text, "fuzz.csv");
    const auto fit = hoverlab::identify::FitPendulum(log);
    if (!std::isfinite(fit.period_s.value) || fit.period_s.value <= 0) __builtin_trap();
  } catch (const hoverlab::InputError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  Pendulum(text);
  hoverlab::identify::StandLogOptions options;
  options.require_thrust = options.require_torque = false;
  hoverlab::identify::StandLog log;
  try {
    log = hoverlab::identify::ParseStandLog(text, "fuzz.csv", options);
  } catch (const hoverlab::InputError&) {
    return 0;  // not a usable log: the expected outcome for most mutations
  }
  CheckShape(log);
  if (!log.thrust_n.empty() && !log.torque_n_m.empty()) {
    try {
      const auto fit = hoverlab::identify::FitSweep({log});
      if (!std::isfinite(fit.thrust_coefficient.value) || fit.thrust_coefficient.lo <= 0) __builtin_trap();
    } catch (const hoverlab::InputError&) {
    }
  }
  try {
    hoverlab::identify::FitSteps({log});
  } catch (const hoverlab::InputError&) {
  }
  return 0;
}
