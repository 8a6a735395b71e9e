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
//
// Parameters marked `unknown` (entering the f_i linearly) are estimated with
// the tuning functions of the same book (section 4.2, Table 4.1), here with
// state-dependent g_i: V gains sum (theta - theta_hat)^2/(2 gamma) and the
// same identity is checked for every value of theta.
#include "analysis/lie.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/expression_size.hpp"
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

// A parameter the law estimates (`unknown`): x_i' = f0_i + phi_i theta + g_i x_(i+1).
struct Unknown {
    const Parameter* parameter = nullptr;
    ex theta;                // the model's symbol (the true value)
    ex estimate, gamma;      // the law's state theta_hat and its adaptation gain
    std::vector<ex> phi;     // per link, d f_i / d theta
};

// The design in full expressions of the states, estimates and reference
// (for derivatives and the checks) beside the law's signals, which name them.
struct Design {
    std::vector<ex> x;          // the chain's states, in chain order
    std::vector<ex> f;          // f_i with each unknown at its estimate (certainty equivalence)
    std::vector<ex> x_rate;     // f_i + g_i x_(i+1) with those f_i (without the last)
    std::vector<ex> y_d;        // y_d, y_d', ..., y_d^(n) (0 without tracking)
    std::vector<ex> c;          // the gains' symbols
    std::vector<Unknown> unknowns;
    std::vector<ex> z, alpha;   // full expressions
    // Per alpha_i (i < n), its partial by each estimate: full and the signal's symbol.
    std::vector<std::vector<std::pair<ex, ex>>> dalpha_destimate;
    std::vector<std::pair<ex, ex>> tau;  // tau_n per unknown, full and signal
    ex u_signal;
};

// The `unknown` parameters and their gains `gamma`: each must enter the
// f_i linearly and no g_i (parametric strict-feedback form,
// x_i' = f0_i + phi_i theta + g_i x_(i+1)). Each becomes a state of the law,
// its estimate <name>_hat, starting at the spec's value, and a gain
// gamma_<name>.
std::vector<Unknown> read_unknowns(const ControllerKeys& keys, const Model& model, const std::vector<Link>& links, Law& law) {
    std::vector<Unknown> unknowns;
    const Value* names = keys.get("unknown");
    const Value* gamma = keys.get("gamma");
    if (!names) {
        if (gamma) keys.fail(*gamma, "gamma", "is the adaptation gain of the `unknown` parameters, and there are none");
        return unknowns;
    }
    if (names->kind != Value::Kind::array || names->items.empty()) keys.fail(*names, "unknown", "must be an array of parameter names");
    if (!gamma) keys.fail(*names, "unknown", "needs the adaptation gain `gamma` (a number > 0, or one per unknown parameter)");
    if (gamma->kind == Value::Kind::array && gamma->items.size() != names->items.size())
        keys.fail(*gamma, "gamma", fmt::format("{} gains for {} unknown parameters", gamma->items.size(), names->items.size()));
    for (size_t j = 0; j < names->items.size(); ++j) {
        const Value& item = names->items[j];
        const std::string name = keys.string(item, "unknown");
        const Parameter* parameter = nullptr;
        for (const Parameter& p : model.parameters)
            if (p.name == name) parameter = &p;
        if (!parameter) keys.fail(item, "unknown", "`" + name + "` is not a parameter of the spec");
        for (const Unknown& q : unknowns)
            if (q.parameter == parameter) keys.fail(item, "unknown", "`" + name + "` is named twice");
        Unknown q;
        q.parameter = parameter;
        q.theta = parameter->symbol;
        const symbol& theta = parameter->symbol;
        bool enters = false;
        for (size_t i = 0; i < links.size(); ++i) {
            const std::string rate = rate_name(model, links[i].state);
            if (links[i].g.has(theta))
                keys.fail(item, "unknown", fmt::format("`{}` is in g{} = {} (what multiplies {} in {}): the adaptive design "
                                                       "estimates parameters of the f_i only (x_i' = f_i + phi_i theta + g_i x_(i+1))",
                                                       name, i + 1, to_text(links[i].g),
                                                       i + 1 == links.size() ? model.inputs[0].name : model.states[links[i + 1].state].name, rate));
            const ex phi = simplify_nonsmooth(derivative(links[i].f, theta));
            if (!vanishes(derivative(phi, theta)))
                keys.fail(item, "unknown", "`" + name + "` enters " + rate + " nonlinearly (" + part_with(links[i].f, theta) +
                                               "): the adaptive design needs it linear, f_i = f0_i + phi_i " + name);
            enters = enters || !vanishes(phi);
            q.phi.push_back(phi.has(theta) ? simplify(phi) : phi);
        }
        if (!enters) keys.fail(item, "unknown", "`" + name + "` enters no rate of the chain: there is nothing to estimate");
        const double g = gamma->kind == Value::Kind::array ? keys.number(gamma->items[j], "gamma") : keys.number(*gamma, "gamma");
        if (!(g > 0)) keys.fail(gamma->kind == Value::Kind::array ? gamma->items[j] : *gamma, "gamma", "must be positive");
        q.gamma = add_parameter(law, "gamma_" + name, g, "adaptation gain of the estimate " + name + "_hat");
        q.estimate = add_state(law, name + "_hat", parameter->value, "estimate of " + name + " (starts at the spec's value)");
        law.states.back().integrates = true;
        add_design_time(law, *parameter, parameter->value, "the estimate " + name + "_hat starts at it; the law reads the estimate");
        unknowns.push_back(q);
    }
    return unknowns;
}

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

