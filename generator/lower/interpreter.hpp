// An interpreter of the lowered program (lower/program.hpp): runs one
// Function of a Module with its arguments bound to values, in double or in
// float, statement by statement in the program's order and each expression
// in the order its concrete syntax fixes (sums and products left to right,
// one division by the denominator's product, a leading minus on the first
// factor). In float every operation rounds to float, as the generated float
// code does (each literal is the double the printers spell, converted to
// float as `Scalar(0.1)` is), so a run in float is a model of the float code
// and a run in double of the double code: the values of a law or a model
// without compiling what a printer writes.
//
// Calls go through one function, evaluate_call(): the spec language's
// functions (sin, sqrt, abs, sign, pow, ...) and the runtime's kernels
// (runtime/ctrlgen/runtime.hpp: limit, all_finite, side, project,
// project_step, saturate, zero_order_hold, hold_step, heun_step, rk4_step), each computing what
// the runtime computes, in the same operations; a call whose name is a
// function of the module runs that function, and an invoke qualified by
// another module (Expr::module: a loop's call of its observer's update())
// runs that module's function, once the module is bound (bind()).
//
// A read of a place nothing bound (an argument left out, a record field not
// given, an index past the end, a local not declared) is an InterpreterError,
// as is a program that is not well formed (a type mismatch, an assignment to
// a const argument, a function that ends without returning its result).
#pragma once

#include "lower/program.hpp"

#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace ctrlgen::lower {

class InterpreterError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// A value of the program: a scalar, a boolean, an integer, a Mode (by its
// enumerator's index in the Mode enumeration), a vector, a row-major matrix
// or a record (fields by name, in the order they were set).
template <typename Scalar>
struct Value {
    Type::Kind kind = Type::Kind::none;
    Scalar number = Scalar(0);    // scalar (held here, not in `numbers`: no allocation per operation)
    std::vector<Scalar> numbers;  // vector: rows; matrix: rows x cols, row-major
    int rows = 0, cols = 0;
    long whole = 0;               // boolean (0 or 1), integer, mode
    std::string record;           // record: its name (may be empty: matches any record type)
    std::vector<std::string> names;
    std::vector<Value> fields;

    static Value none() { return {}; }
    static Value scalar(Scalar s) {
        Value v;
        v.kind = Type::Kind::scalar;
        v.number = s;
        return v;
    }
    static Value boolean(bool b) { return whole_of(Type::Kind::boolean, b ? 1 : 0); }
    static Value integer(long i) { return whole_of(Type::Kind::integer, i); }
    static Value mode(long index) { return whole_of(Type::Kind::mode, index); }
    static Value vector(std::vector<Scalar> entries) {
        Value v;
        v.kind = Type::Kind::vector;
        v.rows = static_cast<int>(entries.size());
        v.cols = 1;
        v.numbers = std::move(entries);
        return v;
    }
    static Value matrix(int rows, int cols, std::vector<Scalar> row_major) {
        if (row_major.size() != static_cast<size_t>(rows) * static_cast<size_t>(cols))
            throw InterpreterError("interpreter: a matrix of " + std::to_string(rows) + " x " + std::to_string(cols) +
                                   " given " + std::to_string(row_major.size()) + " entries");
        Value v;
        v.kind = Type::Kind::matrix;
        v.rows = rows;
        v.cols = cols;
        v.numbers = std::move(row_major);
        return v;
    }
    static Value record_of(std::string name) {
        Value v;
        v.kind = Type::Kind::record;
        v.record = std::move(name);
        return v;
    }

    // Sets (adds or replaces) a record's field; returns *this for chaining.
    Value& set(const std::string& field, Value value) {
        if (Value* old = find(field)) {
            *old = std::move(value);
        } else {
            names.push_back(field);
            fields.push_back(std::move(value));
        }
        return *this;
    }
    const Value* find(const std::string& field) const {
        for (size_t i = 0; i < names.size(); ++i)
            if (names[i] == field) return &fields[i];
        return nullptr;
    }
    Value* find(const std::string& field) { return const_cast<Value*>(static_cast<const Value&>(*this).find(field)); }
    // The field, else an InterpreterError naming it.
    const Value& at(const std::string& field) const {
        if (const Value* v = find(field)) return *v;
        throw InterpreterError("interpreter: the record " + record + " has no field `" + field + "`");
    }

    Scalar as_scalar() const {
        if (kind != Type::Kind::scalar) throw InterpreterError("interpreter: a scalar expected, " + kind_name() + " given");
        return number;
    }
    bool as_boolean() const {
        if (kind != Type::Kind::boolean) throw InterpreterError("interpreter: a boolean expected, " + kind_name() + " given");
        return whole != 0;
    }
    std::string kind_name() const {
        switch (kind) {
            case Type::Kind::none: return "nothing";
            case Type::Kind::scalar: return "a scalar";
            case Type::Kind::boolean: return "a boolean";
            case Type::Kind::integer: return "an integer";
            case Type::Kind::mode: return "a mode";
            case Type::Kind::vector: return "a vector of " + std::to_string(rows);
            case Type::Kind::matrix: return "a matrix of " + std::to_string(rows) + " x " + std::to_string(cols);
            case Type::Kind::record: return "a record " + record;
        }
        return "?";
    }

private:
    static Value whole_of(Type::Kind kind, long w) {
        Value v;
        v.kind = kind;
        v.whole = w;
        return v;
    }
};

