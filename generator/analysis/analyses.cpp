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

namespace {

// Candidate flat outputs that need a prolongation: the spec's outputs (when
// there are as many as inputs), then every m of the n states in the spec's
// order, while there are at most kMaxProlongationCandidates of them; each
// through the dynamic extension algorithm, flat when the extension is regular
// with no zero dynamics (flat_after_extension).
constexpr size_t kMaxProlongationCandidates = 64;

size_t choose(size_t n, size_t k) {
    size_t c = 1;
    for (size_t i = 1; i <= k; ++i) c = c * (n - k + i) / i;
    return c;
}

void search_prolongations(const Model& model, FlatnessAnalysis& fa) {
    const size_t n = model.states.size(), m = model.inputs.size();
    auto try_outputs = [&](const std::vector<std::string>& names, const std::vector<GiNaC::ex>& outputs) {
        try {
            const DynamicExtension e = dynamic_extension(model, names, outputs);
            if (flat_after_extension(e)) fa.with_prolongation.emplace_back(names, extension_summary(e));
        } catch (const ExpressionTooLarge&) {  // too large to decide: not reported
        }
    };
    std::vector<std::string> spec_outputs;  // as text: a choice of states that is the spec's outputs is not tried again
    if (model.outputs.size() == m) {
        std::vector<std::string> names;
        std::vector<GiNaC::ex> outputs;
        for (const Output& y : model.outputs) names.push_back(y.name), outputs.push_back(y.expr), spec_outputs.push_back(to_text(y.expr));
        try_outputs(names, outputs);
    }
    if (choose(n, m) > kMaxProlongationCandidates) {
        fa.prolongation_search = "the spec's outputs; not the states " + std::to_string(m) + " at a time (" +
                                 std::to_string(choose(n, m)) + " choices, more than " +
                                 std::to_string(kMaxProlongationCandidates) + "): name candidates as [[output]]s";
        return;
    }
    std::vector<size_t> pick(m);
    for (size_t i = 0; i < m; ++i) pick[i] = i;
    while (true) {
        std::vector<std::string> names;
        std::vector<GiNaC::ex> outputs;
        std::vector<std::string> texts;
        for (size_t i : pick)
            names.push_back(model.states[i].name), outputs.push_back(model.states[i].symbol), texts.push_back(model.states[i].name);
        if (texts != spec_outputs) try_outputs(names, outputs);
        size_t i = m;
        while (i > 0 && pick[i - 1] == n - m + i - 1) --i;
        if (i == 0) break;
        ++pick[i - 1];
        for (size_t j = i; j < m; ++j) pick[j] = pick[j - 1] + 1;
    }
    fa.prolongation_search = (model.outputs.size() == m ? "the spec's outputs and " : std::string()) + "the states " +
                             std::to_string(m) + " at a time (" + std::to_string(choose(n, m)) + " choices)";
}

}  // namespace

const FlatnessAnalysis& Analyses::flatness() {
    if (!flatness_) {
        flatness_ = ctrlgen::flatness(model_.f, model_.g, model_.state_symbols(), model_.parameter_values());
        const bool accessible = !flatness_->dimensions.empty() && flatness_->dimensions.back() == 0;
        if (!flatness_->static_feedback_linearizable && accessible && model_.inputs.size() >= 2 &&
            model_.inputs.size() < model_.states.size())
            search_prolongations(model_, *flatness_);
    }
    return *flatness_;
}

}  // namespace ctrlgen
