// The pieces of text every file of the validation report shares: numbers as
// the report prints them, the controllers' colours, and whole-file writes and
// reads that say which file failed.
//
// Internal to the report (report.cpp, report_model.cpp, report_html.cpp,
// report_markdown.cpp, plots.cpp); the public interface is validate/report.h.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>

namespace hoverlab::validate::report {

// printf "%.*g" with `digits` significant digits; "—" when v is not finite.
std::string Fmt(double v, int digits = 4);

// Controller colours, shared by the plots and the HTML (colour-blind safe):
// pd, pid and lqr keep theirs; any other takes the index-th of five more.
std::string ColourOf(const std::string& controller, std::size_t index);

// Writes `text` to `path` (binary, replacing it). std::runtime_error
// "cannot write PATH" on failure.
void WriteText(const std::filesystem::path& path, const std::string& text);

// The bytes of `path`. std::runtime_error "cannot read PATH" on failure.
std::string ReadBytes(const std::filesystem::path& path);

}  // namespace hoverlab::validate::report
