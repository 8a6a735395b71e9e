// What the two PIDs share: the general PID on one output (synthesis/pid.cpp,
// method `pid`) and the biased PID of a bearing's coil pair
// (synthesis/biased_pid.cpp, method `biased_pid`, and `pid` with its keys).
#pragma once

#include "synthesis/keys.hpp"
#include "synthesis/law.hpp"

#include <ginac/ginac.h>

#include <string>

namespace ctrlgen {

struct PidGains {
    double kp = 0, ki = 0, kd = 0;
};

// `gains = [kp, ki, kd]`: three numbers.
PidGains read_pid_gains(const ControllerKeys& keys, const Value& gains);

// Appends the derivative filter, a state `filtered` that low-passes `input`
// at `rate` (1/s): filtered' = rate (input - filtered). That rate is the
// filtered d(input)/dt, s rate/(s + rate) input, which is returned: the
// derivative term reads it.
GiNaC::ex add_derivative_filter(Law& law, const GiNaC::ex& input, const GiNaC::ex& rate, double initial, const std::string& doc);

}  // namespace ctrlgen
