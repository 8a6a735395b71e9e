// The control-affine split: each rate (and each mass-matrix block's forces) as
// f(x) + g(x) u, or a SpecError saying how it is not affine in the inputs.
#include "spec/spec_reader.hpp"

#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/definition.hpp"
#include "symbolic/symmetric_solve.hpp"
#include "symbolic/zero_test.hpp"

#include <algorithm>
#include <map>

namespace ctrlgen {

using namespace GiNaC;

namespace spec_reading {

SpecReader::AffineParts SpecReader::affine_parts(const ex& e, const std::string& quantity, const Location& where, const std::string& owner) const {
    // An affine e is a polynomial in each input; one that is not (1/u,
    // log(u), sign(u)) is rejected before u = 0 is substituted, which
    // could divide by zero.
    for (const Variable& u : model_.inputs)
        if (!e.is_polynomial(u.symbol))
            throw SpecError(where, owner + ": not affine in the inputs: " + quantity + " depends on the input `" + u.name +
                                       "` through `" + to_text(non_polynomial_part(e, u.symbol)) +
                                       "`, not as a polynomial (ctrlgen needs rate = f(x) + g(x) u)");
    lst no_input;
    for (const Variable& u : model_.inputs) no_input.append(u.symbol == 0);
    const lst inputs = model_.input_symbols();
    AffineParts parts{at_no_disturbance(e, quantity, where, owner), {}};
    // What e = e|u=0 + sum g_j u_j leaves over; derivative() says
    // d sign(u)/du = 0, so a sign(u) term passes the test on g and only
    // shows up here.
    ex residual = e - e.subs(no_input);
    for (const Variable& u : model_.inputs) {
        const ex gain = simplify(derivative(e, ex_to<symbol>(u.symbol)));
        if (depends_on(gain, inputs))
            throw SpecError(where, owner + ": not affine in the inputs: d(" + quantity + ")/d" + u.name +
                                       " still depends on the inputs (ctrlgen needs rate = f(x) + g(x) u)");
        residual -= gain * u.symbol;
        parts.gains.push_back(at_no_disturbance(gain, "d(" + quantity + ")/d" + u.name, where, owner));
    }
    if (!vanishes(residual))
        throw SpecError(where, owner + ": not affine in the inputs: " + quantity + " - " + quantity + "(u=0) - g u = " +
                                   to_text(simplify(residual)) + " still depends on the inputs (ctrlgen needs rate = f(x) + g(x) u)");
    return parts;
}

// The smallest part of e, not polynomial in u, whose operands are.
ex SpecReader::non_polynomial_part(const ex& e, const ex& u) {
    for (size_t i = 0; i < e.nops(); ++i)
        if (!e.op(i).is_polynomial(u)) return non_polynomial_part(e.op(i), u);
    return e;
}

// e with the inputs and disturbances at zero (f and g are the rate
// without them), in one substitution; or a SpecError naming the first
// disturbance e is undefined without (x1/fe, log(fe)). e is affine in
// the inputs, so they are not the reason.
ex SpecReader::at_no_disturbance(const ex& e, const std::string& quantity, const Location& where, const std::string& owner) const {
    lst zero;
    for (const Variable& u : model_.inputs) zero.append(u.symbol == 0);
    for (const Variable& d : model_.disturbances) zero.append(d.symbol == 0);
    try {
        return e.subs(zero);
    } catch (const std::exception& error) {
        for (const Variable& d : model_.disturbances) {
            try {
                (void)e.subs(d.symbol == 0);
            } catch (const std::exception&) {
                throw SpecError(where, owner + ": " + quantity + " is undefined with the disturbance `" + d.name +
                                           "` at 0 (" + ginac_reason(error) +
                                           "): the drift f and the input matrix g are the rate without disturbances");
            }
        }
        throw SpecError(where, owner + ": " + quantity + " is undefined without inputs and disturbances (" +
                                   ginac_reason(error) + ")");
    }
}

void SpecReader::split_affine() {
    const size_t n = model_.states.size(), m = model_.inputs.size();
    model_.f = matrix(static_cast<unsigned>(n), 1);
    model_.g = matrix(static_cast<unsigned>(n), static_cast<unsigned>(m == 0 ? 1 : m));
    if (m == 0) model_.g = matrix(static_cast<unsigned>(n), 0);
    model_.rate = matrix(static_cast<unsigned>(n), 1);
    for (size_t i = 0; i < n; ++i) {
        if (block_of_state(i)) continue;
        const State& s = model_.states[i];
        const AffineParts parts = affine_parts(s.rate, "rate", s.rate_where, "key `rate` of [[state]] `" + s.name + "`");
        model_.rate(static_cast<unsigned>(i), 0) = s.rate;
        model_.f(static_cast<unsigned>(i), 0) = parts.drift;
        for (size_t j = 0; j < m; ++j) model_.g(static_cast<unsigned>(i), static_cast<unsigned>(j)) = parts.gains[j];
    }
    for (MassMatrixBlock& block : model_.mass_matrix_blocks) split_block(block);
}

// M d/dt(w) = F(x, u, d) = F0(x) + B(x) u + (disturbance terms): the rates
// of w are M^-1 F, f's entries M^-1 F0, g's columns M^-1 B_j, each a solve
// with the one factorisation of M, its results named.
void SpecReader::split_block(MassMatrixBlock& block) {
    std::vector<std::string> created;
    auto unique = [&](const std::string& wanted) {
        std::string name = wanted;
        while (declared_.count(name) || std::find(created.begin(), created.end(), name) != created.end()) name += "_";
        created.push_back(name);
        return name;
    };
    const size_t k = block.states.size(), m = model_.inputs.size();
    const SymmetricFactors factors(block.M, block.matrix_name.empty() ? "M" : block.matrix_name, unique);
    std::vector<ex> F, F0;
    std::vector<std::vector<ex>> B(m, std::vector<ex>(k));
    for (size_t i = 0; i < k; ++i) {
        const State& s = model_.states[block.states[i]];
        const ex force = block.forces(static_cast<unsigned>(i), 0);
        const AffineParts parts = affine_parts(force, "force", s.rate_where, "key `forces` of the [[mass_matrix]] at " + block.where.str() +
                                                                        ", the force on `" + s.name + "`");
        for (size_t j = 0; j < m; ++j) B[j][i] = parts.gains[j];
        F.push_back(force);
        F0.push_back(parts.drift);
    }
    block.drift_forces = matrix(static_cast<unsigned>(k), 1);
    block.input_matrix = matrix(static_cast<unsigned>(k), static_cast<unsigned>(m));
    for (size_t i = 0; i < k; ++i) {
        block.drift_forces(static_cast<unsigned>(i), 0) = F0[i];
        for (size_t j = 0; j < m; ++j) block.input_matrix(static_cast<unsigned>(i), static_cast<unsigned>(j)) = B[j][i];
    }
    auto names = [&](const std::string& prefix, const std::string& suffix) {
        std::vector<std::string> out;
        for (size_t i : block.states) out.push_back(unique(prefix + model_.states[i].name + suffix));
        return out;
    };
    const std::vector<ex> rate = factors.solve(F, names("rate_", ""));
    const std::vector<ex> drift = factors.solve(F0, names("drift_", ""));
    std::vector<ex> all(rate.begin(), rate.end());
    all.insert(all.end(), drift.begin(), drift.end());
    for (size_t i = 0; i < k; ++i) {
        const unsigned row = static_cast<unsigned>(block.states[i]);
        model_.states[row].rate = rate[i];
        model_.rate(row, 0) = rate[i];
        model_.f(row, 0) = drift[i];
    }
    for (size_t j = 0; j < m; ++j) {
        if (std::all_of(B[j].begin(), B[j].end(), [](const ex& e) { return e.is_zero(); })) continue;
        std::vector<std::string> column_names;
        for (size_t i : block.states) column_names.push_back(unique("g_" + model_.states[i].name + "_" + model_.inputs[j].name));
        const std::vector<ex> column = factors.solve(B[j], column_names);
        for (size_t i = 0; i < k; ++i) model_.g(static_cast<unsigned>(block.states[i]), static_cast<unsigned>(j)) = column[i];
        all.insert(all.end(), column.begin(), column.end());
    }
    // The intermediates, in the order they were made (names are unique).
    std::vector<ex> made = definitions_in(all);
    std::map<std::string, size_t> order;
    for (size_t i = 0; i < created.size(); ++i) order[created[i]] = i;
    std::vector<std::pair<size_t, ex>> ordered;
    for (const ex& d : made) {
        const auto it = order.find(ex_to<definition>(d).name());
        if (it != order.end()) ordered.push_back({it->second, d});
    }
    std::sort(ordered.begin(), ordered.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [index, d] : ordered) model_.intermediates.push_back({ex_to<definition>(d).name(), d, block.where});
}

}  // namespace spec_reading

}  // namespace ctrlgen
