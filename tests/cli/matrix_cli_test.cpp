// End-to-end tests of `hoverlab care|dare|lqr|dlqr|place`: the built binary
// (HOVERLAB_CLI) run on temporary JSON files, output parsed back.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

#include "tests/test_support.h"

namespace {

using nlohmann::json;

struct CliRun {
  int status = -1;
  std::string out;
  std::string err;
};

using hoverlab::testing::Slurp;

CliRun RunCli(const std::string& args, const std::string& input) {
  static int counter = 0;
  const std::string base = testing::TempDir() + "hoverlab_matrix_" + std::to_string(::getpid()) +
                           "_" + std::to_string(counter++);
  {
    std::ofstream f(base + ".json");
    f << input;
  }
  const std::string cmd = std::string(HOVERLAB_CLI) + " " + args + " " + base + ".json > " + base +
                          ".out 2> " + base + ".err";
  CliRun r;
  const int raw = std::system(cmd.c_str());
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = Slurp(base + ".out");
  r.err = Slurp(base + ".err");
  std::remove((base + ".json").c_str());
  std::remove((base + ".out").c_str());
  std::remove((base + ".err").c_str());
  return r;
}

const char* kLaub = R"({"A": [[0, 1], [0, 0]], "B": [[0], [1]], "Q": [[1, 0], [0, 2]], "R": [[1]]})";

TEST(MatrixCli, CareSingleObjectGivesLaubSolution) {
  const CliRun r = RunCli("care", kLaub);
  ASSERT_EQ(r.status, 0) << r.err;
  const json j = json::parse(r.out);
  ASSERT_TRUE(j.is_object());
  EXPECT_TRUE(j.contains("hoverlab_version"));
  EXPECT_NEAR(j["X"][0][0].get<double>(), 2.0, 1e-13);
  EXPECT_NEAR(j["X"][0][1].get<double>(), 1.0, 1e-13);
  EXPECT_NEAR(j["X"][1][1].get<double>(), 2.0, 1e-13);
  EXPECT_NEAR(j["K"][0][0].get<double>(), 1.0, 1e-13);
  EXPECT_NEAR(j["K"][0][1].get<double>(), 2.0, 1e-13);
  ASSERT_EQ(j["closed_loop_eigenvalues"].size(), 2u);
  for (const json& z : j["closed_loop_eigenvalues"]) EXPECT_LT(z["re"].get<double>(), 0.0);
  EXPECT_LE(j["residual"].get<double>(), 1e-13);
  EXPECT_GT(j["rcond"].get<double>(), 0.0);
  EXPECT_TRUE(j["iterations"].is_number_integer());
  EXPECT_TRUE(j["diagnostics"].is_array());
}

TEST(MatrixCli, LqrDoubleIntegratorGain) {
  const CliRun r = RunCli(
      "lqr", R"({"A": [[0, 1], [0, 0]], "B": [[0], [1]], "Q": [[1, 0], [0, 1]], "R": [[1]]})");
  ASSERT_EQ(r.status, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_NEAR(j["K"][0][0].get<double>(), 1.0, 1e-13);
  EXPECT_NEAR(j["K"][0][1].get<double>(), std::sqrt(3.0), 1e-13);
}

TEST(MatrixCli, DareAndDlqrSolveDarexExample1) {
  for (const char* cmd : {"dare", "dlqr"}) {
    const CliRun r = RunCli(cmd,
                         R"({"A": [[4, 3], [-4.5, -3.5]], "B": [[1], [-1]], "Q": [[9, 6], [6, 4]],
                             "R": [[1]]})");
    ASSERT_EQ(r.status, 0) << r.err;
    const json j = json::parse(r.out);
    const double phi = (1 + std::sqrt(5.0)) / 2;
    EXPECT_NEAR(j["X"][0][0].get<double>(), 9 * phi, 1e-11);
    for (const json& z : j["closed_loop_eigenvalues"]) {
      EXPECT_LT(std::hypot(z["re"].get<double>(), z["im"].get<double>()), 1.0);
    }
  }
}

// R = 0 with an invertible B: the DARE is solved (X = Q, deadbeat K = B^-1 A);
// the CARE, whose gain is R^-1 (...), refuses it naming R.
TEST(MatrixCli, DareSolvesASingularRAndCareRefusesIt) {
  const char* problem = R"({"A": [[2]], "B": [[1]], "Q": [[3]], "R": [[0]]})";
  for (const char* cmd : {"dare", "dlqr"}) {
    const CliRun r = RunCli(cmd, problem);
    ASSERT_EQ(r.status, 0) << cmd << ": " << r.err;
    const json j = json::parse(r.out);
    EXPECT_NEAR(j["X"][0][0].get<double>(), 3.0, 1e-12) << cmd;
    EXPECT_NEAR(j["K"][0][0].get<double>(), 2.0, 1e-12) << cmd;
  }
  const CliRun care = RunCli("care", problem);
  EXPECT_EQ(care.status, 2);
  EXPECT_NE(care.err.find("r_not_positive_definite"), std::string::npos) << care.err;
}

TEST(MatrixCli, ArrayInArrayOutWithAFailedProblemInTheMiddle) {
  const std::string input = std::string("[") + kLaub +
                            R"(, {"A": [[1, 0], [0, -1]], "B": [[0], [1]], "Q": [[1, 0], [0, 1]],
                                   "R": [[1]]}, )" +
                            kLaub + "]";
  const CliRun r = RunCli("care", input);
  EXPECT_EQ(r.status, 2);
  const json j = json::parse(r.out);
  ASSERT_TRUE(j.is_array());
  ASSERT_EQ(j.size(), 3u);
  EXPECT_TRUE(j[0].contains("X"));
  EXPECT_TRUE(j[0].contains("hoverlab_version"));
  EXPECT_EQ(j[1]["failure"], "not_stabilizable");
  EXPECT_TRUE(j[1].contains("error"));
  EXPECT_TRUE(j[1]["diagnostics"].is_array());
  EXPECT_TRUE(j[2].contains("X"));
}

