// gains.json -> C headers for the firmware (`hoverlab codegen`).
//
// Output directory contents:
//   hoverlab_gains.h    C99/C++ header: provenance comment, dimensions as
//                       constants (HLG_ROTOR_COUNT, ...) with static
//                       assertions against the firmware capacities, and per
//                       controller `static const hl_config hlg_<name>_config`
//                       (float) or `hl_qconfig` (q15/q31) holding its gains,
//                       limits, loop rate, the mixer and the thrust curve.
//                       Fixed point: per table its frac, largest coefficient
//                       and accumulator bound as a comment. Only const data.
//   quantization.json   q15/q31 only: every entry's value, integer, represented
//                       value and error in LSB (<= 0.5).
//   sparsity.json       every numeric: the structural zeros of each state-feedback
//                       controller's K and Ki (nonzero columns per row, the masks the
//                       header's HLG_K_NONZERO_j / HLG_KI_NONZERO_j carry), the entries
//                       codegen set to 0 (float: |k| <= structural_zero_relative times the
//                       row's largest; fixed: quantised to 0) and the bound on |delta v_j|
//                       they cause for the declared signal ranges.
//
// The text is a pure function of the gains.json bytes and the options: no
// time stamps, no paths; floats print with %.9g (round-trip for float).
// The structs printed are BuildFloatConfig / BuildFixedConfig's, so the
// header and the in-memory runtime config cannot differ.
#pragma once

#include <map>
#include <string>

#include "codegen/gains_file.h"
#include "codegen/runtime_config.h"

namespace hoverlab::codegen {

enum class Numeric { kFloat, kQ15, kQ31 };

// "float", "q15", "q31" -> Numeric; InputError on anything else.
Numeric ParseNumeric(const std::string& name);
const char* NumericName(Numeric numeric);

// File name -> contents. Throws InputError (nothing written) on refusal.
std::map<std::string, std::string> RenderCodegen(const GainsFile& gains, Numeric numeric,
                                                 const CodegenOptions& options = {});

// Writes every file into `dir`, an existing directory.
void WriteCodegenInto(const std::map<std::string, std::string>& files, const std::string& dir);

// Renders, then replaces `out_dir` whole with the files (common/output_paths.h:
// only a directory that is absent, empty or made by hoverlab; InputError,
// nothing touched, otherwise). On any failure `out_dir` is left as it was.
void WriteCodegen(const std::string& gains_path, Numeric numeric, const std::string& out_dir,
                  const CodegenOptions& options = {});

}  // namespace hoverlab::codegen
