// A streaming JSON writer for the matrix commands' results: the same text
// nlohmann::json's dump() gives for the same values (compact, or indented by
// `indent` spaces in its layout), written straight into one string instead
// of through a document tree. A batch of 12-state CARE results spent more
// time building and serialising the tree than solving the equation
// (bench/compare_riccati_cli.py).
//
// Numbers: doubles as their shortest round-trip decimal (std::to_chars), in
// nlohmann's notation (fixed with ".0" for whole numbers up to 1e15,
// "0.000123" down to 1e-5, otherwise "1.5e-07"/"1e+20"); NaN and infinities
// as null, as nlohmann writes them. nlohmann's grisu2 is not always the
// shortest, so a digit string can differ in a rare case; the value it parses
// to does not (tests/cli/json_writer_test.cpp). Strings are escaped as
// nlohmann escapes them ('"', '\\', control characters); other bytes pass
// through.
//
// The caller writes a well-formed sequence (keys only inside objects, one
// value after each key); the writer does not check it.
#pragma once

#include <Eigen/Dense>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace hoverlab::cli {

class JsonWriter {
 public:
  // indent < 0: compact (one line, no spaces), as dump(-1).
  JsonWriter(std::string& out, int indent) : out_(out), indent_(indent) {}

  void BeginObject() { Open('{'); }
  void EndObject() { Close('}'); }
  void BeginArray() { Open('['); }
  void EndArray() { Close(']'); }
  void Key(std::string_view key);

  void Number(double value);
  void Integer(long long value);
  void Bool(bool value);
  void String(std::string_view value);

  // Arrays of rows (docs/architecture.md), of numbers, of strings.
  void Rows(const Eigen::MatrixXd& m);
  void Numbers(const Eigen::VectorXd& v);
  void Strings(const std::vector<std::string>& v);
  // [{"re": ..., "im": ...}, ...]
  void ComplexList(const Eigen::VectorXcd& v);

 private:
  void Open(char bracket);
  void Close(char bracket);
  void BeforeValue();
  void NewLine();
  void AppendEscaped(std::string_view value);

  std::string& out_;
  int indent_;
  // Per open container: whether it has an element yet.
  std::vector<bool> has_element_;
  bool after_key_ = false;
  // Rows: where each entry above the diagonal of a square matrix was written (offset, length).
  std::vector<std::pair<std::size_t, std::size_t>> upper_text_;
};

// The characters nlohmann::json writes for a double (see above), appended.
void AppendJsonNumber(std::string& out, double value);

}  // namespace hoverlab::cli
