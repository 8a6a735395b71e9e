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
ex projected(const ex& rate, const ex& estimate, const ex& low, const ex& high) {
    auto holds = [](const ex& e) { return (1 + side(e)) / 2; };  // 1 where e >= 0
    return rate * (1 - holds(estimate - high) * holds(rate) - holds(low - estimate) * holds(-rate));
}

}  // namespace

Law adaptive_output_backstepping(const Model& model, const ControllerRequest& request, Analyses&) {
    const ControllerKeys keys(model, request, {"output", "inputs", "neglect", "k", "c", "d", "adaptation", "input_limit", "estimate_range"});
    const Axis axis = read_axis(keys);
    const State& last = model.states[axis.chain.back()];
    const realsymbol y = axis.y;
    const size_t n = axis.chain.size();  // the relative degree
    if (!axis.drift.is_zero())
        keys.fail("d" + last.name + "/dt must be theta * beta(y) u only; its drift is " + to_text(axis.drift));

    // theta and beta_j(y) of every input that acts.
    ex theta;
    std::vector<ex> beta;
    for (size_t k = 0; k < axis.gains.size(); ++k) {
        const auto [theta_j, beta_j] = split_gain(axis.gains[k], lst{y});
        if (k == 0) theta = theta_j;
        else if (!normal(theta_j - theta).is_zero())
            keys.fail("the inputs' gains must share one unknown factor theta: " + to_text(theta) + " and " + to_text(theta_j));
        beta.push_back(beta_j);
    }
    if (beta.size() > 2) keys.fail("one input, or two pulling in opposite directions (a coil pair)");
    const double theta0 = to_double(theta, model.parameter_values());
    if (!(theta0 > 0)) keys.fail("the unknown gain theta = " + to_text(theta) + " must be positive, it is " + fmt::format("{}", theta0));
    // The signs of the betas at y = 0 tell which input pushes which way.
    lst at_zero = model.parameter_values();
    at_zero.append(y == 0);
    std::vector<double> sign_of;
    for (size_t j = 0; j < beta.size(); ++j) {
        const double b0 = to_double(beta[j], at_zero);
        if (b0 == 0) keys.fail("the gain of `" + model.inputs[axis.inputs[j]].name + "` vanishes at y = 0");
        sign_of.push_back(b0 > 0 ? 1 : -1);
    }
    if (beta.size() == 2 && sign_of[0] == sign_of[1])
        keys.fail("the two inputs push the same way at y = 0: a coil pair must pull in opposite directions");

    Law law = axis_law(keys, axis, "adaptive output backstepping with K-filters; theta = " + to_text(theta) + " unknown");

    // Design constants.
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
    double limit = 0;
    if (const Value* v = keys.get("input_limit")) limit = positive("input_limit", *v);
    // Projection of the estimates onto [low, high] times their nominal values.
    std::optional<std::pair<double, double>> range;
    if (keys.get("estimate_range")) {
        range = pair_of("estimate_range");
        if (!(range->first < 1 && range->second > 1))
            keys.fail(*keys.get("estimate_range"), "estimate_range", "[low, high] with low < 1 < high (times the nominal value)");
    }

    const double rho0 = 1 / theta0;
    auto parameter = [&](const std::string& name, double value, const std::string& doc) { return add_parameter(law, name, value, doc); };
    const ex k = parameter("k", k_value, "observer gain: the estimation error decays as exp(-k t)");
    std::vector<ex> c, d;  // c[i], d[i]: step i + 1
    for (size_t i = 0; i < n; ++i) {
        c.push_back(parameter(fmt::format("c{}", i + 1), c_values[i], fmt::format("step {} gain", i + 1)));
        d.push_back(parameter(fmt::format("d{}", i + 1), d_values[i], fmt::format("step {} nonlinear damping against the estimation error", i + 1)));
    }
    const ex gamma_rho = parameter("gamma_rho", a_rho, "adaptation gain of rho_hat, eq. (16)");
    const ex gamma_theta = parameter("gamma_theta", a_theta, "adaptation gain of theta_hat, eq. (25)");
    const ex u_max = limit > 0 ? parameter("input_limit", limit, "largest value of each input") : ex(0);
    ex rho_low, rho_high, theta_low, theta_high;
    if (range) {
        rho_low = parameter("rho_hat_min", range->first * rho0, "projection: the smallest rho_hat");
        rho_high = parameter("rho_hat_max", range->second * rho0, "projection: the largest rho_hat");
        theta_low = parameter("theta_hat_min", range->first * theta0, "projection: the smallest theta_hat");
        theta_high = parameter("theta_hat_max", range->second * theta0, "projection: the largest theta_hat");
    }

    // Controller states: the K-filters eta, lambda (n - 1 each; plain names
    // for relative degree 2, as in the paper) and the two estimates.
    std::vector<ex> eta, lambda;
    for (size_t i = 0; i + 1 < n; ++i) {
        const std::string index = n == 2 ? "" : std::to_string(i + 1);
        eta.push_back(add_state(law, "eta" + index, 0, "filter of the known part, eq. (6)"));
    }
    for (size_t i = 0; i + 1 < n; ++i) {
        const std::string index = n == 2 ? "" : std::to_string(i + 1);
        lambda.push_back(add_state(law, "lambda" + index, 0, "filter of the input, eq. (6)"));
    }
    const ex rho_hat = add_state(law, "rho_hat", rho0, "estimate of rho = 1/theta (starts at the spec's value)");
    const ex theta_hat = add_state(law, "theta_hat", theta0, "estimate of theta (starts at the spec's value)");
    // Symbols of the analysis only: the plant's true theta and rho = 1/theta,
    // the estimation errors, the observer error, beta u and theta_hat's rate.
    const realsymbol theta_true("theta"), rho_tilde("rho_tilde"), theta_tilde("theta_tilde"), eps("eps"), w("w"),
        rho_hat_rate("rho_hat_rate"), theta_hat_rate("theta_hat_rate");
    const ex rho_true = 1 / theta_true;

    // The filters, with observer gains l_i from (s + k)^(n-1): for n = 2,
    // d eta/dt = -k eta - k^2 y, d lambda/dt = -k lambda + beta u (eq. 6).
    std::vector<ex> l(n, ex(0));  // l[1..n-1]; l[0] unused, l[n] = 0 below
    for (size_t i = 1; i < n; ++i) l[i] = binomial(numeric(static_cast<long>(n - 1)), numeric(static_cast<long>(i))) * pow(k, static_cast<long>(i));
    auto l_at = [&](size_t i) { return i < n ? l[i] : ex(0); };
    std::vector<ex> eta_rate, lambda_rate;
    for (size_t i = 1; i < n; ++i) {
        const ex next_eta = i + 1 < n ? eta[i] : ex(0), next_lambda = i + 1 < n ? lambda[i] : ex(w);
        eta_rate.push_back(-l[i] * eta[0] + next_eta + (l_at(i + 1) - l[i] * l[1]) * y);
        lambda_rate.push_back(-l[i] * lambda[0] + next_lambda);
    }
    {
        // eps_i = x_(i+1) - l_i y - eta_i - theta lambda_i obeys d eps/dt = A eps,
        // A the companion matrix of (s + k)^(n-1): checked along the chain.
        std::vector<ex> x;  // the chain's states
        for (size_t i : axis.chain) x.push_back(model.states[i].symbol);
        auto x_rate = [&](size_t i) { return i + 1 < n ? x[i + 1] : theta_true * w; };
        std::vector<ex> e, e_rate;
        for (size_t i = 1; i < n; ++i) {
            e.push_back(x[i] - l[i] * x[0] - eta[i - 1] - theta_true * lambda[i - 1]);
            e_rate.push_back(x_rate(i) - l[i] * x[1] - eta_rate[i - 1] - theta_true * lambda_rate[i - 1]);
        }
        for (size_t i = 0; i + 1 < n; ++i) {
            const ex expected = -l[i + 1] * e[0] + (i + 2 < n ? e[i + 1] : ex(0));
            if (!normal((e_rate[i] - expected).subs(y == x[0])).is_zero())
                throw std::logic_error("the K-filters do not give d eps/dt = A eps");
        }
    }
    const ex y_rate = eta[0] + theta_true * lambda[0] + l[1] * y + eps;

    // Step 1: z1 = y, alpha1 = rho_hat abar1; rho_hat's update makes the
    // coefficient of rho_tilde in dV1/dt vanish. eps stands for eps_1; the
    // Lyapunov function's eps terms are (1/d_i) eps' P eps with A' P + P A = -I,
    // whose rate -(1/d_i)|eps|^2 is at most -(1/d_i) eps_1^2: eps_1^2/(2 k d_i)
    // for n = 2, as in the paper.
    const ex z1 = y;
    const ex abar1 = -(c[0] + d[0]) * z1 - eta[0] - l[1] * y;
    std::vector<ex> alpha = {rho_hat * abar1};
    std::vector<ex> z = {z1, lambda[0] - alpha[0]};
    const realsymbol z2s("z2");
    const ex eps_term1 = -eps * eps / d[0];
    const ex V1_rate = z1 * y_rate + theta_true * rho_tilde * (-rho_hat_rate) / gamma_rho + eps_term1;
    const ex V1_in_errors = V1_rate.subs(lambda[0] == z2s + alpha[0]).subs(rho_hat == rho_true - rho_tilde);
    const ex rho_hat_update = solved(coefficient(V1_in_errors, rho_tilde), 0, rho_hat_rate);
    const ex rho_hat_law = range ? projected(rho_hat_update, rho_hat, rho_low, rho_high) : rho_hat_update;
    const ex V1_closed = expand(V1_in_errors.subs(rho_hat_rate == rho_hat_update));
    if (depends_on(V1_closed, lst{rho_tilde})) throw std::logic_error("rho_tilde is left in dV1/dt");

    // Steps 2..n: z_i = lambda_(i-1) - alpha_(i-1); the virtual control
    // (alpha_i, or w = beta u at the last step) makes d z_i/dt the target
    //   coupling - c_i z_i - d_i (d alpha_(i-1)/dy)^2 z_i + z_(i+1) + omega_i theta_tilde
    //   - d alpha_(i-1)/dy eps - d alpha_(i-1)/d theta_hat (theta_hat_rate - gamma_theta tau_i)
    //   + sum_(k<i) z_k d alpha_(k-1)/d theta_hat gamma_theta omega_i,
    // coupling -theta_hat z1 at step 2 and -z_(i-1) after, omega_i =
    // -d alpha_(i-1)/dy lambda_1, tau_i = z1 z2 + sum omega_k z_k the tuning
    // functions (Krstic et al. 1995, ch. 4 and 10); theta_hat_rate = gamma_theta tau_n.
    std::vector<std::vector<ex>> partials;  // partials[i - 1]: of alpha_i by y, eta..., lambda_1..lambda_(i-1), rho_hat
    std::vector<ex> omega(n + 1, ex(0)), dalpha_dtheta(n + 1, ex(0));
    ex tau = 0, w_law;
    std::vector<ex> targets;
    const realsymbol next_error("z_next"), virtual_control("v");
    for (size_t i = 2; i <= n; ++i) {
        const ex& a = alpha[i - 2];  // alpha_(i-1)
        // Its partials and the rates of what it depends on; d alpha/dt by the chain rule.
        std::vector<ex> p = {diff(a, y)}, rates = {y_rate};
        for (size_t j = 0; j + 1 < n; ++j) p.push_back(diff(a, ex_to<symbol>(eta[j]))), rates.push_back(eta_rate[j]);
        for (size_t j = 0; j + 2 < i; ++j) p.push_back(diff(a, ex_to<symbol>(lambda[j]))), rates.push_back(lambda_rate[j]);
        p.push_back(diff(a, ex_to<symbol>(rho_hat))), rates.push_back(rho_hat_law);
        dalpha_dtheta[i] = diff(a, ex_to<symbol>(theta_hat));
        ex a_rate = dalpha_dtheta[i] * theta_hat_rate;
        for (size_t q = 0; q < p.size(); ++q) a_rate += p[q] * rates[q];
        partials.push_back(p);
        const ex da_dy = p[0];
        omega[i] = -da_dy * lambda[0];
        const ex zi = z[i - 1];
        tau += (i == 2 ? z1 * zi : ex(0)) + omega[i] * zi;
        const bool final_step = i == n;
        // d z_i/dt with lambda_i = z_(i+1) + v (or w = v at the last step).
        const ex lambda_prev_rate = lambda_rate[i - 2].subs(final_step ? lst{w == virtual_control} : lst{lambda[i - 1] == next_error + virtual_control});
        const ex zi_rate = (lambda_prev_rate - a_rate).subs(theta_true == theta_hat + theta_tilde);
        ex target = (i == 2 ? -theta_hat * z1 : -z[i - 2]) - c[i - 1] * zi - d[i - 1] * da_dy * da_dy * zi + omega[i] * theta_tilde -
                    da_dy * eps - dalpha_dtheta[i] * (theta_hat_rate - gamma_theta * tau);
        if (!final_step) target += next_error;
        for (size_t k2 = 2; k2 < i; ++k2) target += z[k2 - 1] * dalpha_dtheta[k2] * gamma_theta * omega[i];
        const ex v_solved = solved(zi_rate, target, virtual_control);
        for (const symbol& unknown : {theta_tilde, eps, theta_hat_rate, next_error})
            if (depends_on(expand(v_solved), lst{unknown}))
                throw std::logic_error(fmt::format("the virtual control of step {} depends on {}", i, unknown.get_name()));
        const ex v = v_solved.subs(lst{theta_tilde == 0, eps == 0, theta_hat_rate == 0, next_error == 0});
        if (depends_on(v, lst{theta_true})) throw std::logic_error("a virtual control depends on theta");
        targets.push_back(target.subs(next_error == (final_step ? ex(0) : lambda[i - 1] - v)));
        if (final_step) {
            w_law = v;
        } else {
            alpha.push_back(v);
            z.push_back(lambda[i - 1] - v);
        }
    }
    // theta_hat's update: the coefficient of theta_tilde in dV/dt set to zero.
    ex V_rate = V1_closed.subs(z2s == z[1]) - theta_tilde * theta_hat_rate / gamma_theta;
    for (size_t i = 2; i <= n; ++i) V_rate += z[i - 1] * targets[i - 2] - eps * eps / d[i - 1];
    V_rate = V_rate.subs(theta_true == theta_hat + theta_tilde);
    const ex theta_hat_update = solved(coefficient(V_rate, theta_tilde), 0, theta_hat_rate);
    if (!normal(expand(theta_hat_update - gamma_theta * tau)).is_zero()) throw std::logic_error("theta_hat's update is not gamma_theta tau_n");
    const ex theta_hat_law = range ? projected(theta_hat_update, theta_hat, theta_low, theta_high) : theta_hat_update;
    // dV/dt with both updates: the closed form the design leaves, for the
    // report in the errors z_i (as symbols), checked against the derived rate.
    ex V_closed_z = -(c[0] + d[0]) * z1 * z1 + z1 * eps - eps * eps / d[0];
    lst z_of;
    for (size_t i = 2; i <= n; ++i) {
        const ex da_dy = partials[i - 2][0];
        const realsymbol zi(fmt::format("z{}", i));
        V_closed_z += -c[i - 1] * zi * zi - d[i - 1] * da_dy * da_dy * zi * zi - da_dy * eps * zi - eps * eps / d[i - 1];
        z_of.append(zi == z[i - 1]);
    }
    if (!agree_at_points(V_rate.subs(theta_hat_rate == theta_hat_update), V_closed_z.subs(z_of)))
        throw std::logic_error("dV/dt is not the closed form of the design");

    // Signals, in the Output.
    auto signal = [&](const std::string& name, const ex& e, const std::string& doc) {
        law.signals.push_back({name, realsymbol(name), e, doc});
        return ex(law.signals.back().symbol);
    };
    // Errors and stabilising functions in order, then the partial derivatives
    // of each stabilising function (by y, the filters, rho_hat), then the
    // estimate of dy/dt and the requested beta u.
    signal("z1", z1, "first error: the output");
    for (size_t i = 1; i < n; ++i) {
        signal(fmt::format("alpha{}", i), alpha[i - 1],
               i == 1 ? "stabilising function rho_hat abar1, eq. (12)" : fmt::format("stabilising function of step {}", i));
        signal(fmt::format("z{}", i + 1), z[i], fmt::format("error {} - alpha{}", law.states[n - 1 + i - 1].name, i) +
                                                 (i == 1 ? ", eq. (11)" : ""));
    }
    for (size_t i = 1; i < n; ++i) {
        const std::vector<ex>& p = partials[i - 1];
        std::vector<std::string> by = {"y"};
        for (size_t j = 0; j + 1 < n; ++j) by.push_back(law.states[j].name);
        for (size_t j = 0; j + 1 < i; ++j) by.push_back(law.states[n - 1 + j].name);
        by.push_back("rho_hat");
        for (size_t q = 0; q < p.size(); ++q)
            signal(fmt::format("dalpha{}_d{}", i, by[q]), p[q], fmt::format("d alpha{} / d {}", i, by[q]));
        // alpha1 has no theta_hat in it; the later ones do (through the tuning functions).
        if (i > 1) signal(fmt::format("dalpha{}_dtheta_hat", i), diff(alpha[i - 1], ex_to<symbol>(theta_hat)), fmt::format("d alpha{} / d theta_hat", i));
    }
    signal("x2_hat", eta[0] + theta_hat * lambda[0] + l[1] * y, "estimate of d y/dt, eq. (5) with theta_hat");
    const ex request_w = signal("beta_u", w_law, n == 2 ? "requested sum_j beta_j(y) u_j, eq. (21)" : "requested sum_j beta_j(y) u_j");

    // Modes: the input whose beta has the requested sign, u_j = w / beta_j >= 0, up to the limit.
    const size_t m = beta.size();
    auto inputs_with = [&](size_t j, const ex& value) {
        std::vector<ex> u(m, ex(0));
        u[j] = value;
        return u;
    };
    for (size_t j = 0; j < m; ++j) {
        const std::string name = m == 1 ? "regular" : (sign_of[j] > 0 ? "plus" : "minus");
        const ex pushes = sign_of[j] > 0 ? (request_w >= 0) : (request_w < 0);
        const std::string which = m == 1 ? "" : (sign_of[j] > 0 ? "requested beta u >= 0: " : "requested beta u < 0: ");
        std::vector<ex> guards;
        if (m == 2 && j == 0) guards.push_back(pushes);
        if (limit > 0) {
            std::vector<ex> limited = guards;
            limited.push_back(request_w / beta[j] >= u_max);
            law.modes.push_back({name + "_limited", limited, inputs_with(j, u_max), which + model.inputs[axis.inputs[j]].name + " at its limit"});
        }
        law.modes.push_back({name, guards, inputs_with(j, request_w / beta[j]), which + model.inputs[axis.inputs[j]].name + " = beta_u / beta"});
    }
    law.modes.back().guards.clear();

    // The controller's ODEs: the filter sees the inputs applied.
    ex applied = 0;
    for (size_t j = 0; j < m; ++j) applied += beta[j] * law.output_symbols[j];
    for (size_t i = 0; i + 1 < n; ++i) {
        law.states[i].derivative = eta_rate[i];
        law.states[n - 1 + i].derivative = lambda_rate[i].subs(w == applied);
    }
    law.states[2 * (n - 1)].derivative = rho_hat_law;
    law.states[2 * (n - 1) + 1].derivative = theta_hat_law;

    std::string chain;
    for (size_t i = 0; i + 1 < n; ++i)
        chain += "d" + model.states[axis.chain[i]].name + "/dt = " + model.states[axis.chain[i + 1]].name + ", ";
    law.report.push_back({"The plant's form (relative degree " + std::to_string(n) + "): " + chain + "d" + last.name +
                              "/dt = theta sum_j beta_j(y) u_j with theta = " + to_text(theta) + fmt::format(" = {} (nominal)", theta0) +
                              ". K-filters with the observer gains of (s + k)^" + std::to_string(n - 1) +
                              "; the estimation error obeys d eps/dt = A eps, A Hurwitz (checked symbolically)." +
                              (axis.neglected.empty() ? "" : " Designed with " + axis.neglected + "."),
                          {}});
    std::vector<std::pair<std::string, ex>> filters;
    for (size_t i = 0; i + 1 < n; ++i) {
        filters.push_back({"\\dot{" + latex_name(law.states[i].name) + "}", eta_rate[i]});
        filters.push_back({"\\dot{" + latex_name(law.states[n - 1 + i].name) + "}", lambda_rate[i].subs(w == applied)});
    }
    law.report.push_back({"Filters:", filters});
    std::vector<std::pair<std::string, ex>> betas;
    for (size_t j = 0; j < m; ++j) betas.push_back({"\\beta_{" + model.inputs[axis.inputs[j]].name + "}", beta[j]});
    law.report.push_back({"Input gains beta_j(y):", betas});
    law.report.push_back({"Update laws, from the coefficients of the estimation errors in dV/dt set to zero "
                          "(V = z1^2/2 + theta rho_tilde^2/(2 gamma_rho) + sum z_i^2/2 + theta_tilde^2/(2 gamma_theta) + sum_i (1/d_i) eps' P eps):",
                          {{"\\dot{\\hat\\rho}", rho_hat_update}, {"\\dot{\\hat\\theta}", theta_hat_update}}});
    if (range)
        law.report.push_back({fmt::format("Both updates are projected onto [{}, {}] times the nominal values: an update that would "
                                          "take an estimate out stops there.", range->first, range->second),
                              {}});
    law.report.push_back({"With both update laws (eps for eps_1; |eps|^2 >= eps_1^2 bounds the rest):", {{"\\dot V \\le", V_closed_z}}});
    return law;
}

}  // namespace ctrlgen
