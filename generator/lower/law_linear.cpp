// A dynamic law's controller_rates(), prepare() and step() (lower/law_parts.hpp).
#include "lower/law_parts.hpp"

#include "lower/law_body.hpp"
#include "lower/support.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/connected_groups.hpp"
#include "symbolic/zero_test.hpp"

#include <fmt/format.h>

#include <set>

namespace ctrlgen::lower {

using namespace GiNaC;

namespace {

// The blocks of linear.A and linear.B, as LinearBlock says.
std::vector<LinearBlock> linear_blocks(const LinearStates& linear) {
    const size_t n = linear.A.size(), m = linear.inputs.size();
    std::vector<LinearBlock> blocks;
    for (std::vector<size_t>& states : connected_groups(n, [&](size_t i, size_t j) { return !linear.A[i][j].is_zero(); })) {
        blocks.emplace_back();
        blocks.back().states = std::move(states);
    }
    for (size_t b = 0; b < blocks.size(); ++b) {
        LinearBlock& block = blocks[b];
        const size_t size = block.states.size();
        for (size_t k = 0; k < m; ++k) {
            bool reads = false;
            for (size_t i : block.states) reads = reads || !linear.B[i][k].is_zero();
            if (reads) block.inputs.push_back(k);
        }
        for (size_t i : block.states) {
            block.A.emplace_back();
            for (size_t j : block.states) block.A.back().push_back(linear.A[i][j]);
            block.B.emplace_back();
            for (size_t k : block.inputs) block.B.back().push_back(linear.B[i][k]);
        }
        // reach[i][j]: z_j reaches z_i (a path j -> i in A's graph, or i = j).
        std::vector<std::vector<bool>> reach(size, std::vector<bool>(size, false));
        for (size_t i = 0; i < size; ++i)
            for (size_t j = 0; j < size; ++j) reach[i][j] = i == j || !block.A[i][j].is_zero();
        for (size_t l = 0; l < size; ++l)
            for (size_t i = 0; i < size; ++i)
                for (size_t j = 0; j < size; ++j) reach[i][j] = reach[i][j] || (reach[i][l] && reach[l][j]);
        block.Ad_nonzero = reach;
        block.Bd_nonzero.assign(size, std::vector<bool>(block.inputs.size(), false));
        for (size_t i = 0; i < size; ++i)
            for (size_t k = 0; k < block.inputs.size(); ++k)
                for (size_t l = 0; l < size; ++l)
                    if (reach[i][l] && !block.B[l][k].is_zero()) block.Bd_nonzero[i][k] = true;
        for (size_t e = 0; e < b && block.same_as < 0; ++e) {
            const LinearBlock& earlier = blocks[e];
            if (earlier.A.size() != size || earlier.inputs.size() != block.inputs.size()) continue;
            bool same = true;
            for (size_t i = 0; i < size; ++i) {
                for (size_t j = 0; j < size; ++j) same = same && earlier.A[i][j].is_equal(block.A[i][j]);
                for (size_t k = 0; k < block.inputs.size(); ++k) same = same && earlier.B[i][k].is_equal(block.B[i][k]);
            }
            if (same) block.same_as = static_cast<int>(e);
        }
    }
    // One Ad, Bd per distinct block, numbered when there are several.
    size_t distinct = 0;
    for (const LinearBlock& block : blocks) distinct += block.same_as < 0 ? 1 : 0;
    size_t number = 0;
    for (LinearBlock& block : blocks) {
        if (block.same_as >= 0) {
            block.Ad = blocks[static_cast<size_t>(block.same_as)].Ad;
            block.Bd = blocks[static_cast<size_t>(block.same_as)].Bd;
            continue;
        }
        const std::string suffix = distinct > 1 ? std::to_string(number++) : "";
        block.Ad = "hold_Ad" + suffix;
        block.Bd = block.inputs.empty() ? "" : "hold_Bd" + suffix;
    }
    return blocks;
}

}  // namespace

std::optional<LinearStates> linear_states(const Law& law, const lst& signals, const std::string& measured) {
    std::map<std::string, std::string> input_text;  // name -> C++ text, for measurements and outputs
    std::vector<std::string> order;
    for (size_t i = 0; i < law.measurements.size(); ++i) {
        input_text[law.measurements[i].name] = fmt::format("{}[{}]", measured, i);
        order.push_back(law.measurements[i].name);
    }
    for (size_t j = 0; j < law.plant_input_symbols.size(); ++j) {
        input_text[law.plant_input_symbols[j].get_name()] = fmt::format("out.u[{}]", j);
        order.push_back(law.plant_input_symbols[j].get_name());
    }
    // A tracking law's reference is held over the step as its measurements are (the caller passes
    // both at the start of the period): an input w like them.
    for (const Reference& ref : law.references)
        for (size_t k = 0; k < ref.derivatives.size(); ++k) {
            input_text[ref.derivatives[k].get_name()] = fmt::format("r.{}[{}]", ref.output, k);
            order.push_back(ref.derivatives[k].get_name());
        }
    // A held signal (an extension's input w) is an input of the step too.
    for (const Signal& sig : law.signals)
        if (sig.held) {
            input_text[sig.name] = "out." + sig.name;
            order.push_back(sig.name);
        }
    std::map<std::string, size_t> state_index;
    for (size_t i = 0; i < law.states.size(); ++i) state_index[law.states[i].name] = i;
    const size_t n = law.states.size();
    LinearStates linear;
    linear.A.assign(n, std::vector<numeric>(n, 0));
    std::map<std::string, std::vector<numeric>> columns;  // by input name
    for (size_t i = 0; i < n; ++i) {
        const ex rate = law.states[i].derivative.subs(signals);
        lst zero;
        for (const ex& x : symbols_of(rate)) {
            const std::string name = ex_to<symbol>(x).get_name();
            const bool state = state_index.count(name) > 0;
            if (!state && !input_text.count(name)) return std::nullopt;  // a parameter or gain: not a number
            const ex coefficient = derivative(rate, ex_to<symbol>(x)).evalf();
            if (!is_a<numeric>(coefficient) || !ex_to<numeric>(coefficient).is_real()) return std::nullopt;
            if (state) linear.A[i][state_index[name]] = ex_to<numeric>(coefficient);
            else columns.try_emplace(name, std::vector<numeric>(n, 0)).first->second[i] = ex_to<numeric>(coefficient);
            zero.append(x == 0);
        }
        const ex offset = rate.subs(zero).evalf();
        if (!is_a<numeric>(offset) || !ex_to<numeric>(offset).is_zero()) return std::nullopt;
    }
    linear.B.assign(n, {});
    for (const std::string& name : order) {
        const auto it = columns.find(name);
        if (it == columns.end()) continue;
        linear.inputs.push_back(input_text[name]);
        for (size_t i = 0; i < n; ++i) linear.B[i].push_back(it->second[i]);
    }
    if (linear.inputs.empty()) return std::nullopt;
    linear.blocks = linear_blocks(linear);
    return linear;
}

// How step() advances a law's nonlinear states with y and u held over the
// step h, in one straight line of arithmetic (no rate function called twice,
// no vectors copied):
//  - a state whose rate is -a z + r, with a of the parameters only and r free
//    of the controller's states (a filter of the held inputs; an integrator
//    for a = 0), by Heun's method in closed form: for such a rate the two
//    stages give z+ = z + h (1 - a h / 2) z', the same numbers for one
//    evaluation of z';
//  - the others, in the law's order, by the midpoint rule: z+ = z + h f(mid),
//    the linear states at the mean of their ends, the states before at the
//    mean of theirs, the state itself and those after at the start. That is
//    second order when no rate depends (almost everywhere) on its own state
//    or on a later one: the adaptive estimates, whose own value enters only
//    their projection's side(). Where that fails, none of this applies
//    (std::nullopt) and step() takes a step of Heun's method.
std::optional<StepPlan> step_plan(const Law& law, const lst& signals) {
    const size_t n = law.states.size();
    // What varies from call to call or within a step: the states, the measurements, the inputs, the references.
    std::set<std::string> varying;
    for (const ControllerState& z : law.states) varying.insert(z.name);
    for (const Variable& v : law.measurements) varying.insert(v.name);
    for (const realsymbol& u : law.plant_input_symbols) varying.insert(u.get_name());
    for (const Signal& sig : law.signals)
        if (sig.held) varying.insert(sig.name);
    for (const Reference& r : law.references)
        for (const realsymbol& d : r.derivatives) varying.insert(d.get_name());
    auto parameters_only = [&](const ex& e) {
        for (const ex& x : symbols_of(e))
            if (varying.count(ex_to<symbol>(x).get_name())) return false;
        return true;
    };
    StepPlan plan;
    plan.linear.assign(n, false);
    plan.rate_of.assign(n, ex(0));
    std::vector<ex> f;
    for (const ControllerState& z : law.states) f.push_back(z.derivative.subs(signals));
    std::vector<size_t> rest;
    for (size_t i = 0; i < n; ++i) {
        bool linear = true;
        for (size_t l = 0; l < n && linear; ++l)
            if (l != i) linear = vanishes(derivative(f[i], ex_to<symbol>(law.states[l].symbol)));
        const ex a = -derivative(f[i], ex_to<symbol>(law.states[i].symbol));
        linear = linear && parameters_only(a);
        if (!linear) {
            rest.push_back(i);
            continue;
        }
        plan.linear[i] = true;
        plan.rate_of[i] = vanishes(a) ? ex(0) : a;
    }
    // The midpoint rule's condition: no rate of the rest depends on its own state or a later one.
    for (size_t j = 0; j < rest.size(); ++j)
        for (size_t l = j; l < rest.size(); ++l)
            if (!vanishes(derivative(f[rest[j]], ex_to<symbol>(law.states[rest[l]].symbol)))) return std::nullopt;
    return plan;
}

// The names of a block's states, and where its inputs are read: "a, b" and "y[0], y[1]".
std::string block_states(const Law& law, const LinearBlock& block) {
    std::string s;
    for (size_t i : block.states) s += (s.empty() ? "" : ", ") + law.states[i].name;
    return s;
}

std::string block_inputs(const LinearStates& linear, const LinearBlock& block) {
    std::string s;
    for (size_t k : block.inputs) s += (s.empty() ? "" : ", ") + linear.inputs[k];
    return s;
}

std::vector<Field> linear_memory(const Law& law, const LinearStates& linear, ExprPool& pool) {
    const bool several = linear.blocks.size() > 1;
    Field step{"hold_step", Type::scalar(), pool.number(0), "", false, {}};
    step.comment_above = {"The exact discretisation step() advances the states with, for the step hold_step"};
    step.comment_above.push_back(several ? "(0: not yet computed; step() computes it when dt differs): Ad and Bd of the blocks of states"
                                         : "(0: not yet computed; step() computes it when dt differs).");
    if (several) step.comment_above.push_back("that advance independently, one pair for the blocks with the same A and B.");
    std::vector<Field> fields{step};
    for (const LinearBlock& block : linear.blocks) {
        if (block.same_as >= 0) continue;
        std::string states, inputs;
        for (const LinearBlock& user : linear.blocks)
            if (user.Ad == block.Ad) {
                states += (states.empty() ? "z = (" : ", (") + block_states(law, user) + ")";
                inputs += (inputs.empty() ? "w = (" : ", (") + block_inputs(linear, user) + ")";
            }
        const int size = static_cast<int>(block.states.size());
        fields.push_back({block.Ad, Type::matrix(size, size), std::nullopt, several ? states : "", true, {}});
        if (!block.Bd.empty())
            fields.push_back({block.Bd, Type::matrix(size, static_cast<int>(block.inputs.size())), std::nullopt,
                              several ? inputs : "", true, {}});
    }
    return fields;
}

}  // namespace ctrlgen::lower
