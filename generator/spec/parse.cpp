// spec: TOML text -> Model. The driver of the reading (SpecReader::read(), section by
// section; the sections are spec/parse_*.cpp), the checks every section uses, and the
// public functions of parse.hpp over a read Model.
#include "spec/parse.hpp"

#include "spec/names.hpp"
#include "spec/spec_file.hpp"
#include "spec/spec_reader.hpp"

#include "symbolic/calculus.hpp"
#include "symbolic/definition.hpp"
#include "symbolic/functions.hpp"
#include "symbolic/numeric_form.hpp"
#include "symbolic/zero_test.hpp"
#include "symbolic/canonical.hpp"

#include <toml++/toml.h>
#include <fmt/format.h>

#include <algorithm>
#include <map>

namespace ctrlgen {

using namespace GiNaC;

namespace {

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

// The role of a name the reader declares as `kind`.
NameRole role_of(const std::string& kind) {
    static const std::map<std::string, NameRole> roles = {
        {"parameter", NameRole::parameter}, {"state", NameRole::state},   {"input", NameRole::input},
        {"disturbance", NameRole::disturbance}, {"output", NameRole::output}, {"definition", NameRole::definition}};
    return roles.at(kind);
}

}  // namespace

namespace spec_reading {

Model SpecReader::read() {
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
                "mass_matrix", "output", "controller", "observer", "operating_point"});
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
    read_observers(root);
    read_operating_point(root);
    split_affine();
    check_defined_at_parameters();
    return std::move(model_);
}

void SpecReader::check_text() {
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

void SpecReader::check_keys(const toml::table& table, const std::string& owner, const std::vector<std::string>& allowed) {
    for (auto&& [key, node] : table) {
        bool ok = false;
        for (const auto& a : allowed) ok = ok || key.str() == a;
        if (!ok)
            throw SpecError(at(line_of(key)), "unknown key `" + std::string(key.str()) + "` in " + owner +
                                                  " (expected " + one_of(allowed) + ")");
    }
}

std::string SpecReader::string_key(const toml::table& table, const std::string& key, const std::string& owner,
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

void SpecReader::declare(const std::string& name, const std::string& kind, const Location& where) {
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

void SpecReader::read_header(const toml::table& root) {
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

const toml::array* SpecReader::array_of_tables(const toml::table& root, const std::string& key) {
    const toml::node* node = root.get(key);
    if (!node) return nullptr;
    if (!node->is_array_of_tables())
        throw SpecError(at(line_of(*node)), "`" + key + "` must be an array of tables: write [[" + key + "]]");
    return node->as_array();
}

// A TOML number as TOML means it: a float as written, an integer as the
// nearest double (exact up to 2^53 in magnitude, rounded to a neighbour
// beyond, as every double is). (toml++'s value<double>() has no value
// for an integer a double cannot hold exactly.)
double SpecReader::number_of(const toml::node& node) {
    if (const auto* integer = node.as_integer()) return static_cast<double>(integer->get());
    return node.as_floating_point()->get();
}

// A divisor that the parameters' values make 0 whatever the state (u/m
// with m = 0, u/(k - m) with k = m) would give a law and a plant that
// divide by zero everywhere.
void SpecReader::check_defined_at_parameters() const {
    if (const auto part = undefined_with(model_, model_.parameter_values()))
        throw SpecError(part->where, part->owner + ": " + describe(*part));
}

}  // namespace spec_reading

std::string one_of(const std::vector<std::string>& names) {
    std::string out;
    for (size_t i = 0; i < names.size(); ++i) {
        if (i > 0) out += (i + 1 == names.size()) ? " or " : ", ";
        out += "`" + names[i] + "`";
    }
    return out;
}

Model parse_spec(const std::string& text, const std::string& file) { return spec_reading::SpecReader(text, file).read(); }

Model parse_spec_file(const std::string& path) { return parse_spec(read_spec_text(path), path); }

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
