#include "spec/parse.hpp"

#include "spec/names.hpp"
#include "spec/expression_checks.hpp"
#include "spec/spec_file.hpp"

#include "symbolic/definition.hpp"
#include "symbolic/numeric_form.hpp"
#include "symbolic/symmetric_solve.hpp"

#include "symbolic/calculus.hpp"
#include "symbolic/functions.hpp"
#include "symbolic/zero_test.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/double_range.hpp"

#include <toml++/toml.h>
#include <Eigen/Dense>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

namespace ctrlgen {

using namespace GiNaC;

namespace {

int line_of(const toml::node& node) { return static_cast<int>(node.source().begin.line); }
int line_of(const toml::key& key) { return static_cast<int>(key.source().begin.line); }

// False, with the offset of the first bad byte, when s is not UTF-8.
bool valid_utf8(const std::string& s, size_t& bad) {
    for (size_t i = 0; i < s.size();) {
        const auto c = static_cast<unsigned char>(s[i]);
        const size_t continuation = c < 0x80 ? 0 : (c >> 5) == 0x6 ? 1 : (c >> 4) == 0xE ? 2 : (c >> 3) == 0x1E ? 3 : 4;
        bool ok = continuation < 4 && i + continuation < s.size();
        for (size_t k = 1; ok && k <= continuation; ++k) ok = (static_cast<unsigned char>(s[i + k]) >> 6) == 0x2;
        if (!ok) {
            bad = i;
            return false;
        }
        i += continuation + 1;
    }
    return true;
}

int line_at(const std::string& text, size_t offset) {
    int line = 1;
    for (size_t i = 0; i < offset && i < text.size(); ++i)
        if (text[i] == '\n') ++line;
    return line;
}

// "[[state]] `x1`", or "[[state]]" when the table has no string name yet:
// unknown keys are checked before the name is read, and a message that says
// which of several [[state]] tables is at fault saves counting them.
std::string table_owner(const toml::table& t, const std::string& kind) {
    const toml::node* name = t.get("name");
    const std::string owner = "[[" + kind + "]]";
    return name && name->is_string() ? owner + " `" + std::string(**name->as_string()) + "`" : owner;
}

// The role of a name the reader declares as `kind`.
NameRole role_of(const std::string& kind) {
    static const std::map<std::string, NameRole> roles = {
        {"parameter", NameRole::parameter}, {"state", NameRole::state},   {"input", NameRole::input},
        {"disturbance", NameRole::disturbance}, {"output", NameRole::output}, {"definition", NameRole::definition}};
    return roles.at(kind);
}

// The name GiNaC's parser is given for a spec quantity called `I`.
const char* const kSpecI = "ctrlgen_spec_I";

// GiNaC's parser reads the names `Pi`, `Euler`, `Catalan` and `I` as its
// constants whatever the symbol table holds, and the emitter has no C++ for
// them; the expression language has one constant, `pi`, and no imaginary
// unit (a model is real). So the text is scanned for those names before it
// is parsed (numbers are skipped whole, so the `e` of 1e5 is not read as a
// name): the first three are refused, and `I`, a common name for an inertia,
// is the spec's own quantity, renamed for the parser; the text for GiNaC's
// parser is returned.
std::string spelled_for_ginac(const std::string& text, const symtab& table, const Location& where,
                              const std::string& context) {
    const auto word = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; };
    std::string out;
    size_t copied = 0;
    for (size_t i = 0; i < text.size();) {
        const size_t start = i;
        if (!word(text[i])) {
            ++i;
            continue;
        }
        const bool number = std::isdigit(static_cast<unsigned char>(text[i]));
        while (i < text.size() && (word(text[i]) || (number && (text[i] == '.' || ((text[i] == '+' || text[i] == '-') &&
                                                                                     (text[i - 1] == 'e' || text[i - 1] == 'E'))))))
            ++i;
        const std::string name = text.substr(start, i - start);
        if (name == "Pi")
            throw SpecError(where, context + ": unknown name `Pi` in `" + text + "`: the constant is written `pi`");
        if (name == "Euler" || name == "Catalan")
            throw SpecError(where, context + ": unknown name `" + name + "` in `" + text +
                                       "`: the expression language has one constant, `pi` (write the number itself)");
        if (name == "I") {
            if (!table.count("I"))
                throw SpecError(where, context + ": unknown name `I` in `" + text +
                                           "` (the expression language has no imaginary unit)");
            out += text.substr(copied, start - copied) + kSpecI;
            copied = i;
        }
    }
    return out + text.substr(copied);
}

// Integer exponents GiNaC can take: its polynomial algorithms hold degrees
// in an int (x^(10^12) fails in gcd), and a power of a sum is expanded by
// the zero test and normal(), whose size grows with the exponent
// combinatorially ((x1 + x2 + fe + 1)^64 takes 40 s, (x1 + u)^1000000 runs
// out of memory).
constexpr long kLargestExponent = 1000;
constexpr long kLargestExponentOfASum = 32;

// An integer power whose exponent is beyond the bounds above, which cannot
// be derived with: a SpecError naming it.
void check_exponent(const ex& e, const std::string& text, const Location& where, const std::string& context) {
    const numeric exponent = ex_to<numeric>(e.op(1));
    const ex& base = e.op(0);
    const bool sum = is_a<add>(is_exactly_a<definition>(base) ? ex_to<definition>(base).expression() : base);
    const long bound = sum ? kLargestExponentOfASum : kLargestExponent;
    if (abs(exponent) > numeric(bound)) {
        std::ostringstream s;
        s << exponent;
        throw SpecError(where, context + ": the exponent " + s.str() + " in `" + text + "` is too large: at most " +
                                   std::to_string(bound) +
                                   (sum ? " for a power of a sum (the derivation expands it)" : " in magnitude"));
    }
}

// A list `{a, b}` (GiNaC's parser reads one) is not a number of the model,
// nor is an exponent beyond the bounds: a SpecError naming the part, else
// nothing.
void check_expression_shape(const ex& e, const std::string& text, const Location& where, const std::string& context) {
    // A definition was checked where it was read, and a walk into it would
    // meet the definitions it uses once per path through them.
    if (is_exactly_a<definition>(e)) return;
    if (is_a<lst>(e) || is_a<matrix>(e))
        throw SpecError(where, context + ": a list or matrix `" + text +
                                   "` is not a scalar expression (an expression here is one number)");
    if (is_a<power>(e) && is_a<numeric>(e.op(1))) check_exponent(e, text, where, context);
    for (size_t i = 0; i < e.nops(); ++i) check_expression_shape(e.op(i), text, where, context);
}

// A GiNaC expression over `table`; GiNaC's parse errors become SpecErrors
// that name the key, the unknown name or function, and the text. `pi` is
// the constant (no spec name can be `pi`).
// Every decimal of an expression (GiNaC's parser reads 1.5 as a float) as the
// exact rational its shortest form denotes, 3/2: with floats, terms that are
// equal cancel only up to rounding, and the checks that decide whether an
// expression is affine, constant or zero would see the rounding.
ex exact_numbers(const ex& e) {
    struct Exact : map_function {
        ex operator()(const ex& x) override {
            if (is_a<numeric>(x)) {
                const numeric& n = ex_to<numeric>(x);
                return n.is_real() && !n.is_rational() ? ex(exact_decimal(double_of(n))) : x;
            }
            return x.map(*this);
        }
    } exact;
    return exact(e);
}

ex parse_over(const symtab& table, const std::string& text, const Location& where, const std::string& context) {
    check_expression_characters(text, where, context);
    check_expression_nesting(text, where, context);
    check_function_nesting(text, where, context);
    check_function_calls(text, where, context);
    const std::string spelled = spelled_for_ginac(with_signs_bound(text), table, where, context);
    try {
        symtab with_pi = table;
        with_pi.emplace("pi", Pi);
        if (const auto i = table.find("I"); i != table.end()) with_pi.emplace(kSpecI, i->second);
        parser p(with_pi, true, spec_functions());
        const ex e = p(spelled);
        check_expression_depth(e, text, where, context);
        if (const auto bad = number_outside_double(e))
            throw SpecError(where, context + ": in `" + text + "` the number " + number_text(*bad) + " " + outside_double(*bad) +
                                       ": every number of the generated code is a double (rescale the spec's units)");
        check_expression_shape(e, text, where, context);
        return exact_numbers(e);
    } catch (const SpecError&) {
        throw;
    } catch (const std::exception& e) {
        std::string what = e.what();
        const auto bracket = what.find("\n[");
        if (bracket != std::string::npos) what = what.substr(0, bracket);
        const std::string unknown = "find_or_insert_symbol: symbol \"";
        if (what.rfind(unknown, 0) == 0) {
            const std::string name = what.substr(unknown.size(), what.find('"', unknown.size()) - unknown.size());
            throw SpecError(where, context + ": unknown name `" + name + "` in `" + text + "`");
        }
        const std::string no_function = "no function \"";
        const auto f = what.find(no_function);
        if (f != std::string::npos) {
            const auto end = what.find('"', f + no_function.size());
            const std::string name = what.substr(f + no_function.size(), end - f - no_function.size());
            throw SpecError(where, context + ": unknown function `" + name + "` (or wrong number of arguments) in `" +
                                       text + "`");
        }
        const auto colon = what.find(": ", what.find("column"));
        if (what.find("parse error") != std::string::npos && colon != std::string::npos)
            what = what.substr(colon + 2);
        throw SpecError(where, context + ": expression does not parse (" + what + "): `" + text + "`");
    }
}

class SpecReader {
public:
    SpecReader(const std::string& text, const std::string& file) { model_.file = file; model_.text = text; }

