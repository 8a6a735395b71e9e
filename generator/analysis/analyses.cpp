#include "analysis/analyses.hpp"

#include "analysis/lie.hpp"
#include "symbolic/canonical.hpp"

namespace ctrlgen {

const Derivation& Analyses::derivation(std::vector<size_t> outputs) {
    if (outputs.empty())
        for (size_t i = 0; i < model_.outputs.size(); ++i) outputs.push_back(i);
    auto it = derivations_.find(outputs);
    if (it != derivations_.end()) return it->second;
    std::vector<std::string> names;
    std::vector<OutputDegree> degrees;
    const GiNaC::lst x = model_.state_symbols();
    for (size_t i : outputs) {
        auto degree = degrees_.find(i);
        if (degree == degrees_.end()) {
            try {
                degree = degrees_.emplace(i, relative_degree(model_.outputs[i].expr, model_.f, model_.g, x)).first;
            } catch (const ExpressionTooLarge& e) {
                throw SpecError(model_.outputs[i].where, "output `" + model_.outputs[i].name + "`: " + e.what());
            }
        }
        names.push_back(model_.outputs[i].name);
        degrees.push_back(degree->second);
    }
    return derivations_.emplace(outputs, derive(model_, names, std::move(degrees))).first->second;
}

Analyses::Extended& Analyses::dynamic_extension(std::vector<size_t> outputs) {
    if (outputs.empty())
        for (size_t i = 0; i < model_.outputs.size(); ++i) outputs.push_back(i);
    auto it = extensions_.find(outputs);
    if (it != extensions_.end()) return it->second;
    Extended e{ctrlgen::dynamic_extension(model_, outputs), nullptr};
    it = extensions_.emplace(outputs, std::move(e)).first;
    if (it->second.extension.regular) it->second.analyses = std::make_unique<Analyses>(it->second.extension.model);
    return it->second;
}

Analyses::Extended& Analyses::dynamic_extension(const std::vector<std::string>& names, const std::vector<GiNaC::ex>& outputs) {
    std::vector<std::string> key;
    for (const GiNaC::ex& y : outputs) key.push_back(to_text(y));
    auto it = other_extensions_.find(key);
    if (it != other_extensions_.end()) return it->second;
    Extended e{ctrlgen::dynamic_extension(model_, names, outputs), nullptr};
    it = other_extensions_.emplace(key, std::move(e)).first;
    if (it->second.extension.regular) it->second.analyses = std::make_unique<Analyses>(it->second.extension.model);
    return it->second;
}

std::vector<const Analyses::Extended*> Analyses::extensions() const {
    std::vector<const Extended*> all;
    for (const auto& [outputs, e] : extensions_) all.push_back(&e);
    for (const auto& [texts, e] : other_extensions_) all.push_back(&e);
    return all;
}

const FlatnessAnalysis& Analyses::flatness() {
    if (!flatness_) flatness_ = ctrlgen::flatness(model_.f, model_.g, model_.state_symbols(), model_.parameter_values());
    return *flatness_;
}

}  // namespace ctrlgen
