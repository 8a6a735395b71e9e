// The whole pipeline for one spec: parse -> analyse -> synthesise -> emit.
#pragma once

#include "analysis/derivation.hpp"
#include "analysis/dynamic_extension.hpp"
#include "analysis/flatness.hpp"
#include "spec/model.hpp"
#include "synthesis/law.hpp"
#include "synthesis/observer.hpp"

#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace ctrlgen {

// A [[controller]] the pipeline did not turn into a law: a key it cannot
// read, a method that does not apply, or the guard's verdict (zero dynamics,
// an operating point on the singular set); or an [[observer]] its method
// could not build (`observer` true: no normal form, a key it cannot read),
// which refuses every controller that names it as `estimator` too.
// `message` starts with FILE:LINE.
struct Refusal {
    std::string controller;  // the table's name
    std::string message;
    bool observer = false;
};

// generated_files() of a spec with refused controllers: every refusal's
// message, one a line.
class RefusedControllers : public SpecError {
public:
    explicit RefusedControllers(const std::string& messages) : SpecError(messages) {}
};

// A dynamic extension the pipeline ran (analysis/dynamic_extension.hpp): for
// a controller with `dynamic_extension = true`, or for the spec's outputs
// when their decoupling matrix is singular everywhere (what analyze shows).
struct ExtendedOutputs {
    DynamicExtension extension;
    std::vector<std::string> singular_set;  // of the extended decoupling matrix (regular extensions)
};

struct Compiled {
    Model model;
    Derivation derivation;      // of all the model's outputs
    // H_k sequence, chains, flat outputs of the model: run only when a
    // flat_linearization controller uses it or the caller asks for it.
    std::optional<FlatnessAnalysis> flatness;
    std::vector<Law> laws;      // one per [[controller]] not refused, in spec order
    std::vector<Observer> observers;  // one per [[observer]], in spec order
    std::vector<Refusal> refusals;  // the others, in spec order: observers first, then controllers
    std::vector<ExtendedOutputs> extensions;  // by choice of outputs (their indices' order)
};

struct CompileOptions {
    bool flatness = false;      // run the flatness analysis even if no controller uses it
    // Keep going past a refused controller or observer, listing it in
    // Compiled::refusals (analyze, eval); otherwise the first refusal throws
    // its SpecError.
    bool keep_refusals = false;
};

Compiled compile_spec(const std::string& path, const CompileOptions& options = {});
Compiled compile_model(Model model, const CompileOptions& options = {});

// The law as every backend prints it: the passes after synthesis applied
// (passes/factor_sums.hpp: its shared scaled sums named), the symbols that do
// not change within a call the model's parameters and the law's gains.
// analyze, eval and derivation.md read the method's own law.
Law printed_law(const Model& model, const Law& law);

// The SpecError generate gives, at the expression's line, where an expression written out with the
// definitions it uses is too large to print; analyze skips the loop check there (it lowers what the
// printer prints, as long).
void check_printable(const Compiled& compiled);

// Relative path (NAME/file) and contents of every generated file; a
// SpecError listing every refusal when a controller was refused.
std::vector<std::pair<std::string, std::string>> generated_files(const Compiled& compiled);

}  // namespace ctrlgen
