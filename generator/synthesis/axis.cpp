#include "synthesis/axis.hpp"

#include "spec/parse.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"

#include <algorithm>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// The methods design at y = 0 (the signs of the gains there, the PID's
// linearisation), so the design model must be defined there; a neglected
// parameter that keeps a gain finite (X0 in K/(X0 - y)^2) is the usual
// reason it is not.
void check_defined_at_zero(const ControllerKeys& keys, const Axis& axis, const std::string& last) {
    lst at_zero = keys.model().parameter_values();
    at_zero.append(axis.y == 0);
    std::vector<std::pair<ex, std::string>> parts{{axis.drift, "its drift"}};
    for (size_t k = 0; k < axis.gains.size(); ++k)
        parts.emplace_back(axis.gains[k], "the gain of `" + keys.model().inputs[axis.inputs[k]].name + "`");
    for (const auto& [e, what] : parts) {
        try {
            (void)to_double(e, at_zero);
        } catch (const std::exception& error) {
            const std::string message = "the design model is undefined at y = 0, where the law is designed: in d" + last +
                                        "/dt " + what + " is " + to_text(e) + " (" + ginac_reason(error) + ")";
            if (const Value* neglect = keys.get("neglect")) keys.fail(*neglect, "neglect", "with " + axis.neglected + " " + message);
            keys.fail(message);
        }
    }
}

// The inputs the law drives (`inputs`, else all) into axis.inputs; the others
// held at zero, as substitutions.
lst held_inputs(const ControllerKeys& keys, Axis& axis) {
    const Model& model = keys.model();
    lst held;
    if (const Value* v = keys.get("inputs")) {
        if (v->kind != Value::Kind::array || v->items.empty()) keys.fail(*v, "inputs", "an array of input names");
        for (const Value& item : v->items) {
            const std::string name = keys.string(item, "inputs");
            size_t j = 0;
            while (j < model.inputs.size() && model.inputs[j].name != name) ++j;
            if (j == model.inputs.size()) keys.fail(item, "inputs", "unknown input `" + name + "`");
            if (std::find(axis.inputs.begin(), axis.inputs.end(), j) != axis.inputs.end())
                keys.fail(item, "inputs", "input `" + name + "` is named twice");
            axis.inputs.push_back(j);
        }
    } else {
        for (size_t j = 0; j < model.inputs.size(); ++j) axis.inputs.push_back(j);
    }
    for (size_t j = 0; j < model.inputs.size(); ++j)
        if (std::find(axis.inputs.begin(), axis.inputs.end(), j) == axis.inputs.end()) held.append(model.inputs[j].symbol == 0);
    return held;
}

// Parameters the design leaves out (`neglect`), as substitutions by 0; each
// must leave the model defined.
lst neglected_parameters(const ControllerKeys& keys, Axis& axis) {
    const Model& model = keys.model();
    lst neglected;
    if (const Value* v = keys.get("neglect")) {
        if (v->kind != Value::Kind::array) keys.fail(*v, "neglect", "an array of parameter names");
        for (const Value& item : v->items) {
            const std::string name = keys.string(item, "neglect");
            const auto it = std::find_if(model.parameters.begin(), model.parameters.end(), [&](const Parameter& p) { return p.name == name; });
            if (it == model.parameters.end()) keys.fail(item, "neglect", "unknown parameter `" + name + "`");
            if (const auto undefined = undefined_with(model, lst{it->symbol == 0}))
                keys.fail(item, "neglect", "`" + name + "` cannot be neglected: " + undefined->owner + " (" +
                                               undefined->where.str() + "): " + describe(*undefined));
            neglected.append(it->symbol == 0);
            axis.neglected_parameters.push_back(static_cast<size_t>(it - model.parameters.begin()));
            axis.neglected += (axis.neglected.empty() ? "" : ", ") + name + " = 0";
        }
    }
    return neglected;
}

}  // namespace

