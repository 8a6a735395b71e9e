#include "lower/lower.hpp"

#include "analysis/lie.hpp"
#include "emit/sha256.hpp"
#include "lower/support.hpp"
#include "symbolic/calculus.hpp"

#include <fmt/format.h>

#include <filesystem>

namespace ctrlgen::lower {

using namespace GiNaC;

std::string spec_identity(const Model& model) {
    return std::filesystem::path(model.file).filename().string() + " (sha256 " + sha256_hex(model.text) + ")";
}

namespace {

// A field's or an index's doc with its unit: "doc [unit]".
std::string with_unit(const std::string& unit, const std::string& doc) {
    std::string s = doc;
    if (!unit.empty()) s += (s.empty() ? "[" : " [") + unit + "]";
    return s;
}

template <typename Variables>
Enumeration indices(const std::string& scope, const Variables& variables) {
    Enumeration e;
    e.scope = scope;
    for (const auto& v : variables) {
        e.values.push_back(v.name);
        e.docs.push_back(with_unit(v.unit, v.doc));
    }
    return e;
}

Record params(const Model& model, ExprPool& pool) {
    Record r;
    r.name = "Params";
    r.doc.push_back("Model parameters; the defaults are the spec's values.");
    std::string folded;
    for (const Parameter& p : model.parameters)
        if (p.fold) folded += (folded.empty() ? "" : ", ") + p.name + " = " + shortest(p.value);
    if (!folded.empty()) r.doc.push_back("Folded into the code as constants (fold = true in the spec): " + folded + ".");
    for (const Parameter& p : model.parameters)
        if (!p.fold) r.fields.push_back({p.name, Type::scalar(), pool.number(numeric_of(p.value)), with_unit(p.unit, p.doc), false, {}});
    return r;
}

Type state_vector() { return Type::vector(0, "kStates"); }

Argument argument(const std::string& name, Type type) { return {name, std::move(type), false, true}; }

// One of the model's functions: `targets` assigned to out, arguments p, x (u, d).
Function function(Module& module, const Model& model, const std::string& name, const std::string& doc, Type result,
                  const std::vector<Assignment>& targets, bool with_inputs, const LoweringOptions& lowering) {
    Function f;
    f.name = name;
    f.doc = doc;
    f.result = std::move(result);
    f.result_name = "out";
    f.arguments = {argument("p", Type::record("Params")), argument("x", state_vector())};
    if (with_inputs) {
        f.arguments.push_back(argument("u", Type::vector(0, "kInputs")));
        f.arguments.push_back(argument("d", Type::vector(0, "kDisturbances")));
    }
    AssignmentOptions options;
    options.values = spec_values(model);
    options.outside = &f.outside_float;
    options.operations = &f.operations;
    options.lowering = lowering;
    f.body = assignments(module.expressions, model_access(model), folded_constants(model), model_parameters(model),
                         targets, options);
    for (Argument& a : f.arguments) a.used = reads(module.expressions, f.body, a.name);
    f.body.push_back(Statement::ret_named("out"));
    return f;
}

}  // namespace

Module lower_model(const Model& model, const LoweringOptions& options) {
    const unsigned n = static_cast<unsigned>(model.states.size()), m = static_cast<unsigned>(model.inputs.size());
    const unsigned o = static_cast<unsigned>(model.outputs.size());
    Module module;
    module.model = model.name;
    module.spec_identity = spec_identity(model);
    module.banner.push_back((model.title.empty() ? model.name : model.title) + (model.source.empty() ? "" : " (" + model.source + ")"));
    module.banner.push_back("The plant: dx/dt = f(x) + g(x) u + disturbance terms, y = h(x).");
    module.constants = {{"", "kStates", Type::integer(), std::to_string(n), ""},
                        {"", "kInputs", Type::integer(), std::to_string(m), ""},
                        {"", "kDisturbances", Type::integer(), std::to_string(model.disturbances.size()), ""},
                        {"", "kOutputs", Type::integer(), std::to_string(o), ""}};
    module.enumerations = {indices("state", model.states), indices("input", model.inputs),
                           indices("disturbance", model.disturbances), indices("output", model.outputs)};
    module.records.push_back(params(model, module.expressions));
    std::vector<Assignment> f, g, rate, h;
    for (unsigned i = 0; i < n; ++i) {
        f.push_back({fmt::format("out[{}]", i), model.f(i, 0)});
        rate.push_back({fmt::format("out[{}]", i), model.rate(i, 0)});
        for (unsigned j = 0; j < m; ++j) g.push_back({fmt::format("out({}, {})", i, j), model.g(i, j)});
    }
    for (unsigned i = 0; i < o; ++i) h.push_back({fmt::format("out[{}]", i), model.outputs[i].expr});
    const Type matrix_n_m = Type::matrix(0, 0, "kStates", "kInputs");
    module.functions.push_back(function(module, model, "drift", "f(x): the drift, dx/dt at u = 0 and no disturbance.",
                                        state_vector(), f, false, options));
    module.functions.push_back(function(module, model, "input_matrix", "g(x): column j is d(dx/dt)/du_j.", matrix_n_m, g, false, options));
    module.functions.push_back(function(module, model, "rate",
                                        "dx/dt of the plant, disturbances included: what closed-loop simulations integrate.",
                                        state_vector(), rate, true, options));
    module.functions.push_back(function(module, model, "outputs", "y = h(x).", Type::vector(0, "kOutputs"), h, false, options));
    // The linearisation an EKF or an MPC needs: A = d(dx/dt)/dx at (x, u, d)
    // and C = dh/dx (B = d(dx/dt)/du is input_matrix: the plant is affine in u).
    const lst x = model.state_symbols();
    matrix rates(n, 1), h_column(o, 1);
    for (unsigned i = 0; i < n; ++i) rates(i, 0) = model.rate(i, 0);
    for (unsigned k = 0; k < o; ++k) h_column(k, 0) = model.outputs[k].expr;
    const matrix A = jacobian(rates, x), C = jacobian(h_column, x);
    std::vector<Assignment> a, c;
    for (unsigned i = 0; i < n; ++i)
        for (unsigned j = 0; j < n; ++j) a.push_back({fmt::format("out({}, {})", i, j), A(i, j)});
    for (unsigned k = 0; k < o; ++k)
        for (unsigned j = 0; j < n; ++j) c.push_back({fmt::format("out({}, {})", k, j), C(k, j)});
    module.functions.push_back(function(module, model, "state_jacobian",
                                        "A = d(dx/dt)/dx at (x, u, d), the state Jacobian of rate() (B = d(dx/dt)/du is input_matrix).",
                                        Type::matrix(0, 0, "kStates", "kStates"), a, true, options));
    module.functions.push_back(function(module, model, "output_jacobian", "C = dh/dx, the Jacobian of outputs().",
                                        Type::matrix(0, 0, "kOutputs", "kStates"), c, false, options));
    return module;
}

}  // namespace ctrlgen::lower
