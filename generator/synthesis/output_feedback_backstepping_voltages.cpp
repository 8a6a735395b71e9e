// The voltages of output_feedback_backstepping as firmware computes them.
// L dxi*/dt by the chain rule through the law's own quantities, not
// expanded: each of f*, s and xi* has its rate along the closed loop as a
// measured part and the coefficients of the unmeasured velocities, named in
// turn, so that a rate costs about what its quantity does (expanded, as the
// voltages the method checks them against, it is many times larger). Then
// per coil e, phi, the measured drive h and the coefficients of each
// velocity in the coil's own terms (g) and in L xi*' (w, Theorem 1); per
// force f_e = sum direction phi e (28); q_a = 2 P B_c f_e + sum e g and
// q_b = -sum e w, each once; and the voltages, whose P B_c part goes through
// the forces as well: q_a' (2 P B_c direction phi) = phi direction' (2 B_c' P q_a).
#include "synthesis/output_feedback_backstepping_design.hpp"

#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/definition.hpp"
#include "symbolic/zero_test.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <optional>

namespace ctrlgen::voltage_backstepping {

using namespace GiNaC;

namespace {

// A rate along the closed loop: its measured part and the coefficients of the unmeasured velocities.
struct Rate {
    ex measured;
    std::vector<ex> velocity;  // per unmeasured velocity
};

// The rates of the symbols the law's quantities are written in, and every
// symbol that changes along the closed loop.
struct ClosedLoopRates {
    std::vector<std::pair<ex, Rate>> rates;
    lst varying;
    size_t nv = 0;  // unmeasured velocities
};

// The rate of e by the chain rule through the known rates.
Rate rate_of(const ClosedLoopRates& known, const ex& e) {
    for (const ex& x : symbols_of(e))
        if (depends_on(x, known.varying) &&
            std::none_of(known.rates.begin(), known.rates.end(), [&](const auto& r) { return r.first.is_equal(x); }))
            throw std::logic_error("the rate of " + to_text(x) + " along the closed loop is not known");
    Rate r{0, std::vector<ex>(known.nv, ex(0))};
    for (const auto& [x, rate] : known.rates) {
        const ex d = derivative(e, ex_to<symbol>(x));
        if (d.is_zero()) continue;
        r.measured += d * rate.measured;
        for (size_t j = 0; j < known.nv; ++j) r.velocity[j] += d * rate.velocity[j];
    }
    return r;
}

// Names a quantity's rate: its measured part and its velocity coefficients as signals.
void add_named_rate(Law& law, const Model& model, const Measured& measured, ClosedLoopRates& known, const ex& quantity,
                    const Rate& r) {
    const std::string q = ex_to<symbol>(quantity).get_name();
    Rate named{0, std::vector<ex>(known.nv, ex(0))};
    if (!r.measured.is_zero())
        named.measured = add_signal(law, "d" + q + "_dt", r.measured, "d" + q + "/dt along the closed loop, the velocities' terms left out");
    for (size_t j = 0; j < known.nv; ++j) {
        const std::string v = model.states[measured.unmeasured[j]].name;
        if (!r.velocity[j].is_zero())
            named.velocity[j] = add_signal(law, "d" + q + "_d" + v, r.velocity[j], "coefficient of " + v + " in d" + q + "/dt");
    }
    known.rates.push_back({quantity, named});
    known.varying.append(quantity);
}

// The rates of the law's states, the positions, F* and s (named).
ClosedLoopRates law_rates(const Design& d, Law& law, const Measured& measured, const LinearLoops& linear,
                          const AllocationSignals& allocation) {
    const Model& model = d.model;
    ClosedLoopRates known;
    known.nv = measured.unmeasured.size();
    for (const Variable& y : law.measurements) known.varying.append(y.symbol);
    for (const ControllerState& z : law.states) known.varying.append(z.symbol);
    // The law's states and the positions: their rates from the loops and the model.
    for (size_t i = 0; i < law.states.size(); ++i)
        known.rates.push_back({law.states[i].symbol, Rate{linear.k_rate[i].subs(measured.states), std::vector<ex>(known.nv, ex(0))}});
    lst velocity_symbols, velocities_zero;
    for (size_t z : measured.unmeasured) velocity_symbols.append(model.states[z].symbol), velocities_zero.append(model.states[z].symbol == 0);
    for (const LoopSpec& loop_spec : d.loops) {  // the positions (the currents' rates have the voltages in them)
        const ex rate = time_derivative(d, law, linear.k_rate, model.outputs[loop_spec.position_output].expr);
        Rate r{rate.subs(velocities_zero).subs(measured.states), {}};
        for (size_t z : measured.unmeasured) {
            const ex coefficient = derivative(rate, model.states[z].symbol);
            if (depends_on(coefficient, velocity_symbols)) throw std::logic_error("a position's rate is not affine in the velocities");
            r.velocity.push_back(coefficient.subs(measured.states));
        }
        // law.measurements are the measured outputs in order
        const auto at = std::find(measured.outputs.begin(), measured.outputs.end(), loop_spec.position_output) - measured.outputs.begin();
        known.rates.push_back({law.measurements[static_cast<size_t>(at)].symbol, r});
    }
    for (size_t k = 0; k < d.nf; ++k) add_named_rate(law, model, measured, known, allocation.f_star[k], rate_of(known, linear.force_star[k]));
    for (size_t p = 0; p < d.nf; ++p) add_named_rate(law, model, measured, known, allocation.s[p], rate_of(known, allocation.s_expression[p]));
    return known;
}

// xi* = -b + sqrt(a): dxi*/dt = a' / (2 (xi* + b)) - b'. The root of a
// pair whose coils share the bias: xi*_+ + xi*_- + b, the active coil's
// (the idle one's xi* is 0). The idle coil's a' is 0 (max(+-s, 0) and its
// derivative vanish on its side), so its 1/(2 root) may be the active
// one's: one division per pair.
struct DesiredCurrentRates {
    std::vector<ex> root;
    std::vector<Rate> xi_star, argument, bias;
};

DesiredCurrentRates desired_current_rates(const Design& d, const Measured& measured, const ClosedLoopRates& known,
                                          const AllocationSignals& allocation) {
    const size_t nc = d.nc;
    DesiredCurrentRates out;
    out.root.resize(nc), out.xi_star.resize(nc), out.argument.resize(nc), out.bias.resize(nc);
    for (size_t m = 0; m < nc; ++m) out.root[m] = allocation.xi_star[m] + d.coils[m].bias.subs(measured.states);
    for (size_t p = 0; p < d.nf; ++p)
        if (!allocation.pair_root[p].is_zero()) out.root[d.pairs[p].plus] = out.root[d.pairs[p].minus] = allocation.pair_root[p];
    for (size_t m = 0; m < nc; ++m) {
        const ex bias = d.coils[m].bias.subs(measured.states);
        const Rate &a = out.argument[m] = rate_of(known, allocation.xi_star_argument[m]), &b = out.bias[m] = rate_of(known, bias);
        const ex half_over_root = 1 / (2 * out.root[m]);
        out.xi_star[m].measured = a.measured * half_over_root - b.measured;
        for (size_t j = 0; j < known.nv; ++j) out.xi_star[m].velocity.push_back(a.velocity[j] * half_over_root - b.velocity[j]);
    }
    return out;
}

// A coil whose quantities depend on the positions through one combination
// (its gap, x_G + l theta_y): every velocity coefficient of the coil is that
// combination's rate, c (1, l), times one number, so g and w are computed at
// the first velocity only and the voltages read c' q once per combination.
struct GapCombinations {
    std::vector<std::vector<ex>> along;  // c per zeta entry, empty where the coil has no such combination
    std::vector<size_t> first;           // the first zeta entry c is nonzero at (nz where none)
};

GapCombinations gap_combinations(const Design& d, const CoilTerms& t, size_t nz) {
    GapCombinations out{std::vector<std::vector<ex>>(d.nc), std::vector<size_t>(d.nc, nz)};
    for (size_t m = 0; m < d.nc; ++m) {
        const std::vector<ex>& l_part = t.inductance_velocity[m];
        size_t& first = out.first[m];
        for (size_t i = 0; i < nz && first == nz; ++i)
            if (!l_part[i].is_zero()) first = i;
        if (first == nz) continue;
        std::vector<ex> c(nz, ex(0));
        bool parallel = true;
        for (size_t i = 0; i < nz && parallel; ++i) {
            if (l_part[i].is_zero() && t.coil_velocity[m][i].is_zero() && t.star_velocity[m][i].is_zero()) continue;
            c[i] = l_part[i] / l_part[first];
            parallel = !depends_on(c[i], d.model.state_symbols()) && vanishes(t.coil_velocity[m][i] - c[i] * t.coil_velocity[m][first]) &&
                       vanishes(t.star_velocity[m][i] - c[i] * t.star_velocity[m][first]);
        }
        if (parallel) out.along[m] = c;
    }
    return out;
}

// The per coil signals the voltages are assembled from.
struct CoilSignals {
    std::vector<ex> E, Phi, H, Own;
    std::vector<std::vector<ex>> G, W;  // per zeta entry
    // g per velocity over phi where every one is a constant; empty where one is not.
    std::vector<std::vector<ex>> phi_multiple;
};

// The everything a coil's velocity signals read.
struct CoilContext {
    const Design& d;
    const Measured& measured;
    const CoilTerms& terms;
    const ClosedLoopRates& known;
    const DesiredCurrentRates& rates;
    const AllocationSignals& allocation;
    const GapCombinations& gaps;
};

ex add_measured_signal(Law& law, const Measured& measured, const std::string& name, const ex& e, const std::string& doc) {
    return add_signal(law, name, e.subs(measured.states), doc);
}

// Coil m's g and w at each unmeasured velocity (at the first one only where it has a gap combination).
void add_velocity_signals(const CoilContext& c, Law& law, size_t m, CoilSignals& s) {
    const Model& model = c.d.model;
    const Coil& coil = c.d.coils[m];
    const std::string u = model.inputs[coil.input].name;
    const ex xi = model.states[coil.state].symbol;
    const ex L = coil.inductance.subs(c.measured.states);
    const size_t nz = s.G[m].size();
    for (size_t j = 0; j < c.measured.unmeasured.size(); ++j) {
        const size_t z = c.measured.unmeasured[j];
        const size_t i = static_cast<size_t>(std::find(c.d.rotor.begin(), c.d.rotor.end(), z) - c.d.rotor.begin());
        const std::string v = model.states[z].name;
        if (!c.gaps.along[m].empty() && i != c.gaps.first[m]) continue;
        if (!c.terms.coil_velocity[m][i].is_zero()) {
            s.G[m][i] = add_measured_signal(law, c.measured, "g_" + u + "_" + v,
                                            simplify(c.terms.drive_velocity[m][i] + c.terms.inductance_velocity[m][i] * s.E[m] / 2),
                                            "coefficient of " + v + " in the coil's own terms of dV/dt, over e");
            // A force from the co-energy (L' i^2/2) makes g = -L' (xi + xi* + 2 b)/2
            // a constant times phi: then the law reads phi, and g stays a diagnostic.
            if (s.phi_multiple[m].size() == nz) {
                const ex& xi_star = c.allocation.xi_star[m];
                const ex g = c.terms.drive_velocity[m][i] + c.terms.inductance_velocity[m][i] * (xi - xi_star) / 2;
                const ex ratio = normal(without_definitions(g / (coil.alpha * (xi + xi_star + 2 * coil.bias))));
                if (depends_on(ratio, c.known.varying) || depends_on(ratio, model.state_symbols()))
                    s.phi_multiple[m].clear();
                else
                    s.phi_multiple[m][i] = ratio;
            }
        }
        if (!c.terms.star_velocity[m][i].is_zero()) {
            // L dxi*/dt's coefficient, L a'/(2 root) - L b', with L taken into
            // each term of a': there L = 2k/gap cancels the gap^2 of 1/alpha.
            const ex& a_v = c.rates.argument[m].velocity[j];
            ex L_a_v = 0;
            if (is_a<add>(a_v))
                for (const ex& term : a_v) L_a_v += L * term;
            else
                L_a_v = L * a_v;
            s.W[m][i] = add_measured_signal(law, c.measured, "w_" + u + "_" + v, L_a_v / (2 * c.rates.root[m]) - L * c.rates.bias[m].velocity[j],
                                            "coefficient of " + v + " in L dxi*/dt (w of Theorem 1)");
        }
    }
}

// Per coil e, phi, h, its own part of the voltage, g and w.
CoilSignals add_coil_signals(const CoilContext& c, Law& law, const std::vector<ex>& gain, size_t nz) {
    const Model& model = c.d.model;
    const size_t nc = c.d.nc;
    CoilSignals s{std::vector<ex>(nc), std::vector<ex>(nc), std::vector<ex>(nc), std::vector<ex>(nc),
                  std::vector<std::vector<ex>>(nc, std::vector<ex>(nz, ex(0))), std::vector<std::vector<ex>>(nc, std::vector<ex>(nz, ex(0))),
                  std::vector<std::vector<ex>>(nc, std::vector<ex>(nz, ex(0)))};
    for (size_t m = 0; m < nc; ++m) {
        const Coil& coil = c.d.coils[m];
        const std::string u = model.inputs[coil.input].name;
        const ex xi = model.states[coil.state].symbol;
        const ex L = coil.inductance.subs(c.measured.states);
        const ex& xi_star = c.allocation.xi_star[m];
        s.E[m] = add_measured_signal(law, c.measured, "e_" + u, xi - xi_star, "current error of `" + u + "`: xi - xi*");
        s.Phi[m] = add_measured_signal(law, c.measured, "phi_" + u, coil.alpha * (xi + xi_star + 2 * coil.bias),
                                       "f_e = sum over coils of direction * phi * e, eq. (28)");
        s.H[m] = add_measured_signal(law, c.measured, "h_" + u, c.terms.h_drive[m].subs(c.measured.states) - L * c.rates.xi_star[m].measured,
                                     "the measured part of L dxi/dt - u - L dxi*/dt (-R xi - v of Theorem 1)");
        // Named here, with the coil's other values, so that e and h need not live until the voltages.
        s.Own[m] = add_signal(law, "own_" + u, -s.H[m] + (c.terms.dissipation[m] - gain[m]) * s.E[m],
                              "the coil's own part of its voltage, -h - (c + R) e");
        add_velocity_signals(c, law, m, s);
        const std::vector<ex>& along = c.gaps.along[m];
        const size_t first = c.gaps.first[m];
        if (!along.empty())
            for (size_t i = 0; i < nz; ++i)
                if (i != first) {
                    s.G[m][i] = along[i] * s.G[m][first], s.W[m][i] = along[i] * s.W[m][first];
                    if (s.phi_multiple[m].size() == nz) s.phi_multiple[m][i] = along[i] * s.phi_multiple[m][first];
                }
        if (s.phi_multiple[m].size() == nz)
            for (size_t i = 0; i < nz; ++i) s.G[m][i] = s.phi_multiple[m][i] * s.Phi[m];
    }
    return s;
}

// sum e g at velocity i through the forces' f_e: where every coil's g is c
// phi and c = sum_k t_k direction_k for constants t (the velocity's share of
// each force), sum e g = sum_k t_k f_e_k, no product per coil.
std::optional<ex> in_force_errors(const Design& d, const CoilSignals& s, const std::vector<ex>& force_error, size_t i) {
    const size_t nf = d.nf, nz = s.G.empty() ? 0 : s.G[0].size();
    lst equations, unknowns;
    std::vector<realsymbol> share;
    for (size_t k = 0; k < nf; ++k) share.emplace_back(fmt::format("share{}", k)), unknowns.append(share.back());
    for (size_t m = 0; m < d.nc; ++m) {
        if (s.phi_multiple[m].size() != nz) return std::nullopt;
        ex combination = 0;
        for (size_t k = 0; k < nf; ++k) combination += d.coils[m].direction[k] * share[k];
        equations.append(combination == s.phi_multiple[m][i]);
    }
    ex solved;
    try {
        solved = lsolve(equations, unknowns);
    } catch (const std::exception&) {
        return std::nullopt;
    }
    if (!is_a<lst>(solved) || solved.nops() != nf) return std::nullopt;
    for (const ex& equation : equations)
        if (!vanishes((equation.lhs() - equation.rhs()).subs(solved))) return std::nullopt;
    ex sum = 0;
    for (size_t k = 0; k < nf; ++k) {
        const ex t = ex(share[k]).subs(solved);
        if (depends_on(t, unknowns)) return std::nullopt;  // a free share: the directions are dependent
        sum += t * force_error[k];
    }
    return sum;
}

// f_e per force, sum direction phi e (28), as the paper writes it: a sum
// over the coils (the pass factor_sums names the sums the forces share, a
// pair's phi e where its coils pull along one direction).
std::vector<ex> add_force_errors(const Design& d, Law& law, const CoilSignals& s) {
    std::vector<ex> force_error(d.nf, ex(0));
    for (size_t k = 0; k < d.nf; ++k) {
        ex sum = 0;
        for (size_t m = 0; m < d.nc; ++m)
            if (!d.coils[m].direction[k].is_zero()) sum += d.coils[m].direction[k] * s.Phi[m] * s.E[m];
        const std::string force = d.model.outputs[d.loops[k].force_output].name;
        force_error[k] = add_signal(law, d.nf == 1 ? "f_e" : "f_e_" + force, sum, "`" + force + "` of f_e = sum direction phi e, eq. (28)");
    }
    return force_error;
}

// q_a and q_b at the velocities (where the coils' own terms enter): the law
// needs q_a there only; elsewhere q_a = 2 P B_c f_e, and its part of
// 2 B_c' P q_a is 4 (P B_c)' (P B_c) f_e over those rows.
struct QSums {
    std::vector<ex> qa, qb, coil_part;  // per zeta entry; coil_part: sum e g, 0 where no coil term enters
};

QSums add_q_sums(const Design& d, Law& law, const CoilSignals& s, const std::vector<ex>& force_error, const PBcMatrix& PBc) {
    const size_t nf = d.nf, nc = d.nc, nr = d.nr, nz = PBc.size();
    QSums q{std::vector<ex>(nz, ex(0)), std::vector<ex>(nz, ex(0)), std::vector<ex>(nz, ex(0))};
    for (size_t i = 0; i < nz; ++i) {
        ex a = 0, b = 0;
        for (size_t m = 0; m < nc; ++m) {
            q.coil_part[i] += s.E[m] * s.G[m][i];
            b -= s.E[m] * s.W[m][i];
        }
        if (q.coil_part[i].is_zero()) continue;
        const std::optional<ex> through = in_force_errors(d, s, force_error, i);
        if (through) q.coil_part[i] = *through;
        for (size_t k = 0; k < nf; ++k)
            if (PBc[i][k] != 0) a += 2 * exact_decimal(PBc[i][k]) * force_error[k];
        const std::string at = i < nr ? d.model.states[d.rotor[i]].name : law.states[i - nr].name;
        q.qa[i] = add_signal(law, "qa_" + at, a + q.coil_part[i], "component " + at + " of q_a = 2 P B_c f_e + sum e g");
        // A combination of the f_e: the law reads it as one, so that its
        // numbers merge with those of bpq and the voltages (a diagnostic name).
        if (through) q.qa[i] = a + q.coil_part[i];
        if (!b.is_zero()) q.qb[i] = add_signal(law, "qb_" + at, b, "component " + at + " of q_b = -sum e w");
    }
    return q;
}

// 2 B_c' P q_a per force: what q_a' 2 P B_c direction phi is per unit phi direction.
std::vector<ex> add_force_shares(const Design& d, Law& law, const QSums& q, const std::vector<ex>& force_error, const PBcMatrix& PBc) {
    const size_t nf = d.nf, nz = PBc.size();
    std::vector<ex> force_share(nf, ex(0));
    bool in_force_errors_only = true;  // q_a read as combinations of the f_e: so is 2 B_c' P q_a
    for (size_t i = 0; i < nz; ++i) in_force_errors_only = in_force_errors_only && !is_a<symbol>(q.qa[i]);
    for (size_t k = 0; k < nf; ++k) {
        ex sum = 0;
        for (size_t j = 0; j < nf; ++j) {
            numeric product = 0;  // 4 (P B_c)' (P B_c) over the rows without coil terms, exact in the rounded entries
            for (size_t i = 0; i < nz; ++i)
                if (q.coil_part[i].is_zero()) product += 4 * exact_decimal(PBc[i][k]) * exact_decimal(PBc[i][j]);
            if (!product.is_zero()) sum += product * force_error[j];
        }
        for (size_t i = 0; i < nz; ++i)
            if (PBc[i][k] != 0 && !q.coil_part[i].is_zero()) sum += 2 * exact_decimal(PBc[i][k]) * q.qa[i];
        const std::string force = d.model.outputs[d.loops[k].force_output].name;
        force_share[k] = add_signal(law, nf == 1 ? "bpq" : "bpq_" + force, sum, "`" + force + "` of 2 B_c' P q_a");
        if (in_force_errors_only) force_share[k] = sum;
    }
    return force_share;
}

// The voltages: the coil's own part, its phi times its direction of
// 2 B_c' P q_a and its g' q_a, and w' (q_a/2 + q_b/4), the sum per velocity
// named, the same for every coil.
std::vector<ex> assemble_voltages(const Design& d, Law& law, const CoilSignals& s, const GapCombinations& gaps, const QSums& q,
                                  const std::vector<ex>& force_share) {
    const size_t nf = d.nf, nc = d.nc, nr = d.nr, nz = q.qa.size();
    std::vector<ex> q_w(nz, ex(0));
    for (size_t i = 0; i < nz; ++i)
        if (!q.qb[i].is_zero()) {
            const std::string at = i < nr ? d.model.states[d.rotor[i]].name : law.states[i - nr].name;
            q_w[i] = add_signal(law, "qw_" + at, q.qa[i] / 2 + q.qb[i] / 4, "q_a/2 + q_b/4 at " + at + ": what each coil's w multiplies");
        }
    std::vector<ex> u(nc);
    for (size_t m = 0; m < nc; ++m) {
        ex through_forces = 0;
        for (size_t k = 0; k < nf; ++k)
            if (!d.coils[m].direction[k].is_zero()) through_forces += d.coils[m].direction[k] * force_share[k];
        // c' q_a and c' q_w where the coil has a combination: the same for the coils that share it.
        const std::vector<ex>& along = gaps.along[m];
        const size_t first = gaps.first[m];
        const ex w_part = along.empty() ? dot(s.W[m], q_w) : s.W[m][first] * dot(along, q_w);
        if (s.phi_multiple[m].size() == nz) {  // g = c phi: one product with phi
            u[m] = s.Own[m] - s.Phi[m] * (through_forces + dot(s.phi_multiple[m], q.qa)) / 4 + w_part;
        } else {
            const ex g_part = along.empty() ? dot(s.G[m], q.qa) : s.G[m][first] * dot(along, q.qa);
            u[m] = s.Own[m] - (s.Phi[m] * through_forces + g_part) / 4 + w_part;
        }
    }
    return u;
}

}  // namespace

std::vector<ex> firmware_voltages(const Design& d, Law& law, const Measured& measured, const LinearLoops& linear,
                                  const AllocationSignals& allocation, const CoilTerms& terms, const std::vector<ex>& gain,
                                  const PBcMatrix& PBc) {
    const size_t nz = linear.zeta.size();
    const ClosedLoopRates known = law_rates(d, law, measured, linear, allocation);
    const DesiredCurrentRates rates = desired_current_rates(d, measured, known, allocation);
    const GapCombinations gaps = gap_combinations(d, terms, nz);
    const CoilSignals s = add_coil_signals(CoilContext{d, measured, terms, known, rates, allocation, gaps}, law, gain, nz);
    const std::vector<ex> force_error = add_force_errors(d, law, s);
    const QSums q = add_q_sums(d, law, s, force_error, PBc);
    return assemble_voltages(d, law, s, gaps, q, add_force_shares(d, law, q, force_error, PBc));
}

}  // namespace ctrlgen::voltage_backstepping
