// One updating status line on stderr for a long stage (Monte Carlo, report
// plotting, tune): "LABEL: 340 / 1000 (34 %), 2.1 s, about 4.0 s left".
//
// Shown only on a terminal (isatty on stderr) and without --quiet: a log
// file or a pipe gets no carriage returns. Results go to stdout, progress and
// warnings to stderr. The estimate of the time left is elapsed * (total -
// done) / done, the pace so far. Update is thread-safe and redraws at most
// every 0.1 s, so callers may call it once per unit of work.
#pragma once

#include <chrono>
#include <mutex>
#include <string>

namespace hoverlab::cli {

class ProgressLine {
 public:
  // quiet: never draw (--quiet). Otherwise draws when stderr is a terminal.
  ProgressLine(std::string label, bool quiet);
  ~ProgressLine();  // clears the line
  ProgressLine(const ProgressLine&) = delete;
  ProgressLine& operator=(const ProgressLine&) = delete;

  // done of total units; unit names what is counted ("runs", "%").
  void Update(double done, double total, const std::string& unit = "");
  // A line without a known total: "LABEL: TEXT, 2.1 s".
  void Note(const std::string& text);
  // Erases the line (the next output starts on a clean line).
  void Clear();

  bool enabled() const { return enabled_; }

  // True when stderr is a terminal.
  static bool StderrIsTerminal();

  // The text of one update (no control characters), for tests.
  static std::string Format(const std::string& label, double done, double total, const std::string& unit,
                            double elapsed_s);

 private:
  void Draw(const std::string& text, bool force);
  std::string label_;
  bool enabled_ = false;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
  std::mutex mutex_;
};

}  // namespace hoverlab::cli
