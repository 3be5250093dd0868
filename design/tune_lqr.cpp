// LQR weight tuning (tune_lqr.h): the weight problem and its Ipopt driver.
#include "design/tune_lqr.h"

#include <coin/IpIpoptApplication.hpp>
#include <coin/IpTNLP.hpp>

#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "design/analysis.h"
#include "design/gains_file.h"
#include "design/ipopt_setup.h"
#include "design/lyapunov.h"
#include "design/tune_model.h"
#include "common/errors.h"

namespace hoverlab::design {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kInf = std::numeric_limits<double>::infinity();
const char* const kInputs[4] = {"thrust", "tau_x", "tau_y", "tau_z"};

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

std::string GroupOf(const std::string& state) {
  if (state == "roll" || state == "pitch" || state == "yaw") return "attitude";
  if (state == "p" || state == "q" || state == "r") return "rate";
  if (state == "x" || state == "y" || state == "z") return "position";
  return "velocity";
}

struct LqrEvaluation {
  bool ok = false;               // designed and stable on every sample
  std::string failure;           // why not
  Eigen::VectorXd sample_cost;
  Eigen::VectorXd constraints;   // disk margin bound per (sample, input)
  Eigen::VectorXd grid_margin;   // 2 / max_k |S - T|
  StateFeedbackController controller;
};

// The weight problem: samples, grid responses, evaluation at log-scales.
class LqrWeightProblem {
 public:
  LqrWeightProblem(const model::Airframe& airframe, const HoverDesign& design, const TuneSpec& spec)
      : airframe_(airframe), design_(design), spec_(spec) {
    const StateFeedbackController& base = design.lqr;
    for (int j = 0; j < 4; ++j) names_.push_back(std::string("max_input.") + kInputs[j]);
    for (const char* g : {"rate", "position", "velocity"}) {
      for (const auto& s : design.kept_states) {
        if (GroupOf(s) == g) {
          names_.push_back(std::string("max_deviation.") + g);
          break;
        }
      }
    }
    if (!base.integral_outputs.empty()) names_.push_back("max_integral");

    // Plant samples from the tune spec's spread.
    const TuneProblemData data = BuildTuneProblemData(airframe, spec, std::nullopt);
    double tau_max = 0;
    for (const auto& r : airframe.rotors) tau_max = std::max(tau_max, r.time_constant_s);
    for (const TuneSampleInfo& info : data.samples) {
      model::Airframe a = airframe;
      a.mass.mass_kg = info.mass_kg;
      a.mass.inertia_kg_m2 *= info.inertia_scale;
      const double tau_factor =
          tau_max > 0 && info.motor_time_constant_s > 0 ? info.motor_time_constant_s / tau_max : 1.0;
      for (auto& r : a.rotors) r.time_constant_s *= tau_factor;
      labels_.push_back(info.label);
      plants_.push_back(PerturbedFlightLoop(design, a, info.thrust_gain));
    }

    // Margin grid and the plant responses on it.
    const DiskMarginRequirement floor = DiskMarginForFloors(
        spec.margins.min_disk_margin, spec.margins.min_gain_margin_db, spec.margins.min_phase_margin_deg);
    floor_ = floor.alpha;
    floor_key_ = "margins." + floor.binding;
    const double w_max = std::numbers::pi / design.dt;
    const double w_min = std::min(spec.margins.omega_min_rad_s, w_max / 10);
    const int G = spec.margins.grid_points;
    for (int k = 0; k < G; ++k) grid_.push_back(w_min * std::pow(w_max / w_min, static_cast<double>(k) / (G - 1)));
    for (const StateSpace& p : plants_) {
      std::vector<Eigen::MatrixXcd> responses;
      for (double w : grid_) responses.push_back(FrequencyResponse(p, w));
      plant_response_.push_back(std::move(responses));
    }

    // The fixed performance measure: controllers.lqr's weights, Sigma0 on the kept states.
    const int nk = static_cast<int>(design.kept_states.size());
    const int ni = static_cast<int>(base.integral_outputs.size());
    q_kept_ = base.Q.topLeftCorner(nk, nk);
    q_integral_ = base.Q.bottomRightCorner(ni, ni);
    r_ = base.R;
    sigma0_kept_ = Eigen::VectorXd(nk);
    for (int i = 0; i < nk; ++i) {
      const double d = base.max_deviation.at(design.kept_states[i]);
      sigma0_kept_(i) = d * d;
    }
  }