std::string name_of(const ex& symbol) { return ex_to<GiNaC::symbol>(symbol).get_name(); }

// What step i (0-based, i > 0) of the design adds to alpha_i's numerator
// from alpha_(i-1): d alpha_(i-1)/dt along the known part of the loop (x_k'
// with the estimates, the reference's derivatives), and, with unknowns, the
// regressors w_i = phi_i - sum_k d alpha_(i-1)/d x_k phi_k; full and as signals.
struct StepTerms {
    std::pair<ex, ex> known_rate{0, 0};
    std::vector<std::pair<ex, ex>> w;
};
StepTerms terms_of_step(Law& law, Design& design, size_t i) {
    StepTerms t;
    for (const Unknown& q : design.unknowns) t.w.push_back({q.phi[i], q.phi[i]});
    if (i == 0) {
        t.known_rate = {design.y_d[1], design.y_d[1]};
        return t;
    }
    const auto [vars, F] = reads_of_alpha(design, i);
    // As a Lie derivative: past kMaxDerivedNodes it throws ExpressionTooLarge
    // (the "explosion of complexity" of backstepping on long chains), which
    // the pipeline reports as the spec's error instead of deriving for hours.
    t.known_rate.first = lie_derivative(design.alpha[i - 1], F, vars);
    const matrix partials = gradient(design.alpha[i - 1], vars);
    for (unsigned k = 0; k < vars.nops(); ++k) {
        const ex p = partials(0, k);
        if (p.is_zero()) continue;
        const std::string by = name_of(vars.op(k));
        const ex named = signal(law, fmt::format("dalpha{}_d{}", i, by), p, fmt::format("d alpha{} / d {}", i, by), false);
        t.known_rate.second += named * F(k, 0);
        if (k < i)  // by a state x_k: its regressors
            for (size_t j = 0; j < design.unknowns.size(); ++j) {
                t.w[j].first -= p * design.unknowns[j].phi[k];
                t.w[j].second -= named * design.unknowns[j].phi[k];
            }
    }
    std::vector<std::pair<ex, ex>> by_estimate;
    for (const Unknown& q : design.unknowns) {
        const ex p = simplify_nonsmooth(derivative(design.alpha[i - 1], ex_to<symbol>(q.estimate)));
        const std::string by = name_of(q.estimate);
        by_estimate.push_back({p, signal(law, fmt::format("dalpha{}_d{}", i, by), p, fmt::format("d alpha{} / d {}", i, by), false)});
    }
    design.dalpha_destimate.push_back(by_estimate);
    return t;
}

