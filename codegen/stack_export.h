// What the flight-stack exports (`hoverlab export px4|ardupilot|betaflight`) share: the
// parameter record, number formatting, the documented-range check, the per-axis PD/PID of a
// gains file mapped onto an attitude P -> rate PID cascade, the quadratic thrust-model fit, and
// the provenance header every exported file carries. The conversions themselves, stack by stack,
// are in docs/flight-stacks.md.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "codegen/gains_file.h"

namespace hoverlab::codegen {

// One parameter of an exported file.
struct StackParameter {
  std::string name;
  double value = 0;
  bool integer = false;  // written without a fraction (PX4: MAV_PARAM_TYPE 6, else 9)
};

// A stack's documented range of a parameter (inclusive).
struct StackRange {
  double min, max;
};

// Calls line(text_of_line, line_number) for every line of an exported file that is not empty
// and not a '#' comment, numbered from 1, with a trailing '\r' removed (a file saved on Windows):
// the one walk of the three parsers of exported files.
template <class Line>
void ForEachParameterLine(const std::string& text, Line line) {
  std::size_t start = 0;
  for (int number = 1; start < text.size(); ++number) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string content = text.substr(start, end - start);
    if (!content.empty() && content.back() == '\r') content.pop_back();
    if (!content.empty() && content[0] != '#') line(content, number);
    start = end + 1;
  }
}

// %.9g (enough to give back a single-precision value), with -0 written as 0.
std::string StackNumber(double v);
// 100 * fraction with 3 significant digits and " %".
std::string StackPercent(double fraction);

// The documented-range check of one export. Every value outside its range is collected, so a
// refusal names all of them at once: a user who changes the design for one learns of the next in
// the same message. Refuse() throws InputError keyed by the first, "would be V, outside STACK's
// documented range [min, max] (why); also outside theirs: NAME would be V, [min, max] (why); ...:
// this vehicle and controller cannot be expressed in STACK", and does nothing when all were in
// range. An export calls it before a value it collected is used for another (a thrust fit on a
// motor range it refused) and once at its end.
class StackRangeCheck {
 public:
  StackRangeCheck(const GainsFile& g, std::string stack) : gains_(g), stack_(std::move(stack)) {}
  void operator()(const std::string& name, double value, StackRange range, const std::string& why);
  void Refuse() const;

 private:
  struct Outside {
    std::string name, text;  // text: "would be V, ... (why)"
  };
  const GainsFile& gains_;
  std::string stack_;
  std::vector<Outside> outside_;
};

// The controller `name` of the gains file; throws InputError naming controllers.NAME when it is
// missing or not a per-axis controller (type pid_axes), the only kind the stacks' cascades take.
const ControllerGains& StackController(const GainsFile& g, const std::string& name, const std::string& stack);

// The attitude axis `axis` ("roll", "pitch", "yaw") of a pid_axes controller, or InputError.
const PidAxisGains& StackAxis(const GainsFile& g, const ControllerGains& c, const std::string& axis,
                              const std::string& stack);

// One hoverlab axis, torque = kp e + ki int(e) - kd rate (derivative on the measured rate), as a
// stack's cascade: rate_sp = attitude_p e; output = rate_p (rate_sp - rate) + rate_i int(rate_sp - rate),
// the output in the stack's normalised unit, torque_scale of them per N*m. For a constant
// setpoint int(-rate) = e - e(0), so the cascade is kp' = rate_p' attitude_p + rate_i',
// ki' = rate_i' attitude_p, kd' = rate_p' (primes: per N*m). rate_p = kd * torque_scale always;
//   - exact, when kd P^2 - kp P + ki = 0 has a root P in attitude_range (the PID's zeros are real,
//     kp^2 >= 4 kd ki): attitude_p = that root, the larger when both lie in the range (a faster
//     attitude loop and a smaller rate I), rate_i = ki / attitude_p * torque_scale; the PD
//     (ki = 0) is the root kp / kd;
//   - otherwise approximate, with kd and ki kept: kp' = kd P + ki / P, whose error is least at
//     the larger root (real zeros outside the range) or at sqrt(ki / kd) (complex zeros,
//     kp^2 < 4 kd ki: kp' = 2 sqrt(kd ki)) and grows from there to kp / kd (error ki kd / kp^2).
//     attitude_p = the point of that interval inside attitude_range nearest the least error, or
//     kp / kd when none is (the caller's range check then refuses it); `proportional_growth` =
//     kp' / kp - 1 (0 when exact). A PD's interval is the point kp / kd.
// integrator_limit = integrator_limit (N*m) * torque_scale. The caller checks attitude_p against
// the range (the approximation may lie outside it). Throws InputError (key
// controllers.C.axes.A.kd) unless kp > 0 and kd > 0.
struct CascadeAxis {
  std::string key;  // "controllers.pd.axes.roll"
  double attitude_p = 0, rate_p = 0, rate_i = 0, integrator_limit = 0;
  bool exact = false;
  bool real_zeros = false;  // kp^2 >= 4 kd ki
  double proportional_growth = 0;
  double rate_filter_hz = 0;  // derivative_filter_rad_s / (2 pi)
};
CascadeAxis CascadeOf(const GainsFile& g, const ControllerGains& c, const std::string& axis, double torque_scale,
                      const std::string& stack, StackRange attitude_range);

// The file note of an exported PID axis (a.rate_i > 0): exact, or the approximation and its
// proportional growth. `attitude_p` is the stack's parameter name (MC_ROLL_P).
std::string CascadeNote(const CascadeAxis& a, const std::string& stack, const std::string& attitude_p);

// The thrust model T = full_i (f s^2 + (1 - f) s), s = (u - origin) / (full_command - origin), of
// PX4 (origin 0, full_command 1, f = THR_MDL_FAC) and ArduPilot (origin MOT_SPIN_MIN,
// full_command MOT_SPIN_MAX, f = MOT_THST_EXPO), fitted to vehicle.thrust_curve: per rotor,
// T = a s^2 + b s by least squares over its knots (full_i = a + b, the thrust at full_command),
// then one f over all rotors' relative thrust, clamped to [f_min, f_max]. `residual` is the worst
// |model - knot| / full_i. Throws InputError (vehicle.thrust_curve) when a rotor's fit has no
// positive thrust at full_command.
struct ThrustModelFit {
  std::vector<double> full_thrust_n;
  double f = 0;
  double residual = 0;
};
ThrustModelFit FitThrustModel(const GainsFile& g, double origin, double full_command, StackRange f_range);

// "Written by hoverlab export STACK": the header line that marks a file an export wrote, which
// CheckReplaceableTextFile looks for before replacing it.
std::string ExportMarker(const std::string& stack);

// The provenance lines of an exported file, each starting with `comment` ("#"): the marker and
// the version, the gains file and its sha256, the controller, the airframe, where the conversion
// is documented, then one "Note:" line per note.
std::string ExportHeader(const GainsFile& g, const std::string& controller, const std::string& stack,
                         const std::string& comment, const std::vector<std::string>& notes);

}  // namespace hoverlab::codegen
