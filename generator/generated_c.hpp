// The files of `ctrlgen generate --language c99`: the C99 backend's
// counterpart of generated_files() (pipeline.hpp), from the same lowered
// program the C++ headers are printed from (docs/c99-backend.md).
#pragma once

#include "lower/program.hpp"
#include "pipeline.hpp"

#include <string>
#include <utility>
#include <vector>

namespace ctrlgen {

// The language `generate` writes: C++ headers, C99 files, or the C++
// headers with a Python extension module's source beside them (--python).
enum class Language { cpp, c99, python };

// Relative path (NAME/file) and contents of every file of the spec in C99:
// NAME/model.h and NAME/model.c, NAME/OBSERVER.h and NAME/OBSERVER.c per
// observer, NAME/LAW.h and NAME/LAW.c per law, and
// NAME/derivation.md (the same report as for C++). The same refusals as
// generated_files(): a SpecError listing every refused controller.
std::vector<std::pair<std::string, std::string>> generated_c_files(const Compiled& compiled);

// generated_files() and NAME/python_module.cpp, the pybind11 module that binds those headers
// (print/python_bindings.hpp, docs/python.md).
std::vector<std::pair<std::string, std::string>> generated_python_files(const Compiled& compiled);

// The modules of `observers` (lower_observer()'s) that `module` uses (Module::uses: a loop's observer), in
// the order it names them: what print_c() and the interpreter are given beside it.
std::vector<const lower::Module*> used_modules(const lower::Module& module, const std::vector<lower::Module>& observers);

}  // namespace ctrlgen
