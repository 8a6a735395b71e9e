// lower_law(): a Law into its module (lower/lower.hpp).
#include "lower/lower.hpp"

#include "lower/law_body.hpp"
#include "lower/law_parts.hpp"
#include "lower/support.hpp"

#include <fmt/format.h>

namespace ctrlgen::lower {

using namespace GiNaC;

bool saturates(const Law& law) {
    for (const auto& range : law.input_ranges)
        if (range) return true;
    return false;
}

std::vector<std::string> mode_names(const Law& law) {
    std::vector<std::string> names;
    for (const Mode& m : law.modes) names.push_back(m.name);
    if (saturates(law))
        for (const Mode& m : law.modes) names.push_back(m.name + "_saturated");
    return names;
}

std::vector<std::string> limited_modes(const Law& law) {
    std::vector<std::string> names;
    for (const Mode& m : law.modes)
        if (m.limited) names.push_back(m.name);
    if (saturates(law))
        for (const Mode& m : law.modes) names.push_back(m.name + "_saturated");
    return names;
}

void law_access(const Law& law, std::map<std::string, std::string>& access, const std::string& states) {
    for (size_t i = 0; i < law.measurements.size(); ++i)
        access[law.measurements[i].name] = fmt::format("{}[{}]", law.reads_outputs ? "y" : "x", i);
    for (size_t i = 0; i < law.states.size(); ++i)
        access[law.states[i].name] = states.empty() ? fmt::format("z[{}]", i) : states + "." + law.states[i].name;
}

void reference_access(const Law& law, std::map<std::string, std::string>& access) {
    for (const Reference& ref : law.references)
        for (size_t k = 0; k < ref.derivatives.size(); ++k) access[ref.derivatives[k].get_name()] = fmt::format("r.{}[{}]", ref.output, k);
}

Type measured_type(const LawContext& context) {
    return context.law.reads_outputs ? Type::vector(static_cast<int>(context.law.measurements.size()), "kMeasurements")
                                     : Type::vector(static_cast<int>(context.model.states.size()), "kStates");
}

Type memory_type(const Law& law) { return Type::record("Memory", law.states.empty()); }

std::vector<Argument> leading_arguments(const LawContext& context, bool coefficients) {
    std::vector<Argument> args;
    if (coefficients) args.push_back({"k", Type::record("Coefficients"), false, true});
    args.push_back({"p", Type::record("Params"), false, true});
    args.push_back({"c", Type::record("Gains"), false, true});
    args.push_back({context.measured, measured_type(context), false, true});
    if (context.tracks) args.push_back({"r", Type::record("Reference"), false, true});
    return args;
}

}  // namespace ctrlgen::lower

