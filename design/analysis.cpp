#include "design/analysis.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "common/errors.h"

namespace hoverlab::design {
namespace {

using Complex = std::complex<double>;
constexpr double kPi = std::numbers::pi;

// Wraps an angle to (-pi, pi].
double WrapPi(double angle) {
  double a = std::fmod(angle + kPi, 2 * kPi);
  if (a <= 0) a += 2 * kPi;
  return a - kPi;
}

// Counts evaluations of L so the result can say how much work it did.
struct CountedLoop {
  const std::function<Complex(double)>& loop;
  int evaluations = 0;
  Complex operator()(double w) {
    ++evaluations;
    return loop(w);
  }
};

// Bisection in log w on a scalar function with f(lo) and f(hi) of opposite sign.
template <typename F>
double Bisect(F&& f, double lo, double hi, const MarginOptions& options) {
  double flo = f(lo);
  for (int i = 0; i < options.max_bisection_steps; ++i) {
    const double mid = std::sqrt(lo * hi);
    const double fmid = f(mid);
    if ((fmid < 0) == (flo < 0)) {
      lo = mid;
      flo = fmid;
    } else {
      hi = mid;
    }
    if (hi - lo <= options.relative_frequency_tolerance * hi) break;
  }
  return std::sqrt(lo * hi);
}

// Golden-section minimisation in log w on [lo, hi].
template <typename F>
double GoldenMinimum(F&& f, double lo, double hi, const MarginOptions& options) {
  const double ratio = (std::sqrt(5.0) - 1) / 2;
  double a = std::log(lo), b = std::log(hi);
  double c = b - ratio * (b - a), d = a + ratio * (b - a);
  double fc = f(std::exp(c)), fd = f(std::exp(d));
  for (int i = 0; i < options.max_bisection_steps; ++i) {
    if (fc < fd) {
      b = d; d = c; fd = fc;
      c = b - ratio * (b - a);
      fc = f(std::exp(c));
    } else {
      a = c; c = d; fc = fd;
      d = a + ratio * (b - a);
      fd = f(std::exp(d));
    }
    if (b - a <= options.relative_frequency_tolerance) break;
  }
  return std::exp((a + b) / 2);
}

double DiskValue(Complex L) {
  const double den = std::abs(1.0 - L);
  if (den == 0) return std::numeric_limits<double>::infinity();
  return 2 * std::abs(1.0 + L) / den;
}

// sigma_max(D M D^-1) for D = diag(exp(log_d)).
double ScaledNorm(const Eigen::MatrixXcd& M, const Eigen::VectorXd& log_d) {
  Eigen::MatrixXcd X = M;
  for (Eigen::Index r = 0; r < M.rows(); ++r)
    for (Eigen::Index c = 0; c < M.cols(); ++c) X(r, c) *= std::exp(log_d(r) - log_d(c));
  return Eigen::JacobiSVD<Eigen::MatrixXcd>(X).singularValues()(0);
}

// The Perron scaling of |M|: with D = diag(sqrt(y_i / x_i)), x and y the right and left
// Perron vectors, D|M|D^-1 has equal left and right Perron vectors, so
// sigma_max(D M D^-1) <= sigma_max(D |M| D^-1) = rho(|M|).
Eigen::VectorXd PerronLogScaling(const Eigen::MatrixXcd& M) {
  const Eigen::Index m = M.rows();
  Eigen::MatrixXd A = M.cwiseAbs();
  A.array() += 1e-12 * std::max(A.maxCoeff(), std::numeric_limits<double>::min());  // irreducible
  Eigen::VectorXd x = Eigen::VectorXd::Ones(m), y = x;
  for (int k = 0; k < 100; ++k) {
    x = (A * x).normalized();
    y = (A.transpose() * y).normalized();
  }
  Eigen::VectorXd log_d(m);
  for (Eigen::Index i = 0; i < m; ++i) log_d(i) = 0.5 * (std::log(y(i)) - std::log(x(i)));
  return log_d.array() - log_d(0);
}

// Upper bound of mu(M) for diagonal complex perturbations: the Perron scaling, then
// `sweeps` passes of golden-section search on each log d_i (i >= 1; d_0 = 1), which never
// increase the bound (sigma_max(D M D^-1) is convex in log D).
double MuUpperBound(const Eigen::MatrixXcd& M, int sweeps, const MarginOptions& options) {
  if (M.rows() == 1) return std::abs(M(0, 0));
  Eigen::VectorXd log_d = PerronLogScaling(M);
  double best = ScaledNorm(M, log_d);
  for (int sweep = 0; sweep < sweeps; ++sweep) {
    for (Eigen::Index i = 1; i < M.rows(); ++i) {
      Eigen::VectorXd trial = log_d;
      auto f = [&](double t) {
        trial(i) = std::log(t);
        return ScaledNorm(M, trial);
      };
      const double centre = std::exp(log_d(i));
      const double t = GoldenMinimum(f, centre / 20, centre * 20, options);
      trial(i) = std::log(t);
      const double value = ScaledNorm(M, trial);
      if (value < best) {
        best = value;
        log_d = trial;
      }
    }
  }
  return best;
}

}  // namespace

std::vector<EigenvalueInfo> DescribeEigenvalues(const Eigen::VectorXcd& eigenvalues, double dt) {
  std::vector<EigenvalueInfo> out;
  out.reserve(eigenvalues.size());
  for (Eigen::Index i = 0; i < eigenvalues.size(); ++i) {
    EigenvalueInfo info;
    info.value = eigenvalues(i);
    info.magnitude = std::abs(info.value);
    if (dt > 0) {
      info.s = info.magnitude == 0 ? Complex(-std::numeric_limits<double>::infinity(), 0)
                                   : std::log(info.value) / dt;
    } else {
      info.s = info.value;
    }
    const double wn = std::abs(info.s);
    if (!std::isfinite(wn)) {
      // z = 0: a pure delay, infinitely fast and not oscillatory.
      info.natural_frequency_rad_s = std::numeric_limits<double>::infinity();
      info.damping_ratio = 1;
    } else {
      info.natural_frequency_rad_s = wn;
      info.damping_ratio = wn == 0 ? 1.0 : -info.s.real() / wn;
    }
    out.push_back(info);
  }
  std::sort(out.begin(), out.end(), [](const EigenvalueInfo& a, const EigenvalueInfo& b) {
    if (a.natural_frequency_rad_s != b.natural_frequency_rad_s)
      return a.natural_frequency_rad_s < b.natural_frequency_rad_s;
    return a.value.imag() < b.value.imag();
  });
  return out;
}

double StabilityMeasure(const Eigen::VectorXcd& eigenvalues, double dt) {
  double measure = -std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < eigenvalues.size(); ++i) {
    measure = std::max(measure, dt > 0 ? std::abs(eigenvalues(i)) : eigenvalues(i).real());
  }
  return measure;
}

