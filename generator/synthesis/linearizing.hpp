// What the linearizing methods (io_linearization, flat_linearization) share:
// gains from `gains` or `poles`, the new inputs v, the law adj(A)(v - b)/det A
// and its behaviour in a band around the singular set.
#pragma once

#include "analysis/derivation.hpp"
#include "synthesis/keys.hpp"
#include "synthesis/law.hpp"

#include <optional>
#include <string>
#include <vector>

namespace ctrlgen {

// Gains alpha_i^0..alpha_i^(r_i-1) for every output of d, from the `gains`
// or `poles` key; checks counts and Hurwitz, and reports the poles.
std::vector<std::vector<double>> read_gains(const ControllerKeys& keys, const Derivation& d, std::vector<ReportItem>& report);

// The gains as law parameters alpha_<output>_<k> (named by d's output names).
std::vector<std::vector<LawParameter>> gain_parameters(const Derivation& d, const std::vector<std::vector<double>>& gains);

// With `tracking = true` in the spec: the references of every output of d,
// y_d and its derivatives up to the relative degree (symbols <output>_d0 ..
// <output>_d<r>), appended to law.references; nothing otherwise. Refuses
// reference names the spec already uses.
void read_tracking(const ControllerKeys& keys, const Derivation& d, Law& law);

// v_i = y_d^(r) - sum_k alpha_i^k (L_f^k h_i - y_d^(k)) with the law's
// references (linear error dynamics of e = y - y_d), or -sum_k alpha_i^k
// L_f^k h_i without them (regulation to zero).
GiNaC::matrix new_inputs(const Derivation& d, const std::vector<std::vector<LawParameter>>& alpha,
                         const std::vector<Reference>& references);

// u = adj(A) (v - b) / det A, entry by entry.
std::vector<GiNaC::ex> linearizing_inputs(const Derivation& d, const GiNaC::matrix& v);

// The `singular_band` table: the band |factor| <= epsilon.
struct Band {
    GiNaC::ex factor;
    double epsilon = 0;
    std::string law;      // "regularized" or "sign"
    double k = 0;         // gain of law = "sign"
    const Value* where = nullptr;
};
// The band around the singular set of d, or nothing when the key is absent.
// `allowed_laws` limits the band laws a method offers. `around` may name any
// factor of the (simplified) set, times constants; without it the set must
// have one factor.
std::optional<Band> read_band(const ControllerKeys& keys, const Derivation& d, const std::vector<std::string>& allowed_laws);

// What a band's epsilon covers in the spec's terms: for a factor linear in
// one state s (the other states at `point`, `state == value`, where the
// factor depends on them), |factor| <= epsilon is s in [low, high] at the
// parameters' values. Nothing when the factor is not linear in one state, or
// its slope is 0 there.
struct BandInterval {
    GiNaC::ex state;
    double low = 0, high = 0;
};
std::optional<BandInterval> band_interval(const GiNaC::ex& factor, double epsilon, const GiNaC::lst& x,
                                          const GiNaC::lst& parameter_values, const GiNaC::lst& point = GiNaC::lst());

// A band's factor as text, collected in its state where it is linear in one
// ("(Ld - Lq)*id + psi_m", not "Ld*id - Lq*id + psi_m").
std::string band_factor_text(const Model& model, const GiNaC::ex& factor);

// "|(Ld - Lq)*id + psi_m| <= epsilon = 0.5, i.e. id in [-160, 240] at the
// spec's parameters", or without the interval where band_interval() has none.
std::string band_meaning(const Model& model, const GiNaC::ex& factor, double epsilon);

// The law with the band's factor held at the edge of the band wherever it
// divides: every denominator is factored (symbolic/factor_set.hpp), and a
// factor c*F of it (F the band's factor, c a constant, written in any form:
// expanded, as beta*x1 - 2*sigma*x1, inside a definition) becomes c*epsilon
// side(F), |c*F| becomes |c| epsilon. Continuous at the edge, bounded inside,
// of the sign the law asks for; terms that do not divide by F are left alone,
// and the result is the same expression whatever form u came in. `x`: the
// states (F's factors free of them are constants); empty: F must be one
// factor. Empty when F is not one factor (times constants) or the law still
// divides by it.
std::optional<GiNaC::ex> regularized(const GiNaC::ex& u, const GiNaC::ex& factor, const GiNaC::ex& epsilon,
                                     const GiNaC::lst& x = GiNaC::lst());

}  // namespace ctrlgen
