// Ipopt driver of the structured-gain tuning (tune.h).
#include <coin/IpIpoptApplication.hpp>
#include <coin/IpSolveStatistics.hpp>
#include <coin/IpTNLP.hpp>

#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "design/ipopt_setup.h"
#include "design/tune.h"
#include "design/tune_model.h"
#include "common/errors.h"

namespace hoverlab::design {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kInf = std::numeric_limits<double>::infinity();

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}


// The NLP in Ipopt's scaled variables x = theta / scale (and t for "worst").
class TuneTnlp : public TrackedTnlp {
 public:
  TuneTnlp(const TuneProblem& problem, Eigen::VectorXd theta0, bool worst, TuneProgress progress = {},
           int max_iterations = 0)
      : TrackedTnlp(std::move(progress), max_iterations), problem_(problem), worst_(worst) {
    const int nv = problem.variable_count();
    scale_ = theta0.cwiseAbs().cwiseMax(1e-6);
    x0_ = theta0.cwiseQuotient(scale_);
    lqr_ = problem.lqr_sample_cost();
    n_ = nv + (worst ? 1 : 0);
    const int S = static_cast<int>(lqr_.size());
    m_ = static_cast<int>(problem.constraint_info().size()) + (worst ? S : 0);
    if (worst) {
      const TuneEvaluation ev = problem.Evaluate(theta0, false);
      t0_ = ev.stable ? (ev.sample_cost.cwiseQuotient(lqr_)).maxCoeff() * 1.01 : 1e3;
    }
  }

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac,
                    Ipopt::Index& nnz_h, IndexStyleEnum& style) override {
    n = n_;
    m = m_;
    nnz_jac = n_ * m_;
    nnz_h = 0;
    style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m,
                       Ipopt::Number* g_l, Ipopt::Number* g_u) override {
    const int nv = problem_.variable_count();
    for (int i = 0; i < nv; ++i) {
      x_l[i] = problem_.lower()(i) / scale_(i);
      x_u[i] = problem_.upper()(i) / scale_(i);
    }
    if (worst_) {
      x_l[n - 1] = 0;
      x_u[n - 1] = 2e19;
    }
    const auto& info = problem_.constraint_info();
    for (std::size_t i = 0; i < info.size(); ++i) {
      g_l[i] = std::isfinite(info[i].lower) ? info[i].lower : -2e19;
      g_u[i] = std::isfinite(info[i].upper) ? info[i].upper : 2e19;
    }
    for (int i = static_cast<int>(info.size()); i < m; ++i) {
      g_l[i] = -2e19;
      g_u[i] = 0;
    }
    return true;
  }

  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool, Ipopt::Number*,
                          Ipopt::Number*, Ipopt::Index, bool, Ipopt::Number*) override {
    if (!init_x) return false;
    for (int i = 0; i < problem_.variable_count(); ++i) x[i] = x0_(i);
    if (worst_) x[n - 1] = t0_;
    return true;
  }

  bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number& f) override {
    if (worst_) {
      f = x[n - 1];
      return true;
    }
    const TuneEvaluation& ev = At(x);
    if (!ev.stable) return false;
    f = ev.sample_cost.mean() / lqr_.mean();
    return true;
  }

  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number* grad) override {
    if (worst_) {
      for (int i = 0; i < n - 1; ++i) grad[i] = 0;
      grad[n - 1] = 1;
      return true;
    }
    const TuneEvaluation& ev = At(x);
    if (!ev.stable) return false;
    const Eigen::RowVectorXd g = ev.sample_cost_gradient.colwise().mean() / lqr_.mean();
    for (int i = 0; i < problem_.variable_count(); ++i) grad[i] = g(i) * scale_(i);
    return true;
  }

  bool eval_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index m,
              Ipopt::Number* g) override {
    const TuneEvaluation& ev = At(x);
    const int nc = static_cast<int>(ev.constraints.size());
    for (int i = 0; i < nc; ++i) g[i] = ev.constraints(i);
    if (worst_) {
      if (!ev.stable) return false;
      for (int s = nc; s < m; ++s) g[s] = ev.sample_cost(s - nc) / lqr_(s - nc) - x[n - 1];
    }
    return ev.constraints.allFinite();
  }

  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Index,
                  Ipopt::Index* rows, Ipopt::Index* cols, Ipopt::Number* values) override {
    if (values == nullptr) {
      DenseJacobianStructure(m, n, rows, cols);
      return true;
    }
    const TuneEvaluation& ev = At(x);
    const int nv = problem_.variable_count();
    const int nc = static_cast<int>(ev.constraints.size());
    int k = 0;
    for (int i = 0; i < nc; ++i) {
      for (int j = 0; j < nv; ++j) values[k++] = ev.constraint_jacobian(i, j) * scale_(j);
      if (worst_) values[k++] = 0;
    }
    if (worst_) {
      if (!ev.stable) return false;
      for (int s = 0; s < m - nc; ++s) {
        for (int j = 0; j < nv; ++j) values[k++] = ev.sample_cost_gradient(s, j) / lqr_(s) * scale_(j);
        values[k++] = -1;
      }
    }
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn status, Ipopt::Index, const Ipopt::Number* x,
                         const Ipopt::Number*, const Ipopt::Number*, Ipopt::Index m,
                         const Ipopt::Number*, const Ipopt::Number* lambda, Ipopt::Number,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    theta_ = Eigen::VectorXd(problem_.variable_count());
    for (int i = 0; i < problem_.variable_count(); ++i) theta_(i) = x[i] * scale_(i);
    RecordFinish(status, lambda, m);
  }

  const Eigen::VectorXd& theta() const { return theta_; }

 private:
  const TuneEvaluation& At(const Ipopt::Number* x) {
    const int nv = problem_.variable_count();
    Eigen::VectorXd theta(nv);
    for (int i = 0; i < nv; ++i) theta(i) = x[i] * scale_(i);
    if (!cached_ || theta != cached_theta_) {
      const auto start = Clock::now();
      cache_ = problem_.Evaluate(theta, true);
      AddEvaluationTime(start);
      cached_theta_ = theta;
      cached_ = true;
    }
    return cache_;
  }

  const TuneProblem& problem_;
  bool worst_;
  int n_ = 0, m_ = 0;
  Eigen::VectorXd scale_, x0_, lqr_;
  double t0_ = 1;
  bool cached_ = false;
  Eigen::VectorXd cached_theta_;
  TuneEvaluation cache_;
  Eigen::VectorXd theta_;
};

