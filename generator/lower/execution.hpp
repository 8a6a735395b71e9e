// The interpreter's activation of one function (lower/interpreter.hpp):
// private to generator/lower/interpreter.cpp and expressions.cpp, which
// define its members (statements and places; expressions and calls).
#pragma once

#include "lower/interpreter.hpp"

#include <map>
#include <optional>

namespace ctrlgen::lower::detail {

// One activation of a function: its scopes (arguments, then one per block)
// and the evaluation of its statements and expressions.
template <typename Scalar>
class Execution {
public:
    using V = Value<Scalar>;
    Execution(const Interpreter<Scalar>& interpreter, const Function& f, int depth = 0)
        : interpreter_(interpreter), pool_(interpreter.module().expressions), f_(f), depth_(depth) {}

    typename Interpreter<Scalar>::Run run(typename Interpreter<Scalar>::Bindings arguments);
    V evaluate_in(ExprId id, typename Interpreter<Scalar>::Bindings places) {
        Scope bound;
        for (auto& [name, value] : places) bound[name] = Local{std::move(value), false};
        scopes_.push_back(std::move(bound));
        return evaluate(id);
    }
    // An expression of no place (a field's initial value), of type t.
    V value_of(ExprId id, const Type& t, const std::string& what) {
        V v = evaluate(id);
        check_type(t, v, "the initial value of `" + what + "`");
        return v;
    }

private:
    struct Local {
        V value;
        bool writable = false;
    };
    using Scope = std::map<std::string, Local>;

    [[noreturn]] void fail(const std::string& what) const {
        throw InterpreterError("interpreter: " + f_.name + (f_.variant.empty() ? "" : " (" + f_.variant + ")") + ": " +
                               what);
    }

    // Executes a block in a scope of its own; the returned value when a
    // return statement ran.
    std::optional<V> execute(const Block& block);
    std::optional<V> execute(const Statement& s);
    void declare(const Statement& s);
    V returned(const Statement& s);

    V evaluate(ExprId id);
    V sum(const Expr& e);
    V product(const Expr& e);
    V relation(const Expr& e);
    V logical(const Expr& e);
    V call(const std::string& name, const std::vector<ExprId>& args);
    V invoke(const std::string& name, const std::vector<ExprId>& args, const std::string& of = {});
    void fault(const std::vector<ExprId>& args);
    V constant_value(const Expr& e);
    V list(const Expr& e);
    V call_function(const Interpreter<Scalar>& runner, const Function& callee, const std::vector<ExprId>& args,
                    std::vector<V> values);
    const Function* module_function(const Module& module, const std::string& name, const std::vector<V>& values) const;
    bool defines(const std::string& name) const;

    V read(const Place& p);
    Local* find_local(const std::string& root);
    size_t entry(const V& v, const Place& p, const char* doing) const;
    const V* constant(const std::string& name);
    void store(const Place& p, V value);
    void check_type(const Type& t, const V& v, const std::string& what) const;
    // A list (a vector of entries) as the matrix of type t, row-major; anything else as it is.
    V shaped(const Type& t, V v) const {
        if (t.kind != Type::Kind::matrix || v.kind != Type::Kind::vector) return v;
        const int rows = interpreter_.size(t.rows, t.rows_name), cols = interpreter_.size(t.cols, t.cols_name);
        if (rows < 0 || cols < 0 || static_cast<size_t>(rows) * static_cast<size_t>(cols) != v.numbers.size()) return v;
        return V::matrix(rows, cols, std::move(v.numbers));
    }
    // Whether v is of type t: its kind, its record, its sizes where they are known.
    bool fits(const Type& t, const V& v) const {
        if (t.kind != v.kind) return false;
        // A record type of no name takes any record (fault(Result& out) takes an Output or a Control).
        if (t.kind == Type::Kind::record) return t.name.empty() || v.record.empty() || v.record == t.name;
        if (t.kind != Type::Kind::vector && t.kind != Type::Kind::matrix) return true;
        const int rows = interpreter_.size(t.rows, t.rows_name), cols = t.kind == Type::Kind::vector ? 1 : interpreter_.size(t.cols, t.cols_name);
        return (rows < 0 || rows == v.rows) && (cols < 0 || cols == v.cols);
    }

    const Interpreter<Scalar>& interpreter_;
    const ExprPool& pool_;
    const Function& f_;
    std::vector<Scope> scopes_;
    std::map<std::string, V> constants_;  // the module's constants read so far
    int depth_ = 0;                       // calls of module functions this one is nested in
    static constexpr int kMaxDepth = 64;
};

}  // namespace ctrlgen::lower::detail