  int variable_count() const { return static_cast<int>(names_.size()); }
  int sample_count() const { return static_cast<int>(plants_.size()); }
  const std::vector<std::string>& names() const { return names_; }
  const std::vector<std::string>& labels() const { return labels_; }
  const std::vector<StateSpace>& plants() const { return plants_; }
  double floor() const { return floor_; }
  const std::string& floor_key() const { return floor_key_; }
  int evaluations() const { return evaluations_; }

  std::string ConstraintName(int row) const {
    return "disk_margin[" + std::string(kInputs[row % 4]) + ", " + labels_[row / 4] + "]";
  }

  // The design spec whose [lqr] maxima are the defaults scaled by exp(s).
  DesignSpec WeightsAt(const Eigen::VectorXd& s) const {
    const StateFeedbackController& base = design_.lqr;
    DesignSpec d;
    d.source = spec_.source;
    d.loop_rate_hz = design_.loop_rate_hz;
    d.computation_delay_samples = design_.computation_delay_samples;
    d.lqr.integral_outputs = base.integral_outputs;
    d.lqr.loops = design_.lqr_loops == "full_hover" ? LqrLoops::kFullHover : LqrLoops::kAttitudeAltitude;
    auto scale_of = [&](const std::string& name) {
      for (int i = 0; i < variable_count(); ++i)
        if (names_[i] == name) return std::exp(s(i));
      return 1.0;
    };
    for (int j = 0; j < 4; ++j) {
      d.lqr.max_input[kInputs[j]] =
          base.max_input.at(kInputs[j]) * scale_of(std::string("max_input.") + kInputs[j]);
    }
    for (const auto& [state, value] : base.max_deviation) {
      d.lqr.max_deviation[state] = value * scale_of("max_deviation." + GroupOf(state));
    }
    for (const auto& [output, value] : base.max_integral) {
      d.lqr.max_integral[output] = value * scale_of("max_integral");
    }
    return d;
  }

  LqrEvaluation Evaluate(const Eigen::VectorXd& s, bool analyse = false) const {
    ++evaluations_;
    LqrEvaluation ev;
    const int S = sample_count(), G = static_cast<int>(grid_.size());
    ev.sample_cost = Eigen::VectorXd::Constant(S, kInf);
    ev.constraints = Eigen::VectorXd::Zero(4 * S);
    ev.grid_margin = Eigen::VectorXd::Zero(4 * S);
    try {
      ev.controller = DesignFlightLoopLqr(design_, airframe_, WeightsAt(s), analyse);
    } catch (const NumericalError& e) {
      ev.failure = std::string("DLQR: ") + e.what();
      return ev;
    }
    const StateSpace C = FlightLoopLqiController(design_, ev.controller);
    std::vector<Eigen::MatrixXcd> controller_response;
    for (double w : grid_) controller_response.push_back(FrequencyResponse(C, w));
    const double rho = spec_.margins.ks_sharpness;
    for (int p = 0; p < S; ++p) {
      // Cost on this sample.
      const StateSpace& plant = plants_[p];
      const Eigen::MatrixXd Acl = ClosedLoopMatrix(plant, C);
      const int np = plant.states(), nc = C.states(), nk = static_cast<int>(q_kept_.rows());
      const int ni = static_cast<int>(q_integral_.rows());
      Eigen::MatrixXd U(4, np + nc);  // u = U [x_p; x_c]
      U << C.D * plant.C, C.C;
      Eigen::MatrixXd Qcl = U.transpose() * r_ * U;
      Qcl.topLeftCorner(nk, nk) += q_kept_;
      Qcl.bottomRightCorner(ni, ni) += q_integral_;
      LyapunovResult P;
      try {
        P = DiscreteLyapunov(Acl, Qcl);
      } catch (const NumericalError&) {
        ev.failure = "closed loop unstable on sample " + labels_[p];
        return ev;
      }
      ev.sample_cost(p) = (P.P.topLeftCorner(nk, nk).diagonal().cwiseProduct(sigma0_kept_)).sum();
      // Disk margin bounds, loop at a time at each input.
      Eigen::MatrixXd f(4, G);
      for (int k = 0; k < G; ++k) {
        const Eigen::MatrixXcd L = -controller_response[k] * plant_response_[p][k];
        for (int j = 0; j < 4; ++j) {
          const std::complex<double> l = LoopAtATime(L, j);
          f(j, k) = std::log(std::abs(1.0 - l)) - std::log(std::abs(1.0 + l));
        }
      }
      for (int j = 0; j < 4; ++j) {
        const double fmax = f.row(j).maxCoeff();
        const double ks = fmax + std::log((rho * (f.row(j).array() - fmax)).exp().sum()) / rho;
        ev.constraints(4 * p + j) = std::isfinite(ks) ? 2 * std::exp(-ks) : 0.0;
        ev.grid_margin(4 * p + j) = 2 * std::exp(-fmax);
      }
    }
    ev.ok = true;
    return ev;
  }

