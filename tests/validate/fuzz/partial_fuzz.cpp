// libFuzzer target for the reader of Monte Carlo partials (`hoverlab merge`): any input either
// parses or throws InputError; any other exception, a crash or a sanitizer report is a bug. An
// accepted partial is also merged with itself alone, which must hold the runs the partial's
// shard names.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "common/errors.h"
#include "validate/monte_carlo.h"
#include "validate/monte_carlo_partial.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  using namespace hoverlab::validate;
  try {
    const Partial p = ParsePartial("fuzz.json", text);
    if (p.inputs.shard.count != 1) return 0;  // one shard of several: merge refuses it as incomplete
    const std::vector<MonteCarloResult> merged = MergePartials({p});
    if (merged.size() != p.monte_carlo.size()) __builtin_trap();
    for (const MonteCarloResult& mc : merged) {
      if (mc.runs != p.inputs.runs) __builtin_trap();
    }
  } catch (const hoverlab::InputError&) {
    // Rejected input: the expected outcome for most mutations.
  }
  return 0;
}
