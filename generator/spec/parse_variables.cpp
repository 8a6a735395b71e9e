// [[state]], [[input]], [[disturbance]] (names first, so that every expression may
// use them), the states' rates, and [[output]].
#include "spec/spec_reader.hpp"

#include <fmt/format.h>

#include <cmath>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// "[[state]] `x1`", or "[[state]]" when the table has no string name yet:
// unknown keys are checked before the name is read, and a message that says
// which of several [[state]] tables is at fault saves counting them.
std::string table_owner(const toml::table& t, const std::string& kind) {
    const toml::node* name = t.get("name");
    const std::string owner = "[[" + kind + "]]";
    return name && name->is_string() ? owner + " `" + std::string(**name->as_string()) + "`" : owner;
}

}  // namespace

namespace spec_reading {

template <typename Variable_>
Variable_ SpecReader::read_variable(const toml::table& t, const std::string& kind, const std::vector<std::string>& keys) {
    const int line = line_of(t);
    check_keys(t, table_owner(t, kind), keys);
    Variable_ v;
    v.name = string_key(t, "name", "[[" + kind + "]]", line, true);
    v.where = at(line_of(*t.get("name")));
    declare(v.name, kind, v.where);
    v.symbol = realsymbol(v.name);
    v.unit = string_key(t, "unit", kind + " `" + v.name + "`", line, false);
    v.doc = string_key(t, "doc", kind + " `" + v.name + "`", line, false);
    symbols_[v.name] = v.symbol;
    return v;
}

void SpecReader::read_variables(const toml::table& root, const std::string& kind, std::vector<Variable>& out) {
    const toml::array* array = array_of_tables(root, kind);
    if (!array) return;
    for (const toml::node& n : *array) {
        const toml::table& t = *n.as_table();
        if (kind != "input") {
            out.push_back(read_variable<Variable>(t, kind, {"name", "unit", "doc"}));
            continue;
        }
        out.push_back(read_variable<Variable>(t, kind, {"name", "unit", "doc", "range"}));
        if (const toml::node* range = t.get("range")) out.back().range = input_range(*range, out.back().name);
    }
}

// `range = [low, high]` of an input or a state: finite numbers, low < high.
std::pair<double, double> SpecReader::input_range(const toml::node& node, const std::string& input, const std::string& kind) {
    const std::string owner = kind + " `" + input + "`: key `range`";
    const toml::array* a = node.as_array();
    if (!a || a->size() != 2 || !(*a)[0].is_number() || !(*a)[1].is_number())
        throw SpecError(at(line_of(node)), owner + ": must be [low, high], two numbers");
    const double low = number_of((*a)[0]), high = number_of((*a)[1]);
    if (!std::isfinite(low) || !std::isfinite(high))
        throw SpecError(at(line_of(node)), owner + ": the limits must be finite (leave the key out for none)");
    if (!(low < high)) throw SpecError(at(line_of(node)), owner + ": needs low < high, got [" + fmt::format("{}, {}", low, high) + "]");
    return {low, high};
}

void SpecReader::read_state_names(const toml::table& root) {
    const toml::array* array = array_of_tables(root, "state");
    if (!array || array->empty())
        throw SpecError(at(1), "the spec declares no [[state]]: a model needs at least one state");
    for (const toml::node& n : *array) {
        const toml::table& t = *n.as_table();
        State s = read_variable<State>(t, "state", {"name", "rate", "unit", "doc", "range"});
        // The region the plant runs in (the gap's clearance, a tank's height): the
        // high-gain observer saturates its estimates to it against peaking.
        if (const toml::node* range = t.get("range")) s.range = input_range(*range, s.name, "state");
        model_.states.push_back(s);
        state_tables_.push_back(&t);
    }
}

void SpecReader::read_rates() {
    for (size_t i = 0; i < model_.states.size(); ++i) {
        State& s = model_.states[i];
        const toml::table& t = *state_tables_[i];
        const bool in_block = block_of_state(i) != nullptr;
        if (in_block && t.get("rate"))
            throw SpecError(at(line_of(*t.get("rate"))), "[[state]] `" + s.name +
                                                             "`: key `rate`: its rate is given by the [[mass_matrix]] at " +
                                                             block_of_state(i)->where.str() + " (give one or the other)");
        if (in_block) continue;
        if (!t.get("rate"))
            throw SpecError(at(line_of(t)), "[[state]] `" + s.name +
                                                "`: missing key `rate` (its time derivative), or list the state in a [[mass_matrix]]'s `states`");
        s.rate_where = at(line_of(*t.get("rate")));
        s.rate = expression_key(t, "rate", "[[state]] `" + s.name + "`");
    }
}

void SpecReader::read_outputs(const toml::table& root) {
    const toml::array* array = array_of_tables(root, "output");
    if (!array) return;
    for (const toml::node& n : *array) {
        const toml::table& t = *n.as_table();
        check_keys(t, table_owner(t, "output"), {"name", "expr", "unit", "doc"});
        Output o;
        o.name = string_key(t, "name", "[[output]]", line_of(t), true);
        o.where = at(line_of(*t.get("name")));
        declare(o.name, "output", o.where);
        const std::string owner = "[[output]] `" + o.name + "`";
        o.expr = expression_key(t, "expr", owner);
        const Location expr_where = at(line_of(*t.get("expr")));
        o.expr_where = expr_where;
        o.unit = string_key(t, "unit", owner, o.where.line, false);
        o.doc = string_key(t, "doc", owner, o.where.line, false);
        for (const Variable& v : model_.inputs)
            if (o.expr.has(v.symbol))
                throw SpecError(expr_where, "key `expr` of " + owner + ": an output may depend on states and parameters only, not on the input `" + v.name + "`");
        for (const Variable& v : model_.disturbances)
            if (o.expr.has(v.symbol))
                throw SpecError(expr_where, "key `expr` of " + owner + ": an output may depend on states and parameters only, not on the disturbance `" + v.name + "`");
        model_.outputs.push_back(o);
    }
}

}  // namespace spec_reading

}  // namespace ctrlgen