 private:
  const model::Airframe& airframe_;
  const HoverDesign& design_;
  const TuneSpec& spec_;
  std::vector<std::string> names_, labels_;
  std::vector<StateSpace> plants_;
  std::vector<double> grid_;
  std::vector<std::vector<Eigen::MatrixXcd>> plant_response_;
  Eigen::MatrixXd q_kept_, q_integral_, r_;
  Eigen::VectorXd sigma0_kept_;
  double floor_ = 0;
  std::string floor_key_;
  mutable int evaluations_ = 0;
};

// Ipopt's view: x = s, f = mean J / mean J(0), g = disk margin bounds; the
// derivatives by central differences, computed together for f and g.
class LqrWeightTnlp : public TrackedTnlp {
 public:
  LqrWeightTnlp(const LqrWeightProblem& problem, double reference_cost, double bound, double step,
                TuneProgress progress, int max_iterations)
      : TrackedTnlp(std::move(progress), max_iterations), problem_(problem), reference_(reference_cost),
        bound_(bound), step_(step) {}

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = problem_.variable_count();
    m = 4 * problem_.sample_count();
    nnz_jac = n * m;
    nnz_h = 0;
    style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m,
                       Ipopt::Number* g_l, Ipopt::Number* g_u) override {
    for (int i = 0; i < n; ++i) {
      x_l[i] = -bound_;
      x_u[i] = bound_;
    }
    for (int i = 0; i < m; ++i) {
      g_l[i] = problem_.floor();
      g_u[i] = 2e19;
    }
    return true;
  }

  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool, Ipopt::Number*,
                          Ipopt::Number*, Ipopt::Index, bool, Ipopt::Number*) override {
    if (!init_x) return false;
    for (int i = 0; i < n; ++i) x[i] = 0;
    return true;
  }

  bool eval_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number& f) override {
    const LqrEvaluation& ev = Value(x);
    if (!ev.ok) return false;
    f = ev.sample_cost.mean() / reference_;
    return true;
  }

  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number* grad) override {
    if (!Gradient(x)) return false;
    for (int i = 0; i < n; ++i) grad[i] = grad_f_(i);
    return true;
  }

  bool eval_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Number* g) override {
    const LqrEvaluation& ev = Value(x);
    if (!ev.ok) return false;
    for (int i = 0; i < m; ++i) g[i] = ev.constraints(i);
    return true;
  }

  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Index,
                  Ipopt::Index* rows, Ipopt::Index* cols, Ipopt::Number* values) override {
    if (values == nullptr) {
      DenseJacobianStructure(m, n, rows, cols);
      return true;
    }
    if (!Gradient(x)) return false;
    for (int i = 0, k = 0; i < m; ++i)
      for (int j = 0; j < n; ++j, ++k) values[k] = jac_g_(i, j);
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn status, Ipopt::Index n, const Ipopt::Number* x,
                         const Ipopt::Number*, const Ipopt::Number*, Ipopt::Index m, const Ipopt::Number*,
                         const Ipopt::Number* lambda, Ipopt::Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    solution_ = Eigen::Map<const Eigen::VectorXd>(x, n);
    RecordFinish(status, lambda, m);
  }

  const Eigen::VectorXd& solution() const { return solution_; }

 private:
  Eigen::VectorXd ToVector(const Ipopt::Number* x) const {
    return Eigen::Map<const Eigen::VectorXd>(x, problem_.variable_count());
  }

  const LqrEvaluation& Value(const Ipopt::Number* x) {
    const Eigen::VectorXd s = ToVector(x);
    if (!value_cached_ || s != value_at_) {
      const auto start = Clock::now();
      value_ = problem_.Evaluate(s);
      AddEvaluationTime(start);
      value_at_ = s;
      value_cached_ = true;
    }
    return value_;
  }

  // Central differences of f and g; one-sided where one side leaves the
  // stabilising set (the step is small, so that is rare).
  bool Gradient(const Ipopt::Number* x) {
    const Eigen::VectorXd s = ToVector(x);
    if (gradient_cached_ && s == gradient_at_) return true;
    const LqrEvaluation& centre = Value(x);
    if (!centre.ok) return false;
    const LqrEvaluation c0 = centre;
    const int n = problem_.variable_count();
    const int m = 4 * problem_.sample_count();
    grad_f_ = Eigen::VectorXd::Zero(n);
    jac_g_ = Eigen::MatrixXd::Zero(m, n);
    const auto start = Clock::now();
    for (int i = 0; i < n; ++i) {
      Eigen::VectorXd sp = s, sm = s;
      sp(i) += step_;
      sm(i) -= step_;
      const LqrEvaluation ep = problem_.Evaluate(sp), em = problem_.Evaluate(sm);
      const LqrEvaluation& hi = ep.ok ? ep : c0;
      const LqrEvaluation& lo = em.ok ? em : c0;
      const double width = (ep.ok ? step_ : 0.0) + (em.ok ? step_ : 0.0);
      if (width == 0) return false;
      grad_f_(i) = (hi.sample_cost.mean() - lo.sample_cost.mean()) / reference_ / width;
      jac_g_.col(i) = (hi.constraints - lo.constraints) / width;
    }
    AddEvaluationTime(start);
    gradient_at_ = s;
    gradient_cached_ = true;
    return true;
  }

  const LqrWeightProblem& problem_;
  double reference_, bound_, step_;
  bool value_cached_ = false, gradient_cached_ = false;
  Eigen::VectorXd value_at_, gradient_at_;
  LqrEvaluation value_;
  Eigen::VectorXd grad_f_;
  Eigen::MatrixXd jac_g_;
  Eigen::VectorXd solution_;
};

}  // namespace

