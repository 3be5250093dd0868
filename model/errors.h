// Error types shared by every host-side stage.
//
// Two tiers (docs/architecture.md): programmer errors (dimension mismatch inside the
// library) are assertions; user data that cannot be used throws one of the
// types below, and the CLI maps them to exit status 2. Anything else that
// escapes is an internal failure (exit status 1).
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

}  // namespace hoverlab
