#include "design/gains_file.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "model/airframe_loader.h"
#include "common/file_io.h"

namespace hoverlab::design {
namespace {

using nlohmann::json;

class GainsFileTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    airframe_ = new model::Airframe(model::LoadAirframe("airframes/dji-f450.toml"));
    design_ = new HoverDesign(DesignHoverControllers(*airframe_, {}));
  }
  static void TearDownTestSuite() {
    delete design_;
    delete airframe_;
  }
  static model::Airframe* airframe_;
  static HoverDesign* design_;
};
model::Airframe* GainsFileTest::airframe_ = nullptr;
HoverDesign* GainsFileTest::design_ = nullptr;

TEST_F(GainsFileTest, HasEveryKeyOfTheFormat) {
  const json g = GainsJson(*design_, *airframe_);
  EXPECT_EQ(g.at("format"), "hoverlab-gains-1");
  EXPECT_EQ(g.at("hoverlab_version"), Version());
  EXPECT_EQ(g.at("airframe_sha256"), airframe_->sha256);
  EXPECT_EQ(g.at("airframe").at("name"), "dji-f450");
  EXPECT_EQ(g.at("loop_rate_hz"), 500);
  const json& v = g.at("vehicle");
  for (const char* key : {"mass_kg", "gravity_m_s2", "hover_thrust_n", "rotor_count", "inertia_kg_m2", "allocation",
                          "effectiveness", "rotor_thrust_min_n", "rotor_thrust_max_n", "thrust_curve",
                          "motor_time_constant_s"}) {
    EXPECT_TRUE(v.contains(key)) << key;
  }
  EXPECT_NEAR(v.at("hover_thrust_n").get<double>(),
              v.at("mass_kg").get<double>() * v.at("gravity_m_s2").get<double>(), 1e-9);
  for (const char* name : {"pd", "pid"}) {
    const json& c = g.at("controllers").at(name);
    EXPECT_EQ(c.at("type"), "pid_axes");
    for (const char* axis : {"roll", "pitch", "yaw", "z"}) {
      const json& a = c.at("axes").at(axis);
      for (const char* key : {"measured", "rate", "output", "kp", "ki", "kd", "derivative_filter_rad_s",
                              "integrator_limit", "output_limit", "units"}) {
        EXPECT_TRUE(a.contains(key)) << name << "." << axis << "." << key;
      }
    }
    EXPECT_EQ(c.at("axes").at("z").at("units").at("kp"), "N/m");
    EXPECT_EQ(c.at("axes").at("roll").at("units").at("kd"), "N*m*s/rad");
    EXPECT_TRUE(c.at("tilt_compensation").get<bool>());
    EXPECT_TRUE(c.at("margins").contains("tau_x"));
    for (const auto& e : c.at("closed_loop_eigenvalues")) EXPECT_LT(e.at("magnitude").get<double>(), 1);
  }
  EXPECT_EQ(g.at("controllers").at("pd").at("axes").at("roll").at("ki"), 0);
  const json& l = g.at("controllers").at("lqr");
  EXPECT_EQ(l.at("type"), "state_feedback_predictor");
  EXPECT_EQ(l.at("state_names").size(), 12u);
  EXPECT_EQ(l.at("K").size(), 4u);
  EXPECT_EQ(l.at("K")[0].size(), 12u);
  EXPECT_EQ(l.at("integral_outputs"), json({"roll", "pitch", "yaw", "z"}));
  EXPECT_EQ(l.at("Ki")[0].size(), 4u);
  const json& p = l.at("predictor");
  const size_t nr = static_cast<size_t>(airframe_->rotor_count());
  EXPECT_EQ(p.at("K_rotor_thrust").size(), 4u);
  EXPECT_EQ(p.at("K_rotor_thrust")[0].size(), nr);
  EXPECT_EQ(p.at("K_previous_command")[0].size(), 4u);
  EXPECT_EQ(p.at("rotor_lag_decay").size(), nr);
  EXPECT_EQ(p.at("rotor_thrust_hover_n").size(), nr);
  EXPECT_TRUE(p.at("previous_command").get<bool>());
  EXPECT_EQ(p.at("K_rotor_thrust")[1][0].get<double>(), design_->lqr.K_rotor_thrust(1, 0));
  for (const char* c : {"pd", "pid", "lqr"}) {
    const json& s = g.at("controllers").at(c).at("margins").at("simultaneous");
    EXPECT_GT(s.at("disk_margin").get<double>(), 0) << c;
    EXPECT_LE(s.at("disk_margin").get<double>(),
              g.at("controllers").at(c).at("margins").at("tau_x").at("disk_margin").get<double>() * (1 + 1e-6)) << c;
  }
  for (const auto& lim : l.at("integrator_limit")) EXPECT_GT(lim.get<double>(), 0);
  for (const auto& e : l.at("closed_loop_eigenvalues")) EXPECT_LT(e.at("magnitude").get<double>(), 1);
}

