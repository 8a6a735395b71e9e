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

// rate, stopped where it would take the estimate out of [low, high]: the
// projection of adaptive control, which keeps the estimates bounded under
// disturbances and unmodelled coupling and does not increase V when the true
// value is inside (the stopped term has the favourable sign).
ex projected(const ex& rate, const ex& estimate, const ex& low, const ex& high) {
    auto holds = [](const ex& e) { return (1 + side(e)) / 2; };  // 1 where e >= 0
    return rate * (1 - holds(estimate - high) * holds(rate) - holds(low - estimate) * holds(-rate));
}

}  // namespace

Law adaptive_output_backstepping(const Model& model, const ControllerRequest& request) {
    const ControllerKeys keys(model, request, {"output", "inputs", "neglect", "k", "c", "d", "adaptation", "input_limit", "estimate_range"});
    const Axis axis = read_axis(keys);
    const State& velocity = model.states[axis.velocity];
    const realsymbol y = axis.y;
    if (!axis.drift.is_zero())
        keys.fail("d" + velocity.name + "/dt must be theta * beta(y) u only; its drift is " + to_text(axis.drift));
    // Relative degree 2: the velocity is the last state of the chain.
    if (model.states.size() != 2 && !keys.get("inputs"))
        keys.fail(fmt::format("the model has {} states: this method handles relative degree 2 (rho >= 3 is not implemented yet); "
                              "for one axis of a larger model name its `inputs`", model.states.size()));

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
    const auto [c1_value, c2_value] = pair_of("c");
    const auto [d1_value, d2_value] = pair_of("d");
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
    const ex c1 = parameter("c1", c1_value, "step 1 gain");
    const ex d1 = parameter("d1", d1_value, "step 1 nonlinear damping against the estimation error");
    const ex c2 = parameter("c2", c2_value, "step 2 gain");
    const ex d2 = parameter("d2", d2_value, "step 2 nonlinear damping");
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

    // Controller states.
    const ex eta = add_state(law, "eta", 0, "filter of the known part, eq. (6)");
    const ex lambda = add_state(law, "lambda", 0, "filter of the input, eq. (6)");
    const ex rho_hat = add_state(law, "rho_hat", rho0, "estimate of rho = 1/theta (starts at the spec's value)");
    const ex theta_hat = add_state(law, "theta_hat", theta0, "estimate of theta (starts at the spec's value)");
    // Symbols of the analysis only: the plant's true theta and rho = 1/theta,
    // the estimation errors, the observer error and beta u.
    const realsymbol theta_true("theta"), rho_tilde("rho_tilde"), theta_tilde("theta_tilde"), eps("eps"), w("w"),
        rho_hat_rate("rho_hat_rate"), theta_hat_rate("theta_hat_rate");
    const ex rho_true = 1 / theta_true;

    // The filters and the observer: x2 = eta + theta lambda + k y + eps.
    const ex eta_rate = -k * eta - k * k * y;
    const ex lambda_rate = -k * lambda + w;
    {
        const ex x2 = velocity.symbol;
        const ex eps_of_x = x2 - (eta + theta_true * lambda + k * y);
        const ex eps_rate = (theta_true * w) - (eta_rate + theta_true * lambda_rate + k * x2);  // d/dt along the plant
        if (!normal(eps_rate + k * eps_of_x).is_zero()) throw std::logic_error("the K-filters do not give d eps/dt = -k eps");
    }
    const ex y_rate = eta + theta_true * lambda + k * y + eps;

    // Step 1: z1 = y, alpha1 = rho_hat abar1; rho_hat's update makes the
    // coefficient of rho_tilde in dV1/dt vanish.
    const ex z1 = y;
    const ex abar1 = -(c1 + d1) * z1 - eta - k * y;
    const ex alpha1 = rho_hat * abar1;
    const ex z2 = lambda - alpha1;
    const ex V1_rate = z1 * y_rate + theta_true * rho_tilde * (-rho_hat_rate) / gamma_rho + eps * (-k * eps) / (k * d1);
    // In dz1/dt, lambda = z2 + alpha1 and rho_hat = rho - rho_tilde (theta rho = 1).
    const realsymbol z2s("z2");
    const ex V1_in_errors = V1_rate.subs(lambda == z2s + alpha1).subs(rho_hat == rho_true - rho_tilde);
    const ex rho_hat_update = solved(coefficient(V1_in_errors, rho_tilde), 0, rho_hat_rate);
    const ex rho_hat_law = range ? projected(rho_hat_update, rho_hat, rho_low, rho_high) : rho_hat_update;
    const ex V1_closed = expand(V1_in_errors.subs(rho_hat_rate == rho_hat_update));
    if (depends_on(V1_closed, lst{rho_tilde})) throw std::logic_error("rho_tilde is left in dV1/dt");
    // Step 2: d z2/dt along the loop; the requested w = beta u makes it the
    // target, in which the unknown theta and eps appear only as damped terms.
    const ex da_dy = diff(alpha1, y), da_deta = diff(alpha1, ex_to<symbol>(eta)), da_drho = diff(alpha1, ex_to<symbol>(rho_hat));
    const ex z2_rate = lambda_rate - (da_dy * y_rate + da_deta * eta_rate + da_drho * rho_hat_law);
    const ex target = -c2 * z2 - d2 * da_dy * da_dy * z2 - theta_hat * z1 - da_dy * eps - da_dy * theta_tilde * lambda;
    const ex w_solved = solved(z2_rate.subs(theta_true == theta_hat + theta_tilde), target, w);
    // theta_tilde and eps cancel (they are why the target has its last two
    // terms); checked on the expanded form, then dropped from the structured one.
    for (const symbol& unknown : {theta_tilde, eps})
        if (depends_on(expand(w_solved), lst{unknown})) throw std::logic_error("the requested beta u depends on " + unknown.get_name());
    const ex w_law = w_solved.subs(lst{theta_tilde == 0, eps == 0});
    if (depends_on(w_law, lst{theta_true})) throw std::logic_error("the requested beta u depends on theta");
    // Step 3: theta_hat's update makes the coefficient of theta_tilde in dV2/dt vanish.
    const ex V2_rate = V1_closed + z2s * target.subs(lambda == z2s + alpha1) + theta_tilde * (-theta_hat_rate) / gamma_theta +
                       eps * (-k * eps) / (k * d2);
    const ex V2_in_errors = V2_rate.subs(theta_true == theta_hat + theta_tilde);
    const ex theta_hat_update = solved(coefficient(V2_in_errors, theta_tilde), 0, theta_hat_rate).subs(lst{z2s == z2, lambda == lambda});
    const ex theta_hat_law = range ? projected(theta_hat_update, theta_hat, theta_low, theta_high) : theta_hat_update;
    const ex V2_closed = expand(V2_in_errors.subs(theta_hat_rate == theta_hat_update.subs(lambda == z2s + alpha1)));
    if (depends_on(V2_closed, lst{theta_tilde})) throw std::logic_error("theta_tilde is left in dV2/dt");

    // Signals, in the Output.
    auto signal = [&](const std::string& name, const ex& e, const std::string& doc) {
        law.signals.push_back({name, realsymbol(name), e, doc});
        return ex(law.signals.back().symbol);
    };
    signal("z1", z1, "first error: the output");
    signal("alpha1", alpha1, "stabilising function rho_hat abar1, eq. (12)");
    signal("z2", z2, "second error lambda - alpha1, eq. (11)");
    signal("dalpha1_dy", da_dy, "d alpha1 / d y");
    signal("dalpha1_deta", da_deta, "d alpha1 / d eta");
    signal("dalpha1_drho_hat", da_drho, "d alpha1 / d rho_hat");
    signal("x2_hat", eta + theta_hat * lambda + k * y, "estimate of d y/dt, eq. (5) with theta_hat");
    const ex request_w = signal("beta_u", w_law, "requested sum_j beta_j(y) u_j, eq. (21)");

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
    law.states[0].derivative = eta_rate;
    law.states[1].derivative = lambda_rate.subs(w == applied);
    law.states[2].derivative = rho_hat_law;
    law.states[3].derivative = theta_hat_law;

    const std::string position_name = model.states[axis.position].name;
    law.report.push_back({"The plant's form: d" + position_name + "/dt = " + velocity.name + ", d" + velocity.name +
                              "/dt = theta sum_j beta_j(y) u_j with theta = " + to_text(theta) + fmt::format(" = {} (nominal)", theta0) +
                              ". Filters d eta/dt = -k eta - k^2 y, d lambda/dt = -k lambda + sum_j beta_j u_j; then " +
                              velocity.name + " = eta + theta lambda + k y + eps with d eps/dt = -k eps (checked symbolically)." +
                              (axis.neglected.empty() ? "" : " Designed with " + axis.neglected + "."),
                          {}});
    std::vector<std::pair<std::string, ex>> betas;
    for (size_t j = 0; j < m; ++j) betas.push_back({"\\beta_{" + model.inputs[axis.inputs[j]].name + "}", beta[j]});
    law.report.push_back({"Input gains beta_j(y):", betas});
    law.report.push_back({"Update laws, from the coefficients of the estimation errors in dV1/dt and dV2/dt set to zero "
                          "(V1 = z1^2/2 + theta rho_tilde^2/(2 gamma_rho) + eps^2/(2 k d1), V2 = V1 + z2^2/2 + theta_tilde^2/(2 gamma_theta) + eps^2/(2 k d2)):",
                          {{"\\dot{\\hat\\rho}", rho_hat_update}, {"\\dot{\\hat\\theta}", theta_hat_update}}});
    if (range)
        law.report.push_back({fmt::format("Both updates are projected onto [{}, {}] times the nominal values: an update that would "
                                          "take an estimate out stops there.", range->first, range->second),
                              {}});
    law.report.push_back({"With both update laws, dV2/dt (z2 written as a symbol):", {{"\\dot V_2", V2_closed}}});
    return law;
}

}  // namespace ctrlgen