    Model read() {
        check_text();
        toml::table root;
        try {
            root = toml::parse(model_.text, model_.file);
        } catch (const toml::parse_error& e) {
            throw SpecError(at(static_cast<int>(e.source().begin.line)),
                            "TOML syntax error: " + std::string(e.description()));
        }
        check_keys(root, "the top level",
                   {"name", "title", "source", "parameters", "definitions", "state", "input", "disturbance",
                    "mass_matrix", "output", "controller", "operating_point"});
        read_header(root);
        read_parameters(root);
        read_variables(root, "input", model_.inputs);
        read_variables(root, "disturbance", model_.disturbances);
        read_state_names(root);
        read_definitions(root);
        read_mass_matrices(root);
        read_rates();
        read_outputs(root);
        read_controllers(root);
        read_operating_point(root);
        split_affine();
        check_defined_at_parameters();
        return std::move(model_);
    }

private:
    Model model_;
    // Every name declared so far and where; also what kind of thing it is.
    std::map<std::string, std::pair<std::string, Location>> declared_;
    symtab symbols_;
    std::vector<const toml::table*> state_tables_;

    Location at(int line) const { return {model_.file, line}; }

    void check_text() {
        const auto first = model_.text.find_first_not_of(" \t\r\n");
        if (first == std::string::npos)
            throw SpecError(at(1), "the spec is empty: it needs at least `name` and one [[state]]");
        const auto nul = model_.text.find('\0');
        if (nul != std::string::npos)
            throw SpecError(at(line_at(model_.text, nul)),
                            "binary data (a NUL byte at offset " + std::to_string(nul) +
                                "): a spec is a UTF-8 TOML text file");
        size_t bad = 0;
        if (!valid_utf8(model_.text, bad))
            throw SpecError(at(line_at(model_.text, bad)), "binary data (invalid UTF-8 at offset " +
                                                               std::to_string(bad) +
                                                               "): a spec is a UTF-8 TOML text file");
    }