bool AllStable(const TuneProblem& problem, const Eigen::VectorXd& theta, int axis, double radius) {
  for (std::size_t s = 0; s < problem.data().samples.size(); ++s) {
    const Eigen::MatrixXd Acl = problem.ClosedLoop(theta, axis, static_cast<int>(s));
    const double rho = Eigen::EigenSolver<Eigen::MatrixXd>(Acl, false).eigenvalues().cwiseAbs().maxCoeff();
    if (!(rho < radius)) return false;
  }
  return true;
}

// The given warm start when it stabilises every sample, else the rule of tune.h.
std::vector<PidAxisGains> WarmStart(const TuneProblem& problem, const TuneOptions& options,
                                    std::string& source, std::vector<std::string>& diagnostics) {
  const TuneProblemData& data = problem.data();
  std::vector<PidAxisGains> gains;
  for (const TuneAxis& axis : data.axes) gains.push_back(axis.warm_start);
  const double radius = data.decay_enabled ? std::min(data.decay_radius, 1.0 - 1e-6) : 1.0 - 1e-6;
  source = "given";
  for (std::size_t a = 0; a < data.axes.size(); ++a) {
    const TuneAxis& axis = data.axes[a];
    const bool given = axis.warm_start.kp > 0 || axis.warm_start.kd > 0;
    if (given && AllStable(problem, problem.Pack(gains), static_cast<int>(a), radius)) continue;
    if (given) {
      diagnostics.push_back("warm start for " + axis.name +
                            " does not stabilise every sample within the decay radius; "
                            "using the stabilising rule");
    }
    source = given ? "given, partly replaced by stabilising_rule" : "stabilising_rule";
    bool found = false;
    for (double wn = options.warm_start_max_bandwidth_rad_s; wn > 1e-3 && !found; wn *= 0.85) {
      PidAxisGains g = axis.warm_start;
      const double zeta = 0.9;
      g.kp = axis.inertia * wn * wn;
      g.kd = 2 * zeta * wn * axis.inertia;
      g.ki = data.integral ? g.kp * wn / 4 : 0.0;
      g.kp = std::clamp(g.kp, axis.bounds.kp_min, axis.bounds.kp_max);
      g.kd = std::clamp(g.kd, axis.bounds.kd_min, axis.bounds.kd_max);
      if (data.integral) g.ki = std::clamp(g.ki, std::max(axis.bounds.ki_min, 1e-9), axis.bounds.ki_max);
      gains[a] = g;
      found = AllStable(problem, problem.Pack(gains), static_cast<int>(a), radius);
    }
    if (!found) {
      throw NumericalError("no_stabilizing_warm_start", "axis " + axis.name,
                           "no PID from the warm-start rule stabilises every plant sample "
                           "within the gain bounds and the decay radius");
    }
  }
  return gains;
}

