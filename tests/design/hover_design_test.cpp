#include "design/hover_design.h"

#include <gtest/gtest.h>

#include "model/airframe_loader.h"
#include "common/errors.h"

namespace hoverlab::design {
namespace {

const char* const kAirframes[] = {"airframes/dji-f450.toml", "airframes/plus-quad.toml",
                                  "airframes/carbon-h.toml", "airframes/crazyflie2.toml"};

int IndexOf(const std::vector<std::string>& names, const std::string& name) {
  return static_cast<int>(std::find(names.begin(), names.end(), name) - names.begin());
}

TEST(DesignHoverControllers, EveryShippedAirframeGivesStableLoops) {
  for (const char* path : kAirframes) {
    SCOPED_TRACE(path);
    const model::Airframe airframe = model::LoadAirframe(path);
    const HoverDesign d = DesignHoverControllers(airframe, {});
    EXPECT_TRUE(d.pd.analysis.stable);
    EXPECT_TRUE(d.pid.analysis.stable);
    EXPECT_TRUE(d.lqr.analysis.stable);
    EXPECT_LT(d.lqr.analysis.stability_measure, 1);
    for (const auto* c : {&d.pd, &d.pid}) {
      ASSERT_EQ(c->axes.size(), 4u);
      for (const auto& a : c->axes) {
        EXPECT_LT(a.design.placement_error, 1e-6) << a.axis;
        EXPECT_TRUE(a.design.stable) << a.axis;
        EXPECT_TRUE(a.design.dominant) << a.axis;
        EXPECT_GT(a.design.gains.kp, 0) << a.axis;
        EXPECT_GT(a.design.gains.kd, 0) << a.axis;
        EXPECT_GT(a.output_limit, 0) << a.axis;
      }
      // Every loop has finite, positive classical margins.
      for (const auto& m : c->analysis.margins) {
        ASSERT_TRUE(m.phase_margin_deg.has_value());
        EXPECT_GT(*m.phase_margin_deg, 20);
        EXPECT_GT(m.disk_margin, 0.2);
      }
    }
    // attitude_altitude: K has zero columns for x, y, vx, vy.
    for (const char* s : {"x", "y", "vx", "vy"}) {
      EXPECT_TRUE(d.lqr.K.col(IndexOf(d.lqr.state_names, s)).isZero(0)) << s;
    }
    EXPECT_EQ(d.lqr.integral_outputs, (std::vector<std::string>{"roll", "pitch", "yaw", "z"}));
    EXPECT_EQ(d.lqr.Ki.cols(), 4);
    EXPECT_EQ(d.lqr.K_rotor_thrust.cols(), airframe.rotor_count());
    EXPECT_EQ(d.lqr.K_previous_command.cols(), 4);
    EXPECT_LT(d.lqr.riccati.residual, 1e-8);
  }
}

// "Four-Rotor Aerial Robot"'s state-feedback PD by pole placement on the 6-state attitude
// subsystem: the placement hits the requested poles; where the attitude axes
// decouple at hover (diagonal inertia: dji-f450, plus-quad, carbon-h) K is
// block diagonal with the closed form of a PD on J s^2, kp = J omega_n^2,
// kd = 2 zeta omega_n J; the Crazyflie's identified inertia has products of
// inertia (Foerster 2015), so its axes couple and the robust MIMO method runs.
TEST(DesignHoverControllers, FourRotorRobotAttitudePdByPolePlacementHasTheClosedForm) {
  for (const char* path : kAirframes) {
    SCOPED_TRACE(path);
    const model::Airframe airframe = model::LoadAirframe(path);
    const HoverDesign d = DesignHoverControllers(airframe, {});
    const AttitudePlacement& p = d.pd_attitude_placement;
    ASSERT_EQ(p.placement.K.rows(), 3);
    ASSERT_EQ(p.placement.K.cols(), 6);
    const bool coupled = std::string(path) == "airframes/crazyflie2.toml";
    EXPECT_EQ(p.placement.method.find("per axis") == std::string::npos, coupled) << p.placement.method;
    if (!coupled) {
      EXPECT_LT(p.coupling, 1e-9);
      for (const AxisResult& a : d.pd.axes) {
        if (a.axis == "z") continue;
        const int i = a.axis == "roll" ? 0 : a.axis == "pitch" ? 1 : 2;
        const double J = a.plant.inertia;
        const double w = a.targets.natural_frequency_rad_s, z = a.targets.damping_ratio;
        EXPECT_NEAR(p.placement.K(i, i), J * w * w, 1e-8 * J * w * w) << a.axis;
        EXPECT_NEAR(p.placement.K(i, i + 3), 2 * z * w * J, 1e-8 * 2 * z * w * J) << a.axis;
      }
    }
    // Every requested pole is achieved.
    for (Eigen::Index k = 0; k < p.requested_poles.size(); ++k) {
      double nearest = 1e300;
      for (Eigen::Index l = 0; l < p.placement.achieved_poles.size(); ++l) {
        nearest = std::min(nearest, std::abs(p.requested_poles(k) - p.placement.achieved_poles(l)));
      }
      EXPECT_LT(nearest, 1e-8 * std::abs(p.requested_poles(k)));
    }
    EXPECT_GE(p.placement.conditioning, 1.0);
    EXPECT_FALSE(p.analysis.eigenvalues.size() == 0);
  }
}

// Steady state of the flight loop under a constant disturbance w entering
// the plant state: x_ss = (I - A_cl)^-1 E w.
Eigen::VectorXd SteadyState(const StateSpace& plant, const StateSpace& controller, const Eigen::VectorXd& e) {
  const Eigen::MatrixXd A = ClosedLoopMatrix(plant, controller);
  Eigen::VectorXd E = Eigen::VectorXd::Zero(A.rows());
  E.head(e.size()) = e;
  return (Eigen::MatrixXd::Identity(A.rows(), A.rows()) - A).partialPivLu().solve(E);
}

TEST(DesignHoverControllers, LqiRemovesSteadyStateErrorUnderWeightMismatch) {
  const model::Airframe airframe = model::LoadAirframe("airframes/dji-f450.toml");
  const HoverDesign d = DesignHoverControllers(airframe, {});
  const auto& kept = d.kept_states;
  const int nk = static_cast<int>(kept.size());
  const int z = IndexOf(kept, "z"), vz = IndexOf(kept, "vz"), yaw = IndexOf(kept, "yaw"), r = IndexOf(kept, "r");
  // 20 % more mass than the trim assumes: a constant downward acceleration
  // 0.2 g / 1.2 on vz; and a constant yaw torque error on r.
  Eigen::VectorXd e = Eigen::VectorXd::Zero(nk);
  e(vz) = -d.dt * airframe.gravity_m_s2 * 0.2 / 1.2;
  e(r) = d.dt * 0.05;
  const StateSpace lqi = FlightLoopLqiController(d, d.lqr);
  const Eigen::VectorXd with = SteadyState(d.flight_loop, lqi, e);
  EXPECT_NEAR(with(z), 0, 1e-9);
  EXPECT_NEAR(with(yaw), 0, 1e-9);
  // The same gains without the integrators leave an offset: the test can fail.
  StateFeedbackController proportional = d.lqr;
  proportional.integral_outputs.clear();
  proportional.Ki.resize(4, 0);
  const Eigen::VectorXd without = SteadyState(d.flight_loop, FlightLoopLqiController(d, proportional), e);
  EXPECT_LT(without(z), -1e-3);
  EXPECT_GT(std::abs(without(yaw)), 1e-4);
  // The PID's integrators do the same, the PD's do not.
  EXPECT_TRUE(d.pid.analysis.stable);
}

// The closed loop formed by hand from the gains: the plant (kept states x, true rotor thrust
// deviations T, the command in flight u) and the firmware (its predicted T^ and previous
// command u^, the integrators xi), with v = -K x - K_T T^ - K_v u^ - Ki xi. Its eigenvalues
// must be the design's (A_aug - B_aug K_aug, the predictor exact) and the predictor's own
// error dynamics (a_i and the delay's 0), and those the analysis reports.
TEST(DesignHoverControllers, FlightLoopLqiMatchesABruteForceClosedLoop) {
  for (const char* path : kAirframes) {
    SCOPED_TRACE(path);
    const model::Airframe airframe = model::LoadAirframe(path);
    const HoverDesign d = DesignHoverControllers(airframe, {});
    const StateFeedbackController& c = d.lqr;
    const StateSpace& F = d.flight_loop;
    const int nk = static_cast<int>(d.kept_states.size()), nr = airframe.rotor_count();
    ASSERT_EQ(F.states(), nk + nr + 4);
    const int ni = static_cast<int>(c.Ki.cols());
    Eigen::MatrixXd Kx(4, nk);
    for (int a = 0; a < nk; ++a) Kx.col(a) = c.K.col(IndexOf(c.state_names, d.kept_states[a]));
    // Gain on the whole closed-loop state [x T u | T^ u^ xi].
    const int n = 2 * (nk + nr + 4) - nk + ni;
    Eigen::MatrixXd G = Eigen::MatrixXd::Zero(4, n);
    G.leftCols(nk) = -Kx;
    G.block(0, nk + nr + 4, 4, nr) = -c.K_rotor_thrust;
    G.block(0, nk + 2 * nr + 4, 4, 4) = -c.K_previous_command;
    G.rightCols(ni) = -c.Ki;
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
    // Plant: [x T u][k+1] = F.A [x T u] + F.B v.
    A.topLeftCorner(nk + nr + 4, nk + nr + 4) = F.A;
    A.topRows(nk + nr + 4) += F.B * G;
    // Predictor: T^[k+1] = a T^ + (1 - a) allocation u^, u^[k+1] = v.
    for (int i = 0; i < nr; ++i) {
      const int row = nk + nr + 4 + i;
      A(row, row) = c.rotor_lag_decay(i);
      A.block(row, nk + 2 * nr + 4, 1, 4) = (1 - c.rotor_lag_decay(i)) * d.mixer.allocation.row(i);
    }
    A.block(nk + 2 * nr + 4, 0, 4, n) = G;
    // Integrators of the kept states named in integral_outputs.
    for (int j = 0; j < ni; ++j) {
      const int row = n - ni + j;
      A(row, row) = 1;
      A(row, IndexOf(d.kept_states, c.integral_outputs[j])) = d.dt;
    }
    // The predictor's a_i are exp(-dt/tau_i) exactly.
    for (int i = 0; i < nr; ++i)
      EXPECT_NEAR(c.rotor_lag_decay(i), std::exp(-d.dt / std::max(d.motor_time_constant_s(i), 1e-4)), 1e-14);
    const Eigen::VectorXcd brute = A.eigenvalues();
    Eigen::VectorXcd expected(n);
    expected << c.design_eigenvalues, c.rotor_lag_decay.cast<std::complex<double>>(),
        Eigen::VectorXcd::Zero(4);
    ASSERT_EQ(c.analysis.raw_eigenvalues.size(), n);
    auto nearest = [](const Eigen::VectorXcd& set, std::complex<double> z) {
      double best = 1e300;
      for (Eigen::Index k = 0; k < set.size(); ++k) best = std::min(best, std::abs(set(k) - z));
      return best;
    };
    // Repeated eigenvalues (the four a_i, the zeros) are sensitive: tolerance 1e-6 on |z| <= 1.
    for (Eigen::Index k = 0; k < n; ++k) {
      EXPECT_LT(nearest(expected, brute(k)), 1e-6) << brute(k);
      EXPECT_LT(nearest(c.analysis.raw_eigenvalues, brute(k)), 1e-6) << brute(k);
      EXPECT_LT(nearest(brute, expected(k)), 1e-6) << expected(k);
    }
    EXPECT_LT(c.analysis.stability_measure, 1);
  }
}

// The targets of the default design on every shipped airframe: phase margin >= 45 deg, gain
// margin >= 6 dB on both sides, disk margin >= 0.6 at every virtual input, loop at a time on
// the flight loop, without scaling R; the simultaneous disk margin is no larger than the
// smallest loop-at-a-time one and at least the unstructured bound.
TEST(DesignHoverControllers, DefaultLqrMeetsTheMarginFloorsOnEveryShippedAirframe) {
  for (const char* path : kAirframes) {
    SCOPED_TRACE(path);
    const HoverDesign d = DesignHoverControllers(model::LoadAirframe(path), {});
    const ClosedLoopAnalysis& a = d.lqr.analysis;
    ASSERT_EQ(a.margins.size(), 4u);
    double smallest = 1e300;
    for (size_t j = 0; j < 4; ++j) {
      SCOPED_TRACE(a.channel_names[j]);
      const LoopMargins& m = a.margins[j];
      ASSERT_TRUE(m.phase_margin_deg.has_value());
      EXPECT_GE(*m.phase_margin_deg, 45);
      if (m.gain_margin_db) EXPECT_GE(*m.gain_margin_db, 6);
      if (m.gain_margin_lower_db) EXPECT_LE(*m.gain_margin_lower_db, -6);
      EXPECT_GE(m.disk_margin, 0.6);
      smallest = std::min(smallest, m.disk_margin);
    }
    EXPECT_EQ(MarginShortfall(a, d.lqr_margin_floors), "");
    EXPECT_EQ(d.lqr.r_scale, 1);
    EXPECT_LE(a.simultaneous.disk_margin, smallest * (1 + 1e-6));
    EXPECT_GE(a.simultaneous.disk_margin, a.simultaneous.unstructured_disk_margin * (1 - 1e-4));
    EXPECT_GT(a.simultaneous.disk_margin, 0.5);
  }
}

// Negative control: the previous design (DLQR on the ZOH model of the kept states without the
// lag and the delay, integrators on z and yaw only) with the same default weights misses the
// floors once analysed on the flight loop, so the check above can fail.
TEST(DesignHoverControllers, DesignWithoutLagAndDelayMissesTheFloors) {
  const model::Airframe airframe = model::LoadAirframe("airframes/dji-f450.toml");
  const HoverDesign d = DesignHoverControllers(airframe, {});
  const int nk = static_cast<int>(d.kept_states.size());
  Eigen::MatrixXd Akk(nk, nk), Bk(nk, 4);
  for (int a = 0; a < nk; ++a) {
    const int i = IndexOf(d.linear.state_names, d.kept_states[a]);
    Bk.row(a) = d.linear.B.row(i);
    for (int b = 0; b < nk; ++b) Akk(a, b) = d.linear.A(i, IndexOf(d.linear.state_names, d.kept_states[b]));
  }
  const linearize::DiscreteModel zoh = linearize::DiscretizeZoh(Akk, Bk, d.dt);
  const std::vector<std::string> outputs = {"z", "yaw"};
  const int ni = 2;
  Eigen::MatrixXd Sel = Eigen::MatrixXd::Zero(ni, nk);
  for (int j = 0; j < ni; ++j) Sel(j, IndexOf(d.kept_states, outputs[j])) = 1;
  Eigen::MatrixXd Aa = Eigen::MatrixXd::Zero(nk + ni, nk + ni), Ba = Eigen::MatrixXd::Zero(nk + ni, 4);
  Aa.topLeftCorner(nk, nk) = zoh.A;
  Aa.bottomLeftCorner(ni, nk) = d.dt * Sel;
  Aa.bottomRightCorner(ni, ni) = Eigen::MatrixXd::Identity(ni, ni);
  Ba.topRows(nk) = zoh.B;
  Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(nk + ni, nk + ni);
  Q.topLeftCorner(nk, nk) = d.lqr.Q.topLeftCorner(nk, nk);
  Q(nk, nk) = 1 / (0.2 * 0.2);      // z, m*s
  Q(nk + 1, nk + 1) = 1 / (0.3 * 0.3);  // yaw, rad*s
  const RiccatiResult r = DiscreteLinearQuadraticRegulator(Aa, Ba, Q, d.lqr.R);
  const StateSpace ctrl{Eigen::MatrixXd::Identity(ni, ni), d.dt * Sel, -r.K.rightCols(ni), -r.K.leftCols(nk), d.dt};
  const ClosedLoopAnalysis a = AnalyzeClosedLoop(d.flight_loop, ctrl, d.lqr.input_names);
  EXPECT_NE(MarginShortfall(a, d.lqr_margin_floors), "");
  // And the flight-loop design passes the same floors with its own analysis.
  EXPECT_EQ(MarginShortfall(d.lqr.analysis, d.lqr_margin_floors), "");
}

TEST(MarginShortfall, NamesTheFirstChannelBelowAFloor) {
  const HoverDesign d = DesignHoverControllers(model::LoadAirframe("airframes/dji-f450.toml"), {});
  MarginFloors strict;
  strict.disk_margin = 1.0;  // thrust's is above 1, tau_x's below
  const std::string s = MarginShortfall(d.lqr.analysis, strict);
  EXPECT_NE(s.find("tau_x: disk margin"), std::string::npos) << s;
  strict.disk_margin = 0.1;
  strict.phase_margin_deg = 80;
  EXPECT_NE(MarginShortfall(d.lqr.analysis, strict).find("thrust: phase margin"), std::string::npos);
}

TEST(DesignHoverControllers, FullHoverOptionFeedsBackPosition) {
  const model::Airframe airframe = model::LoadAirframe("airframes/dji-f450.toml");
  DesignSpec spec;
  spec.lqr.loops = LqrLoops::kFullHover;
  const HoverDesign d = DesignHoverControllers(airframe, spec);
  EXPECT_EQ(d.kept_states.size(), 12u);
  EXPECT_TRUE(d.lqr.analysis.stable);
  EXPECT_GT(d.lqr.K.col(0).cwiseAbs().maxCoeff(), 0);  // x
  EXPECT_GT(d.lqr.K.col(1).cwiseAbs().maxCoeff(), 0);  // y
}

TEST(DesignHoverControllers, StatedTargetsAreUsedAsGiven) {
  const model::Airframe airframe = model::LoadAirframe("airframes/dji-f450.toml");
  DesignSpec spec;
  spec.pd["roll"].natural_frequency_rad_s = 4.0;
  spec.pd["roll"].damping_ratio = 0.8;
  spec.pid["z"].extra_pole_rad_s = 0.9;
  const HoverDesign d = DesignHoverControllers(airframe, spec);
  EXPECT_EQ(d.pd.axes[0].targets.natural_frequency_rad_s, 4.0);
  EXPECT_EQ(d.pd.axes[0].targets.damping_ratio, 0.8);
  EXPECT_FALSE(d.pd.axes[0].targets_from_defaults);
  EXPECT_EQ(*d.pid.axes[3].targets.extra_pole_rad_s, 0.9);
  EXPECT_LT(d.pd.axes[0].design.placement_error, 1e-6);
}

TEST(DesignHoverControllers, UnstableStatedTargetFailsNamingTheAxis) {
  const model::Airframe airframe = model::LoadAirframe("airframes/dji-f450.toml");
  DesignSpec spec;
  spec.pd["pitch"].natural_frequency_rad_s = 150.0;
  try {
    DesignHoverControllers(airframe, spec);
    FAIL() << "expected unstable_design";
  } catch (const NumericalError& e) {
    EXPECT_EQ(e.failure(), "unstable_design");
    EXPECT_EQ(e.subject(), "pd.pitch");
  }
}

TEST(DesignHoverControllers, IntegralOutputOutsideTheLoopsIsAnInputError) {
  const model::Airframe airframe = model::LoadAirframe("airframes/dji-f450.toml");
  DesignSpec spec;
  spec.source = "s.toml";
  spec.lqr.integral_outputs = std::vector<std::string>{"z", "x"};
  try {
    DesignHoverControllers(airframe, spec);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "lqr.integral_outputs");
    EXPECT_EQ(e.file(), "s.toml");
  }
}

}  // namespace
}  // namespace hoverlab::design
