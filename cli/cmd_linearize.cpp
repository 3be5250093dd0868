// hoverlab linearize FILE [--motors] [--input virtual|rotor|command]
//                         [--rate HZ [--delay-samples D]] [-o OUT]
//
// Loads the airframe, solves the hover trim and prints (or writes to OUT)
// the continuous linear model about it (linearize/linear_model.h):
//   {"hoverlab_version", "airframe_sha256", "airframe", "conventions",
//    "motors", "input", "state_names", "input_names", "A", "B",
//    "x_trim", "u_trim",
//    "trim": {"rotor_speed_rad_s", "rotor_thrust_n", "throttle",
//             "thrust_to_weight", "virtual_input", "residual_n", "iterations"},
//    "discrete"?: {"dt", "A", "B"},                      (with --rate)
//    "discrete_delayed"?: {"dt", "delay_samples", "state_names",
//                          "input_names", "A", "B"}}     (with --delay-samples)
// Matrices are arrays of rows (one row per line); numbers are printed with
// %.17g, so every double reads back to itself. Bad input (file, option
// combination, infeasible hover) throws InputError / NumericalError: exit 2
// via main.cpp, and nothing is written.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "cli/commands.h"
#include "cli/option_range.h"
#include "design/design_spec.h"
#include "linearize/linear_model.h"
#include "model/airframe_loader.h"
#include "common/errors.h"
#include "common/file_io.h"
#include "common/output_paths.h"

#include "cli/json_matrix.h"