TEST(MatrixCli, ThousandProblemsInOneProcess) {
  json input = json::array();
  for (int i = 0; i < 1000; ++i) {
    const double q = 1.0 + i;
    input.push_back({{"A", {{0.0}}}, {"B", {{1.0}}}, {"Q", {{q}}}, {"R", {{1.0}}}});
  }
  const CliRun r = RunCli("lqr --compact", input.dump());
  ASSERT_EQ(r.status, 0) << r.err;
  const json j = json::parse(r.out);
  ASSERT_EQ(j.size(), 1000u);
  for (int i = 0; i < 1000; i += 97) {
    EXPECT_NEAR(j[i]["X"][0][0].get<double>(), std::sqrt(1.0 + i), 1e-12 * std::sqrt(1.0 + i));
  }
}

TEST(MatrixCli, SingleBadObjectExitsTwoNamingMatrixAndProperty) {
  const CliRun r = RunCli("care",
                       R"({"A": [[0, 1], [0, 0]], "B": [[0], [1]], "Q": [[1, 0], [0, 1]],
                           "R": [[-1]]})");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("R"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("r_not_positive_definite"), std::string::npos) << r.err;
  const CliRun shape = RunCli("care", R"({"A": [[0, 1], [0, 0]], "B": [[0], [1], [2]],
                                       "Q": [[1, 0], [0, 1]], "R": [[1]]})");
  EXPECT_EQ(shape.status, 2);
  EXPECT_NE(shape.err.find("B"), std::string::npos) << shape.err;
  EXPECT_NE(shape.err.find("wrong_shape"), std::string::npos) << shape.err;
  const CliRun missing = RunCli("care", R"({"A": [[0]], "B": [[1]], "R": [[1]]})");
  EXPECT_EQ(missing.status, 2);
  EXPECT_NE(missing.err.find("'Q'"), std::string::npos) << missing.err;
  const CliRun ragged = RunCli("dare", R"({"A": [[0, 1], [0]], "B": [[1], [1]], "Q": [[1, 0], [0, 1]],
                                        "R": [[1]]})");
  EXPECT_EQ(ragged.status, 2);
  EXPECT_NE(ragged.err.find("A[1]"), std::string::npos) << ragged.err;
  const CliRun not_json = RunCli("care", "{\"A\": [[0]],\n \"B\": oops}");
  EXPECT_EQ(not_json.status, 2);
  EXPECT_NE(not_json.err.find(":2"), std::string::npos) << not_json.err;
}

TEST(MatrixCli, AnUnactuatedUnstableProblemIsRefusedNotStoppedInsideLapack) {
  // Fuzzer finding (cli_matrix_fuzz): with B = 0 the balanced retry handed
  // LAPACK's dgebal a NaN, whose xerbla stopped the whole process mid-batch.
  const CliRun r = RunCli("care", R"([{"A": [[0, 1], [0, 0]], "B": [[0], [1]], "Q": [[2, 0], [0, 2]], "R": [[5]]},
    {"A": [[2, 9], [4, 2]], "B": [[0], [0]], "Q": [[-73, -5], [-5, -2]], "R": [[1]], "S": null}])");
  EXPECT_EQ(r.status, 2) << r.err;
  const nlohmann::json out = nlohmann::json::parse(r.out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_TRUE(out[0].contains("X"));
  EXPECT_EQ(out[1].value("failure", ""), "not_stabilizable") << out[1].dump();
}