const char* OutputName(int output_index) {
  static const char* names[4] = {"thrust", "tau_x", "tau_y", "tau_z"};
  return names[output_index];
}

// The exact margins of every axis loop and sample (tune.h), and the first floor
// missed by more than the tolerance: its constraint name and a sentence.
struct MarginVerdict {
  std::vector<TuneMarginCheck> checks;
  std::string failed_constraint, message;
};

MarginVerdict VerifyMargins(const TuneProblem& problem, const Eigen::VectorXd& theta,
                            double tolerance) {
  const TuneProblemData& data = problem.data();
  const TuneMarginFloors floors{data.margin_floor, data.margin_floor_key, data.margin_min_gain_db,
                                data.margin_min_phase_deg, tolerance};
  MarginVerdict verdict;
  for (std::size_t s = 0; s < data.samples.size(); ++s) {
    for (std::size_t a = 0; a < data.axes.size(); ++a) {
      TuneMarginCheck check;
      check.axis = data.axes[a].name;
      check.sample = data.samples[s].label;
      check.input = OutputName(data.axes[a].output_index);
      check.margins = ComputeLoopMargins(
          [&](double w) { return problem.LoopAt(theta, static_cast<int>(a), static_cast<int>(s), w); },
          data.dt);
      verdict.checks.push_back(check);
      if (!verdict.failed_constraint.empty()) continue;
      std::string kind;
      const std::string shortfall = MarginFloorShortfall(check.margins, floors, kind);
      if (!shortfall.empty()) {
        verdict.failed_constraint = kind + "[" + check.axis + ", " + check.sample + "]";
        verdict.message = shortfall;
      }
    }
  }
  return verdict;
}

}  // namespace

std::string MarginFloorShortfall(const LoopMargins& m, const TuneMarginFloors& floors, std::string& kind) {
  std::ostringstream os;
  os.precision(6);
  const double low = 1 - floors.tolerance;
  if (m.disk_margin < floors.disk_margin * low) {
    kind = "disk_margin";
    os << "exact disk margin " << m.disk_margin << " at " << m.disk_margin_frequency_rad_s
       << " rad/s below the floor " << floors.disk_margin << " (set by " << floors.disk_margin_key << ")";
  } else if (m.phase_margin_deg && *m.phase_margin_deg < floors.phase_margin_deg * low) {
    kind = "phase_margin";
    os << "exact phase margin " << *m.phase_margin_deg << " deg below margins.min_phase_margin_deg "
       << floors.phase_margin_deg;
  } else if (m.gain_margin_db && *m.gain_margin_db < floors.gain_margin_db * low) {
    kind = "gain_margin";
    os << "exact gain margin " << *m.gain_margin_db << " dB below margins.min_gain_margin_db "
       << floors.gain_margin_db;
  } else if (m.gain_margin_lower_db && -*m.gain_margin_lower_db < floors.gain_margin_db * low) {
    kind = "gain_margin_lower";
    os << "exact lower gain margin " << *m.gain_margin_lower_db << " dB above -margins.min_gain_margin_db "
       << -floors.gain_margin_db;
  }
  return os.str();
}

