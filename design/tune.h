// Constrained structured gain optimisation (`hoverlab tune`): the per-axis
// PD/PID gains of the firmware minimising the LQ cost of tune_problem.h,
// averaged or worst-case over the plant samples, subject to the spec's
// constraints, solved by Ipopt (interior point, A. Waechter and L. T.
// Biegler, Math. Programming 106(1), 2006) through its C++ TNLP interface
// with a limited-memory (L-BFGS) Hessian and exact first derivatives.
//
// Scaling: Ipopt sees x_i = theta_i / s_i with s_i the warm-start magnitude
// of gain i, and the objective J / J_LQR (mean over samples of J divided by
// the mean of J_LQR; "worst": min t s.t. J_s / J_LQR,s <= t), so both are
// of order one.
//
// Warm start: the given gains (the pole-placement PID of `hoverlab design`)
// when they stabilise every sample; otherwise a stabilising guess,
// kp = J wn^2, kd = 2 zeta wn J (zeta = 0.9), ki = kp wn / 4, wn lowered
// from the spec's warm_start_max_bandwidth_rad_s by 15 % steps until every
// closed loop has rho < 1 (and <= the decay radius when that constraint is on).
//
// Failures: NumericalError with failure "tune_infeasible" (Ipopt reports a
// locally infeasible problem, or ends at a point violating a constraint) or
// "tune_failed" (any other Ipopt status), subject = the constraint that could
// not be met (the most violated at Ipopt's last point) and the message
// carrying Ipopt's status in words; "no_stabilizing_warm_start" when no guess
// stabilises every sample.
//
// Margin floors (spec [margins]): after Ipopt every axis loop on every sample
// is analysed exactly (ComputeLoopMargins); a disk margin below the enforced
// floor, or a gain or phase margin below its own floor, by more than
// margin_verify_tolerance (relative) is "tune_infeasible" with subject the
// constraint, e.g. "disk_margin[roll, m+ I- kT+ tau-]", and the exact value,
// the floor and the spec key that sets it in the message.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "design/analysis.h"
#include "design/tune_problem.h"
#include "design/tune_spec.h"
#include "model/airframe.h"

