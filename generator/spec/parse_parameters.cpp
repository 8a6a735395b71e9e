// [parameters] (numbers, or { value, unit, doc, fold }) and [operating_point]
// (states and inputs with numbers).
#include "spec/spec_reader.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace ctrlgen {

using namespace GiNaC;

namespace spec_reading {

void SpecReader::read_parameters(const toml::table& root) {
    const toml::node* node = root.get("parameters");
    if (!node) return;
    if (!node->is_table()) throw SpecError(at(line_of(*node)), "`parameters` must be a table");
    // In the spec's order (toml++ hands a table's keys over sorted): Params
    // lists them as the spec does, and a message about two of them names
    // the first one first.
    std::vector<std::pair<const toml::key*, const toml::node*>> in_order;
    for (auto&& [key, value] : *node->as_table()) in_order.emplace_back(&key, &value);
    std::stable_sort(in_order.begin(), in_order.end(),
                     [](const auto& a, const auto& b) { return line_of(*a.first) < line_of(*b.first); });
    for (const auto& [key_pointer, value_pointer] : in_order) {
        const toml::key& key = *key_pointer;
        const toml::node& value = *value_pointer;
        const std::string name(key.str());
        const Location where = at(line_of(key));
        declare(name, "parameter", where);
        Parameter p;
        p.name = name;
        p.symbol = realsymbol(name);
        p.where = where;
        if (value.is_number()) {
            p.value = number_of(value);
        } else if (value.is_table()) {
            const toml::table& t = *value.as_table();
            check_keys(t, "parameter `" + name + "`", {"value", "unit", "doc", "fold"});
            const toml::node* v = t.get("value");
            if (!v || !v->is_number())
                throw SpecError(where, "parameter `" + name + "`: key `value` must be a number");
            p.value = number_of(*v);
            p.unit = string_key(t, "unit", "parameter `" + name + "`", where.line, false);
            p.doc = string_key(t, "doc", "parameter `" + name + "`", where.line, false);
            if (const toml::node* fold = t.get("fold")) {
                if (!fold->is_boolean())
                    throw SpecError(at(line_of(*fold)), "parameter `" + name + "`: key `fold` must be true or false");
                p.fold = **fold->as_boolean();
            }
        } else {
            throw SpecError(where, "parameter `" + name + "` must be a number or { value, unit, doc, fold }");
        }
        if (!std::isfinite(p.value)) throw SpecError(where, "parameter `" + name + "`: the value must be a finite number");
        symbols_[name] = p.symbol;
        model_.parameters.push_back(p);
    }
}

// [operating_point]: state and input names with numbers (parameters,
// disturbances and outputs are not part of it: parameters keep their
// values, disturbances are 0 at an operating point).
void SpecReader::read_operating_point(const toml::table& root) {
    const toml::node* node = root.get("operating_point");
    if (!node) return;
    if (!node->is_table())
        throw SpecError(at(line_of(*node)), "`operating_point` must be a table: write [operating_point] with state and input values");
    OperatingPoint& op = model_.operating_point;
    for (auto&& [key, value] : *node->as_table()) {
        const std::string name(key.str());
        const Location where = at(line_of(key));
        const std::string owner = "[operating_point] key `" + name + "`";
        if (!value.is_number()) throw SpecError(where, owner + ": must be a number (the value of the state or input there)");
        const double v = number_of(value);
        if (!std::isfinite(v)) throw SpecError(where, owner + ": the value must be a finite number");
        bool found = false;
        for (size_t i = 0; i < model_.states.size() && !found; ++i)
            if (model_.states[i].name == name) op.states.emplace_back(i, v), found = true;
        for (size_t j = 0; j < model_.inputs.size() && !found; ++j)
            if (model_.inputs[j].name == name) {
                const auto& range = model_.inputs[j].range;
                if (range && (v < range->first || v > range->second))
                    throw SpecError(where, owner + fmt::format(": {} is outside the input's range [{}, {}]", v, range->first,
                                                               range->second));
                op.inputs.emplace_back(j, v), found = true;
            }
        if (found) continue;
        const auto it = declared_.find(name);
        throw SpecError(where, owner + ": " +
                                   (it == declared_.end() ? std::string("not a state or input of the spec")
                                                          : "`" + name + "` is a " + it->second.first +
                                                                ": an operating point gives states and inputs only"));
    }
    std::sort(op.states.begin(), op.states.end());
    std::sort(op.inputs.begin(), op.inputs.end());
    op.where = at(line_of(*node));
    if (op.where.line <= 0) op.where.line = 1;
}

}  // namespace spec_reading

}  // namespace ctrlgen
