// [[mass_matrix]]: states = [...], M = "NAME" or [[...]], forces = [...]; M is checked
// symmetric and positive definite, since the rates solve with it.
#include "spec/spec_reader.hpp"

#include "symbolic/numeric_form.hpp"
#include "symbolic/zero_test.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/definition.hpp"

#include <Eigen/Dense>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace ctrlgen {

using namespace GiNaC;

namespace spec_reading {

const MassMatrixBlock* SpecReader::block_of_state(size_t i) const {
    for (const MassMatrixBlock& b : model_.mass_matrix_blocks)
        if (std::find(b.states.begin(), b.states.end(), i) != b.states.end()) return &b;
    return nullptr;
}

// [[mass_matrix]]: states = [...], M = "NAME" or [[...]], forces = [...].
void SpecReader::read_mass_matrices(const toml::table& root) {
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
matrix SpecReader::matrix_value(const toml::node& node, const std::string& context) {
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
void SpecReader::check_mass_matrix(const matrix& M, const Location& where, const std::string& owner) {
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

}  // namespace spec_reading

}  // namespace ctrlgen
