// File helpers shared by every stage: whole-or-nothing writes, reading a file
// with its SHA-256 for provenance, and the version string.
#pragma once

#include <string>

namespace hoverlab {

// The project version, as written into every JSON output ("hoverlab_version").
const char* Version();

// Reads a whole file; throws InputError naming the file when it cannot be read.
std::string ReadFile(const std::string& path);

// Lower-case hex SHA-256 of the bytes.
std::string Sha256Hex(const std::string& bytes);

// Writes `contents` to a temporary file beside `path`, flushes it and renames
// it over `path`, so a reader never sees a partial file and a failure leaves
// whatever was there before. Throws InputError (the user's to fix: exit 2)
// when the file cannot be written. An interrupt (SIGINT, SIGTERM) while it
// writes removes the temporary file (common/output_paths.h).
void WriteFileAtomic(const std::string& path, const std::string& contents);

}  // namespace hoverlab
