#include "analysis/dynamic_extension.hpp"

#include "analysis/decoupling.hpp"
#include "analysis/relative_degree.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/zero_test.hpp"

#include <fmt/format.h>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// Which derivative of which spec input each input of the current model is.
struct InputChain {
    std::string base;  // the spec's input (or its compressed form)
    int order = 0;     // w_<base> is d^order base / dt^order
};

// Greedy choice in order: the indices whose rows (columns) raise the generic rank.
std::vector<size_t> independent_rows(const std::vector<std::vector<ex>>& rows, size_t columns) {
    std::vector<size_t> chosen;
    std::vector<std::vector<ex>> kept;
    for (size_t i = 0; i < rows.size(); ++i) {
        kept.push_back(rows[i]);
        if (generic_rank(kept, columns) == kept.size()) chosen.push_back(i);
        else kept.pop_back();
    }
    return chosen;
}

// "v", "dv/dt", "d^2 v/dt^2".
std::string derivative_name(const std::string& base, int order) {
    if (order == 0) return base;
    if (order == 1) return "d" + base + "/dt";
    return fmt::format("d^{} {}/dt^{}", order, base, order);
}

std::string names_text(const std::vector<std::string>& names) {
    std::string s;
    for (const std::string& n : names) s += (s.empty() ? "" : ", ") + n;
    return s;
}

// The model's f and g from its full rates (control-affine by construction:
// every substitution the algorithm makes is affine in the inputs).
void split_rates(Model& m) {
    const unsigned n = static_cast<unsigned>(m.states.size()), inputs = static_cast<unsigned>(m.inputs.size());
    lst zero;
    for (const Variable& u : m.inputs) zero.append(u.symbol == 0);
    for (const Variable& d : m.disturbances) zero.append(d.symbol == 0);
    m.rate = matrix(n, 1);
    m.f = matrix(n, 1);
    m.g = matrix(n, inputs);
    for (unsigned i = 0; i < n; ++i) {
        m.rate(i, 0) = m.states[i].rate;
        m.f(i, 0) = m.states[i].rate.subs(zero);
        for (unsigned j = 0; j < inputs; ++j)
            m.g(i, j) = derivative(m.states[i].rate, ex_to<symbol>(m.inputs[j].symbol)).subs(zero);
    }
}

// A's independent rows (outputs) and pivot columns (inputs), each chosen
// greedily in order, and the other columns.
struct Split {
    std::vector<size_t> rows, pivots, free;
    std::vector<bool> independent;  // per row
};

Split split_of(const matrix& A) {
    const size_t outputs = A.rows(), inputs = A.cols();
    std::vector<std::vector<ex>> rows(outputs, std::vector<ex>(inputs)), columns(inputs, std::vector<ex>(outputs));
    for (unsigned i = 0; i < outputs; ++i)
        for (unsigned j = 0; j < inputs; ++j) rows[i][j] = columns[j][i] = A(i, j);
    Split split{independent_rows(rows, inputs), independent_rows(columns, outputs), {}, std::vector<bool>(outputs, false)};
    for (size_t i : split.rows) split.independent[i] = true;
    for (size_t j = 0, k = 0; j < inputs; ++j) {
        if (k < split.pivots.size() && split.pivots[k] == j) ++k;
        else split.free.push_back(j);
    }
    return split;
}

// The column compression A beta = [A_P 0]: A_F = A_P C on the independent
// rows (and so on all of them), C = adj(A_IP) A_IF / det A_IP by cofactors.
// Per pivot p, the share of the free inputs u_p gives up: (C u_free)_p.
std::vector<ex> corrections(const matrix& A, const Split& split, const std::vector<Variable>& inputs) {
    const unsigned rho = static_cast<unsigned>(split.pivots.size()), free = static_cast<unsigned>(split.free.size());
    matrix AIP(rho, rho), AIF(rho, free);
    for (unsigned r = 0; r < rho; ++r) {
        const unsigned row = static_cast<unsigned>(split.rows[r]);
        for (unsigned c = 0; c < rho; ++c) AIP(r, c) = A(row, static_cast<unsigned>(split.pivots[c]));
        for (unsigned c = 0; c < free; ++c) AIF(r, c) = A(row, static_cast<unsigned>(split.free[c]));
    }
    const ex det = cofactor_determinant(AIP);
    const matrix C = adjugate(AIP).mul(AIF);
    std::vector<ex> out(rho, 0);
    for (unsigned r = 0; r < rho; ++r)
        for (unsigned c = 0; c < free; ++c) {
            const ex entry = simplify_nonsmooth(C(r, c) / det);
            if (!vanishes(entry)) out[r] += entry * inputs[split.free[c]].symbol;
        }
    return out;
}