// The tuning terms of alpha_i (i > 0; Krstic, Kanellakopoulos and Kokotovic,
// Table 4.1): d alpha_(i-1)/d theta_hat Gamma tau_i + sum_(k=1..i-1) z_k
// d alpha_(k-1)/d theta_hat Gamma w_i (0-based z_k, alpha_(k-1)), full and signal.
std::pair<ex, ex> tuning_terms(const Design& design, const std::vector<std::pair<ex, ex>>& z, size_t i,
                               const std::vector<std::pair<ex, ex>>& tau, const std::vector<std::pair<ex, ex>>& w) {
    std::pair<ex, ex> sum{0, 0};
    for (size_t j = 0; j < design.unknowns.size(); ++j) {
        const ex gamma = design.unknowns[j].gamma;
        const auto& d = design.dalpha_destimate[i - 1][j];
        sum.first += d.first * gamma * tau[j].first;
        sum.second += d.second * gamma * tau[j].second;
        for (size_t k = 1; k < i; ++k) {
            const auto& earlier = design.dalpha_destimate[k - 1][j];
            sum.first += z[k].first * earlier.first * gamma * w[j].first;
            sum.second += z[k].second * earlier.second * gamma * w[j].second;
        }
    }
    return sum;
}

// The largest alpha_i (tree nodes, definitions counted once: the same on
// every run, whatever GiNaC shares) the method derives a law from: each step
// differentiates the last virtual control, and a 6-state chain whose f_i and
// g_i are all transcendental took 9 minutes and 3 GB.
constexpr size_t kMaxAlphaNodes = kMaxDerivedNodes;

// The signals z_i, alpha_i (u = alpha_n), with unknowns the tuning functions
// tau_i, and, inlined into each alpha, the partial derivatives of the one
// before; fills design.z, design.alpha and design.tau.
void derive(const ControllerKeys& keys, Law& law, const Model& model, const std::vector<Link>& links, Design& design) {
    const size_t n = links.size();
    std::vector<std::pair<ex, ex>> z;  // full, signal
    std::vector<std::pair<ex, ex>> tau(design.unknowns.size(), {0, 0});
    for (size_t i = 0; i < n; ++i) {
        const std::string xi = model.states[links[i].state].name;
        const ex z_full = i == 0 ? design.x[0] - design.y_d[0] : design.x[i] - design.alpha[i - 1];
        const ex z_expr = i == 0 ? z_full : design.x[i] - law.signals.back().symbol;  // the last signal is alpha_i
        z.push_back({z_full, signal(law, fmt::format("z{}", i + 1), z_expr,
                                    i == 0 ? "error " + xi + " - y_d" : fmt::format("error {} - alpha{}", xi, i))});
        design.z.push_back(z_full);
        const StepTerms t = terms_of_step(law, design, i);
        for (size_t j = 0; j < design.unknowns.size(); ++j) {
            const std::string name = fmt::format("tau{}_{}", i + 1, design.unknowns[j].parameter->name);
            tau[j] = {tau[j].first + t.w[j].first * z_full,
                      signal(law, name, tau[j].second + t.w[j].second * z.back().second,
                             fmt::format("tuning function {}: tau{} + w{} z{}", i + 1, i, i + 1, i + 1))};
        }
        std::pair<ex, ex> numerator{-design.c[i] * z_full - design.f[i] + t.known_rate.first,
                                    -design.c[i] * z.back().second - design.f[i] + t.known_rate.second};
        if (i > 0) {
            numerator.first -= links[i - 1].g * z[i - 1].first;
            numerator.second -= links[i - 1].g * z[i - 1].second;
            if (!design.unknowns.empty()) {
                const auto tuning = tuning_terms(design, z, i, tau, t.w);
                numerator.first += tuning.first, numerator.second += tuning.second;
            }
        }
        design.alpha.push_back(simplify_nonsmooth(numerator.first / links[i].g));
        if (tree_size(design.alpha.back(), kMaxAlphaNodes) > kMaxAlphaNodes)
            keys.fail(fmt::format("alpha{} has more than {} terms written out: each step of backstepping differentiates the "
                                  "last virtual control, so its expressions grow with every state of the chain (the "
                                  "\"explosion of complexity\"), and past this size the generated law would take the "
                                  "generator minutes and the target thousands of operations: shorten the chain, or "
                                  "make its f_i and g_i simpler (constant g_i, polynomial f_i)",
                                  i + 1, kMaxAlphaNodes));
        const ex alpha = signal(law, fmt::format("alpha{}", i + 1), simplify_nonsmooth(numerator.second / links[i].g),
                                i + 1 == n ? fmt::format("the control u = alpha{} (before the input range)", n)
                                           : fmt::format("virtual control for {} (z{} = {} - alpha{})",
                                                         model.states[links[i + 1].state].name, i + 2,
                                                         model.states[links[i + 1].state].name, i + 1));
        if (i + 1 == n) design.u_signal = alpha;
    }
    design.tau = tau;
}

