// Adaptive output backstepping (Sivrioglu 2007, section 3, after Krstic,
// Kanellakopoulos and Kokotovic 1995, ch. 10) for a plant in output-feedback
// form of relative degree 2,
//
//     dy/dt = x2,   dx2/dt = theta * sum_j beta_j(y) u_j,   only y measured,
//
// with theta > 0 unknown (its nominal value only starts the estimates). The
// generator derives every step: the filters eta, lambda whose combination
// eta + theta lambda + k y estimates x2 with an error eps obeying
// d eps/dt = -k eps; the stabilising function alpha1 and its partial
// derivatives; the update laws of rho_hat (estimate of 1/theta) and theta_hat
// as the coefficients of the estimation errors in dV/dt set to zero; and the
// requested beta u from the closed loop the second step asks for. The inputs
// are realisable: u_j >= 0 (u = i^2), the coil whose beta_j has the sign of
// the requested force is energised, up to `input_limit`.
#include "spec/parse.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/zero_test.hpp"
#include "synthesis/axis.hpp"
#include "synthesis/keys.hpp"
#include "synthesis/methods.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <set>
#include <optional>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// g = theta * beta(x): theta the product of the factors of g's numerator and
// denominator that no state enters (the numeric coefficient's magnitude
// included), beta the rest: K (1/M + l^2/I)/(X0 - x)^2 gives theta =
// K (1/M + l^2/I), beta = 1/(X0 - x)^2.
std::pair<ex, ex> split_gain(const ex& g, const lst& states) {
    const ex fraction = normal(g);
    ex theta = 1, beta = 1;
    for (const auto& [part, power] : {std::pair{numer(fraction), 1}, std::pair{denom(fraction), -1}}) {
        // factor() handles polynomials; collect_common_factors also pulls
        // parameters out of sums with functions (2 b + b sin(x1) = b (2 + sin(x1))).
        const ex factored = factor(collect_common_factors(part));
        const ex factors = is_a<mul>(factored) ? factored : lst{factored};
        for (size_t i = 0; i < factors.nops(); ++i) {
            const ex& f = factors.op(i);
            if (is_a<numeric>(f)) {
                theta *= pow(abs(ex_to<numeric>(f)), power);
                if (ex_to<numeric>(f).is_negative()) beta = -beta;
            } else if (depends_on(f, states)) {
                beta *= pow(f, power);
            } else {
                theta *= pow(f, power);
            }
        }
    }
    return {theta, beta};
}

// Solves lhs == rhs, linear in the symbol x, keeping the structure of the
// expressions (no expansion): x = -b/a for a x + b = lhs - rhs.
ex solved(const ex& lhs, const ex& rhs, const symbol& x) {
    const ex difference = lhs - rhs;
    const ex a = normal(diff(difference, x));
    if (!expand(diff(difference, x, 2)).is_zero() || a.is_zero()) throw std::logic_error("not linear in " + x.get_name());
    return -difference.subs(x == 0) / a;
}

// The coefficient of x in e, which is affine in x: d e/dx at x = 0, unexpanded.
ex coefficient(const ex& e, const symbol& x) {
    if (!expand(diff(e, x, 2)).is_zero()) throw std::logic_error("not affine in " + x.get_name());
    return diff(e, x).subs(x == 0);
}

// True when a and b agree at a few points, every symbol set to a value in
// [0.5, 1.5) from a fixed sequence (deterministic): an identity check of
// expressions too large to expand quickly.
bool agree_at_points(const ex& a, const ex& b) {
    std::set<std::string> names;
    std::map<std::string, ex> symbols;
    for (const ex& e : {a, b})
        for (const_preorder_iterator it = e.preorder_begin(); it != e.preorder_end(); ++it)
            if (is_a<symbol>(*it)) symbols.emplace(ex_to<symbol>(*it).get_name(), *it);
    for (int point = 0; point < 3; ++point) {
        lst at;
        int j = 0;
        for (const auto& [name, sym] : symbols) at.append(sym == numeric(50 + (37 * j++ + 23 * point) % 100, 100));
        const ex va = a.subs(at).evalf(), vb = b.subs(at).evalf();
        if (!is_a<numeric>(va) || !is_a<numeric>(vb)) return false;
        const double x = ex_to<numeric>(va).to_double(), y = ex_to<numeric>(vb).to_double();
        if (!(std::abs(x - y) <= 1e-9 * std::max({std::abs(x), std::abs(y), 1.0}))) return false;
    }
    return true;
}