// The integrator that delays input p of the current model (the chain's next
// derivative): its state, appended, and the new input w that drives it.
// `plain`: the state holds the spec's input itself, so the spec's
// [operating_point] value of it is where the equilibrium search starts.
Variable add_integrator(DynamicExtension& e, size_t p, const InputChain& chain, bool plain) {
    Model& m = e.model;
    const Variable& old = m.inputs[p];
    State xi;
    xi.name = chain.order == 0 ? "xi_" + chain.base : fmt::format("xi_{}_{}", chain.base, chain.order);
    xi.symbol = realsymbol(xi.name);
    xi.unit = old.unit;
    xi.doc = (chain.order == 0 ? "the input " : "") + derivative_name(chain.base, chain.order) +
             ", held by the dynamic extension's integrator";
    xi.where = xi.rate_where = old.where;
    Variable w;
    w.name = "w_" + chain.base;
    w.symbol = realsymbol(w.name);
    w.doc = derivative_name(chain.base, chain.order + 1) + ": the input of the dynamic extension's integrators";
    w.where = old.where;
    xi.rate = w.symbol;
    e.states.push_back({xi.name, xi.symbol, chain.base, chain.order});
    OperatingPoint& op = m.operating_point;
    for (size_t k = 0; k < op.inputs.size(); ++k)
        if (op.inputs[k].first == p) {
            if (plain) op.states.push_back({m.states.size(), op.inputs[k].second});
            op.inputs.erase(op.inputs.begin() + static_cast<long>(k));
            break;
        }
    m.states.push_back(xi);
    return w;
}

// One step on the current model: the compressed inputs that reach a
// dependent row of A delayed through an integrator each, the others
// compressed where they must be. `chains` follows the inputs.
void extend_once(DynamicExtension& e, std::vector<InputChain>& chains, const matrix& A, ExtensionStep& step) {
    Model& m = e.model;
    const Split split = split_of(A);
    for (size_t i = 0; i < A.rows(); ++i)
        (split.independent[i] ? step.independent_outputs : step.dependent_outputs).push_back(e.output_names[i]);
    const std::vector<ex> correction = corrections(A, split, m.inputs);
    lst substitution;
    std::vector<Variable> new_inputs = m.inputs;
    std::vector<InputChain> new_chains = chains;
    for (size_t r = 0; r < split.pivots.size(); ++r) {
        const size_t p = split.pivots[r];
        bool delay = false;
        for (size_t i = 0; i < A.rows(); ++i)
            delay = delay || (!split.independent[i] && !vanishes(A(static_cast<unsigned>(i), static_cast<unsigned>(p))));
        const Variable old = m.inputs[p];
        const InputChain chain = chains[p];
        ex compressed = old.symbol;
        if (delay) {
            new_inputs[p] = add_integrator(e, p, chain, chain.order == 0 && correction[r].is_zero());
            compressed = m.states.back().symbol;
            new_chains[p] = {chain.base, chain.order + 1};
            step.delayed.push_back(derivative_name(chain.base, chain.order));
        } else if (!correction[r].is_zero()) {
            Variable bar = old;
            bar.name = old.name + "_bar";
            bar.symbol = realsymbol(bar.name);
            bar.doc = "the compressed input " + old.name + " + (" + old.name + "'s share of the free inputs)";
            compressed = bar.symbol;
            new_inputs[p] = bar;
            new_chains[p] = {bar.name, 0};
        }
        if (!correction[r].is_zero()) step.compression.push_back({derivative_name(chain.base, chain.order), compressed - correction[r]});
        substitution.append(old.symbol == compressed - correction[r]);
    }
    for (State& s : m.states) s.rate = s.rate.subs(substitution);
    for (ex& u : e.spec_inputs) u = u.subs(substitution);
    m.inputs = std::move(new_inputs);
    chains = std::move(new_chains);
    split_rates(m);
}

}  // namespace