bool IsStable(const Eigen::VectorXcd& eigenvalues, double dt, double tolerance) {
  if (!eigenvalues.allFinite()) return false;
  const double measure = StabilityMeasure(eigenvalues, dt);
  return dt > 0 ? measure < 1 - tolerance : measure < -tolerance;
}

DiskMarginRequirement DiskMarginForFloors(double min_disk_margin, double min_gain_margin_db,
                                          double min_phase_margin_deg) {
  HOVERLAB_CHECK(min_disk_margin >= 0 && min_gain_margin_db >= 0 && min_phase_margin_deg >= 0,
                 "the margin floors are non-negative (the spec reader rejects the rest)");
  const double g = std::pow(10.0, min_gain_margin_db / 20);
  const double from_gain = 2 * (g - 1) / (g + 1);
  const double from_phase = 2 * std::tan(min_phase_margin_deg * kPi / 360);
  DiskMarginRequirement r{min_disk_margin, "min_disk_margin"};
  if (from_gain > r.alpha) r = {from_gain, "min_gain_margin_db"};
  if (from_phase > r.alpha) r = {from_phase, "min_phase_margin_deg"};
  HOVERLAB_CHECK(r.alpha < 2, "a disk margin below 2 (the spec reader bounds the floors)");
  return r;
}

