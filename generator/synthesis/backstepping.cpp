// State-feedback integrator backstepping for a plant in strict-feedback form
// (Krstic, Kanellakopoulos and Kokotovic, Nonlinear and Adaptive Control
// Design, 1995, section 2.3.1; Khalil, Nonlinear Systems, section 14.3):
//
//   x_i' = f_i(x_1..x_i) + g_i(x_1..x_i) x_(i+1)   (i < n),
//   x_n' = f_n(x) + g_n(x) u,
//
// with y = x_1 following y_d. The errors z_1 = x_1 - y_d, z_(i+1) =
// x_(i+1) - alpha_i and the virtual controls
//
//   alpha_1 = (-c_1 z_1 - f_1 + y_d')/g_1,
//   alpha_i = (-c_i z_i - g_(i-1) z_(i-1) - f_i + d alpha_(i-1)/dt)/g_i,   u = alpha_n,
//
// d alpha_(i-1)/dt = sum_k (d alpha_(i-1)/d x_k) x_k' + sum_j (d alpha_(i-1)/d y_d^(j)) y_d^(j+1)
// (x_k' known: k < i), give z_1' = -c_1 z_1 + g_1 z_2, z_i' = -g_(i-1) z_(i-1)
// - c_i z_i + g_i z_(i+1), z_n' = -g_(n-1) z_(n-1) - c_n z_n, so that
// V = sum z_i^2/2 has dV/dt = -sum c_i z_i^2 (the cross terms cancel).
//
// Everything is derived here with GiNaC: the chain from the spec (the output
// is x_1, each next state the one the last rate reaches), the alphas and
// their partials, V; and dV/dt + sum c_i z_i^2 = 0 is checked by the zero
// test (symbolic/zero_test.hpp) on the closed loop before the law is returned.
#include "analysis/lie.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/factor_set.hpp"
#include "symbolic/zero_test.hpp"
#include "synthesis/keys.hpp"
#include "synthesis/methods.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <stdexcept>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// One link of the chain: x_i' = f + g x_(i+1) (g u for the last).
struct Link {
    size_t state = 0;  // index into Model::states
    ex f, g;
};

std::string rate_name(const Model& model, size_t state) { return "d" + model.states[state].name + "/dt"; }

std::string names_of(const Model& model, const std::vector<size_t>& states, const std::string& separator) {
    std::string s;
    for (size_t i : states) s += (s.empty() ? "" : separator) + model.states[i].name;
    return s;
}

// The outputs of the model that are states: what the refusals propose.
std::string state_outputs(const Model& model) {
    std::string s;
    for (const Output& o : model.outputs)
        if (model.state_index(o.expr) >= 0) s += (s.empty() ? "`" : ", `") + o.name + "`";
    return s.empty() ? "none: add an [[output]] that is the chain's first state" : s;
}

// The part of a rate that reads `state`: the terms of its expansion that
// contain it, for a refusal that names the term breaking the chain.
std::string part_with(const ex& rate, const ex& state) {
    const ex expanded = expand(rate);
    if (!is_a<add>(expanded)) return to_text(expanded);
    ex part = 0;
    for (size_t k = 0; k < expanded.nops(); ++k)
        if (expanded.op(k).has(state)) part += expanded.op(k);
    return to_text(part);
}

// The output the chain starts from: one output, and it must be a state.
size_t first_state(const ControllerKeys& keys, const Model& model) {
    const std::vector<size_t> outputs = keys.outputs();
    if (outputs.size() != 1)
        keys.fail(fmt::format("this method controls one output, the first state of a strict-feedback chain; the spec has {}: "
                              "name one with `outputs` (outputs that are states: {})",
                              outputs.size(), state_outputs(model)));
    const Output& y = model.outputs[outputs[0]];
    const long state = model.state_index(y.expr);
    if (state < 0)
        keys.fail("this method needs a strict-feedback chain that starts at the output (y = x1): output `" + y.name + "` = " +
                  to_text(y.expr) + " is not a state (outputs that are states: " + state_outputs(model) + ")");
    return static_cast<size_t>(state);
}

