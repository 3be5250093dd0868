// Margin floors in `hoverlab tune`: the floor-to-disk conversion against its
// closed forms, the smooth disk-margin constraint (its loop against the
// firmware PID's state-space model, its Jacobian against central
// differences), a floor that binds (reported active, the exact margin of
// analysis.h at the floor), an unreachable floor rejected and named, and the
// LQR weight tuning whose DLQR meets the floors on every sample.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "design/analysis.h"
#include "design/hover_design.h"
#include "design/pid_synthesis.h"
#include "design/state_space.h"
#include "design/tune.h"
#include "design/tune_lqr.h"
#include "design/tune_model.h"
#include "design/tune_problem.h"
#include "design/tune_spec.h"
#include "model/airframe_loader.h"
#include "common/errors.h"

namespace hoverlab::design {
namespace {

TEST(DiskMarginForFloors, MatchesTheClosedFormsAndNamesTheBindingFloor) {
  const DiskMarginRequirement phase = DiskMarginForFloors(0.6, 6, 45);
  EXPECT_NEAR(phase.alpha, 2 * std::tan(std::numbers::pi / 8), 1e-15);  // 0.8284
  EXPECT_EQ(phase.binding, "min_phase_margin_deg");
  const DiskMarginRequirement gain = DiskMarginForFloors(0.6, 6, 0);
  const double g = std::pow(10.0, 6.0 / 20);
  EXPECT_NEAR(gain.alpha, 2 * (g - 1) / (g + 1), 1e-15);  // 0.6649
  EXPECT_EQ(gain.binding, "min_gain_margin_db");
  const DiskMarginRequirement disk = DiskMarginForFloors(0.9, 6, 45);
  EXPECT_EQ(disk.alpha, 0.9);
  EXPECT_EQ(disk.binding, "min_disk_margin");
  // Round trip through the guarantees ComputeLoopMargins reports for a disk margin.
  EXPECT_NEAR(20 * std::log10((2 + gain.alpha) / (2 - gain.alpha)), 6.0, 1e-12);
  EXPECT_NEAR(2 * std::atan(phase.alpha / 2) * 180 / std::numbers::pi, 45.0, 1e-12);
}

// A roll axis with lag and delay, PID with the filter tuned, two samples.
TuneProblemData RollProblem(double floor) {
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
  axis.q_integral = 25;
  axis.r_output = 4.0;
  axis.initial_measured = 0.2;
  axis.max_output = 0.5;
  axis.inertia = 0.0123;
  axis.warm_start = {0.4, 0.4, 0.06, 200};
  axis.samples.push_back(DiscreteAxisPlant(0.0123, 0, 0.03, 1.0, d.dt, true));
  axis.samples.push_back(DiscreteAxisPlant(0.0140, 0, 0.04, 1.1, d.dt, true));
  d.axes.push_back(axis);
  for (const char* label : {"nominal", "slow"}) {
    TuneSampleInfo info;
    info.label = label;
    d.samples.push_back(info);
  }
  d.margins_enabled = true;
  d.margin_floor = d.margin_min_disk = floor;
  d.margin_floor_key = "margins.min_disk_margin";
  d.margin_ks_sharpness = 1000;
  for (int k = 0; k < 400; ++k) d.margin_grid_rad_s.push_back(0.05 * std::pow(std::numbers::pi / d.dt / 0.05, k / 399.0));
  return d;
}

// LoopAt is the loop of the PID synthesis' own state-space controller on the
// same plant (an independent construction of K(z) P(z)).
TEST(TuneMargins, LoopIsTheFirmwarePidOnTheAxisPlant) {
  const TuneProblem problem(RollProblem(0.5));
  const PidAxisGains g = problem.data().axes[0].warm_start;
  const Eigen::VectorXd theta = problem.Pack({g});
  const TuneAxisSample& s = problem.data().axes[0].samples[1];
  const int n = static_cast<int>(s.Ad.rows());
  StateSpace plant{s.Ad, s.Bd, Eigen::MatrixXd::Identity(2, n), Eigen::MatrixXd::Zero(2, 1), problem.data().dt};
  const StateSpace controller = AxisController({g.kp, g.ki, g.kd, g.derivative_filter_rad_s}, problem.data().dt);
  for (double w : {0.3, 3.0, 30.0, 300.0, 1500.0}) {
    const std::complex<double> expected = PlantInputLoop(plant, controller, w)(0, 0);
    const std::complex<double> got = problem.LoopAt(theta, 0, 1, w);
    EXPECT_NEAR(std::abs(got - expected), 0.0, 1e-9 * std::max(1.0, std::abs(expected))) << w << " rad/s";
  }
}

TEST(TuneMargins, DiskMarginJacobianMatchesCentralDifferences) {
  const TuneProblem problem(RollProblem(0.5));
  const Eigen::VectorXd theta = problem.Pack({problem.data().axes[0].warm_start});
  const TuneEvaluation ev = problem.Evaluate(theta, true);
  ASSERT_EQ(ev.constraints.size(), 2);  // one per sample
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
  // KS bounds the grid maximum of |S - T| from above: the smooth margin is below the grid one,
  // and the grid one is not below the exact one by more than the grid can miss.
  for (int k = 0; k < 2; ++k) {
    EXPECT_LE(ev.constraints(k), ev.unaggregated(k));
    const LoopMargins exact = ComputeLoopMargins([&](double w) { return problem.LoopAt(theta, 0, k, w); }, 0.002);
    // The exact value is the minimum over all w, the grid's over 400 points (0.025 apart in ln w).
    EXPECT_GE(ev.unaggregated(k), exact.disk_margin * (1 - 1e-12));
    EXPECT_LE(ev.unaggregated(k), exact.disk_margin * (1 + 2e-3));
    EXPECT_NEAR(ev.constraints(k), exact.disk_margin, 5e-3 * exact.disk_margin);
  }
}

// The worst exact disk margin over the samples of an unconstrained tune, then
// a floor 0.1 above it: the constraint binds, Ipopt reports it active, the
// exact margin (analysis.h) sits at the floor and the cost rises.
TEST(TuneMargins, FloorThatBindsIsActiveAndMetExactly) {
  const model::Airframe airframe = model::LoadAirframe("airframes/dji-f450.toml");
  TuneSpec spec = DefaultTuneSpec();
  spec.samples.count = 3;
  spec.margins.enabled = true;
  spec.margins.min_disk_margin = 0;
  spec.margins.min_gain_margin_db = 0;
  spec.margins.min_phase_margin_deg = 0;
  const TuneResult free = TunePid(airframe, spec);
  ASSERT_EQ(free.margin_checks.size(), 4u * 3u);
  EXPECT_TRUE(free.active_constraints.empty() ||
              free.active_constraints[0].rfind("disk_margin", 0) != 0);
  double worst = 10;
  for (const TuneMarginCheck& c : free.margin_checks) worst = std::min(worst, c.margins.disk_margin);
  ASSERT_LT(worst, 1.5);

  spec.margins.min_disk_margin = worst + 0.1;
  const TuneResult bound = TunePid(airframe, spec);
  EXPECT_EQ(bound.margin_floor_key, "margins.min_disk_margin");
  bool disk_active = false;
  for (const std::string& name : bound.active_constraints) disk_active |= name.rfind("disk_margin[", 0) == 0;
  EXPECT_TRUE(disk_active) << "no disk margin constraint active";
  double bound_worst = 10;
  for (const TuneMarginCheck& c : bound.margin_checks) bound_worst = std::min(bound_worst, c.margins.disk_margin);
  EXPECT_GE(bound_worst, spec.margins.min_disk_margin * (1 - spec.margins.verify_tolerance));
  EXPECT_LE(bound_worst, spec.margins.min_disk_margin * 1.005);  // at the floor, not far above it
  EXPECT_GT(bound.cost_ratio_to_lqr, free.cost_ratio_to_lqr);     // margin costs performance
  // Each active constraint's own exact margin is the floor.
  for (const TuneConstraintValue& c : bound.constraints) {
    if (!c.active || c.name.rfind("disk_margin[", 0) != 0) continue;
    for (const TuneMarginCheck& m : bound.margin_checks) {
      if (c.name == "disk_margin[" + m.axis + ", " + m.sample + "]") {
        EXPECT_NEAR(m.margins.disk_margin, spec.margins.min_disk_margin, 5e-3 * spec.margins.min_disk_margin)
            << c.name;
      }
    }
  }
}

TEST(TuneMargins, UnreachableFloorIsInfeasibleAndNamed) {
  const model::Airframe airframe = model::LoadAirframe("airframes/dji-f450.toml");
  TuneSpec spec = DefaultTuneSpec();
  spec.samples.count = 2;
  spec.margins.enabled = true;
  spec.margins.min_disk_margin = 1.9;  // |L| would have to stay far from -1 at every frequency
  spec.ipopt.max_iter = 150;
  try {
    TunePid(airframe, spec);
    FAIL() << "expected tune_infeasible";
  } catch (const NumericalError& e) {
    EXPECT_EQ(e.failure(), "tune_infeasible") << e.what();
    EXPECT_TRUE(e.subject().rfind("disk_margin[", 0) == 0 || e.subject().rfind("decay_radius[", 0) == 0)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("margins.min_disk_margin"), std::string::npos) << e.what();
  }
}

// The check after Ipopt is what guarantees the floor between grid points: a
// grid of 30 points (a factor 1.4 in w apart) misses the peak of |S - T|, and
// with no tolerance the exact margin falls short and is reported under the
// constraint's name.
TEST(TuneMargins, CoarseGridIsCaughtByTheExactCheck) {
  const model::Airframe airframe = model::LoadAirframe("airframes/dji-f450.toml");
  TuneSpec spec = DefaultTuneSpec();
  spec.samples.count = 1;
  spec.margins.enabled = true;
  spec.margins.min_disk_margin = 0.8;
  spec.margins.min_gain_margin_db = 0;
  spec.margins.min_phase_margin_deg = 0;
  spec.margins.grid_points = 30;
  spec.margins.verify_tolerance = 0;
  std::vector<PidAxisGains> warm_start;  // the pole-placement PID, as `hoverlab tune` starts
  for (const AxisResult& a : DesignHoverControllers(airframe, {}).pid.axes) {
    const AxisGains& g = a.design.gains;
    warm_start.push_back({g.kp, g.ki, g.kd, g.derivative_filter_rad_s});
  }
  try {
    const TuneResult r = TunePid(airframe, spec, warm_start);
    double worst = 10;
    for (const TuneMarginCheck& c : r.margin_checks) worst = std::min(worst, c.margins.disk_margin);
    FAIL() << "the coarse grid met the floor exactly (worst " << worst << "); the test needs a coarser grid";
  } catch (const NumericalError& e) {
    EXPECT_EQ(e.failure(), "tune_infeasible");
    EXPECT_EQ(e.subject().rfind("disk_margin[", 0), 0u) << e.what();
    EXPECT_NE(std::string(e.what()).find("exact disk margin"), std::string::npos) << e.what();
  }
}

TEST(TuneSpec, MarginKeysAreParsedAndBadValuesNamed) {
  const TuneSpec spec = ParseTuneSpec(
      "[margins]\nenabled = true\nmin_disk_margin = 0.7\nmin_gain_margin_db = 8\nmin_phase_margin_deg = 40\n"
      "[lqr_weights]\nlog_scale_bound = 2\n",
      "m.toml");
  EXPECT_TRUE(spec.margins.enabled);
  EXPECT_EQ(spec.margins.min_disk_margin, 0.7);
  EXPECT_EQ(spec.margins.min_gain_margin_db, 8);
  EXPECT_EQ(spec.margins.min_phase_margin_deg, 40);
  EXPECT_EQ(spec.lqr_weights.log_scale_bound, 2);
  EXPECT_FALSE(DefaultTuneSpec().margins.enabled);
  struct Bad {
    const char* text;
    const char* key;
    int line;
  };
  for (const Bad& b : {Bad{"[margins]\nenabled = true\nmin_disk_margin = 2.5\n", "margins.min_disk_margin", 3},
                       Bad{"[margins]\nmin_phase_margin_deg = -1\n", "margins.min_phase_margin_deg", 2},
                       Bad{"[margins]\nmin_gain_margin_db = \"6\"\n", "margins.min_gain_margin_db", 2},
                       Bad{"[margins]\ngrid_points = 3\n", "margins.grid_points", 2},
                       Bad{"[margins]\nmin_disk_margn = 0.6\n", "margins.min_disk_margn", 2},
                       Bad{"[lqr_weights]\nlog_scale_bound = 0\n", "lqr_weights.log_scale_bound", 2}}) {
    try {
      ParseTuneSpec(b.text, "bad.toml");
      FAIL() << b.text;
    } catch (const InputError& e) {
      EXPECT_EQ(e.key(), b.key) << b.text;
      EXPECT_EQ(e.line(), b.line) << b.text;
      EXPECT_EQ(e.file(), "bad.toml");
    }
  }
}

// The LQR weight tuning with a floor above the default LQR's margin: the
// tuned weights' DLQR meets the floor on every sample by the exact margins of
// analysis.h, computed here again from the returned controller.
TEST(TuneLqr, TunedWeightsMeetTheFloorsOnEverySample) {
  const model::Airframe airframe = model::LoadAirframe("airframes/dji-f450.toml");
  const HoverDesign design = DesignHoverControllers(airframe, {});
  double default_worst = 10;
  for (const LoopMargins& m : design.lqr.analysis.margins) default_worst = std::min(default_worst, m.disk_margin);
  TuneSpec spec = DefaultTuneSpec();
  spec.samples.count = 3;
  spec.margins.enabled = true;
  spec.margins.min_gain_margin_db = 6;
  spec.margins.min_phase_margin_deg = 45;
  spec.margins.min_disk_margin = default_worst + 0.05;  // the default weights miss it on the nominal loop
  const LqrTuneResult r = TuneLqrWeights(airframe, design, spec);
  EXPECT_EQ(r.margin_floor_key, "margins.min_disk_margin");
  EXPECT_FALSE(r.active_constraints.empty());
  EXPECT_GT(r.cost_ratio_to_default, 1.0);
  EXPECT_GT(r.log_scale.cwiseAbs().maxCoeff(), 1e-2);  // the weights moved
  // Still an LQR: K solves the DARE with the tuned weights.
  EXPECT_LT(r.controller.riccati.residual, 1e-8);
  // Independent check of the floors on every sample, with the returned controller.
  const StateSpace C = FlightLoopLqiController(design, r.controller);
  ASSERT_EQ(r.margin_checks.size(), 4u * 3u);
  const TuneProblemData data = BuildTuneProblemData(airframe, spec, std::nullopt);
  double tau_max = 0;
  for (const auto& rotor : airframe.rotors) tau_max = std::max(tau_max, rotor.time_constant_s);
  for (std::size_t s = 0; s < data.samples.size(); ++s) {
    model::Airframe a = airframe;
    a.mass.mass_kg = data.samples[s].mass_kg;
    a.mass.inertia_kg_m2 *= data.samples[s].inertia_scale;
    for (auto& rotor : a.rotors) rotor.time_constant_s *= data.samples[s].motor_time_constant_s / tau_max;
    const StateSpace plant = PerturbedFlightLoop(design, a, data.samples[s].thrust_gain);
    const ClosedLoopAnalysis analysis = AnalyzeClosedLoop(plant, C, {"thrust", "tau_x", "tau_y", "tau_z"});
    ASSERT_TRUE(analysis.stable) << data.samples[s].label;
    for (const LoopMargins& m : analysis.margins) {
      EXPECT_GE(m.disk_margin, spec.margins.min_disk_margin * (1 - 1e-3)) << data.samples[s].label;
      if (m.phase_margin_deg) {
        EXPECT_GE(*m.phase_margin_deg, 45 * (1 - 1e-3));
      }
      if (m.gain_margin_db) {
        EXPECT_GE(*m.gain_margin_db, 6 * (1 - 1e-3));
      }
      if (m.gain_margin_lower_db) {
        EXPECT_LE(*m.gain_margin_lower_db, -6 * (1 - 1e-3));
      }
    }
  }
  // The nominal analysis the gains file reports agrees.
  ASSERT_TRUE(r.controller.analysis.stable);
  for (const LoopMargins& m : r.controller.analysis.margins) {
    EXPECT_GE(m.disk_margin, spec.margins.min_disk_margin * (1 - 1e-3));
  }
}

TEST(TuneLqr, NeedsMarginFloorsAndRejectsAnUnreachableOne) {
  const model::Airframe airframe = model::LoadAirframe("airframes/dji-f450.toml");
  const HoverDesign design = DesignHoverControllers(airframe, {});
  TuneSpec spec = DefaultTuneSpec();
  spec.samples.count = 2;
  try {
    TuneLqrWeights(airframe, design, spec);
    FAIL() << "tuned without floors";
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "margins.enabled");
  }
  spec.margins.enabled = true;
  spec.margins.min_disk_margin = 1.95;
  spec.ipopt.max_iter = 40;
  try {
    TuneLqrWeights(airframe, design, spec);
    FAIL() << "expected tune_infeasible";
  } catch (const NumericalError& e) {
    EXPECT_TRUE(e.failure() == "tune_infeasible" || e.failure() == "tune_failed") << e.what();
    EXPECT_EQ(e.subject().rfind("disk_margin[", 0), 0u) << e.what();
    EXPECT_NE(std::string(e.what()).find("margins.min_disk_margin"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hoverlab::design