std::string IpoptStatusInWords(Ipopt::SolverReturn status) {
  switch (status) {
    case Ipopt::SUCCESS: return "solve succeeded";
    case Ipopt::MAXITER_EXCEEDED: return "maximum iterations exceeded";
    case Ipopt::CPUTIME_EXCEEDED: return "maximum CPU time exceeded";
    case Ipopt::STOP_AT_TINY_STEP: return "search direction became too small";
    case Ipopt::STOP_AT_ACCEPTABLE_POINT: return "solved to acceptable level";
    case Ipopt::LOCAL_INFEASIBILITY: return "converged to a point of local infeasibility";
    case Ipopt::USER_REQUESTED_STOP: return "stopped by the user callback";
    case Ipopt::FEASIBLE_POINT_FOUND: return "feasible point found";
    case Ipopt::DIVERGING_ITERATES: return "iterates diverging";
    case Ipopt::RESTORATION_FAILURE: return "restoration phase failed";
    case Ipopt::ERROR_IN_STEP_COMPUTATION: return "error in step computation";
    case Ipopt::INVALID_NUMBER_DETECTED: return "invalid number detected";
    case Ipopt::TOO_FEW_DEGREES_OF_FREEDOM: return "too few degrees of freedom";
    case Ipopt::INVALID_OPTION: return "invalid option";
    case Ipopt::OUT_OF_MEMORY: return "out of memory";
    case Ipopt::INTERNAL_ERROR: return "internal error";
    case Ipopt::UNASSIGNED: return "no status (solver did not run)";
  }
  return "unknown status";
}

Ipopt::SmartPtr<Ipopt::IpoptApplication> MakeIpoptApplication(const IpoptSettings& settings) {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetNumericValue("tol", settings.tol);
  app->Options()->SetNumericValue("acceptable_tol", settings.acceptable_tol);
  app->Options()->SetNumericValue("constr_viol_tol", settings.constraint_violation_tol);
  app->Options()->SetIntegerValue("max_iter", settings.max_iter);
  app->Options()->SetIntegerValue("print_level", settings.print_level);
  app->Options()->SetStringValue("hessian_approximation", "limited-memory");
  app->Options()->SetIntegerValue("limited_memory_max_history", settings.limited_memory_max_history);
  app->Options()->SetStringValue("mu_strategy", "adaptive");
  if (app->Initialize() != Ipopt::Solve_Succeeded) {
    throw NumericalError("tune_failed", "ipopt", "Ipopt did not initialise (options rejected)");
  }
  return app;
}

IpoptRun RunIpoptTimed(const IpoptSettings& settings, TrackedTnlp& nlp, Clock::time_point started) {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = MakeIpoptApplication(settings);
  IpoptRun run;
  const auto t_ipopt = Clock::now();
  run.timing.setup_s = Seconds(started, t_ipopt);
  app->OptimizeTNLP(&nlp);
  run.finished = Clock::now();
  run.timing.inside_ipopt_s = Seconds(t_ipopt, run.finished);
  run.timing.evaluations_s = nlp.evaluation_seconds();
  run.status = IpoptStatusInWords(nlp.status());
  run.iterations = nlp.iterations();
  if (Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = app->Statistics(); Ipopt::IsValid(stats)) {
    run.iterations = stats->IterationCount();
  }
  return run;
}

