#include "analysis/normal_form.hpp"

#include "analysis/lie.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/zero_test.hpp"
#include "symbolic/canonical.hpp"

#include <algorithm>

namespace ctrlgen {

using namespace GiNaC;

namespace {

unsigned rank_of(const std::vector<ex>& functions, const lst& x) {
    matrix F(static_cast<unsigned>(functions.size()), 1);
    for (unsigned i = 0; i < functions.size(); ++i) F(i, 0) = functions[i];
    return static_cast<unsigned>(generic_rank(jacobian(F, x)));
}

// Completes the output coordinates with states, preferring those no input acts
// on (L_g x_k = 0), which keeps the inputs out of the internal dynamics; the
// states taken (the eta), in the order taken.
std::vector<size_t> completing_states(const NormalFormInput& in, std::vector<ex>& coordinates) {
    const size_t n = in.states.nops();
    std::vector<size_t> order;
    for (int pass = 0; pass < 2; ++pass)
        for (size_t k = 0; k < n; ++k) {
            bool untouched = true;
            for (const ex& u : in.inputs)
                untouched = untouched && vanishes(derivative(in.rate(static_cast<unsigned>(k), 0), ex_to<symbol>(u)));
            if ((pass == 0) == untouched) order.push_back(k);
        }
    std::vector<size_t> eta_states;
    for (size_t k : order) {
        if (coordinates.size() == n) break;
        std::vector<ex> trial = coordinates;
        trial.push_back(in.states.op(k));
        if (rank_of(trial, in.states) == trial.size()) {
            coordinates = trial;
            eta_states.push_back(k);
        }
    }
    return eta_states;
}

// x(z): eta are states, the rest solved from xi(x) = z (linear in them); into
// nf.inverse, or false with nf.diagnostic saying why not.
bool solve_inverse(const NormalFormInput& in, const std::vector<size_t>& eta_states, NormalForm& nf) {
    const size_t n = in.states.nops();
    lst substitution;
    lst unknowns;
    for (size_t j = 0; j < eta_states.size(); ++j)
        substitution.append(in.states.op(eta_states[j]) == nf.z.op(nf.linear_part + j));
    for (size_t k = 0; k < n; ++k)
        if (std::find(eta_states.begin(), eta_states.end(), k) == eta_states.end()) unknowns.append(in.states.op(k));
    lst equations;
    for (size_t i = 0; i < nf.linear_part; ++i) equations.append(nf.coordinates[i].subs(substitution) == nf.z.op(i));
    lst solved;
    try {
        solved = ex_to<lst>(lsolve(equations, unknowns));
    } catch (const std::exception&) {
        nf.diagnostic = "normal-form coordinates found, but x(z) could not be solved symbolically (not linear in the remaining states)";
        return false;
    }
    if (solved.nops() != unknowns.nops()) {
        nf.diagnostic = "normal-form coordinates found, but x(z) has no unique solution";
        return false;
    }
    lst inverse;
    for (size_t k = 0; k < n; ++k) {
        const ex s = in.states.op(k);
        ex value = s.subs(substitution);
        for (const ex& eq : solved)
            if (eq.op(0).is_equal(s)) value = eq.op(1);
        inverse.append(s == simplify_nonsmooth(value.normal()));
    }
    nf.inverse = inverse;
    return true;
}

// The internal dynamics (the eta's rates in z under u = A^-1 (v - b)) and the
// zero dynamics (at xi = 0, v = 0), into nf.
void internal_dynamics(const NormalFormInput& in, const std::vector<size_t>& eta_states, NormalForm& nf) {
    matrix v(static_cast<unsigned>(nf.v.nops()), 1);
    for (unsigned j = 0; j < nf.v.nops(); ++j) v(j, 0) = nf.v.op(j);
    const matrix law = linearizing_law(in.decoupling, v);
    lst u_is_law;
    for (unsigned j = 0; j < in.inputs.nops(); ++j) u_is_law.append(in.inputs.op(j) == law(j, 0));
    lst xi_zero;
    for (size_t i = 0; i < nf.linear_part; ++i) xi_zero.append(nf.z.op(i) == 0);
    for (const ex& vj : nf.v) xi_zero.append(vj == 0);
    for (size_t j = 0; j < eta_states.size(); ++j) {
        const ex rate = in.rate(static_cast<unsigned>(eta_states[j]), 0);
        // No normal(): substituting x(z) into the rate already cancels what
        // cancels, and keeps the form (23) of the paper.
        nf.internal.push_back(simplify_nonsmooth(rate.subs(u_is_law).subs(nf.inverse)));
    }
    try {
        for (const ex& eta_rate : nf.internal) nf.zero_dynamics.push_back(simplify_nonsmooth(eta_rate.subs(xi_zero)));
    } catch (const std::exception&) {  // the law divides by a factor that vanishes with the outputs
        nf.zero_dynamics.clear();
        nf.diagnostic = "no zero dynamics in z at xi = 0: the internal dynamics divide by zero where the outputs and their "
                        "derivatives vanish (the linearizing law is singular on the whole output-zeroing manifold)";
    }
}

}  // namespace

NormalForm normal_form(const NormalFormInput& in) {
    NormalForm nf;
    const Decoupling& d = in.decoupling;
    if (!d.defined || d.singular_everywhere || d.A.rows() != d.A.cols()) {
        nf.diagnostic = "no normal form: " + (d.diagnostic.empty() ? std::string("no vector relative degree") : d.diagnostic);
        return nf;
    }
    const size_t n = in.states.nops();
    std::vector<ex> coordinates;
    for (const OutputDegree& o : in.outputs)
        for (int k = 0; k < *o.relative_degree; ++k) coordinates.push_back(o.lie_f[static_cast<size_t>(k)]);
    nf.linear_part = coordinates.size();
    if (rank_of(coordinates, in.states) < coordinates.size()) {
        nf.diagnostic = "no normal form: the output derivatives are not independent coordinates";
        return nf;
    }

    const std::vector<size_t> eta_states = completing_states(in, coordinates);
    if (coordinates.size() != n) {
        nf.diagnostic = "no normal form: could not complete the coordinates with states";
        return nf;
    }
    nf.coordinates = coordinates;
    for (size_t i = 0; i < n; ++i) nf.z.append(realsymbol("z" + std::to_string(i + 1)));
    for (size_t j = 0; j < in.inputs.nops(); ++j) nf.v.append(realsymbol("v" + std::to_string(j + 1)));
    if (nf.linear_part == n) {
        nf.available = true;
        return nf;
    }

    if (!solve_inverse(in, eta_states, nf)) return nf;
    internal_dynamics(in, eta_states, nf);
    nf.available = true;
    return nf;
}

}  // namespace ctrlgen
