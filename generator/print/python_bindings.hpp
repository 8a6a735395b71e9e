// The Python backend: a pybind11 extension module's source for one spec,
// printed from the same lowered modules the C++ headers are printed from
// (docs/python.md). It includes those headers and binds what they declare,
// record by record and function by function, for double (the module itself)
// and float (its submodule `f32`): it computes nothing of its own.
#pragma once

#include "lower/program.hpp"

#include <string>
#include <vector>

namespace ctrlgen::print {

// NAME/python_module.cpp: PYBIND11_MODULE(NAME) with the model's records,
// index names, constants and functions at the top level, a submodule per
// observer and per law (in that order: a law's loop holds its observer's
// Memory), and `f32` with the same in float (a module whose float
// instantiation the C++ header refuses, a parameter-only value beyond
// float's range, is left out of `f32`, and its docstring says so).
std::string python_module_source(const lower::Module& model, const std::vector<const lower::Module*>& observers,
                                 const std::vector<const lower::Module*>& laws);

}  // namespace ctrlgen::print
