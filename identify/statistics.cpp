// Student t quantile and the QR least-squares fit with HC3 covariance
// (identify/statistics.h).
#include "identify/statistics.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <numbers>

#include "common/errors.h"

namespace hoverlab::identify {
namespace {

// P(T <= x) for x >= 0: 1/2 plus the integral of the density from 0 to x.
// The density is smooth and unimodal, so 4000 Simpson panels over [0, x] are
// enough for the quantiles used here (x below 15).
double StudentCdf(double x, int dof) {
  const double nu = dof;
  const double log_norm =
      std::lgamma((nu + 1.0) / 2.0) - std::lgamma(nu / 2.0) - 0.5 * std::log(nu * std::numbers::pi);
  const auto density = [&](double t) { return std::exp(log_norm - (nu + 1.0) / 2.0 * std::log1p(t * t / nu)); };
  const int panels = 4000;
  const double h = x / panels;
  double sum = density(0.0) + density(x);
  for (int k = 1; k < panels; ++k) sum += density(k * h) * (k % 2 == 1 ? 4.0 : 2.0);
  return 0.5 + sum * h / 3.0;
}

}  // namespace

double StudentT975(int dof) {
  HOVERLAB_CHECK(dof >= 1, "a t quantile needs at least one degree of freedom");
  if (dof > 1000) return 1.959964;  // the normal quantile to the digits shown anywhere
  // A bisection costs about 10 ms; a fit asks for the same few dof again and again.
  static std::mutex mutex;
  static std::map<int, double> known;
  {
    const std::lock_guard<std::mutex> lock(mutex);
    if (const auto it = known.find(dof); it != known.end()) return it->second;
  }
  double lo = 1.9, hi = 13.0;  // t_{0.975} lies in here for every dof >= 1
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (StudentCdf(mid, dof) < 0.975 ? lo : hi) = mid;
  }
  const std::lock_guard<std::mutex> lock(mutex);
  return known[dof] = 0.5 * (lo + hi);
}

Estimate WithInterval(double value, double standard_error, int dof, const std::string& unit) {
  HOVERLAB_CHECK(dof >= 1, "an interval needs at least one degree of freedom");
  Estimate e;
  e.value = value;
  e.standard_error = standard_error;
  e.dof = dof;
  e.unit = unit;
  const double half = StudentT975(dof) * standard_error;
  e.lo = value - half;
  e.hi = value + half;
  return e;
}

LinearFit FitLinear(const Eigen::MatrixXd& X, const Eigen::VectorXd& y) {
  HOVERLAB_CHECK(X.rows() == y.size(), "one observation per row of X");
  HOVERLAB_CHECK(X.rows() > X.cols() && X.cols() >= 1, "more observations than coefficients");
  LinearFit fit;
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(X);
  if (qr.rank() < X.cols()) {
    fit.rank_deficient = true;
    return fit;
  }
  fit.coefficients = qr.solve(y);
  fit.residuals = y - X * fit.coefficients;
  fit.dof = static_cast<int>(X.rows() - X.cols());
  fit.rms_residual = std::sqrt(fit.residuals.squaredNorm() / static_cast<double>(X.rows()));
  // (X'X)^-1 from R of the pivoted QR: X P = Q R, so (X'X)^-1 = P R^-1 R^-T P'.
  const Eigen::Index p = X.cols();
  const Eigen::MatrixXd R = qr.matrixR().topLeftCorner(p, p).triangularView<Eigen::Upper>();
  const Eigen::MatrixXd r_inv = R.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(p, p));
  const Eigen::MatrixXd perm = qr.colsPermutation();
  const Eigen::MatrixXd xtx_inv = perm * r_inv * r_inv.transpose() * perm.transpose();
  Eigen::MatrixXd meat = Eigen::MatrixXd::Zero(p, p);
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    const Eigen::VectorXd xi = X.row(i).transpose();
    const double leverage = std::min(xi.dot(xtx_inv * xi), 0.999999);  // h_i < 1 for full rank
    const double scaled = fit.residuals(i) / (1.0 - leverage);
    meat += scaled * scaled * xi * xi.transpose();
  }
  fit.covariance = xtx_inv * meat * xtx_inv;
  return fit;
}

}  // namespace hoverlab::identify