// A state's name in LaTeX: eta1 -> \eta_{1}.
std::string latex_name(const std::string& name) {
    size_t digits = name.size();
    while (digits > 0 && std::isdigit(static_cast<unsigned char>(name[digits - 1]))) --digits;
    const std::string base = name.substr(0, digits), index = name.substr(digits);
    return "\\" + base + (index.empty() ? "" : "_{" + index + "}");
}

// rate, stopped where it would take the estimate out of [low, high]: the
// projection of adaptive control, which keeps the estimates bounded under
// disturbances and unmodelled coupling and does not increase V when the true
// value is inside (the stopped term has the favourable sign).
// ctrlgen::project of the runtime, which step() advances to second order and
// stops at the bound (project_step).
ex projected(const ex& rate, const ex& estimate, const ex& low, const ex& high) {
    return project(rate, estimate, low, high);
}


// Glossary (Sivrioglu 2007; Krstic, Kanellakopoulos and Kokotovic 1995):
//   theta, beta_j(y)   the plant's gain: dxn/dt = theta sum_j beta_j(y) u_j, theta unknown
//   rho = 1/theta      estimated by rho_hat; theta by theta_hat (tilde: the errors)
//   eta, lambda        the K-filters (n - 1 states each); l_i their gains, from (s + k)^(n-1)
//   eps                the observer error x2 - (eta + theta lambda + k y), d eps/dt = -k eps
//   z_i, alpha_i       the backstepping errors and stabilising functions
//   omega_i, tau_i     the regressors and tuning functions of theta_hat's update
//   w = beta u         the last step's virtual control, the requested sum_j beta_j u_j
//   c_i, d_i           the steps' gains and nonlinear damping; gamma_rho, gamma_theta the adaptation gains
struct Design {
    Axis axis;
    realsymbol y;
    size_t n = 0;  // the relative degree
    // The plant's form.
    ex theta;
    double theta0 = 0;
    std::vector<ex> beta;
    std::vector<double> sign_of;  // of beta_j at y = 0
    // Design constants, as law parameters.
    ex k, gamma_rho, gamma_theta, u_max;
    std::vector<ex> c, d;
    double limit = 0;
    std::optional<std::pair<double, double>> range;
    ex rho_low, rho_high, theta_low, theta_high;
    // Controller states and the K-filters.
    std::vector<ex> eta, lambda, l, eta_rate, lambda_rate;
    ex rho_hat, theta_hat, y_rate;
    // Symbols of the analysis only: the plant's true theta, the estimation
    // errors, the observer error, beta u and the estimates' rates.
    realsymbol theta_true{"theta"}, rho_tilde{"rho_tilde"}, theta_tilde{"theta_tilde"}, eps{"eps"}, w{"w"},
        rho_hat_rate{"rho_hat_rate"}, theta_hat_rate{"theta_hat_rate"}, z2s{"z2"};
    // The reference y_r and its derivatives 0..n (tracking = true), or none.
    std::vector<ex> y_r;
    ex reference(size_t k) const { return y_r.empty() ? ex(0) : y_r.at(k); }
    // The steps.
    std::vector<ex> z, alpha, targets;
    std::vector<std::vector<ex>> partials;  // partials[i - 1]: of alpha_i by y, eta..., lambda_1..lambda_(i-1), rho_hat
    std::vector<ex> omega, dalpha_dtheta;
    ex tau, w_law;
    ex rho_hat_update, rho_hat_law, V1_closed;
    ex theta_hat_update, theta_hat_law, V_closed_z;
};

// theta and beta_j(y) of every input that acts, and which way each pushes.
void read_plant_form(const ControllerKeys& keys, const Model& model, Design& design) {
    const Axis& axis = design.axis;
    for (size_t k = 0; k < axis.gains.size(); ++k) {
        const auto [theta_j, beta_j] = split_gain(axis.gains[k], lst{design.y});
        if (k == 0) design.theta = theta_j;
        else if (!normal(theta_j - design.theta).is_zero())
            keys.fail("the inputs' gains must share one unknown factor theta: " + to_text(design.theta) + " and " + to_text(theta_j));
        design.beta.push_back(beta_j);
    }
    if (design.beta.size() > 2) keys.fail("one input, or two pulling in opposite directions (a coil pair)");
    design.theta0 = to_double(design.theta, model.parameter_values());
    if (!(design.theta0 > 0))
        keys.fail("the unknown gain theta = " + to_text(design.theta) + " must be positive, it is " + fmt::format("{}", design.theta0));
    // The signs of the betas at y = 0 tell which input pushes which way.
    lst at_zero = model.parameter_values();
    at_zero.append(design.y == 0);
    for (size_t j = 0; j < design.beta.size(); ++j) {
        const double b0 = to_double(design.beta[j], at_zero);
        if (b0 == 0) keys.fail("the gain of `" + model.inputs[axis.inputs[j]].name + "` vanishes at y = 0");
        design.sign_of.push_back(b0 > 0 ? 1 : -1);
    }
    if (design.beta.size() == 2 && design.sign_of[0] == design.sign_of[1])
        keys.fail("the two inputs push the same way at y = 0: a coil pair must pull in opposite directions");
}

