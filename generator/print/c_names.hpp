// The C99 printer's names and types: how a lower::Module's records,
// enumerations, constants and functions are spelled in C, where there are no
// namespaces, no templates and no overloading. Everything the module
// declares at file scope carries its prefix (`<model>_` for the model's
// module, `<model>_<law>_` for a law's); everything that depends on the
// scalar type carries a suffix, `_d` (double) or `_f` (float).
#pragma once

#include "lower/program.hpp"

#include <string>
#include <vector>

namespace ctrlgen::print::c {

// One of the two instantiations.
struct Scalar {
    std::string type;    // double, float
    std::string suffix;  // _d, _f
    bool is_float = false;
};
Scalar double_scalar();
Scalar float_scalar();

class Names {
public:
    // `model`: the model's module when `module` is a law's (its Params and
    // its named sizes, kStates); null for the model's own. `used`: the
    // modules named by `module.uses` (a loop's observer), which a
    // Type::module or an Expr::module refers to.
    Names(const lower::Module& module, const lower::Module* model, std::vector<const lower::Module*> used = {});

    const lower::Module& module() const { return module_; }
    // `<model>_<law>_` (a law) or `<model>_` (the model).
    const std::string& prefix() const { return prefix_; }
    // The model's prefix, `<model>_`: the records a law reads of its model (Params).
    std::string model_prefix() const { return module_.model + "_"; }

    // The module's record `name`, or the model's when this module has none
    // of that name; of the used module `of` when that is given.
    const lower::Record* record(const std::string& name, const std::string& of = {}) const;
    // The used module of that name (Module::law); a logic_error when `module` does not use it.
    const lower::Module& used(const std::string& name) const;
    // The prefix of the used module `of`, or this module's when `of` is empty.
    std::string prefix_of(const std::string& of) const;
    // The scalars a vector or matrix type holds (its sizes by value or by the
    // name of a constant of this module or the model's); 1 for any other.
    int entries(const lower::Type& t) const;
    int rows(const lower::Type& t) const;
    int cols(const lower::Type& t) const;
    // An array's extent as C prints it: `[toy_kStates]`, `[toy_kStates * toy_kInputs]`, `[2]`.
    std::string extent(const lower::Type& t) const;
    // `<prefix><Record><suffix>` (no suffix for a record without scalars); of the used module `of`.
    std::string record_type(const std::string& name, const Scalar& s, const std::string& of = {}) const;
    // The Mode enumeration's type and enumerators (of the used module `of`).
    std::string mode_type(const std::string& of = {}) const { return prefix_of(of) + "Mode"; }
    std::string mode_value(const std::string& value, const std::string& of = {}) const { return prefix_of(of) + "mode_" + value; }
    // A module constant's spelling, or empty when `name` is no constant of the module.
    const lower::Constant* constant(const std::string& name) const;
    std::string constant_name(const std::string& name) const { return prefix_ + name; }
    // An index by name (y[output::x1]): the enumerator of this module's
    // enumeration of that scope, or of the model's.
    std::string index_name(const std::string& scope, const std::string& name) const;
    // `<prefix><function>[_<variant>]<suffix>`, `coefficients` spelled `k` (evaluate_k, the loop step
    // step_loop and step_loop_k); a function of a used module has that module's prefix.
    std::string function_name(const lower::Function& f, const Scalar& s) const;
    // The record of a field of record type (of this module, the model's or a used one's), else null.
    const lower::Record* field_record(const lower::Field& f) const;
    // Whether `T{}` in C++ sets a field of the record to other than zero: a
    // default of its own, or one of a field's record (a Loop's estimator: the
    // observer's Memory, its covariance 1). C has `<Record>_defaults_<d|f>()` then.
    bool has_defaults(const lower::Record& r) const;
    // `<prefix><Record>_defaults[_d|_f]`, the prefix the record's module's (`of`: a used module's).
    std::string defaults_function(const lower::Record& r, const Scalar& s, const std::string& of = {}) const;
    // The module's functions C has, in the module's order: all but a
    // forwarding function (a C++ convenience overload with default
    // arguments) whose C name another has; of several forwarding ones of one
    // name, the one with the most arguments (the general call) stays.
    std::vector<const lower::Function*> printed() const;
    bool is_printed(const lower::Function& f) const;
    // Every function a call can name: the module's, then the model's; or the used module `of`'s.
    std::vector<const lower::Function*> callable(const std::string& of = {}) const;
    // The module's function of this name (and variant), or null.
    const lower::Function* function(const std::string& name, const std::string& variant) const;
    // The C type of a scalar, boolean, integer, mode or record value (not an array).
    std::string value_type(const lower::Type& t, const Scalar& s) const;

private:
    // A size: `size` when it is not 0, else the named constant's value.
    int size(int size, const std::string& name, const std::string& of) const;
    std::string size_text(int size, const std::string& name, const std::string& of) const;

    const lower::Module& module_;
    const lower::Module* model_;
    std::vector<const lower::Module*> used_;
    std::string prefix_;
};

// A number as a literal of the scalar type, rounded as the C++ printer's
// Scalar(literal) rounds it: integers below 10^15 exactly, others to the
// nearest double, then (float) to the nearest float, spelled by the
// shortest decimal that reads back to that float (`0.1f`).
std::string literal(const GiNaC::numeric& n, const Scalar& s);

}  // namespace ctrlgen::print::c
