// Expressions compiled for repeated numeric evaluation: the expression DAG
// flattened into a list of operations, each distinct subexpression once, and
// evaluated in one walk per point. The self-checks of the methods and the
// zero test evaluate through this instead of subs() and evalf(), which walk,
// match and rebuild the whole tree at every point.
#pragma once

#include "symbolic/functions.hpp"

#include <ginac/ginac.h>

#include <cmath>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <unordered_map>
#include <vector>

namespace ctrlgen {

class NumericForm {
public:
    // Every symbol of `expressions` must be one of `variables` (symbols), else
    // std::invalid_argument; so is a construct with no numeric meaning here.
    NumericForm(const std::vector<GiNaC::ex>& expressions, const std::vector<GiNaC::ex>& variables);
    // Over every symbol of the expressions, in the order of symbols_of().
    explicit NumericForm(const std::vector<GiNaC::ex>& expressions);

    const std::vector<GiNaC::ex>& variables() const { return variables_; }

    // IEEE double semantics: NaN where a value is not real, inf at a pole.
    std::vector<double> evaluate(const std::vector<double>& point) const;

    // A value and a bound on its rounding error (running error analysis,
    // first order for the elementary functions); the bound is infinite where
    // the value is not trustworthy at all (a sign() whose argument is within
    // its error of 0, a division by something within its error of 0).
    using Bounded = BoundedValue;
    // `input_errors` (empty, or one per variable): bounds on the errors the
    // point's values already carry (a value rounded to double, a value
    // computed in double), propagated like the rounding of the operations.
    std::vector<Bounded> evaluate_bounded(const std::vector<double>& point,
                                          const std::vector<double>& input_errors = {}) const;

    // In `digits` significant decimal digits (CLN floats); nullopt where an
    // operation is undefined (a pole) or its value is not real.
    std::optional<std::vector<GiNaC::numeric>> evaluate_precise(const std::vector<GiNaC::numeric>& point,
                                                                 int digits) const;

private:
    // Arithmetic, and `call`s of the function table's entries, which
    // compute every function's value, error bound and precise value.
    enum class Op : std::uint8_t { constant, named_constant, variable, add, mul, power_integer, power, call };
    struct Node {
        Op op = Op::constant;
        std::uint32_t first = 0;   // operands: operands_[first .. first + count); variable: its index
        std::uint32_t count = 0;
        long exponent = 0;         // power_integer
        double value = 0;          // constant
        const FunctionEntry* function = nullptr;  // call
    };

    std::uint32_t compile(const GiNaC::ex& e);
    std::uint32_t compile_node(const GiNaC::ex& e);
    std::uint32_t add_node(Node node, const std::vector<std::uint32_t>& operands);

    std::vector<Node> nodes_;
    std::vector<std::uint32_t> operands_;
    std::vector<GiNaC::ex> exact_;          // per node: the numeric or named constant (else empty)
    std::vector<std::uint32_t> outputs_;
    std::vector<GiNaC::ex> variables_;

    // Build-time only.
    std::unordered_map<GiNaC::ex, std::uint32_t, std::hash<GiNaC::ex>, GiNaC::ex_is_equal> seen_;
    // Nodes by address first: a shared node is found without comparing
    // trees (structurally equal copies of a large shared value compare in
    // time exponential in its depth); `alive_` keeps the addresses unique.
    std::unordered_map<const GiNaC::basic*, std::uint32_t> seen_node_;
    std::vector<GiNaC::ex> alive_;
};

// The values of `variables` at a point given as `symbol == number` relations
// (the first relation of a symbol, as subs() takes); throws std::runtime_error
// when a variable has none.
std::vector<double> point_values(const std::vector<GiNaC::ex>& variables, const GiNaC::lst& point);

// value_at() where the expression has no finite value (a division by zero,
// the square root of a negative number): a point the model is not defined
// at, which a synthesis method turns into an error of the spec.
class UndefinedValue : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// e at the point given as `symbol == number` relations (what subs() takes), in
// double; throws std::runtime_error when e has a symbol the point leaves free
// or its value is not real or not finite (a pole).
double value_at(const GiNaC::ex& e, const GiNaC::lst& point);

// value_at() with a bound on its error: the point's numbers count as exact
// when double holds them exactly, else as rounded to double; `errors` (symbol
// -> bound) adds the errors some of the point's values already carry (values
// computed in double). The value may be NaN or infinite (then the error says
// nothing); the bound is infinite where the value is not trustworthy at all.
NumericForm::Bounded bounded_value_at(const GiNaC::ex& e, const GiNaC::lst& point, const GiNaC::exmap& errors = {});

// The bound tells the value from 0: finite, and exact (no error) or more than
// twice its error away from 0, so its sign is certain. Where not, a decision
// at the point goes to sign_at() (symbolic/zero_test.hpp).
inline bool sign_is_certain(const NumericForm::Bounded& b) {
    return std::isfinite(b.value) && std::isfinite(b.error) && (b.error == 0 || std::fabs(b.value) > 2 * b.error);
}

}  // namespace ctrlgen