namespace hoverlab::cli {
namespace {

// %.17g: every double reads back to itself. A non-finite number has no
// JSON spelling and would mean a bug upstream, so it is an internal error.
std::string Number(double value) {
  if (!std::isfinite(value)) throw std::runtime_error("non-finite number in the linear model output");
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.17g", value);
  return buffer;
}

// JSON text with 2-space indentation, except that an array of numbers (a
// vector, or one row of a matrix) stays on one line.
void Write(const nlohmann::json& value, int indent, std::string& out) {
  const std::string pad(static_cast<size_t>(indent), ' '), inner(static_cast<size_t>(indent) + 2, ' ');
  if (value.is_number()) {
    out += Number(value.get<double>());
  } else if (value.is_array()) {
    const bool flat = std::all_of(value.begin(), value.end(),
                                  [](const nlohmann::json& v) { return v.is_number(); });
    out += "[";
    for (size_t k = 0; k < value.size(); ++k) {
      out += k == 0 ? "" : ",";
      if (!flat) out += "\n" + inner;
      Write(value[k], indent + 2, out);
    }
    if (!flat && !value.empty()) out += "\n" + pad;
    out += "]";
  } else if (value.is_object()) {
    out += "{";
    bool first = true;
    for (auto it = value.begin(); it != value.end(); ++it) {
      out += first ? "\n" : ",\n";
      first = false;
      out += inner + nlohmann::json(it.key()).dump() + ": ";
      Write(it.value(), indent + 2, out);
    }
    out += value.empty() ? "}" : "\n" + pad + "}";
  } else {
    out += value.dump();  // string, bool, null
  }
}

// The delayed model has n + D m states (m inputs) and its JSON grows with
// the square of that: 100 samples (0.1 s at 1 kHz) keeps an octocopter's
// rotor-input model at 820 states and every output under 20 MB.
constexpr int kMaxDelaySamples = 100;

struct LinearizeRequest {
  std::string file;
  bool motors = false;
  std::string input = "virtual";
  double rate_hz = 0;             // 0 = not given (CLI11 leaves it untouched)
  int delay_samples = 0;          // 0 = not given
  std::string output;             // empty = stdout
};

std::string LinearizeJson(const LinearizeRequest& request) {
  linearize::LinearizeOptions options;
  options.motors = request.motors;
  options.input = linearize::ParseInputKind(request.input);
  if (request.delay_samples != 0 && request.rate_hz == 0) {
    throw InputError("", 0, "--delay-samples", "an input delay needs a sample rate; add --rate HZ");
  }

  const model::Airframe airframe = model::LoadAirframe(request.file);
  const linearize::LinearModel model = linearize::Linearize(airframe, options);
  const linearize::HoverTrim& trim = model.trim;

  nlohmann::json out;
  out["hoverlab_version"] = Version();
  out["airframe_sha256"] = airframe.sha256;
  out["airframe"] = airframe.name;
  out["conventions"] =
      "SI; world ENU, body FLU, Euler ZYX (positive pitch nose down); states and inputs are "
      "absolute, the model is x_dot = A (x - x_trim) + B (u - u_trim)";
  out["motors"] = request.motors;
  out["input"] = request.input;
  out["state_names"] = model.state_names;
  out["input_names"] = model.input_names;
  out["A"] = Rows(model.A);
  out["B"] = Rows(model.B);
  out["x_trim"] = Vector(model.x_trim);
  out["u_trim"] = Vector(model.u_trim);
  out["trim"] = {{"rotor_speed_rad_s", Vector(trim.rotor_speed_rad_s)},
                 {"rotor_thrust_n", Vector(trim.rotor_thrust_n)},
                 {"throttle", Vector(trim.throttle)},
                 {"thrust_to_weight", trim.thrust_to_weight},
                 {"virtual_input", Vector(trim.virtual_input)},
                 {"residual_n", trim.residual_n},
                 {"iterations", trim.iterations}};
  if (request.rate_hz > 0) {
    const linearize::DiscreteModel discrete =
        linearize::DiscretizeZoh(model.A, model.B, 1.0 / request.rate_hz);
    out["discrete"] = {{"dt", discrete.dt}, {"A", Rows(discrete.A)}, {"B", Rows(discrete.B)}};
    if (request.delay_samples > 0) {
      const linearize::DelayedDiscreteModel delayed = linearize::AugmentInputDelay(
          discrete, request.delay_samples, model.state_names, model.input_names);
      out["discrete_delayed"] = {{"dt", delayed.dt},
                                 {"delay_samples", delayed.delay_samples},
                                 {"state_names", delayed.state_names},
                                 {"input_names", delayed.input_names},
                                 {"A", Rows(delayed.A)},
                                 {"B", Rows(delayed.B)}};
    }
  }
  std::string text;
  Write(out, 0, text);
  return text + "\n";
}

}  // namespace

void RegisterLinearizeCommand(CLI::App& app, int& status) {
  auto* command = app.add_subcommand(
      "linearize", "Linear model about hover: A, B (and the ZOH discretisation), trim, names");
  auto request = std::make_shared<LinearizeRequest>();
  command->add_option("FILE", request->file, "airframe TOML file (docs/airframe-format.md)")
      ->required();
  command->add_flag("--motors", request->motors, "add the rotor speeds w1..wN to the state");
  command->add_option("--input", request->input, "virtual (thrust, tau_x, tau_y, tau_z), rotor "
                                                 "(T1..TN) or command (needs --motors)")
      ->check(CLI::IsMember({"virtual", "rotor", "command"}));
  command->add_option("--rate", request->rate_hz, "also discretise by zero-order hold at HZ")
      ->check(NumberIn(design::kMinLoopRateHz, design::kMaxLoopRateHz, "Hz"));
  command->add_option("--delay-samples", request->delay_samples,
                      "also give the discrete model with D samples of input delay")
      ->check(IntegerIn(1, kMaxDelaySamples));
  command->add_option("-o,--output", request->output, "write the JSON here (whole or not at all)");
  command->callback([request, &status] {
    CheckReplaceableFile(request->output, "--output");  // before the work: never overwrite a user's file
    const std::string json = LinearizeJson(*request);
    if (request->output.empty()) {
      std::cout << json;
      std::cout.flush();
      status = std::cout ? 0 : 1;
    } else {
      WriteFileAtomic(request->output, json);
      status = 0;
    }
  });
}

}  // namespace hoverlab::cli
