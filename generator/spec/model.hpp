// The model a spec describes: symbols, the plant's rates, outputs and the
// controller requests, with the source line of everything so that later stages
// can still point at the spec when they reject something.
#pragma once

#include <ginac/ginac.h>

#include <map>
#include <stdexcept>
#include <optional>
#include <string>
#include <vector>

namespace ctrlgen {

// Where something was written: file and 1-based line (0 when unknown).
struct Location {
    std::string file;
    int line = 0;
    std::string str() const { return line > 0 ? file + ":" + std::to_string(line) : file; }
};

// Every rejected input is reported as one of these; the message already starts
// with "FILE:LINE: ".
class SpecError : public std::runtime_error {
public:
    SpecError(const Location& where, const std::string& what)
        : std::runtime_error(where.str() + ": " + what) {}

protected:
    // Messages that already start with their FILE:LINE (several, one a line).
    explicit SpecError(const std::string& located) : std::runtime_error(located) {}
};

// A generic TOML value, kept for the controller keys that only a synthesis
// method knows how to read (the parser stays ignorant of methods).
struct Value {
    enum class Kind { number, string, boolean, array, table };
    Kind kind = Kind::number;
    double number = 0;
    bool boolean = false;
    std::string string;
    std::vector<Value> items;                             // array
    std::vector<std::pair<std::string, Value>> entries;   // table, in key order (toml++ sorts keys)
    Location where;

    const Value* find(const std::string& key) const {
        for (const auto& [k, v] : entries)
            if (k == key) return &v;
        return nullptr;
    }
};

// A named scalar of the model: a state, an input, a disturbance or a parameter.
struct Variable {
    std::string name;
    GiNaC::realsymbol symbol;
    std::string unit;
    std::string doc;
    Location where;
    // Inputs (spec: range = [low, high]): what the actuator can deliver; every
    // generated law saturates the input to it (docs/spec-format.md). States:
    // the region the plant runs in, which a high-gain observer saturates its
    // estimates to.
    std::optional<std::pair<double, double>> range;
};

struct Parameter : Variable {
    double value = 0;
    // Folded into the generated code as a constant (spec: fold = true)
    // instead of a run-time field of Params; derivations keep the symbol.
    bool fold = false;
};

struct State : Variable {
    GiNaC::ex rate;       // full right-hand side, definitions substituted
    Location rate_where;
};

struct Definition {
    std::string name;
    // What the name stands for in every expression: a ctrlgen::definition
    // (symbolic/definition.hpp), a named atom whose expression refers to
    // model variables and other definitions; or, for a definition that is a
    // number or another name, that number or name itself.
    GiNaC::ex expr;
    Location where;
};

// The expression a definition is written as (in the model's variables and
// other definitions).
GiNaC::ex definition_expression(const Definition& d);

// A matrix definition: `NAME = [["a", "b"], ["c", "d"]]` (rows), or
// `NAME = ["a", "b"]` (a column). Usable where a key takes a matrix (the `M`
// of [[mass_matrix]]), not inside scalar expressions.
struct MatrixDefinition {
    std::string name;
    GiNaC::matrix value;
    Location where;
};

// A block of states written as M(x) d/dt(states) = forces (spec:
// [[mass_matrix]]): M symmetric positive definite, forces affine in the
// inputs (input terms - n(x)). The states' rates are M^-1 forces, computed
// by a solve (symbolic/symmetric_solve.hpp), never by an inverse.
struct MassMatrixBlock {
    std::vector<size_t> states;  // indices into Model::states, in the block's order
    std::string matrix_name;     // the matrix definition used, or empty for an inline M
    GiNaC::matrix M;             // k x k
    GiNaC::matrix forces;        // k x 1
    // The reader's split of the forces, F = F0(x) + B(x) u + (disturbance terms):
    GiNaC::matrix drift_forces;  // k x 1, F0: the forces at u = 0 and no disturbance
    GiNaC::matrix input_matrix;  // k x m, B: d forces / du
    Location where;
};

struct Output {
    std::string name;
    GiNaC::ex expr;
    std::string unit;
    std::string doc;
    Location where;
    Location expr_where;  // its key `expr`
};

// A [[controller]] or an [[observer]] table.
struct ControllerRequest {
    std::string name;
    std::string method;
    Location where;          // the [[controller]] (or [[observer]]) table
    Location method_where;
    Value keys;              // every key of the table except name and method
};

// The spec's [operating_point] table: values of states and inputs where the
// plant is meant to run. A hint for the equilibrium search of the zero
// dynamics (analysis/equilibrium.hpp), never required; what it leaves out is
// searched for.
struct OperatingPoint {
    std::vector<std::pair<size_t, double>> states;  // index into Model::states, value
    std::vector<std::pair<size_t, double>> inputs;  // index into Model::inputs, value
    Location where;                                 // the table; line 0 when the spec has none
    bool given() const { return where.line > 0; }
};

struct Model {
    std::string file;
    std::string name;
    std::string title;
    std::string source;
    std::string text;        // the spec's bytes, for the hash in generated headers

    std::vector<Parameter> parameters;
    std::vector<Definition> definitions;
    std::vector<MatrixDefinition> matrices;
    std::vector<MassMatrixBlock> mass_matrix_blocks;
    // Named intermediates the reader made (the factors and solutions of the
    // mass-matrix blocks), shown with the definitions in reports.
    std::vector<Definition> intermediates;
    std::vector<State> states;
    std::vector<Variable> inputs;
    std::vector<Variable> disturbances;
    std::vector<Output> outputs;
    std::vector<ControllerRequest> controllers;
    // [[observer]] tables: estimators of the state from the measured outputs
    // (key `measurements`) and the applied inputs (synthesis/observer.hpp).
    std::vector<ControllerRequest> observers;
    OperatingPoint operating_point;

    // Control-affine split: rate = f + g u + (terms in the disturbances).
    GiNaC::matrix f;         // n x 1, rate at u = 0 and d = 0
    GiNaC::matrix g;         // n x m, d rate / d u_j
    GiNaC::matrix rate;      // n x 1, the full rate (for the plant and the zero dynamics)

    GiNaC::lst state_symbols() const;
    GiNaC::lst input_symbols() const;
    GiNaC::lst disturbance_symbols() const;
    // Parameters as substitution x == value.
    GiNaC::lst parameter_values() const;
    // The same with each value as the exact rational its shortest decimal
    // denotes (0.53 -> 53/100, exact_decimal()), as the spec's expressions
    // hold their decimals: for decisions at a point (sign_at()).
    GiNaC::lst exact_parameter_values() const;
    // The index of the state e is (e a state's symbol), or -1.
    long state_index(const GiNaC::ex& e) const;
    // Any variable by name, or nullptr.
    const Variable* find(const std::string& name) const;
    Location location_of(const std::string& name) const;
};

}  // namespace ctrlgen