// The checks before the law is returned: the signals compute the derived u
// and the tuning functions. That dV/dt = -sum c_i z_i^2 along the closed loop
// (states, parameters, the true unknowns, estimates, gains and the reference
// all free) is synthesise()'s post-condition for every law with a V
// (synthesis/lyapunov_check.hpp), on Law::lyapunov and lyapunov_rate below.
void check_design(const Law& law, const Design& design) {
    auto full = [&](ex e) {
        for (auto s = law.signals.rbegin(); s != law.signals.rend(); ++s) e = e.subs(s->symbol == s->expr);
        return e;
    };
    if (!vanishes(full(design.u_signal) - design.alpha.back())) throw std::logic_error("backstepping: the signals do not compute the derived u");
    for (const auto& [derived, signal] : design.tau)
        if (!vanishes(full(signal) - derived)) throw std::logic_error("backstepping: the signals do not compute the derived tuning function");
}

// The report's name of a signal: z1 -> z_{1}, alpha2 -> \alpha_{2}, tau2_theta ->
// \tau_{2,theta}, dalpha1_dx1 -> \partial \alpha_{1} / \partial x1.
std::string latex_name(const std::string& name) {
    if (name.rfind("dalpha", 0) == 0) {
        const size_t bar = name.find("_d");
        std::string by;
        for (char ch : name.substr(bar + 2)) by += ch == '_' ? std::string("\\_") : std::string(1, ch);
        return "\\frac{\\partial \\alpha_{" + name.substr(6, bar - 6) + "}}{\\partial \\mathrm{" + by + "}}";
    }
    if (name.rfind("alpha", 0) == 0) return "\\alpha_{" + name.substr(5) + "}";
    if (name.rfind("tau", 0) == 0) {  // tau<i>_<parameter>
        const size_t bar = name.find('_');
        std::string of;
        for (char ch : name.substr(bar + 1)) of += ch == '_' ? std::string("\\_") : std::string(1, ch);
        return "\\tau_{" + name.substr(3, bar - 3) + ",\\mathrm{" + of + "}}";
    }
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
    if (!design.unknowns.empty()) {
        ReportItem adaptive{"Unknown parameters, estimated (tuning functions, Krstic, Kanellakopoulos and Kokotovic 1995, "
                            "Table 4.1): f_i = f0_i + phi_i theta is used with theta_hat for theta; w_i = phi_i - sum_k "
                            "d alpha_(i-1)/d x_k phi_k, tau_i = tau_(i-1) + w_i z_i, alpha_i gains d alpha_(i-1)/d theta_hat Gamma tau_i "
                            "+ sum_(k=2..i-1) z_k d alpha_(k-1)/d theta_hat Gamma w_i, and the estimates follow theta_hat' = Gamma tau_n. "
                            "V = sum z_i^2/2 + sum (theta - theta_hat)^2/(2 gamma): dV/dt = -sum c_i z_i^2 for every value of theta, "
                            "so z -> 0 and the estimates stay bounded (they need not converge to theta). The estimates hold while u "
                            "is at a limit.",
                            {}};
        for (size_t j = 0; j < design.unknowns.size(); ++j)
            adaptive.equations.push_back({"\\dot{\\hat{" + design.unknowns[j].parameter->name + "}}", law.states[j].derivative});
        law.report.push_back(adaptive);
    }
    ex bound = 0;
    for (size_t i = 0; i < n; ++i) bound -= design.c[i] * pow(realsymbol(fmt::format("z{}", i + 1)), 2);
    const std::string lyapunov =
        design.unknowns.empty()
            ? "Lyapunov function V = sum z_i^2/2. Along the closed loop z_1' = -c_1 z_1 + g_1 z_2, z_i' = -g_(i-1) z_(i-1) - "
              "c_i z_i + g_i z_(i+1), z_n' = -g_(n-1) z_(n-1) - c_n z_n, so the cross terms cancel and dV/dt equals the bound "
              "below: the generator checked dV/dt + sum c_i z_i^2 = 0 identically (the zero test of docs/zero-test.md) before "
              "emitting, so V(t) <= V(0) exp(-2 min c_i t) wherever u is not at a limit."
            : "Lyapunov function V = sum z_i^2/2 + sum (theta - theta_hat)^2/(2 gamma): the generator checked dV/dt + sum c_i "
              "z_i^2 = 0 identically along the closed loop with the updates above, for every value of the unknowns (the zero "
              "test of docs/zero-test.md), before emitting; V does not increase wherever u is not at a limit.";
    law.report.push_back({lyapunov, {{"\\dot V", bound}}});
}

}  // namespace

