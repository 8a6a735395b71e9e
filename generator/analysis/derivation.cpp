#include "analysis/derivation.hpp"

namespace ctrlgen {

Derivation derive(const Model& model, const std::vector<size_t>& chosen) {
    std::vector<size_t> indices = chosen;
    if (indices.empty())
        for (size_t i = 0; i < model.outputs.size(); ++i) indices.push_back(i);
    std::vector<std::string> names;
    std::vector<GiNaC::ex> outputs;
    for (size_t i : indices) {
        names.push_back(model.outputs[i].name);
        outputs.push_back(model.outputs[i].expr);
    }
    return derive(model, names, outputs);
}

Derivation derive(const Model& model, const std::vector<std::string>& names, const std::vector<GiNaC::ex>& outputs) {
    std::vector<OutputDegree> degrees;
    const GiNaC::lst x = model.state_symbols();
    for (const GiNaC::ex& h : outputs) degrees.push_back(relative_degree(h, model.f, model.g, x));
    return derive(model, names, std::move(degrees));
}

Derivation derive(const Model& model, const std::vector<std::string>& names, std::vector<OutputDegree> degrees) {
    Derivation d;
    const GiNaC::lst x = model.state_symbols();
    d.output_names = names;
    d.outputs = std::move(degrees);
    GiNaC::lst origin = model.exact_parameter_values();  // exact: relative_degree_at() decides exactly
    for (const State& s : model.states) origin.append(s.symbol == 0);
    for (const OutputDegree& o : d.outputs) {
        d.at_origin.push_back(relative_degree_at(o, origin));
    }
    if (d.outputs.empty()) return d;
    d.decoupling = decoupling(d.outputs, model.inputs.size(), x, model.parameter_values());
    NormalFormInput in{d.outputs,
                       d.decoupling,
                       model.rate,
                       x,
                       model.input_symbols(),
                       model.disturbance_symbols()};
    d.normal_form = normal_form(in);
    d.zero_dynamics = judge_zero_dynamics(model, d.outputs, d.decoupling, d.normal_form, default_set_point(model, d.outputs));
    return d;
}

}  // namespace ctrlgen
