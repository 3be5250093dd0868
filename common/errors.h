// Error types shared by every host-side stage.
//
// Two tiers (docs/architecture.md): a broken precondition inside the library
// (a dimension mismatch, a caller's contract) is a programming error, checked
// by HOVERLAB_CHECK in every build type and thrown as InternalError (exit
// status 1); user data that cannot be used throws InputError or
// NumericalError, and the CLI maps them to exit status 2. Anything else that
// escapes is an internal failure too (exit status 1).
#pragma once

#include <stdexcept>
#include <string>
#include <utility>

namespace hoverlab {

// Bad content in an input file: names the file, the line (0 when unknown)
// and the dotted key path, e.g. "rotors[2].thrust_coefficient".
class InputError : public std::runtime_error {
 public:
  InputError(std::string file, int line, std::string key, const std::string& message)
      : std::runtime_error(Format(file, line, key, message)),
        file_(std::move(file)), line_(line), key_(std::move(key)) {}

  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& key() const { return key_; }

 private:
  static std::string Format(const std::string& file, int line, const std::string& key,
                            const std::string& message) {
    // Appends one piece at a time (operator+ chains trip a GCC 12 -Wrestrict false positive).
    std::string out = file.empty() ? std::string("<input>") : file;
    if (line > 0) out.append(":").append(std::to_string(line));
    if (!key.empty()) out.append(": key '").append(key).append("'");
    out.append(": ").append(message);
    return out;
  }
  std::string file_;
  int line_;
  std::string key_;
};

// A numerical problem built from user data that has no acceptable answer:
// names the matrix (or quantity) and the property that failed, e.g.
// failure "not_stabilizable", subject "(A, B)".
class NumericalError : public std::runtime_error {
 public:
  NumericalError(std::string failure, std::string subject, const std::string& message)
      : std::runtime_error(subject.empty() ? failure + ": " + message
                                           : subject + ": " + failure + ": " + message),
        failure_(std::move(failure)), subject_(std::move(subject)) {}

  // Machine-readable name of the failure, snake_case ("r_not_positive_definite").
  const std::string& failure() const { return failure_; }
  const std::string& subject() const { return subject_; }

 private:
  std::string failure_;
  std::string subject_;
};

// A broken precondition inside hoverlab: a bug, not bad input. Carries the
// condition as written, the source location and what must hold. Thrown by
// HOVERLAB_CHECK; what() reads "FILE:LINE: precondition 'COND' failed: MESSAGE".
class InternalError : public std::logic_error {
 public:
  InternalError(std::string condition, std::string file, int line, std::string message)
      : std::logic_error(Format(condition, file, line, message)),
        condition_(std::move(condition)), file_(std::move(file)), line_(line),
        message_(std::move(message)) {}

  const std::string& condition() const { return condition_; }
  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& message() const { return message_; }

 private:
  static std::string Format(const std::string& condition, const std::string& file, int line,
                            const std::string& message) {
    std::string out = file;
    out.append(":").append(std::to_string(line)).append(": precondition '").append(condition);
    out.append("' failed");
    if (!message.empty()) out.append(": ").append(message);
    return out;
  }
  std::string condition_;
  std::string file_;
  int line_;
  std::string message_;
};

namespace detail {

// The throwing half of HOVERLAB_CHECK, out of line and marked cold so that a
// check costs its comparison and a predicted branch on the success path.
[[noreturn, gnu::cold, gnu::noinline]] inline void ThrowInternalError(const char* condition,
                                                                      const char* file, int line,
                                                                      const char* message) {
  throw InternalError(condition, file, line, message);
}

}  // namespace detail

}  // namespace hoverlab

// HOVERLAB_CHECK(condition, "what must hold"): a precondition that stays on in
// Release builds. Throws hoverlab::InternalError naming the condition, the
// file and line and the message (a string literal) when `condition` is false;
// on success it evaluates `condition` once and builds no string. For
// preconditions on hoverlab's own callers; user data gets InputError or
// NumericalError instead. File names are __FILE__, without the checkout path
// (-fmacro-prefix-map, top-level CMakeLists.txt; see there for ccache).
#define HOVERLAB_CHECK(condition, message)                                                \
  do {                                                                                    \
    if (!(condition)) [[unlikely]] {                                                      \
      ::hoverlab::detail::ThrowInternalError(#condition, __FILE__, __LINE__, "" message); \
    }                                                                                     \
  } while (false)
