// One axis of a bearing as the single-axis methods (adaptive output
// backstepping, the biased PID) design for it: the measured output is a
// position state y whose rate is a velocity state v (and, for a longer
// chain, dv/dt another state, and so on: the output-feedback form), and the
// last state of the chain obeys
//     dv/dt = drift(y) + sum_j gain_j(y) u_j
// over the inputs the law drives (key `inputs`, default all), the model's
// other inputs held at zero and the parameters named in `neglect` set to
// zero (the spin's gyroscopic terms, say). That is the paper's decoupling of
// the flywheel's axes; the law is then simulated on the whole model.
#pragma once

#include "synthesis/keys.hpp"
#include "synthesis/law.hpp"

#include <ginac/ginac.h>

#include <vector>

namespace ctrlgen {

struct Axis {
    size_t output = 0;               // index into model.outputs
    size_t position = 0, velocity = 0;  // state indices
    std::vector<size_t> chain;       // y, dy/dt, ..., the state the inputs drive (relative degree = size)
    GiNaC::realsymbol y;             // the measurement, as the law names it
    std::vector<size_t> inputs;      // model input indices the law drives
    GiNaC::ex drift;                 // of the last state's rate, in y
    std::vector<GiNaC::ex> gains;    // gain_j(y), one per driven input
    std::string neglected;           // for the report: "omega = 0", or empty
    std::vector<size_t> neglected_parameters;  // indices into model.parameters of those set to 0
};

// Reads `output`, `inputs` and `neglect`; rejects what is not of the form,
// naming the key and the term at fault.
Axis read_axis(const ControllerKeys& keys);

// A law for the axis: measures its output, drives its inputs.
Law axis_law(const ControllerKeys& keys, const Axis& axis, const std::string& doc);

}  // namespace ctrlgen
