// A PID on one output of any plant: a level, a speed, a temperature.
//     u = offset + kp e + ki integral(e) - kd dy_f/dt,   e = y_d - y,
// y_f the measurement low-passed at the filter's time constant Tf (the
// derivative on the measurement: a step of the set point kicks nothing) or,
// with `derivative_on = "error"`, kd de_f/dt. A zero gain leaves its term
// and its state out: [kp, ki, 0] is a PI, [kp, 0, kd] a PD.
//
// The controller's states obey z' = A z + B w with numbers A, B (Tf is a
// design constant) and w = (y, y_d) held over the control period, so the
// emitter's prepare() discretises them exactly (a zero-order hold) for the
// period step() is called with. The integral has integral action: while u
// is clamped to its [[input]] range it holds (conditional integration), so it
// does not wind up, and u leaves the limit without a bump.
//
// The direction of the loop is the sign of the high-frequency gain
// L_g L_f^(r-1) h at the operating point (r the relative degree of y in u):
// gains of the other sign would drive y away from its set point, and are
// refused.
//
// With the keys of the bearing's coil pair (`bias`, `current_limit`, ...),
// method `pid` is that PID, synthesis/biased_pid.cpp, as before.
#include "synthesis/pid.hpp"

#include "analysis/equilibrium.hpp"
#include "analysis/relative_degree.hpp"
#include "analysis/zero_dynamics.hpp"
#include "spec/parse.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "synthesis/methods.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace ctrlgen {

using namespace GiNaC;

PidGains read_pid_gains(const ControllerKeys& keys, const Value& gains) {
    if (gains.kind != Value::Kind::array || gains.items.size() != 3) keys.fail(gains, "gains", "[kp, ki, kd]");
    return {keys.number(gains.items[0], "gains"), keys.number(gains.items[1], "gains"), keys.number(gains.items[2], "gains")};
}

ex add_derivative_filter(Law& law, const ex& input, const ex& rate, double initial, const std::string& doc) {
    const ex filtered = add_state(law, "filtered", initial, doc);
    const ex derivative = rate * (input - filtered);
    law.states.back().derivative = derivative;
    return derivative;
}

