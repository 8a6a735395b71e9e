// Flat outputs of a control-affine system dx/dt = f(x) + sum_j g_j(x) u_j from
// the sequence of codistributions of Conte, Moog & Perdon (2007), eq. (25) of
// Mystkowski et al. (2017):
//
//   H_1 = span{dx},   H_(k+1) = {omega in H_k | d/dt omega in H_k}.
//
// For omega = w(x) dx, d/dt omega = L_f omega + sum_j u_j L_gj omega + sum_j (omega . g_j) du_j,
// so omega is in H_(k+1) when omega . g_j = 0 and L_f omega, L_gj omega are in H_k.
// The coefficients here are functions of x only (the state-space formulation);
// this is (25) exactly as long as every H_k is integrable, which is the case
// that matters: the system is static feedback linearizable iff the sequence
// reaches 0 and every H_k is integrable (Frobenius). Otherwise the verdict is
// "not static feedback linearizable" and no flat outputs are returned.
//
// Chains and flat outputs (section 3.2.2): dim H_k - dim H_(k+1) chains have
// length >= k; the longest start at the basis of the last non-zero H_k, the
// shorter ones at forms of H_k that complete H_(k+1) + L_f H_(k+1). The
// starts are integrated to functions by flowing along the distribution each
// H_k annihilates (first integrals), else by multiplying a form by an
// integrating factor (integrate(), below); a start that neither makes exact
// is returned as a one-form.
//
// The sequence itself is computed on the distributions D_k = ann(H_k):
// D_1 = 0, D_(k+1) = D_k + span{g_j} + [f, D_k] + sum_j [g_j, D_k], H_k
// integrable iff D_k is involutive. That needs only brackets and generic
// ranks, no elimination, so a spec's definitions stay named throughout (a
// mass-matrix model's M^-1 entries stay the reader's intermediates); the
// bases of H_k are eliminated afterwards (kernels of D_k), up to the first
// H_k that is not integrable, since only the chains need them.
//
// Ranks are generic: everything holds on an open dense set of x, away from
// where a pivot of the elimination vanishes. Zero tests and ranks are the
// analysis' one zero test (symbolic/zero_test.hpp): evaluation at random real
// points, which sees identities normal() cannot (sin^2 + cos^2 = 1). The
// entries of the bases are normalised symbolically (tidy()); where one grows
// past 8000 nodes (a definition counting as one) the bases or the chains are
// left out with a diagnostic, and the verdict stands.
#pragma once

#include "analysis/decoupling.hpp"

#include <ginac/ginac.h>

#include <optional>
#include <string>
#include <vector>

