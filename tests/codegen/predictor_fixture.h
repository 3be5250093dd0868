// The codegen fixture's LQR as a "state_feedback_predictor" (docs/gains-format.md), with gains of
// the size `hoverlab design airframes/dji-f450.toml` gives: K_rotor_thrust = D effectiveness, so
// K_rotor_thrust allocation = D (effectiveness allocation = I), D = diag(0.45, 2.4, 2.3, 1.0), and
// K_previous_command = diag(0.018, 0.095, 0.092, 0.04) plus small off-diagonal entries (so a
// mask that dropped them would be caught). `shared`: every rotor_lag_decay 0.96079 (tau 25 ms at
// 500 Hz, one time constant: the shared-lag path); otherwise four different decays (per rotor).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "common/file_io.h"

namespace hl_test {

inline nlohmann::json FixtureWithPredictor(bool shared) {
  using nlohmann::json;
  json g = json::parse(hoverlab::ReadFile(std::string(HOVERLAB_SOURCE_DIR) + "/tests/codegen/data/gains-fixture.json"));
  const json& e = g["vehicle"]["effectiveness"];
  const size_t n = g["vehicle"]["rotor_count"].get<size_t>();
  const double d[4] = {0.45, 2.4, 2.3, 1.0}, p[4] = {0.018, 0.095, 0.092, 0.04};
  json decay = json::array(), kt = json::array(), kv = json::array();
  for (size_t i = 0; i < n; ++i) decay.push_back(shared ? 0.9607894391523232 : 0.9607894391523232 - 0.004 * static_cast<double>(i));
  for (int j = 0; j < 4; ++j) {
    json row = json::array(), prev = json::array();
    for (size_t i = 0; i < n; ++i) row.push_back(d[j] * e[j][i].get<double>());
    for (int m = 0; m < 4; ++m) prev.push_back(j == m ? p[j] : 0.002 * (m - j));
    kt.push_back(row);
    kv.push_back(prev);
  }
  json& l = g["controllers"]["lqr"];
  l["type"] = "state_feedback_predictor";
  l["predictor"] = {{"rotor_lag_decay", decay}, {"K_rotor_thrust", kt}, {"previous_command", true},
                    {"K_previous_command", kv}};
  return g;
}

}  // namespace hl_test
