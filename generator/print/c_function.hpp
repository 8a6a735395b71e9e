// One lower::Function as a C99 function of one scalar type: its prototype
// and its definition. The statements and expressions are spelled as the
// program orders them (no parenthesis added or removed), so the C function
// does the C++ function's floating-point operations in the same order.
//
// What C lacks is made up here, the same way every time:
// - records are passed by pointer (`const` unless the function writes
//   them), returned by value; vectors and matrices are arrays (a matrix
//   row-major, entry (r, c) at r * cols + c), passed as such, and a function
//   whose result is one writes it into a last array argument instead;
// - a kernel of the runtime is `ctrlgen_<kernel>_<d|f>`, with the sizes of
//   its vector and matrix arguments after them, and a place it writes
//   (limit's) passed by address; the scalars all_finite tests beside its
//   vector are summed as x - x (0 for a finite x, NaN otherwise);
// - a floating-point math function has its float twin (sqrtf) in float.
#pragma once

#include "print/c_names.hpp"

#include <map>
#include <set>
#include <string>

namespace ctrlgen::print::c {

// fault(out)'s C twin for the record `record` (Output, Control): u zeroed, the mode `fault`.
std::string fault_helper(const Names& names, const std::string& record, const Scalar& s);

class FunctionPrinter {
public:
    FunctionPrinter(const Names& names, Scalar scalar, const lower::Function& function);

    std::string prototype() const;   // without the `;`
    std::string definition();        // the whole function, ending in a newline

private:
    struct Binding {
        lower::Type type;
        bool pointer = false;  // a record reached through a pointer (`->`)
    };

    // Statements, one function per kind; each appends its lines.
    void block(const lower::Block& statements, const std::string& indent);
    void statement(const lower::Statement& s, const std::string& indent);
    void declare(const lower::Statement& s, const std::string& indent);
    void assign(const lower::Statement& s, const std::string& indent);
    void if_(const lower::Statement& s, const std::string& indent);
    void ret(const lower::Statement& s, const std::string& indent);
    void call_statement(const lower::Statement& s, const std::string& indent);
    void comment(const lower::Statement& s, const std::string& indent);
    // An array (vector or matrix) `target` set from `value`: a module
    // function's result written into it, or a copy entry by entry.
    void set_array(const std::string& target, const lower::Type& type, lower::ExprId value, const std::string& indent);

    // Expressions, one function per kind.
    std::string expr(lower::ExprId id) const;
    std::string number(const lower::Expr& e) const;
    std::string constant(const lower::Expr& e) const;
    std::string read(const lower::Expr& e) const;
    std::string sum(const lower::Expr& e) const;
    std::string product(const lower::Expr& e) const;
    std::string call(const lower::Expr& e) const;
    std::string relation(const lower::Expr& e) const;
    std::string logical(const lower::Expr& e) const;
    std::string mode_index(const lower::Expr& e) const;
    std::string list(const lower::Expr& e) const;
    // The function `name` these arguments fit, of this module (and the model's) or of the used module `of`.
    const lower::Function& resolve(const std::string& name, const std::vector<lower::ExprId>& args,
                                   const std::string& of = {}) const;
    // Calls by what is called.
    std::string kernel_call(const lower::Expr& e) const;
    std::string all_finite(const lower::Expr& e) const;
    std::string module_call(const lower::Function& callee, const std::vector<lower::ExprId>& args,
                            const std::string& result_array) const;
    std::string argument_for(const lower::Argument& parameter, lower::ExprId value) const;

    // Places: the text, and the type of what is there.
    std::string place(const lower::Place& p) const;
    lower::Type type_of(const lower::Place& p) const;         // an entry's, when indexed
    lower::Type container_type(const lower::Place& p) const;  // the root's or the field's, indices ignored
    std::string declarator(const lower::Type& t, const std::string& name) const;  // `double u[2]`
    std::string argument_name(size_t i) const;  // the i-th argument's name, or unused_i for an unnamed one
    std::string result_array() const;           // the argument an array result is written into

    const Names& names_;
    Scalar scalar_;
    const lower::Function& function_;
    bool result_is_array_ = false;
    std::map<std::string, Binding> scope_;
    mutable std::set<std::string> read_roots_;  // the roots the printed body reads
    std::string lines_;
    int either_ = 0;  // the booleans an `a | b` condition is split into
};

}  // namespace ctrlgen::print::c
