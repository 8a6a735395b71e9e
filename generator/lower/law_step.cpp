// A dynamic law's controller_rates(), prepare() and step() (lower/law_parts.hpp).
#include "lower/law_parts.hpp"

#include "lower/law_body.hpp"
#include "lower/support.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"

#include <fmt/format.h>

#include <set>

namespace ctrlgen::lower {

using namespace GiNaC;

namespace {

// e with `values` substituted except inside side() and sign(): those stay at
// the start of the step (they switch only where their argument crosses 0,
// between one step and the next; the start's are the ones control() computed).
ex substituted_outside_sides(const ex& e, const lst& values) {
    struct Outside : map_function {
        const lst& values;
        explicit Outside(const lst& v) : values(v) {}
        ex operator()(const ex& x) override {
            if (is_ex_the_function(x, side) || is_ex_the_function(x, sign)) return x;
            if (is_a<symbol>(x)) return x.subs(values);
            return x.map(*this);
        }
    } outside(values);
    return outside(e);
}

// A rate project(r, z, low, high) of its own state z, with r free of z: step() takes the
// midpoint step of r and stops it at the bound (ctrlgen::project_step).
bool projected_rate(const ex& rate, const ex& z) {
    return is_ex_the_function(rate, project) && rate.op(1).is_equal(z) && !depends_on(rate.op(0), lst{z}) &&
           !depends_on(rate.op(2), lst{z}) && !depends_on(rate.op(3), lst{z});
}



Argument named(const std::string& name, Type type, bool output = false) { return {name, std::move(type), output, true}; }

ExprId list_of(ExprPool& pool, const std::vector<std::vector<numeric>>& rows) {
    Expr e;
    e.kind = Expr::Kind::list;
    for (const auto& row : rows)
        for (const numeric& v : row) e.args.push_back(pool.number(v));
    return pool.add(e);
}

Statement own_call(const std::string& name, std::vector<ExprId> args) {
    Statement s = Statement::call(name, std::move(args));
    s.own = true;
    return s;
}

Statement zeroed(Type type, const std::string& name, bool constant) {
    Statement s;
    s.kind = Statement::Kind::declare;
    s.type = std::move(type);
    s.name = name;
    s.mutable_local = !constant;
    return s;
}

Type controller_states() { return Type::vector(0, "kControllerStates"); }

// prepare(memory, dt) of linear states: each distinct block's Ad, Bd by
// zero_order_hold of its own A and B.
Function linear_prepare(const LawContext& context, const LinearStates& linear) {
    ExprPool& pool = context.module.expressions;
    Function f;
    f.name = "prepare";
    f.result = Type::none();
    f.arguments = {named("memory", memory_type(context.law), true), named("dt", Type::scalar())};
    f.notes = {"The discretisation for the step dt, into memory: what step() computes when dt differs from",
               "the last call's. Call it before the control loop starts, so that the first period costs",
               "what the others do."};
    // dt stored first: stored after the calls of zero_order_hold, dt was live across
    // them, and step(), which inlines prepare(), saved and restored a register for it
    // on every call.
    f.body.push_back(Statement::assign(Place{"memory", "hold_step", {}}, pool.root("dt")));
    const bool several = linear.blocks.size() > 1;
    for (const LinearBlock& block : linear.blocks) {
        if (block.same_as >= 0) continue;
        const int size = static_cast<int>(block.states.size()), m = static_cast<int>(block.inputs.size());
        const std::string number = block.Ad.substr(std::string("hold_Ad").size());
        if (several) {
            auto reads = [&](const LinearBlock& user) {
                return block_states(context.law, user) + (m ? " from " + block_inputs(linear, user) : ", reading no input");
            };
            std::string text = reads(block), same;
            for (const LinearBlock& user : linear.blocks)
                if (&user != &block && user.Ad == block.Ad) same += (same.empty() ? "" : "; ") + reads(user);
            if (!same.empty()) text += ", and with the same A and B: " + same;
            Statement note = Statement::comment(text + ".");
            note.wrap = true;
            f.body.push_back(note);
        }
        f.body.push_back(Statement::declare(Type::matrix(size, size), "A" + number, list_of(pool, block.A)));
        const ExprId memory_Ad = pool.read(Place{"memory", block.Ad, {}});
        if (m) {
            f.body.push_back(Statement::declare(Type::matrix(size, m), "B" + number, list_of(pool, block.B)));
            f.body.push_back(Statement::call("zero_order_hold", {pool.root("A" + number), pool.root("B" + number), pool.root("dt"),
                                                                 memory_Ad, pool.read(Place{"memory", block.Bd, {}})}));
        } else {
            f.body.push_back(zeroed(Type::matrix(size, 0), "B" + number, true));
            f.body.push_back(zeroed(Type::matrix(size, 0), "Bd" + number, false));
            f.body.push_back(Statement::call("zero_order_hold", {pool.root("A" + number), pool.root("B" + number), pool.root("dt"),
                                                                 memory_Ad, pool.root("Bd" + number)}));
        }
    }
    return f;
}

// The states' new values z[i] in step(): z+ = Ad z + Bd w block by block,
// the structurally nonzero products only.
Block linear_update(const LawContext& context, const LinearStates& linear) {
    ExprPool& pool = context.module.expressions;
    Block body;
    body.push_back(Statement::comment(
        linear.blocks.size() > 1
            ? fmt::format("z+ = Ad z + Bd w in {} independent blocks, the products that are not 0 for every dt.", linear.blocks.size())
            : "z+ = Ad z + Bd w, the products that are not 0 for every dt."));
    body.push_back(zeroed(controller_states(), "z", false));
    for (const LinearBlock& block : linear.blocks)
        for (size_t i = 0; i < block.states.size(); ++i) {
            std::vector<ExprId> terms;
            const int row = static_cast<int>(i);
            for (size_t j = 0; j < block.states.size(); ++j)
                if (block.Ad_nonzero[i][j])
                    terms.push_back(pool.product(false, {pool.read(Place{"memory", block.Ad, {row, static_cast<int>(j)}}),
                                                         pool.read(Place{"memory", context.law.states[block.states[j]].name, {}})}));
            for (size_t k = 0; k < block.inputs.size(); ++k)
                if (block.Bd_nonzero[i][k])
                    terms.push_back(pool.product(false, {pool.read(Place{"memory", block.Bd, {row, static_cast<int>(k)}}),
                                                         pool.read(place_of(linear.inputs[block.inputs[k]]))}));
            const ExprId value = terms.size() == 1 ? terms[0] : pool.sum(terms, std::vector<bool>(terms.size(), false));
            Statement update = Statement::assign(Place{"z", {}, {static_cast<int>(block.states[i])}}, value);
            update.layout = Statement::Layout::between_terms;  // lines broken between the products, never inside one
            body.push_back(update);
        }
    return body;
}

// `const Control<Scalar> out = control(...)` and the return on a fault: what every step() starts with.
Block step_start(const LawContext& context, bool coefficients) {
    ExprPool& pool = context.module.expressions;
    std::vector<ExprId> args;
    for (const Argument& a : leading_arguments(context, coefficients)) args.push_back(pool.root(a.name));
    args.push_back(pool.root("memory"));
    Statement fault = Statement::if_then(pool.relation("==", pool.read(Place{"out", "mode", {}}), pool.mode_value("fault")),
                                         {Statement::ret_named("out")});
    fault.trailing = "the states stay as they were";
    return {Statement::declare(Type::record("Control"), "out", pool.invoke("control", args)), fault};
}

// Anti-windup by conditional integration (while an input is at its limit the
// states with integral action keep their values), then the new states stored.
Block store_states(const LawContext& context, bool from_next) {
    ExprPool& pool = context.module.expressions;
    const Law& law = context.law;
    const std::vector<std::string> limited = limited_modes(law);
    bool holds = false;
    for (const ControllerState& z : law.states) holds = holds || z.integrates;
    Block body;
    if (holds && !limited.empty()) {
        std::vector<ExprId> tests;
        for (const std::string& m : limited) tests.push_back(pool.relation("==", pool.read(Place{"out", "mode", {}}), pool.mode_value(m)));
        body.push_back(Statement::comment("An input at its limit: the integrating states hold (anti-windup)."));
        body.push_back(Statement::declare(Type::boolean(), "limited", tests.size() == 1 ? tests[0] : pool.logical("||", tests)));
    }
    for (size_t i = 0; i < law.states.size(); ++i) {
        const ExprId value = from_next ? pool.root("next_" + law.states[i].name) : pool.read(Place{"z", {}, {static_cast<int>(i)}});
        Statement store = Statement::assign(Place{"memory", law.states[i].name, {}}, value);
        if (holds && !limited.empty() && law.states[i].integrates)
            body.push_back(Statement::if_then(pool.negation(pool.root("limited")), {store}));
        else
            body.push_back(store);
    }
    body.push_back(Statement::ret_named("out"));
    return body;
}

// step(): the signature's arguments.
std::vector<Argument> step_arguments(const LawContext& context, bool coefficients) {
    std::vector<Argument> args = leading_arguments(context, coefficients);
    args.push_back(named("memory", memory_type(context.law), true));
    args.push_back(named("dt", Type::scalar()));
    return args;
}

Function prepare_stub(const LawContext& context, const std::string& note) {
    Function f;
    f.name = "prepare";
    f.result = Type::none();
    f.arguments = {{"", memory_type(context.law), true, false}, {"", Type::scalar(), false, false}};
    f.notes = {note};
    return f;
}

}  // namespace

namespace {

std::string listed(const std::vector<std::string>& names) {
    std::string t;
    for (size_t i = 0; i < names.size(); ++i) t += (i ? (i + 1 == names.size() ? " and " : ", ") : "") + names[i];
    return t;
}

// What step()'s comment says of how each state advances.
std::string straight_step_doc(const LawContext& context, const StepPlan& plan, const lst& signals) {
    const Law& law = context.law;
    std::vector<std::string> linear_names, midpoint_names, projected_names;
    for (size_t i = 0; i < law.states.size(); ++i) (plan.linear[i] ? linear_names : midpoint_names).push_back(law.states[i].name);
    for (size_t i = 0; i < law.states.size(); ++i)
        if (!plan.linear[i] && projected_rate(law.states[i].derivative.subs(signals), law.states[i].symbol))
            projected_names.push_back(law.states[i].name);
    std::string what;
    if (!linear_names.empty())
        what = listed(linear_names) + (linear_names.size() == 1 ? " is" : " are") + " linear in " +
               (linear_names.size() == 1 ? "itself" : "themselves") +
               " (z' = -a z + ...): Heun's step in closed form, z+ = z + dt (1 - a dt/2) z'";
    if (!midpoint_names.empty())
        what += (what.empty() ? "" : "; ") + listed(midpoint_names) +
                " by the midpoint rule (second order: a rate reads the states before it at "
                "the middle of the step, itself only in side() or project()" +
                (projected_names.empty() ? std::string() : "; " + listed(projected_names) + " stopped at a projection bound the step reaches") +
                ")";
    return "One control period: u = control(...) at " + context.measured + ", applied and held for dt; the controller's "
           "states advance by dt with " + context.measured + " and u held: " + what + ".";
}

// The new values in order, each a name the later ones read: next_<state>, and mid_<state> =
// (start + next)/2 where a later rate reads a state at the middle of the step.
std::vector<Assignment> straight_targets(const Law& law, const StepPlan& plan, const lst& signals,
                                         std::map<std::string, std::string>& access) {
    const size_t n = law.states.size();
    const realsymbol dt("dt");
    access["dt"] = "dt";
    std::vector<Assignment> targets;
    std::vector<realsymbol> next, mid;
    for (size_t i = 0; i < n; ++i) {
        next.push_back(realsymbol("next_" + law.states[i].name));
        mid.push_back(realsymbol("mid_" + law.states[i].name));
        access[next[i].get_name()] = next[i].get_name();
        access[mid[i].get_name()] = mid[i].get_name();
    }
    // The linear states' step gains dt (1 - a dt/2), one per distinct a (dt itself for a = 0).
    std::vector<std::pair<std::string, realsymbol>> gains;
    for (size_t i = 0; i < n; ++i) {
        if (!plan.linear[i]) continue;
        ex g = dt;
        if (!plan.rate_of[i].is_zero()) {
            const std::string key = to_text(plan.rate_of[i]);
            size_t q = 0;
            while (q < gains.size() && gains[q].first != key) ++q;
            if (q == gains.size()) {
                gains.push_back({key, realsymbol(fmt::format("heun_gain{}", q))});
                access[gains[q].second.get_name()] = gains[q].second.get_name();
                targets.push_back({"const Scalar " + gains[q].second.get_name(), dt * (1 - plan.rate_of[i] * dt / 2)});
            }
            g = gains[q].second;
        }
        targets.push_back({"const Scalar " + next[i].get_name(), law.states[i].symbol + g * law.states[i].derivative.subs(signals)});
    }
    std::vector<bool> has_mid(n, false);
    lst middle;
    for (size_t j = 0; j < n; ++j) {
        if (plan.linear[j]) continue;
        const ex rate = law.states[j].derivative.subs(signals);
        for (size_t l = 0; l < n; ++l) {
            const bool before = plan.linear[l] || l < j;  // the linear ones, and the midpoint ones before j
            if (!before || has_mid[l] || !depends_on(rate, lst{law.states[l].symbol})) continue;
            targets.push_back({"const Scalar " + mid[l].get_name(), (law.states[l].symbol + next[l]) / 2});
            middle.append(law.states[l].symbol == mid[l]);
            has_mid[l] = true;
        }
        // A projected rate, project(r, z, low, high) with r free of z: the midpoint step of r, stopped
        // at the bound it reaches within the step (second order, and where the exact solution stops).
        const ex& z = law.states[j].symbol;
        if (projected_rate(rate, z)) {
            targets.push_back({"const Scalar " + next[j].get_name(), project_step(z, dt * rate.op(0).subs(middle), rate.op(2), rate.op(3))});
            continue;
        }
        // The state's own value, which its rate reads only in side() (where a projection stops it), by
        // Heun's method: at the start and at the end of an Euler step (a full step where both agree).
        const ex at_start = substituted_outside_sides(rate, middle);
        if (!depends_on(at_start, lst{z})) {  // the rate does not read the state itself: the midpoint step is all
            targets.push_back({"const Scalar " + next[j].get_name(), law.states[j].symbol + dt * at_start});
            continue;
        }
        const realsymbol end("euler_" + law.states[j].name);
        access[end.get_name()] = end.get_name();
        targets.push_back({"const Scalar " + end.get_name(), law.states[j].symbol + dt * at_start});
        const ex at_end = at_start.subs(law.states[j].symbol == end);
        targets.push_back({"const Scalar " + next[j].get_name(), law.states[j].symbol + dt * (at_start + at_end) / 2});
    }
    return targets;
}

std::set<std::string> parameter_names(const LawContext& context) {
    std::set<std::string> parameters = model_parameters(context.model);
    for (const LawParameter& p : context.law.parameters) parameters.insert(p.name);
    return parameters;
}

// step() for states advanced as `plan` says (step_plan()), in one straight line of arithmetic.
Function straight_step(const LawContext& context, const StepPlan& plan, CoefficientSet* coefficients) {
    const Law& law = context.law;
    const lst signals = step_signal_expressions(law);
    Function f;
    f.name = "step";
    f.variant = coefficients ? "coefficients" : "";
    f.result = Type::record("Control");
    f.arguments = step_arguments(context, coefficients != nullptr);
    f.doc = straight_step_doc(context, plan, signals);
    f.body = step_start(context, coefficients != nullptr);
    std::map<std::string, std::string> access = context.access;
    law_access(law, access, "memory");
    reference_access(law, access);
    for (size_t j = 0; j < law.plant_input_symbols.size(); ++j) access[law.plant_input_symbols[j].get_name()] = fmt::format("out.u[{}]", j);
    for (const Signal& sig : law.signals)
        if (sig.held) access[sig.name] = "out." + sig.name;
    const std::vector<Assignment> targets = straight_targets(law, plan, signals, access);
    AssignmentOptions options;
    options.coefficients = coefficients;
    options.lowering = context.options;
    for (Statement& s : assignments(context.module.expressions, access, folded_constants(context.model), parameter_names(context),
                                    targets, options))
        f.body.push_back(std::move(s));
    for (Statement& s : store_states(context, true)) f.body.push_back(std::move(s));
    return f;
}

// step() of linear states: the exact discretisation, computed when dt changes.
Function linear_step(const LawContext& context, const LinearStates& linear, bool coefficients) {
    ExprPool& pool = context.module.expressions;
    Function f;
    f.name = "step";
    f.variant = coefficients ? "coefficients" : "";
    f.result = Type::record("Control");
    f.arguments = step_arguments(context, coefficients);
    std::string inputs;
    for (size_t j = 0; j < linear.inputs.size(); ++j) inputs += (j ? ", " : "") + linear.inputs[j];
    f.notes = {"One control period: u = control(...) at " + context.measured + ", applied and held for dt. The controller's",
               "states are linear, z' = A z + B w with w = (" + inputs + ") held over the",
               "step, and advance by their exact discretisation z+ = Ad z + Bd w, computed when dt changes."};
    if (linear.blocks.size() > 1)
        f.notes.push_back(fmt::format("A is block diagonal: {} blocks of states that advance independently (equal ones share Ad, Bd).",
                                      linear.blocks.size()));
    // The discretisation for a new dt first, before control(): a call made with
    // values of control() still to be used after it made the compiler keep
    // them in callee-saved registers, saved and restored on every call (10
    // estimated cycles on the Cortex-M4F: tank_level::level_pi, the PIDs on an
    // output). Ad and Bd are no state: a fault still leaves the states as they were.
    Statement prepare = own_call("prepare", {pool.root("memory"), pool.root("dt")});
    f.body.push_back(Statement::if_then(
        pool.negation(pool.group(pool.relation("==", pool.read(Place{"memory", "hold_step", {}}), pool.root("dt")))), {prepare}));
    for (Statement& s : step_start(context, coefficients)) f.body.push_back(std::move(s));
    for (Statement& s : linear_update(context, linear)) f.body.push_back(std::move(s));
    for (Statement& s : store_states(context, false)) f.body.push_back(std::move(s));
    return f;
}

// step() of states no straight line serves: a step of Heun's method over controller_rates().
Function heun_step(const LawContext& context, bool coefficients) {
    ExprPool& pool = context.module.expressions;
    Function f;
    f.name = "step";
    f.variant = coefficients ? "coefficients" : "";
    f.result = Type::record("Control");
    f.arguments = step_arguments(context, coefficients);
    f.notes = {"One control period: u = control(...) at " + context.measured + ", applied and held for dt; the controller's",
               "states advance by dt (Heun's method, second order, " + context.measured + " and u held: they are slow",
               "against a control period, and it needs half the rate evaluations of RK4)."};
    f.body = step_start(context, coefficients);
    f.body.push_back(zeroed(controller_states(), "z", false));
    for (size_t i = 0; i < context.law.states.size(); ++i)
        f.body.push_back(Statement::assign(Place{"z", {}, {static_cast<int>(i)}}, pool.read(Place{"memory", context.law.states[i].name, {}})));
    std::vector<ExprId> args;
    for (const Argument& a : leading_arguments(context, coefficients)) args.push_back(pool.root(a.name));
    args.push_back(pool.read(Place{"out", "u", {}}));
    args.push_back(pool.root("at"));  // the state the rates are evaluated at
    const ExprId rates = pool.invoke("controller_rates", args);
    f.body.push_back(Statement::assign(Place{"z", {}, {}}, pool.call("heun_step", {rates, pool.root("z"), pool.root("dt")})));
    for (Statement& s : store_states(context, false)) f.body.push_back(std::move(s));
    return f;
}

// d/dt of the controller's states at the measurements with the inputs u applied.
Function controller_rates(const LawContext& context, CoefficientSet* coefficients) {
    const Law& law = context.law;
    Function f;
    f.name = "controller_rates";
    f.variant = coefficients ? "coefficients" : "";
    f.result = controller_states();
    f.result_name = "out";
    f.arguments = leading_arguments(context, coefficients != nullptr);
    f.arguments.push_back(named("u", Type::vector(static_cast<int>(law.plant_inputs.size()))));
    f.arguments.push_back(named("z", controller_states()));
    f.notes = {"d/dt of the controller's states z at the measurements " + context.measured + " with the inputs u applied."};
    std::map<std::string, std::string> access = context.access;
    law_access(law, access, "");
    reference_access(law, access);
    for (size_t j = 0; j < law.plant_input_symbols.size(); ++j) access[law.plant_input_symbols[j].get_name()] = fmt::format("u[{}]", j);
    const lst signals = signal_expressions(law);
    std::vector<Assignment> targets;
    for (size_t i = 0; i < law.states.size(); ++i) targets.push_back({fmt::format("out[{}]", i), law.states[i].derivative.subs(signals)});
    AssignmentOptions options;
    options.coefficients = coefficients;
    options.lowering = context.options;
    f.body = assignments(context.module.expressions, access, folded_constants(context.model), parameter_names(context), targets, options);
    for (Argument& a : f.arguments) a.used = reads(context.module.expressions, f.body, a.name);
    f.body.push_back(Statement::ret_named("out"));
    return f;
}

}  // namespace

std::vector<Function> dynamics(const LawContext& context, const std::optional<LinearStates>& linear,
                               const std::optional<StepPlan>& plan, CoefficientSet* coefficients) {
    std::vector<Function> out;
    if (linear && !coefficients) out.push_back(linear_prepare(context, *linear));
    out.push_back(controller_rates(context, coefficients));
    if (linear) {
        out.push_back(linear_step(context, *linear, coefficients != nullptr));
    } else if (plan) {
        if (!coefficients)
            out.push_back(prepare_stub(context, "Nothing to compute ahead for a step length (every controller has prepare(memory, dt))."));
        out.push_back(straight_step(context, *plan, coefficients));
    } else {
        if (!coefficients)
            out.push_back(prepare_stub(context, "Nothing to compute ahead for a step length: the states are nonlinear (step() integrates them)."));
        out.push_back(heun_step(context, coefficients != nullptr));
    }
    return out;
}

}  // namespace ctrlgen::lower