namespace {

// The most violated constraint (none: violation 0, empty name).
struct WorstConstraint {
  double violation = 0;
  std::string name;
};

// Fills result.constraints (value, bounds, multiplier, activity within
// `activity_tolerance`, the unaggregated quantity) and
// result.active_constraints from the final evaluation `ev`.
WorstConstraint ReportConstraints(const TuneProblem& problem, const TuneEvaluation& ev,
                                  const Eigen::VectorXd& multipliers, double activity_tolerance,
                                  TuneResult& result) {
  const auto& info = problem.constraint_info();
  WorstConstraint worst;
  for (std::size_t i = 0; i < info.size(); ++i) {
    TuneConstraintValue c;
    c.name = info[i].name;
    c.value = ev.constraints(static_cast<Eigen::Index>(i));
    c.lower = info[i].lower;
    c.upper = info[i].upper;
    if (multipliers.size() > static_cast<Eigen::Index>(i))
      c.multiplier = multipliers(static_cast<Eigen::Index>(i));
    const double tol_u = activity_tolerance * std::max(1.0, std::abs(c.upper));
    const double tol_l = activity_tolerance * std::max(1.0, std::abs(c.lower));
    c.active = (std::isfinite(c.upper) && c.value >= c.upper - tol_u) ||
               (std::isfinite(c.lower) && c.value <= c.lower + tol_l);
    if (std::isfinite(ev.unaggregated(static_cast<Eigen::Index>(i))))
      c.unaggregated = ev.unaggregated(static_cast<Eigen::Index>(i));
    const double violation = std::max(std::isfinite(c.upper) ? c.value - c.upper : 0.0,
                                      std::isfinite(c.lower) ? c.lower - c.value : 0.0);
    if (violation > worst.violation) {
      worst.violation = violation;
      worst.name = c.name;
    }
    if (c.active) result.active_constraints.push_back(c.name);
    result.constraints.push_back(c);
  }
  return worst;
}

}  // namespace

TuneResult TuneProblemWithIpopt(const TuneProblem& problem, const TuneOptions& options) {
  const auto t_start = Clock::now();
  const TuneProblemData& data = problem.data();
  TuneResult result;
  result.aggregate = options.aggregate;
  for (const TuneAxis& axis : data.axes) {
    result.axis_names.push_back(axis.name);
    result.axis_output_index.push_back(axis.output_index);
    result.axis_max_output.push_back(axis.max_output);
  }
  for (const TuneSampleInfo& s : data.samples) result.sample_labels.push_back(s.label);
  result.lqr_sample_cost = problem.lqr_sample_cost();

  result.warm_start = WarmStart(problem, options, result.warm_start_source, result.diagnostics);
  const Eigen::VectorXd theta0 = problem.Pack(result.warm_start);
  const TuneEvaluation ev0 = problem.Evaluate(theta0, false);
  result.warm_start_sample_cost = ev0.sample_cost;
  result.warm_start_cost_ratio = ev0.sample_cost.mean() / result.lqr_sample_cost.mean();

  Ipopt::SmartPtr<TuneTnlp> nlp =
      new TuneTnlp(problem, theta0, options.aggregate == "worst", options.progress, options.ipopt.max_iter);
  const IpoptRun run = RunIpoptTimed(options.ipopt, *nlp, t_start);
  const auto t_after = run.finished;
  result.timing = run.timing;
  result.ipopt_status = run.status;
  result.iterations = run.iterations;

  Eigen::VectorXd theta = nlp->theta().size() ? nlp->theta() : theta0;
  // Fixed point: round to the grid the firmware will hold, then re-score.
  if (options.fixed_point_format != "none") {
    const int bits = options.fixed_point_format == "q15" ? 15 : 31;
    const double step = options.fixed_point_full_scale * std::ldexp(1.0, -bits);
    result.quantization_step = step;
    result.cost_ratio_before_rounding =
        problem.Evaluate(theta, false).sample_cost.mean() / result.lqr_sample_cost.mean();
    for (Eigen::Index i = 0; i < theta.size(); ++i) {
      if (problem.variable_names()[static_cast<std::size_t>(i)].find("filter") != std::string::npos) continue;
      theta(i) = std::clamp(std::round(theta(i) / step) * step, problem.lower()(i), problem.upper()(i));
    }
  }
  const TuneEvaluation ev = problem.Evaluate(theta, false);
  result.gains = problem.Unpack(theta);
  result.sample_cost = ev.sample_cost;
  result.max_lyapunov_residual = ev.max_lyapunov_residual;
  result.cost_ratio_to_lqr = ev.sample_cost.mean() / result.lqr_sample_cost.mean();
  result.worst_sample_ratio = ev.sample_cost.cwiseQuotient(result.lqr_sample_cost).maxCoeff();

  const WorstConstraint worst =
      ReportConstraints(problem, ev, nlp->multipliers(), options.activity_tolerance, result);
  const double worst_violation = worst.violation;
  const std::string& worst_name = worst.name;
  for (std::size_t a = 0; a < data.axes.size(); ++a) {
    result.nominal_closed_loop_eigenvalues.push_back(
        Eigen::EigenSolver<Eigen::MatrixXd>(problem.ClosedLoop(theta, static_cast<int>(a), 0), false)
            .eigenvalues());
  }
  const auto t_end = Clock::now();
  result.timing.after_s = Seconds(t_after, t_end);
  result.timing.total_s = Seconds(t_start, t_end);

  result.margin_floor = data.margins_enabled ? data.margin_floor : 0.0;
  result.margin_floor_key = data.margins_enabled ? data.margin_floor_key : "";

  const bool converged = nlp->status() == Ipopt::SUCCESS ||
                         nlp->status() == Ipopt::STOP_AT_ACCEPTABLE_POINT;
  const bool feasible = ev.stable && worst_violation <= options.ipopt.constraint_violation_tol;
  if (!converged || !feasible) {
    std::ostringstream message;
    message.precision(6);
    message << "Ipopt: " << result.ipopt_status << " after " << result.iterations << " iterations";
    if (!ev.stable) message << "; closed loop unstable (" << ev.unstable_loop << ")";
    if (!worst_name.empty()) {
      message << "; constraint " << worst_name << " cannot be met (violated by " << worst_violation
              << ")";
      if (worst_name.rfind("disk_margin", 0) == 0) {
        message << "; the floor " << data.margin_floor << " is set by " << data.margin_floor_key;
      }
    }
    const bool infeasible = nlp->status() == Ipopt::LOCAL_INFEASIBILITY || !feasible;
    throw NumericalError(infeasible ? "tune_infeasible" : "tune_failed",
                         worst_name.empty() ? (ev.stable ? "ipopt" : "closed_loop") : worst_name,
                         message.str());
  }
  if (data.margins_enabled) {
    MarginVerdict verdict = VerifyMargins(problem, theta, options.margin_verify_tolerance);
    result.margin_checks = std::move(verdict.checks);
    if (!verdict.failed_constraint.empty()) {
      throw NumericalError("tune_infeasible", verdict.failed_constraint,
                           "Ipopt: " + result.ipopt_status + "; " + verdict.message);
    }
  }
  return result;
}

