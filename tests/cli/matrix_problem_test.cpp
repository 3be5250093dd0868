// The matrix commands' two readers (cli/matrix_problem.h): the plain-layout reader must read
// exactly what the full JSON reader reads, and hand everything else to it.
#include <gtest/gtest.h>

#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "cli/matrix_problem.h"

namespace {

using hoverlab::cli::MatrixCommand;
using hoverlab::cli::MatrixProblem;
using hoverlab::cli::ParseMatrixInput;
using hoverlab::cli::ReadMatrixProblem;
using hoverlab::cli::ReadPlainMatrixProblems;

// Bit-for-bit equality (so +0 and -0 differ, as they would in a solve).
bool SameBits(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<size_t>(a.size())) == 0;
}

void ExpectSameAsFullReader(MatrixCommand command, const std::string& text) {
  bool is_array = false;
  const std::optional<std::vector<MatrixProblem>> plain = ReadPlainMatrixProblems(command, text, is_array);
  ASSERT_TRUE(plain.has_value()) << text;
  const nlohmann::json input = ParseMatrixInput(text, "t.json");
  ASSERT_EQ(input.is_array(), is_array);
  const size_t count = is_array ? input.size() : 1;
  ASSERT_EQ(plain->size(), count);
  for (size_t i = 0; i < count; ++i) {
    const MatrixProblem full = ReadMatrixProblem(command, is_array ? input[i] : input, "t.json", "");
    const MatrixProblem& p = (*plain)[i];
    EXPECT_TRUE(SameBits(p.A, full.A)) << p.A << "\nvs\n" << full.A;
    EXPECT_TRUE(SameBits(p.B, full.B));
    EXPECT_TRUE(SameBits(p.Q, full.Q));
    EXPECT_TRUE(SameBits(p.R, full.R));
    ASSERT_EQ(p.S.has_value(), full.S.has_value());
    if (p.S) {
      EXPECT_TRUE(SameBits(*p.S, *full.S));
    }
    ASSERT_EQ(p.E.has_value(), full.E.has_value());
    if (p.E) {
      EXPECT_TRUE(SameBits(*p.E, *full.E));
    }
    ASSERT_EQ(p.poles.size(), full.poles.size());
    for (Eigen::Index k = 0; k < p.poles.size(); ++k) EXPECT_EQ(p.poles(k), full.poles(k));
  }
}

TEST(PlainMatrixReader, ReadsWhatTheFullReaderReads) {
  // Integers (-0 is the integer 0 to nlohmann, so +0), exponents, the shortest and longest
  // decimal forms, subnormals, keys in any order, null S, whitespace of every kind.
  ExpectSameAsFullReader(MatrixCommand::kCare,
                         "\r\n\t[{\"A\": [[-0, 1e-3],[2E+2, -1.5]], \"B\": [[1],[0]], \"Q\": [[1,0],[0,1]],"
                         " \"R\": [[1]], \"S\": null, \"E\": [[1,0],[0,1]]},\n"
                         " {\"R\":[[2]],\"Q\":[[3]],\"B\":[[1]],\"A\":[[0.1000000000000000055511151231257827]]},"
                         " {\"A\": [[-0.0, 4.9e-324]], \"B\": [[18446744073709551615]], \"Q\": [[-9223372036854775809]],"
                         " \"R\": [[123456789012345678901234567890]], \"S\": [[2.2250738585072011e-308]]}]  ");
  // Zeros with a fraction or an exponent are not integers: -0 keeps its sign.
  ExpectSameAsFullReader(MatrixCommand::kCare,
                         "{\"A\": [[0e5, -0e0, -0.0e-0, 0.5E+1]], \"B\": [[-0.000]], \"Q\": [[-10e-1]], \"R\": [[1]]}");
  ExpectSameAsFullReader(MatrixCommand::kDare, "{\"A\":[[1]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[0]]}");
  ExpectSameAsFullReader(MatrixCommand::kPlace,
                         "{\"A\": [[0,1],[0,0]], \"B\": [[0],[1]], \"poles\": [-1, {\"re\": -2, \"im\": 0.5},"
                         " {\"im\": -0.5, \"re\": -2}, {\"re\": -3}]}");
  ExpectSameAsFullReader(MatrixCommand::kPlace, "{\"poles\": [], \"A\": [[1]], \"B\": [[1]]}");
  ExpectSameAsFullReader(MatrixCommand::kCare, "[]");
}

TEST(PlainMatrixReader, LeavesEverythingElseToTheFullReader) {
  const std::vector<std::string> others = {
      "",                                                           // empty
      "\xEF\xBB\xBF{\"A\":[[1]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",  // a byte-order mark
      "{\"A\":[[1]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]],\"name\":\"x\"}",  // a key it does not read
      "{\"A\":[[1]],\"A\":[[2]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",     // a key twice
      "{\"A\":[[1]],\"B\":[[1]],\"Q\":[[1]]}",                            // a key missing
      "{\"A\":[[1e999]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",           // beyond double range
      "{\"A\":[[1e-400]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",          // below it
      "{\"A\":[[1,2],[3]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",         // ragged rows
      "{\"A\":[[]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",                // an empty row
      "{\"A\":[[01]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",              // not JSON numbers
      "{\"A\":[[1.]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",
      "{\"A\":[[+1]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",
      "{\"A\":[[inf]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",
      "{\"A\":[[-inf]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",
      "{\"A\":[[nan]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",
      "{\"A\":[[-]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",
      "{\"A\":[[.5]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",
      "{\"A\":[[-.5]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",
      "{\"A\":[[-01]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",
      "{\"A\":[[00]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",
      "{\"A\":[[1.e5]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",
      "{\"A\":[[-1.]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",
      "{\"A\":[[1e]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",
      "{\"A\":[[1e+]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",
      "{\"A\":[[1.5E-]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",
      "{\"A\":[[0x1]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",
      "{\"A\":[[1e5.]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",
      "{\"A\":[[\"1\"]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",           // a string
      "{\"\\u0041\":[[1]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",         // an escaped key
      "{\"A\":[[1]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]} x",             // text after it
      "[{\"A\":[[1]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]},]",            // a trailing comma
      "{\"A\":[[1]],\"B\":[[1]],\"poles\":[{\"re\":1,\"re\":2}]}",       // place: a pole key twice
      "{\"A\":[[1]],\"B\":[[1]],\"poles\":[1e]}",                  // place: not JSON numbers
      "{\"A\":[[1]],\"B\":[[1]],\"poles\":[{\"re\":1e+}]}",
      "{\"A\":[[1]],\"B\":[[1]],\"poles\":[{\"re\":1,\"im\":-01}]}",
  };
  for (const std::string& text : others) {
    bool is_array = false;
    EXPECT_FALSE(ReadPlainMatrixProblems(MatrixCommand::kCare, text, is_array).has_value()) << text;
    EXPECT_FALSE(ReadPlainMatrixProblems(MatrixCommand::kPlace, text, is_array).has_value()) << text;
  }
  // Riccati keys are not place's, and the other way round.
  bool is_array = false;
  EXPECT_FALSE(ReadPlainMatrixProblems(MatrixCommand::kPlace, "{\"A\":[[1]],\"B\":[[1]],\"Q\":[[1]],\"R\":[[1]]}",
                                       is_array).has_value());
  EXPECT_FALSE(ReadPlainMatrixProblems(MatrixCommand::kCare, "{\"A\":[[1]],\"B\":[[1]],\"poles\":[1]}",
                                       is_array).has_value());
}

}  // namespace
