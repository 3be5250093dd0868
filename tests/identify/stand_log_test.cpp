// identify/stand_log.h: units converted where they enter, the columns the
// stand software writes, and every refused log naming file, line and column.
#include "identify/stand_log.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "common/errors.h"

namespace {

using hoverlab::InputError;
using hoverlab::identify::ParseStandLog;
using hoverlab::identify::StandLogOptions;

constexpr double kRpm = 2 * std::numbers::pi / 60;

std::string MessageOf(const std::string& text, const StandLogOptions& options = {}) {
  try {
    ParseStandLog(text, "bad.csv", options);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(StandLogTest, RcbenchmarkColumnsWithBomAndUnicodeUnits) {
  const std::string text =
      "\xEF\xBB\xBFTime (s),ESC signal (\xC2\xB5s),Torque (N\xC2\xB7m),Thrust (kgf),Voltage (V),"
      "Motor Electrical Speed (RPM),Motor Optical Speed (RPM)\r\n"
      "0.5,1500,0.02,0.5,16.2,5990,6000\r\n"
      "1.0,1750,0.03,0.75,16.1,7990,8000\r\n";
  const auto log = ParseStandLog(text, "stand.csv", {});
  ASSERT_EQ(log.rows(), 2);
  EXPECT_EQ(log.format, "rcbenchmark");
  EXPECT_DOUBLE_EQ(log.command[0], 0.5);
  EXPECT_DOUBLE_EQ(log.command[1], 0.75);
  EXPECT_DOUBLE_EQ(log.thrust_n[0], 0.5 * 9.80665);
  EXPECT_DOUBLE_EQ(log.torque_n_m[1], 0.03);
  EXPECT_NEAR(log.speed_rad_s[0], 6000 * kRpm, 1e-12) << "optical speed is preferred over electrical";
  EXPECT_EQ(log.speed.index, 7);
  EXPECT_EQ(log.line[1], 3);
}

TEST(StandLogTest, GramForceNewtonMillisecondsAndPwmRange) {
  StandLogOptions options;
  options.pwm_min_us = 1100;
  options.pwm_max_us = 1900;
  const auto log = ParseStandLog(
      "Time (ms),ESC signal (us),Thrust (gf),Torque (Nm),Motor Optical Speed (RPM)\n10,1100,100,0.01,1000\n20,1900,"
      "200,0.02,2000\n",
      "g.csv", options);
  EXPECT_DOUBLE_EQ(log.time_s[1], 0.02);
  EXPECT_DOUBLE_EQ(log.command[0], 0.0);
  EXPECT_DOUBLE_EQ(log.command[1], 1.0);
  EXPECT_NEAR(log.thrust_n[0], 0.1 * 9.80665, 1e-12);
  const auto n = ParseStandLog("Time (s),ESC signal (µs),Thrust (N),Torque (N*m),Motor Electrical Speed (RPM)\n"
                               "0,1000,1.5,0.01,0\n1,1200,2.5,0.02,100\n",
                               "n.csv", {});
  EXPECT_DOUBLE_EQ(n.thrust_n[1], 2.5);
}

TEST(StandLogTest, PlainSiColumnsInAnyOrder) {
  const auto log = ParseStandLog("speed_rad_s,torque_n_m,thrust_n,command,time_s,note\n100,0.01,1,0.2,0,x\n"
                                 "200,0.04,4,0.4,1,y\n\n",
                                 "si.csv", {});
  EXPECT_EQ(log.format, "si");
  EXPECT_DOUBLE_EQ(log.speed_rad_s[1], 200);
  EXPECT_DOUBLE_EQ(log.command[1], 0.4);
  EXPECT_DOUBLE_EQ(log.thrust_n[1], 4);
}

TEST(StandLogTest, StepLogsNeedNeitherThrustNorTorque) {
  StandLogOptions options;
  options.require_thrust = options.require_torque = false;
  const auto log = ParseStandLog("time_s,command,speed_rad_s\n0,0.3,300\n0.01,0.3,301\n", "s.csv", options);
  EXPECT_TRUE(log.thrust_n.empty());
  EXPECT_EQ(log.thrust.index, 0);
}

TEST(StandLogTest, RefusedLogsNameFileLineAndColumn) {
  const std::string header = "Time (s),ESC signal (us),Thrust (N),Torque (N*m),Motor Optical Speed (RPM)\n";
  EXPECT_EQ(MessageOf(""), "bad.csv:1: column 1: no header and no data (empty, or only blank lines and comments)");
  EXPECT_EQ(MessageOf("Time (s),ESC signal (us),Thrust (N),Torque (N*m)\n0,1000,0,0\n"),
            "bad.csv:1: column 5 (past the last of 4): no speed (\"Motor Optical Speed (RPM)\", \"Motor Electrical "
            "Speed (RPM)\" or speed_rad_s) column in the header");
  EXPECT_EQ(MessageOf("Time (s),ESC signal (us),Thrust (lbf),Torque (N*m),Motor Optical Speed (RPM)\n"),
            "bad.csv:1: column 3 (Thrust (lbf)): thrust in unit 'lbf', which is not one of N, kgf, gf "
            "(docs/identify.md)");
  EXPECT_EQ(MessageOf(header + "0,1000,0,0,0\n0.1,1100,abc,0,0\n"),
            "bad.csv:3: column 3 (Thrust (N)): 'abc' is not a finite number");
  EXPECT_EQ(MessageOf(header + "0,1000,0,0,0\n0.1,1100,nan,0,0\n"),
            "bad.csv:3: column 3 (Thrust (N)): 'nan' is not a finite number");
  EXPECT_EQ(MessageOf(header + "0,1000,0,0,0\n0.2,1100,1,0,0\n0.1,1100,1,0,0\n"),
            "bad.csv:4: column 1 (Time (s)): time goes backwards (0.100000 s after 0.200000 s on line 3)");
  EXPECT_EQ(MessageOf(header + "0,1000,0,0,0\n"),
            "bad.csv:2: column 1: 1 data row(s) after the header; a log needs at least 2");
  EXPECT_EQ(MessageOf(header + "0,1000,0,0\n0.1,1000,0,0,0\n"),
            "bad.csv:2: column 5 (Motor Optical Speed (RPM)): the row has only 4 cells");
  EXPECT_EQ(MessageOf("Time (s),ESC signal (us),Thrust (N),Thrust (gf),Torque (N*m),Motor Optical Speed (RPM)\n"),
            "bad.csv:1: column 4 (Thrust (gf)): the same quantity as column 3 (Thrust (N)): give it once");
  EXPECT_EQ(MessageOf("Time,ESC signal (us)\n"), "bad.csv:1: column 1 (Time): no unit in the column name");
}

TEST(StandLogTest, ReadingAMissingFileOrADirectoryNamesIt) {
  EXPECT_THROW(hoverlab::identify::ReadStandLog("/nonexistent/stand.csv", {}), InputError);
  try {
    hoverlab::identify::ReadStandLog(HOVERLAB_SOURCE_DIR, {});
    FAIL() << "a directory was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos) << e.what();
  }
}

}  // namespace