LoopMargins ComputeLoopMargins(const std::function<Complex(double)>& loop, double dt,
                               const MarginOptions& options) {
  HOVERLAB_CHECK(options.grid_points >= 2 && options.omega_min_rad_s > 0,
                 "a frequency grid of two or more points from a positive frequency");
  CountedLoop L{loop};
  const bool discrete = dt > 0;
  const double w_max = discrete ? kPi / dt : options.omega_max_rad_s;
  const double w_min = std::min(options.omega_min_rad_s, w_max / 10);
  const int n = options.grid_points;
  std::vector<double> w(n);
  std::vector<Complex> values(n);
  for (int i = 0; i < n; ++i) {
    w[i] = w_min * std::pow(w_max / w_min, static_cast<double>(i) / (n - 1));
    values[i] = L(w[i]);
  }
  if (discrete) w[n - 1] = w_max;  // exactly Nyquist despite pow rounding

  LoopMargins m;
  // Gain crossovers: phase and delay margins.
  auto log_magnitude = [&](double x) { return std::log(std::abs(L(x))); };
  double best_pm = std::numeric_limits<double>::infinity();
  double best_delay = std::numeric_limits<double>::infinity();
  for (int i = 0; i + 1 < n; ++i) {
    const double a = std::log(std::abs(values[i])), b = std::log(std::abs(values[i + 1]));
    if (!std::isfinite(a) || !std::isfinite(b) || (a < 0) == (b < 0)) continue;
    const double wc = Bisect(log_magnitude, w[i], w[i + 1], options);
    const double phase = std::arg(L(wc));
    const double pm = WrapPi(phase + kPi);
    if (std::abs(pm) < std::abs(best_pm)) {
      best_pm = pm;
      m.phase_margin_deg = pm * 180 / kPi;
      m.gain_crossover_rad_s = wc;
    }
    double lag = std::fmod(phase + kPi, 2 * kPi);
    if (lag < 0) lag += 2 * kPi;
    best_delay = std::min(best_delay, lag / wc);
  }
  if (std::isfinite(best_delay)) {
    m.delay_margin_s = best_delay;
    if (discrete) m.delay_margin_samples = best_delay / dt;
  }

  // Phase crossovers: gain margins.
  auto consider_phase_crossover = [&](double wp, Complex value) {
    if (value.real() >= 0) return;
    const double gm_db = -20 * std::log10(std::abs(value));
    if (gm_db > 0) {
      if (!m.gain_margin_db || gm_db < *m.gain_margin_db) {
        m.gain_margin_db = gm_db;
        m.phase_crossover_rad_s = wp;
      }
    } else if (!m.gain_margin_lower_db || gm_db > *m.gain_margin_lower_db) {
      m.gain_margin_lower_db = gm_db;
    }
  };
  auto imaginary = [&](double x) { return L(x).imag(); };
  // Im L(Nyquist) is 0 by symmetry for a discrete loop: its last interval is
  // left out here and Nyquist itself is checked below.
  const int intervals = discrete ? n - 2 : n - 1;
  for (int i = 0; i < intervals; ++i) {
    const double a = values[i].imag(), b = values[i + 1].imag();
    if ((a < 0) == (b < 0)) continue;
    if (values[i].real() >= 0 && values[i + 1].real() >= 0) continue;
    const double wp = Bisect(imaginary, w[i], w[i + 1], options);
    consider_phase_crossover(wp, L(wp));
  }
  if (discrete) consider_phase_crossover(w_max, values[n - 1]);

  // Disk margin: minimum of 2|1+L|/|1-L| over the grid, refined.
  int best = 0;
  double best_value = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    const double v = DiskValue(values[i]);
    if (v < best_value) {
      best_value = v;
      best = i;
    }
  }
  double w_disk = w[best];
  if (best > 0 && best + 1 < n) {
    auto disk = [&](double x) { return DiskValue(L(x)); };
    const double refined = GoldenMinimum(disk, w[best - 1], w[best + 1], options);
    const double refined_value = disk(refined);
    if (refined_value < best_value) {
      best_value = refined_value;
      w_disk = refined;
    }
  }
  m.disk_margin = best_value;
  m.disk_margin_frequency_rad_s = w_disk;
  if (best_value < 2) {
    m.disk_gain_margin_db = 20 * std::log10((2 + best_value) / (2 - best_value));
  }
  m.disk_phase_margin_deg = 2 * std::atan(best_value / 2) * 180 / kPi;
  m.evaluations = L.evaluations;
  return m;
}