TEST(MatrixCli, NumberBeyondDoubleRangeIsBadInputNotAnInternalError) {
  // Fuzzer finding (tests/cli/fuzz): nlohmann reports 1e999 as out_of_range, not parse_error,
  // and it escaped the reader as an internal failure (exit 1).
  for (const char* cmd : {"care", "place"}) {
    const CliRun r = RunCli(cmd, R"({"A": [[1e999]], "B": [[1]], "Q": [[1]], "R": [[1]], "poles": [-1]})");
    EXPECT_EQ(r.status, 2) << cmd << ": " << r.err;
    EXPECT_NE(r.err.find("not finite"), std::string::npos) << r.err;
  }
}

TEST(MatrixCli, LqrRejectsIndefiniteCostButCareSolvesIt) {
  // CAREX example 11 (Q indefinite): CARE has X = [2 1; 1 1]; LQR refuses the cost.
  const char* problem =
      R"({"A": [[3, 1], [4, 2]], "B": [[1], [1]], "Q": [[-11, -5], [-5, -2]], "R": [[1]]})";
  const CliRun care = RunCli("care", problem);
  ASSERT_EQ(care.status, 0) << care.err;
  // At d = 0 the Hamiltonian has a double eigenvalue: X is only accurate to
  // about sqrt(eps) there (the library test bounds it by 1e3 eps cond).
  EXPECT_NEAR(json::parse(care.out)["X"][1][1].get<double>(), 1.0, 1e-6);
  const CliRun lqr = RunCli("lqr", problem);
  EXPECT_EQ(lqr.status, 2);
  EXPECT_NE(lqr.err.find("cost_not_positive_semidefinite"), std::string::npos) << lqr.err;
}

TEST(MatrixCli, PlaceWithRealAndComplexPoles) {
  const CliRun r = RunCli("place", R"({"A": [[0, 1], [0, 0]], "B": [[0], [1]],
                                    "poles": [{"re": -1, "im": 2}, {"re": -1, "im": -2}]})");
  ASSERT_EQ(r.status, 0) << r.err;
  const json j = json::parse(r.out);
  // (s + 1)^2 + 4 = s^2 + 2 s + 5: K = [5, 2].
  EXPECT_NEAR(j["K"][0][0].get<double>(), 5.0, 1e-12);
  EXPECT_NEAR(j["K"][0][1].get<double>(), 2.0, 1e-12);
  EXPECT_EQ(j["method"], "ackermann");
  EXPECT_EQ(j["achieved_poles"].size(), 2u);
  EXPECT_GE(j["conditioning"].get<double>(), 1.0);
  EXPECT_TRUE(j.contains("hoverlab_version"));

  const CliRun mimo = RunCli("place", R"([{"A": [[0, 1, 0], [0, 0, 1], [1, 2, 3]],
                                        "B": [[1, 0], [0, 0], [0, 1]], "poles": [-1, -2, -3]},
                                       {"A": [[0, 1], [0, 0]], "B": [[0], [1]],
                                        "poles": [{"re": -1, "im": 1}, -2]}])");
  EXPECT_EQ(mimo.status, 2);
  const json a = json::parse(mimo.out);
  EXPECT_EQ(a[0]["method"], "kautsky-nichols-van-dooren");
  EXPECT_EQ(a[1]["failure"], "missing_conjugate");
}

TEST(MatrixCli, ReadsStandardInput) {
  const std::string base = testing::TempDir() + "hoverlab_matrix_stdin";
  {
    std::ofstream f(base + ".json");
    f << kLaub;
  }
  const std::string cmd =
      std::string(HOVERLAB_CLI) + " care - < " + base + ".json > " + base + ".out 2>&1";
  const int raw = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(raw));
  EXPECT_EQ(WEXITSTATUS(raw), 0);
  const json j = json::parse(Slurp(base + ".out"));
  EXPECT_NEAR(j["X"][0][0].get<double>(), 2.0, 1e-13);
  std::remove((base + ".json").c_str());
  std::remove((base + ".out").c_str());
}

}  // namespace
