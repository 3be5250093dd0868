// gains.json, exactly as docs/gains-format.md describes it (format
// "hoverlab-gains-1"), from a HoverDesign (design/hover_design.h).
//
// Floats are written by nlohmann::json's dump, which prints the shortest
// representation that round-trips a double. Infinite or absent quantities
// (a gain margin with no phase crossover, the natural frequency of a pole at
// z = 0) are written as null, as the format states. The thrust curve samples
// the inverse of thrust = k_T w^2 composed with the throttle map at
// kThrustCurvePoints rotor speeds spaced evenly over the usable speed range.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "design/hover_design.h"
#include "model/airframe.h"

namespace hoverlab::design {

// Points per rotor of vehicle.thrust_curve: the firmware's table holds at
// most 16 (HL_MAX_CURVE_POINTS in firmware/hl_controller.h).
inline constexpr int kThrustCurvePoints = 16;

// The whole gains document.
nlohmann::json GainsJson(const HoverDesign& design, const model::Airframe& airframe);

// The "margins" block of a controller (docs/gains-format.md) for an analysis on
// design's discrete flight loop, as GainsJson writes it for pd, pid and lqr.
nlohmann::json FlightLoopMarginsJson(const ClosedLoopAnalysis& analysis, const HoverDesign& design);

// A state_feedback_predictor controller block (the layout of controllers.lqr),
// analysed on design's flight loop; its continuous comparison is design's.
nlohmann::json StateFeedbackJson(const StateFeedbackController& controller, const HoverDesign& design);

// GainsJson serialised (indent 2, trailing newline) and written with
// WriteFileAtomic: the file is complete or untouched. Throws
// std::runtime_error on an I/O failure.
void WriteGainsFile(const std::string& path, const HoverDesign& design,
                    const model::Airframe& airframe);

}  // namespace hoverlab::design
