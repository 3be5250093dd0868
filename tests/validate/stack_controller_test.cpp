// The in-loop flight-stack controllers (validate/stack_controller.h): the round trip export pd ->
// parse -> PX4 or ArduPilot law reproduces hoverlab's PD closed loop on the linear model, the sign
// conventions of the FRD conversion, the allocator's desaturation, and the refusals.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include "codegen/gains_file.h"
#include "codegen/ardupilot_export.h"
#include "codegen/px4_export.h"
#include "common/errors.h"
#include "design/design_spec.h"
#include "design/gains_file.h"
#include "design/hover_design.h"
#include "model/airframe_loader.h"
#include "validate/stack_controller.h"

namespace hoverlab::validate {
namespace {

codegen::GainsFile DesignedGains(const model::Airframe& airframe) {
  const design::HoverDesign hover = design::DesignHoverControllers(airframe, design::DesignSpec{});
  return codegen::ParseGains("roundtrip-gains.json", design::GainsJson(hover, airframe).dump(2));
}

// Rotor i's thrust at command u along the gains file's piecewise-linear thrust curve (what the
// simulation's ideal ESC gives).
double CurveThrust(const codegen::GainsFile& g, int i, double u) {
  const std::vector<double>& c = g.curve_command[static_cast<std::size_t>(i)];
  const std::vector<double>& t = g.curve_thrust_n[static_cast<std::size_t>(i)];
  if (u <= c.front()) return t.front();
  for (std::size_t k = 1; k < c.size(); ++k) {
    if (u <= c[k]) return t[k - 1] + (t[k] - t[k - 1]) * (u - c[k - 1]) / (c[k] - c[k - 1]);
  }
  return t.back();
}

// Rotor thrust per motor command: the vehicle's thrust curve, or the stack's own model of it,
// full_i (f r^2 + (1 - f) r) with r = (u - origin) / (top - origin) (PX4: CA_ROTORi_CT and
// THR_MDL_FAC on 0..1; ArduPilot: MOT_THST_EXPO on MOT_SPIN_MIN..MOT_SPIN_MAX).
struct ThrustOf {
  const codegen::GainsFile* g;
  std::vector<double> ct;  // empty: the curve
  double f = 0, origin = 0, top = 1;
  double operator()(int i, double u) const {
    if (ct.empty()) return CurveThrust(*g, i, u);
    const double r = (u - origin) / (top - origin);
    return ct[static_cast<std::size_t>(i)] * (f * r * r + (1 - f) * r);
  }
};

// The body torque (FLU, N*m) the plant feels for one step of a freshly reset controller.
Eigen::Vector3d TorqueOf(const codegen::GainsFile& g, const ThrustOf& thrust_of, StackController c,
                         const double* state, const double* sp) {
  c.Reset();
  std::vector<double> u(static_cast<std::size_t>(g.rotor_count));
  c.Step(state, sp, u.data());
  Eigen::Vector3d tau = Eigen::Vector3d::Zero();
  for (int i = 0; i < g.rotor_count; ++i) {
    const double thrust = thrust_of(i, u[static_cast<std::size_t>(i)]);
    for (int a = 0; a < 3; ++a) tau(a) += g.effectiveness[static_cast<std::size_t>(a + 1)][static_cast<std::size_t>(i)] * thrust;
  }
  return tau;
}

// d tau_axis / d x_index at hover, by central differences.
double Slope(const codegen::GainsFile& g, const ThrustOf& t, const StackController& c, int axis, int index,
             double h) {
  double plus[12] = {0}, minus[12] = {0}, sp[6] = {0};
  plus[index] = h;
  minus[index] = -h;
  return (TorqueOf(g, t, c, plus, sp)(axis) - TorqueOf(g, t, c, minus, sp)(axis)) / (2 * h);
}

// Roots of J s^2 + d s + k.
std::pair<std::complex<double>, std::complex<double>> Roots(double j, double d, double k) {
  const std::complex<double> root = std::sqrt(std::complex<double>(d * d - 4 * j * k));
  return {(-d + root) / (2 * j), (-d - root) / (2 * j)};
}

// Export pd -> parse -> PX4 law, with the filters the export leaves at PX4's defaults turned off
// (IMU_GYRO_CUTOFF, MC_YAW_TQ_CUTOFF: hoverlab's PD has its own rate filter, which neither the
// export nor this comparison carries): for small angles the law is then torque = -K_theta theta
// - K_omega omega per axis, and on the linear model J theta'' = tau, J s^2 + K_omega s + K_theta
// must have the PD's roots, J s^2 + kd s + kp. Through PX4's own thrust model (the exported
// CA_ROTORi_CT and THR_MDL_FAC) the structures are exactly equivalent: gains and roots agree to
// 1e-6. Through the vehicle's thrust curve, which THR_MDL_FAC only fits, the loop gain of every
// axis changes by one factor, the curve's slope at hover over the model's (printed; 0.986 on
// plus-quad, 1.31 on carbon-h, 1.015 on crazyflie2): the export's thrust-model error, not the
// structure's.
TEST(StackControllerPx4, ExportedPdReproducesThePdClosedLoopEigenvaluesPerAxis) {
  for (const char* file : {"airframes/plus-quad.toml", "airframes/carbon-h.toml", "airframes/crazyflie2.toml"}) {
    SCOPED_TRACE(file);
    const model::Airframe airframe = model::LoadAirframe(file);
    const codegen::GainsFile g = DesignedGains(airframe);
    const StackController c =
        BuildStackController(g, Stack::kPx4, "pd", {{"IMU_GYRO_CUTOFF", 0, false}, {"MC_YAW_TQ_CUTOFF", 0, false}});
    ThrustOf model{&g, {}, c.law().thrust_model_factor};
    for (const codegen::Px4Rotor& r : codegen::ExportPx4(g, "pd").rotors) model.ct.push_back(r.ct);
    const ThrustOf curve{&g, {}, 0};
    const codegen::ControllerGains* pd = nullptr;
    for (const codegen::ControllerGains& k : g.controllers) {
      if (k.name == "pd") pd = &k;
    }
    ASSERT_NE(pd, nullptr);
    const char* names[3] = {"roll", "pitch", "yaw"};
    double curve_factor = 0;
    for (int axis = 0; axis < 3; ++axis) {
      SCOPED_TRACE(names[axis]);
      const codegen::PidAxisGains* a = nullptr;
      for (const codegen::PidAxisGains& x : pd->axes) {
        if (x.name == names[axis]) a = &x;
      }
      ASSERT_NE(a, nullptr);
      const double k_theta = -Slope(g, model, c, axis, 6 + axis, 1e-5);
      const double k_omega = -Slope(g, model, c, axis, 9 + axis, 1e-5);
      EXPECT_NEAR(k_theta / a->kp, 1.0, 1e-6);
      EXPECT_NEAR(k_omega / a->kd, 1.0, 1e-6);
      const double j = airframe.mass.inertia_kg_m2(axis, axis);
      const auto stack = Roots(j, k_omega, k_theta), ours = Roots(j, a->kd, a->kp);
      EXPECT_LT(std::abs(stack.first - ours.first), 1e-6 * std::abs(ours.first));
      EXPECT_LT(std::abs(stack.second - ours.second), 1e-6 * std::abs(ours.second));
      // No cross-axis torque: the FRD conversion and PX4's normalised mix keep the axes apart.
      for (int other = 0; other < 3; ++other) {
        if (other != axis) EXPECT_LT(std::abs(Slope(g, model, c, other, 6 + axis, 1e-5)), 1e-6 * a->kp);
      }
      // Through the real curve: one factor on kp and kd of every axis.
      const double f_theta = -Slope(g, curve, c, axis, 6 + axis, 1e-5) / a->kp;
      const double f_omega = -Slope(g, curve, c, axis, 9 + axis, 1e-5) / a->kd;
      EXPECT_NEAR(f_theta, f_omega, 1e-4);
      if (axis == 0) curve_factor = f_theta;
      EXPECT_NEAR(f_theta, curve_factor, 1e-3);
      EXPECT_GT(f_theta, 0.5);  // negative feedback through the real curve too
    }
    std::printf("%s: loop gain through the thrust curve / through THR_MDL_FAC's model = %.4f\n", file, curve_factor);
  }
}

// d tau_axis / d x_index of the second of two periods at the same state (the first's rate
// integral carried), by central differences: minus the first period's slope, it is one period's
// increment of the stack's rate integrator.
double SecondSlope(const codegen::GainsFile& g, const ThrustOf& t, StackController c, int axis, int index,
                   double h) {
  const auto second = [&](double x) {
    double state[12] = {0}, sp[6] = {0};
    state[index] = x;
    c.Reset();
    std::vector<double> u(static_cast<std::size_t>(g.rotor_count));
    c.Step(state, sp, u.data());
    Eigen::Vector3d tau = Eigen::Vector3d::Zero();
    c.Step(state, sp, u.data());
    for (int i = 0; i < g.rotor_count; ++i) {
      const double thrust = t(i, u[static_cast<std::size_t>(i)]);
      for (int a = 0; a < 3; ++a) tau(a) += g.effectiveness[static_cast<std::size_t>(a + 1)][static_cast<std::size_t>(i)] * thrust;
    }
    return tau(axis);
  };
  return (second(h) - second(-h)) / (2 * h);
}

// The stack's cascade on one axis read back as hoverlab's PID, torque = kp e + ki int(e) - kd
// omega: over the first two periods from reset, torque = -(R P theta + R omega) - I int(P theta +
// omega) per axis (R, I the rate P and I per N*m, P the attitude P), and for a constant setpoint
// int(-omega) = e - e(0), so kd' = R, ki' = I P, kp' = R P + I. `integrate_first`: the stack adds
// this period's increment before its output (ArduPilot's AC_PID), else after (PX4).
struct CascadeAsPid {
  double kp = 0, ki = 0, kd = 0;
};
CascadeAsPid CascadeGains(const codegen::GainsFile& g, const ThrustOf& t, const StackController& c, int axis,
                          double dt, bool integrate_first) {
  const double h = 1e-5;
  const double s_theta = Slope(g, t, c, axis, 6 + axis, h), s_omega = Slope(g, t, c, axis, 9 + axis, h);
  const double d_theta = SecondSlope(g, t, c, axis, 6 + axis, h) - s_theta;  // -I P dt
  const double d_omega = SecondSlope(g, t, c, axis, 9 + axis, h) - s_omega;  // -I dt
  const double n = integrate_first ? 1.0 : 0.0;
  const double rate_p = -(s_omega - n * d_omega), rate_p_times_p = -(s_theta - n * d_theta);
  const double rate_i = -d_omega / dt;
  return {rate_p_times_p + rate_i, -d_theta / dt, rate_p};
}

// Roots of J s^3 + kd s^2 + kp s + ki (the PID on 1/(J s^2)), sorted.
std::vector<std::complex<double>> PidRoots(double j, double kd, double kp, double ki) {
  Eigen::Matrix3d companion;
  companion << -kd / j, -kp / j, -ki / j, 1, 0, 0, 0, 1, 0;
  const Eigen::Vector3cd e = companion.eigenvalues();
  std::vector<std::complex<double>> r(e.data(), e.data() + 3);
  std::sort(r.begin(), r.end(), [](auto a, auto b) { return a.real() != b.real() ? a.real() < b.real() : a.imag() < b.imag(); });
  return r;
}

const codegen::PidAxisGains& AxisOf(const codegen::GainsFile& g, const char* controller, const char* axis) {
  for (const codegen::ControllerGains& k : g.controllers) {
    if (k.name != controller) continue;
    for (const codegen::PidAxisGains& a : k.axes) {
      if (a.name == axis) return a;
    }
  }
  throw std::runtime_error(std::string("no axis ") + controller + "." + axis);
}

// The PID of the default design with its attitude extra poles at 0.15 omega_n, stated in the
// spec: low enough for real zeros, kp^2 > 4 kd ki, on the discrete gains of every shipped vehicle
// (the default 0.4 omega_n gives about 0.71 of 4 kd ki; docs/flight-stacks.md).
codegen::GainsFile RealZeroPidGains(const model::Airframe& airframe) {
  const design::HoverDesign first = design::DesignHoverControllers(airframe, design::DesignSpec{});
  design::DesignSpec spec;
  for (const design::AxisResult& a : first.pid.axes) {
    if (a.axis != "z") spec.pid[a.axis].extra_pole_rad_s = 0.15 * a.targets.natural_frequency_rad_s;
  }
  return codegen::ParseGains("real-zeros.json", design::GainsJson(design::DesignHoverControllers(airframe, spec), airframe).dump(2));
}

// Export pid -> parse -> PX4 law (the filters off, as for the PD) for a PID whose zeros are real:
// MC_*_P is the larger root of kd P^2 - kp P + ki = 0 and, through PX4's own thrust model, the
// cascade read back as a PID gives kp, ki and kd to 1e-6 per axis; the linear model's closed
// loop J s^3 + kd s^2 + kp s + ki then has our PID's roots to 1e-6, with no cross-axis torque.
// (The equivalence is that of the continuous integral, int(-omega) = e - e(0); in discrete time
// the stack sums the rate, hoverlab the angle.)
TEST(StackControllerPx4, ExportedPidWithRealZerosReproducesThePidClosedLoopEigenvaluesPerAxis) {
  for (const char* file : {"airframes/plus-quad.toml", "airframes/carbon-h.toml", "airframes/crazyflie2.toml"}) {
    SCOPED_TRACE(file);
    const model::Airframe airframe = model::LoadAirframe(file);
    const codegen::GainsFile g = RealZeroPidGains(airframe);
    const StackController c =
        BuildStackController(g, Stack::kPx4, "pid", {{"IMU_GYRO_CUTOFF", 0, false}, {"MC_YAW_TQ_CUTOFF", 0, false}});
    ThrustOf model{&g, {}, c.law().thrust_model_factor};
    for (const codegen::Px4Rotor& r : codegen::ExportPx4(g, "pid").rotors) model.ct.push_back(r.ct);
    const char* names[3] = {"roll", "pitch", "yaw"};
    for (int axis = 0; axis < 3; ++axis) {
      SCOPED_TRACE(names[axis]);
      const codegen::PidAxisGains& a = AxisOf(g, "pid", names[axis]);
      ASSERT_GT(a.ki, 0);
      ASSERT_GT(a.kp * a.kp, 4 * a.kd * a.ki);
      EXPECT_NEAR(c.law().attitude_p(axis) * 2 * a.kd / (a.kp + std::sqrt(a.kp * a.kp - 4 * a.kd * a.ki)), 1.0, 1e-6);
      const CascadeAsPid k = CascadeGains(g, model, c, axis, c.law().dt, false);
      EXPECT_NEAR(k.kp / a.kp, 1.0, 1e-6);
      EXPECT_NEAR(k.ki / a.ki, 1.0, 1e-6);
      EXPECT_NEAR(k.kd / a.kd, 1.0, 1e-6);
      const double j = airframe.mass.inertia_kg_m2(axis, axis);
      const auto stack = PidRoots(j, k.kd, k.kp, k.ki), ours = PidRoots(j, a.kd, a.kp, a.ki);
      for (int r = 0; r < 3; ++r) EXPECT_LT(std::abs(stack[r] - ours[r]), 1e-6 * std::abs(ours[r])) << r;
      for (int other = 0; other < 3; ++other) {
        if (other != axis) EXPECT_LT(std::abs(Slope(g, model, c, other, 6 + axis, 1e-5)), 1e-6 * a.kp);
      }
    }
  }
}

// The default PID (extra pole 0.4 omega_n) has complex zeros and cannot be matched: the export
// takes MC_*_P = sqrt(ki / kd), and the cascade read back has kd and ki exact and kp grown to
// 2 sqrt(kd ki), the least growth of any attitude P, which the file's note states.
TEST(StackControllerPx4, ExportedPidWithComplexZerosHasKdKiAndTheLeastProportionalGrowth) {
  const model::Airframe airframe = model::LoadAirframe("airframes/plus-quad.toml");
  const codegen::GainsFile g = DesignedGains(airframe);
  const codegen::PidAxisGains& a = AxisOf(g, "pid", "roll");
  ASSERT_LT(a.kp * a.kp, 4 * a.kd * a.ki);
  const StackController c =
      BuildStackController(g, Stack::kPx4, "pid", {{"IMU_GYRO_CUTOFF", 0, false}, {"MC_YAW_TQ_CUTOFF", 0, false}});
  EXPECT_NEAR(c.law().attitude_p(0) / std::sqrt(a.ki / a.kd), 1.0, 1e-6);
  ThrustOf model{&g, {}, c.law().thrust_model_factor};
  for (const codegen::Px4Rotor& r : codegen::ExportPx4(g, "pid").rotors) model.ct.push_back(r.ct);
  const CascadeAsPid k = CascadeGains(g, model, c, 0, c.law().dt, false);
  EXPECT_NEAR(k.kd / a.kd, 1.0, 1e-6);
  EXPECT_NEAR(k.ki / a.ki, 1.0, 1e-6);
  EXPECT_NEAR(k.kp / (2 * std::sqrt(a.kd * a.ki)), 1.0, 1e-6);
  EXPECT_LT(k.kp / a.kp, 1.0 + a.ki * a.kd / (a.kp * a.kp));  // less than P = kp / kd would add
  const std::string text = codegen::Px4ParameterFile(g, "pid", codegen::ExportPx4(g, "pid"));
  EXPECT_NE(text.find("roll: PX4 integrates the rate error"), std::string::npos) << text;
  const std::string exact = codegen::Px4ParameterFile(RealZeroPidGains(airframe), "pid",
                                                      codegen::ExportPx4(RealZeroPidGains(airframe), "pid"));
  EXPECT_NE(exact.find("roll: the PID's zeros are real, so PX4's cascade is exact"), std::string::npos) << exact;
}

// The law reads only the parsed text: MC_ROLL_P of the file is the law's roll attitude gain and
// K multiplies P, I and D.
TEST(StackControllerPx4, TheLawCarriesTheParsedParameterValues) {
  const codegen::GainsFile g = DesignedGains(model::LoadAirframe("airframes/carbon-h.toml"));
  const codegen::Px4Export e = codegen::ExportPx4(g, "pid");
  const std::vector<codegen::StackParameter> parsed =
      codegen::ParsePx4ParameterFile("x.params", codegen::Px4ParameterFile(g, "pid", e));
  const auto value = [&parsed](const std::string& name) {
    for (const codegen::StackParameter& p : parsed) {
      if (p.name == name) return p.value;
    }
    ADD_FAILURE() << name;
    return 0.0;
  };
  const StackController c = BuildStackController(g, Stack::kPx4, "pid");
  EXPECT_DOUBLE_EQ(c.law().attitude_p(0), value("MC_ROLL_P"));
  EXPECT_DOUBLE_EQ(c.law().rate_p(1), value("MC_PITCHRATE_K") * value("MC_PITCHRATE_P"));
  EXPECT_DOUBLE_EQ(c.law().rate_i(2), value("MC_YAWRATE_K") * value("MC_YAWRATE_I"));
  EXPECT_DOUBLE_EQ(c.law().int_limit(0), value("MC_RR_INT_LIM"));
  EXPECT_DOUBLE_EQ(c.law().hover_thrust, value("MPC_THR_HOVER"));
  EXPECT_DOUBLE_EQ(c.law().thrust_model_factor, value("THR_MDL_FAC"));
  EXPECT_DOUBLE_EQ(c.law().gyro_cutoff_hz, 30.0);  // not exported: PX4's default
}

// At hover with no error every rotor gets MPC_THR_HOVER of its CT through THR_MDL_FAC; a roll
// demand beyond the motors' range is scaled down (flagged) with the collective kept.
TEST(StackControllerPx4, HoversAtTheExportedHoverThrustAndDesaturatesRollWithoutRaisingThrust) {
  const codegen::GainsFile g = DesignedGains(model::LoadAirframe("airframes/plus-quad.toml"));
  StackController c = BuildStackController(g, Stack::kPx4, "pd");
  const double state[12] = {0}, sp[6] = {0};
  std::vector<double> u(4);
  EXPECT_EQ(c.Step(state, sp, u.data()), 0u);
  const double f = c.law().thrust_model_factor, hover = c.law().hover_thrust;
  for (double ui : u) EXPECT_NEAR(f * ui * ui + (1 - f) * ui, hover, 1e-9);
  c.Reset();
  double tilted[12] = {0};
  tilted[9] = -40.0;  // a roll rate error the motors cannot answer
  const uint32_t flags = c.Step(tilted, sp, u.data());
  EXPECT_NE(flags, 0u);
  double mean = 0;
  for (double ui : u) {
    EXPECT_GE(ui, 0.0);
    EXPECT_LE(ui, 1.0);
    mean += (f * ui * ui + (1 - f) * ui) / 4;
  }
  EXPECT_LE(mean, hover + 1e-9);  // airmode off: thrust is never raised to make room
}

// The same round trip for ArduPilot on carbon-h, the shipped vehicle its export accepts: export
// pd -> parse -> law, with the filters the PD does not have turned off (INS_GYRO_FILTER,
// ATC_RAT_*_FLTT, and the exported FLTE, which filters the rate error where hoverlab filters the
// rate). Through ArduPilot's own thrust model (MOT_THST_EXPO on MOT_SPIN_MIN..MAX and the
// export's full thrust per rotor) the angle P -> rate P cascade and the normalised mixer give
// kp and kd to 1e-6, and no cross-axis torque: the structures are exactly equivalent for small
// angles (the sqrt_controller is linear there).
TEST(StackControllerArduPilot, ExportedPdReproducesThePdClosedLoopEigenvaluesPerAxis) {
  const model::Airframe airframe = model::LoadAirframe("airframes/carbon-h.toml");
  const codegen::GainsFile g = DesignedGains(airframe);
  std::vector<codegen::StackParameter> off = {{"INS_GYRO_FILTER", 0, false}};
  for (const char* axis : {"RLL", "PIT", "YAW"}) {
    off.push_back({std::string("ATC_RAT_") + axis + "_FLTT", 0, false});
    off.push_back({std::string("ATC_RAT_") + axis + "_FLTE", 0, false});
  }
  const StackController c = BuildStackController(g, Stack::kArduPilot, "pd", off);
  const codegen::ArduPilotExport e = codegen::ExportArduPilot(g, "pd");
  const ThrustOf model{&g, e.full_thrust_n, e.expo, e.spin_min, e.spin_max};
  const codegen::ControllerGains* pd = nullptr;
  for (const codegen::ControllerGains& k : g.controllers) {
    if (k.name == "pd") pd = &k;
  }
  ASSERT_NE(pd, nullptr);
  const char* names[3] = {"roll", "pitch", "yaw"};
  for (int axis = 0; axis < 3; ++axis) {
    SCOPED_TRACE(names[axis]);
    const codegen::PidAxisGains* a = nullptr;
    for (const codegen::PidAxisGains& x : pd->axes) {
      if (x.name == names[axis]) a = &x;
    }
    ASSERT_NE(a, nullptr);
    const double k_theta = -Slope(g, model, c, axis, 6 + axis, 1e-5);
    const double k_omega = -Slope(g, model, c, axis, 9 + axis, 1e-5);
    EXPECT_NEAR(k_theta / a->kp, 1.0, 1e-6);
    EXPECT_NEAR(k_omega / a->kd, 1.0, 1e-6);
    const double j = airframe.mass.inertia_kg_m2(axis, axis);
    const auto stack = Roots(j, k_omega, k_theta), ours = Roots(j, a->kd, a->kp);
    EXPECT_LT(std::abs(stack.first - ours.first), 1e-6 * std::abs(ours.first));
    EXPECT_LT(std::abs(stack.second - ours.second), 1e-6 * std::abs(ours.second));
    for (int other = 0; other < 3; ++other) {
      if (other != axis) EXPECT_LT(std::abs(Slope(g, model, c, other, 6 + axis, 1e-5)), 1e-6 * a->kp);
    }
    const double f_theta = -Slope(g, ThrustOf{&g, {}, 0}, c, axis, 6 + axis, 1e-5) / a->kp;
    std::printf("carbon-h %s: ArduPilot loop gain through the thrust curve / through MOT_THST_EXPO's model = %.4f\n",
                names[axis], f_theta);
    EXPECT_GT(f_theta, 0.5);
  }
}

// The PID round trip for ArduPilot on carbon-h, with real zeros (extra poles 0.15 omega_n): roll
// and pitch have a root of kd P^2 - kp P + ki in ATC_ANG_*_P's range [3, 12], so their cascade
// gives kp, ki, kd to 1e-6 (AC_PID adds the period's I before its output); yaw's roots lie below
// 3, so ATC_ANG_YAW_P = 3, the in-range P nearest the larger root, with kd and ki kept and kp
// grown to 3 kd + ki / 3.
TEST(StackControllerArduPilot, ExportedPidIsExactWhereARootLiesInTheAnglePRange) {
  const model::Airframe airframe = model::LoadAirframe("airframes/carbon-h.toml");
  const codegen::GainsFile g = RealZeroPidGains(airframe);
  std::vector<codegen::StackParameter> off = {{"INS_GYRO_FILTER", 0, false}};
  for (const char* axis : {"RLL", "PIT", "YAW"}) {
    off.push_back({std::string("ATC_RAT_") + axis + "_FLTT", 0, false});
    off.push_back({std::string("ATC_RAT_") + axis + "_FLTE", 0, false});
  }
  const StackController c = BuildStackController(g, Stack::kArduPilot, "pid", off);
  const codegen::ArduPilotExport e = codegen::ExportArduPilot(g, "pid");
  const ThrustOf model{&g, e.full_thrust_n, e.expo, e.spin_min, e.spin_max};
  const char* names[3] = {"roll", "pitch", "yaw"};
  for (int axis = 0; axis < 3; ++axis) {
    SCOPED_TRACE(names[axis]);
    const codegen::PidAxisGains& a = AxisOf(g, "pid", names[axis]);
    const double larger = (a.kp + std::sqrt(a.kp * a.kp - 4 * a.kd * a.ki)) / (2 * a.kd);
    const bool exact = larger >= 3.0;
    EXPECT_EQ(exact, axis != 2);
    EXPECT_NEAR(c.ardupilot_law().angle_p(axis) / (exact ? larger : 3.0), 1.0, 1e-6);
    const CascadeAsPid k = CascadeGains(g, model, c, axis, c.ardupilot_law().dt, true);
    EXPECT_NEAR(k.kd / a.kd, 1.0, 1e-6);
    EXPECT_NEAR(k.ki / a.ki, 1.0, 1e-6);
    EXPECT_NEAR(k.kp / a.kp, exact ? 1.0 : (3 * a.kd + a.ki / 3) / a.kp, 1e-6);
    if (exact) {
      const double j = airframe.mass.inertia_kg_m2(axis, axis);
      const auto stack = PidRoots(j, k.kd, k.kp, k.ki), ours = PidRoots(j, a.kd, a.kp, a.ki);
      for (int r = 0; r < 3; ++r) EXPECT_LT(std::abs(stack[r] - ours[r]), 1e-6 * std::abs(ours[r])) << r;
    }
  }
}

// Hover: every rotor at MOT_THST_HOVER through the linearisation; the mixer meets nothing it
// cannot, so no limit flag.
TEST(StackControllerArduPilot, HoversAtTheExportedHoverThrust) {
  const codegen::GainsFile g = DesignedGains(model::LoadAirframe("airframes/carbon-h.toml"));
  StackController c = BuildStackController(g, Stack::kArduPilot, "pid");
  const double state[12] = {0}, sp[6] = {0};
  std::vector<double> u(4);
  EXPECT_EQ(c.Step(state, sp, u.data()), 0u);
  const ArduPilotLaw& L = c.ardupilot_law();
  for (double ui : u) {
    const double r = (ui - L.spin_min) / (L.spin_max - L.spin_min);
    EXPECT_NEAR(L.expo * r * r + (1 - L.expo) * r, L.thrust_hover, 1e-9);
  }
}

TEST(StackControllerArduPilot, AVehicleTheExportRefusesIsRefusedWithTheExportsMessage) {
  const codegen::GainsFile g = DesignedGains(model::LoadAirframe("airframes/dji-f450.toml"));
  try {
    BuildStackController(g, Stack::kArduPilot, "pid");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("MOT_THST_HOVER"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("outside ArduPilot's documented range"), std::string::npos) << e.what();
  }
}

TEST(StackControllerPx4, AStackThatDoesNotExistIsRefusedNamingTheOption) {
  try {
    EXPECT_EQ(ParseStack("ardupilot"), Stack::kArduPilot);
    ParseStack("betaflight-inloop");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--stack"), std::string::npos) << e.what();
  }
}

TEST(StackControllerPx4, AVehicleTheExportRefusesIsRefusedWithTheExportsMessage) {
  const codegen::GainsFile g = DesignedGains(model::LoadAirframe("airframes/dji-f450.toml"));
  try {
    BuildStackController(g, Stack::kPx4, "pid");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("MPC_THR_HOVER"), std::string::npos) << e.what();
  }
}

TEST(StackControllerPx4, AMissingExportedParameterIsNamed) {
  const codegen::GainsFile g = DesignedGains(model::LoadAirframe("airframes/plus-quad.toml"));
  std::vector<codegen::StackParameter> parsed = codegen::ParsePx4ParameterFile(
      "x.params", codegen::Px4ParameterFile(g, "pd", codegen::ExportPx4(g, "pd")));
  parsed.erase(std::remove_if(parsed.begin(), parsed.end(),
                              [](const codegen::StackParameter& p) { return p.name == "MC_PITCHRATE_K"; }),
               parsed.end());
  try {
    Px4LawOf("x.params", parsed, 500);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("MC_PITCHRATE_K"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hoverlab::validate
