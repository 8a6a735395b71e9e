// The observer methods by name, and what they all read: the measurements.
#include "synthesis/observer.hpp"

#include "synthesis/observer_methods.hpp"

#include "spec/parse.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>

namespace ctrlgen {

namespace {

using Method = std::function<Observer(const Model&, const ControllerRequest&)>;

const std::map<std::string, Method>& methods() {
    static const std::map<std::string, Method> registry{
        {"ekf", ekf_observer},
        {"high_gain", high_gain_observer},
    };
    return registry;
}

}  // namespace

std::vector<std::string> observer_method_names() {
    std::vector<std::string> names;
    for (const auto& [name, method] : methods()) names.push_back(name);
    return names;
}

Observer synthesise_observer(const Model& model, const ControllerRequest& request) {
    const auto found = methods().find(request.method);
    if (found == methods().end())
        throw SpecError(request.method_where, "[[observer]] `" + request.name + "`: unknown method `" + request.method +
                                                  "` (expected " + one_of(observer_method_names()) + ")");
    return found->second(model, request);
}

Observer start_observer(const Model& model, const ControllerRequest& request, const ControllerKeys& keys) {
    Observer o;
    o.name = request.name;
    o.method = request.method;
    o.where = request.where;
    const Value* measured = keys.get("measurements");
    if (!measured) keys.fail("missing key `measurements`: the [[output]]s the observer reads, e.g. measurements = [\"y\"]");
    if (measured->kind != Value::Kind::array || measured->items.empty())
        keys.fail(*measured, "measurements", "must be a non-empty array of [[output]] names");
    for (const Value& item : measured->items) {
        const std::string name = keys.string(item, "measurements");
        const auto output = std::find_if(model.outputs.begin(), model.outputs.end(), [&](const Output& y) { return y.name == name; });
        if (output == model.outputs.end()) keys.fail(item, "measurements", "`" + name + "` is not an [[output]] of the model");
        const size_t index = static_cast<size_t>(output - model.outputs.begin());
        if (std::find(o.measured.begin(), o.measured.end(), index) != o.measured.end())
            keys.fail(item, "measurements", "`" + name + "` is listed twice");
        o.measured.push_back(index);
        o.measurement_symbols.push_back(GiNaC::realsymbol(name));
    }
    o.estimate.assign(model.states.size(), 0);
    o.estimate_range.assign(model.states.size(), std::nullopt);
    o.determined_by.assign(model.states.size(), "");
    return o;
}

std::vector<double> numbers_per(const ControllerKeys& keys, const std::string& key, const std::vector<std::string>& names,
                                const std::optional<double>& fallback, bool positive) {
    const Value* v = keys.get(key);
    if (!v) {
        if (!fallback) keys.fail(fmt::format("missing key `{}`: one number for each of {}", key, one_of(names)));
        return std::vector<double>(names.size(), *fallback);
    }
    if (v->kind != Value::Kind::array || v->items.size() != names.size())
        keys.fail(*v, key, fmt::format("must be an array of {} numbers, one for each of {}", names.size(), one_of(names)));
    std::vector<double> out;
    for (size_t i = 0; i < names.size(); ++i) {
        const double x = keys.number(v->items[i], key);
        if (positive && !(x > 0))
            keys.fail(v->items[i], key, fmt::format("the entry for `{}` must be > 0, got {}", names[i], x));
        out.push_back(x);
    }
    return out;
}

}  // namespace ctrlgen
