// LQR weight tuning (`hoverlab tune --controller lqr`): the Bryson scalings
// of the flight-loop DLQR/LQI of design/hover_design.h chosen by Ipopt so that
// the result meets the margin floors of the tune spec on every plant sample at
// the least LQ cost. What it returns is still a DLQR: K solves the DARE of the
// flight loop with the tuned Q and R.
//
// Variables: log-scales s, with the maxima of `hoverlab design` (m, d) scaled
//   max_input_j     = m_j exp(s_j),      j = thrust, tau_x, tau_y, tau_z
//   max_deviation_i = d_i exp(s_g(i)),   groups g: rate (p q r), position
//                     (x y z), velocity (vx vy vz); integral: every max_integral.
//   The attitude group (roll pitch yaw) is the reference (s = 0): Q and R scaled
//   together give the same K, so one scale is redundant. |s| <= log_scale_bound.
// Plant samples: those of the tune spec (tune_model.h: mass, inertia, k_T,
//   motor time constant), each the flight loop of the perturbed airframe at its
//   own hover (PerturbedFlightLoop). The controller is the firmware's
//   (FlightLoopLqiController: the predictor runs the nominal model), designed on
//   the nominal flight loop.
// Objective: mean_s J_s(s) / mean_s J_s(0), with the weights of controllers.lqr
//   held fixed as the measure of performance:
//     J_s = trace(P Sigma0),  P = Acl' P Acl + Qcl,
//   Acl the closed loop of sample s (ClosedLoopMatrix), Qcl = Q on the kept
//   states and the integrators plus u'Ru (u the controller's output),
//   Sigma0 = diag(max_deviation^2) on the kept states. The DLQR minimises J on
//   the nominal sample for s = 0, so the ratio says what the floors cost.
// Constraints: disk_margin[input, sample] = 2 exp(-KS_k f_k) >= alpha_floor,
//   f_k = ln|1 - L_j| - ln|1 + L_j| at the grid w_k of [margins], L_j the loop
//   at a time at virtual input j (LoopAtATime of PlantInputLoop, analysis.h):
//   the smooth bound of tune_problem.h on this loop.
// Derivatives: central differences in s (finite_difference_step); each
//   evaluation is one DARE and the frequency responses on the grid.
// After Ipopt the exact margins (ComputeLoopMargins on every input and sample)
//   must meet the floors within margins.verify_tolerance; otherwise
//   NumericalError "tune_infeasible" naming the constraint, e.g.
//   "disk_margin[tau_x, m+ I- kT- tau+]". Ipopt failing or ending infeasible:
//   "tune_infeasible" / "tune_failed" naming the most violated constraint, as
//   the PID tuning (tune.h). The default weights unstable on a sample:
//   "no_stabilizing_warm_start".
#pragma once

#include <Eigen/Dense>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "design/hover_design.h"
#include "design/tune.h"
#include "design/tune_spec.h"
#include "model/airframe.h"

namespace hoverlab::design {

struct LqrTuneResult {
  std::vector<std::string> variable_names;   // "max_input.thrust", ..., "max_deviation.rate", "max_integral"
  Eigen::VectorXd log_scale;                 // the solution
  StateFeedbackController controller;        // the tuned DLQR, analysed on the nominal flight loop
  std::vector<std::string> sample_labels;
  Eigen::VectorXd sample_cost, default_sample_cost;  // J_s(s), J_s(0)
  double cost_ratio_to_default = 0;          // mean J_s(s) / mean J_s(0)
  std::vector<TuneConstraintValue> constraints;
  std::vector<std::string> active_constraints;
  std::string ipopt_status;
  int iterations = 0;
  int evaluations = 0;                       // DLQR designs
  TuneTiming timing;
  double margin_floor = 0;
  std::string margin_floor_key;
  std::vector<TuneMarginCheck> margin_checks;  // exact, every input and sample (axis = input)
};

// The tuning. Throws InputError (spec.source, key margins.enabled) when the
// spec has no margin floors (without them the default weights are optimal),
// NumericalError as above.
LqrTuneResult TuneLqrWeights(const model::Airframe& airframe, const HoverDesign& design, const TuneSpec& spec,
                             const TuneProgress& progress = {});

// Adds controllers.lqr_tuned, the state_feedback_predictor layout of
// controllers.lqr (codegen and validate run it unchanged), with a "tuning"
// block (log-scales, cost ratio, Ipopt report, constraints, exact margins).
void AddTunedLqr(nlohmann::json& gains, const LqrTuneResult& result, const HoverDesign& design,
                 const TuneSpec& spec);

}  // namespace hoverlab::design