// k, c, d, adaptation, input_limit and estimate_range, as law parameters.
void read_design_constants(const ControllerKeys& keys, Law& law, Design& design) {
    const size_t n = design.n;
    auto positive = [&](const char* key, const Value& v) {
        const double x = keys.number(v, key);
        if (!(x > 0)) keys.fail(v, key, "must be positive");
        return x;
    };
    auto pair_of = [&](const char* key) {
        const Value* v = keys.get(key);
        if (!v) keys.fail(std::string("missing key `") + key + "` (two positive numbers)");
        if (v->kind != Value::Kind::array || v->items.size() != 2) keys.fail(*v, key, "two positive numbers, one per step");
        return std::pair{positive(key, v->items[0]), positive(key, v->items[1])};
    };
    const Value* kv = keys.get("k");
    if (!kv) keys.fail("missing key `k` (the observer's decay rate, 1/s)");
    const double k_value = positive("k", *kv);
    auto list_of = [&](const char* key) {
        const Value* v = keys.get(key);
        const std::string what = fmt::format("{} positive numbers, one per step (the relative degree is {})", n, n);
        if (!v) keys.fail(std::string("missing key `") + key + "` (" + what + ")");
        if (v->kind != Value::Kind::array || v->items.size() != n) keys.fail(*v, key, what);
        std::vector<double> values;
        for (const Value& item : v->items) values.push_back(positive(key, item));
        return values;
    };
    const std::vector<double> c_values = list_of("c"), d_values = list_of("d");
    const auto [a_rho, a_theta] = pair_of("adaptation");
    if (const Value* v = keys.get("input_limit")) design.limit = positive("input_limit", *v);
    // Projection of the estimates onto [low, high] times their nominal values.
    if (keys.get("estimate_range")) {
        design.range = pair_of("estimate_range");
        if (!(design.range->first < 1 && design.range->second > 1))
            keys.fail(*keys.get("estimate_range"), "estimate_range", "[low, high] with low < 1 < high (times the nominal value)");
    }

    const double rho0 = 1 / design.theta0;
    auto parameter = [&](const std::string& name, double value, const std::string& doc) { return add_parameter(law, name, value, doc); };
    design.k = parameter("k", k_value, "observer gain: the estimation error decays as exp(-k t)");
    for (size_t i = 0; i < n; ++i) {
        design.c.push_back(parameter(fmt::format("c{}", i + 1), c_values[i], fmt::format("step {} gain", i + 1)));
        design.d.push_back(parameter(fmt::format("d{}", i + 1), d_values[i],
                                     fmt::format("step {} nonlinear damping against the estimation error", i + 1)));
    }
    design.gamma_rho = parameter("gamma_rho", a_rho, "adaptation gain of rho_hat, eq. (16)");
    design.gamma_theta = parameter("gamma_theta", a_theta, "adaptation gain of theta_hat, eq. (25)");
    design.u_max = design.limit > 0 ? parameter("input_limit", design.limit, "largest value of each input") : ex(0);
    if (design.range) {
        design.rho_low = parameter("rho_hat_min", design.range->first * rho0, "projection: the smallest rho_hat");
        design.rho_high = parameter("rho_hat_max", design.range->second * rho0, "projection: the largest rho_hat");
        design.theta_low = parameter("theta_hat_min", design.range->first * design.theta0, "projection: the smallest theta_hat");
        design.theta_high = parameter("theta_hat_max", design.range->second * design.theta0, "projection: the largest theta_hat");
    }
}

