// The whole pipeline for one spec: parse -> analyse -> synthesise -> emit.
#pragma once

#include "analysis/derivation.hpp"
#include "analysis/flatness.hpp"
#include "spec/model.hpp"
#include "synthesis/law.hpp"

#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace ctrlgen {

struct Compiled {
    Model model;
    Derivation derivation;      // of all the model's outputs
    // H_k sequence, chains, flat outputs of the model: run only when a
    // flat_linearization controller uses it or the caller asks for it.
    std::optional<FlatnessAnalysis> flatness;
    std::vector<Law> laws;      // one per [[controller]], in spec order
};

struct CompileOptions {
    bool flatness = false;      // run the flatness analysis even if no controller uses it
};

Compiled compile_spec(const std::string& path, const CompileOptions& options = {});
Compiled compile_model(Model model, const CompileOptions& options = {});

// Relative path (NAME/file) and contents of every generated file.
std::vector<std::pair<std::string, std::string>> generated_files(const Compiled& compiled);

}  // namespace ctrlgen
