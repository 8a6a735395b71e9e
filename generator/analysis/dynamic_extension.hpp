// Dynamic extension of a square set of outputs whose decoupling matrix is
// singular everywhere (Isidori, Nonlinear Control Systems, 3rd ed., 1995,
// section 5.4, the dynamic extension algorithm, after Descusse and Moog
// 1985): at each step the rank deficiency of the decoupling matrix A(x) is
// found, the inputs are compressed so that A beta = [A_P 0] (the pivot
// columns, chosen in the spec's input order, and the free ones, which no
// output sees yet), and the compressed inputs that reach a dependent output
// row too early are delayed through one integrator each (a new state of the
// extended model; its rate is a new input). The relative degrees are then
// recomputed on the extended model; the algorithm stops when the extended
// decoupling matrix is regular, or fails after n steps. The result is an
// extended Model that the static methods (io_linearization,
// flat_linearization) consume unchanged; the law keeps the extension states
// as its own controller states (synthesis/extended_law.hpp).
//
// Every choice (which output rows are independent, which columns pivot,
// which inputs are delayed) is made greedily in the spec's order of outputs
// and inputs with the zero test's generic rank, never in GiNaC's hash order.
#pragma once

#include "spec/model.hpp"

#include <ginac/ginac.h>

#include <string>
#include <utility>
#include <vector>

namespace ctrlgen {

// What one step of the algorithm saw and did.
struct ExtensionStep {
    std::vector<int> relative_degrees;        // of the outputs before the step
    size_t rank = 0;                          // of the decoupling matrix then (< number of outputs)
    std::vector<std::string> independent_outputs, dependent_outputs;
    std::vector<std::string> delayed;         // the (compressed) inputs delayed by one integrator
    // The column compression when it is not a mere choice of columns: the
    // input (a spec input, or "du1/dt" for a chain's) = its expression in the
    // new states and inputs (u_p = ubar_p - C u_free).
    std::vector<std::pair<std::string, GiNaC::ex>> compression;
};

// A state the extension adds: an integrator holding a derivative of an input.
struct ExtensionState {
    std::string name;            // xi_<input> for the input itself, xi_<input>_<k> for its k-th derivative
    GiNaC::realsymbol symbol;
    std::string input;           // the input whose chain it is part of
    int order = 0;               // the derivative of that input it holds
};

struct DynamicExtension {
    bool regular = false;        // the extended decoupling matrix is regular (generically)
    std::string diagnostic;      // why the algorithm failed, when it did
    std::vector<std::string> output_names;
    std::vector<ExtensionStep> steps;
    std::vector<ExtensionState> states;   // in the order they were added
    std::vector<int> relative_degrees;    // of the outputs in the extended model (regular only)
    // The extended model: the spec's states, then the extension states; the
    // inputs the last step left (the new inputs of delayed chains, w_<input>,
    // in the slot of the input they replace); outputs the chosen ones only;
    // no [[mass_matrix]] block (the input transformation breaks its form).
    Model model;
    // Per input of the spec, its value in the extended model's states and
    // inputs (xi_v for a delayed v): what the law applies to the plant.
    std::vector<GiNaC::ex> spec_inputs;
};

// The algorithm on the outputs `outputs` (indices into model.outputs; as many
// as inputs). Throws ExpressionTooLarge as the derivations do.
DynamicExtension dynamic_extension(const Model& model, const std::vector<size_t>& outputs);
// The same for any outputs y_i = h_i(x), named (the flat outputs of a
// flat_linearization controller).
DynamicExtension dynamic_extension(const Model& model, const std::vector<std::string>& names, const std::vector<GiNaC::ex>& outputs);

// The extension is regular and its relative degrees sum to the extended
// state dimension: no zero dynamics, the outputs are flat outputs of the
// plant with the prolongation of its inputs (the unicycle's position, the
// PVTOL's centre of oscillation).
bool flat_after_extension(const DynamicExtension& e);

// "delaying v through 1 integrator (state xi_v) makes the decoupling matrix
// regular: relative degrees 2, 2", or the diagnostic.
std::string extension_summary(const DynamicExtension& e);

}  // namespace ctrlgen
