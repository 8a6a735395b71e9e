// A biased PID on one axis of a coil-pair bearing, the baseline of Sivrioglu
// (2007, section 4): coil currents i0 + i and i0 - i (bias i0, differential
// drive), i = -(kp y + ki integral(y) + kd dy/dt filtered), each coil's current
// clipped to [0, limit]. The inputs are the coils' squared currents (u = i^2),
// as in the zero-bias switching models. Tuning: the gains place the closed
// loop of the model linearised at y = 0 (with the bias), derivative filter
// included, at (s + bandwidth)^3 (s + (filter - 3) bandwidth), the filter's
// pole at filter * bandwidth; or `gains` as given. Method `biased_pid`, and
// `pid` with this method's keys (synthesis/pid.cpp tells them apart).
#include "spec/parse.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/zero_test.hpp"
#include "synthesis/axis.hpp"
#include "synthesis/keys.hpp"
#include "synthesis/methods.hpp"
#include "synthesis/pid.hpp"

#include <fmt/format.h>

#include <cmath>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// The rotor's acceleration with the coil pair's currents i0 + i and i0 - i, and
// its linearisation at y = 0, i = 0: d2y/dt2 = k_x y + k_i i.
struct CoilPairLinearisation {
    realsymbol i{"i"};  // the differential current
    ex acceleration;    // over the model's parameters, y and i
    lst zero;           // y = 0, i = 0
    double k_i = 0, k_x = 0;
};
CoilPairLinearisation coil_pair_linearisation(const ControllerKeys& keys, const Axis& axis, double i0) {
    CoilPairLinearisation lin;
    const realsymbol y = axis.y;
    const realsymbol& i = lin.i;
    lin.acceleration = axis.drift + axis.gains[0] * pow(i0 + i, 2) + axis.gains[1] * pow(i0 - i, 2);
    const ex a = lin.acceleration.subs(keys.model().parameter_values());
    lin.zero.append(y == 0);
    lin.zero.append(i == 0);
    lin.k_i = to_double(diff(a, i), lin.zero);
    lin.k_x = to_double(diff(a, y), lin.zero);
    if (std::abs(to_double(a, lin.zero)) > 1e-9 * std::abs(lin.k_i))
        keys.fail("the bias alone must not accelerate the rotor at y = 0 (an unbalanced pair)");
    if (lin.k_i == 0) keys.fail("the differential current does not act at y = 0");
    // i > 0 energises the first input's coil more: the gains below carry
    // k_i's sign, so the law pushes the right way whichever coil that is.
    return lin;
}

// kp, ki, kd as given (`gains`) or placed from `bandwidth` (omega > 0 then),
// and the derivative filter's pole.
struct BiasedPidGains {
    double kp = 0, ki = 0, kd = 0;
    double omega = 0;        // the bandwidth the gains were placed at, 0 for given gains
    double filter_rate = 0;  // the derivative filter's pole [1/s]
};
BiasedPidGains biased_pid_gains(const ControllerKeys& keys, double k_i, double k_x) {
    BiasedPidGains gains;
    // The names of the formulas below, bound to the fields they compute.
    double& kp = gains.kp;
    double& ki = gains.ki;
    double& kd = gains.kd;
    double& omega = gains.omega;
    const double filter = [&] {
        const Value* v = keys.get("filter");
        const double x = v ? keys.number(*v, "filter") : 10.0;
        if (v && !(x > 0)) keys.fail(*v, "filter", "must be positive");
        return x;
    }();
    if (const Value* g = keys.get("gains")) {
        if (keys.get("bandwidth")) keys.fail(*g, "gains", "give `gains` or `bandwidth`, not both");
        const PidGains given = read_pid_gains(keys, *g);
        kp = given.kp;
        ki = given.ki;
        kd = given.kd;
    } else {
        const Value* b = keys.get("bandwidth");
        if (!b) keys.fail("missing key `bandwidth` (rad/s) or `gains`");
        omega = keys.number(*b, "bandwidth");
        if (!(omega > 0)) keys.fail(*b, "bandwidth", "must be positive");
        // With the derivative filter F = filter * bandwidth the loop is of
        // fourth order, s (s + F)(s^2 - k_x) + k_i ((kp s + ki)(s + F) + kd F s^2);
        // the gains make it (s + omega)^3 (s + F - 3 omega).
        const double F = filter * omega, p4 = F - 3 * omega, w3 = omega * omega * omega;
        if (!(p4 > 0)) keys.fail("`filter` must exceed 3: the derivative filter must be faster than the loop");
        ki = w3 * p4 / (k_i * F);
        kp = (w3 + 3 * omega * omega * p4 + k_x * F - k_i * ki) / (k_i * F);
        kd = (3 * omega * omega + 3 * omega * p4 + k_x - k_i * kp) / (k_i * F);
    }
    gains.filter_rate = omega > 0 ? filter * omega : filter;
    return gains;
}