namespace hoverlab::design {

struct TuneConstraintValue {
  std::string name;
  double value = 0, lower = 0, upper = 0;  // +-inf where one-sided
  double multiplier = 0;                   // Ipopt's lambda at the solution
  bool active = false;                     // within activity_tolerance of a bound
  std::optional<double> unaggregated;      // the true peak (peak_command_*), KS aside
};

// The exact margins (ComputeLoopMargins, analysis.h) of one axis loop on one
// plant sample, broken at its virtual input; computed after Ipopt when the
// margin floors are on.
struct TuneMarginCheck {
  std::string axis, sample, input;   // "roll", "nominal", "tau_x"
  LoopMargins margins;
};

// The floors an exact margin check holds a loop to (tune spec [margins]).
struct TuneMarginFloors {
  double disk_margin = 0;            // the enforced balanced disk margin (DiskMarginForFloors)
  std::string disk_margin_key;       // the spec key that sets it
  double gain_margin_db = 0, phase_margin_deg = 0;
  double tolerance = 0;              // relative shortfall accepted
};

// Empty when `margins` meet every floor; otherwise a sentence with the exact
// value and the floor, and `kind` set to "disk_margin", "phase_margin",
// "gain_margin" or "gain_margin_lower".
std::string MarginFloorShortfall(const LoopMargins& margins, const TuneMarginFloors& floors, std::string& kind);

struct TuneTiming {
  double setup_s = 0;           // samples, models, J_LQR, warm start
  double inside_ipopt_s = 0;    // wall time of IpoptApplication::OptimizeTNLP
  double evaluations_s = 0;     // of which in our callbacks (cost, constraints, derivatives)
  double after_s = 0;           // final evaluation, rounding, eigenvalues
  double total_s = 0;
};

struct TuneResult {
  std::vector<std::string> axis_names;       // tuned axes, in order
  std::vector<int> axis_output_index;        // virtual input driven (0 thrust .. 3 tau_z)
  std::vector<double> axis_max_output;       // output_limit / integrator_limit
  std::vector<PidAxisGains> gains;           // the solution (rounded when fixed point)
  std::vector<PidAxisGains> warm_start;
  std::string warm_start_source;             // "given" or "stabilising_rule"
  std::vector<std::string> sample_labels;
  Eigen::VectorXd sample_cost, lqr_sample_cost, warm_start_sample_cost;
  double cost_ratio_to_lqr = 0;              // mean J / mean J_LQR
  double worst_sample_ratio = 0;             // max_s J_s / J_LQR,s
  double warm_start_cost_ratio = 0;          // same for the warm start
  std::vector<TuneConstraintValue> constraints;
  std::vector<std::string> active_constraints;
  std::string ipopt_status;                  // in words
  int iterations = 0;
  TuneTiming timing;
  std::vector<Eigen::VectorXcd> nominal_closed_loop_eigenvalues;  // per axis
  double max_lyapunov_residual = 0;
  std::optional<double> quantization_step;   // fixed point: the grid the gains were rounded to
  std::optional<double> cost_ratio_before_rounding;
  std::vector<std::string> diagnostics;
  std::string aggregate;                     // mean or worst
  // Margin floors (empty checks when off): the disk margin enforced, the spec
  // key that sets it, and the exact margins of every axis and sample.
  double margin_floor = 0;
  std::string margin_floor_key;
  std::vector<TuneMarginCheck> margin_checks;
};

// Called after each Ipopt iteration with (iteration, max_iter).
using TuneProgress = std::function<void(int iteration, int max_iterations)>;

struct TuneOptions {
  IpoptSettings ipopt;
  std::string aggregate = "mean";
  std::string fixed_point_format = "none";
  double fixed_point_full_scale = 0;
  double warm_start_max_bandwidth_rad_s = 40;
  double activity_tolerance = 1e-4;          // relative distance to a bound counted as active
  double margin_verify_tolerance = 1e-3;     // relative shortfall of an exact margin accepted
  TuneProgress progress;                     // after each Ipopt iteration; may be empty
};

// The optimiser on a prepared problem (the tests build problems by hand).
// The axes' warm_start gains seed it (see above).
TuneResult TuneProblemWithIpopt(const TuneProblem& problem, const TuneOptions& options);

// The whole tuning of an airframe: BuildTuneProblemData (tune_model.h), then
// TuneProblemWithIpopt. warm_start: roll, pitch, yaw, z.
TuneResult TunePid(const model::Airframe& airframe, const TuneSpec& spec,
                   const std::optional<std::vector<PidAxisGains>>& warm_start = std::nullopt,
                   const TuneProgress& progress = {});

// The LQ cost ratio (mean J / mean J_LQR) of given gains on the airframe's
// problem, e.g. the pole-placement PID of `hoverlab design`. Infinity when a
// loop is unstable.
double CostRatioToLqr(const model::Airframe& airframe, const TuneSpec& spec,
                      const std::vector<PidAxisGains>& gains);

// Adds controllers.pid_tuned (the "pid_axes" layout of docs/gains-format.md,
// so codegen, firmware and validate run it unchanged) to a gains.json object,
// with the Ipopt report, the cost ratio to LQR, the constraint values and the
// active constraints. Leaves every other key alone.
void AddTunedController(nlohmann::json& gains, const TuneResult& result, const TuneSpec& spec);

// Reads roll, pitch, yaw, z gains from controllers.<name> of a gains.json
// object (the warm start); nullopt when that controller is absent.
std::optional<std::vector<PidAxisGains>> PidGainsFromJson(const nlohmann::json& gains,
                                                          const std::string& name);

}  // namespace hoverlab::design