// The one evaluation of calls: `name` (a spec function or a runtime kernel)
// of `args`, in Scalar's arithmetic. A kernel that writes an argument in
// place (limit's u, zero_order_hold's Ad and Bd) updates args[i] for each i
// of written_arguments(name); the interpreter stores those back into the
// places the call read them from. An unknown name or a wrong number or kind
// of arguments is an InterpreterError.
//
// heun_step(rate, z, dt) and rk4_step(rate, z, dt) integrate over a rate
// that is an expression of the state `at` (the program's
// controller_rates(..., at)): args[0] is not a value (none), `rate` computes
// it at a state.
template <typename Scalar>
using Rate = std::function<Value<Scalar>(const Value<Scalar>& at)>;

template <typename Scalar>
Value<Scalar> evaluate_call(const std::string& name, std::vector<Value<Scalar>>& args, const Rate<Scalar>& rate = {});

// The kernels whose first argument is a rate of the state `at`.
bool integrates(const std::string& name);

// The arguments a kernel writes (indices into its arguments); empty for the
// pure functions.
const std::vector<size_t>& written_arguments(const std::string& name);

template <typename Scalar>
class Interpreter {
public:
    using Bindings = std::map<std::string, Value<Scalar>>;

    // The module (and the model's, which a law's module refers to for its
    // sizes, kStates, and its Params) must outlive the interpreter.
    // The module is not to change while the interpreter runs it (its numbers
    // are converted to Scalar once, here).
    explicit Interpreter(const Module& module, const Module* model = nullptr);

    // Binds another module of the model that this one uses (Module::uses,
    // by its name Module::law: a loop's observer), which must outlive the
    // interpreter: an invoke and a Mode enumerator qualified by that module
    // (Expr::module) are that module's, as a record of it is (Type::module),
    // run and made by an interpreter of it (with this one's model).
    void bind(const Module& used);
    // The interpreter of the bound module `name`; an InterpreterError when none is bound by that name.
    const Interpreter& used(const std::string& name) const;

    struct Run {
        Value<Scalar> result;  // what the function returned (none for a function of no result)
        Bindings outputs;      // every output argument (Memory&) as the function left it
    };

    // Runs `f` (a function of the module) with its arguments bound by name;
    // an argument left out is unbound (reading it throws), a binding that
    // names no argument throws.
    Run run(const Function& f, Bindings arguments) const;
    // The function of that name and variant ("" or "coefficients"); of
    // several, the first that does not forward to another (with default
    // arguments), the one that takes every argument.
    Run run(const std::string& name, Bindings arguments, const std::string& variant = {}) const;
    const Function& function(const std::string& name, const std::string& variant = {}) const;

    // One expression of the module's pool with the places it reads bound
    // (read only): the value of a parameter-only subexpression at the spec's
    // values, say, as the code computes it.
    Value<Scalar> evaluate(ExprId expression, Bindings places) const;

    // A value of type t as `T{}` makes it in the generated code: 0, false,
    // the first mode, zeros; a record of the module with each field at its
    // `initial` (Gains{}, Memory{}) or zero.
    Value<Scalar> zero(const Type& t) const;
    Value<Scalar> defaults(const std::string& record) const { return zero(Type::record(record)); }

    // The Mode enumeration's index of an enumerator and back.
    long mode_index(const std::string& enumerator) const;
    const std::string& mode_name(long index) const;

    const Module& module() const { return module_; }
    const Module* model_module() const { return model_; }
    // The number node `id` as a Scalar literal: the double the printers spell, as Scalar(0.1) converts it.
    Scalar literal(ExprId id) const { return literals_[static_cast<size_t>(id)]; }

    // A constant of the module, else of the model's (in `scope`: design_time);
    // nullptr where neither has it.
    const Constant* constant(const std::string& name, const std::string& scope = {}) const;
    // A size as a type gives it: the literal, or the integer constant named
    // (kStates); -1 where the name is no constant of either module.
    int size(int literal, const std::string& name) const;

private:
    const Enumeration& modes() const;
    const Module& module_;
    const Module* model_;
    std::vector<Scalar> literals_;  // per node of the pool: its number's value (0 for other nodes)
    std::map<std::string, std::shared_ptr<const Interpreter>> used_;  // the bound modules', by name
};

// What a place reads as text, for messages: p.m, x[0], out(0, 2).
std::string place_text(const Place& p);

}  // namespace ctrlgen::lower