    void check_keys(const toml::table& table, const std::string& owner, const std::vector<std::string>& allowed) {
        for (auto&& [key, node] : table) {
            bool ok = false;
            for (const auto& a : allowed) ok = ok || key.str() == a;
            if (!ok)
                throw SpecError(at(line_of(key)), "unknown key `" + std::string(key.str()) + "` in " + owner +
                                                      " (expected " + one_of(allowed) + ")");
        }
    }

    std::string string_key(const toml::table& table, const std::string& key, const std::string& owner,
                           int owner_line, bool required) {
        const toml::node* node = table.get(key);
        if (!node) {
            if (required) throw SpecError(at(owner_line), owner + ": missing key `" + key + "`");
            return {};
        }
        if (!node->is_string())
            throw SpecError(at(line_of(*node)), "key `" + key + "` of " + owner + " must be a string");
        return std::string(**node->as_string());
    }

    void declare(const std::string& name, const std::string& kind, const Location& where) {
        const std::string unusable = why_unusable(name, role_of(kind));
        if (!unusable.empty()) throw SpecError(where, kind + " name `" + name + "` " + unusable);
        const FunctionEntry* function = find_function(name);
        if ((function && function->in_spec) || name == "Pi" ||
            name == "pi" || name == "Euler" || name == "Catalan")
            throw SpecError(where, kind + " name `" + name + "` is reserved (a function or constant of the expression language)");
        auto it = declared_.find(name);
        if (it != declared_.end())
            throw SpecError(where, "duplicate name `" + name + "`: the " + kind + " `" + name +
                                       "` is already declared as a " + it->second.first + " at " +
                                       it->second.second.str());
        declared_[name] = {kind, where};
    }

    void read_header(const toml::table& root) {
        const int top = 1;
        model_.name = string_key(root, "name", "the spec", top, true);
        const toml::node* name_node = root.get("name");
        const std::string unusable = why_unusable(model_.name, NameRole::model);
        if (!unusable.empty())
            throw SpecError(at(line_of(*name_node)),
                            "key `name`: model name `" + model_.name + "` " + unusable + " (it becomes the namespace of the generated code)");
        model_.title = string_key(root, "title", "the spec", top, false);
        model_.source = string_key(root, "source", "the spec", top, false);
    }