LqrTuneResult TuneLqrWeights(const model::Airframe& airframe, const HoverDesign& design, const TuneSpec& spec,
                             const TuneProgress& progress) {
  if (!spec.margins.enabled) {
    throw InputError(spec.source, 0, "margins.enabled",
                     "the LQR weight tuning needs margin floors ([margins] enabled = true): without them the "
                     "default weights are already the optimum");
  }
  const auto t_start = Clock::now();
  const LqrWeightProblem problem(airframe, design, spec);
  LqrTuneResult result;
  result.variable_names = problem.names();
  result.sample_labels = problem.labels();
  result.margin_floor = problem.floor();
  result.margin_floor_key = problem.floor_key();

  const LqrEvaluation start = problem.Evaluate(Eigen::VectorXd::Zero(problem.variable_count()));
  if (!start.ok) {
    throw NumericalError("no_stabilizing_warm_start", "lqr",
                         "the default LQR weights do not give a stable loop on every plant sample (" + start.failure +
                             "); narrow the [samples] spread");
  }
  result.default_sample_cost = start.sample_cost;
  const double reference = start.sample_cost.mean();

  Ipopt::SmartPtr<LqrWeightTnlp> nlp =
      new LqrWeightTnlp(problem, reference, spec.lqr_weights.log_scale_bound,
                        spec.lqr_weights.finite_difference_step, progress, spec.ipopt.max_iter);
  const IpoptRun run = RunIpoptTimed(spec.ipopt, *nlp, t_start);
  const auto t_after = run.finished;
  result.timing = run.timing;
  result.ipopt_status = run.status;
  result.iterations = run.iterations;

  result.log_scale = nlp->solution().size() ? nlp->solution() : Eigen::VectorXd::Zero(problem.variable_count());
  const LqrEvaluation ev = problem.Evaluate(result.log_scale, true);
  double worst_violation = 0;
  std::string worst_name;
  if (ev.ok) {
    result.controller = ev.controller;
    result.sample_cost = ev.sample_cost;
    result.cost_ratio_to_default = ev.sample_cost.mean() / reference;
    for (Eigen::Index i = 0; i < ev.constraints.size(); ++i) {
      TuneConstraintValue c;
      c.name = problem.ConstraintName(static_cast<int>(i));
      c.value = ev.constraints(i);
      c.lower = problem.floor();
      c.upper = kInf;
      if (nlp->multipliers().size() > i) c.multiplier = nlp->multipliers()(i);
      c.active = c.value <= c.lower + 1e-4 * std::max(1.0, c.lower);
      c.unaggregated = ev.grid_margin(i);
      const double violation = c.lower - c.value;
      if (violation > worst_violation) {
        worst_violation = violation;
        worst_name = c.name;
      }
      if (c.active) result.active_constraints.push_back(c.name);
      result.constraints.push_back(c);
    }
  }
  result.evaluations = problem.evaluations();
  const bool converged = nlp->status() == Ipopt::SUCCESS || nlp->status() == Ipopt::STOP_AT_ACCEPTABLE_POINT;
  if (!ev.ok || !converged || worst_violation > spec.ipopt.constraint_violation_tol) {
    std::ostringstream message;
    message.precision(6);
    message << "Ipopt: " << result.ipopt_status << " after " << result.iterations << " iterations";
    if (!ev.ok) message << "; " << ev.failure;
    if (!worst_name.empty()) {
      message << "; constraint " << worst_name << " cannot be met (violated by " << worst_violation
              << "; the floor " << problem.floor() << " is set by " << problem.floor_key() << ")";
    }
    const bool infeasible = nlp->status() == Ipopt::LOCAL_INFEASIBILITY || worst_violation > 0;
    throw NumericalError(infeasible ? "tune_infeasible" : "tune_failed",
                         worst_name.empty() ? "ipopt" : worst_name, message.str());
  }

  // The exact margins of every input on every sample.
  const StateSpace C = FlightLoopLqiController(design, result.controller);
  const TuneMarginFloors floors{problem.floor(), problem.floor_key(), spec.margins.min_gain_margin_db,
                                spec.margins.min_phase_margin_deg, spec.margins.verify_tolerance};
  std::string failed, failure_message;
  for (int p = 0; p < problem.sample_count(); ++p) {
    for (int j = 0; j < 4; ++j) {
      TuneMarginCheck check;
      check.axis = check.input = kInputs[j];
      check.sample = problem.labels()[p];
      const StateSpace& plant = problem.plants()[p];
      check.margins = ComputeLoopMargins(
          [&](double w) { return LoopAtATime(PlantInputLoop(plant, C, w), j); }, design.dt);
      result.margin_checks.push_back(check);
      std::string kind;
      const std::string shortfall = MarginFloorShortfall(check.margins, floors, kind);
      if (failed.empty() && !shortfall.empty()) {
        failed = kind + "[" + check.input + ", " + check.sample + "]";
        failure_message = shortfall;
      }
    }
  }
  if (!failed.empty()) {
    throw NumericalError("tune_infeasible", failed, "Ipopt: " + result.ipopt_status + "; " + failure_message);
  }
  const auto t_end = Clock::now();
  result.timing.after_s = Seconds(t_after, t_end);
  result.timing.total_s = Seconds(t_start, t_end);
  return result;
}

