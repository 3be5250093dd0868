// Text the TOML parser may be given. toml++ 3.3 (Debian 12) has undefined
// behaviour on some inputs a user can type; every TOML reader (airframe,
// scenario, design and tune specs) calls CheckTomlText before toml::parse so
// that those inputs are refused with an InputError instead:
//   - non-ASCII code points where toml++ tests for whitespace reach
//     __builtin_unreachable (marzer/tomlplusplus#190, #295), and so do
//     control characters (which TOML forbids anyway, except tab);
//   - toml++ assumes (TOML_ASSERT_ASSUME) that a table header's key starts on
//     the header's line; "[\nkey]" or "[.x]" break that. A line that starts
//     with '[' must therefore go on with a bare-key character or a quote and
//     close its bracket on the same line.
// Both were found by the fuzzers in tests/. `kind` names the file type in the
// message ("airframe", "scenario", "design spec", "tune spec").
#pragma once

#include <string>

namespace hoverlab {

void CheckTomlText(const std::string& text, const std::string& file, const std::string& kind);

}  // namespace hoverlab