// The rate of `state` as f + g next, or the refusal that says why it is not.
Link affine_link(const ControllerKeys& keys, const Model& model, size_t state, size_t next, const ex& rate) {
    const symbol& x_next = model.states[next].symbol;
    const ex g = simplify_nonsmooth(derivative(rate, x_next));
    if (!vanishes(derivative(g, x_next)))
        keys.fail("this method needs a strict-feedback chain: " + rate_name(model, state) + " must be affine in " +
                  model.states[next].name + ", the next state of the chain (f(...) + g(...)*" + model.states[next].name +
                  "), and is not (" + part_with(rate, x_next) + ")");
    ex f = simplify_nonsmooth(rate - g * x_next);
    if (f.has(x_next)) f = simplify(f);
    return {state, f, g};
}

// The strict-feedback chain from the output's state to the input: each rate
// may read the states already in the chain and one more, the next; the last
// one reads the input. The next state is the one the rate reaches beyond the
// chain; where it reaches several, the first in the spec's order is taken and
// the others named as what breaks the form.
std::vector<Link> strict_feedback_chain(const ControllerKeys& keys, const Model& model) {
    const size_t n = model.states.size();
    if (model.inputs.size() != 1)
        keys.fail(fmt::format("this method needs one input (a strict-feedback chain ends in u); the model has {}",
                              model.inputs.size()));
    const std::string input = model.inputs[0].name;
    std::vector<size_t> chain{first_state(keys, model)};
    std::vector<Link> links;
    for (size_t i = 0; i < n; ++i) {
        const size_t s = chain.back();
        const unsigned row = static_cast<unsigned>(s);
        const bool driven = !vanishes(model.g(row, 0));
        const ex rate = model.f(row, 0);
        if (i + 1 == n) {
            if (!driven)
                keys.fail("this method needs a strict-feedback chain that ends in the input: " + rate_name(model, s) +
                          ", the last of the chain " + names_of(model, chain, " -> ") + ", does not depend on " + input);
            links.push_back({s, rate, model.g(row, 0)});
            break;
        }
        std::vector<size_t> rest;
        for (size_t k = 0; k < n; ++k)
            if (std::find(chain.begin(), chain.end(), k) == chain.end()) rest.push_back(k);
        if (driven)
            keys.fail(fmt::format("this method needs a strict-feedback chain through all {} states, from the output to the input: "
                                  "{} depends on the input {}, so the chain {} ends after {} of {} states ({} not in it: "
                                  "the output's relative degree is {} < {})",
                                  n, rate_name(model, s), input, names_of(model, chain, " -> "), chain.size(), n,
                                  names_of(model, rest, ", "), chain.size(), n));
        std::vector<size_t> reached;
        for (size_t k : rest)
            if (rate.has(model.states[k].symbol)) reached.push_back(k);
        if (reached.empty())
            keys.fail(fmt::format("this method needs a strict-feedback chain through all {} states: {} depends neither on the "
                                  "input {} nor on a state beyond the chain {} ({} not reached from the output)",
                                  n, rate_name(model, s), input, names_of(model, chain, " -> "), names_of(model, rest, ", ")));
        const size_t next = reached[0];
        if (reached.size() > 1) {
            const size_t breaking = reached[1];
            keys.fail("this method needs a strict-feedback chain: " + rate_name(model, s) + " depends on " +
                      model.states[breaking].name + " (" + part_with(rate, model.states[breaking].symbol) +
                      "); in strict-feedback form it depends only on " + names_of(model, chain, ", ") +
                      " and the next state of the chain, " + model.states[next].name);
        }
        links.push_back(affine_link(keys, model, s, next, rate));
        chain.push_back(next);
    }
    return links;
}

// The law divides by every g_i: a g_i that can vanish for some state (a
// factor the interval bounds of symbolic/positivity.hpp cannot keep from 0,
// the same proof as the singular sets of io_linearization), or a g_i that is
// 0 at the spec's parameters, is refused.
void check_gains_of_the_chain(const ControllerKeys& keys, const Model& model, const std::vector<Link>& links) {
    const lst x = model.state_symbols();
    for (size_t i = 0; i < links.size(); ++i) {
        const std::string what = i + 1 == links.size() ? "the coefficient of " + model.inputs[0].name
                                                       : "the coefficient of " + model.states[links[i + 1].state].name;
        const std::string g_text = fmt::format("g{} = {} ({} in {})", i + 1, to_text(links[i].g), what, rate_name(model, links[i].state));
        const FactorSet set = zero_set(links[i].g, x, model.parameter_values());
        if (!set.vanishing_constants.empty())
            keys.fail("this method divides by " + g_text + ", which is 0 at the spec's parameters: the chain is broken there");
        if (!set.factors.empty()) {
            std::string where;
            for (const SingularFactor& f : set.factors) where += (where.empty() ? "" : ", ") + f.description;
            keys.fail("this method divides by " + g_text + ", which can vanish (" + where +
                      "): backstepping needs every g_i(x) != 0, and no bound proves this one is");
        }
    }
}

