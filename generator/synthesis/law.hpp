// The Law: what every synthesis method produces and the emitter consumes, the
// only thing both sides know. A law reads measurements, its own parameters and
// its own states; computes named signals in order; takes its decisions in
// order; picks the first mode whose guards all hold (the last mode has none);
// and yields one expression per output in that mode. Controller-state derivatives make it a dynamic law; a
// law that switches with hysteresis remembers its mode between calls.
#pragma once

#include "analysis/zero_dynamics.hpp"
#include "spec/model.hpp"

#include <ginac/ginac.h>

#include <complex>
#include <optional>
#include <string>
#include <vector>

namespace ctrlgen {

struct LawParameter {
    std::string name;
    GiNaC::realsymbol symbol;
    double value = 0;
    std::string doc;
};

// A named intermediate value; its expression may use earlier signals. A
// signal in the Output is computed on every call; one that is not is only a
// name for a subexpression, computed where a guard or decision reads it (a
// decision evaluates its relations one by one, so that is often never).
struct Signal {
    std::string name;
    GiNaC::realsymbol symbol;
    GiNaC::ex expr;
    std::string doc;
    bool in_output = true;
    // Held over a control period, as the inputs the law applies are: the
    // controller's states read it (the new input of a dynamic extension's
    // integrators), and step() advances them with its value at the start of
    // the period, so integrators of it advance exactly. In the Output and in
    // the Control that control() and step() return.
    bool held = false;
};

// A yes/no the modes' guards can test (`is_true`): true when any clause
// holds, a clause when all its relations hold. Relations are evaluated in
// order and only as far as needed, so a clause should test the cheap ones
// first. May read signals and earlier decisions.
struct Decision {
    std::string name;
    GiNaC::realsymbol symbol;
    std::vector<std::vector<GiNaC::ex>> clauses;
    std::string doc;
};
// The guard that holds when the decision is yes (its symbol is 1 then, 0 otherwise).
inline GiNaC::ex is_true(const Decision& d) { return d.symbol == 1; }

// A state of a dynamic law (a filter, an observer, a parameter estimate). Its
// derivative may read the measurements, the law's states and parameters, its
// signals, and the inputs the law applies (Law::plant_input_symbols): the
// generated step() holds u over a control period, as the plant sees it.
struct ControllerState {
    std::string name;
    GiNaC::realsymbol symbol;
    double initial = 0;
    GiNaC::ex derivative;
    std::string doc;
    // Integral action (an integrator of an error, a parameter estimate): the
    // state holds while an input is at its limit, so that it does not wind
    // up (conditional integration; docs/spec-format.md, "Input limits").
    bool integrates = false;
};

// A trajectory a tracking law follows (`tracking = true`): the desired value
// of one output and its derivatives up to the output's relative degree, which
// the caller passes (the generated Reference<Scalar>, a field per output,
// entry k the k-th derivative). All zero is regulation to y = 0.
struct Reference {
    std::string output;                          // the output's name: the field's
    std::vector<GiNaC::realsymbol> derivatives;  // y_d, dy_d/dt, ..., d^r y_d/dt^r
    std::string unit;                            // the output's, for the field's comment
};

struct Mode {
    std::string name;
    std::vector<GiNaC::ex> guards;   // relationals that must all hold; empty for the last mode
    std::vector<GiNaC::ex> outputs;  // one per Law::plant_inputs
    std::string doc;
    bool limited = false;            // the method's own mode with an input at its limit (anti-windup holds)
};

// The range an input of the law is saturated to (the model's [[input]]
// range), as the law's parameters low and high (in Gains, changeable).
struct InputRange {
    GiNaC::ex low, high;
};

// A model parameter whose value the method used at generation time (the
// numbers of a linear design, the gains placed on a linearisation, the start
// of an estimate): the law's code does not read it, so a change of its
// `Params` field changes nothing in the law. The emitter states it in the
// controller's header and derivation.md and checks it in design_matches().
struct DesignTimeParameter {
    std::string name;   // the model parameter's
    double value = 0;   // the value the design used (the spec's, a `design` point's, 0 where neglected)
    std::string why;    // what was computed with it: "the rotor's B and P were computed with m = 10.78"
};

// A paragraph of the derivation report: text, then equations `lhs = rhs`
// (lhs in LaTeX, rhs printed by the emitter).
struct ReportItem {
    std::string text;
    std::vector<std::pair<std::string, GiNaC::ex>> equations;
};

// One choice of outputs a law holds at their set point by linearisation, for
// the pipeline's guard (pipeline.cpp): the analysis' verdict on their zero
// dynamics at the equilibrium, and the factor the law's singular band
// surrounds for them (0 when it has no band).
struct HeldOutputs {
    std::string what;                 // "outputs y1, y2", "flat outputs (x1, x3)"
    ZeroDynamicsVerdict zero_dynamics;
    GiNaC::ex band_factor = 0;
    double band_epsilon = 0;
};

// The closed loop linearised at the equilibrium a linear design holds (lqr,
// pole_placement): analyze and derivation.md list its eigenvalues.
struct LinearisedClosedLoop {
    std::string at;         // the equilibrium, as equilibrium_text() writes it
    bool discrete = false;  // eigenvalues z of Ad - Bd K for `period`, else s of A - B K
    double period = 0;
    std::vector<std::complex<double>> eigenvalues;  // largest real part first
};

struct Law {
    std::string name;                // the controller's name
    std::string method;
    std::string doc;
    std::vector<Variable> measurements;   // what the law reads of the plant
    std::vector<LawParameter> parameters; // gains and design constants, spec values as defaults
    std::vector<ControllerState> states;
    std::vector<Reference> references;    // empty: the law regulates to y = 0
    std::vector<Signal> signals;
    std::vector<Decision> decisions;
    std::vector<Mode> modes;
    std::vector<std::string> plant_inputs;  // what the law computes: the plant's inputs, by name
    // Per output, the range every mode's value is clamped to (after the fault
    // test); a mode whose value was clamped is reported as <mode>_saturated.
    std::vector<std::optional<InputRange>> input_ranges;
    std::vector<GiNaC::realsymbol> plant_input_symbols;  // their symbols, which the states' derivatives read
    // The law measures the plant's outputs y = h(x) (output feedback) rather
    // than its states; `measurements` are then the outputs, in model order.
    bool reads_outputs = false;
    std::vector<ReportItem> report;       // for derivation.md
    // What the guard judges; empty for methods that do not linearise outputs.
    std::vector<HeldOutputs> held_outputs;
    bool accepts_unstable_zero_dynamics = false;  // zero_dynamics = "accept_unstable"
    // What the guard warns of (unstable zero dynamics accepted, marginal ones,
    // a band around the operating point): on stderr, in the header's comment
    // and in derivation.md.
    std::vector<std::string> warnings;
    // The model parameters the law was designed with but does not read, in
    // the model's order (synthesise() sorts them; add_design_time() adds one).
    std::vector<DesignTimeParameter> design_time;
    // A Lyapunov function the design guarantees, when the method has one (for
    // tests): per mode, V and its rate along the closed loop in closed form,
    // in the plant's states, the law's states and parameters.
    std::vector<GiNaC::ex> lyapunov, lyapunov_rate;
    // How exactly lyapunov_rate is dV/dt, which synthesise() checks
    // (synthesis/lyapunov_check.hpp): 0, identically; else V's numbers were
    // computed in double (a Lyapunov matrix solved numerically and rounded)
    // and the rate holds to this fraction of the chain rule's terms.
    double lyapunov_rate_tolerance = 0;
    std::optional<LinearisedClosedLoop> closed_loop;  // linear designs only
    // Output feedback through an observer (`estimator = "NAME"`): the law
    // reads the estimate of the state that [[observer]] NAME computes from
    // its measurements, and the generated loop step() runs both in one call.
    // `input_delay`: samples between the measurement and the input it
    // computes acting on the plant (0: at once; 1: from the next sample).
    std::string estimator;
    size_t estimator_measurements = 0;
    int input_delay = 1;