namespace ctrlgen::lower {

namespace {


Argument argument(const std::string& name, Type type, bool output = false) { return {name, std::move(type), output, true}; }

// The law's Memory argument of evaluate() and control(): none, or the
// Memory (written when the law remembers its mode).
std::optional<Argument> memory_argument(const LawContext& context) {
    if (!context.dynamic && !context.law.remembers_mode) return std::nullopt;
    return argument("memory", memory_type(context.law), context.law.remembers_mode);
}

std::vector<Argument> body_arguments(const LawContext& context, bool coefficients) {
    std::vector<Argument> args = leading_arguments(context, coefficients);
    if (const auto memory = memory_argument(context)) args.push_back(*memory);
    return args;
}

// A function of a law's body (evaluate or control) with its unused arguments found.
Function body_function(const LawContext& context, const std::string& name, const std::string& result, Block body,
                       bool coefficients) {
    Function f;
    f.name = name;
    f.variant = coefficients ? "coefficients" : "";
    f.result = Type::record(result);
    f.result_name = "out";
    f.arguments = body_arguments(context, coefficients);
    f.body = std::move(body);
    for (Argument& a : f.arguments) a.used = reads(context.module.expressions, f.body, a.name);
    return f;
}

// A call forwarding to another, `callee` with `args` (reads of roots, or a zero Reference).
Function forward(const std::string& result, const std::string& name, std::vector<Argument> arguments, const std::string& callee,
                 std::vector<ExprId> args, bool coefficients, ExprPool& pool) {
    Function f;
    f.name = name;
    f.variant = coefficients ? "coefficients" : "";
    f.result = Type::record(result);
    f.arguments = std::move(arguments);
    f.forwarding = true;
    f.body.push_back(Statement::ret(pool.invoke(callee, std::move(args))));
    return f;
}

ExprId zero_reference(ExprPool& pool) {
    Expr e;
    e.kind = Expr::Kind::constant;
    e.name = "zero";
    e.place = Place{"Reference", {}, {}};  // a zero value of the record
    return pool.add(e);
}

// The arguments a forwarding call passes on: the leading ones, a reference (zero when the caller has none), `rest`.
std::vector<ExprId> passed(const LawContext& context, bool coefficients, bool zero, const std::vector<std::string>& rest) {
    ExprPool& pool = context.module.expressions;
    std::vector<ExprId> args;
    if (coefficients) args.push_back(pool.root("k"));
    for (const char* name : {"p", "c"}) args.push_back(pool.root(name));
    args.push_back(pool.root(context.measured));
    if (context.tracks) args.push_back(zero ? zero_reference(pool) : pool.root("r"));
    for (const std::string& r : rest) args.push_back(r == "out.u" ? pool.read(Place{"out", "u", {}}) : pool.root(r));
    return args;
}

// Leading arguments without the reference (the regulation calls).
std::vector<Argument> regulating(const LawContext& context, bool coefficients) {
    std::vector<Argument> args = leading_arguments(context, coefficients);
    if (context.tracks) args.pop_back();
    return args;
}

Argument unnamed(Type type, bool output) { return {"", std::move(type), output, false}; }

// evaluate(p, c, x, memory), control(...) and step(...) for a law without states: every law has them.
void stateless_calls(const LawContext& context, bool with_k, std::vector<Function>& out) {
    ExprPool& pool = context.module.expressions;
    const Law& law = context.law;
    const Type memory = memory_type(law);
    if (!law.remembers_mode) {
        // Every controller can be called as evaluate(p, c, x, memory), so code that drives any generated law needs one
        // calling convention.
        std::vector<Argument> args = leading_arguments(context, with_k);
        args.push_back(unnamed(memory, true));
        out.push_back(forward("Output", "evaluate", args, "evaluate", passed(context, with_k, false, {}), with_k, pool));
        out.push_back(forward("Control", "control", args, "control", passed(context, with_k, false, {}), with_k, pool));
    }
    if (!with_k) {
        Function prepare;
        prepare.name = "prepare";
        prepare.result = Type::none();
        prepare.arguments = {unnamed(memory, true), unnamed(Type::scalar(), false)};
        prepare.notes = {"Nothing to compute ahead for a step length (every controller has prepare(memory, dt))."};
        out.push_back(prepare);
    }
    std::vector<Argument> args = leading_arguments(context, with_k);
    args.push_back(argument("memory", memory, true));
    args.push_back(unnamed(Type::scalar(), false));
    Function step = forward("Control", "step", args, "control", passed(context, with_k, false, {"memory"}), with_k, pool);
    step.notes = {"One control period; this law has no states to advance: control(" + std::string(with_k ? "k, " : "") + "p, c, " +
                  context.measured + (context.tracks ? ", r" : "") + ", memory)."};
    out.push_back(step);
}

// Without a reference the law regulates to y = 0: the same calls as every other controller.
void regulation_calls(const LawContext& context, bool with_k, std::vector<Function>& out) {
    ExprPool& pool = context.module.expressions;
    const Law& law = context.law;
    const size_t first = out.size();
    if (!law.remembers_mode && !context.dynamic) {
        out.push_back(forward("Output", "evaluate", regulating(context, with_k), "evaluate", passed(context, with_k, true, {}), with_k, pool));
        out.push_back(forward("Control", "control", regulating(context, with_k), "control", passed(context, with_k, true, {}), with_k, pool));
    }
    std::vector<Argument> with_memory = regulating(context, with_k);
    with_memory.push_back(argument("memory", memory_type(law), law.remembers_mode || !context.dynamic));
    out.push_back(forward("Output", "evaluate", with_memory, "evaluate", passed(context, with_k, true, {"memory"}), with_k, pool));
    out.push_back(forward("Control", "control", with_memory, "control", passed(context, with_k, true, {"memory"}), with_k, pool));
    if (context.dynamic) {
        std::vector<Argument> args = regulating(context, with_k);
        args.push_back(argument("u", Type::vector(static_cast<int>(law.plant_inputs.size()))));
        args.push_back(argument("z", Type::vector(0, "kControllerStates")));
        Function rates = forward("ControllerStateVector", "controller_rates", args, "controller_rates",
                                 passed(context, with_k, true, {"u", "z"}), with_k, pool);
        rates.result = Type::vector(0, "kControllerStates");
        out.push_back(rates);
    }
    std::vector<Argument> args = regulating(context, with_k);
    args.push_back(argument("memory", memory_type(law), true));
    args.push_back(argument("dt", Type::scalar()));
    out.push_back(forward("Control", "step", args, "step", passed(context, with_k, true, {"memory", "dt"}), with_k, pool));
    out[first].notes.insert(out[first].notes.begin(), "Regulation to y = 0: the calls above with the reference zero.");
}

}  // namespace

}  // namespace ctrlgen::lower