    void read_parameters(const toml::table& root) {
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
    void read_operating_point(const toml::table& root) {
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

    const toml::array* array_of_tables(const toml::table& root, const std::string& key) {
        const toml::node* node = root.get(key);
        if (!node) return nullptr;
        if (!node->is_array_of_tables())
            throw SpecError(at(line_of(*node)), "`" + key + "` must be an array of tables: write [[" + key + "]]");
        return node->as_array();
    }

    template <typename Variable_>
    Variable_ read_variable(const toml::table& t, const std::string& kind, const std::vector<std::string>& keys) {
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

    void read_variables(const toml::table& root, const std::string& kind, std::vector<Variable>& out) {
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

    // `range = [low, high]` of an input: finite numbers, low < high.
    std::pair<double, double> input_range(const toml::node& node, const std::string& input) {
        const std::string owner = "input `" + input + "`: key `range`";
        const toml::array* a = node.as_array();
        if (!a || a->size() != 2 || !(*a)[0].is_number() || !(*a)[1].is_number())
            throw SpecError(at(line_of(node)), owner + ": must be [low, high], two numbers");
        const double low = number_of((*a)[0]), high = number_of((*a)[1]);
        if (!std::isfinite(low) || !std::isfinite(high))
            throw SpecError(at(line_of(node)), owner + ": the limits must be finite (leave the key out for none)");
        if (!(low < high)) throw SpecError(at(line_of(node)), owner + ": needs low < high, got [" + fmt::format("{}, {}", low, high) + "]");
        return {low, high};
    }

    void read_state_names(const toml::table& root) {
        const toml::array* array = array_of_tables(root, "state");
        if (!array || array->empty())
            throw SpecError(at(1), "the spec declares no [[state]]: a model needs at least one state");
        for (const toml::node& n : *array) {
            const toml::table& t = *n.as_table();
            State s = read_variable<State>(t, "state", {"name", "rate", "unit", "doc"});
            model_.states.push_back(s);
            state_tables_.push_back(&t);
        }
    }

    // Parses with definition names bound to placeholders, for the definitions themselves.
    void read_definitions(const toml::table& root) {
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

    ex parse_with(const symtab& table, const std::string& text, const Location& where, const std::string& context) {
        return parse_over(table, text, where, context);
    }

    ex expression_key(const toml::table& t, const std::string& key, const std::string& owner) {
        const toml::node* node = t.get(key);
        if (!node) throw SpecError(at(line_of(t)), owner + ": missing key `" + key + "`");
        if (!node->is_string())
            throw SpecError(at(line_of(*node)), "key `" + key + "` of " + owner + " must be a string holding an expression");
        return parse_with(symbols_, std::string(**node->as_string()), at(line_of(*node)),
                          "key `" + key + "` of " + owner);
    }

    void read_rates() {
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

    const MassMatrixBlock* block_of_state(size_t i) const {
        for (const MassMatrixBlock& b : model_.mass_matrix_blocks)
            if (std::find(b.states.begin(), b.states.end(), i) != b.states.end()) return &b;
        return nullptr;
    }

    // [[mass_matrix]]: states = [...], M = "NAME" or [[...]], forces = [...].
    void read_mass_matrices(const toml::table& root) {
        const toml::array* array = array_of_tables(root, "mass_matrix");
        if (!array) return;
        for (const toml::node& n : *array) {
            const toml::table& t = *n.as_table();
            const std::string owner = "[[mass_matrix]] at line " + std::to_string(line_of(t));
            check_keys(t, owner, {"states", "M", "forces"});
            MassMatrixBlock block;
            block.where = at(line_of(t));
            for (const char* key : {"states", "M", "forces"})
                if (!t.get(key)) throw SpecError(block.where, owner + ": missing key `" + key + "`");

            const toml::node& states = *t.get("states");
            const Location states_where = at(line_of(states));
            if (!states.is_array() || states.as_array()->empty())
                throw SpecError(states_where, owner + ": key `states` must be an array of state names");
            for (const toml::node& item : *states.as_array()) {
                if (!item.is_string()) throw SpecError(states_where, owner + ": key `states` must be an array of state names");
                const std::string name(**item.as_string());
                long index = -1;
                for (size_t i = 0; i < model_.states.size(); ++i)
                    if (model_.states[i].name == name) index = static_cast<long>(i);
                if (index < 0) throw SpecError(states_where, owner + ": key `states`: `" + name + "` is not a [[state]]");
                const size_t i = static_cast<size_t>(index);
                if (std::find(block.states.begin(), block.states.end(), i) != block.states.end() || block_of_state(i))
                    throw SpecError(states_where, owner + ": key `states`: `" + name + "` is listed twice");
                block.states.push_back(i);
            }
            const size_t k = block.states.size();

            const toml::node& M = *t.get("M");
            Location M_where = at(line_of(M));
            if (M.is_string()) {
                block.matrix_name = std::string(**M.as_string());
                const MatrixDefinition* found = nullptr;
                for (const MatrixDefinition& d : model_.matrices)
                    if (d.name == block.matrix_name) found = &d;
                if (!found)
                    throw SpecError(M_where, owner + ": key `M`: `" + block.matrix_name +
                                                 "` is not a matrix definition (write it in [definitions] as [[\"...\", ...], ...])");
                block.M = found->value;
                M_where = found->where;  // what is wrong with M is wrong where it is written
            } else {
                block.M = matrix_value(M, owner + ": key `M`");
            }
            if (block.M.rows() != k || block.M.cols() != k)
                throw SpecError(M_where, owner + ": key `M`: " + std::to_string(k) + " states need a " + std::to_string(k) +
                                             " x " + std::to_string(k) + " matrix, not " + std::to_string(block.M.rows()) +
                                             " x " + std::to_string(block.M.cols()));
            check_mass_matrix(block.M, M_where, owner);

            const toml::node& forces = *t.get("forces");
            const Location forces_where = at(line_of(forces));
            const matrix F = matrix_value(forces, owner + ": key `forces`");
            if (F.cols() != 1 || F.rows() != k)
                throw SpecError(forces_where, owner + ": key `forces`: " + std::to_string(k) +
                                                  " states need " + std::to_string(k) + " forces (an array of expressions)");
            block.forces = F;
            for (size_t i = 0; i < k; ++i) model_.states[block.states[i]].rate_where = forces_where;
            model_.mass_matrix_blocks.push_back(block);
        }
    }

    // A matrix from an array of rows of expressions, or a column from an
    // array of expressions.
    matrix matrix_value(const toml::node& node, const std::string& context) {
        const Location where = at(line_of(node));
        const std::string shape = context + " must be an array of rows, each an array of expressions (a matrix), or an array of expressions (a column)";
        if (!node.is_array() || node.as_array()->empty()) throw SpecError(where, shape);
        const toml::array& rows = *node.as_array();
        if (rows[0].is_string()) {
            matrix column(static_cast<unsigned>(rows.size()), 1);
            for (size_t i = 0; i < rows.size(); ++i) {
                if (!rows[i].is_string()) throw SpecError(where, shape);
                column(static_cast<unsigned>(i), 0) = parse_with(symbols_, std::string(**rows[i].as_string()), at(line_of(rows[i])), context);
            }
            return column;
        }
        size_t columns = 0;
        for (const toml::node& row : rows) {
            if (!row.is_array() || row.as_array()->empty()) throw SpecError(where, shape);
            if (columns && row.as_array()->size() != columns)
                throw SpecError(at(line_of(row)), context + ": rows of different lengths");
            columns = row.as_array()->size();
        }
        matrix M(static_cast<unsigned>(rows.size()), static_cast<unsigned>(columns));
        for (size_t i = 0; i < rows.size(); ++i)
            for (size_t j = 0; j < columns; ++j) {
                const toml::node& entry = (*rows[i].as_array())[j];
                if (!entry.is_string()) throw SpecError(at(line_of(entry)), shape);
                M(static_cast<unsigned>(i), static_cast<unsigned>(j)) =
                    parse_with(symbols_, std::string(**entry.as_string()), at(line_of(entry)), context);
            }
        return M;
    }

    // Symmetric (identically, by the zero test), free of inputs and
    // disturbances, and positive definite at sample points (the solve
    // divides by its pivots, which a positive definite M keeps positive).
    void check_mass_matrix(const matrix& M, const Location& where, const std::string& owner) {
        const unsigned k = M.rows();
        for (unsigned i = 0; i < k; ++i)
            for (unsigned j = 0; j < k; ++j) {
                const std::string entry = "M(" + std::to_string(i + 1) + "," + std::to_string(j + 1) + ")";
                for (const Variable& v : model_.inputs)
                    if (M(i, j).has(v.symbol)) throw SpecError(where, owner + ": key `M`: " + entry + " depends on the input `" + v.name + "`");
                for (const Variable& v : model_.disturbances)
                    if (M(i, j).has(v.symbol)) throw SpecError(where, owner + ": key `M`: " + entry + " depends on the disturbance `" + v.name + "`");
                if (j > i && !vanishes(M(i, j) - M(j, i)))
                    throw SpecError(where, owner + ": key `M`: not symmetric: " + entry + " = " + to_text(without_definitions(M(i, j))) +
                                               " but M(" + std::to_string(j + 1) + "," + std::to_string(i + 1) + ") = " +
                                               to_text(without_definitions(M(j, i))));
            }
        // Positive definite at the spec's parameters and states spread over
        // [-3, 3] (the pivots of M = L D L' all positive).
        const lst parameters = model_.parameter_values();
        for (int sample = 0; sample < 8; ++sample) {
            lst point = parameters;
            std::string at_text;
            for (size_t i = 0; i < model_.states.size(); ++i) {
                const double value = 3.0 * std::sin(1.7 * static_cast<double>(sample + 1) + 2.3 * static_cast<double>(i));
                point.append(model_.states[i].symbol == value);
                at_text += (at_text.empty() ? "" : ", ") + model_.states[i].name + " = " + fmt::format("{:.3g}", value);
            }
            Eigen::MatrixXd numeric_M(k, k);
            try {
                for (unsigned i = 0; i < k; ++i)
                    for (unsigned j = 0; j < k; ++j) numeric_M(i, j) = value_at(M(i, j), point);
            } catch (const std::runtime_error& e) {
                throw SpecError(where, owner + ": key `M`: cannot be evaluated at " + at_text + " (" + e.what() + ")");
            }
            Eigen::LDLT<Eigen::MatrixXd> ldlt(numeric_M);
            if (ldlt.info() != Eigen::Success || !ldlt.isPositive() || (ldlt.vectorD().array() <= 0).any())
                throw SpecError(where, owner + ": key `M`: not positive definite at " + at_text +
                                           " with the spec's parameters (a mass matrix is)");
        }
    }

    void read_outputs(const toml::table& root) {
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

    // A TOML number as TOML means it: a float as written, an integer as the
    // nearest double (exact up to 2^53 in magnitude, rounded to a neighbour
    // beyond, as every double is). (toml++'s value<double>() has no value
    // for an integer a double cannot hold exactly.)
    static double number_of(const toml::node& node) {
        if (const auto* integer = node.as_integer()) return static_cast<double>(integer->get());
        return node.as_floating_point()->get();
    }

    static Value to_value(const toml::node& node, const std::string& file) {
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

    void read_controllers(const toml::table& root) {
        const toml::array* array = array_of_tables(root, "controller");
        if (!array) return;
        std::set<std::string> names;
        for (const toml::node& n : *array) {
            const toml::table& t = *n.as_table();
            ControllerRequest c;
            c.where = at(line_of(t));
            c.name = string_key(t, "name", "[[controller]]", line_of(t), true);
            const Location name_where = at(line_of(*t.get("name")));
            const std::string unusable = why_unusable(c.name, NameRole::controller);
            if (!unusable.empty())
                throw SpecError(name_where, "[[controller]] name `" + c.name + "` " + unusable + " (it names the generated header and namespace)");
            if (!names.insert(c.name).second)
                throw SpecError(name_where, "duplicate [[controller]] name `" + c.name + "`");
            c.method = string_key(t, "method", "[[controller]] `" + c.name + "`", line_of(t), true);
            c.method_where = at(line_of(*t.get("method")));
            c.keys.kind = Value::Kind::table;
            c.keys.where = c.where;
            for (auto&& [key, item] : t) {
                if (key.str() == "name" || key.str() == "method") continue;
                Value child = to_value(item, model_.file);
                child.where.line = line_of(key);
                c.keys.entries.emplace_back(std::string(key.str()), child);
            }
            model_.controllers.push_back(c);
        }
    }

    // A divisor that the parameters' values make 0 whatever the state (u/m
    // with m = 0, u/(k - m) with k = m) would give a law and a plant that
    // divide by zero everywhere.
    void check_defined_at_parameters() const {
        if (const auto part = undefined_with(model_, model_.parameter_values()))
            throw SpecError(part->where, part->owner + ": " + describe(*part));
    }

    // rate = f(x) + g(x) u + (disturbance terms); rejects what is not affine in u.
    // An expression affine in the inputs: e = e(u=0, d=0) + sum_j gain_j u_j +
    // (disturbance terms), or a SpecError at `where` naming `owner`.
    struct AffineParts {
        ex drift;               // at u = 0 and d = 0
        std::vector<ex> gains;  // d e / d u_j, at d = 0
    };
    AffineParts affine_parts(const ex& e, const std::string& quantity, const Location& where, const std::string& owner) const {
        // An affine e is a polynomial in each input; one that is not (1/u,
        // log(u), sign(u)) is rejected before u = 0 is substituted, which
        // could divide by zero.
        for (const Variable& u : model_.inputs)
            if (!e.is_polynomial(u.symbol))
                throw SpecError(where, owner + ": not affine in the inputs: " + quantity + " depends on the input `" + u.name +
                                           "` through `" + to_text(non_polynomial_part(e, u.symbol)) +
                                           "`, not as a polynomial (ctrlgen needs rate = f(x) + g(x) u)");
        lst no_input;
        for (const Variable& u : model_.inputs) no_input.append(u.symbol == 0);
        const lst inputs = model_.input_symbols();
        AffineParts parts{at_no_disturbance(e, quantity, where, owner), {}};
        // What e = e|u=0 + sum g_j u_j leaves over; derivative() says
        // d sign(u)/du = 0, so a sign(u) term passes the test on g and only
        // shows up here.
        ex residual = e - e.subs(no_input);
        for (const Variable& u : model_.inputs) {
            const ex gain = simplify(derivative(e, ex_to<symbol>(u.symbol)));
            if (depends_on(gain, inputs))
                throw SpecError(where, owner + ": not affine in the inputs: d(" + quantity + ")/d" + u.name +
                                           " still depends on the inputs (ctrlgen needs rate = f(x) + g(x) u)");
            residual -= gain * u.symbol;
            parts.gains.push_back(at_no_disturbance(gain, "d(" + quantity + ")/d" + u.name, where, owner));
        }
        if (!vanishes(residual))
            throw SpecError(where, owner + ": not affine in the inputs: " + quantity + " - " + quantity + "(u=0) - g u = " +
                                       to_text(simplify(residual)) + " still depends on the inputs (ctrlgen needs rate = f(x) + g(x) u)");
        return parts;
    }

    // The smallest part of e, not polynomial in u, whose operands are.
    static ex non_polynomial_part(const ex& e, const ex& u) {
        for (size_t i = 0; i < e.nops(); ++i)
            if (!e.op(i).is_polynomial(u)) return non_polynomial_part(e.op(i), u);
        return e;
    }

    // e with the inputs and disturbances at zero (f and g are the rate
    // without them), in one substitution; or a SpecError naming the first
    // disturbance e is undefined without (x1/fe, log(fe)). e is affine in
    // the inputs, so they are not the reason.
    ex at_no_disturbance(const ex& e, const std::string& quantity, const Location& where, const std::string& owner) const {
        lst zero;
        for (const Variable& u : model_.inputs) zero.append(u.symbol == 0);
        for (const Variable& d : model_.disturbances) zero.append(d.symbol == 0);
        try {
            return e.subs(zero);
        } catch (const std::exception& error) {
            for (const Variable& d : model_.disturbances) {
                try {
                    (void)e.subs(d.symbol == 0);
                } catch (const std::exception&) {
                    throw SpecError(where, owner + ": " + quantity + " is undefined with the disturbance `" + d.name +
                                               "` at 0 (" + ginac_reason(error) +
                                               "): the drift f and the input matrix g are the rate without disturbances");
                }
            }
            throw SpecError(where, owner + ": " + quantity + " is undefined without inputs and disturbances (" +
                                       ginac_reason(error) + ")");
        }
    }

    void split_affine() {
        const size_t n = model_.states.size(), m = model_.inputs.size();
        model_.f = matrix(static_cast<unsigned>(n), 1);
        model_.g = matrix(static_cast<unsigned>(n), static_cast<unsigned>(m == 0 ? 1 : m));
        if (m == 0) model_.g = matrix(static_cast<unsigned>(n), 0);
        model_.rate = matrix(static_cast<unsigned>(n), 1);
        for (size_t i = 0; i < n; ++i) {
            if (block_of_state(i)) continue;
            const State& s = model_.states[i];
            const AffineParts parts = affine_parts(s.rate, "rate", s.rate_where, "key `rate` of [[state]] `" + s.name + "`");
            model_.rate(static_cast<unsigned>(i), 0) = s.rate;
            model_.f(static_cast<unsigned>(i), 0) = parts.drift;
            for (size_t j = 0; j < m; ++j) model_.g(static_cast<unsigned>(i), static_cast<unsigned>(j)) = parts.gains[j];
        }
        for (MassMatrixBlock& block : model_.mass_matrix_blocks) split_block(block);
    }

    // M d/dt(w) = F(x, u, d) = F0(x) + B(x) u + (disturbance terms): the rates
    // of w are M^-1 F, f's entries M^-1 F0, g's columns M^-1 B_j, each a solve
    // with the one factorisation of M, its results named.
    void split_block(MassMatrixBlock& block) {
        std::vector<std::string> created;
        auto unique = [&](const std::string& wanted) {
            std::string name = wanted;
            while (declared_.count(name) || std::find(created.begin(), created.end(), name) != created.end()) name += "_";
            created.push_back(name);
            return name;
        };
        const size_t k = block.states.size(), m = model_.inputs.size();
        const SymmetricFactors factors(block.M, block.matrix_name.empty() ? "M" : block.matrix_name, unique);
        std::vector<ex> F, F0;
        std::vector<std::vector<ex>> B(m, std::vector<ex>(k));
        for (size_t i = 0; i < k; ++i) {
            const State& s = model_.states[block.states[i]];
            const ex force = block.forces(static_cast<unsigned>(i), 0);
            const AffineParts parts = affine_parts(force, "force", s.rate_where, "key `forces` of the [[mass_matrix]] at " + block.where.str() +
                                                                            ", the force on `" + s.name + "`");
            for (size_t j = 0; j < m; ++j) B[j][i] = parts.gains[j];
            F.push_back(force);
            F0.push_back(parts.drift);
        }
        block.drift_forces = matrix(static_cast<unsigned>(k), 1);
        block.input_matrix = matrix(static_cast<unsigned>(k), static_cast<unsigned>(m));
        for (size_t i = 0; i < k; ++i) {
            block.drift_forces(static_cast<unsigned>(i), 0) = F0[i];
            for (size_t j = 0; j < m; ++j) block.input_matrix(static_cast<unsigned>(i), static_cast<unsigned>(j)) = B[j][i];
        }
        auto names = [&](const std::string& prefix, const std::string& suffix) {
            std::vector<std::string> out;
            for (size_t i : block.states) out.push_back(unique(prefix + model_.states[i].name + suffix));
            return out;
        };
        const std::vector<ex> rate = factors.solve(F, names("rate_", ""));
        const std::vector<ex> drift = factors.solve(F0, names("drift_", ""));
        std::vector<ex> all(rate.begin(), rate.end());
        all.insert(all.end(), drift.begin(), drift.end());
        for (size_t i = 0; i < k; ++i) {
            const unsigned row = static_cast<unsigned>(block.states[i]);
            model_.states[row].rate = rate[i];
            model_.rate(row, 0) = rate[i];
            model_.f(row, 0) = drift[i];
        }
        for (size_t j = 0; j < m; ++j) {
            if (std::all_of(B[j].begin(), B[j].end(), [](const ex& e) { return e.is_zero(); })) continue;
            std::vector<std::string> column_names;
            for (size_t i : block.states) column_names.push_back(unique("g_" + model_.states[i].name + "_" + model_.inputs[j].name));
            const std::vector<ex> column = factors.solve(B[j], column_names);
            for (size_t i = 0; i < k; ++i) model_.g(static_cast<unsigned>(block.states[i]), static_cast<unsigned>(j)) = column[i];
            all.insert(all.end(), column.begin(), column.end());
        }
        // The intermediates, in the order they were made (names are unique).
        std::vector<ex> made = definitions_in(all);
        std::map<std::string, size_t> order;
        for (size_t i = 0; i < created.size(); ++i) order[created[i]] = i;
        std::vector<std::pair<size_t, ex>> ordered;
        for (const ex& d : made) {
            const auto it = order.find(ex_to<definition>(d).name());
            if (it != order.end()) ordered.push_back({it->second, d});
        }
        std::sort(ordered.begin(), ordered.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
        for (const auto& [index, d] : ordered) model_.intermediates.push_back({ex_to<definition>(d).name(), d, block.where});
    }
};

}  // namespace

std::string one_of(const std::vector<std::string>& names) {
    std::string out;
    for (size_t i = 0; i < names.size(); ++i) {
        if (i > 0) out += (i + 1 == names.size()) ? " or " : ", ";
        out += "`" + names[i] + "`";
    }
    return out;
}

Model parse_spec(const std::string& text, const std::string& file) { return SpecReader(text, file).read(); }

Model parse_spec_file(const std::string& path) { return parse_spec(read_spec_text(path), path); }

ex parse_expression(const Model& model, const std::string& text, const Location& where, const std::string& context) {
    symtab table;
    for (const Parameter& p : model.parameters) table[p.name] = p.symbol;
    for (const State& s : model.states) table[s.name] = s.symbol;
    for (const Variable& v : model.inputs) table[v.name] = v.symbol;
    for (const Variable& v : model.disturbances) table[v.name] = v.symbol;
    for (const Definition& d : model.definitions) table[d.name] = d.expr;
    for (const Output& o : model.outputs) table[o.name] = o.expr;
    return parse_over(table, text, where, context);
}

namespace {

// The smallest power or function of e (not looking into definitions, which
// are checked where they are written) that cannot be evaluated with
// `values` substituted, and GiNaC's reason.
std::optional<std::pair<ex, std::string>> smallest_undefined(const ex& e, const lst& values) {
    if (is_exactly_a<definition>(e) || is_a<symbol>(e) || is_a<numeric>(e)) return std::nullopt;
    for (size_t i = 0; i < e.nops(); ++i)
        if (auto found = smallest_undefined(e.op(i), values)) return found;
    if (!is_a<power>(e) && !is_a<function>(e)) return std::nullopt;
    try {
        (void)e.subs(values, subs_options::no_pattern);
    } catch (const std::exception& error) {
        return std::make_pair(e, ginac_reason(error));
    }
    return std::nullopt;
}

}  // namespace

std::optional<UndefinedPart> undefined_with(const Model& model, const lst& values) {
    // Every parameter at its value: a divisor that vanishes then vanishes
    // whatever the state (m = 0, or k - m with k = m).
    const lst& zeros = values;
    if (zeros.nops() == 0) return std::nullopt;
    std::vector<std::tuple<ex, Location, std::string>> sites;
    for (const Definition& d : model.definitions) sites.emplace_back(definition_expression(d), d.where, "definition `" + d.name + "`");
    for (const MatrixDefinition& m : model.matrices)
        for (unsigned i = 0; i < m.value.rows(); ++i)
            for (unsigned j = 0; j < m.value.cols(); ++j) sites.emplace_back(m.value(i, j), m.where, "definition `" + m.name + "`");
    std::vector<bool> in_block(model.states.size(), false);
    for (const MassMatrixBlock& b : model.mass_matrix_blocks) {
        for (size_t i : b.states) in_block[i] = true;
        for (unsigned i = 0; i < b.forces.rows(); ++i)
            sites.emplace_back(b.forces(i, 0), model.states[b.states[i]].rate_where, "key `forces` of the [[mass_matrix]] at " + b.where.str());
        if (b.matrix_name.empty())
            for (unsigned i = 0; i < b.M.rows(); ++i)
                for (unsigned j = 0; j < b.M.cols(); ++j) sites.emplace_back(b.M(i, j), b.where, "key `M` of the [[mass_matrix]]");
    }
    for (size_t i = 0; i < model.states.size(); ++i)
        if (!in_block[i]) sites.emplace_back(model.states[i].rate, model.states[i].rate_where, "key `rate` of [[state]] `" + model.states[i].name + "`");
    for (const Output& o : model.outputs) sites.emplace_back(o.expr, o.expr_where, "key `expr` of [[output]] `" + o.name + "`");
    for (const auto& [e, where, owner] : sites) {
        const auto found = smallest_undefined(e, zeros);
        if (!found) continue;
        UndefinedPart part{where, owner, found->first, found->second, {}};
        // The parameters of the part at 0, which say why; without one, all
        // of the part's (k = m in 1/(k - m)).
        auto named = [&](bool zero_only) {
            for (const ex& relation : zeros)
                if (found->first.has(relation.lhs()) && (!zero_only || relation.rhs().is_zero()))
                    part.zero_parameters.push_back(
                        "`" + to_text(relation.lhs()) + "` = " +
                        (is_a<numeric>(relation.rhs()) ? fmt::format("{}", double_of(ex_to<numeric>(relation.rhs())))
                                                       : to_text(relation.rhs())));
        };
        named(true);
        if (part.zero_parameters.empty()) named(false);
        return part;
    }
    return std::nullopt;
}

std::string describe(const UndefinedPart& part) {
    std::string zero;
    for (const std::string& p : part.zero_parameters) zero += (zero.empty() ? "" : ", ") + p;
    return "`" + to_text(part.part) + "` is undefined (" + part.reason + ") with " +
           (zero.empty() ? std::string("the parameters' values") : (part.zero_parameters.size() == 1 ? "the parameter " : "the parameters ") + zero);
}

GiNaC::ex definition_expression(const Definition& d) {
    return is_exactly_a<definition>(d.expr) ? ex_to<definition>(d.expr).expression() : d.expr;
}

GiNaC::lst Model::state_symbols() const {
    lst l;
    for (const State& s : states) l.append(s.symbol);
    return l;
}
GiNaC::lst Model::input_symbols() const {
    lst l;
    for (const Variable& v : inputs) l.append(v.symbol);
    return l;
}
GiNaC::lst Model::disturbance_symbols() const {
    lst l;
    for (const Variable& v : disturbances) l.append(v.symbol);
    return l;
}
GiNaC::lst Model::parameter_values() const {
    lst l;
    for (const Parameter& p : parameters) l.append(p.symbol == numeric_of(p.value));
    return l;
}
GiNaC::lst Model::exact_parameter_values() const {
    lst l;
    for (const Parameter& p : parameters) l.append(p.symbol == exact_decimal(p.value));
    return l;
}
long Model::state_index(const GiNaC::ex& e) const {
    for (size_t i = 0; i < states.size(); ++i)
        if (e.is_equal(states[i].symbol)) return static_cast<long>(i);
    return -1;
}
const Variable* Model::find(const std::string& n) const {
    for (const Parameter& p : parameters) if (p.name == n) return &p;
    for (const State& s : states) if (s.name == n) return &s;
    for (const Variable& v : inputs) if (v.name == n) return &v;
    for (const Variable& v : disturbances) if (v.name == n) return &v;
    return nullptr;
}
Location Model::location_of(const std::string& n) const {
    const Variable* v = find(n);
    return v ? v->where : Location{file, 0};
}

}  // namespace ctrlgen