MultiloopDiskMargin ComputeMultiloopDiskMargin(const std::function<Eigen::MatrixXcd(double)>& loop,
                                               double dt, const MarginOptions& options) {
  HOVERLAB_CHECK(options.grid_points >= 2 && options.omega_min_rad_s > 0,
                 "a frequency grid of two or more points from a positive frequency");
  MultiloopDiskMargin out;
  const bool discrete = dt > 0;
  const double w_max = discrete ? kPi / dt : options.omega_max_rad_s;
  const double w_min = std::min(options.omega_min_rad_s, w_max / 10);
  const int n = options.grid_points;
  constexpr int kSweeps = 3;
  // M(w) = (I + L)^-1 - I/2; infinite norm when I + L is singular (closed-loop pole on the boundary).
  auto centred_sensitivity = [&](double w, bool& singular) {
    ++out.evaluations;
    const Eigen::MatrixXcd L = loop(w);
    Eigen::MatrixXcd I = Eigen::MatrixXcd::Identity(L.rows(), L.cols());
    const Eigen::FullPivLU<Eigen::MatrixXcd> lu(I + L);
    singular = !lu.isInvertible();
    Eigen::MatrixXcd M = singular ? I : Eigen::MatrixXcd(lu.solve(I));
    M.diagonal().array() -= 0.5;
    return M;
  };
  std::vector<double> w(n), bound(n), unstructured(n);
  std::vector<bool> refined(n, false);
  std::vector<Eigen::MatrixXcd> sensitivity(n);
  double worst_unstructured = 0;
  for (int i = 0; i < n; ++i) {
    w[i] = w_min * std::pow(w_max / w_min, static_cast<double>(i) / (n - 1));
    if (discrete && i == n - 1) w[i] = w_max;
    bool singular = false;
    sensitivity[i] = centred_sensitivity(w[i], singular);
    if (singular) {
      out.disk_margin = 0;
      out.frequency_rad_s = w[i];
      out.disk_phase_margin_deg = 0;
      return out;
    }
    unstructured[i] = Eigen::JacobiSVD<Eigen::MatrixXcd>(sensitivity[i]).singularValues()(0);
    worst_unstructured = std::max(worst_unstructured, unstructured[i]);
    bound[i] = std::min(unstructured[i], MuUpperBound(sensitivity[i], 0, options));
  }
  // Refine the largest bound until the largest is a refined one: every value is an upper bound
  // of mu at its frequency, so the maximum is then an upper bound of the sampled sup.
  int worst = 0;
  for (int guard = 0; guard < n; ++guard) {
    worst = static_cast<int>(std::max_element(bound.begin(), bound.end()) - bound.begin());
    if (refined[worst]) break;
    bound[worst] = std::min(bound[worst], MuUpperBound(sensitivity[worst], kSweeps, options));
    refined[worst] = true;
  }
  double worst_value = bound[worst], w_worst = w[worst];
  if (worst > 0 && worst + 1 < n) {
    auto negative_bound = [&](double x) {
      bool singular = false;
      const Eigen::MatrixXcd M = centred_sensitivity(x, singular);
      return singular ? -std::numeric_limits<double>::infinity() : -MuUpperBound(M, kSweeps, options);
    };
    const double x = GoldenMinimum(negative_bound, w[worst - 1], w[worst + 1], options);
    const double value = -negative_bound(x);
    if (value > worst_value) {
      worst_value = value;
      w_worst = x;
    }
  }
  out.disk_margin = worst_value > 0 ? 1 / worst_value : std::numeric_limits<double>::infinity();
  out.unstructured_disk_margin =
      worst_unstructured > 0 ? 1 / worst_unstructured : std::numeric_limits<double>::infinity();
  out.frequency_rad_s = w_worst;
  if (out.disk_margin < 2) out.disk_gain_margin_db = 20 * std::log10((2 + out.disk_margin) / (2 - out.disk_margin));
  out.disk_phase_margin_deg = 2 * std::atan(out.disk_margin / 2) * 180 / kPi;
  return out;
}