namespace ctrlgen::lower {

std::vector<Function> law_functions(LawContext& context, LawBody& body, CoefficientSet* coefficients,
                                    const std::optional<LinearStates>& linear, const std::optional<StepPlan>& plan,
                                    const std::string& note) {
    const bool with_k = coefficients != nullptr;
    Block full = body.statements(true, coefficients);
    const int full_operations = body.operations();
    Block lean = body.statements(false, coefficients);
    const int lean_operations = body.operations();
    if (with_k) body.finish(*coefficients);
    std::vector<Function> out;
    Function evaluate = body_function(context, "evaluate", "Output", std::move(full), with_k);
    if (!with_k) evaluate.notes.push_back(note);
    evaluate.notes.push_back(fmt::format("{} operations (arithmetic and calls, every mode's branch counted).", full_operations));
    evaluate.operations = full_operations;
    out.push_back(std::move(evaluate));
    Function control = body_function(context, "control", "Control", std::move(lean), with_k);
    control.notes = {fmt::format("The same law, u and the mode only: no diagnostic signal is stored. {} operations.", lean_operations)};
    control.operations = lean_operations;
    out.push_back(std::move(control));
    if (context.dynamic)
        for (Function& f : dynamics(context, linear, plan, coefficients)) out.push_back(std::move(f));
    else
        stateless_calls(context, with_k, out);
    if (context.tracks) regulation_calls(context, with_k, out);
    return out;
}

}  // namespace ctrlgen::lower

namespace ctrlgen::lower {

namespace {

bool has_own_body(const Function& f, bool with_k) {
    return !f.forwarding && f.variant == (with_k ? "coefficients" : "") &&
           (f.name == "evaluate" || f.name == "control" || f.name == "step" || f.name == "controller_rates");
}

// One body for both variants: `f`, without k, computes the coefficients and calls its twin with k, which has
// the same arguments after k.
void forward_through_coefficients(Function& f, ExprPool& pool) {
    std::vector<ExprId> args{pool.root("k")};
    for (Argument& a : f.arguments) {
        args.push_back(pool.root(a.name));
        a.used = true;
    }
    f.body = {Statement::declare(Type::record("Coefficients"), "k", pool.invoke("coefficients", {pool.root("p"), pool.root("c")})),
              Statement::ret(pool.invoke(f.name, std::move(args)))};
    f.result_name.clear();
    f.outside_float.clear();  // coefficients() and the call with k hold the guard
    f.operations = 0;
    f.notes = {f.name + "(k, ...) above with k = coefficients(p, c), computed on every call."};
}

// One body for both variants: `f`, with k, calls its twin without k (the same arguments after k), which reads
// p and c where f would read k.
void forward_to_plain(Function& f, ExprPool& pool) {
    std::vector<ExprId> args;
    for (Argument& a : f.arguments) {
        a.used = a.name != "k";
        if (a.used) args.push_back(pool.root(a.name));
    }
    f.body = {Statement::ret(pool.invoke(f.name, std::move(args)))};
    f.result_name.clear();
    f.outside_float.clear();  // the call without k holds the guard
    f.operations = 0;
    f.notes = {f.name + "(p, c, ...) above, the same law; k is not read."};
}

}  // namespace

// `functions` (the calls without k), then coefficients(), then the calls with k, one body per function where
// `bodies` says so: with plain_forwards the calls with k come first (with prepare(), which step(k, ...) calls,
// before them), and the calls without k after them call them.
void arrange_variants(std::vector<Function>& functions, std::vector<Function> with_k, Function compute,
                      LoweringOptions::Bodies bodies, const std::string& note, ExprPool& pool) {
    if (bodies == LoweringOptions::Bodies::k_forwards)
        for (Function& f : with_k)
            if (has_own_body(f, true)) forward_to_plain(f, pool);
    if (bodies != LoweringOptions::Bodies::plain_forwards) {
        functions.push_back(std::move(compute));
        for (Function& f : with_k) functions.push_back(std::move(f));
        return;
    }
    for (Function& f : with_k)
        if (!f.forwarding && f.name == "evaluate") f.notes.insert(f.notes.begin(), note);
    std::vector<Function> plain = std::move(functions);
    functions.clear();
    for (Function& f : plain)
        if (f.name == "prepare" && !f.body.empty()) functions.push_back(f);
    functions.push_back(std::move(compute));
    for (Function& f : with_k) functions.push_back(std::move(f));
    for (Function& f : plain) {
        if (f.name == "prepare" && !f.body.empty()) continue;
        if (has_own_body(f, false)) forward_through_coefficients(f, pool);
        functions.push_back(std::move(f));
    }
}

}  // namespace ctrlgen::lower