// The law estimates theta instead of reading it: the parameters theta is
// made of enter only the estimates' start and the projection's bounds, at
// the spec's values; those `neglect` sets to 0 enter nothing.
void record_design_time(const Model& model, Law& law, const Design& design) {
    for (const Parameter& q : model.parameters)
        if (!vanishes(diff(design.theta, q.symbol)))
            add_design_time(law, q, q.value,
                            fmt::format("in theta = {}, which the law estimates (rho_hat, theta_hat): its value at the spec's "
                                        "parameters, {:.6g}, only starts the estimates (Memory){}",
                                        to_text(design.theta), design.theta0,
                                        design.range ? " and sets the projection's bounds (Gains rho_hat_min ... theta_hat_max)" : ""));
    for (size_t q : design.axis.neglected_parameters)
        add_design_time(law, model.parameters[q], 0,
                        "neglected (`neglect`): 0 in the model the law was designed on");
}

// Controller states: the K-filters eta, lambda (n - 1 each; plain names for
// relative degree 2, as in the paper) and the two estimates; the filters'
// rates, with observer gains l_i from (s + k)^(n-1): for n = 2,
// d eta/dt = -k eta - k^2 y, d lambda/dt = -k lambda + beta u (eq. 6).
void make_filters(const Model& model, Law& law, Design& design) {
    const size_t n = design.n;
    for (size_t i = 0; i + 1 < n; ++i)
        design.eta.push_back(add_state(law, "eta" + (n == 2 ? "" : std::to_string(i + 1)), 0, "filter of the known part, eq. (6)"));
    for (size_t i = 0; i + 1 < n; ++i)
        design.lambda.push_back(add_state(law, "lambda" + (n == 2 ? "" : std::to_string(i + 1)), 0, "filter of the input, eq. (6)"));
    design.rho_hat = add_state(law, "rho_hat", 1 / design.theta0, "estimate of rho = 1/theta (starts at the spec's value)");
    design.theta_hat = add_state(law, "theta_hat", design.theta0, "estimate of theta (starts at the spec's value)");
    // The estimates integrate: they hold while an input is at its limit.
    law.states[law.states.size() - 2].integrates = law.states.back().integrates = true;

    const ex& k = design.k;
    const std::vector<ex>& eta = design.eta;
    const std::vector<ex>& lambda = design.lambda;
    std::vector<ex>& l = design.l;
    l.assign(n, ex(0));  // l[1..n-1]; l[0] unused, l[n] = 0 below
    for (size_t i = 1; i < n; ++i)
        l[i] = binomial(numeric(static_cast<long>(n - 1)), numeric(static_cast<long>(i))) * pow(k, static_cast<long>(i));
    auto l_at = [&](size_t i) { return i < n ? l[i] : ex(0); };
    for (size_t i = 1; i < n; ++i) {
        const ex next_eta = i + 1 < n ? eta[i] : ex(0), next_lambda = i + 1 < n ? lambda[i] : ex(design.w);
        design.eta_rate.push_back(-l[i] * eta[0] + next_eta + (l_at(i + 1) - l[i] * l[1]) * design.y);
        design.lambda_rate.push_back(-l[i] * lambda[0] + next_lambda);
    }
    // eps_i = x_(i+1) - l_i y - eta_i - theta lambda_i obeys d eps/dt = A eps,
    // A the companion matrix of (s + k)^(n-1): checked along the chain.
    std::vector<ex> x;  // the chain's states
    for (size_t i : design.axis.chain) x.push_back(model.states[i].symbol);
    auto x_rate = [&](size_t i) { return i + 1 < n ? x[i + 1] : design.theta_true * design.w; };
    std::vector<ex> e, e_rate;
    for (size_t i = 1; i < n; ++i) {
        e.push_back(x[i] - l[i] * x[0] - eta[i - 1] - design.theta_true * lambda[i - 1]);
        e_rate.push_back(x_rate(i) - l[i] * x[1] - design.eta_rate[i - 1] - design.theta_true * design.lambda_rate[i - 1]);
    }
    for (size_t i = 0; i + 1 < n; ++i) {
        const ex expected = -l[i + 1] * e[0] + (i + 2 < n ? e[i + 1] : ex(0));
        if (!normal((e_rate[i] - expected).subs(design.y == x[0])).is_zero())
            throw std::logic_error("the K-filters do not give d eps/dt = A eps");
    }
    design.y_rate = eta[0] + design.theta_true * lambda[0] + l[1] * design.y + design.eps;
}