Axis read_axis(const ControllerKeys& keys) {
    const Model& model = keys.model();
    Axis axis;
    if (const Value* v = keys.get("output")) {
        const std::string name = keys.string(*v, "output");
        while (axis.output < model.outputs.size() && model.outputs[axis.output].name != name) ++axis.output;
        if (axis.output == model.outputs.size()) keys.fail(*v, "output", "unknown output `" + name + "`");
    } else if (model.outputs.size() != 1) {
        keys.fail("the model has " + std::to_string(model.outputs.size()) + " outputs: name the measured one with `output`");
    }
    const Output& measured = model.outputs[axis.output];
    axis.y = realsymbol(measured.name);

    const lst held = held_inputs(keys, axis);
    const lst neglected = neglected_parameters(keys, axis);
    auto design = [&](const ex& e) { return e.subs(held).subs(neglected); };

    const long ip = model.state_index(measured.expr);
    if (ip < 0) keys.fail("output `" + measured.name + "` must be a state (the axis' position), not " + to_text(measured.expr));
    axis.position = static_cast<size_t>(ip);
    const ex position = model.states[axis.position].symbol;
    lst no_disturbance;
    for (const Variable& d : model.disturbances) no_disturbance.append(d.symbol == 0);
    // Follow the chain y -> dy/dt -> ... while a rate is another state.
    axis.chain.push_back(axis.position);
    while (axis.chain.size() <= model.states.size()) {
        const ex rate = design(model.rate(static_cast<unsigned>(axis.chain.back()), 0)).subs(no_disturbance);
        const long next = model.state_index(rate);
        if (next < 0) break;
        axis.chain.push_back(static_cast<size_t>(next));
    }
    if (axis.chain.size() < 2)
        keys.fail("d" + model.states[axis.position].name + "/dt must be another state (the axis' velocity), not " +
                  to_text(design(model.rate(static_cast<unsigned>(ip), 0)).subs(no_disturbance)));
    axis.velocity = axis.chain[1];
    const size_t last = axis.chain.back();

    // The last state's rate in the design model, disturbances left out (the law does not know them).
    const auto i_v = static_cast<unsigned>(last);
    axis.drift = design(model.f(i_v, 0));
    for (size_t j : axis.inputs) axis.gains.push_back(design(model.g(i_v, static_cast<unsigned>(j))));
    for (const State& s : model.states) {
        if (position.is_equal(s.symbol)) continue;
        auto name_of = [&](size_t k) { return model.inputs[axis.inputs[k]].name; };
        if (depends_on(axis.drift, lst{s.symbol}))
            keys.fail("d" + model.states[last].name + "/dt depends on " + s.name + " (" + to_text(axis.drift) +
                      "): the axis must be decoupled; hold other inputs with `inputs`, drop parameters with `neglect`");
        for (size_t k = 0; k < axis.gains.size(); ++k)
            if (depends_on(axis.gains[k], lst{s.symbol}))
                keys.fail("the gain of `" + name_of(k) + "` depends on " + s.name + ": it may depend on the output only");
    }
    axis.drift = axis.drift.subs(position == axis.y);
    for (ex& g : axis.gains) {
        if (g.is_zero()) keys.fail("an input the law drives does not act on d" + model.states[last].name + "/dt");
        g = g.subs(position == axis.y);
    }
    check_defined_at_zero(keys, axis, model.states[last].name);
    return axis;
}

Law axis_law(const ControllerKeys& keys, const Axis& axis, const std::string& doc) {
    const Model& model = keys.model();
    const Output& measured = model.outputs[axis.output];
    Law law;
    law.name = keys.request().name;
    law.method = keys.request().method;
    law.doc = doc;
    law.reads_outputs = true;
    law.measurements.push_back(Variable{measured.name, axis.y, "", "measured output", measured.where, std::nullopt});
    for (size_t j : axis.inputs) {
        law.plant_inputs.push_back(model.inputs[j].name);
        law.plant_input_symbols.push_back(model.inputs[j].symbol);
    }
    return law;
}

}  // namespace ctrlgen
