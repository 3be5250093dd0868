#include "cli/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace hoverlab::cli {
namespace {

std::string Duration(double s) {
  char buffer[32];
  if (s < 60) {
    std::snprintf(buffer, sizeof buffer, "%.1f s", s);
  } else if (s < 3600) {
    std::snprintf(buffer, sizeof buffer, "%d min %02d s", static_cast<int>(s / 60), static_cast<int>(s) % 60);
  } else {
    std::snprintf(buffer, sizeof buffer, "%d h %02d min", static_cast<int>(s / 3600), static_cast<int>(s / 60) % 60);
  }
  return buffer;
}

}  // namespace

bool ProgressLine::StderrIsTerminal() { return ::isatty(STDERR_FILENO) == 1; }

ProgressLine::ProgressLine(std::string label, bool quiet)
    : label_(std::move(label)), enabled_(!quiet && StderrIsTerminal()),
      start_(std::chrono::steady_clock::now()), last_draw_(start_) {}

ProgressLine::~ProgressLine() { Clear(); }

std::string ProgressLine::Format(const std::string& label, double done, double total, const std::string& unit,
                                 double elapsed_s) {
  char counts[96];
  const double fraction = total > 0 ? std::clamp(done / total, 0.0, 1.0) : 0.0;
  if (unit == "%") {
    std::snprintf(counts, sizeof counts, "%.0f %%", 100 * fraction);
  } else {
    std::snprintf(counts, sizeof counts, "%.0f / %.0f%s%s (%.0f %%)", done, total, unit.empty() ? "" : " ",
                  unit.c_str(), 100 * fraction);
  }
  std::string out = label + ": " + counts + ", " + Duration(elapsed_s);
  // The pace of the first half second says little; no estimate before it.
  if (fraction > 0 && fraction < 1 && elapsed_s >= 0.5) out += ", about " + Duration(elapsed_s * (1 - fraction) / fraction) + " left";
  return out;
}

void ProgressLine::Update(double done, double total, const std::string& unit) {
  if (!enabled_) return;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  Draw(Format(label_, done, total, unit, elapsed), done >= total);
}

void ProgressLine::Note(const std::string& text) {
  if (!enabled_) return;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  Draw(label_ + ": " + text + ", " + Duration(elapsed), false);
}

void ProgressLine::Draw(const std::string& text, bool force) {
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return;  // another thread is drawing: this update is not needed
  const auto now = std::chrono::steady_clock::now();
  if (!force && drawn_ && now - last_draw_ < std::chrono::milliseconds(100)) return;
  last_draw_ = now;
  drawn_ = true;
  std::fprintf(stderr, "\r\033[K%s", text.c_str());
  std::fflush(stderr);
}

void ProgressLine::Clear() {
  std::lock_guard lock(mutex_);
  if (!enabled_ || !drawn_) return;
  std::fprintf(stderr, "\r\033[K");
  std::fflush(stderr);
  drawn_ = false;
}

}  // namespace hoverlab::cli
