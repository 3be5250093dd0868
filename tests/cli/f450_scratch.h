// A scratch directory per test holding a gains.json for the F450 (test gains, independent of
// design/, so a test does not wait for a design run); removed when the test ends. Shared by the
// validate and Monte Carlo CLI tests, which add their own helpers on top.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "model/airframe_loader.h"
#include "tests/validate/test_gains.h"

namespace hoverlab::testing {

struct F450Scratch {
  std::filesystem::path dir;
  std::string gains;
  // `prefix` keeps the directories of different test files apart.
  F450Scratch(const std::string& prefix, const std::string& name) {
    dir = std::filesystem::path(::testing::TempDir()) / (prefix + name + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    const model::Airframe airframe = model::LoadAirframe("airframes/dji-f450.toml");
    gains = (dir / "gains.json").string();
    std::ofstream(gains) << validate::testing::MakeTestGains(airframe).dump(2);
  }
  ~F450Scratch() { std::filesystem::remove_all(dir); }
  F450Scratch(const F450Scratch&) = delete;
  F450Scratch& operator=(const F450Scratch&) = delete;
};

}  // namespace hoverlab::testing
