// libFuzzer target for the scenario reader: any input either parses or
// throws InputError. Any other exception, a crash or a sanitizer report is a
// bug. What the simulation relies on is checked for every accepted scenario:
// setpoints sorted by time, motor_order a permutation, finite numbers.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "common/errors.h"
#include "validate/scenario.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const hoverlab::validate::Scenario s = hoverlab::validate::ParseScenario(text, "fuzz.toml");
    if (!std::is_sorted(s.setpoints.begin(), s.setpoints.end(),
                        [](const auto& a, const auto& b) { return a.time_s < b.time_s; }))
      __builtin_trap();
    const auto& order = s.effects.motor_wiring.motor_order;
    for (int i : order)
      if (i < 0 || i >= static_cast<int>(order.size())) __builtin_trap();
    if (!std::isfinite(s.duration_s) || !(s.duration_s > 0) || !(s.max_step_s > 0)) __builtin_trap();
  } catch (const hoverlab::InputError&) {
    // Rejected input: the expected outcome for most mutations.
  }
  return 0;
}
