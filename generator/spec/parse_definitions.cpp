// [definitions]: named expressions (which stay named in every derived expression)
// and matrices; a definition may use the ones written after it, a cycle is refused.
#include "spec/spec_reader.hpp"

#include "spec/expression_checks.hpp"

#include "symbolic/definition.hpp"

#include <algorithm>
#include <functional>
#include <map>

namespace ctrlgen {

using namespace GiNaC;

namespace spec_reading {

// Parses with definition names bound to placeholders, for the definitions themselves.
void SpecReader::read_definitions(const toml::table& root) {
    const toml::node* node = root.get("definitions");
    if (!node) return;
    if (!node->is_table()) throw SpecError(at(line_of(*node)), "`definitions` must be a table");
    struct Raw {
        std::string name;
        std::string text;
        Location where;
        realsymbol placeholder;
        ex expr;
    };
    std::vector<Raw> raw;
    struct MatrixNode {
        std::string name;
        const toml::node* node;
        Location where;
    };
    std::vector<MatrixNode> matrix_nodes;
    for (auto&& [key, value] : *node->as_table()) {
        const std::string name(key.str());
        const Location where = at(line_of(key));
        declare(name, "definition", where);
        if (value.is_array()) {
            matrix_nodes.push_back({name, &value, where});
            continue;
        }
        if (!value.is_string())
            throw SpecError(where, "definition `" + name + "` must be a string holding an expression, or an array of rows of them (a matrix)");
        raw.push_back({name, std::string(**value.as_string()), where, realsymbol(name), 0});
    }
    symtab with_placeholders = symbols_;
    for (const Raw& r : raw) with_placeholders[r.name] = r.placeholder;
    for (Raw& r : raw) r.expr = parse_with(with_placeholders, r.text, r.where, "definition `" + r.name + "`");

    // Resolve in dependency order; a definition met again while it is being
    // resolved closes a cycle.
    std::map<std::string, int> state;  // 0 new, 1 in progress, 2 done
    std::map<std::string, ex> resolved;
    std::vector<std::string> path;
    std::function<ex(Raw&)> resolve = [&](Raw& r) -> ex {
        if (state[r.name] == 2) return resolved[r.name];
        if (state[r.name] == 1) {
            std::string cycle;
            bool in = false;
            for (const auto& p : path) {
                in = in || p == r.name;
                if (in) cycle += p + " -> ";
            }
            throw SpecError(r.where, "cycle in [definitions]: " + cycle + r.name);
        }
        // Each definition resolved is a level of this recursion: bound it
        // before it can overflow the stack.
        if (path.size() >= static_cast<size_t>(kMaxExpressionDepth))
            throw SpecError(r.where, "definition `" + r.name + "`: written with definitions nested more than " +
                                         std::to_string(kMaxExpressionDepth) + " deep (`" + path.back() +
                                         "` uses `" + r.name + "`, which uses another, and so on)");
        state[r.name] = 1;
        path.push_back(r.name);
        lst substitution;
        for (Raw& other : raw)
            if (r.expr.has(other.placeholder)) substitution.append(other.placeholder == resolve(other));
        resolved[r.name] = named(r.name, r.expr.subs(substitution));
        check_expression_depth(resolved[r.name], r.text, r.where, "definition `" + r.name + "`");
        path.pop_back();
        state[r.name] = 2;
        return resolved[r.name];
    };
    for (Raw& r : raw) {
        resolve(r);
        model_.definitions.push_back({r.name, resolved[r.name], r.where});
    }
    // In the spec's order (toml++ sorts a table's keys).
    std::stable_sort(model_.definitions.begin(), model_.definitions.end(),
                     [](const Definition& a, const Definition& b) { return a.where.line < b.where.line; });
    for (const Definition& d : model_.definitions) symbols_[d.name] = d.expr;
    // Matrices last: their entries may use the scalar definitions, and no
    // expression uses a matrix.
    for (const MatrixNode& m : matrix_nodes)
        model_.matrices.push_back({m.name, matrix_value(*m.node, "definition `" + m.name + "`"), m.where});
}

}  // namespace spec_reading

}  // namespace ctrlgen