namespace {

// The keys only the coil pair's PID has: a `pid` with any of them is that one.
const std::vector<std::string> kBiasedPairKeys = {"bias", "current_limit", "bandwidth", "filter", "neglect", "inputs"};

// The index among `names` that `key` names; without the key, the only one.
size_t chosen(const ControllerKeys& keys, const std::string& key, const std::vector<std::string>& names,
              const std::string& what, const std::string& role) {
    const Value* v = keys.get(key);
    if (!v) {
        if (names.size() != 1)
            keys.fail(fmt::format("the model has {} {}s: name the one the PID {} with `{}`", names.size(), what, role, key));
        return 0;
    }
    const std::string name = keys.string(*v, key);
    const auto it = std::find(names.begin(), names.end(), name);
    if (it == names.end()) keys.fail(*v, key, "unknown " + what + " `" + name + "`");
    return static_cast<size_t>(it - names.begin());
}

// "L_g h", "L_g L_f h", "L_g L_f^2 h": the high-frequency gain of relative degree r.
std::string high_frequency_gain(int r) {
    return r == 1 ? "L_g h" : r == 2 ? "L_g L_f h" : fmt::format("L_g L_f^{} h", r - 1);
}

// A unit as a factor: "(rad/s)", "m".
std::string grouped(const std::string& unit) {
    return unit.find_first_of("/ *") == std::string::npos ? unit : "(" + unit + ")";
}

// The [unit] of a gain from y to u, "u per y" times `extra` ("s": per y s); "" when a unit is not given.
std::string gain_unit(const std::string& u, const std::string& y, const std::string& extra) {
    if (u.empty() || y.empty()) return "";
    return " [" + u + " per " + (extra.empty() ? y : "(" + grouped(y) + (extra[0] == '/' ? "" : " ") + extra + ")") + "]";
}

// How the input acts on the output: y's relative degree in u alone and its
// high-frequency gain L_g L_f^(r-1) h. Refused where u acts on no derivative of y.
struct Action {
    int degree = 0;
    ex gain;
};

Action action_on(const ControllerKeys& keys, size_t output, size_t input) {
    const Model& model = keys.model();
    const unsigned n = static_cast<unsigned>(model.states.size());
    matrix g(n, 1);
    for (unsigned i = 0; i < n; ++i) g(i, 0) = model.g(i, static_cast<unsigned>(input));
    const OutputDegree degree = relative_degree(model.outputs[output].expr, model.f, g, model.state_symbols());
    if (!degree.relative_degree) {
        const std::string what = "output `" + model.outputs[output].name + "` does not respond to input `" +
                                 model.inputs[input].name + "`: L_g L_f^k h vanishes for every k (" + degree.diagnostic +
                                 "), so u acts on no derivative of y and no PID on u can move it: choose another output or input";
        if (const Value* v = keys.get("output")) keys.fail(*v, "output", what);
        keys.fail(what);
    }
    return {*degree.relative_degree, degree.lg_lf[0]};
}

// The derivative filter's time constant: `filter_time`, or Td/N with Td = |kd/kp| and N = `filter_n` (10).
double filter_time(const ControllerKeys& keys, const PidGains& gains) {
    const Value* time = keys.get("filter_time");
    const Value* divisor = keys.get("filter_n");
    if (gains.kd == 0) {
        if (time) keys.fail(*time, "filter_time", "the derivative gain kd is 0: there is no derivative to filter");
        if (divisor) keys.fail(*divisor, "filter_n", "the derivative gain kd is 0: there is no derivative to filter");
        return 0;
    }
    if (time && divisor) keys.fail(*divisor, "filter_n", "give `filter_time` or `filter_n`, not both");
    if (time) {
        const double t = keys.number(*time, "filter_time");
        if (!(t > 0)) keys.fail(*time, "filter_time", "must be positive (the derivative filter's time constant, s)");
        return t;
    }
    const double n = divisor ? keys.number(*divisor, "filter_n") : 10.0;
    if (divisor && !(n > 0)) keys.fail(*divisor, "filter_n", "must be positive (Tf = Td/N with the derivative time Td = kd/kp)");
    if (gains.kp == 0) keys.fail(*keys.get("gains"), "gains", "with kp = 0 the derivative time kd/kp is undefined: give the filter's time constant `filter_time`");
    return std::fabs(gains.kd / gains.kp) / n;
}

// The operating point the law holds y at: x*, u* with y = y*.
struct OperatingPoint {
    Equilibrium equilibrium;
    double set_point = 0;
    double gain = 0;  // L_g L_f^(r-1) h at x*
};

OperatingPoint operating_point(const ControllerKeys& keys, const OutputDegree& output, const Action& action, bool tracking) {
    const Model& model = keys.model();
    OperatingPoint op;
    op.set_point = tracking ? round_to_digits(default_set_point(model, {output})[0], 12) : 0.0;
    op.equilibrium = find_equilibrium(model, {output.h}, {op.set_point}, false);
    if (!op.equilibrium.found) return op;
    lst at = model.parameter_values();
    for (size_t i = 0; i < model.states.size(); ++i) at.append(model.states[i].symbol == op.equilibrium.x[i]);
    op.gain = round_to_digits(to_double(action.gain, at), 12);
    return op;
}

// Gains of the sign of the high-frequency gain, or refused naming the one at fault.
void check_direction(const ControllerKeys& keys, const PidGains& gains, const Action& action, const OperatingPoint& op,
                     const std::string& y, const std::string& u) {
    const Value& at = *keys.get("gains");
    const std::string point = equilibrium_text(keys.model(), op.equilibrium);
    const std::string b = high_frequency_gain(action.degree);
    if (op.gain == 0)
        keys.fail(at, "gains", fmt::format("`{}` does not act on `{}` at the operating point ({}): {} = {} vanishes there, "
                                           "so a PID on `{}` cannot hold `{}` at {}", u, y, point, b, to_text(action.gain), u, y,
                                           op.set_point));
    for (const auto& [name, value] : {std::pair{"kp", gains.kp}, std::pair{"ki", gains.ki}, std::pair{"kd", gains.kd}})
        if (value != 0 && (value > 0) != (op.gain > 0))
            keys.fail(at, "gains",
                      fmt::format("{} = {} has the wrong sign: at the operating point ({}) the high-frequency gain {} = {} is {}, "
                                  "so raising `{}` {} d{}{}/dt{} and the gains must be {} (a {}-acting loop); with {} = {} the "
                                  "loop would drive `{}` away from its set point",
                                  name, value, point, b, stable_text(op.gain), op.gain > 0 ? "positive" : "negative", u,
                                  op.gain > 0 ? "raises" : "lowers", action.degree > 1 ? fmt::format("^{} ", action.degree) : "", y,
                                  action.degree > 1 ? fmt::format("^{}", action.degree) : "", op.gain > 0 ? ">= 0" : "<= 0",
                                  op.gain > 0 ? "direct" : "reverse", name, value, y));
}

// A single-input plant's zero dynamics with y held at the set point: where
// they are unstable (non-minimum phase) a PID's high gain destabilises the
// plant, and a low one is all it can use; the engineer should know.
void warn_of_zero_dynamics(Law& law, const Model& model, size_t output, double set_point, Analyses& analyses) {
    if (model.inputs.size() != 1) return;  // the analysis holds y with every input; the PID drives one
    const Derivation& d = analyses.derivation({output});
    if (!d.outputs[0].relative_degree || d.decoupling.singular_everywhere) return;
    const ZeroDynamicsVerdict verdict = d.zero_dynamics.set_point == std::vector<double>{set_point}
                                            ? d.zero_dynamics
                                            : judge_zero_dynamics(model, d.outputs, d.decoupling, d.normal_form, {set_point});
    if (verdict.kind == ZeroDynamicsKind::unstable)
        law.warnings.push_back("`" + model.outputs[output].name + "` is a non-minimum-phase output (" + verdict.verdict +
                               "): a PID on it holds the plant only with low gains, if at all; check the closed loop");
}

// The derivation report's paragraphs.
void report(Law& law, const Model& model, const std::string& y, const std::string& u, const Action& action,
            const OperatingPoint& op, const PidGains& gains, double tf, bool on_error, size_t input) {
    const bool tracking = !law.references.empty();
    law.report.push_back({fmt::format("A {} on the output `{}` driving the input `{}`, e = {} - {} ({}).",
                                      law.doc.substr(0, law.doc.find(' ')), y, u, tracking ? "y_d" : "0", y,
                                      tracking ? "y_d the reference r." + y + "[0], the set point" : "regulation to y = 0"),
                          {}});
    law.report.push_back({fmt::format("`{}` has relative degree {} in `{}`: the high-frequency gain is {} = ", y, action.degree, u,
                                      high_frequency_gain(action.degree)) +
                              to_text(action.gain) +
                              (op.equilibrium.found
                                   ? fmt::format(", {} at the operating point ({}): a {}-acting loop, the gains of its sign.",
                                                 stable_text(op.gain), equilibrium_text(model, op.equilibrium),
                                                 op.gain > 0 ? "direct" : "reverse")
                                   : ". No operating point was found, so the gains' signs are not checked."),
                          {}});
    if (gains.kd != 0)
        law.report.push_back({fmt::format("The derivative is taken on the {} through a first-order filter of time constant Tf = {} s: "
                                          "d{}_f/dt = ({} - {}_f)/Tf{}.",
                                          on_error ? "error" : "measurement (a step of the set point does not kick u)", tf,
                                          on_error ? "e" : y, on_error ? "e" : y, on_error ? "e" : y,
                                          gains.kp != 0 ? fmt::format(", N = Td/Tf = {}", std::fabs(gains.kd / gains.kp) / tf) : ""),
                              {}});
    std::string holds;
    if (gains.ki != 0) holds = "integral+ = integral + dt e";
    if (gains.kd != 0)
        holds += std::string(holds.empty() ? "" : ", ") + "filtered+ = exp(-dt/Tf) filtered + (1 - exp(-dt/Tf)) " + (on_error ? "e" : y);
    if (!holds.empty())
        law.report.push_back({"prepare(memory, dt) discretises the controller's states exactly for the period dt (a zero-order "
                              "hold: the measurement and the reference held over the period): " + holds + ".",
                              {}});
    const Variable& in = model.inputs[input];
    if (gains.ki == 0) {
        law.report.push_back({"No integral term: nothing winds up at the input's limits, and the loop keeps a steady error "
                              "wherever the offset is not the input that holds the set point.",
                              {}});
        return;
    }
    law.report.push_back({in.range
                              ? fmt::format("Anti-windup: while `{}` is clamped to its range [{}, {}] the integral holds "
                                            "(conditional integration), so it leaves the limit as soon as the error turns, "
                                            "without a bump. A fault leaves the memory as it was.", u, in.range->first, in.range->second)
                              : fmt::format("`{}` has no range in the spec: nothing for the integral to wind up against (give "
                                            "its [[input]] a `range` for anti-windup).", u),
                          {}});
}

// What the keys ask for.
struct PidRequest {
    size_t output = 0, input = 0;  // indices into model.outputs, model.inputs
    PidGains gains;
    double filter_time = 0;        // Tf [s], 0 without a derivative term
    bool on_error = false, tracking = false;
};

PidRequest read_request(const ControllerKeys& keys) {
    const Model& model = keys.model();
    std::vector<std::string> outputs, inputs;
    for (const Output& o : model.outputs) outputs.push_back(o.name);
    for (const Variable& u : model.inputs) inputs.push_back(u.name);
    PidRequest request;
    request.output = chosen(keys, "output", outputs, "output", "measures");
    request.input = chosen(keys, "input", inputs, "input", "drives");
    const Value* gains = keys.get("gains");
    if (!gains) keys.fail("missing key `gains` ([kp, ki, kd]; a zero leaves its term out: [kp, ki, 0] is a PI, [kp, 0, kd] a PD)");
    request.gains = read_pid_gains(keys, *gains);
    const PidGains& g = request.gains;
    if (g.kp == 0 && g.ki == 0 && g.kd == 0) keys.fail(*gains, "gains", "all three gains are 0: no control");
    request.filter_time = filter_time(keys, g);
    if (const Value* v = keys.get("derivative_on")) {
        const std::string on = keys.string(*v, "derivative_on");
        if (on != "measurement" && on != "error")
            keys.fail(*v, "derivative_on", "must be \"measurement\" (the default: no kick at a step of the set point) or \"error\"");
        if (g.kd == 0) keys.fail(*v, "derivative_on", "the derivative gain kd is 0: there is no derivative term");
        request.on_error = on == "error";
    }
    request.tracking = keys.flag("tracking");
    return request;
}

// The warnings of a loop the PID may not hold, and the check of its direction.
void judge_loop(const ControllerKeys& keys, Law& law, const PidRequest& pid, const Action& action, const OperatingPoint& op,
                Analyses& analyses) {
    const Model& model = keys.model();
    const std::string& y = model.outputs[pid.output].name;
    const std::string& u = model.inputs[pid.input].name;
    if (op.equilibrium.found)
        check_direction(keys, pid.gains, action, op, y, u);
    else
        law.warnings.push_back(fmt::format("no operating point with `{}` = {} was found ({}): the offset is 0 and the gains' signs "
                                           "are not checked against the high-frequency gain {}",
                                           y, op.set_point, op.equilibrium.diagnostic, high_frequency_gain(action.degree)));
    if (action.degree >= 3)
        law.warnings.push_back(fmt::format("`{}` has relative degree {} in `{}`: the PID sees its error and one filtered derivative, "
                                           "while the plant integrates {} times, so only gentle gains hold the loop; check its poles",
                                           y, action.degree, u, action.degree));
    warn_of_zero_dynamics(law, model, pid.output, op.set_point, analyses);
}

// The law's gains, states, signals and its one mode: u = offset + kp e + ki integral -+ kd d/dt.
void add_terms(Law& law, const Model& model, const PidRequest& pid, const OperatingPoint& op, const realsymbol& y) {
    const Output& measured = model.outputs[pid.output];
    const std::string& uu = model.inputs[pid.input].unit;
    const std::string& yu = measured.unit;
    const PidGains& g = pid.gains;
    const ex y_d = pid.tracking ? ex(add_reference(law, model, measured.name, 0).derivatives[0]) : ex(0);
    law.signals.push_back({"error", realsymbol("error"), y_d - y, "control error y_d - " + measured.name});
    const ex error = law.signals.back().symbol;
    const double offset = op.equilibrium.found ? round_to_digits(op.equilibrium.u[pid.input], 12) : 0.0;
    ex u = add_parameter(law, "offset", offset,
                         "u at the operating point, where the error and the integral are 0" + (uu.empty() ? "" : " [" + uu + "]"));
    if (g.kp != 0) u += add_parameter(law, "kp", g.kp, "proportional gain" + gain_unit(uu, yu, "")) * error;
    if (g.ki != 0) {
        const ex ki = add_parameter(law, "ki", g.ki, "integral gain" + gain_unit(uu, yu, "s"));
        const ex integral = add_state(law, "integral", 0, "integral of the error" + (yu.empty() ? "" : " [" + grouped(yu) + " s]"));
        law.states.back().derivative = error;
        law.states.back().integrates = true;  // held while u is at its limit (anti-windup)
        u += ki * integral;
    }
    if (g.kd != 0) {
        const ex kd = add_parameter(law, "kd", g.kd, "derivative gain" + gain_unit(uu, yu, "/s"));
        // A number, not a gain: the states' rates then have numbers for coefficients, which the
        // emitter's prepare() discretises exactly.
        const ex rate = ex(1.0 / pid.filter_time);
        const std::string of = pid.on_error ? "the error" : measured.name;
        // The filter starts at 0, as the integral does (and the bearing's PID's filter): the
        // memory's defaults do not depend on the spec's [operating_point], a hint for the analysis.
        // A law started elsewhere than y = 0 sets memory.filtered = y first (docs/spec-format.md).
        const ex input = pid.on_error ? error : ex(y);
        add_derivative_filter(law, input, rate, 0.0,
                              fmt::format("{} low-passed with the time constant Tf = {} s: its filtered derivative is ({} - "
                                          "filtered)/Tf", of, pid.filter_time, pid.on_error ? "error" : measured.name));
        // The difference first, then the scaling: input - filtered is exact in floating point where
        // the two are close (they are, but for a jump), and the filter's large 1/Tf multiplies it
        // instead of multiplying each (100 y - 100 filtered rounds 100 y).
        law.signals.push_back({"deviation", realsymbol("deviation"), input - law.states.back().symbol,
                               (pid.on_error ? std::string("error") : measured.name) + " - filtered: what the filter has not followed yet"});
        law.signals.push_back({"derivative", realsymbol("derivative"), rate * law.signals.back().symbol, "filtered d/dt of " + of});
        u += (pid.on_error ? 1 : -1) * kd * law.signals.back().symbol;
    }
    law.modes.push_back({"automatic", {}, {u}, law.doc});
}

Law pid_on_output(const Model& model, const ControllerRequest& request, Analyses& analyses) {
    const ControllerKeys keys(model, request, {"output", "input", "gains", "filter_time", "filter_n", "derivative_on", "tracking"});
    const PidRequest pid = read_request(keys);
    const Output& measured = model.outputs[pid.output];
    const Variable& driven = model.inputs[pid.input];
    const Action action = action_on(keys, pid.output, pid.input);
    OutputDegree output;
    output.h = measured.expr;
    const OperatingPoint op = operating_point(keys, output, action, pid.tracking);

    Law law;
    law.name = request.name;
    law.method = request.method;
    const PidGains& g = pid.gains;
    law.doc = fmt::format("{}{}{} on `{}` driving `{}`", g.kp != 0 ? "P" : "", g.ki != 0 ? "I" : "", g.kd != 0 ? "D" : "",
                          measured.name, driven.name);
    law.reads_outputs = true;
    const realsymbol y(measured.name);
    law.measurements.push_back(Variable{measured.name, y, measured.unit, "measured output", measured.where, std::nullopt});
    law.plant_inputs.push_back(driven.name);
    law.plant_input_symbols.push_back(driven.symbol);
    judge_loop(keys, law, pid, action, op, analyses);
    add_terms(law, model, pid, op, y);
    if (op.equilibrium.found) {
        // The offset and the signs' check were computed at the operating point with the spec's values.
        lst used;
        for (unsigned i = 0; i < model.states.size(); ++i)
            used.append(model.f(i, 0)).append(model.g(i, static_cast<unsigned>(pid.input)));
        used.append(measured.expr);
        for (const Parameter& q : model.parameters)
            if (depends_on(used, lst{q.symbol}))
                add_design_time(law, q, q.value,
                                "in the operating point (" + equilibrium_text(model, op.equilibrium) +
                                    ") whose input is the default offset and where the gains' signs were checked");
    }
    report(law, model, measured.name, driven.name, action, op, g, pid.filter_time, pid.on_error, pid.input);
    return law;
}

}  // namespace

namespace {

// A refusal of the coil pair's PID that `pid` chose by a key: the message
// says so, for a user who meant a PID on any output.
struct RefusedAsBiasedPid : SpecError {
    explicit RefusedAsBiasedPid(const std::string& located) : SpecError(located) {}
};

}  // namespace

Law pid(const Model& model, const ControllerRequest& request, Analyses& analyses) {
    for (const std::string& key : kBiasedPairKeys)
        if (request.keys.find(key)) {
            try {
                return biased_pid(model, request, analyses);
            } catch (const SpecError& e) {
                throw RefusedAsBiasedPid(std::string(e.what()) + " (method `pid` with the key `" + key +
                                         "` is the coil pair's biased PID, `biased_pid`; a PID on any output takes `gains` and "
                                         "none of " + one_of(kBiasedPairKeys) + ")");
            }
        }
    return pid_on_output(model, request, analyses);
}

}  // namespace ctrlgen