    // Guards and decisions may compare `previous_mode`, the index of the mode
    // of the previous call, with a mode's index, when the law remembers it
    // (switching with hysteresis).
    bool remembers_mode = false;
    GiNaC::realsymbol previous_mode{"previous_mode"};
    size_t initial_mode = 0;

    // The modes' guards are nested: every mode but the last has one guard, a
    // comparison that may be computed anywhere (no division), and where mode
    // k's holds, so does mode k+1's, for every value of the gains the method
    // allows (thresholds of one signal in decreasing order: biased_pid's, with
    // current_limit >= 2 bias > 0). A NaN makes every guard false, as in turn.
    // The first mode whose guard holds is then found by bisection
    // (lower/law_modes.cpp), not by testing the guards in turn.
    bool nested_guards = false;
};

// Appends a law parameter (a state) and returns its symbol.
GiNaC::ex add_parameter(Law& law, const std::string& name, double value, const std::string& doc);
GiNaC::ex add_state(Law& law, const std::string& name, double initial, const std::string& doc);

// Records that the design used `parameter` at `value` (a second reason for
// the same parameter is appended to its first).
void add_design_time(Law& law, const Parameter& parameter, double value, const std::string& why);

// The design-time parameters as one line of text for the header and the
// report, those with the same reason together: "m = 10.78, J_r = 0.150573:
// in the rotor's B ...; J_a = 0.0275912, omega = 0: in the rotor's A ...".
// Empty when there are none.
std::string design_time_summary(const Law& law);

// The model parameters (fields of Params: not folded) that no expression of
// the law's code reads (signals, decisions, guards, inputs, state rates,
// input ranges) and that are not design-time either: a change of them
// changes nothing in the law, and nothing was designed with them. In the
// model's order.
std::vector<std::string> parameters_not_read(const Model& model, const Law& law);

// The law evaluated by GiNaC at a point (model parameters, measurements and
// law parameters substituted), the reference the generated code is tested
// against. Each signal, guard and output in double with an error bound; a
// guard exactly where the bound cannot tell it from 0, a value exactly where
// the bound is infinite (symbolic/zero_test.hpp, sign_at() and
// exact_value_at(), the point's doubles taken as the rationals they are): the
// mode at a point on a singular set does not follow GiNaC's term order, and a
// law dividing by an exact 0 throws UndefinedValue.
struct LawValue {
    size_t mode = 0;
    bool saturated = false;         // an output was clamped to its input range
    std::vector<double> outputs;
    std::vector<double> signals;    // every signal, in or out of the Output
    std::vector<bool> decisions;
    std::vector<double> state_rates;  // d/dt of Law::states with the outputs applied
};
LawValue evaluate(const Law& law, const GiNaC::lst& point);

// Appends the reference of `output` (derivatives 0..order, symbols
// <output>_d0 .. <output>_d<order>) to law.references. (check_law_names()
// refuses names the spec or the law already uses.)
const Reference& add_reference(Law& law, const Model& model, const std::string& output, int order);

// The model's input ranges as the law's: parameters <input>_low and
// <input>_high and Law::input_ranges, for every output with a range.
void add_input_ranges(const Model& model, Law& law);

// True when the relational holds at the point: decided in double where the
// error bound of lhs - rhs tells it from 0, else exactly (sign_at()), as
// evaluate() decides its guards; throws UndefinedValue where lhs - rhs has no
// value there.
bool holds(const GiNaC::ex& relation, const GiNaC::lst& point);

}  // namespace ctrlgen
