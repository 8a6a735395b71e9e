// lower_law(): the records, enumerations, constants and functions of a law's module.
#include "lower/lower.hpp"

#include "lower/law_body.hpp"
#include "lower/law_parts.hpp"
#include "lower/support.hpp"
#include "symbolic/calculus.hpp"

#include <fmt/format.h>

namespace ctrlgen::lower {

using namespace GiNaC;

// law_lowering.cpp
std::vector<Function> law_functions(LawContext& context, LawBody& body, CoefficientSet* coefficients,
                                    const std::optional<LinearStates>& linear, const std::optional<StepPlan>& plan,
                                    const std::string& note);
void arrange_variants(std::vector<Function>& functions, std::vector<Function> with_k, Function compute,
                      LoweringOptions::Bodies bodies, const std::string& note, ExprPool& pool);

namespace {

Field scalar_field(const std::string& name, std::optional<ExprId> initial, const std::string& doc) {
    return {name, Type::scalar(), initial, doc, false, {}};
}

Record gains(const Law& law, ExprPool& pool) {
    Record r{"Gains", {}, {"Gains and design constants; the defaults are the spec's values."}, true};
    for (const LawParameter& p : law.parameters) r.fields.push_back(scalar_field(p.name, pool.number(numeric_of(p.value)), p.doc));
    return r;
}

Record reference(const Law& law) {
    Record r{"Reference", {}, {"The trajectory the law tracks, per output its desired value and derivatives: entry k is",
                               "d^k y_d/dt^k, up to the output's relative degree. All zero: regulation to y = 0."}, true};
    for (const Reference& ref : law.references) {
        const size_t order = ref.derivatives.size() - 1;
        // A reference of order 0 (a PID's set point, a linear design's tracking) is y_d alone.
        std::string entries = order == 0 ? ref.output + "_d" : fmt::format("{0}_d, d{0}_d/dt", ref.output);
        if (order >= 2) entries += fmt::format("{}d^{} {}_d/dt^{}", order > 2 ? ", ..., " : ", ", order, ref.output, order);
        std::string doc = entries;
        if (!ref.unit.empty()) doc += " [" + ref.unit + "]";
        r.fields.push_back({ref.output, Type::vector(static_cast<int>(ref.derivatives.size())), std::nullopt, doc, true, {}});
    }
    return r;
}

// Output (evaluate's, with the signals) or Control (what a period needs: u, the mode, the held signals).
Record result(const Law& law, bool output) {
    Record r{output ? "Output" : "Control", {}, {}, true};
    if (!output)
        r.doc = {"What a control period needs of the law: the inputs and the mode (control() and step()",
                 "return it; evaluate() returns the Output, with the signals, for diagnostics)."};
    std::string inputs;
    for (size_t i = 0; i < law.plant_inputs.size(); ++i) inputs += (i ? ", " : "") + law.plant_inputs[i];
    r.fields.push_back({"u", Type::vector(static_cast<int>(law.plant_inputs.size())), std::nullopt, output ? inputs : "", false, {}});
    r.fields.push_back({"mode", Type::mode(), std::nullopt, "", false, {}});
    for (const Signal& sig : law.signals)
        if (output ? sig.in_output : sig.held)
            r.fields.push_back(scalar_field(sig.name, std::nullopt, output ? sig.doc : sig.doc + " (held over the control period)"));
    return r;
}

Record memory(const Law& law, const std::optional<LinearStates>& linear, ExprPool& pool) {
    Record r{"Memory", {}, {}, !law.states.empty()};
    const ExprId mode = pool.mode_value(law.modes[law.initial_mode].name);
    if (law.states.empty() && !law.remembers_mode) {
        r.doc = {"This law remembers nothing; Memory and the overload below give every controller",
                 "the same evaluate(p, c, x, memory)."};
        return r;
    }
    if (law.states.empty()) {
        r.doc = {"What the law remembers between calls (it switches with hysteresis); the caller owns it."};
        r.fields.push_back({"mode", Type::mode(), mode, "", false, {}});
        return r;
    }
    r.doc = {std::string("The controller's own states") + (law.remembers_mode ? " and the mode it switched to last" : "") +
             "; the caller owns it, one per controller instance."};
    for (const ControllerState& z : law.states) r.fields.push_back(scalar_field(z.name, pool.number(numeric_of(z.initial)), z.doc));
    if (law.remembers_mode) r.fields.push_back({"mode", Type::mode(), mode, "", false, {}});
    if (linear)
        for (Field& f : linear_memory(law, *linear, pool)) r.fields.push_back(std::move(f));
    return r;
}

Enumeration modes(const Law& law) {
    Enumeration e;
    e.name = "Mode";
    e.values = mode_names(law);
    e.values.push_back("fault");
    e.doc = {"`fault`: a measurement or an input was not finite; u is zero and the memory as it was."};
    if (saturates(law))
        e.doc.insert(e.doc.end(), {"`<mode>_saturated`: that mode's law with an input clamped to its range (Gains <input>_low,",
                                   "<input>_high)."});
    return e;
}

// The header's account of the Params fields the law does not follow.
void parameter_notes(const Model& model, const Law& law, std::vector<std::string>& banner) {
    if (!law.design_time.empty())
        banner.push_back("Design-time constants: these values of Params fields were used when this law was generated, "
                         "and the law does not read the fields, so changing them at run time changes nothing in the law "
                         "(design_matches(p) is false then); regenerate to change them. " +
                         design_time_summary(law) + ".");
    std::string not_read;
    for (const std::string& name : parameters_not_read(model, law)) not_read += (not_read.empty() ? "" : ", ") + name;
    if (!not_read.empty()) banner.push_back("Not read by this law (nor used in its design): " + not_read + ".");
}

// kDesignTimeParameters, the design-time values, and design_matches(p): false when a design-time field of p
// differs from its value by more than 1e-6 of it (what float's rounding of a value read from elsewhere leaves).
Function design_matches(const Model& model, const Law& law, Module& module) {
    ExprPool& pool = module.expressions;
    std::vector<const DesignTimeParameter*> fields;
    for (const DesignTimeParameter& d : law.design_time)
        for (const Parameter& q : model.parameters)
            if (q.name == d.name && !q.fold) fields.push_back(&d);  // a folded one is no field
    module.constants.push_back({"", "kDesignTimeParameters", Type::integer(), std::to_string(fields.size()), ""});
    Function f;
    f.name = "design_matches";
    f.compile_time = true;
    f.result = Type::boolean();
    f.arguments = {{"p", Type::record("Params"), false, !fields.empty()}};
    std::vector<ExprId> tests;
    for (const DesignTimeParameter* d : fields) {
        module.constants.push_back({"design_time", d->name, Type::scalar(), shortest(d->value), ""});
        Expr value;
        value.kind = Expr::Kind::constant;
        value.place = Place{"design_time", d->name, {}};
        const ExprId field = pool.read(Place{"p", d->name, {}}), at = pool.add(value);
        if (d->value == 0) {
            tests.push_back(pool.relation("==", field, pool.number(0)));
            continue;
        }
        const ExprId tolerance = pool.number(numeric_of(std::stod(fmt::format("{:.6g}", std::abs(d->value) * 1e-6))));
        tests.push_back(pool.relation("<=", pool.sum({field, at}, {false, true}), tolerance));
        tests.push_back(pool.relation("<=", pool.sum({at, field}, {false, true}), tolerance));
    }
    Statement ret = Statement::ret(tests.empty() ? pool.truth(true) : tests.size() == 1 ? tests[0] : pool.logical("&&", tests));
    ret.layout = Statement::Layout::operand_per_line;
    f.body.push_back(ret);
    return f;
}

Function measure(const LawContext& context) {
    ExprPool& pool = context.module.expressions;
    const Law& law = context.law;
    Function f;
    f.name = "measure";
    f.result = measured_type(context);
    f.arguments = {{"p", Type::record("Params"), false, law.reads_outputs},
                   {"x", Type::vector(static_cast<int>(context.model.states.size()), "kStates"), false, true}};
    f.notes = {"What evaluate() reads of the plant in state x."};
    if (!law.reads_outputs) {
        f.body.push_back(Statement::ret(pool.root("x")));
        return f;
    }
    f.body.push_back(Statement::declare(Type::vector(0, "kOutputs"), "y", pool.invoke("outputs", {pool.root("p"), pool.root("x")})));
    Expr list;
    list.kind = Expr::Kind::list;
    for (const Variable& v : law.measurements) {
        Place y{"y", {}, {}};
        for (size_t i = 0; i < context.model.outputs.size(); ++i)
            if (context.model.outputs[i].name == v.name) y.index = {static_cast<int>(i)};
        y.index_scope = "output";
        y.index_name = v.name;
        list.args.push_back(pool.read(y));
    }
    f.body.push_back(Statement::ret(pool.add(list)));
    return f;
}

// The Coefficients record, each field with its canonical form.
Record coefficients_record(const CoefficientSet& coefficients, LoweringOptions::Bodies bodies) {
    Record k{"Coefficients", {}, {}, true};
    if (bodies == LoweringOptions::Bodies::plain_forwards)
        k.doc = {"Runtime parameters: the law's parameter-only coefficients (its products, quotients and sums",
                 "of parameters and gains). coefficients(p, c) computes them, once and again whenever a parameter",
                 "or gain changes; the calls below take them as k, and read k.kN instead of computing it: with p",
                 "and c in RAM, as firmware that tunes them has them, a call costs about what it does with the",
                 "parameters folded as numbers. The calls without k, after them, compute k on every call."};
    else
        k.doc = {"Runtime parameters: the law's parameter-only coefficients (its products, quotients and sums",
                 "of parameters and gains), which the calls above compute on every call. coefficients(p, c)",
                 "computes them, once and again whenever a parameter or gain changes; the calls below take",
                 "them as k, and read k.kN instead of computing it: with p and c in RAM, as firmware that",
                 "tunes them has them, a call costs about what it does with the parameters folded as numbers."};
    if (bodies == LoweringOptions::Bodies::k_forwards)
        k.doc.push_back(coefficients.size() == 0 ? "This law has none: the calls below ignore k and call the ones above."
                                                 : "The calls below ignore k and call the ones above.");
    for (size_t i = 0; i < coefficients.size(); ++i)
        k.fields.push_back({fmt::format("k{}", i), Type::scalar(), std::nullopt, coefficients.forms()[i], true, {}});
    return k;
}

// Which variant keeps the body (docs/performance.md, "One body per variant", has the measurements): a law
// without coefficients has one body twice, but for the k it does not read, and its calls with k call the ones
// without, whose code is then what it was. Elsewhere both keep theirs: a call with k must read k (computed
// ahead, not again), and the call without k forwarding to it, measured, costs more than its own body on the
// target or on x86 for most such laws (GCC inlines the chain differently; the arithmetic is the same or more).
LoweringOptions::Bodies one_body_rule(const CoefficientSet& coefficients) {
    return coefficients.size() == 0 ? LoweringOptions::Bodies::k_forwards : LoweringOptions::Bodies::both;
}

}  // namespace

Module lower_law(const Model& model, const Law& law, const LoweringOptions& options) {
    Module module;
    module.model = model.name;
    module.law = law.name;
    module.spec_identity = spec_identity(model);
    module.shape = {!law.states.empty(), law.remembers_mode, !law.references.empty(), law.reads_outputs,
                    static_cast<int>(law.plant_inputs.size()), static_cast<int>(law.measurements.size()),
                    static_cast<int>(law.states.size())};
    module.banner.push_back("Controller `" + law.name + "` (method " + law.method + "): " + law.doc + ".");
    for (const std::string& warning : law.warnings) module.banner.push_back("WARNING: " + warning + ".");
    parameter_notes(model, law, module.banner);
    ExprPool& pool = module.expressions;
    module.records.push_back(gains(law, pool));
    if (!law.references.empty()) module.records.push_back(reference(law));
    module.records.push_back(result(law, true));
    module.records.push_back(result(law, false));
    std::vector<std::string> measured_names;
    for (const Variable& v : law.measurements) measured_names.push_back(v.name);
    if (law.reads_outputs) {
        module.constants.push_back({"", "kMeasurements", Type::integer(), std::to_string(law.measurements.size()), ""});
        module.enumerations.push_back({"", "measurement", measured_names, {}, {"What the law measures: these of the model's outputs, in this order."}});
    }
    module.enumerations.push_back(modes(law));
    LawContext context{model, law, module, model_access(model), law.reads_outputs ? "y" : "x", !law.states.empty(), !law.references.empty(), {}};
    context.options = options;
    for (const LawParameter& p : law.parameters) context.access[p.name] = "c." + p.name;
    const lst step_signals = step_signal_expressions(law);
    const std::optional<LinearStates> linear = context.dynamic ? linear_states(law, step_signals, context.measured) : std::nullopt;
    const std::optional<StepPlan> plan = context.dynamic && !linear ? step_plan(law, step_signals) : std::nullopt;
    if (context.dynamic) {
        std::vector<std::string> state_names;
        for (const ControllerState& z : law.states) state_names.push_back(z.name);
        module.constants.push_back({"", "kControllerStates", Type::integer(), std::to_string(law.states.size()), ""});
        module.enumerations.push_back({"", "controller_state", state_names, {}, {}});
    }
    module.records.push_back(memory(law, linear, pool));
    std::map<std::string, std::string> access = context.access;
    for (const Signal& sig : law.signals)
        if (sig.in_output) access[sig.name] = sig.name;
    if (law.remembers_mode) access[law.previous_mode.get_name()] = "static_cast<Scalar>(memory.mode)";
    law_access(law, access, "memory");
    reference_access(law, access);
    LawBody body(model, law, access, pool, options);
    std::string note;
    if (context.dynamic)
        note = "The control law at the measurements " + context.measured + " and the controller's states in memory" +
               (law.remembers_mode ? " (updates the mode)." : " (does not change them: step() does).");
    else
        note = law.remembers_mode ? "The control law at the measured state x; reads and updates memory." : "The control law at the measured state x.";
    module.functions = law_functions(context, body, nullptr, linear, plan, note);
    // What a float cannot hold of the parameter-only values the bodies compute: their instantiation in float
    // must not compile (known once the bodies are lowered).
    const std::vector<std::string> outside = body.outside_float_range(spec_values(model, &law));
    CoefficientSet coefficients(&pool);
    std::vector<Function> with_k = law_functions(context, body, &coefficients, linear, plan, note);
    for (std::vector<Function>* functions : {&module.functions, &with_k})
        for (Function& f : *functions)
            if (!f.forwarding && (f.name == "evaluate" || f.name == "control")) f.outside_float = outside;
    Function compute = coefficients_function(coefficients, pool, outside);
    const LoweringOptions::Bodies bodies = options.bodies == LoweringOptions::Bodies::by_rule ? one_body_rule(coefficients) : options.bodies;
    module.records.push_back(coefficients_record(coefficients, bodies));
    arrange_variants(module.functions, std::move(with_k), std::move(compute), bodies, note, pool);
    module.functions.push_back(measure(context));
    module.functions.push_back(design_matches(model, law, module));
    module.constants.push_back({"", "kTracks", Type::boolean(), context.tracks ? "true" : "false",
                                context.tracks ? "evaluate(p, c, " + context.measured + ", r, ...) follows a Reference" : ""});
    module.constants.push_back({"", "kHasStates", Type::boolean(), context.dynamic ? "true" : "false",
                                context.dynamic ? "step(p, c, " + context.measured + ", memory, dt) advances them" : "step() is control()"});
    if (!law.estimator.empty()) add_loop(context, module);
    return module;
}

}  // namespace ctrlgen::lower
