#include "common/toml_text.h"

#include <cctype>
#include <cstdio>
#include <string_view>

#include "common/errors.h"

namespace hoverlab {

void CheckTomlText(const std::string& text, const std::string& file, const std::string& kind) {
  int line = 1;
  for (size_t k = 0; k < text.size(); ++k) {
    const auto byte = static_cast<unsigned char>(text[k]);
    if (byte == '\n') ++line;
    const bool control = (byte < 0x20 && byte != '\t' && byte != '\n' && byte != '\r') || byte == 0x7F;
    if (byte >= 0x80 || control) {
      char hex[8];
      std::snprintf(hex, sizeof(hex), "0x%02X", byte);
      throw InputError(file, line, "",
                       std::string(control ? "control character " : "non-ASCII byte ") + hex + ": " + kind +
                           " files must be plain ASCII text (TOML allows no control characters but tab)");
    }
  }
  line = 1;
  size_t line_start = 0;
  for (size_t k = 0; k <= text.size(); ++k) {
    if (k < text.size() && text[k] != '\n') continue;
    const std::string_view this_line(text.data() + line_start, k - line_start);
    const size_t first = this_line.find_first_not_of(" \t\r");
    if (first != std::string_view::npos && this_line[first] == '[') {
      const size_t key = this_line.find_first_not_of("[ \t", first);
      const char c = key == std::string_view::npos ? ']' : this_line[key];
      const bool key_like = std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '-' || c == '"' ||
                            c == '\'';
      if (this_line.find(']', first) == std::string_view::npos || !key_like) {
        throw InputError(file, line, "",
                         "a line that starts with '[' must continue with a key or a number "
                         "and close it on the same line (table headers and array rows)");
      }
    }
    ++line;
    line_start = k + 1;
  }
}

}  // namespace hoverlab
