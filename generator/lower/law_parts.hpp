// The parts of a law's lowering (lower/lower.hpp's lower_law), shared by the
// files that make its records and its functions.
#pragma once

#include "lower/expression_graph.hpp"
#include "lower/program.hpp"
#include "spec/model.hpp"
#include "synthesis/law.hpp"

#include <ginac/ginac.h>

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace ctrlgen::lower {

struct LawContext {
    const Model& model;
    const Law& law;
    Module& module;
    std::map<std::string, std::string> access;  // the model's, the gains (c.name); the rest per function
    std::string measured;                       // x, or y for output feedback
    bool dynamic = false, tracks = false;
    LoweringOptions options;
};

bool saturates(const Law& law);
// The modes of the generated Mode, in order: the law's, then (with input
// ranges) each of them saturated; `fault` follows.
std::vector<std::string> mode_names(const Law& law);
// The modes with an input at its limit, in which the integrating states hold.
std::vector<std::string> limited_modes(const Law& law);
// Where a law reads its measurements (x[i], or y[i]) and its states
// (`states` + ".name", or z[i]), and its references (r.<output>[k]).
void law_access(const Law& law, std::map<std::string, std::string>& access, const std::string& states);
void reference_access(const Law& law, std::map<std::string, std::string>& access);

// The arguments every law function starts with: p, c (and k before them
// for the coefficients variant), the measurements, the reference.
std::vector<Argument> leading_arguments(const LawContext& context, bool coefficients);
Type measured_type(const LawContext& context);
Type memory_type(const Law& law);

// A law whose states obey z' = A z + B w with numbers A, B and w the
// measurements and inputs they read: their step is exact (a zero-order
// hold). The states split into blocks that advance independently: the
// connected components of A's graph, each with the inputs its rows of B
// read; e^(A h) is block diagonal then, and each block's Ad, Bd are the
// exact discretisation of its own A and B: prepare() computes them block by
// block, and step() lowers each block's update with its structurally nonzero
// products only. Blocks with equal A and B share one Ad, Bd.
struct LinearBlock {
    std::vector<size_t> states;  // indices into the law's states, in its order
    std::vector<size_t> inputs;  // indices into LinearStates::inputs, in their order
    std::vector<std::vector<GiNaC::numeric>> A, B;
    std::vector<std::vector<bool>> Ad_nonzero, Bd_nonzero;
    std::string Ad, Bd;  // the Memory fields: hold_Ad, hold_Bd, numbered when there are several
    int same_as = -1;    // an earlier block with the same A and B, whose Ad, Bd it uses
};

struct LinearStates {
    std::vector<std::string> inputs;  // where each w_j is read (x[0], out.u[1], r.y[0], out.w)
    std::vector<std::vector<GiNaC::numeric>> A, B;
    std::vector<LinearBlock> blocks;  // in the order of their first states
};
std::optional<LinearStates> linear_states(const Law& law, const GiNaC::lst& signals, const std::string& measured);

// How step() advances nonlinear states in one straight line (see law_step.cpp).
struct StepPlan {
    std::vector<bool> linear;        // per state: linear in itself
    std::vector<GiNaC::ex> rate_of;  // per linear state: a (0 for an integrator)
};
std::optional<StepPlan> step_plan(const Law& law, const GiNaC::lst& signals);

// The names of a block's states, and where its inputs are read: "a, b" and "y[0], y[1]".
std::string block_states(const Law& law, const LinearBlock& block);
std::string block_inputs(const LinearStates& linear, const LinearBlock& block);
// The Memory fields of the exact discretisation.
std::vector<Field> linear_memory(const Law& law, const LinearStates& linear, ExprPool& pool);
// controller_rates(), prepare() and step() of a dynamic law, in print order
// (prepare() only without coefficients: it does not read them).
std::vector<Function> dynamics(const LawContext& context, const std::optional<LinearStates>& linear,
                               const std::optional<StepPlan>& plan, CoefficientSet* coefficients);

// The loop step() and its Loop record, for a law with an estimator (law_loop.cpp).
void add_loop(const LawContext& context, Module& module);

}  // namespace ctrlgen::lower
