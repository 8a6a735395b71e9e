// The whole pipeline for one spec: parse -> analyse -> synthesise -> emit.
#pragma once

#include "analysis/derivation.hpp"
#include "analysis/flatness.hpp"
#include "spec/model.hpp"
#include "synthesis/law.hpp"

#include <string>
#include <utility>
#include <vector>

namespace ctrlgen {

struct Compiled {
    Model model;
    Derivation derivation;      // of all the model's outputs
    FlatnessAnalysis flatness;  // H_k sequence, chains, flat outputs of the model
    std::vector<Law> laws;      // one per [[controller]], in spec order
};

Compiled compile_spec(const std::string& path);
Compiled compile_model(Model model);

// Relative path (NAME/file) and contents of every generated file.
std::vector<std::pair<std::string, std::string>> generated_files(const Compiled& compiled);

// Writes the files under `directory`, creating folders; returns the paths.
std::vector<std::string> write_files(const std::vector<std::pair<std::string, std::string>>& files,
                                     const std::string& directory);

}  // namespace ctrlgen
