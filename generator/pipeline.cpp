#include "pipeline.hpp"

#include "emit/cpp_emitter.hpp"
#include "emit/report.hpp"
#include "spec/parse.hpp"
#include "synthesis/methods.hpp"

#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace ctrlgen {

Compiled compile_model(Model model, const CompileOptions& options) {
    Compiled c;
    Analyses analyses(model);
    c.derivation = analyses.derivation();
    bool flat = options.flatness;
    for (const ControllerRequest& request : model.controllers) flat = flat || request.method == "flat_linearization";
    // Run before the controllers, so that what the report shows is what they used.
    if (flat) analyses.flatness();
    for (const ControllerRequest& request : model.controllers) {
        if (request.name == "model" || request.name == "derivation")
            throw SpecError(request.where, "[[controller]] name `" + request.name +
                                               "` is reserved (generated/" + model.name + "/" + request.name + ".* is taken)");
        c.laws.push_back(synthesise(model, request, analyses));
    }
    if (analyses.has_flatness()) c.flatness = analyses.flatness();
    c.model = std::move(model);
    return c;
}

Compiled compile_spec(const std::string& path, const CompileOptions& options) {
    return compile_model(parse_spec_file(path), options);
}

std::vector<std::pair<std::string, std::string>> generated_files(const Compiled& c) {
    std::vector<std::pair<std::string, std::string>> files;
    const std::string folder = c.model.name + "/";
    files.emplace_back(folder + "model.hpp", model_header(c.model));
    for (const Law& law : c.laws) files.emplace_back(folder + law.name + ".hpp", controller_header(c.model, law));
    files.emplace_back(folder + "derivation.md", derivation_report(c.model, c.derivation, c.flatness ? &*c.flatness : nullptr, c.laws));
    return files;
}

std::vector<std::string> write_files(const std::vector<std::pair<std::string, std::string>>& files,
                                     const std::string& directory) {
    std::vector<std::string> written;
    for (const auto& [relative, content] : files) {
        const std::filesystem::path path = std::filesystem::path(directory) / relative;
        std::filesystem::create_directories(path.parent_path());
        std::ofstream out(path, std::ios::binary);
        out << content;
        if (!out) throw std::runtime_error("cannot write " + path.string());
        written.push_back(path.string());
    }
    return written;
}

}  // namespace ctrlgen
