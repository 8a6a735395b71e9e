// Normal form (Isidori): coordinates xi = (h_i, L_f h_i, ..., L_f^(ri-1) h_i)
// completed by states eta, the internal dynamics in these coordinates under the
// i/o-linearizing law, the zero dynamics (xi = 0, v = 0) and their stability.
#pragma once

#include "analysis/decoupling.hpp"
#include "analysis/relative_degree.hpp"

#include <ginac/ginac.h>

#include <string>
#include <vector>

namespace ctrlgen {

struct NormalFormInput {
    std::vector<OutputDegree> outputs;
    Decoupling decoupling;
    GiNaC::matrix rate;          // full rate f + g u + disturbance terms
    GiNaC::lst states, inputs, disturbances;
};

struct NormalForm {
    bool available = false;
    std::string diagnostic;
    GiNaC::lst z;                         // z1..zn: xi first, then eta
    std::vector<GiNaC::ex> coordinates;   // z_i as functions of x
    size_t linear_part = 0;               // sum of relative degrees
    GiNaC::lst v;                         // v1..vm, the new inputs
    GiNaC::lst inverse;                   // x_k == x_k(z)
    std::vector<GiNaC::ex> internal;      // d/dt of eta, in z, v and disturbances
    std::vector<GiNaC::ex> zero_dynamics; // internal with xi = 0, v = 0
    // Their stability is judged at the equilibrium, not here:
    // analysis/zero_dynamics.hpp.
};

NormalForm normal_form(const NormalFormInput& in);

}  // namespace ctrlgen
