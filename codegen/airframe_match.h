// Does a gains file belong to the airframe it is flown or generated for?
//
// gains.json records the SHA-256 of the airframe file it was designed from
// and the vehicle data the design used (rotor count, mass, gravity, the
// effectiveness matrix of the rotor geometry). Flying gains of one vehicle
// on another is the quiet mistake this catches: a stale gains file after an
// airframe edit, or the gains of another quad.
//
//   rotor count differs   always refused: the mixer cannot drive these motors
//   file differs (sha256) refused unless `allow_other_airframe`; the message
//                         lists which vehicle values differ
//   same file             accepted
#pragma once

#include <string>
#include <vector>

#include "codegen/gains_file.h"
#include "model/airframe.h"

namespace hoverlab::codegen {

// Human-readable differences between the vehicle data in `gains` and what
// `airframe` gives (mass, gravity, rotor count, geometry), "" when none.
std::vector<std::string> VehicleDifferences(const GainsFile& gains, const model::Airframe& airframe);

// Throws InputError (key `option` for the gains path, exit 2) per the table
// above. With `allow_other_airframe` and a different file, returns the note
// that says so (for the report); "" when the gains belong to the airframe.
// `flag` is the command-line flag that allows the mismatch, for the message.
std::string CheckGainsMatchAirframe(const GainsFile& gains, const model::Airframe& airframe,
                                    bool allow_other_airframe, const std::string& flag);

}  // namespace hoverlab::codegen