// Step 1: z1 = y, alpha1 = rho_hat abar1; rho_hat's update makes the
// coefficient of rho_tilde in dV1/dt vanish. eps stands for eps_1; the
// Lyapunov function's eps terms are (1/d_i) eps' P eps with A' P + P A = -I,
// whose rate -(1/d_i)|eps|^2 is at most -(1/d_i) eps_1^2: eps_1^2/(2 k d_i)
// for n = 2, as in the paper.
void first_step(Design& design) {
    // z1 = y - y_r (eq. 8), and abar1 carries dy_r/dt, so that theta alpha1
    // cancels what dz1/dt = eta + theta lambda + k y + eps - dy_r/dt needs.
    const ex z1 = design.y - design.reference(0);
    const ex abar1 = -(design.c[0] + design.d[0]) * z1 - design.eta[0] - design.l[1] * design.y + design.reference(1);
    design.alpha = {design.rho_hat * abar1};
    design.z = {z1, design.lambda[0] - design.alpha[0]};
    const ex rho_true = 1 / design.theta_true;
    const ex eps_term1 = -design.eps * design.eps / design.d[0];
    const ex V1_rate = z1 * (design.y_rate - design.reference(1)) + design.theta_true * design.rho_tilde * (-design.rho_hat_rate) / design.gamma_rho + eps_term1;
    const ex V1_in_errors =
        V1_rate.subs(design.lambda[0] == design.z2s + design.alpha[0]).subs(design.rho_hat == rho_true - design.rho_tilde);
    design.rho_hat_update = solved(coefficient(V1_in_errors, design.rho_tilde), 0, design.rho_hat_rate);
    design.rho_hat_law =
        design.range ? projected(design.rho_hat_update, design.rho_hat, design.rho_low, design.rho_high) : design.rho_hat_update;
    design.V1_closed = expand(V1_in_errors.subs(design.rho_hat_rate == design.rho_hat_update));
    if (depends_on(design.V1_closed, lst{design.rho_tilde})) throw std::logic_error("rho_tilde is left in dV1/dt");
}

// Steps 2..n: z_i = lambda_(i-1) - alpha_(i-1); the virtual control
// (alpha_i, or w = beta u at the last step) makes d z_i/dt the target
//   coupling - c_i z_i - d_i (d alpha_(i-1)/dy)^2 z_i + z_(i+1) + omega_i theta_tilde
//   - d alpha_(i-1)/dy eps - d alpha_(i-1)/d theta_hat (theta_hat_rate - gamma_theta tau_i)
//   + sum_(k<i) z_k d alpha_(k-1)/d theta_hat gamma_theta omega_i,
// coupling -theta_hat z1 at step 2 and -z_(i-1) after, omega_i =
// -d alpha_(i-1)/dy lambda_1, tau_i = z1 z2 + sum omega_k z_k the tuning
// functions (Krstic et al. 1995, ch. 4 and 10); theta_hat_rate = gamma_theta tau_n.
void later_steps(Design& design) {
    const size_t n = design.n;
    const ex& y = design.y;
    const ex z1 = design.z[0];
    design.omega.assign(n + 1, ex(0));
    design.dalpha_dtheta.assign(n + 1, ex(0));
    design.tau = 0;
    const realsymbol next_error("z_next"), virtual_control("v");
    for (size_t i = 2; i <= n; ++i) {
        const ex& a = design.alpha[i - 2];  // alpha_(i-1)
        // Its partials and the rates of what it depends on; d alpha/dt by the chain rule.
        std::vector<ex> p = {diff(a, ex_to<symbol>(y))}, rates = {design.y_rate};
        for (size_t j = 0; j + 1 < n; ++j) p.push_back(diff(a, ex_to<symbol>(design.eta[j]))), rates.push_back(design.eta_rate[j]);
        for (size_t j = 0; j + 2 < i; ++j)
            p.push_back(diff(a, ex_to<symbol>(design.lambda[j]))), rates.push_back(design.lambda_rate[j]);
        p.push_back(diff(a, ex_to<symbol>(design.rho_hat))), rates.push_back(design.rho_hat_law);
        design.dalpha_dtheta[i] = diff(a, ex_to<symbol>(design.theta_hat));
        ex a_rate = design.dalpha_dtheta[i] * design.theta_hat_rate;
        for (size_t q = 0; q < p.size(); ++q) a_rate += p[q] * rates[q];
        // alpha_(i-1) reads y_r .. y_r^(i-1); their rates are the next derivatives.
        for (size_t k = 0; k + 1 < design.y_r.size(); ++k) a_rate += diff(a, ex_to<symbol>(design.y_r[k])) * design.y_r[k + 1];
        design.partials.push_back(p);
        const ex da_dy = p[0];
        design.omega[i] = -da_dy * design.lambda[0];
        const ex zi = design.z[i - 1];
        design.tau += (i == 2 ? z1 * zi : ex(0)) + design.omega[i] * zi;
        const bool final_step = i == n;
        // d z_i/dt with lambda_i = z_(i+1) + v (or w = v at the last step).
        const ex lambda_prev_rate = design.lambda_rate[i - 2].subs(
            final_step ? lst{design.w == virtual_control} : lst{design.lambda[i - 1] == next_error + virtual_control});
        const ex zi_rate = (lambda_prev_rate - a_rate).subs(design.theta_true == design.theta_hat + design.theta_tilde);
        ex target = (i == 2 ? -design.theta_hat * z1 : -design.z[i - 2]) - design.c[i - 1] * zi - design.d[i - 1] * da_dy * da_dy * zi +
                    design.omega[i] * design.theta_tilde - da_dy * design.eps -
                    design.dalpha_dtheta[i] * (design.theta_hat_rate - design.gamma_theta * design.tau);
        if (!final_step) target += next_error;
        for (size_t k2 = 2; k2 < i; ++k2) target += design.z[k2 - 1] * design.dalpha_dtheta[k2] * design.gamma_theta * design.omega[i];
        const ex v_solved = solved(zi_rate, target, virtual_control);
        for (const symbol& unknown : {static_cast<const symbol&>(design.theta_tilde), static_cast<const symbol&>(design.eps),
                                      static_cast<const symbol&>(design.theta_hat_rate), static_cast<const symbol&>(next_error)})
            if (depends_on(expand(v_solved), lst{unknown}))
                throw std::logic_error(fmt::format("the virtual control of step {} depends on {}", i, unknown.get_name()));
        const ex v = v_solved.subs(lst{design.theta_tilde == 0, design.eps == 0, design.theta_hat_rate == 0, next_error == 0});
        if (depends_on(v, lst{design.theta_true})) throw std::logic_error("a virtual control depends on theta");
        design.targets.push_back(target.subs(next_error == (final_step ? ex(0) : design.lambda[i - 1] - v)));
        if (final_step) {
            design.w_law = v;
        } else {
            design.alpha.push_back(v);
            design.z.push_back(design.lambda[i - 1] - v);
        }
    }
}

