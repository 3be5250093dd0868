// Structured gain tuning: derivatives against central differences, the LQR
// cost reached where the structure can realise the LQR gain, constraints met
// at the solution, infeasible specs rejected with the binding constraint
// named, the spec loader and the gains.json layout.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <sstream>

#include "design/riccati.h"
#include "design/gains_file.h"
#include "design/hover_design.h"
#include "design/tune.h"
#include "design/tune_model.h"
#include "design/tune_problem.h"
#include "design/tune_spec.h"
#include "model/airframe_loader.h"
#include "common/errors.h"
#include "common/file_io.h"

namespace hoverlab::design {
namespace {

// An F450-like quad in x configuration, built in code so the test does not
// depend on the loader; rotors deliberately not all equal in time constant.
model::Airframe MakeQuad() {
  model::Airframe a;
  a.name = "test-quad";
  a.mass.mass_kg = 1.0;
  a.mass.inertia_kg_m2 = Eigen::Vector3d(0.0123, 0.0125, 0.0224).asDiagonal();
  const double d = 0.159;
  const double xs[4] = {d, -d, -d, d}, ys[4] = {-d, d, -d, d};
  const int spin[4] = {1, 1, -1, -1};
  for (int i = 0; i < 4; ++i) {
    model::Rotor r;
    r.name = "m" + std::to_string(i + 1);
    r.position_m = Eigen::Vector3d(xs[i], ys[i], 0);
    r.spin = spin[i];
    r.thrust_coefficient = 1.0e-5;
    r.drag_coefficient = 1.6e-7;
    r.time_constant_s = i == 0 ? 0.035 : 0.03;
    r.speed_min_rad_s = 100;
    r.speed_max_rad_s = 1000;
    a.rotors.push_back(r);
  }
  a.throttle_map.command = {0.0, 1.0};
  a.throttle_map.speed_rad_s = {0.0, 1000.0};
  return a;
}

// A hand-built two-sample roll axis with lag and delay, PID with the filter
// tuned, decay and peak constraints on: every derivative path is exercised.
TuneProblemData SmallProblem() {
  TuneProblemData d;
  d.dt = 0.002;
  d.integral = true;
  d.filter = true;
  d.tune_filter = true;
  TuneAxis axis;
  axis.name = "roll";
  axis.output_index = 1;
  axis.q_measured = 25;
  axis.q_rate = 0.25;
  axis.q_integral = 100;
  axis.r_output = 1.0;
  axis.initial_measured = 0.2;
  axis.initial_rate = 0.5;
  axis.max_output = 1.0;
  axis.inertia = 0.0123;
  axis.warm_start = {0.4, 0.5, 0.05, 200};
  axis.samples.push_back(DiscreteAxisPlant(0.0123, 0, 0.03, 1.0, d.dt, true));
  axis.samples.push_back(DiscreteAxisPlant(0.0140, 0, 0.04, 0.9, d.dt, true));
  d.axes.push_back(axis);
  for (const char* label : {"nominal", "heavy"}) {
    TuneSampleInfo info;
    info.label = label;
    info.trim_thrust_n = Eigen::VectorXd::Constant(4, 2.45);
    d.samples.push_back(info);
  }
  d.decay_enabled = true;
  d.decay_radius = 0.9999;
  d.peak_enabled = true;
  d.command_min = 0.05;
  d.command_max = 0.95;
  d.ks_sharpness = 200;
  d.maneuvers.push_back({"roll_step", 0, 0.5, 300});
  d.allocation = Eigen::MatrixXd(4, 4);
  d.allocation << 0.25, -1.57, -1.57, 0.5,
                  0.25, 1.57, 1.57, 0.5,
                  0.25, -1.57, 1.57, -0.5,
                  0.25, 1.57, -1.57, -0.5;
  RotorCommandMap map;
  map.thrust_coefficient = 1e-5;
  map.speed_rad_s = {0.0, 400.0, 1000.0};  // a kink, so the slope differs by segment
  map.command = {0.0, 0.35, 1.0};
  d.command_maps.assign(4, map);
  return d;
}

TEST(TuneProblem, CostGradientMatchesCentralDifferences) {
  const TuneProblem problem(SmallProblem());
  const Eigen::VectorXd theta = problem.Pack({problem.data().axes[0].warm_start});
  const TuneEvaluation ev = problem.Evaluate(theta, true);
  ASSERT_TRUE(ev.stable);
  for (int i = 0; i < problem.variable_count(); ++i) {
    const double h = 1e-6 * std::max(1.0, std::abs(theta(i)));
    Eigen::VectorXd tp = theta, tm = theta;
    tp(i) += h;
    tm(i) -= h;
    const Eigen::VectorXd fd =
        (problem.Evaluate(tp, false).sample_cost - problem.Evaluate(tm, false).sample_cost) / (2 * h);
    for (int s = 0; s < fd.size(); ++s) {
      EXPECT_NEAR(ev.sample_cost_gradient(s, i), fd(s), 1e-6 * std::max(1.0, std::abs(fd(s))))
          << problem.variable_names()[i] << " sample " << s;
    }
  }
}

TEST(TuneProblem, ConstraintJacobianMatchesCentralDifferences) {
  const TuneProblem problem(SmallProblem());
  const Eigen::VectorXd theta = problem.Pack({problem.data().axes[0].warm_start});
  const TuneEvaluation ev = problem.Evaluate(theta, true);
  ASSERT_EQ(ev.constraints.size(), 2 + 4);  // decay x 2 samples, peak max/min x 2 samples
  for (int i = 0; i < problem.variable_count(); ++i) {
    const double h = 1e-6 * std::max(1.0, std::abs(theta(i)));
    Eigen::VectorXd tp = theta, tm = theta;
    tp(i) += h;
    tm(i) -= h;
    const Eigen::VectorXd fd =
        (problem.Evaluate(tp, false).constraints - problem.Evaluate(tm, false).constraints) / (2 * h);
    for (int k = 0; k < fd.size(); ++k) {
      EXPECT_NEAR(ev.constraint_jacobian(k, i), fd(k), 1e-5 * std::max(1e-2, std::abs(fd(k))))
          << problem.constraint_info()[k].name << " / " << problem.variable_names()[i];
    }
  }
}

TEST(TuneProblem, KsAggregateBoundsTheTruePeakFromAbove) {
  const TuneProblem problem(SmallProblem());
  const TuneEvaluation ev =
      problem.Evaluate(problem.Pack({problem.data().axes[0].warm_start}), false);
  // rows 2.. are peak max/min pairs; peak_command_true holds the same pairs.
  for (int s = 0; s < 2; ++s) {
    EXPECT_GE(ev.constraints(2 + 2 * s), ev.unaggregated(2 + 2 * s));
    EXPECT_LE(ev.constraints(3 + 2 * s), ev.unaggregated(3 + 2 * s));
    const double hover = problem.data().command_maps[0].Eval(2.45, nullptr);
    EXPECT_GT(ev.unaggregated(2 + 2 * s), hover + 0.01);  // the step does move the rotors
    EXPECT_LT(ev.unaggregated(3 + 2 * s), hover - 0.01);
  }
}

TEST(TuneProblem, UnstableGainsAreReportedNotScored) {
  const TuneProblem problem(SmallProblem());
  PidAxisGains g = problem.data().axes[0].warm_start;
  g.kp = 500;  // far beyond what the delayed loop tolerates
  const TuneEvaluation ev = problem.Evaluate(problem.Pack({g}), false);
  EXPECT_FALSE(ev.stable);
  EXPECT_NE(ev.unstable_loop.find("roll"), std::string::npos);
}

// The structure can realise the LQR gain: a double integrator, no lag, no
// delay, PD without filter, u = -kp y - kd w = -K x. The tuned cost must equal
// the DARE cost.
TEST(TunePid, DoubleIntegratorPdReachesTheLqrCost) {
  TuneProblemData d;
  d.dt = 0.01;
  d.integral = false;
  d.filter = false;
  TuneAxis axis;
  axis.name = "z";
  axis.output_index = 0;
  axis.q_measured = 4;
  axis.q_rate = 1;
  axis.r_output = 0.5;
  axis.initial_measured = 1.0;
  axis.initial_rate = 0.3;
  axis.max_output = 10;
  axis.inertia = 1.0;
  axis.bounds.kp_min = 0;
  axis.bounds.kd_min = 0;
  axis.samples.push_back(DiscreteAxisPlant(1.0, 0, 0, 1.0, d.dt, false));
  d.axes.push_back(axis);
  TuneSampleInfo info;
  info.label = "nominal";
  d.samples.push_back(info);
  const TuneProblem problem(d);
  TuneOptions options;
  options.ipopt.tol = 1e-12;
  options.ipopt.acceptable_tol = 1e-10;
  const TuneResult r = TuneProblemWithIpopt(problem, options);
  EXPECT_NEAR(r.sample_cost(0), r.lqr_sample_cost(0), 1e-6 * r.lqr_sample_cost(0));
  EXPECT_NEAR(r.cost_ratio_to_lqr, 1.0, 1e-6);
  EXPECT_GT(r.warm_start_cost_ratio, 1.0 + 1e-3);  // the warm start is not already optimal
  // And the gains are the DARE gain.
  Eigen::MatrixXd R(1, 1);
  R << 0.5;
  const RiccatiResult dare = DiscreteRiccati(axis.samples[0].Ad, axis.samples[0].Bd,
                                             Eigen::Vector2d(4, 1).asDiagonal().toDenseMatrix(), R);
  EXPECT_NEAR(r.gains[0].kp, dare.K(0, 0), 1e-4 * dare.K(0, 0));
  EXPECT_NEAR(r.gains[0].kd, dare.K(0, 1), 1e-4 * dare.K(0, 1));
}

TEST(TunePid, QuadConstraintsHoldAtTheSolution) {
  TuneSpec spec = DefaultTuneSpec();
  spec.samples.count = 4;
  const TuneResult r = TunePid(MakeQuad(), spec);
  EXPECT_GE(r.cost_ratio_to_lqr, 1.0 - 1e-9);
  EXPECT_LE(r.cost_ratio_to_lqr, r.warm_start_cost_ratio);
  ASSERT_FALSE(r.constraints.empty());
  for (const TuneConstraintValue& c : r.constraints) {
    if (std::isfinite(c.upper)) {
      EXPECT_LE(c.value, c.upper + 1e-6) << c.name;
    }
    if (std::isfinite(c.lower)) {
      EXPECT_GE(c.value, c.lower - 1e-6) << c.name;
    }
    ASSERT_TRUE(c.unaggregated.has_value()) << c.name;
    if (c.name.rfind("decay", 0) == 0) {  // the surrogate implies the true radius
      EXPECT_LT(*c.unaggregated, spec.decay.radius) << c.name;
    } else {  // the true peak is inside the limits as well
      EXPECT_LE(*c.unaggregated, spec.peak_command.command_max + 1e-6) << c.name;
      EXPECT_GE(*c.unaggregated, spec.peak_command.command_min - 1e-6) << c.name;
    }
  }
  for (const Eigen::VectorXcd& eig : r.nominal_closed_loop_eigenvalues) {
    EXPECT_LE(eig.cwiseAbs().maxCoeff(), spec.decay.radius + 1e-6);
  }
  EXPECT_EQ(r.ipopt_status.rfind("solve", 0), 0u) << r.ipopt_status;
}

// aggregate = "worst" minimises the worst sample's cost ratio (epigraph
// form): its worst ratio is no larger than the mean-aggregate solution's.
TEST(TunePid, WorstCaseAggregateLowersTheWorstSample) {
  TuneSpec spec = DefaultTuneSpec();
  spec.samples.count = 4;
  const TuneResult mean = TunePid(MakeQuad(), spec);
  spec.aggregate = "worst";
  const TuneResult worst = TunePid(MakeQuad(), spec);
  EXPECT_EQ(worst.aggregate, "worst");
  EXPECT_LE(worst.worst_sample_ratio, mean.worst_sample_ratio * (1 + 1e-6));
  EXPECT_GE(worst.cost_ratio_to_lqr, mean.cost_ratio_to_lqr * (1 - 1e-6));  // mean is optimal for the mean
  EXPECT_GE(worst.worst_sample_ratio, 1.0 - 1e-9);
}

// Fixed-point target: every gain lies on the q15 grid full_scale 2^-15 and
// inside +-full_scale (1 - 2^-15), and the cost is re-scored after rounding.
TEST(TunePid, Q15TargetGivesRepresentableGains) {
  TuneSpec spec = DefaultTuneSpec();
  spec.samples.count = 4;
  spec.fixed_point.format = "q15";
  spec.fixed_point.full_scale = 64.0;
  const TuneResult r = TunePid(MakeQuad(), spec);
  ASSERT_TRUE(r.quantization_step.has_value());
  const double step = 64.0 * std::ldexp(1.0, -15);
  EXPECT_DOUBLE_EQ(*r.quantization_step, step);
  for (const PidAxisGains& g : r.gains) {
    for (const double v : {g.kp, g.ki, g.kd}) {
      EXPECT_LE(std::abs(v), 64.0 * (1 - std::ldexp(1.0, -15)));
      EXPECT_NEAR(v / step, std::round(v / step), 1e-9);
    }
  }
  ASSERT_TRUE(r.cost_ratio_before_rounding.has_value());
  EXPECT_NEAR(r.cost_ratio_to_lqr, *r.cost_ratio_before_rounding, 1e-3 * *r.cost_ratio_before_rounding);
}

TEST(TunePid, TightPeakCommandMakesTheSpecInfeasibleAndNamesIt) {
  TuneSpec spec = DefaultTuneSpec();
  spec.samples.count = 2;
  // 30 degrees in the allowed command band around hover: not reachable by any
  // gains that still settle the step within the horizon.
  spec.peak_command.command_min = 0.45;
  spec.peak_command.command_max = 0.52;
  spec.decay.enabled = false;  // the peak command is then the only constraint that can bind
  spec.ipopt.max_iter = 200;
  try {
    TunePid(MakeQuad(), spec);
    FAIL() << "expected tune_infeasible";
  } catch (const NumericalError& e) {
    EXPECT_TRUE(e.failure() == "tune_infeasible" || e.failure() == "tune_failed") << e.what();
    EXPECT_EQ(e.subject().rfind("peak_command", 0), 0u) << e.what();
    EXPECT_NE(std::string(e.what()).find("Ipopt: "), std::string::npos);
  }
}

TEST(TunePid, UnreachableDecayRadiusIsRejectedAndNamed) {
  TuneSpec spec = DefaultTuneSpec();
  spec.samples.count = 2;
  spec.peak_command.enabled = false;
  spec.decay.radius = 0.9;  // 50 ms of motor lag cannot decay by 10 % in 2 ms
  try {
    TunePid(MakeQuad(), spec);
    FAIL() << "expected an error";
  } catch (const NumericalError& e) {
    // The rule-based warm start already fails on the radius, or Ipopt does.
    EXPECT_TRUE(e.failure() == "no_stabilizing_warm_start" || e.failure() == "tune_infeasible")
        << e.what();
  }
}

TEST(TuneSpec, DefaultsAndOverrides) {
  const TuneSpec spec = ParseTuneSpec(R"(
loop_rate_hz = 400
aggregate = "worst"
[axes.z]
max_measured = 0.3
[samples]
count = 3
[peak_command]
command_max = 0.9
maneuvers = [{ name = "pitch_step", axis = "pitch", step = 0.3 }]
[ipopt]
max_iter = 50
)", "inline.toml");
  EXPECT_EQ(spec.loop_rate_hz, 400);
  EXPECT_EQ(spec.aggregate, "worst");
  EXPECT_EQ(spec.axes[3].weights.max_measured, 0.3);
  EXPECT_EQ(spec.axes[0].weights.max_measured, 0.2);
  EXPECT_EQ(spec.samples.count, 3);
  ASSERT_EQ(spec.peak_command.maneuvers.size(), 1u);
  EXPECT_EQ(spec.peak_command.maneuvers[0].axis, "pitch");
  EXPECT_EQ(spec.ipopt.max_iter, 50);
  EXPECT_TRUE(DefaultTuneSpec().peak_command.maneuvers.size() == 2);
}

TEST(TuneSpec, BadKeysAndValuesNameTheKeyAndLine) {
  try {
    ParseTuneSpec("loop_rate_hz = 500\n[decay]\nradius = 1.5\n", "bad.toml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "decay.radius");
    EXPECT_EQ(e.line(), 3);
  }
  try {
    ParseTuneSpec("[samples]\ncuont = 3\n", "typo.toml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "samples.cuont");
  }
  EXPECT_THROW(ParseTuneSpec("aggregate = \"median\"\n", "x.toml"), InputError);
}

TEST(TuneJson, PidTunedHasThePidAxesLayout) {
  TuneSpec spec = DefaultTuneSpec();
  spec.samples.count = 4;
  const TuneResult r = TunePid(MakeQuad(), spec);
  nlohmann::json gains = {{"format", "hoverlab-gains-1"}, {"controllers", {{"pid", {{"type", "pid_axes"}}}}}};
  AddTunedController(gains, r, spec);
  const nlohmann::json& c = gains["controllers"]["pid_tuned"];
  EXPECT_EQ(gains["controllers"]["pid"]["type"], "pid_axes");  // left alone
  EXPECT_EQ(c["type"], "pid_axes");
  for (const char* axis : {"roll", "pitch", "yaw", "z"}) {
    ASSERT_TRUE(c["axes"].contains(axis)) << axis;
    for (const char* key : {"measured", "rate", "output", "kp", "ki", "kd", "derivative_filter_rad_s",
                            "integrator_limit", "output_limit", "units"}) {
      EXPECT_TRUE(c["axes"][axis].contains(key)) << axis << "." << key;
    }
  }
  EXPECT_EQ(c["axes"]["z"]["output"], "thrust");
  EXPECT_EQ(c["axes"]["roll"]["rate"], "p");
  EXPECT_TRUE(c["ipopt"]["status"].is_string());
  EXPECT_GE(c["ipopt"]["iterations"].get<int>(), 1);
  EXPECT_GE(c["cost_ratio_to_lqr"].get<double>(), 1.0 - 1e-9);
  EXPECT_TRUE(c["active_constraints"].is_array());
  const auto back = PidGainsFromJson(gains, "pid_tuned");
  ASSERT_TRUE(back.has_value());
  EXPECT_DOUBLE_EQ((*back)[0].kp, r.gains[0].kp);
}

}  // namespace
}  // namespace hoverlab::design

namespace hoverlab::design {
namespace {

TEST(TuneSpec, ShippedDefaultFileStatesTheDefaults) {
  const TuneSpec file = LoadTuneSpec(std::string(HOVERLAB_SOURCE_DIR) + "/design/specs/tune-default.toml");
  const TuneSpec defaults = DefaultTuneSpec();
  EXPECT_EQ(file.samples.count, defaults.samples.count);
  EXPECT_EQ(file.decay.radius, defaults.decay.radius);
  EXPECT_EQ(file.input_fraction, defaults.input_fraction);
  for (int a = 0; a < 4; ++a) {
    EXPECT_EQ(file.axes[a].weights.max_measured, defaults.axes[a].weights.max_measured) << a;
    EXPECT_EQ(file.axes[a].weights.max_rate, defaults.axes[a].weights.max_rate) << a;
    EXPECT_EQ(file.axes[a].weights.max_integral, defaults.axes[a].weights.max_integral) << a;
    EXPECT_EQ(file.axes[a].weights.initial_measured, defaults.axes[a].weights.initial_measured) << a;
  }
  ASSERT_EQ(file.peak_command.maneuvers.size(), 2u);
  EXPECT_DOUBLE_EQ(file.peak_command.maneuvers[0].step, defaults.peak_command.maneuvers[0].step);
  EXPECT_EQ(file.margins.enabled, defaults.margins.enabled);
  EXPECT_EQ(file.margins.min_disk_margin, defaults.margins.min_disk_margin);
  EXPECT_EQ(file.margins.min_gain_margin_db, defaults.margins.min_gain_margin_db);
  EXPECT_EQ(file.margins.min_phase_margin_deg, defaults.margins.min_phase_margin_deg);
  EXPECT_EQ(file.margins.grid_points, defaults.margins.grid_points);
  EXPECT_EQ(file.margins.omega_min_rad_s, defaults.margins.omega_min_rad_s);
  EXPECT_EQ(file.margins.ks_sharpness, defaults.margins.ks_sharpness);
  EXPECT_EQ(file.margins.verify_tolerance, defaults.margins.verify_tolerance);
  EXPECT_EQ(file.lqr_weights.log_scale_bound, defaults.lqr_weights.log_scale_bound);
  EXPECT_EQ(file.lqr_weights.finite_difference_step, defaults.lqr_weights.finite_difference_step);
}

}  // namespace
}  // namespace hoverlab::design
