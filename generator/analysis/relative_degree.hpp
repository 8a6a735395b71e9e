// Relative degree of one output (Isidori, Definition 1 of Mystkowski et al.):
// the smallest r with L_g L_f^(r-1) h not identically zero.
#pragma once

#include <ginac/ginac.h>

#include <optional>
#include <string>
#include <vector>

namespace ctrlgen {

struct OutputDegree {
    GiNaC::ex h;
    std::optional<int> relative_degree;   // empty when undefined
    std::vector<GiNaC::ex> lie_f;         // h, L_f h, ..., L_f^r h (up to L_f^(n-1) h when undefined)
    std::vector<GiNaC::ex> lg_lf;         // L_gj L_f^(r-1) h, one per input
    std::string diagnostic;               // why it is undefined, when it is
};

// Generic relative degree, searched up to the state dimension.
OutputDegree relative_degree(const GiNaC::ex& h, const GiNaC::matrix& f, const GiNaC::matrix& g,
                             const GiNaC::lst& x);

// Relative degree at a point (substitution of states and parameters): defined
// only when the generic one is and L_g L_f^(r-1) h does not vanish there. An
// output whose row vanishes at the point gets an empty value and a diagnostic:
// this is the zero-bias difficulty (Liu & He, section 2.1).
struct PointDegree {
    std::optional<int> relative_degree;
    std::string diagnostic;
};
PointDegree relative_degree_at(const OutputDegree& generic, const GiNaC::lst& point);

}  // namespace ctrlgen
