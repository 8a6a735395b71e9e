// The function table: every function of the spec language and every
// function the methods build (sign, side, project, project_step), one entry
// each, with everything the stages need to know of it: how GiNaC builds and
// recognises it, its value in double (with a bound on its rounding error)
// and in arbitrary precision, and how LaTeX, C++ and C99 spell it. The
// reader accepts exactly the entries marked `in_spec`, NumericForm and the
// law's evaluation compute through `value`, the report prints `latex_open`
// ... `latex_close`, and the printers call cpp_spelling() and c_spelling():
// a function added here is added everywhere, and no stage keeps a list of
// its own.
#pragma once

#include <ginac/ginac.h>

#include <optional>
#include <string>
#include <vector>

namespace ctrlgen {

// A value in double and a bound on its error (NumericForm's running error
// analysis); the bound is infinite where the value cannot be trusted at all.
struct BoundedValue {
    double value;
    double error;
};

struct FunctionEntry {
    const char* name;  // the spec's name, and the canonical Term's call name
    unsigned arity;
    bool in_spec;  // a spec expression may call it (else only the methods make it)
    bool smooth;   // infinitely differentiable wherever it is defined (abs, sign, ... are not)

    // Whether e is a call of this function in GiNaC, and the call on `args`.
    // sqrt and pow are GiNaC powers (x^(1/2), x^y with an exponent that is
    // not a number, as to_term() names them): their entries recognise those.
    bool (*is_call)(const GiNaC::ex& e);
    GiNaC::ex (*make)(const GiNaC::exvector& args);

    // IEEE double: NaN where the value is not real, inf at a pole; what the
    // generated code computes (the runtime's kernels for sign, side, ...).
    double (*value)(const double* args);
    // The value and a first-order bound on its error, given bounds on the
    // arguments' errors (`errors`, one per argument).
    BoundedValue (*bounded)(const double* args, const double* errors);
    // In GiNaC's current precision (CLN floats); nullopt where undefined
    // (a pole, log of a number <= 0, atan2(0, 0)).
    std::optional<GiNaC::numeric> (*precise)(const GiNaC::numeric* args);

    // LaTeX: the text before the arguments (joined by ", ") and after them.
    const char* latex_open;
    const char* latex_close;
    const char* cpp;       // the C++ printer's call: std::sqrt, ctrlgen::sin, ctrlgen::sign
    const char* c_double;  // the C99 printer's call in double: sqrt, fabs, ctrlgen_sin_d, ctrlgen_sign_d
    const char* c_float;   // and in float: sqrtf, fabsf, ctrlgen_sin_f, ctrlgen_sign_f
};

// Every entry, in the order of the spec-format documentation: the spec's
// functions by name, then the methods' own.
const std::vector<FunctionEntry>& function_table();

// The entry named `name` (a spec or Term call name), or nullptr.
const FunctionEntry* find_function(const std::string& name);
// The entry e is a call of (a GiNaC function or, for sqrt and pow, a
// power), or nullptr: numbers, symbols, sums, products, integer and other
// numeric powers are arithmetic, not calls.
const FunctionEntry* function_of(const GiNaC::ex& e);

// "abs, acos, ..., atan2 (2 arguments), ...": the functions a spec may
// call, for messages that name them.
std::string spec_function_list();

// The functions a spec expression may call, as GiNaC's parser takes them:
// exactly the table's `in_spec` entries.
const GiNaC::prototype_table& spec_functions();

// The printers' spellings of a call of the function `name` (a Term call's
// name); throw std::invalid_argument for a name the table does not have.
std::string cpp_spelling(const std::string& name);
std::string c_spelling(const std::string& name, bool single_precision);

}  // namespace ctrlgen
