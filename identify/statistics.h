// Statistics the identification fits share: an estimate with its 95 %
// interval, the Student t quantile, and linear least squares by QR with a
// heteroscedasticity-consistent covariance.
#pragma once

#include <Eigen/Dense>
#include <string>

namespace hoverlab::identify {

// A fitted number in SI with its 95 % interval [lo, hi] (value -/+ t * SE,
// t the two-sided 95 % Student quantile on `dof` degrees of freedom).
struct Estimate {
  double value = 0.0;
  double standard_error = 0.0;
  double lo = 0.0;
  double hi = 0.0;
  int dof = 0;
  std::string unit;
};

// The estimate `value` +- t_{0.975, dof} * standard_error. dof >= 1.
Estimate WithInterval(double value, double standard_error, int dof, const std::string& unit);

// The 0.975 quantile of Student's t distribution with `dof` >= 1 degrees of
// freedom (12.706 for 1, 2.228 for 10, 1.960 in the limit): bisection on the
// distribution function, which is integrated from the density by Simpson's
// rule (accurate to about 1e-9 here).
double StudentT975(int dof);

// Least squares y ~ X b by Householder QR (column-pivoted, so a rank-deficient
// X is detected: rank_deficient is set and nothing else is filled).
// covariance is HC3 (MacKinnon and White, "Some heteroskedasticity-consistent
// covariance matrix estimators with improved finite sample properties", 1985):
// (X'X)^-1 X' diag(e_i^2 / (1 - h_i)^2) X (X'X)^-1, h_i the leverage of row
// i, so an error that grows with the load (a load cell's) does not narrow the
// interval. X has more rows than columns (precondition, InternalError).
struct LinearFit {
  bool rank_deficient = false;
  Eigen::VectorXd coefficients;
  Eigen::MatrixXd covariance;  // HC3
  Eigen::VectorXd residuals;   // y - X b
  double rms_residual = 0.0;
  int dof = 0;                 // rows - columns
};
LinearFit FitLinear(const Eigen::MatrixXd& X, const Eigen::VectorXd& y);

}  // namespace hoverlab::identify
