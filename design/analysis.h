// Closed-loop analysis: eigenvalues with damping and natural frequency, and
// loop-at-a-time stability margins at the plant input.
//
// Eigenvalues. A discrete eigenvalue z is mapped to s = log(z) / dt (principal
// branch); a continuous one is s itself. Natural frequency wn = |s|, damping
// zeta = -Re(s) / |s| (1 for s = 0 by convention: a pole at the origin or at
// z = 1 is an undamped integrator, reported with wn = 0).
//
// Margins of a scalar loop L (negative feedback: the closed loop is 1/(1+L)):
//   gain crossovers  |L(w)| = 1; phase margin PM = wrap(arg L + pi) in
//                    (-180, 180] deg, the crossover with the smallest |PM|;
//   delay margin     min over crossovers of mod(arg L + pi, 2 pi) / w_c: the
//                    added pure delay that first puts L through -1 (s and, for
//                    a discrete loop, samples);
//   phase crossovers Im L = 0 with Re L < 0; gain margin GM = -20 log10|L|
//                    there, the smallest positive value (gain increase) and
//                    the largest negative one (gain decrease, conditionally
//                    stable loops);
//   disk margin      symmetric (sigma = 0) disk margin of Seiler, Packard and
//                    Gahinet, "An introduction to disk margins", IEEE Control
//                    Systems Magazine 40(5), 2020: alpha = 1 / ||S - 1/2||_inf
//                    = min_w 2 |1 + L| / |1 - L|; the loop tolerates any
//                    simultaneous gain in [(2-alpha)/(2+alpha), (2+alpha)/(2-alpha)]
//                    and phase within +-2 atan(alpha/2).
// Simultaneous (multi-loop) disk margin at the plant input (same paper,
// sec. "Multiple-input, multiple-output systems"): every input j gets its own
// perturbation f_j in the symmetric disk of size alpha, all at once. The
// loop stays stable for every such set iff alpha < 1 / sup_w mu(S(w) - I/2),
// S = (I + L)^-1, mu for diagonal complex perturbations. mu is bounded above
// by min_D sigma_max(D M D^-1) (D diagonal positive), here from the Perron
// scaling of |M| refined by coordinate search in log D; alpha = 1 / that
// bound is therefore a guaranteed (possibly slightly conservative) value.
// Method: L is sampled on a log-spaced grid from omega_min to omega_max (the
// Nyquist frequency pi/dt for a discrete loop, which is also checked as a
// phase crossover); every sign change of log|L| or Im L is refined by
// bisection in log w, and the disk-margin minimum by golden-section search
// between the grid neighbours. Cost: (grid + refinement) evaluations of L.
// The margins only mean something when the closed loop is stable; callers
// check the eigenvalues first.
#pragma once

#include <Eigen/Dense>
#include <complex>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "design/state_space.h"

