// lower_observer(): an Observer (synthesis/observer.hpp) into its module:
// Gains, Memory, Estimate, the Mode, prepare(memory, dt) and
// update(p, c, y, u, memory, dt). The same statements and expressions as a
// law's, printed by the same printers.
#include "lower/lower.hpp"

#include "lower/support.hpp"
#include "symbolic/calculus.hpp"

#include <fmt/format.h>

namespace ctrlgen::lower {

using namespace GiNaC;

namespace {

Argument argument(const std::string& name, Type type, bool output = false) { return {name, std::move(type), output, true}; }

void add_symbols(const ex& e, std::set<std::string>& names) {
    for (const_preorder_iterator it = e.preorder_begin(); it != e.preorder_end(); ++it)
        if (is_a<symbol>(*it)) names.insert(ex_to<symbol>(*it).get_name());
}

// The signals the next values, the estimate and the innovation read, directly
// or through later signals: a method may name values a relation then
// replaces (the corrected x1 the measurement then determines).
std::vector<bool> needed_signals(const Observer& o) {
    std::set<std::string> read;
    for (const ObserverState& s : o.states) add_symbols(s.next, read);
    for (const ex& e : o.estimate) add_symbols(e, read);
    for (const ex& e : o.innovation) add_symbols(e, read);
    std::vector<bool> needed(o.signals.size(), false);
    for (size_t i = o.signals.size(); i-- > 0;)
        if (read.count(o.signals[i].name)) {
            needed[i] = true;
            add_symbols(o.signals[i].expr, read);
        }
    return needed;
}

// A signal prepare() computes: it reads dt, numbers and earlier such signals only.
std::vector<bool> prepared_signals(const Observer& o, const std::vector<bool>& needed) {
    std::vector<bool> prepared(o.signals.size(), false);
    std::set<std::string> allowed{o.dt.get_name()};
    for (size_t i = 0; i < o.signals.size(); ++i) {
        if (!needed[i]) continue;
        bool only = true;
        for (const_preorder_iterator it = o.signals[i].expr.preorder_begin(); it != o.signals[i].expr.preorder_end(); ++it)
            if (is_a<symbol>(*it) && !allowed.count(ex_to<symbol>(*it).get_name())) only = false;
        if (only && o.signals[i].expr.has(o.dt)) {
            prepared[i] = true;
            allowed.insert(o.signals[i].name);
        }
    }
    return prepared;
}

std::map<std::string, std::string> observer_access(const Model& model, const Observer& o, const std::vector<bool>& prepared) {
    std::map<std::string, std::string> a = model_access(model);
    for (const LawParameter& p : o.parameters) a[p.name] = "c." + p.name;
    for (const ObserverState& s : o.states) a[s.name] = "memory." + s.name;
    for (size_t j = 0; j < o.measurement_symbols.size(); ++j) a[o.measurement_symbols[j].get_name()] = fmt::format("y[{}]", j);
    a[o.dt.get_name()] = "dt";
    for (size_t i = 0; i < o.signals.size(); ++i) a[o.signals[i].name] = prepared[i] ? "memory." + o.signals[i].name : o.signals[i].name;
    return a;
}

std::set<std::string> fixed_symbols(const Model& model, const Observer& o) {
    std::set<std::string> names = model_parameters(model);
    for (const LawParameter& p : o.parameters) names.insert(p.name);
    return names;
}

bool clamps(const Observer& o) {
    for (const auto& range : o.estimate_range)
        if (range) return true;
    return false;
}

void records(const Model& model, const Observer& o, const std::vector<bool>& prepared, Module& m) {
    ExprPool& pool = m.expressions;
    Record gains{"Gains", {}, {"Gains and design constants; the defaults are the spec's values."}, true};
    for (const LawParameter& p : o.parameters)
        gains.fields.push_back({p.name, Type::scalar(), pool.number(numeric_of(p.value)), p.doc, false, {}});
    Record memory{"Memory", {}, {"The observer's states; the caller owns it, one per observer instance. The defaults",
                                 "are the spec's initial estimate and covariance."}, true};
    for (const ObserverState& s : o.states)
        memory.fields.push_back({s.name, Type::scalar(), pool.number(numeric_of(s.initial)), s.doc + (s.unit.empty() ? "" : " [" + s.unit + "]"),
                                 false, {}});
    memory.fields.push_back({"step", Type::scalar(), pool.number(0), "the dt prepare() computed the fields below for (0: not yet)", false, {}});
    for (size_t i = 0; i < o.signals.size(); ++i)
        if (prepared[i])
            memory.fields.push_back({o.signals[i].name, Type::scalar(), pool.number(0),
                                     o.signals[i].doc.empty() ? "computed by prepare() for the step `step`" : o.signals[i].doc, false, {}});
    Record estimate{"Estimate", {}, {"What update() returns: the estimate of every model state, the mode, and per measurement",
                                     "the innovation (measured minus predicted)."}, true};
    estimate.fields.push_back({"x", Type::vector(static_cast<int>(model.states.size()), "kStates"), std::nullopt, "", false, {}});
    estimate.fields.push_back({"mode", Type::mode(), std::nullopt, "", false, {}});
    estimate.fields.push_back({"innovation", Type::vector(static_cast<int>(o.measured.size()), "kMeasurements"), std::nullopt, "", false, {}});
    m.records = {gains, memory, estimate};
}

void declarations(const Model& model, const Observer& o, Module& m) {
    Enumeration measured;
    measured.scope = "measurement";
    for (size_t j : o.measured) measured.values.push_back(model.outputs[j].name);
    measured.doc = {"The measurements update() reads, in this order: the spec's outputs, each a sensor's reading."};
    Enumeration modes;
    modes.name = "Mode";
    modes.values = {"estimating"};
    if (clamps(o)) modes.values.push_back("clamped");
    modes.values.push_back("fault");
    modes.doc = {"`fault`: a measurement, an input or the update was not finite; the estimate and the memory as they were."};
    if (clamps(o)) modes.doc.push_back("`clamped`: an estimate was outside the model's region and is returned clamped to it.");
    m.enumerations = {measured, modes};
    m.constants.push_back({"", "kMeasurements", Type::integer(), std::to_string(o.measured.size()), ""});
}

// prepare(memory, dt): the signals that read only dt, and the step they are for.
Function prepare(const Model& model, const Observer& o, const std::vector<bool>& prepared, Module& m) {
    Function f;
    f.name = "prepare";
    f.result = Type::none();
    f.arguments = {argument("memory", Type::record("Memory"), true), argument("dt", Type::scalar())};
    f.doc = "What update() needs of a step length, computed when dt changes (update() calls it then).";
    std::vector<Assignment> targets;
    for (size_t i = 0; i < o.signals.size(); ++i)
        if (prepared[i]) targets.push_back({"memory." + o.signals[i].name, o.signals[i].expr});
    f.body = assignments(m.expressions, observer_access(model, o, prepared), folded_constants(model), {}, targets);
    f.body.push_back(Statement::assign(Place{"memory", "step", {}}, m.expressions.root("dt")));
    return f;
}

// out.x = the memory's estimates, out.mode = fault, return: the estimate held.
Block held(const Model& model, const Observer& o, ExprPool& pool) {
    Block b;
    for (size_t i = 0; i < model.states.size(); ++i)
        b.push_back(Statement::assign(Place{"out", "x", {static_cast<int>(i)}}, pool.read(Place{"memory", o.states[i].name, {}})));
    b.push_back(Statement::assign(Place{"out", "mode", {}}, pool.mode_value("fault")));
    b.push_back(Statement::ret_named("out"));
    return b;
}

ExprId inputs_and(ExprPool& pool, const Model& model, ExprId first) {
    std::vector<ExprId> args{first};
    for (size_t i = 0; i < model.inputs.size(); ++i) args.push_back(pool.read(Place{"u", "", {static_cast<int>(i)}}));
    return pool.call("all_finite", args);
}

Block update_body(const Model& model, const Observer& o, const std::vector<bool>& prepared, Module& m, int& operations,
                  CoefficientSet* coefficients) {
    const std::vector<bool> needed = needed_signals(o);
    ExprPool& pool = m.expressions;
    Block body;
    body.push_back(Statement::if_then(pool.negation(inputs_and(pool, model, pool.root("y"))), held(model, o, pool),
                                      "a measurement or an input not finite: the estimate held"));
    body.push_back(Statement::if_then(pool.negation(pool.group(pool.relation("==", pool.read(Place{"memory", "step", {}}), pool.root("dt")))),
                                      {Statement::call("prepare", {pool.root("memory"), pool.root("dt")})}));
    body.back().then_block.back().own = true;
    std::vector<Assignment> targets;
    for (size_t i = 0; i < o.signals.size(); ++i)
        if (needed[i] && !prepared[i]) targets.push_back({"const Scalar " + o.signals[i].name, o.signals[i].expr});
    for (const ObserverState& s : o.states) targets.push_back({"const Scalar next_" + s.name, s.next});
    for (size_t i = 0; i < model.states.size(); ++i) targets.push_back({fmt::format("out.x[{}]", i), o.estimate[i]});
    for (size_t j = 0; j < o.innovation.size(); ++j) targets.push_back({fmt::format("out.innovation[{}]", j), o.innovation[j]});
    AssignmentOptions options;
    options.operations = &operations;
    options.locals_read_later = true;
    options.coefficients = coefficients;
    options.lowering.parameter_reciprocals = true;
    for (Statement& s : assignments(pool, observer_access(model, o, prepared), folded_constants(model), fixed_symbols(model, o), targets, options))
        body.push_back(std::move(s));
    std::vector<ExprId> results{pool.read(Place{"out", "x", {}})};
    for (const ObserverState& s : o.states) results.push_back(pool.root("next_" + s.name));
    body.push_back(Statement::if_then(pool.negation(pool.call("all_finite", results)), held(model, o, pool),
                                      "the update not finite (a covariance beyond the scalar's range): the estimate held"));
    for (const ObserverState& s : o.states) body.push_back(Statement::assign(Place{"memory", s.name, {}}, pool.root("next_" + s.name)));
    body.push_back(Statement::assign(Place{"out", "mode", {}}, pool.mode_value("estimating")));
    std::vector<ExprId> limits;
    for (size_t i = 0; i < model.states.size(); ++i)
        if (const auto& range = o.estimate_range[i])
            limits.push_back(pool.call("limit", {pool.read(Place{"out", "x", {static_cast<int>(i)}}), pool.number(numeric_of(range->first)),
                                                 pool.number(numeric_of(range->second))}));
    if (!limits.empty())
        body.push_back(Statement::if_then(limits.size() == 1 ? limits[0] : pool.logical("|", limits),
                                          {Statement::assign(Place{"out", "mode", {}}, pool.mode_value("clamped"))}));
    body.push_back(Statement::ret_named("out"));
    return body;
}

// update(), or with `coefficients` its variant update(k, p, c, ...) reading the parameter-only coefficients from k.
Function update(const Model& model, const Observer& o, const std::vector<bool>& prepared, Module& m, CoefficientSet* coefficients) {
    Function f;
    f.name = "update";
    f.variant = coefficients ? "coefficients" : "";
    f.result = Type::record("Estimate");
    f.result_name = "out";
    f.arguments = {argument("p", Type::record("Params")), argument("c", Type::record("Gains")),
                   argument("y", Type::vector(static_cast<int>(o.measured.size()), "kMeasurements")),
                   argument("u", Type::vector(static_cast<int>(model.inputs.size()), "kInputs")),
                   argument("memory", Type::record("Memory"), true), argument("dt", Type::scalar())};
    if (coefficients) f.arguments.insert(f.arguments.begin(), argument("k", Type::record("Coefficients")));
    f.doc = coefficients ? "update() with the parameter-only coefficients k = coefficients(p, c) computed ahead."
                         : "One sample: y measured now, u the input the plant received over the period that ended now (held), dt "
                           "the period. Predicts the state over the period, corrects it with y, keeps the result in memory and "
                           "returns it.";
    f.body = update_body(model, o, prepared, m, f.operations, coefficients);
    for (Argument& a : f.arguments)
        if (a.name == "p" || a.name == "c" || a.name == "k") a.used = reads(m.expressions, f.body, a.name);
    return f;
}

// measure(p, x): what the observer's sensors read at the state x (the outputs it measures), for simulations and tests.
Function measure(const Model& model, const Observer& o, Module& m) {
    Function f;
    f.name = "measure";
    f.result = Type::vector(static_cast<int>(o.measured.size()), "kMeasurements");
    f.result_name = "out";
    f.arguments = {argument("p", Type::record("Params")), argument("x", Type::vector(static_cast<int>(model.states.size()), "kStates"))};
    f.doc = "The measurements at the state x, noise-free: the outputs update() reads, in its order.";
    std::vector<Assignment> targets;
    for (size_t j = 0; j < o.measured.size(); ++j) targets.push_back({fmt::format("out[{}]", j), model.outputs[o.measured[j]].expr});
    f.body = assignments(m.expressions, model_access(model), folded_constants(model), model_parameters(model), targets);
    f.arguments[0].used = reads(m.expressions, f.body, "p");
    f.arguments[1].used = reads(m.expressions, f.body, "x");
    f.body.push_back(Statement::ret_named("out"));
    return f;
}

}  // namespace

Module lower_observer(const Model& model, const Observer& observer) {
    Module m;
    m.model = model.name;
    m.law = observer.name;
    m.spec_identity = spec_identity(model);
    m.banner.push_back("Observer `" + observer.name + "` (" + observer.method + "): " + observer.doc + ".");
    for (const ReportItem& item : observer.report) m.banner.push_back(item.text);
    for (size_t i = 0; i < observer.determined_by.size(); ++i)
        if (!observer.determined_by[i].empty()) m.banner.push_back("Determined by the measurements: " + observer.determined_by[i] + ".");
    for (const std::string& w : observer.warnings) m.banner.push_back("Warning: " + w);
    m.shape.measurements = static_cast<int>(observer.measured.size());
    m.shape.inputs = static_cast<int>(model.inputs.size());
    m.shape.has_states = true;
    const std::vector<bool> prepared = prepared_signals(observer, needed_signals(observer));
    records(model, observer, prepared, m);
    declarations(model, observer, m);
    m.functions.push_back(prepare(model, observer, prepared, m));
    m.functions.push_back(update(model, observer, prepared, m, nullptr));
    // Runtime parameters: the parameter-only coefficients computed ahead, as a law's (firmware with p and c in RAM).
    CoefficientSet coefficients(&m.expressions);
    Function with_k = update(model, observer, prepared, m, &coefficients);
    Record k{"Coefficients", {}, {"Runtime parameters: the observer's parameter-only coefficients (products, quotients and",
                                  "sums of parameters and gains). coefficients(p, c) computes them, once and again whenever",
                                  "a parameter or gain changes; update(k, p, c, ...) reads k.kN instead of computing it."}, true};
    for (size_t i = 0; i < coefficients.size(); ++i)
        k.fields.push_back({fmt::format("k{}", i), Type::scalar(), std::nullopt, coefficients.forms()[i], true, {}});
    m.records.push_back(k);
    m.functions.push_back(coefficients_function(coefficients, m.expressions, {}));
    m.functions.push_back(std::move(with_k));
    m.functions.push_back(measure(model, observer, m));
    return m;
}

}  // namespace ctrlgen::lower
