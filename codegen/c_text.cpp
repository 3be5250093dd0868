#include "codegen/c_text.h"

#include <cstdio>

namespace hoverlab::codegen {

std::string EscapeForC(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    const auto byte = static_cast<unsigned char>(c);
    if (c == '\\') {
      out += "\\134";
    } else if (c == '"') {
      out += "\\\"";
    } else if (c == '?') {
      out += "\\?";
    } else if (c == '*') {
      out += "\\052";
    } else if (byte >= 0x20 && byte < 0x7F) {
      out += c;
    } else {
      char octal[8];
      std::snprintf(octal, sizeof octal, "\\%03o", static_cast<unsigned>(byte));
      out += octal;
    }
  }
  return out;
}

}  // namespace hoverlab::codegen