std::vector<double> read_c(const ControllerKeys& keys, size_t n) {
    const Value* c = keys.get("c");
    if (!c) keys.fail(fmt::format("needs the gains `c = [c1, ..., c{}]`, one per state of the chain, each > 0", n));
    if (c->kind != Value::Kind::array) keys.fail(*c, "c", "must be an array of numbers");
    if (c->items.size() != n)
        keys.fail(*c, "c", fmt::format("the chain has {} states, so it needs {} gains, got {}", n, n, c->items.size()));
    std::vector<double> values;
    for (const Value& item : c->items) {
        values.push_back(keys.number(item, "c"));
        if (!(values.back() > 0)) keys.fail(item, "c", fmt::format("c{} must be positive (dV/dt = -sum c_i z_i^2)", values.size()));
    }
    return values;
}

// The design in full expressions of the states and the reference (for
// derivatives and the checks) beside the law's signals, which name them.
struct Design {
    std::vector<ex> x;          // the chain's states, in chain order
    std::vector<ex> x_rate;     // their rates f_i + g_i x_(i+1) (without the last)
    std::vector<ex> y_d;        // y_d, y_d', ..., y_d^(n) (0 without tracking)
    std::vector<ex> c;          // the gains' symbols
    std::vector<ex> z, alpha;   // in x and y_d
};

// The variables alpha_i reads (x_1..x_i and y_d..y_d^(i)) and their rates.
std::pair<lst, matrix> reads_of_alpha(const Design& design, size_t i) {
    lst vars;
    std::vector<ex> rates;
    for (size_t k = 0; k < i; ++k) vars.append(design.x[k]), rates.push_back(design.x_rate[k]);
    for (size_t j = 0; j <= i && is_a<symbol>(design.y_d[j]); ++j) vars.append(design.y_d[j]), rates.push_back(design.y_d[j + 1]);
    matrix F(static_cast<unsigned>(rates.size()), 1);
    for (size_t k = 0; k < rates.size(); ++k) F(static_cast<unsigned>(k), 0) = rates[k];
    return {vars, F};
}

ex signal(Law& law, const std::string& name, const ex& e, const std::string& doc, bool in_output = true) {
    law.signals.push_back({name, realsymbol(name), e, doc, in_output});
    return law.signals.back().symbol;
}

// The signals z_i, alpha_i (u = alpha_n) and, inlined into each alpha, the
// partial derivatives of the one before; fills design.z and design.alpha.
void derive(Law& law, const Model& model, const std::vector<Link>& links, Design& design) {
    const size_t n = links.size();
    ex z_prev_signal;
    for (size_t i = 0; i < n; ++i) {
        const std::string xi = model.states[links[i].state].name;
        ex z_full, z_signal_expr, alpha_numerator_full, alpha_numerator_signal;
        if (i == 0) {
            z_full = design.x[0] - design.y_d[0];
            z_signal_expr = z_full;
        } else {
            z_full = design.x[i] - design.alpha[i - 1];
            z_signal_expr = design.x[i] - law.signals[law.signals.size() - 1].symbol;
        }
        design.z.push_back(z_full);
        const ex z_signal = signal(law, fmt::format("z{}", i + 1), z_signal_expr,
                                   i == 0 ? "error " + xi + " - y_d" : fmt::format("error {} - alpha{}", xi, i));
        // d alpha_(i-1)/dt along the known part of the loop, as partials times rates.
        ex known_rate_full = i == 0 ? design.y_d[1] : ex(0), known_rate_signal = known_rate_full;
        if (i > 0) {
            const auto [vars, F] = reads_of_alpha(design, i);
            const matrix partials = gradient(design.alpha[i - 1], vars);
            for (unsigned k = 0; k < vars.nops(); ++k) {
                const ex p = partials(0, k);
                if (p.is_zero()) continue;
                known_rate_full += p * F(k, 0);
                const ex named = signal(law, fmt::format("dalpha{}_d{}", i, ex_to<symbol>(vars.op(k)).get_name()), p,
                                        fmt::format("d alpha{} / d {}", i, ex_to<symbol>(vars.op(k)).get_name()), false);
                known_rate_signal += named * F(k, 0);
            }
        }
        const ex coupling_full = i == 0 ? ex(0) : links[i - 1].g * design.z[i - 1];
        const ex coupling_signal = i == 0 ? ex(0) : links[i - 1].g * z_prev_signal;
        alpha_numerator_full = -design.c[i] * z_full - coupling_full - links[i].f + known_rate_full;
        alpha_numerator_signal = -design.c[i] * z_signal - coupling_signal - links[i].f + known_rate_signal;
        design.alpha.push_back(simplify_nonsmooth(alpha_numerator_full / links[i].g));
        signal(law, fmt::format("alpha{}", i + 1), simplify_nonsmooth(alpha_numerator_signal / links[i].g),
               i + 1 == n ? fmt::format("the control u = alpha{} (before the input range)", n)
                          : fmt::format("virtual control for {} (z{} = {} - alpha{})", model.states[links[i + 1].state].name, i + 2,
                                        model.states[links[i + 1].state].name, i + 1));
        z_prev_signal = z_signal;
    }
}