// theta_hat's update: the coefficient of theta_tilde in dV/dt set to zero;
// then dV/dt with both updates, the closed form the design leaves (in the
// errors z_i as symbols, for the report), checked against the derived rate.
void theta_update(Design& design) {
    const size_t n = design.n;
    ex V_rate = design.V1_closed.subs(design.z2s == design.z[1]) - design.theta_tilde * design.theta_hat_rate / design.gamma_theta;
    for (size_t i = 2; i <= n; ++i)
        V_rate += design.z[i - 1] * design.targets[i - 2] - design.eps * design.eps / design.d[i - 1];
    V_rate = V_rate.subs(design.theta_true == design.theta_hat + design.theta_tilde);
    design.theta_hat_update = solved(coefficient(V_rate, design.theta_tilde), 0, design.theta_hat_rate);
    if (!normal(expand(design.theta_hat_update - design.gamma_theta * design.tau)).is_zero())
        throw std::logic_error("theta_hat's update is not gamma_theta tau_n");
    design.theta_hat_law = design.range ? projected(design.theta_hat_update, design.theta_hat, design.theta_low, design.theta_high)
                                        : design.theta_hat_update;
    const ex z1 = design.z[0];
    ex V_closed_z = -(design.c[0] + design.d[0]) * z1 * z1 + z1 * design.eps - design.eps * design.eps / design.d[0];
    lst z_of;
    for (size_t i = 2; i <= n; ++i) {
        const ex da_dy = design.partials[i - 2][0];
        const realsymbol zi(fmt::format("z{}", i));
        V_closed_z += -design.c[i - 1] * zi * zi - design.d[i - 1] * da_dy * da_dy * zi * zi - da_dy * design.eps * zi -
                      design.eps * design.eps / design.d[i - 1];
        z_of.append(zi == design.z[i - 1]);
    }
    if (!agree_at_points(V_rate.subs(design.theta_hat_rate == design.theta_hat_update), V_closed_z.subs(z_of)))
        throw std::logic_error("dV/dt is not the closed form of the design");
    design.V_closed_z = V_closed_z;
}