namespace hoverlab::design {

struct EigenvalueInfo {
  std::complex<double> value;        // z (discrete) or s (continuous)
  double magnitude = 0;              // |z| (discrete) or |s| (continuous)
  std::complex<double> s;            // continuous equivalent log(z)/dt, or value
  double damping_ratio = 1;
  double natural_frequency_rad_s = 0;
};

// Describes each eigenvalue; dt > 0 for discrete eigenvalues, 0 for continuous.
// Sorted slowest first (by natural frequency, then by imaginary part).
std::vector<EigenvalueInfo> DescribeEigenvalues(const Eigen::VectorXcd& eigenvalues, double dt);

// Spectral abscissa (continuous: max Re s) or spectral radius (discrete: max |z|).
double StabilityMeasure(const Eigen::VectorXcd& eigenvalues, double dt);

// True when all eigenvalues are strictly inside the unit circle (discrete) or
// the open left half plane (continuous), with `tolerance` to spare.
bool IsStable(const Eigen::VectorXcd& eigenvalues, double dt, double tolerance = 1e-9);

struct MarginOptions {
  double omega_min_rad_s = 1e-3;
  double omega_max_rad_s = 1e5;      // continuous loops; discrete loops use pi/dt
  int grid_points = 2000;            // log-spaced samples of L
  int max_bisection_steps = 80;      // per crossing, in log w
  double relative_frequency_tolerance = 1e-12;
};

struct LoopMargins {
  std::optional<double> gain_margin_db;        // gain increase to instability; empty = infinite
  std::optional<double> gain_margin_lower_db;  // gain decrease to instability (< 0); empty = none
  std::optional<double> phase_crossover_rad_s; // where gain_margin_db is taken
  std::optional<double> phase_margin_deg;      // empty = |L| never crosses 1
  std::optional<double> gain_crossover_rad_s;  // where phase_margin_deg is taken
  std::optional<double> delay_margin_s;        // empty = no crossover (infinite)
  std::optional<double> delay_margin_samples;  // discrete loops only
  double disk_margin = 0;                      // alpha, symmetric disk
  double disk_margin_frequency_rad_s = 0;      // where the minimum is
  std::optional<double> disk_gain_margin_db;   // 20 log10((2+a)/(2-a)); empty when alpha >= 2
  double disk_phase_margin_deg = 0;            // 2 atan(alpha/2) in degrees
  int evaluations = 0;                         // how many times L was evaluated
};

// Margins of the scalar loop L(w) (discrete when dt > 0).
LoopMargins ComputeLoopMargins(const std::function<std::complex<double>(double)>& loop, double dt,
                               const MarginOptions& options = {});

// Margin floors as one balanced-disk requirement. A balanced disk margin
// alpha (the symmetric disk of ComputeLoopMargins) guarantees a gain margin of
// (2 + alpha)/(2 - alpha) up and its inverse down, and a phase margin of
// 2 atan(alpha/2), simultaneously (P. Seiler, A. Packard, P. Gahinet, "An
// introduction to disk margins", IEEE Control Systems 40(5), 2020). So the
// floors hold whenever alpha >= max(min_disk_margin, 2 (G - 1)/(G + 1),
// 2 tan(PM/2)), G = 10^(min_gain_margin_db/20), PM = min_phase_margin_deg.
// Sufficient, not necessary: a loop can have 45 deg of phase margin with a
// disk margin below 0.83. `binding` names the floor that sets alpha
// ("min_disk_margin", "min_gain_margin_db" or "min_phase_margin_deg"; ties go
// to the earlier one). Floors of 0 ask nothing; arguments must be >= 0 with
// alpha < 2.
struct DiskMarginRequirement {
  double alpha = 0;
  std::string binding;
};
DiskMarginRequirement DiskMarginForFloors(double min_disk_margin, double min_gain_margin_db,
                                          double min_phase_margin_deg);

// The loop transfer matrix at the plant input, L(w) = -C(w) P(w) (m x m), for
// the positive-feedback interconnection of ClosedLoopMatrix (state_space.h).
Eigen::MatrixXcd PlantInputLoop(const StateSpace& plant, const StateSpace& controller,
                                double omega_rad_s);

// Loop-at-a-time return ratio for channel j with the other loops closed:
//   L_j = L_jj - L_jo (I + L_oo)^-1 L_oj.
std::complex<double> LoopAtATime(const Eigen::MatrixXcd& L, int channel);

struct MultiloopDiskMargin {
  double disk_margin = 0;                      // alpha, guaranteed (lower bound)
  double frequency_rad_s = 0;                  // where sup_w of the mu bound is
  std::optional<double> disk_gain_margin_db;   // 20 log10((2+a)/(2-a)); empty when alpha >= 2
  double disk_phase_margin_deg = 0;            // 2 atan(alpha/2) in degrees
  double unstructured_disk_margin = 0;         // 1 / sup_w sigma_max(S - I/2): D = I, more conservative
  int evaluations = 0;                         // loop matrix evaluations
};

// Simultaneous disk margin of the m x m plant-input loop L(w) (discrete when dt > 0).
MultiloopDiskMargin ComputeMultiloopDiskMargin(const std::function<Eigen::MatrixXcd(double)>& loop,
                                               double dt, const MarginOptions& options = {});

struct ClosedLoopAnalysis {
  std::vector<EigenvalueInfo> eigenvalues;
  Eigen::VectorXcd raw_eigenvalues;
  bool stable = false;
  double stability_measure = 0;               // see StabilityMeasure
  std::vector<std::string> channel_names;     // plant inputs
  std::vector<LoopMargins> margins;           // one per channel, loop-at-a-time
  MultiloopDiskMargin simultaneous;           // all plant inputs perturbed at once
};

// Eigenvalues of the closed loop, loop-at-a-time margins at every plant
// input and the simultaneous disk margin there. Both systems must share dt (see ClosedLoopMatrix).
ClosedLoopAnalysis AnalyzeClosedLoop(const StateSpace& plant, const StateSpace& controller,
                                     const std::vector<std::string>& channel_names,
                                     const MarginOptions& options = {});

}  // namespace hoverlab::design