namespace ctrlgen {

// omega = sum_i coefficients[i] dx_i, the coefficients functions of x.
struct OneForm {
    std::vector<GiNaC::ex> coefficients;
};

// A codistribution by a basis in reduced row-echelon form over the functions
// of x: each basis form has coefficient 1 at its pivot state and 0 at the
// pivots of the others (so H_3 = span{dx1} comes out as exactly dx1).
struct Codistribution {
    std::vector<OneForm> basis;
    // Frobenius: the distribution it annihilates is involutive, so the
    // codistribution is spanned by the differentials of basis.size() functions.
    bool integrable = true;
    // False when the elimination of the basis swelled past the analysis'
    // bound (basis empty): the dimension and integrability, which come from
    // the distribution it annihilates, still hold.
    bool basis_computed = true;
    size_t dimension() const { return basis.size(); }  // of a computed basis
};

// A Brunovsky chain y, dy/dt, ..., y^(length-1) with dy a multiple of `start`.
struct Chain {
    int length = 0;
    OneForm start;
};

struct FlatOutputCandidate {
    std::vector<OneForm> starts;               // chain starts, longest chain first (empty from verify_flat_outputs)
    std::vector<GiNaC::ex> outputs;            // y_i with dy_i a multiple of starts[i]; empty when a start would not integrate
    std::vector<GiNaC::ex> integrating_factors;  // mu_i with dy_i = mu_i starts[i]: 1 where starts[i] is exact (empty from verify_flat_outputs)
    std::vector<int> relative_degrees;
    GiNaC::matrix decoupling;                  // A(x): rows L_gj L_f^(ri-1) y_i
    std::vector<SingularFactor> singular_set;  // the candidate is valid off these sets
    bool valid = false;                        // sum of relative degrees = n and A not singular everywhere
    std::string diagnostic;
};

struct FlatnessAnalysis {
    std::vector<Codistribution> H;             // H[k-1] = H_k, up to the first zero or repeated one
    std::vector<int> dimensions;               // dim H_k, same indexing
    std::vector<Chain> chains;                 // longest first; empty unless static feedback linearizable
    bool static_feedback_linearizable = false;
    std::vector<FlatOutputCandidate> candidates;   // every choice of chain starts found (at most 16)
    std::string diagnostic;
    // Where no static feedback linearizes a plant of several inputs: the
    // flat outputs with a prolongation of the inputs (a dynamic extension)
    // found among the spec's outputs and the states taken m at a time
    // (analyses.cpp); each as its outputs' names and the extension's summary.
    std::vector<std::pair<std::vector<std::string>, std::string>> with_prolongation;
    std::string prolongation_search;  // what was searched, and what was not
};

// `parameter_values` (p == value): the candidates' singular sets drop the
// factors proved not to vanish at them, as the derivation's do.
FlatnessAnalysis flatness(const GiNaC::matrix& f, const GiNaC::matrix& g, const GiNaC::lst& x,
                          const GiNaC::lst& parameter_values = GiNaC::lst());

// Checks a candidate y = h(x): one output per input, relative degrees that sum
// to n, and a decoupling matrix that is not singular everywhere.
FlatOutputCandidate verify_flat_outputs(const std::vector<GiNaC::ex>& h, const GiNaC::matrix& f,
                                        const GiNaC::matrix& g, const GiNaC::lst& x,
                                        const GiNaC::lst& parameter_values = GiNaC::lst());

// The one-form's Lie derivative along the vector field F:
// (L_F omega)_i = sum_k F_k d w_i/d x_k + sum_k w_k d F_k/d x_i.
OneForm lie_derivative(const OneForm& omega, const GiNaC::matrix& F, const GiNaC::lst& x);

// d omega = 0: d w_i/d x_j = d w_j/d x_i for all i, j.
bool closed(const OneForm& omega, const GiNaC::lst& x);

// y with dy = omega, when omega is closed and each step of the integration
// along x_1, ..., x_n has an antiderivative this file knows (polynomials,
// powers of linear terms, exp, sin, cos of linear terms); checked by
// differentiating back.
std::optional<GiNaC::ex> potential(const OneForm& omega, const GiNaC::lst& x);

// omega ^ d omega = 0: the condition (Frobenius, for one form) for a factor
// mu(x) with mu omega exact to exist.
bool integrable(const OneForm& omega, const GiNaC::lst& x);

// y and mu with dy = mu omega: mu = 1 when omega is exact, else the first of
// the factors one_forms.cpp tries (the denominators of the coefficients, their
// squares and product, the coefficients' reciprocals, a factor of one
// variable for a form in two states) that makes it exact; each checked by
// the zero test and y by differentiating back. Empty when omega is not
// integrable or no factor tried works.
struct IntegratedForm {
    GiNaC::ex output;
    GiNaC::ex integrating_factor;
};
std::optional<IntegratedForm> integrate(const OneForm& omega, const GiNaC::lst& x);

// The coefficients of dy: (dy/dx_1, ..., dy/dx_n).
std::vector<GiNaC::ex> gradient_row(const GiNaC::ex& y, const GiNaC::lst& x);

// y_1..y_r with dy_1..dy_r spanning H, for an integrable H, by flowing x along
// the vector fields H annihilates to a section (one_forms.cpp says how); empty
// when a flow has no closed form this file knows or the result does not check.
std::optional<std::vector<GiNaC::ex>> first_integrals(const Codistribution& H, const GiNaC::lst& x);

// "dx1 + 2*x2*dx2", in canonical order of the states.
std::string to_text(const OneForm& omega, const GiNaC::lst& x);

}  // namespace ctrlgen