// The Output's signals: errors and stabilising functions in order, then the
// partial derivatives of each stabilising function (by y, the filters,
// rho_hat), then the estimate of dy/dt and the requested beta u (returned).
ex add_signals(Law& law, const Design& design) {
    const size_t n = design.n;
    auto signal = [&](const std::string& name, const ex& e, const std::string& doc) {
        law.signals.push_back({name, realsymbol(name), e, doc});
        return ex(law.signals.back().symbol);
    };
    signal("z1", design.z[0], design.y_r.empty() ? "first error: the output" : "first error: the output less its reference, eq. (8)");
    for (size_t i = 1; i < n; ++i) {
        signal(fmt::format("alpha{}", i), design.alpha[i - 1],
               i == 1 ? "stabilising function rho_hat abar1, eq. (12)" : fmt::format("stabilising function of step {}", i));
        signal(fmt::format("z{}", i + 1), design.z[i],
               fmt::format("error {} - alpha{}", law.states[n - 1 + i - 1].name, i) + (i == 1 ? ", eq. (11)" : ""));
    }
    for (size_t i = 1; i < n; ++i) {
        const std::vector<ex>& p = design.partials[i - 1];
        std::vector<std::string> by = {"y"};
        for (size_t j = 0; j + 1 < n; ++j) by.push_back(law.states[j].name);
        for (size_t j = 0; j + 1 < i; ++j) by.push_back(law.states[n - 1 + j].name);
        by.push_back("rho_hat");
        for (size_t q = 0; q < p.size(); ++q) signal(fmt::format("dalpha{}_d{}", i, by[q]), p[q], fmt::format("d alpha{} / d {}", i, by[q]));
        // alpha1 has no theta_hat in it; the later ones do (through the tuning functions).
        if (i > 1)
            signal(fmt::format("dalpha{}_dtheta_hat", i), diff(design.alpha[i - 1], ex_to<symbol>(design.theta_hat)),
                   fmt::format("d alpha{} / d theta_hat", i));
    }
    signal("x2_hat", design.eta[0] + design.theta_hat * design.lambda[0] + design.l[1] * design.y, "estimate of d y/dt, eq. (5) with theta_hat");
    return signal("beta_u", design.w_law, n == 2 ? "requested sum_j beta_j(y) u_j, eq. (21)" : "requested sum_j beta_j(y) u_j");
}

// Modes: the input whose beta has the requested sign, u_j = w / beta_j >= 0,
// up to the limit.
void add_modes(const Model& model, Law& law, const Design& design, const ex& request_w) {
    const size_t m = design.beta.size();
    auto inputs_with = [&](size_t j, const ex& value) {
        std::vector<ex> u(m, ex(0));
        u[j] = value;
        return u;
    };
    for (size_t j = 0; j < m; ++j) {
        const std::string name = m == 1 ? "regular" : (design.sign_of[j] > 0 ? "plus" : "minus");
        const ex pushes = design.sign_of[j] > 0 ? (request_w >= 0) : (request_w < 0);
        const std::string which = m == 1 ? "" : (design.sign_of[j] > 0 ? "requested beta u >= 0: " : "requested beta u < 0: ");
        const std::string input = model.inputs[design.axis.inputs[j]].name;
        std::vector<ex> guards;
        if (m == 2 && j == 0) guards.push_back(pushes);
        if (design.limit > 0) {
            std::vector<ex> limited = guards;
            limited.push_back(request_w / design.beta[j] >= design.u_max);
            law.modes.push_back({name + "_limited", limited, inputs_with(j, design.u_max), which + input + " at its limit", true});
        }
        law.modes.push_back({name, guards, inputs_with(j, request_w / design.beta[j]), which + input + " = beta_u / beta"});
    }
    law.modes.back().guards.clear();
}

// The controller's ODEs: the filter sees the inputs applied.
ex set_controller_rates(Law& law, const Design& design) {
    const size_t n = design.n;
    ex applied = 0;
    for (size_t j = 0; j < design.beta.size(); ++j) applied += design.beta[j] * law.plant_input_symbols[j];
    for (size_t i = 0; i + 1 < n; ++i) {
        law.states[i].derivative = design.eta_rate[i];
        law.states[n - 1 + i].derivative = design.lambda_rate[i].subs(design.w == applied);
    }
    law.states[2 * (n - 1)].derivative = design.rho_hat_law;
    law.states[2 * (n - 1) + 1].derivative = design.theta_hat_law;
    return applied;
}

