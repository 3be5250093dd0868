// The design spec: what `hoverlab design` should build (docs/design-spec.md).
//
// Every field is optional; an absent one takes the default rule documented
// in docs/design-spec.md and applied by DesignHoverControllers
// (design/hover_design.h), which records the value it used in gains.json.
// Parsing is strict: an unknown key, a wrong type or an out-of-range value
// throws InputError naming the file, the line and the dotted key.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace hoverlab::design {

// Per-axis targets of a PD or PID loop (axes "roll", "pitch", "yaw", "z").
struct AxisTargetSpec {
  std::optional<double> damping_ratio;
  std::optional<double> natural_frequency_rad_s;
  std::optional<double> extra_pole_rad_s;          // PID only
  std::optional<double> derivative_filter_rad_s;
};

enum class LqrLoops { kAttitudeAltitude, kFullHover };

struct LqrSpec {
  std::optional<LqrLoops> loops;
  std::optional<std::vector<std::string>> integral_outputs;  // state names
  std::map<std::string, double> max_deviation;   // state name -> SI maximum
  std::map<std::string, double> max_input;       // "thrust", "tau_x", ... -> N, N*m
  std::map<std::string, double> max_integral;    // output name -> SI * s
  std::optional<double> input_fraction;           // of the available headroom, (0, 1]
};

// Control loop rates (Hz) accepted wherever one enters: the design and tune
// specs, gains.json, `linearize --rate`. 1 Hz to 100 kHz spans every flight
// controller; outside it the discretisation is meaningless or ill-conditioned.
inline constexpr double kMinLoopRateHz = 1;
inline constexpr double kMaxLoopRateHz = 1e5;

struct DesignSpec {
  std::string source;                              // file name for messages, "" = defaults
  std::optional<double> loop_rate_hz;
  std::optional<int> computation_delay_samples;    // 0 or 1
  std::map<std::string, AxisTargetSpec> pd;        // axis name -> targets
  std::map<std::string, AxisTargetSpec> pid;
  LqrSpec lqr;
};

// Parses spec text; `name_for_messages` is the file name in errors.
DesignSpec ParseDesignSpec(const std::string& text, const std::string& name_for_messages);

// Reads and parses a spec file (InputError naming the file when unreadable).
DesignSpec LoadDesignSpec(const std::string& path);

}  // namespace hoverlab::design
