// The spec reader's internals, shared by spec/parse*.cpp (one file per section of
// the spec: parameters, states and inputs, definitions, mass matrices,
// controllers, and the affine split), not a public interface: parse.hpp is.
#pragma once

#include "spec/model.hpp"

#include <toml++/toml.h>

#include <map>
#include <string>
#include <utility>
#include <vector>

namespace ctrlgen::spec_reading {

inline int line_of(const toml::node& node) { return static_cast<int>(node.source().begin.line); }
inline int line_of(const toml::key& key) { return static_cast<int>(key.source().begin.line); }

// One reading of one spec text: read() declares the names section by section,
// in the order a section may use the ones before it, then splits the rates.
class SpecReader {
public:
    SpecReader(const std::string& text, const std::string& file) { model_.file = file; model_.text = text; }

    Model read();

private:
    Model model_;
    // Every name declared so far and where; also what kind of thing it is.
    std::map<std::string, std::pair<std::string, Location>> declared_;
    GiNaC::symtab symbols_;
    std::vector<const toml::table*> state_tables_;

    Location at(int line) const { return {model_.file, line}; }

    // rate = f(x) + g(x) u + (disturbance terms); rejects what is not affine in u.
    // An expression affine in the inputs: e = e(u=0, d=0) + sum_j gain_j u_j +
    // (disturbance terms), or a SpecError at `where` naming `owner`.
    struct AffineParts {
        GiNaC::ex drift;               // at u = 0 and d = 0
        std::vector<GiNaC::ex> gains;  // d e / d u_j, at d = 0
    };

    // spec/parse.cpp: the driver, and what every section uses (keys, names, numbers)
    void check_text();
    void check_keys(const toml::table& table, const std::string& owner, const std::vector<std::string>& allowed);
    std::string string_key(const toml::table& table, const std::string& key, const std::string& owner,
                           int owner_line, bool required);
    void declare(const std::string& name, const std::string& kind, const Location& where);
    void read_header(const toml::table& root);
    const toml::array* array_of_tables(const toml::table& root, const std::string& key);
    static double number_of(const toml::node& node);
    void check_defined_at_parameters() const;

    // spec/parse_expressions.cpp: expressions of the spec text
    GiNaC::ex parse_with(const GiNaC::symtab& table, const std::string& text, const Location& where, const std::string& context);
    GiNaC::ex expression_key(const toml::table& t, const std::string& key, const std::string& owner);

    // spec/parse_parameters.cpp: [parameters] and [operating_point]
    void read_parameters(const toml::table& root);
    void read_operating_point(const toml::table& root);

    // spec/parse_variables.cpp: [[state]], [[input]], [[disturbance]], their rates, [[output]]
    template <typename Variable_>
    Variable_ read_variable(const toml::table& t, const std::string& kind, const std::vector<std::string>& keys);
    void read_variables(const toml::table& root, const std::string& kind, std::vector<Variable>& out);
    std::pair<double, double> input_range(const toml::node& node, const std::string& input, const std::string& kind = "input");
    void read_state_names(const toml::table& root);
    void read_rates();
    void read_outputs(const toml::table& root);

    // spec/parse_definitions.cpp: [definitions]
    void read_definitions(const toml::table& root);

    // spec/parse_mass_matrices.cpp: [[mass_matrix]] and the matrices it reads
    const MassMatrixBlock* block_of_state(size_t i) const;
    void read_mass_matrices(const toml::table& root);
    GiNaC::matrix matrix_value(const toml::node& node, const std::string& context);
    void check_mass_matrix(const GiNaC::matrix& M, const Location& where, const std::string& owner);

    // spec/parse_controllers.cpp: [[controller]], as untyped values
    static Value to_value(const toml::node& node, const std::string& file);
    void read_controllers(const toml::table& root);
    void read_observers(const toml::table& root);
    void read_requests(const toml::table& root, const std::string& kind, std::vector<ControllerRequest>& out);

    // spec/parse_affine.cpp: the split of the rates into f(x) + g(x) u
    AffineParts affine_parts(const GiNaC::ex& e, const std::string& quantity, const Location& where, const std::string& owner) const;
    static GiNaC::ex non_polynomial_part(const GiNaC::ex& e, const GiNaC::ex& u);
    GiNaC::ex at_no_disturbance(const GiNaC::ex& e, const std::string& quantity, const Location& where, const std::string& owner) const;
    void split_affine();
    void split_block(MassMatrixBlock& block);
};

}  // namespace ctrlgen::spec_reading