void add_report(const Model& model, Law& law, const Design& design, const ex& applied) {
    const size_t n = design.n;
    const State& last = model.states[design.axis.chain.back()];
    std::string chain;
    for (size_t i = 0; i + 1 < n; ++i)
        chain += "d" + model.states[design.axis.chain[i]].name + "/dt = " + model.states[design.axis.chain[i + 1]].name + ", ";
    law.report.push_back({"The plant's form (relative degree " + std::to_string(n) + "): " + chain + "d" + last.name +
                              "/dt = theta sum_j beta_j(y) u_j with theta = " + to_text(design.theta) +
                              fmt::format(" = {} (nominal)", design.theta0) + ". K-filters with the observer gains of (s + k)^" +
                              std::to_string(n - 1) + "; the estimation error obeys d eps/dt = A eps, A Hurwitz (checked symbolically)." +
                              (design.axis.neglected.empty() ? "" : " Designed with " + design.axis.neglected + "."),
                          {}});
    std::vector<std::pair<std::string, ex>> filters;
    for (size_t i = 0; i + 1 < n; ++i) {
        filters.push_back({"\\dot{" + latex_name(law.states[i].name) + "}", design.eta_rate[i]});
        filters.push_back({"\\dot{" + latex_name(law.states[n - 1 + i].name) + "}", design.lambda_rate[i].subs(design.w == applied)});
    }
    law.report.push_back({"Filters:", filters});
    std::vector<std::pair<std::string, ex>> betas;
    for (size_t j = 0; j < design.beta.size(); ++j)
        betas.push_back({"\\beta_{" + model.inputs[design.axis.inputs[j]].name + "}", design.beta[j]});
    law.report.push_back({"Input gains beta_j(y):", betas});
    law.report.push_back({"Update laws, from the coefficients of the estimation errors in dV/dt set to zero "
                          "(V = z1^2/2 + theta rho_tilde^2/(2 gamma_rho) + sum z_i^2/2 + theta_tilde^2/(2 gamma_theta) + sum_i (1/d_i) eps' P eps):",
                          {{"\\dot{\\hat\\rho}", design.rho_hat_update}, {"\\dot{\\hat\\theta}", design.theta_hat_update}}});
    if (design.range)
        law.report.push_back({fmt::format("Both updates are projected onto [{}, {}] times the nominal values: an update that would "
                                          "take an estimate out stops there: project(rate, estimate, low, high) is the rate, "
                                          "or 0 where the estimate is at a bound and the rate points further out.",
                                          design.range->first, design.range->second),
                              {}});
    law.report.push_back({"With both update laws (eps for eps_1; |eps|^2 >= eps_1^2 bounds the rest):", {{"\\dot V \\le", design.V_closed_z}}});
}

}  // namespace

Law adaptive_output_backstepping(const Model& model, const ControllerRequest& request, Analyses&) {
    const ControllerKeys keys(model, request, {"output", "inputs", "neglect", "k", "c", "d", "adaptation", "input_limit", "estimate_range", "tracking"});
    Design design;
    design.axis = read_axis(keys);
    design.y = design.axis.y;
    design.n = design.axis.chain.size();
    if (!design.axis.drift.is_zero())
        keys.fail("d" + model.states[design.axis.chain.back()].name + "/dt must be theta * beta(y) u only; its drift is " +
                  to_text(design.axis.drift));
    read_plant_form(keys, model, design);
    Law law = axis_law(keys, design.axis, "adaptive output backstepping with K-filters; theta = " + to_text(design.theta) + " unknown");
    read_design_constants(keys, law, design);
    record_design_time(model, law, design);
    if (keys.flag("tracking")) {
        // y_r up to the n-th derivative: alpha_(n-1) reads y_r^(n-1), and w its rate.
        const Reference& r = add_reference(law, model, law.measurements.at(0).name, static_cast<int>(design.n));
        design.y_r.assign(r.derivatives.begin(), r.derivatives.end());
        law.report.push_back({"The law tracks a reference y_r (eq. 8: z1 = y - y_r; abar1 carries dy_r/dt, and each stabilising "
                              "function's rate its derivatives by y_r^(k) times y_r^(k+1)); the caller passes y_r and its "
                              "derivatives up to the relative degree, all zero for regulation.",
                              {}});
    }
    make_filters(model, law, design);
    first_step(design);
    later_steps(design);
    theta_update(design);
    const ex request_w = add_signals(law, design);
    add_modes(model, law, design, request_w);
    const ex applied = set_controller_rates(law, design);
    add_report(model, law, design, applied);
    return law;
}

}  // namespace ctrlgen
