// libFuzzer target for the airframe loader: any input either parses or
// throws InputError. Any other exception, a crash or a sanitizer report is a
// bug. The parsed airframe is also run through the mixer, which the loader
// promises is nonsingular for anything it accepts.
#include <cstddef>
#include <cstdint>
#include <string>

#include "model/airframe_loader.h"
#include "common/errors.h"
#include "model/mixer.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const hoverlab::model::Airframe airframe = hoverlab::model::ParseAirframe(text, "fuzz.toml");
    const hoverlab::model::Mixer mixer = hoverlab::model::MixerFromGeometry(airframe);
    if (!mixer.allocation.allFinite()) __builtin_trap();
  } catch (const hoverlab::InputError&) {
    // Rejected input: the expected outcome for most mutations.
  }
  return 0;
}
