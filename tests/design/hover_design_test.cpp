#include "design/hover_design.h"

#include <gtest/gtest.h>

#include "model/airframe_loader.h"
#include "model/errors.h"

namespace hoverlab::design {
namespace {

const char* const kAirframes[] = {"airframes/dji-f450.toml", "airframes/seed002-quad.toml",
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
    EXPECT_EQ(d.lqr.Ki.cols(), 2);
    EXPECT_LT(d.lqr.riccati.residual, 1e-8);
  }
}

// Seed 001's state-feedback PD by pole placement on the 6-state attitude
// subsystem: the placement hits the requested poles; where the attitude axes
// decouple at hover (diagonal inertia: dji-f450, seed002-quad, carbon-h) K is
// block diagonal with the closed form of a PD on J s^2, kp = J omega_n^2,
// kd = 2 zeta omega_n J; the Crazyflie's identified inertia has products of
// inertia (Foerster 2015), so its axes couple and the robust MIMO method runs.
TEST(DesignHoverControllers, Seed001AttitudePdByPolePlacementHasTheClosedForm) {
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
  const int ni = static_cast<int>(d.lqr.integral_outputs.size());
  Eigen::MatrixXd Sel = Eigen::MatrixXd::Zero(ni, nk);
  for (int j = 0; j < ni; ++j) Sel(j, IndexOf(kept, d.lqr.integral_outputs[j])) = 1;
  Eigen::MatrixXd Kk(4, nk);
  for (int a = 0; a < nk; ++a) Kk.col(a) = d.lqr.K.col(IndexOf(d.lqr.state_names, kept[a]));
  StateSpace lqi{Eigen::MatrixXd::Identity(ni, ni), d.dt * Sel, -d.lqr.Ki, -Kk, d.dt};
  const Eigen::VectorXd with = SteadyState(d.flight_loop, lqi, e);
  EXPECT_NEAR(with(z), 0, 1e-9);
  EXPECT_NEAR(with(yaw), 0, 1e-9);
  // The same K without the integrators leaves an offset: the test can fail.
  StateSpace lqr{Eigen::MatrixXd(0, 0), Eigen::MatrixXd(0, nk), Eigen::MatrixXd(4, 0), -Kk, d.dt};
  const Eigen::VectorXd without = SteadyState(d.flight_loop, lqr, e);
  EXPECT_LT(without(z), -1e-3);
  EXPECT_GT(std::abs(without(yaw)), 1e-4);
  // The PID's integrators do the same, the PD's do not.
  EXPECT_TRUE(d.pid.analysis.stable);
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