namespace {
TuneOptions OptionsFromSpec(const TuneSpec& spec) {
  TuneOptions options;
  options.ipopt = spec.ipopt;
  options.aggregate = spec.aggregate;
  options.fixed_point_format = spec.fixed_point.format;
  options.fixed_point_full_scale = spec.fixed_point.full_scale;
  options.warm_start_max_bandwidth_rad_s = spec.warm_start_max_bandwidth_rad_s;
  options.margin_verify_tolerance = spec.margins.verify_tolerance;
  return options;
}
}  // namespace

TuneResult TunePid(const model::Airframe& airframe, const TuneSpec& spec,
                   const std::optional<std::vector<PidAxisGains>>& warm_start, const TuneProgress& progress) {
  const auto t_start = Clock::now();
  const TuneProblem problem(BuildTuneProblemData(airframe, spec, warm_start));
  const double build_s = Seconds(t_start, Clock::now());
  TuneOptions options = OptionsFromSpec(spec);
  options.progress = progress;
  TuneResult result = TuneProblemWithIpopt(problem, options);
  result.timing.setup_s += build_s;
  result.timing.total_s += build_s;
  return result;
}

double CostRatioToLqr(const model::Airframe& airframe, const TuneSpec& spec,
                      const std::vector<PidAxisGains>& gains) {
  const TuneProblem problem(BuildTuneProblemData(airframe, spec, gains));
  std::vector<PidAxisGains> tuned;
  for (const TuneAxis& axis : problem.data().axes) tuned.push_back(axis.warm_start);
  const TuneEvaluation ev = problem.Evaluate(problem.Pack(tuned), false);
  if (!ev.stable) return kInf;
  return ev.sample_cost.mean() / problem.lqr_sample_cost().mean();
}

}  // namespace hoverlab::design