TEST_F(GainsFileTest, ThrustCurveInvertsTheRotorModel) {
  const json curve = GainsJson(*design_, *airframe_).at("vehicle").at("thrust_curve");
  ASSERT_EQ(curve.at("thrust_n").size(), static_cast<size_t>(airframe_->rotor_count()));
  for (int i = 0; i < airframe_->rotor_count(); ++i) {
    const auto& t = curve.at("thrust_n")[i];
    const auto& c = curve.at("command")[i];
    ASSERT_EQ(t.size(), static_cast<size_t>(kThrustCurvePoints));
    ASSERT_LE(t.size(), 16u);
    for (size_t k = 0; k < t.size(); ++k) {
      if (k > 0) {
        EXPECT_GT(t[k].get<double>(), t[k - 1].get<double>());
        EXPECT_GT(c[k].get<double>(), c[k - 1].get<double>());
      }
      EXPECT_GE(c[k].get<double>(), 0);
      EXPECT_LE(c[k].get<double>(), 1);
      // Forward model: command -> speed (throttle map) -> k_T w^2 gives the thrust back.
      const double w = airframe_->throttle_map.SpeedAt(c[k].get<double>());
      EXPECT_NEAR(airframe_->rotors[i].thrust_coefficient * w * w, t[k].get<double>(),
                  1e-9 * t[k].get<double>());
    }
  }
}

TEST_F(GainsFileTest, RoundTripsExactly) {
  const json g = GainsJson(*design_, *airframe_);
  const json back = json::parse(g.dump(2));
  EXPECT_EQ(back, g);
  const auto& roll = back.at("controllers").at("pid").at("axes").at("roll");
  EXPECT_EQ(roll.at("kp").get<double>(), design_->pid.axes[0].design.gains.kp);
  EXPECT_EQ(roll.at("ki").get<double>(), design_->pid.axes[0].design.gains.ki);
  EXPECT_EQ(back.at("controllers").at("lqr").at("K")[1][6].get<double>(), design_->lqr.K(1, 6));
}

TEST_F(GainsFileTest, AllocationInvertsEffectiveness) {
  const json v = GainsJson(*design_, *airframe_).at("vehicle");
  Eigen::MatrixXd E(4, 4), A(4, 4);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) {
      E(r, c) = v.at("effectiveness")[r][c];
      A(r, c) = v.at("allocation")[r][c];
    }
  EXPECT_TRUE((E * A).isIdentity(1e-9));
}

TEST_F(GainsFileTest, WriteIsWholeOrNothing) {
  const std::string dir = ::testing::TempDir() + "/gains_file_test";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/gains.json";
  WriteGainsFile(path, *design_, *airframe_);
  EXPECT_EQ(json::parse(ReadFile(path)), GainsJson(*design_, *airframe_));
  const std::string bad = dir + "/no/such/dir/gains.json";
  EXPECT_ANY_THROW(WriteGainsFile(bad, *design_, *airframe_));
  EXPECT_FALSE(std::filesystem::exists(bad));
}

}  // namespace
}  // namespace hoverlab::design