Eigen::MatrixXcd PlantInputLoop(const StateSpace& plant, const StateSpace& controller,
                                double omega_rad_s) {
  const Eigen::MatrixXcd P = FrequencyResponse(plant, omega_rad_s);
  const Eigen::MatrixXcd C = FrequencyResponse(controller, omega_rad_s);
  return -C * P;
}

Complex LoopAtATime(const Eigen::MatrixXcd& L, int channel) {
  const int m = static_cast<int>(L.rows());
  HOVERLAB_CHECK(L.cols() == m && channel >= 0 && channel < m,
                 "a square loop matrix and a channel within it");
  if (m == 1) return L(0, 0);
  std::vector<int> others;
  for (int i = 0; i < m; ++i)
    if (i != channel) others.push_back(i);
  const int k = m - 1;
  Eigen::MatrixXcd Loo(k, k);
  Eigen::VectorXcd Loj(k);
  Eigen::RowVectorXcd Ljo(k);
  for (int a = 0; a < k; ++a) {
    Loj(a) = L(others[a], channel);
    Ljo(a) = L(channel, others[a]);
    for (int b = 0; b < k; ++b) Loo(a, b) = L(others[a], others[b]);
  }
  Loo.diagonal().array() += 1.0;
  return L(channel, channel) - (Ljo * Loo.partialPivLu().solve(Loj))(0);
}

ClosedLoopAnalysis AnalyzeClosedLoop(const StateSpace& plant, const StateSpace& controller,
                                     const std::vector<std::string>& channel_names,
                                     const MarginOptions& options) {
  HOVERLAB_CHECK(static_cast<int>(channel_names.size()) == plant.inputs(),
                 "one channel name per plant input");
  ClosedLoopAnalysis result;
  const Eigen::MatrixXd A = ClosedLoopMatrix(plant, controller);
  result.raw_eigenvalues = A.eigenvalues();
  result.eigenvalues = DescribeEigenvalues(result.raw_eigenvalues, plant.dt);
  result.stability_measure = StabilityMeasure(result.raw_eigenvalues, plant.dt);
  result.stable = IsStable(result.raw_eigenvalues, plant.dt);
  result.channel_names = channel_names;
  for (int j = 0; j < plant.inputs(); ++j) {
    auto loop = [&, j](double w) { return LoopAtATime(PlantInputLoop(plant, controller, w), j); };
    result.margins.push_back(ComputeLoopMargins(loop, plant.dt, options));
  }
  result.simultaneous = ComputeMultiloopDiskMargin(
      [&](double w) { return PlantInputLoop(plant, controller, w); }, plant.dt, options);
  return result;
}

}  // namespace hoverlab::design
