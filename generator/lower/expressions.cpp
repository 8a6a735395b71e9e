// The interpreter's expressions and calls: Execution's members that evaluate
// an expression node (lower/execution.hpp).
#include "lower/execution.hpp"

#include <algorithm>

namespace ctrlgen::lower::detail {

// ---------------------------------------------------------------- expressions

template <typename Scalar>
Value<Scalar> Execution<Scalar>::evaluate(ExprId id) {
    if (id < 0 || static_cast<size_t>(id) >= pool_.size()) fail("an expression that is not in the pool");
    const Expr& e = pool_[id];
    const auto only_argument = [&] {
        if (e.args.size() != 1) fail("a group or negation of " + std::to_string(e.args.size()) + " expressions");
        return evaluate(e.args[0]);
    };
    switch (e.kind) {
        case Expr::Kind::number: return V::scalar(interpreter_.literal(id));
        case Expr::Kind::constant: return constant_value(e);
        case Expr::Kind::invoke: return invoke(e.name, e.args, e.module);
        case Expr::Kind::list: return list(e);
        case Expr::Kind::read: return read(e.place);
        case Expr::Kind::sum: return sum(e);
        case Expr::Kind::product: return product(e);
        case Expr::Kind::group: return only_argument();
        case Expr::Kind::call: return call(e.name, e.args);
        case Expr::Kind::relation: return relation(e);
        case Expr::Kind::logical: return logical(e);
        case Expr::Kind::negation: return V::boolean(!only_argument().as_boolean());
        case Expr::Kind::mode_value:
            return V::mode((e.module.empty() ? interpreter_ : interpreter_.used(e.module)).mode_index(e.name));
        case Expr::Kind::mode_index: {
            const V mode = read(e.place);
            if (mode.kind != Type::Kind::mode) fail("the mode index of " + place_text(e.place) + ", " + mode.kind_name());
            return V::scalar(static_cast<Scalar>(mode.whole));
        }
    }
    fail("an expression of unknown kind");
}

// pi (the double nearest it, as a Scalar: as the printers spell it), true
// and false, a zero record (the zero Reference a forwarding call passes:
// `place` names the record) and a scoped constant of the module
// (design_time.m: `place` is the scope and the name).
template <typename Scalar>
Value<Scalar> Execution<Scalar>::constant_value(const Expr& e) {
    if (e.name == "pi") return V::scalar(static_cast<Scalar>(3.141592653589793));
    if (e.name == "true" || e.name == "false") return V::boolean(e.name == "true");
    if (e.name == "zero") return interpreter_.zero(Type::record(e.place.root));
    if (e.name.empty() && !e.place.field.empty()) {
        const Constant* c = interpreter_.constant(e.place.field, e.place.root);
        if (!c || c->type.kind != Type::Kind::scalar) fail("no scalar constant " + place_text(e.place));
        return V::scalar(static_cast<Scalar>(std::stod(c->value)));
    }
    fail("the constant `" + e.name + "` is unknown");
}

// The entries of a list as a vector; declare, return and assign shape it
// into the matrix their type is (row-major).
template <typename Scalar>
Value<Scalar> Execution<Scalar>::list(const Expr& e) {
    std::vector<Scalar> entries;
    for (ExprId a : e.args) entries.push_back(evaluate(a).as_scalar());
    return V::vector(std::move(entries));
}

// Left to right, each term added or subtracted as it comes: ((a + b) - c) + d.
template <typename Scalar>
Value<Scalar> Execution<Scalar>::sum(const Expr& e) {
    if (e.args.empty()) fail("an empty sum");
    if (!e.negated.empty() && e.negated.size() != e.args.size()) fail("a sum whose signs are not one per term");
    if (!e.negated.empty() && e.negated[0]) fail("a sum that subtracts its first term");
    Scalar total = evaluate(e.args[0]).as_scalar();
    for (size_t i = 1; i < e.args.size(); ++i) {
        const Scalar term = evaluate(e.args[i]).as_scalar();
        total = !e.negated.empty() && e.negated[i] ? total - term : total + term;
    }
    return V::scalar(total);
}

// -a*b*c/(d*e) is (((-a)*b)*c)/(d*e): the minus on the first factor, the
// factors left to right, one division by the denominator's product.
template <typename Scalar>
Value<Scalar> Execution<Scalar>::product(const Expr& e) {
    // Without its parentheses a/d*e divides by d only: not what the program says.
    if (!e.grouped && e.denominator.size() > 1) fail("a product divided by several factors without their parentheses");
    Scalar value = e.args.empty() ? Scalar(1) : evaluate(e.args[0]).as_scalar();
    if (e.negative) value = -value;
    for (size_t i = 1; i < e.args.size(); ++i) value = value * evaluate(e.args[i]).as_scalar();
    if (e.denominator.empty()) return V::scalar(value);
    Scalar divisor = evaluate(e.denominator[0]).as_scalar();
    for (size_t i = 1; i < e.denominator.size(); ++i) divisor = divisor * evaluate(e.denominator[i]).as_scalar();
    return V::scalar(value / divisor);
}

template <typename Scalar>
Value<Scalar> Execution<Scalar>::relation(const Expr& e) {
    if (e.args.size() != 2) fail("a relation of " + std::to_string(e.args.size()) + " expressions");
    const V a = evaluate(e.args[0]), b = evaluate(e.args[1]);
    if (a.kind != b.kind) fail("compares " + a.kind_name() + " with " + b.kind_name());
    const auto compare = [&](auto x, auto y) {
        if (e.name == "<") return x < y;
        if (e.name == "<=") return x <= y;
        if (e.name == ">") return x > y;
        if (e.name == ">=") return x >= y;
        if (e.name == "==") return x == y;
        if (e.name == "!=") return x != y;
        fail("the relation `" + e.name + "` is unknown");
    };
    if (a.kind == Type::Kind::scalar) return V::boolean(compare(a.number, b.number));
    if (a.kind == Type::Kind::mode || a.kind == Type::Kind::integer || a.kind == Type::Kind::boolean)
        return V::boolean(compare(a.whole, b.whole));
    fail("compares " + a.kind_name());
}

// && and || as C evaluates them: left to right, stopping at the first
// operand that decides (a kernel with a side effect, limit(), runs only
// then); | and & evaluate every operand, left to right (each input's
// limit() applied: limit(u0, ...) | limit(u1, ...)).
template <typename Scalar>
Value<Scalar> Execution<Scalar>::logical(const Expr& e) {
    const bool lazy = e.name == "&&" || e.name == "||";
    if (!lazy && e.name != "|" && e.name != "&") fail("the logical operator `" + e.name + "` is unknown");
    if (e.args.empty()) fail("a logical operator of no operands");
    const bool deciding = e.name == "||" || e.name == "|";
    bool decided = false;
    for (ExprId a : e.args) {
        decided = evaluate(a).as_boolean() == deciding || decided;
        if (decided && lazy) break;
    }
    return V::boolean(decided ? deciding : !deciding);
}

// ---------------------------------------------------------------- calls

// A spec function or a kernel through evaluate_call(), whose written
// arguments are stored back.
template <typename Scalar>
Value<Scalar> Execution<Scalar>::call(const std::string& name, const std::vector<ExprId>& args) {
    std::vector<V> values;
    values.reserve(args.size());
    // An integrator's first argument is a rate of the state `at`: evaluated
    // at each stage's state, not here.
    const bool integrator = integrates(name) && !args.empty();
    for (size_t i = 0; i < args.size(); ++i) values.push_back(integrator && i == 0 ? V::none() : evaluate(args[i]));
    const Rate<Scalar> rate = [&](const V& at) {
        scopes_.push_back(Scope{{"at", Local{at, false}}});
        V r = evaluate(args[0]);
        scopes_.pop_back();
        return r;
    };
    V result;
    try {
        result = evaluate_call<Scalar>(name, values, integrator ? rate : Rate<Scalar>{});
    } catch (const InterpreterError& error) {
        // The kernel's own message gets this function's name; one from the
        // rate (evaluated here) has it already.
        const std::string what = error.what(), own = "interpreter: ";
        if (what.rfind(own + f_.name, 0) == 0) throw;
        fail(what.rfind(own, 0) == 0 ? what.substr(own.size()) : what);
    }
    for (size_t i : written_arguments(name)) {
        if (pool_[args[i]].kind != Expr::Kind::read) fail(name + "() writes its argument " + std::to_string(i + 1) + ", not a place");
        store(pool_[args[i]].place, std::move(values[i]));
    }
    return result;
}

// A function of the module by that name, of the arguments' types; of the
// bound module `of` when that is given (a loop's call of its observer).
template <typename Scalar>
Value<Scalar> Execution<Scalar>::invoke(const std::string& name, const std::vector<ExprId>& args, const std::string& of) {
    std::vector<V> values;
    values.reserve(args.size());
    for (ExprId a : args) values.push_back(evaluate(a));
    if (!of.empty()) {
        const Interpreter<Scalar>& used = interpreter_.used(of);
        if (const Function* callee = module_function(used.module(), name, values))
            return call_function(used, *callee, args, std::move(values));
        fail("calls " + of + "::" + name + "(), which is no function of the module " + of);
    }
    if (const Function* callee = module_function(interpreter_.module(), name, values))
        return call_function(interpreter_, *callee, args, std::move(values));
    // A law's function may call the model's (measure() calls outputs()).
    if (const Module* model = interpreter_.model_module())
        if (const Function* callee = module_function(*model, name, values)) {
            const Interpreter<Scalar> model_program(*model);
            return call_function(model_program, *callee, args, std::move(values));
        }
    fail("calls " + name + "(), which is no function of the module");
}

// fault(out): u zero, the mode `fault`, the rest of out as it was.
template <typename Scalar>
void Execution<Scalar>::fault(const std::vector<ExprId>& args) {
    if (args.size() != 1 || pool_[args[0]].kind != Expr::Kind::read) fail("fault() of something other than a place");
    Place u = pool_[args[0]].place, mode = u;
    if (!u.field.empty() || !u.index.empty()) fail("fault() of " + place_text(u) + ", not a whole record");
    u.field = "u";
    mode.field = "mode";
    V zero = read(u);
    std::fill(zero.numbers.begin(), zero.numbers.end(), Scalar(0));
    store(u, std::move(zero));
    store(mode, V::mode(interpreter_.mode_index("fault")));
}

template <typename Scalar>
bool Execution<Scalar>::defines(const std::string& name) const {
    for (const Function& f : interpreter_.module().functions)
        if (f.name == name) return true;
    return false;
}

template <typename Scalar>
const Function* Execution<Scalar>::module_function(const Module& module, const std::string& name,
                                                   const std::vector<V>& values) const {
    bool named = false;
    const Function* found = nullptr;  // of several that take the values, one that does not forward
    for (const Function& f : module.functions) {
        if (f.name != name) continue;
        named = true;
        if (f.arguments.size() != values.size() || (found && !found->forwarding)) continue;
        bool takes = true;
        for (size_t i = 0; i < values.size() && takes; ++i) takes = fits(f.arguments[i].type, values[i]);
        if (takes && (!found || !f.forwarding)) found = &f;
    }
    if (named && !found) fail("calls " + name + "() with arguments none of its variants takes");
    return found;
}

// The callee in an execution of its own (by `runner`, the interpreter of the
// module it is in), its arguments bound in order; its output arguments
// (Memory&) stored back into the places they were read from.
template <typename Scalar>
Value<Scalar> Execution<Scalar>::call_function(const Interpreter<Scalar>& runner, const Function& callee,
                                               const std::vector<ExprId>& args, std::vector<V> values) {
    if (depth_ >= kMaxDepth) fail("calls " + callee.name + "() nested " + std::to_string(kMaxDepth) + " deep (a recursion?)");
    typename Interpreter<Scalar>::Bindings bindings;
    for (size_t i = 0; i < values.size(); ++i)
        if (!callee.arguments[i].name.empty()) bindings[callee.arguments[i].name] = std::move(values[i]);  // unnamed: not read
    Execution inner(runner, callee, depth_ + 1);
    auto run = inner.run(std::move(bindings));
    for (size_t i = 0; i < args.size(); ++i) {
        const Argument& a = callee.arguments[i];
        if (!a.output || a.name.empty()) continue;
        if (pool_[args[i]].kind != Expr::Kind::read) fail(callee.name + "() writes its argument `" + a.name + "`, not a place");
        store(pool_[args[i]].place, std::move(run.outputs.at(a.name)));
    }
    return std::move(run.result);
}

template class Execution<float>;
template class Execution<double>;

}  // namespace ctrlgen::lower::detail