Law backstepping(const Model& model, const ControllerRequest& request, Analyses& analyses) {
    (void)analyses;  // the chain is read from the rates themselves
    const ControllerKeys keys(model, request, {"outputs", "c", "tracking", "unknown", "gamma"});
    const std::vector<Link> links = strict_feedback_chain(keys, model);
    check_gains_of_the_chain(keys, model, links);
    const size_t n = links.size();
    const std::vector<double> c = read_c(keys, n);

    Law law;
    law.name = request.name;
    law.method = request.method;
    for (const State& s : model.states) law.measurements.push_back(s);
    law.plant_inputs.push_back(model.inputs[0].name);
    law.plant_input_symbols.push_back(model.inputs[0].symbol);

    Design design;
    for (size_t i = 0; i < n; ++i)
        design.c.push_back(add_parameter(law, fmt::format("c{}", i + 1), c[i], fmt::format("gain of the error z{}", i + 1)));
    design.unknowns = read_unknowns(keys, model, links, law);
    lst at_estimates;
    for (const Unknown& q : design.unknowns) at_estimates.append(q.theta == q.estimate);
    for (size_t i = 0; i < n; ++i) {
        design.x.push_back(model.states[links[i].state].symbol);
        design.f.push_back(at_estimates.nops() ? links[i].f.subs(at_estimates) : links[i].f);
        if (i + 1 < n) design.x_rate.push_back(design.f[i] + links[i].g * model.states[links[i + 1].state].symbol);
    }
    law.doc = design.unknowns.empty()
                  ? "integrator backstepping on a strict-feedback chain, V = sum z_i^2/2, dV/dt = -sum c_i z_i^2"
                  : "adaptive backstepping with tuning functions on a strict-feedback chain, dV/dt = -sum c_i z_i^2";
    if (keys.flag("tracking")) {
        const std::vector<size_t> outputs = keys.outputs();
        const Reference& r = add_reference(law, model, model.outputs[outputs[0]].name, static_cast<int>(n));
        for (const auto& d : r.derivatives) design.y_d.push_back(d);
        law.report.push_back({fmt::format("The law tracks y_d: the caller passes y_d and its derivatives up to order {} "
                                          "(Reference<Scalar>), which alpha_i and its time derivatives read; all zero is "
                                          "regulation to y = 0.",
                                          n),
                              {}});
    } else {
        design.y_d.assign(n + 1, ex(0));
    }
    derive(keys, law, model, links, design);
    for (size_t j = 0; j < design.unknowns.size(); ++j)
        law.states[j].derivative = design.unknowns[j].gamma * design.tau[j].second;
    check_design(law, design);

    ex V = 0, rate = 0;
    for (size_t i = 0; i < n; ++i) V += pow(design.z[i], 2) / 2, rate -= design.c[i] * pow(design.z[i], 2);
    for (const Unknown& q : design.unknowns) V += pow(q.theta - q.estimate, 2) / (2 * q.gamma);
    law.lyapunov.push_back(V);
    law.lyapunov_rate.push_back(rate);
    law.modes.push_back({"regular", {}, {design.u_signal}, fmt::format("u = alpha{}", n)});
    report(law, model, links, design);
    return law;
}

}  // namespace ctrlgen