DynamicExtension dynamic_extension(const Model& model, const std::vector<size_t>& chosen) {
    std::vector<std::string> names;
    std::vector<ex> outputs;
    for (size_t i : chosen) {
        names.push_back(model.outputs[i].name);
        outputs.push_back(model.outputs[i].expr);
    }
    DynamicExtension e = dynamic_extension(model, names, outputs);
    for (size_t k = 0; k < chosen.size(); ++k) e.model.outputs[k] = model.outputs[chosen[k]];  // with their units and lines
    return e;
}

DynamicExtension dynamic_extension(const Model& model, const std::vector<std::string>& names, const std::vector<ex>& outputs) {
    DynamicExtension e;
    e.model = model;
    e.model.mass_matrix_blocks.clear();
    e.model.controllers.clear();
    e.model.outputs.clear();
    for (size_t i = 0; i < outputs.size(); ++i) {
        Output y;
        y.name = names[i];
        y.expr = outputs[i];
        e.model.outputs.push_back(y);
        e.output_names.push_back(names[i]);
    }
    for (const Variable& u : model.inputs) e.spec_inputs.push_back(u.symbol);
    std::vector<InputChain> chains;
    for (const Variable& u : model.inputs) chains.push_back({u.name, 0});
    const size_t m = outputs.size(), n = model.states.size();
    if (m != model.inputs.size()) {
        e.diagnostic = fmt::format("a dynamic extension needs as many outputs as inputs ({} outputs, {} inputs)", m, model.inputs.size());
        return e;
    }
    for (size_t k = 0;; ++k) {
        std::vector<int> degrees;
        const lst x = e.model.state_symbols();
        matrix A(static_cast<unsigned>(m), static_cast<unsigned>(m));
        for (unsigned i = 0; i < m; ++i) {
            const OutputDegree d = relative_degree(e.model.outputs[i].expr, e.model.f, e.model.g, x);
            if (!d.relative_degree) {
                e.diagnostic = "output `" + e.output_names[i] + "` " +
                               (k == 0 ? std::string("has no relative degree: ") + d.diagnostic
                                       : fmt::format("has no relative degree after {} extension step(s): ", k) + d.diagnostic);
                return e;
            }
            degrees.push_back(*d.relative_degree);
            for (unsigned j = 0; j < m; ++j) A(i, j) = d.lg_lf[j];
        }
        const size_t rank = generic_rank(A);
        if (rank == m) {
            e.regular = true;
            e.relative_degrees = degrees;
            return e;
        }
        if (k == n) {
            e.diagnostic = fmt::format("after {} steps (the state dimension) the decoupling matrix still has rank {} < {}: "
                                       "no dynamic extension of this algorithm makes it regular",
                                       n, rank, m);
            return e;
        }
        ExtensionStep step;
        step.relative_degrees = degrees;
        step.rank = rank;
        extend_once(e, chains, A, step);
        e.steps.push_back(std::move(step));
    }
}

bool flat_after_extension(const DynamicExtension& e) {
    int sum = 0;
    for (int r : e.relative_degrees) sum += r;
    return e.regular && static_cast<size_t>(sum) == e.model.states.size();
}

std::string extension_summary(const DynamicExtension& e) {
    if (!e.regular) return e.diagnostic;
    std::vector<std::string> chains, states;
    for (const ExtensionState& s : e.states) states.push_back(s.name);
    // Integrators per input, in the order the inputs were first delayed.
    std::vector<std::pair<std::string, int>> per_input;
    for (const ExtensionState& s : e.states) {
        size_t k = 0;
        while (k < per_input.size() && per_input[k].first != s.input) ++k;
        if (k == per_input.size()) per_input.push_back({s.input, 0});
        ++per_input[k].second;
    }
    for (const auto& [input, integrators] : per_input)
        chains.push_back(fmt::format("{} through {} integrator{}", input, integrators, integrators == 1 ? "" : "s"));
    std::string degrees;
    for (int r : e.relative_degrees) degrees += (degrees.empty() ? "" : ", ") + std::to_string(r);
    if (e.states.empty()) return "the decoupling matrix is regular without an extension (relative degrees " + degrees + ")";
    const std::string flat = flat_after_extension(e)
                                 ? fmt::format(", sum {} = {} states + {}: no zero dynamics, these are flat outputs (with the prolongation)",
                                               e.model.states.size(), e.model.states.size() - e.states.size(), e.states.size())
                                 : std::string();
    return "delaying " + names_text(chains) + " (extension state" + (states.size() == 1 ? " " : "s ") + names_text(states) +
           ") makes the decoupling matrix regular: relative degrees " + degrees + flat;
}

}  // namespace ctrlgen