// The checks before the law is returned: the signals compute the derived u,
// and along the closed loop dV/dt + sum c_i z_i^2 vanishes identically
// (states, parameters, gains and the reference all free).
void check_design(const Law& law, const Model& model, const std::vector<Link>& links, const Design& design) {
    const size_t n = links.size();
    ex u = law.signals.back().symbol;
    for (auto s = law.signals.rbegin(); s != law.signals.rend(); ++s) u = u.subs(s->symbol == s->expr);
    if (!vanishes(u - design.alpha[n - 1])) throw std::logic_error("backstepping: the signals do not compute the derived u");
    ex V = 0, bound = 0;
    for (size_t i = 0; i < n; ++i) V += pow(design.z[i], 2) / 2, bound += design.c[i] * pow(design.z[i], 2);
    // The closed loop: the plant's rates in the chain's states, u the law's.
    const symbol& u_symbol = model.inputs[0].symbol;
    ex rate_of_V = 0;
    for (size_t k = 0; k < n; ++k) {
        const ex rate = k + 1 < n ? design.x_rate[k] : links[k].f + links[k].g * u_symbol;
        rate_of_V += derivative(V, ex_to<symbol>(design.x[k])) * rate.subs(u_symbol == design.alpha[n - 1]);
    }
    for (size_t j = 0; j < n && is_a<symbol>(design.y_d[j]); ++j) rate_of_V += derivative(V, ex_to<symbol>(design.y_d[j])) * design.y_d[j + 1];
    if (!vanishes(rate_of_V + bound))
        throw std::logic_error("backstepping: dV/dt + sum c_i z_i^2 does not vanish along the closed loop");
}

// z1 -> z_{1}, alpha2 -> \\alpha_{2}, dalpha1_dx1 -> \\partial \\alpha_{1} / \\partial x1 (as text).
std::string latex_name(const std::string& name) {
    if (name.rfind("dalpha", 0) == 0) {
        const size_t bar = name.find("_d");
        std::string by;
        for (char ch : name.substr(bar + 2)) by += ch == '_' ? std::string("\\_") : std::string(1, ch);
        return "\\frac{\\partial \\alpha_{" + name.substr(6, bar - 6) + "}}{\\partial \\mathrm{" + by + "}}";
    }
    if (name.rfind("alpha", 0) == 0) return "\\alpha_{" + name.substr(5) + "}";
    return "z_{" + name.substr(1) + "}";
}

