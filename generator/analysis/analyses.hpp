// The analyses of one model, each run once and only when something asks for
// it: the derivation of a choice of outputs (the pipeline's report and an
// io_linearization controller of the same outputs share one), and the
// flatness analysis (run for flat_linearization, or when `analyze --flatness`
// asks; it can cost more than everything else together).
#pragma once

#include "analysis/derivation.hpp"
#include "analysis/dynamic_extension.hpp"
#include "analysis/flatness.hpp"
#include "spec/model.hpp"

#include <map>
#include <memory>
#include <optional>
#include <vector>

namespace ctrlgen {

class Analyses {
public:
    explicit Analyses(const Model& model) : model_(model) {}
    Analyses(const Analyses&) = delete;
    Analyses& operator=(const Analyses&) = delete;

    // Outputs by index into model.outputs; empty means all of them.
    const Derivation& derivation(std::vector<size_t> outputs = {});
    const FlatnessAnalysis& flatness();
    bool has_flatness() const { return flatness_.has_value(); }

    // The dynamic extension of a choice of outputs (analysis/dynamic_extension.hpp)
    // and the analyses of its extended model, whose outputs are the chosen
    // ones in their order: run once per choice, when a controller asks
    // (`dynamic_extension = true`) or a refusal proposes it.
    struct Extended {
        DynamicExtension extension;
        std::unique_ptr<Analyses> analyses;  // of extension.model; empty when the algorithm failed
    };
    Extended& dynamic_extension(std::vector<size_t> outputs = {});
    // The same for any outputs (flat outputs), known by their canonical texts.
    Extended& dynamic_extension(const std::vector<std::string>& names, const std::vector<GiNaC::ex>& outputs);
    // The extensions run so far: of the spec's outputs, by choice, then of other outputs, by their texts.
    std::vector<const Extended*> extensions() const;

private:
    const Model& model_;
    std::map<std::vector<size_t>, Derivation> derivations_;
    std::map<size_t, OutputDegree> degrees_;  // per output: shared by every choice of outputs
    std::optional<FlatnessAnalysis> flatness_;
    std::map<std::vector<size_t>, Extended> extensions_;  // nodes: the nested Analyses keep their model's address
    std::map<std::vector<std::string>, Extended> other_extensions_;
};

}  // namespace ctrlgen