void AddTunedLqr(nlohmann::json& gains, const LqrTuneResult& result, const HoverDesign& design,
                 const TuneSpec& spec) {
  nlohmann::json c = StateFeedbackJson(result.controller, design);
  c["design"]["method"] = "dlqr, Bryson scalings tuned by Ipopt under margin floors";
  nlohmann::json scales = nlohmann::json::object();
  for (std::size_t i = 0; i < result.variable_names.size(); ++i) {
    scales[result.variable_names[i]] = result.log_scale(static_cast<Eigen::Index>(i));
  }
  nlohmann::json samples = nlohmann::json::array();
  for (std::size_t s = 0; s < result.sample_labels.size(); ++s) {
    samples.push_back({{"label", result.sample_labels[s]},
                       {"cost", result.sample_cost(static_cast<Eigen::Index>(s))},
                       {"default_weights_cost", result.default_sample_cost(static_cast<Eigen::Index>(s))}});
  }
  nlohmann::json constraints = nlohmann::json::array();
  for (const TuneConstraintValue& v : result.constraints) {
    constraints.push_back({{"name", v.name}, {"value", v.value}, {"lower", v.lower},
                           {"multiplier", v.multiplier}, {"active", v.active},
                           {"grid_disk_margin", v.unaggregated.value_or(0.0)}});
  }
  nlohmann::json checks = nlohmann::json::array();
  auto optional = [](const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); };
  for (const TuneMarginCheck& m : result.margin_checks) {
    checks.push_back({{"input", m.input},
                      {"sample", m.sample},
                      {"disk_margin", m.margins.disk_margin},
                      {"phase_margin_deg", optional(m.margins.phase_margin_deg)},
                      {"gain_margin_db", optional(m.margins.gain_margin_db)},
                      {"gain_margin_lower_db", optional(m.margins.gain_margin_lower_db)}});
  }
  c["tuning"] = {
      {"spec", spec.source.empty() ? "defaults" : spec.source},
      {"variables", "log-scales of the Bryson maxima of controllers.lqr (attitude group fixed)"},
      {"log_scale", scales},
      {"objective", "mean over samples of trace(P Sigma0) with controllers.lqr's weights, "
                    "divided by the same for the default weights"},
      {"cost_ratio_to_default_weights", result.cost_ratio_to_default},
      {"samples", samples},
      {"ipopt", {{"status", result.ipopt_status},
                 {"iterations", result.iterations},
                 {"dlqr_evaluations", result.evaluations},
                 {"time_inside_ipopt_s", result.timing.inside_ipopt_s},
                 {"time_in_model_evaluations_s", result.timing.evaluations_s},
                 {"time_total_s", result.timing.total_s}}},
      {"constraints", constraints},
      {"active_constraints", result.active_constraints},
      {"margin_floors", {{"min_disk_margin", spec.margins.min_disk_margin},
                         {"min_gain_margin_db", spec.margins.min_gain_margin_db},
                         {"min_phase_margin_deg", spec.margins.min_phase_margin_deg},
                         {"enforced_disk_margin", result.margin_floor},
                         {"set_by", result.margin_floor_key},
                         {"where", "loop at a time at each virtual input, flight loop of every plant sample"},
                         {"exact", checks}}},
  };
  gains["controllers"]["lqr_tuned"] = c;
}

}  // namespace hoverlab::design
