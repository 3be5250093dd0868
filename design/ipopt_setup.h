// What the two Ipopt drivers of `hoverlab tune` share (tune_ipopt.cpp for the
// PID gains, tune_lqr.cpp for the LQR weights): the options they set from the
// spec's [ipopt] table and Ipopt's return status in words.
#pragma once

#include <coin/IpIpoptApplication.hpp>
#include <string>

#include "design/tune_spec.h"

namespace hoverlab::design {

// Ipopt's final status as a phrase for messages and gains.json.
std::string IpoptStatusInWords(Ipopt::SolverReturn status);

// An initialised Ipopt application with the spec's settings, a limited-memory
// (L-BFGS) Hessian and the adaptive barrier update. Throws NumericalError
// "tune_failed" (subject "ipopt") when Ipopt rejects the options.
Ipopt::SmartPtr<Ipopt::IpoptApplication> MakeIpoptApplication(const IpoptSettings& settings);

}  // namespace hoverlab::design
