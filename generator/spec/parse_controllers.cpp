// [[controller]]: the name, the method and every other key as an untyped Value
// tree; each method reads its own keys (synthesis/keys.hpp).
#include "spec/spec_reader.hpp"

#include "symbolic/calculus.hpp"

#include "spec/names.hpp"

#include "symbolic/double_range.hpp"

#include <fmt/format.h>

#include <cmath>

namespace ctrlgen {

using namespace GiNaC;

namespace spec_reading {

Value SpecReader::to_value(const toml::node& node, const std::string& file) {
    Value v;
    v.where = {file, line_of(node)};
    if (node.is_number()) {
        v.kind = Value::Kind::number;
        v.number = number_of(node);
        if (!std::isfinite(v.number))
            throw SpecError(v.where, "a number of a [[controller]] must be finite (nan and inf are not gains, poles or limits)");
        if (const std::string why = outside_double(numeric_of(v.number)); !why.empty())
            throw SpecError(v.where, fmt::format("the number {} of a [[controller]] ", v.number) + why +
                                         ": a gain, pole or limit of the generated code is a double (rescale the units)");
    } else if (node.is_string()) {
        v.kind = Value::Kind::string;
        v.string = std::string(**node.as_string());
    } else if (node.is_boolean()) {
        v.kind = Value::Kind::boolean;
        v.boolean = **node.as_boolean();
    } else if (node.is_array()) {
        v.kind = Value::Kind::array;
        for (const toml::node& item : *node.as_array()) v.items.push_back(to_value(item, file));
    } else if (node.is_table()) {
        v.kind = Value::Kind::table;
        for (auto&& [key, item] : *node.as_table()) {
            Value child = to_value(item, file);
            if (item.is_table()) child.where.line = line_of(key);
            v.entries.emplace_back(std::string(key.str()), child);
        }
    } else {
        throw SpecError({file, line_of(node)}, "dates and times have no meaning in a spec");
    }
    return v;
}

void SpecReader::read_controllers(const toml::table& root) { read_requests(root, "controller", model_.controllers); }
void SpecReader::read_observers(const toml::table& root) { read_requests(root, "observer", model_.observers); }

// [[controller]] and [[observer]] tables alike: name and method, and every
// other key for the method to read. A controller and an observer may not
// share a name: each names a generated header of the model's folder.
void SpecReader::read_requests(const toml::table& root, const std::string& kind, std::vector<ControllerRequest>& out) {
    const toml::array* array = array_of_tables(root, kind);
    if (!array) return;
    const std::string table = "[[" + kind + "]]";
    for (const toml::node& n : *array) {
        const toml::table& t = *n.as_table();
        ControllerRequest c;
        c.where = at(line_of(t));
        c.name = string_key(t, "name", table, line_of(t), true);
        const Location name_where = at(line_of(*t.get("name")));
        const std::string unusable = why_unusable(c.name, NameRole::controller);
        if (!unusable.empty())
            throw SpecError(name_where, table + " name `" + c.name + "` " + unusable + " (it names the generated header and namespace)");
        for (const auto* others : {&model_.controllers, &model_.observers})
            for (const ControllerRequest& other : *others)
                if (other.name == c.name)
                    throw SpecError(name_where, "duplicate " + table + " name `" + c.name + "` (also at " + other.where.str() + ")");
        c.method = string_key(t, "method", table + " `" + c.name + "`", line_of(t), true);
        c.method_where = at(line_of(*t.get("method")));
        c.keys.kind = Value::Kind::table;
        c.keys.where = c.where;
        for (auto&& [key, item] : t) {
            if (key.str() == "name" || key.str() == "method") continue;
            Value child = to_value(item, model_.file);
            child.where.line = line_of(key);
            c.keys.entries.emplace_back(std::string(key.str()), child);
        }
        out.push_back(c);
    }
}

}  // namespace spec_reading

}  // namespace ctrlgen