// Placed gains are numbers of the linearisation at the spec's values: the
// parameters k_x and k_i depend on, and those `neglect` set to 0, are
// design-time. Given gains depend on none (the law reads no parameter).
void add_design_time_parameters(const Model& model, const Axis& axis, const CoilPairLinearisation& lin, Law& law) {
    const ex k_i_of = diff(lin.acceleration, lin.i).subs(lin.zero), k_x_of = diff(lin.acceleration, axis.y).subs(lin.zero);
    for (const Parameter& q : model.parameters)
        if (!vanishes(diff(k_i_of, q.symbol)) || !vanishes(diff(k_x_of, q.symbol)))
            add_design_time(law, q, q.value,
                            fmt::format("in the linearisation d2y/dt2 = k_x y + k_i i (k_x = {:.6g}, k_i = {:.6g}) that kp, ki "
                                        "and kd were placed on",
                                        lin.k_x, lin.k_i));
    for (size_t q : axis.neglected_parameters)
        add_design_time(law, model.parameters[q], 0,
                        "neglected (`neglect`): 0 in the model the gains were placed on");
}

}  // namespace

Law biased_pid(const Model& model, const ControllerRequest& request, Analyses&) {
    const ControllerKeys keys(model, request, {"output", "inputs", "neglect", "bias", "bandwidth", "filter", "gains", "current_limit"});
    const Axis axis = read_axis(keys);
    if (axis.chain.size() != 2)
        keys.fail("a position and its velocity: the inputs must drive d" + model.states[axis.velocity].name + "/dt (relative degree 2)");
    if (axis.inputs.size() != 2) keys.fail("a coil pair: the law drives two inputs (the squared coil currents); name them with `inputs`");

    const double i0 = [&] {
        const Value* v = keys.get("bias");
        if (!v) keys.fail("missing key `bias` (the bias current i0, A)");
        const double x = keys.number(*v, "bias");
        if (!(x > 0)) keys.fail(*v, "bias", "must be positive");
        return x;
    }();
    const Value* limit_value = keys.get("current_limit");
    if (!limit_value) keys.fail("missing key `current_limit` (the largest coil current, A)");
    const double limit = keys.number(*limit_value, "current_limit");
    if (!(limit >= 2 * i0)) keys.fail(*limit_value, "current_limit", fmt::format("must be at least twice the bias ({})", 2 * i0));

    const CoilPairLinearisation lin = coil_pair_linearisation(keys, axis, i0);
    const BiasedPidGains gains = biased_pid_gains(keys, lin.k_i, lin.k_x);
    const double kp = gains.kp, ki = gains.ki, kd = gains.kd, omega = gains.omega, filter_rate = gains.filter_rate;
    const double k_i = lin.k_i, k_x = lin.k_x;
    const realsymbol y = axis.y;

    Law law = axis_law(keys, axis, fmt::format("biased PID, currents i0 +- i with i0 = {} A", i0));
    if (omega > 0) add_design_time_parameters(model, axis, lin, law);
    auto parameter = [&](const std::string& name, double value, const std::string& doc) { return add_parameter(law, name, value, doc); };
    const ex kp_s = parameter("kp", kp, "proportional gain [A/m]");
    const ex ki_s = parameter("ki", ki, "integral gain [A/(m s)]");
    const ex kd_s = parameter("kd", kd, "derivative gain [A s/m]");
    const ex rate = parameter("filter_rate", filter_rate, "pole of the derivative filter [1/s]");
    const ex bias = parameter("bias", i0, "bias current i0 [A], positive");
    const ex i_max = parameter("current_limit", limit, "largest coil current [A], at least 2 bias (the modes' order assumes it)");
    const ex integral = add_state(law, "integral", 0, "integral of y [m s]");
    law.states[0].derivative = y;
    law.states[0].integrates = true;  // held while a coil is at its limit (anti-windup)
    const ex derivative =
        add_derivative_filter(law, y, rate, 0, "y low-passed at filter_rate: the derivative is filter_rate (y - filtered)");
    law.signals.push_back({"y_rate", realsymbol("y_rate"), derivative, "filtered dy/dt"});
    law.signals.push_back({"i", realsymbol("i"), -(kp_s * y + ki_s * integral + kd_s * law.signals[0].symbol), "differential current [A]"});
    const ex di = law.signals[1].symbol;
    auto currents = [&](const ex& first, const ex& second) { return std::vector<ex>{pow(first, 2), pow(second, 2)}; };
    law.modes = {
        {"first_limited", {di >= i_max - bias}, currents(i_max, 0), "first coil at the current limit, second off", true},
        {"first_only", {di >= bias}, currents(bias + di, 0), "second coil's current i0 - i would be negative: off"},
        {"both", {di > -bias}, currents(bias + di, bias - di), "currents i0 + i and i0 - i"},
        {"second_only", {di > bias - i_max}, currents(0, bias - di), "first coil off"},
        {"second_limited", {}, currents(0, i_max), "second coil at the current limit, first off", true},
    };
    // i_max - bias >= bias > -bias >= bias - i_max while i_max >= 2 bias > 0 (checked above for the
    // spec's values; the Gains' comment asks it of values set at run time).
    law.nested_guards = true;
    law.report.push_back({fmt::format("Linearised at y = 0 with the bias{}: d2y/dt2 = {} y + {} i. ",
                                      axis.neglected.empty() ? "" : " and " + axis.neglected, k_x, k_i) +
                              (omega > 0 ? fmt::format("Gains for the closed loop (s + {})^3 (s + {}) with the derivative filter at {} 1/s: "
                                                       "kp = {}, ki = {}, kd = {}.", omega, filter_rate - 3 * omega, filter_rate, kp, ki, kd)
                                         : fmt::format("Gains as given: kp = {}, ki = {}, kd = {}.", kp, ki, kd)),
                          {}});
    return law;
}

}  // namespace ctrlgen
