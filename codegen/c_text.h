// User text (names, paths, versions read from gains.json) as it may appear in
// generated C: one escaping rule for comments and string literals alike.
//
// EscapeForC(text) returns text that is, at the same time,
//   - the body of a C string literal ("..." around it) that denotes exactly
//     the bytes of `text`, and
//   - inert inside a /* ... */ comment: it cannot end the comment, open a
//     nested one, splice lines or form a trigraph.
// Rules: printable ASCII is kept except
//   \  -> \134   (the output never ends in a backslash: no line splice)
//   "  -> \"
//   ?  -> \?     (no trigraph such as ??/ or ??=, whatever comes around it)
//   *  -> \052   (no */ and no /*, whatever comes around it)
// and every other byte (control characters, newline, tab, DEL, non-ASCII
// UTF-8) becomes a three-digit octal escape \ooo, which no following digit
// can extend. The result is safe in any context of the generated text, not
// only where a '/' or '?' happens to be next to it. Pure function.
#pragma once

#include <string>
#include <string_view>

namespace hoverlab::codegen {

std::string EscapeForC(std::string_view text);

}  // namespace hoverlab::codegen
