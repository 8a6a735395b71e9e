// The C99 printer: a lower::Module as a header and a source file, the
// model's as model.h/model.c, a law's as LAW.h/LAW.c, each declaration once
// per scalar type (`_d` double, `_f` float) and prefixed instead of
// namespaced (`<model>_` for the model, `<model>_<law>_` for a law).
//
// What it prints, and why (docs/c99-backend.md has the whole list):
// - records are typedef'd structs, one per scalar type; a record with field
//   defaults has `<Record>_defaults_<d|f>()` returning them (C has no
//   default member initialisers), and so has a record with a field of such
//   a record (a loop's Loop: the law's and the observer's Memory);
// - the Mode is a typedef'd enum with prefixed enumerators (`<prefix>mode_regular`);
//   index enumerations (state, input, measurement) are anonymous enums;
// - integer constants are enumeration constants (constant expressions of
//   type int, usable as array sizes, visible to a debugger); scalar and
//   boolean constants are #defines of a parenthesised literal, since an enum
//   holds only an int and a `static const` object in a header is neither a
//   constant expression in C nor free of a copy per translation unit;
// - one C function per lower::Function and scalar type, the coefficients
//   variant with `_k` in its name; a `forwarding` function (a convenience
//   overload with default arguments) is left out when its C name is that of
//   another function, since C has no overloading;
// - a function whose float instantiation the C++ header refuses
//   (Function::outside_float) has no float twin, and the header says why.
#pragma once

#include "lower/program.hpp"

#include <string>
#include <utility>
#include <vector>

namespace ctrlgen::print {

// The module's two files: (file name, contents), the header first. `model`:
// the model's module, for a law's or an observer's (the records and sizes it
// reads of its model); `used`: the modules `module.uses` names (a loop's
// observer), whose header the module's includes and whose functions it calls.
std::vector<std::pair<std::string, std::string>> print_c(const lower::Module& module,
                                                         const lower::Module* model = nullptr,
                                                         std::vector<const lower::Module*> used = {});

}  // namespace ctrlgen::print
