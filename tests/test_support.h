// Small helpers the tests share: one definition each.
#pragma once

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include "common/errors.h"

namespace hoverlab::testing {

// The whole file, byte for byte ("" when it cannot be opened).
inline std::string Slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

// The failure name of the NumericalError that `f` throws, or "no error" when
// it returns; the error's message goes to *message when one is given. Any
// other exception propagates, so the test fails on it.
inline std::string FailureOf(const std::function<void()>& f, std::string* message = nullptr) {
  try {
    f();
  } catch (const NumericalError& e) {
    if (message != nullptr) *message = e.what();
    return e.failure();
  }
  return "no error";
}

// Where the InputError that `f` throws points (key "no error" when it returns). Any other
// exception propagates, so the test fails on it.
struct InputFailure {
  std::string file;
  int line = 0;
  std::string key = "no error";
  std::string message;
};
inline InputFailure InputErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return {e.file(), e.line(), e.key(), e.what()};
  }
  return {};
}

}  // namespace hoverlab::testing
