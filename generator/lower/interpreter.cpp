#include "lower/interpreter.hpp"

#include "lower/execution.hpp"

#include "symbolic/calculus.hpp"

#include <optional>

namespace ctrlgen::lower {

std::string place_text(const Place& p) {
    std::string s = p.root;
    if (!p.field.empty()) s += "." + p.field;
    if (p.index.size() == 1) s += "[" + std::to_string(p.index[0]) + "]";
    if (p.index.size() == 2) s += "(" + std::to_string(p.index[0]) + ", " + std::to_string(p.index[1]) + ")";
    return s;
}

namespace detail {

template <typename Scalar>
typename Interpreter<Scalar>::Run Execution<Scalar>::run(typename Interpreter<Scalar>::Bindings arguments) {
    Scope bound;
    for (const Argument& a : f_.arguments) {
        auto it = arguments.find(a.name);
        if (it == arguments.end()) continue;  // unbound: reading it throws
        check_type(a.type, it->second, "the argument `" + a.name + "`");
        bound[a.name] = Local{std::move(it->second), a.output};
        arguments.erase(it);
    }
    if (!arguments.empty()) fail("no argument `" + arguments.begin()->first + "`");
    scopes_.push_back(std::move(bound));
    if (!f_.result_name.empty()) scopes_.back()[f_.result_name] = Local{interpreter_.zero(f_.result), true};
    std::optional<V> result = execute(f_.body);
    if (!result) {
        if (f_.result.kind != Type::Kind::none) fail("ends without returning its result");
        result = V::none();
    }
    result = shaped(f_.result, std::move(*result));
    check_type(f_.result, *result, "the result");
    typename Interpreter<Scalar>::Run run{std::move(*result), {}};
    for (const Argument& a : f_.arguments)
        if (a.output) {
            const auto it = scopes_.front().find(a.name);
            if (it != scopes_.front().end()) run.outputs[a.name] = it->second.value;
        }
    return run;
}

template <typename Scalar>
std::optional<Value<Scalar>> Execution<Scalar>::execute(const Block& block) {
    scopes_.emplace_back();
    for (const Statement& s : block) {
        if (std::optional<V> r = execute(s)) {
            scopes_.pop_back();
            return r;
        }
    }
    scopes_.pop_back();
    return std::nullopt;
}

template <typename Scalar>
std::optional<Value<Scalar>> Execution<Scalar>::execute(const Statement& s) {
    switch (s.kind) {
        case Statement::Kind::declare: declare(s); return std::nullopt;
        case Statement::Kind::assign:
            if (!s.value) fail("an assignment to " + place_text(s.place) + " of nothing");
            store(s.place, evaluate(*s.value));
            return std::nullopt;
        case Statement::Kind::if_:
            if (!s.value) fail("an if without a condition");
            return evaluate(*s.value).as_boolean() ? execute(s.then_block) : execute(s.else_block);
        case Statement::Kind::ret: return returned(s);
        case Statement::Kind::call:
            // fault(out) is the program's own, which every printer spells (not a Function of the module).
            if (s.own && s.name == "fault" && !defines(s.name)) {
                fault(s.args);
            } else if (s.own) {
                invoke(s.name, s.args);
            } else {
                call(s.name, s.args);
            }
            return std::nullopt;
        case Statement::Kind::comment: return std::nullopt;
    }
    fail("a statement of unknown kind");
}

template <typename Scalar>
void Execution<Scalar>::declare(const Statement& s) {
    // Without a value: zeroed, as `T name{}` makes it.
    V value = s.value ? shaped(s.type, evaluate(*s.value)) : interpreter_.zero(s.type);
    check_type(s.type, value, "the local `" + s.name + "`");
    if (scopes_.back().count(s.name)) fail("the local `" + s.name + "` declared twice");
    scopes_.back()[s.name] = Local{std::move(value), s.mutable_local};
}

template <typename Scalar>
Value<Scalar> Execution<Scalar>::returned(const Statement& s) {
    if (!s.name.empty()) {
        const Local* named = find_local(s.name);
        if (!named) fail("returns `" + s.name + "`, which is not bound");
        return named->value;
    }
    return s.value ? evaluate(*s.value) : V::none();
}

// Each argument's type against what it holds; a vector or matrix also by its size.
template <typename Scalar>
void Execution<Scalar>::check_type(const Type& t, const V& v, const std::string& what) const {
    if (!fits(t, v)) fail(what + " is " + v.kind_name() + ", not of its type");
}

// ---------------------------------------------------------------- places

template <typename Scalar>
typename Execution<Scalar>::Local* Execution<Scalar>::find_local(const std::string& root) {
    for (auto scope = scopes_.rbegin(); scope != scopes_.rend(); ++scope) {
        const auto it = scope->find(root);
        if (it != scope->end()) return &it->second;
    }
    return nullptr;
}

// The value a place reads: a local or argument (innermost scope first), else
// a constant of the module; then its field; then its entry.
template <typename Scalar>
Value<Scalar> Execution<Scalar>::read(const Place& p) {
    const V* v = nullptr;
    if (const Local* local = find_local(p.root)) v = &local->value;
    if (!v) v = constant(p.root);
    if (!v) fail("reads " + place_text(p) + ", which is not bound");
    if (!p.field.empty()) {
        if (v->kind != Type::Kind::record) fail("reads " + place_text(p) + " of " + v->kind_name() + ", not a record");
        v = v->find(p.field);
        if (!v) fail("reads " + place_text(p) + ", which is not bound");
    }
    if (v->kind == Type::Kind::none) fail("reads " + place_text(p) + ", which holds nothing");
    if (p.index.empty()) return *v;
    return V::scalar(v->numbers[entry(*v, p, "reads")]);
}

// The offset of the entry p's index names in v, a vector (one index) or a
// matrix (row, column), else an error.
template <typename Scalar>
size_t Execution<Scalar>::entry(const V& v, const Place& p, const char* doing) const {
    const bool vector = v.kind == Type::Kind::vector && p.index.size() == 1;
    const bool matrix = v.kind == Type::Kind::matrix && p.index.size() == 2;
    if (!vector && !matrix) fail(std::string(doing) + " " + place_text(p) + ", an index into " + v.kind_name());
    const int row = p.index[0], col = matrix ? p.index[1] : 0;
    if (row < 0 || row >= v.rows || col < 0 || col >= v.cols)
        fail(std::string(doing) + " " + place_text(p) + ", past the end of " + v.kind_name());
    return static_cast<size_t>(row) * static_cast<size_t>(v.cols) + static_cast<size_t>(col);
}

// p = value: p's root must be a writable local, the result or an output
// argument; a whole value keeps its kind and size, an entry takes a scalar.
template <typename Scalar>
void Execution<Scalar>::store(const Place& p, V value) {
    Local* local = find_local(p.root);
    if (!local) fail("writes " + place_text(p) + ", which is not bound");
    if (!local->writable) fail("writes " + place_text(p) + ", which is read only");
    V* target = &local->value;
    if (!p.field.empty()) {
        if (target->kind != Type::Kind::record) fail("writes " + place_text(p) + " of " + target->kind_name() + ", not a record");
        V* field = target->find(p.field);
        if (!field && p.index.empty()) {  // a field of a record the caller bound in part
            target->set(p.field, std::move(value));
            return;
        }
        if (!field) fail("writes " + place_text(p) + ", an entry of a field that is not bound");
        target = field;
    }
    if (!p.index.empty()) {
        target->numbers[entry(*target, p, "writes")] = value.as_scalar();
        return;
    }
    if (target->kind == Type::Kind::matrix && value.kind == Type::Kind::vector && value.numbers.size() == target->numbers.size())
        value = V::matrix(target->rows, target->cols, std::move(value.numbers));  // a list
    const bool same_shape = target->kind == value.kind && target->rows == value.rows && target->cols == value.cols &&
                            (target->kind != Type::Kind::record || value.record.empty() || target->record == value.record);
    if (!same_shape) fail("writes " + value.kind_name() + " into " + place_text(p) + ", " + target->kind_name());
    *target = std::move(value);
}

// A constant of the module as a value, parsed at its first read.
template <typename Scalar>
const Value<Scalar>* Execution<Scalar>::constant(const std::string& name) {
    if (const auto it = constants_.find(name); it != constants_.end()) return &it->second;
    if (const Constant* found = interpreter_.constant(name)) {
        const Constant& c = *found;
        V v;
        switch (c.type.kind) {
            case Type::Kind::integer: v = V::integer(std::stol(c.value)); break;
            case Type::Kind::boolean: v = V::boolean(c.value == "true"); break;
            case Type::Kind::scalar: v = V::scalar(static_cast<Scalar>(std::stod(c.value))); break;
            default: fail("the constant `" + name + "` is of a type a constant cannot have");
        }
        return &constants_.emplace(name, std::move(v)).first->second;
    }
    return nullptr;
}

template class Execution<float>;
template class Execution<double>;

}  // namespace detail

using detail::Execution;

// ---------------------------------------------------------------- the interpreter

template <typename Scalar>
Interpreter<Scalar>::Interpreter(const Module& module, const Module* model)
    : module_(module), model_(model), literals_(module.expressions.size(), Scalar(0)) {
    for (size_t id = 0; id < literals_.size(); ++id) {
        const Expr& e = module.expressions[static_cast<ExprId>(id)];
        if (e.kind == Expr::Kind::number) literals_[id] = static_cast<Scalar>(double_of(e.value));
    }
}

template <typename Scalar>
typename Interpreter<Scalar>::Run Interpreter<Scalar>::run(const Function& f, Bindings arguments) const {
    return Execution<Scalar>(*this, f).run(std::move(arguments));
}

template <typename Scalar>
typename Interpreter<Scalar>::Run Interpreter<Scalar>::run(const std::string& name, Bindings arguments,
                                                           const std::string& variant) const {
    return run(function(name, variant), std::move(arguments));
}

template <typename Scalar>
Value<Scalar> Interpreter<Scalar>::evaluate(ExprId expression, Bindings places) const {
    Function context;
    context.name = "an expression";
    return Execution<Scalar>(*this, context).evaluate_in(expression, std::move(places));
}

// A forwarding overload (default arguments) only where no other has the name.
template <typename Scalar>
const Function& Interpreter<Scalar>::function(const std::string& name, const std::string& variant) const {
    const Function* found = nullptr;
    for (const Function& f : module_.functions)
        if (f.name == name && f.variant == variant && (!found || (found->forwarding && !f.forwarding))) found = &f;
    if (found) return *found;
    throw InterpreterError("interpreter: the module has no function " + name +
                           (variant.empty() ? "" : " (" + variant + ")"));
}

template <typename Scalar>
void Interpreter<Scalar>::bind(const Module& used) {
    used_[used.law] = std::make_shared<const Interpreter>(used, model_);
}

template <typename Scalar>
const Interpreter<Scalar>& Interpreter<Scalar>::used(const std::string& name) const {
    const auto it = used_.find(name);
    if (it == used_.end()) throw InterpreterError("interpreter: the module `" + name + "` is not bound (bind() it)");
    return *it->second;
}

template <typename Scalar>
Value<Scalar> Interpreter<Scalar>::zero(const Type& t) const {
    using V = Value<Scalar>;
    // A record of a bound module (a Loop's observer Memory): that module's defaults.
    if (t.kind == Type::Kind::record && !t.module.empty()) return used(t.module).zero(Type::record(t.name, t.scalar_free));
    switch (t.kind) {
        case Type::Kind::none: return V::none();
        case Type::Kind::scalar: return V::scalar(Scalar(0));
        case Type::Kind::boolean: return V::boolean(false);
        case Type::Kind::integer: return V::integer(0);
        case Type::Kind::mode: return V::mode(0);
        case Type::Kind::vector:
        case Type::Kind::matrix: {
            const int rows = size(t.rows, t.rows_name), cols = t.kind == Type::Kind::vector ? 1 : size(t.cols, t.cols_name);
            if (rows < 0 || cols < 0)
                throw InterpreterError("interpreter: no constant " + (rows < 0 ? t.rows_name : t.cols_name) + " gives the size");
            std::vector<Scalar> entries(static_cast<size_t>(rows) * static_cast<size_t>(cols), Scalar(0));
            return t.kind == Type::Kind::vector ? V::vector(std::move(entries)) : V::matrix(rows, cols, std::move(entries));
        }
        case Type::Kind::record: break;
    }
    for (const Record& r : module_.records) {
        if (r.name != t.name) continue;
        // The fields' initial values are numbers or modes; they are evaluated
        // as an expression of a function of no arguments.
        Function defaults;
        defaults.name = "the defaults of " + r.name;
        Execution<Scalar> initial(*this, defaults);
        V value = V::record_of(r.name);
        for (const Field& f : r.fields) value.set(f.name, f.initial ? initial.value_of(*f.initial, f.type, f.name) : zero(f.type));
        return value;
    }
    // A record of the model's module (Params): its own pool holds the defaults.
    if (model_)
        for (const Record& r : model_->records)
            if (r.name == t.name) return Interpreter(*model_).zero(t);
    throw InterpreterError("interpreter: the module has no record " + t.name + " (bind it by its fields)");
}

template <typename Scalar>
const Constant* Interpreter<Scalar>::constant(const std::string& name, const std::string& scope) const {
    for (const Module* m : {&module_, model_})
        if (m)
            for (const Constant& c : m->constants)
                if (c.name == name && c.scope == scope) return &c;
    return nullptr;
}

template <typename Scalar>
int Interpreter<Scalar>::size(int literal, const std::string& name) const {
    if (name.empty()) return literal;
    const Constant* c = constant(name);
    if (!c || c->type.kind != Type::Kind::integer) return -1;
    return std::stoi(c->value);
}

template <typename Scalar>
const Enumeration& Interpreter<Scalar>::modes() const {
    for (const Enumeration& e : module_.enumerations)
        if (e.scope.empty() && e.name == "Mode") return e;
    throw InterpreterError("interpreter: the module has no Mode enumeration");
}

template <typename Scalar>
long Interpreter<Scalar>::mode_index(const std::string& enumerator) const {
    const Enumeration& m = modes();
    for (size_t i = 0; i < m.values.size(); ++i)
        if (m.values[i] == enumerator) return static_cast<long>(i);
    throw InterpreterError("interpreter: the Mode enumeration has no `" + enumerator + "`");
}

template <typename Scalar>
const std::string& Interpreter<Scalar>::mode_name(long index) const {
    const Enumeration& m = modes();
    if (index < 0 || static_cast<size_t>(index) >= m.values.size())
        throw InterpreterError("interpreter: no mode of index " + std::to_string(index));
    return m.values[static_cast<size_t>(index)];
}

template class Interpreter<float>;
template class Interpreter<double>;

}  // namespace ctrlgen::lower
