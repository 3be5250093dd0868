// identify/statistics.h: the t quantile against published tables, and the
// QR fit with its HC3 covariance against the closed form.
#include "identify/statistics.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/errors.h"

namespace {

using hoverlab::identify::FitLinear;
using hoverlab::identify::StudentT975;

TEST(StatisticsTest, StudentQuantileMatchesTables) {
  // Two-sided 95 % critical values (any statistics table, e.g. NIST/SEMATECH e-Handbook 1.3.6.7.2).
  EXPECT_NEAR(StudentT975(1), 12.706, 5e-4);
  EXPECT_NEAR(StudentT975(2), 4.303, 5e-4);
  EXPECT_NEAR(StudentT975(5), 2.571, 5e-4);
  EXPECT_NEAR(StudentT975(10), 2.228, 5e-4);
  EXPECT_NEAR(StudentT975(30), 2.042, 5e-4);
  EXPECT_NEAR(StudentT975(100), 1.984, 5e-4);
  EXPECT_NEAR(StudentT975(100000), 1.960, 5e-4);
  EXPECT_THROW(StudentT975(0), hoverlab::InternalError);
}

TEST(StatisticsTest, ThroughZeroFitAndHc3MatchTheClosedForm) {
  Eigen::MatrixXd X(4, 1);
  Eigen::VectorXd y(4);
  X << 1, 2, 3, 4;
  y << 1.1, 1.9, 3.2, 3.9;
  const auto fit = FitLinear(X, y);
  ASSERT_FALSE(fit.rank_deficient);
  const double sxx = 1 + 4 + 9 + 16, k = (1.1 + 3.8 + 9.6 + 15.6) / sxx;
  EXPECT_NEAR(fit.coefficients(0), k, 1e-14);
  double meat = 0;
  for (int i = 0; i < 4; ++i) {
    const double e = y(i) - k * X(i, 0), h = X(i, 0) * X(i, 0) / sxx;
    meat += X(i, 0) * X(i, 0) * e * e / ((1 - h) * (1 - h));
  }
  EXPECT_NEAR(fit.covariance(0, 0), meat / (sxx * sxx), 1e-15);
  EXPECT_EQ(fit.dof, 3);
}

TEST(StatisticsTest, ExactLineHasZeroResidualAndRankDeficiencyIsReported) {
  Eigen::MatrixXd X(3, 2);
  X << 0, 1, 1, 1, 2, 1;
  Eigen::VectorXd y(3);
  y << 5, 7, 9;
  const auto fit = FitLinear(X, y);
  EXPECT_NEAR(fit.coefficients(0), 2.0, 1e-12);
  EXPECT_NEAR(fit.coefficients(1), 5.0, 1e-12);
  EXPECT_LT(fit.rms_residual, 1e-12);
  Eigen::MatrixXd same(3, 2);
  same << 1, 1, 1, 1, 1, 1;
  EXPECT_TRUE(FitLinear(same, y).rank_deficient);
}

}  // namespace
