// What the lowering of a model and of a law share: where the code reads the
// model's symbols, which symbols are the same in every call, the folded
// constants, and straight-line assignments of expressions.
#pragma once

#include "lower/expression_graph.hpp"
#include "lower/program.hpp"
#include "spec/model.hpp"
#include "synthesis/law.hpp"

#include <ginac/ginac.h>

#include <map>
#include <set>
#include <string>
#include <vector>

namespace ctrlgen::lower {

// Symbols of the model where the generated functions read them (p.m, x[0], u[1], d[0]).
std::map<std::string, std::string> model_access(const Model& model);
// The symbols that do not change within a call: the model's parameters.
std::set<std::string> model_parameters(const Model& model);
// The parameters the spec folds into the code, as exact constants.
GiNaC::lst folded_constants(const Model& model);
// The spec's value of every parameter (and, for a law, gain), by name: what
// the float-range check evaluates the parameter-only subexpressions at.
std::map<std::string, double> spec_values(const Model& model, const Law* law = nullptr);

// A double as its shortest text that reads back as it: 0.1, 2, 1e-06.
std::string shortest(double v);

// A target and its value: `target` a place ("out[0]", "out(1, 2)") or a new
// local ("const Scalar next_z").
struct Assignment {
    std::string target;
    GiNaC::ex value;
};

struct AssignmentOptions {
    std::map<std::string, double> values;   // for outside_float
    std::vector<std::string>* outside = nullptr;  // what a float cannot hold of their parameter-only parts
    int* operations = nullptr;
    CoefficientSet* coefficients = nullptr;  // read the parameter-only coefficients from k
    LoweringOptions lowering;
    // Locals the targets declare that later targets read (an observer's
    // signals): names only from their declaration on, so no reciprocal pairs
    // one of them before it exists.
    bool locals_read_later = false;
};

// Statements computing every target, temporaries shared.
Block assignments(ExprPool& pool, const std::map<std::string, std::string>& access, const GiNaC::lst& constants,
                  const std::set<std::string>& parameters, const std::vector<Assignment>& targets,
                  const AssignmentOptions& options = {});

// coefficients(p, c) of a module (a law's, an observer's): the statements of
// `coefficients` (lowered into `pool`), returning k.
Function coefficients_function(const CoefficientSet& coefficients, const ExprPool& pool, const std::vector<std::string>& outside);

// Whether `block` reads `root` (an argument): its places, every branch.
bool reads(const ExprPool& pool, const Block& block, const std::string& root);

}  // namespace ctrlgen::lower
