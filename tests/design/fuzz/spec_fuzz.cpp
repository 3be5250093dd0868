// libFuzzer target for the readers of `hoverlab design --spec` and `hoverlab tune --spec`
// (design/design_spec.h, design/tune_spec.h): the same bytes go to both. Each either parses or
// throws InputError; any other exception, a crash or a sanitizer report is a bug. What the
// designs rely on is checked for every accepted spec: finite, positive weights and targets.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "common/errors.h"
#include "design/design_spec.h"
#include "design/tune_spec.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const auto positive = [](double v) { return v > 0 && std::isfinite(v); };
  try {
    const hoverlab::design::DesignSpec d = hoverlab::design::ParseDesignSpec(text, "fuzz.toml");
    if (d.loop_rate_hz && !(*d.loop_rate_hz >= hoverlab::design::kMinLoopRateHz &&
                            *d.loop_rate_hz <= hoverlab::design::kMaxLoopRateHz))
      __builtin_trap();
    if (d.computation_delay_samples && *d.computation_delay_samples != 0 && *d.computation_delay_samples != 1)
      __builtin_trap();
    for (const auto* axes : {&d.pd, &d.pid}) {
      for (const auto& [axis, t] : *axes) {
        for (const auto& v : {t.damping_ratio, t.natural_frequency_rad_s, t.extra_pole_rad_s, t.derivative_filter_rad_s})
          if (v && !positive(*v)) __builtin_trap();
        if (t.damping_ratio && !(*t.damping_ratio < 1)) __builtin_trap();
      }
    }
  } catch (const hoverlab::InputError&) {
    // Rejected input: the expected outcome for most mutations.
  }
  try {
    (void)hoverlab::design::ParseTuneSpec(text, "fuzz.toml");
  } catch (const hoverlab::InputError&) {
  }
  return 0;
}