void report(Law& law, const Model& model, const std::vector<Link>& links, const Design& design) {
    const size_t n = links.size();
    std::vector<size_t> order;
    for (const Link& l : links) order.push_back(l.state);
    ReportItem chain{"Strict-feedback chain from the output (" + names_of(model, order, " -> ") + " -> " + model.inputs[0].name +
                         "): x_i' = f_i(x_1..x_i) + g_i(x_1..x_i) x_(i+1), x_n' = f_n(x) + g_n(x) u, with every g_i proved "
                         "nonzero for all states (as the singular sets are).",
                     {}};
    for (size_t i = 0; i < n; ++i) {
        chain.equations.push_back({fmt::format("f_{{{}}}", i + 1), links[i].f});
        chain.equations.push_back({fmt::format("g_{{{}}}", i + 1), links[i].g});
    }
    law.report.push_back(chain);
    ReportItem laws{"Errors and virtual controls: z_1 = x_1 - y_d, z_(i+1) = x_(i+1) - alpha_i, "
                    "alpha_i = (-c_i z_i - g_(i-1) z_(i-1) - f_i + d alpha_(i-1)/dt)/g_i, u = alpha_n, where d alpha_(i-1)/dt is taken "
                    "along x_k' = f_k + g_k x_(k+1) (k < i) and the reference's derivatives, y_d^(j)' = y_d^(j+1). "
                    "In the order the law computes them; the partial derivative of alpha_i by v is written dalpha<i>_d<v> in the "
                    "alpha that reads it (the generated code inlines it there):",
                    {}};
    for (const Signal& s : law.signals) laws.equations.push_back({latex_name(s.name), s.expr});
    law.report.push_back(laws);
    ex bound = 0;
    for (size_t i = 0; i < n; ++i) bound -= design.c[i] * pow(realsymbol(fmt::format("z{}", i + 1)), 2);
    law.report.push_back({"Lyapunov function V = sum z_i^2/2. Along the closed loop z_1' = -c_1 z_1 + g_1 z_2, "
                          "z_i' = -g_(i-1) z_(i-1) - c_i z_i + g_i z_(i+1), z_n' = -g_(n-1) z_(n-1) - c_n z_n, so the cross terms "
                          "cancel and dV/dt equals the bound below: the generator checked dV/dt + sum c_i z_i^2 = 0 identically "
                          "(the zero test of docs/zero-test.md) before emitting, so V(t) <= V(0) exp(-2 min c_i t) wherever u is not at a limit.",
                          {{"\\dot V", bound}}});
}

}  // namespace

Law backstepping(const Model& model, const ControllerRequest& request, Analyses& analyses) {
    (void)analyses;  // the chain is read from the rates themselves
    const ControllerKeys keys(model, request, {"outputs", "c", "tracking"});
    const std::vector<Link> links = strict_feedback_chain(keys, model);
    check_gains_of_the_chain(keys, model, links);
    const size_t n = links.size();
    const std::vector<double> c = read_c(keys, n);

    Law law;
    law.name = request.name;
    law.method = request.method;
    law.doc = "integrator backstepping on a strict-feedback chain, V = sum z_i^2/2, dV/dt = -sum c_i z_i^2";
    for (const State& s : model.states) law.measurements.push_back(s);
    law.outputs.push_back(model.inputs[0].name);
    law.output_symbols.push_back(model.inputs[0].symbol);

    Design design;
    for (size_t i = 0; i < n; ++i) {
        design.c.push_back(add_parameter(law, fmt::format("c{}", i + 1), c[i], fmt::format("gain of the error z{}", i + 1)));
        design.x.push_back(model.states[links[i].state].symbol);
        if (i + 1 < n) design.x_rate.push_back(links[i].f + links[i].g * model.states[links[i + 1].state].symbol);
    }
    if (keys.flag("tracking")) {
        const std::vector<size_t> outputs = keys.outputs();
        const Reference& r = add_reference(law, model, model.outputs[outputs[0]].name, static_cast<int>(n));
        for (const auto& d : r.derivatives) design.y_d.push_back(d);
        law.report.push_back({fmt::format("The law tracks y_d: the caller passes y_d and its derivatives up to the {}th "
                                          "(Reference<Scalar>), which alpha_i and its time derivatives read; all zero is "
                                          "regulation to y = 0.",
                                          n),
                              {}});
    } else {
        design.y_d.assign(n + 1, ex(0));
    }
    derive(law, model, links, design);
    check_design(law, model, links, design);

    ex V = 0, rate = 0;
    for (size_t i = 0; i < n; ++i) V += pow(design.z[i], 2) / 2, rate -= design.c[i] * pow(design.z[i], 2);
    law.lyapunov.push_back(V);
    law.lyapunov_rate.push_back(rate);
    law.modes.push_back({"regular", {}, {law.signals.back().symbol}, fmt::format("u = alpha{}", n)});
    report(law, model, links, design);
    return law;
}

}  // namespace ctrlgen
