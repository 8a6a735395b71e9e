// Observability of the state from a choice of measured outputs: the
// observability codistribution dh, dL_F h, ..., its rank generically and at a
// point, the set where it drops, and the observability normal form
// z = Phi(x) where it exists (what a high-gain observer is derived in).
//
// Along which field. The codistribution differentiates along the full rate
// F = f + g u with the inputs as symbols held constant (their derivatives are
// not part of it): what the applied, known inputs let an observer see. The
// normal form differentiates along the drift f alone, z = (h, L_f h, ...,
// L_f^(k-1) h) per output, and states where the inputs enter it. A plant whose
// codistribution has full rank but whose drift chains do not is observable
// only with (some) input: there is no normal form for it.
//
// Which rows. Per order k = 0, 1, ..., n - 1 and per output in the
// measurements' order, d L^k h_i is kept when it raises the generic rank
// (symbolic/zero_test.hpp), and an output's chain stops at its first row that
// does not: the observability indices k_i, the rows per output. Where the
// kept rows are n they are a square matrix, whose determinant's factors
// (symbolic/factor_set.hpp zero_set(), as the decoupling matrix's singular
// set is found) are where the rank drops.
#pragma once

#include "spec/model.hpp"
#include "symbolic/factor_set.hpp"

#include <ginac/ginac.h>

#include <optional>
#include <string>
#include <vector>

namespace ctrlgen {

// One row of a codistribution: d of `function` = L^order h of a measured output.
struct ObservabilityRow {
    size_t output = 0;                // index into Observability::measured
    int order = 0;
    GiNaC::ex function;               // L^order h
    std::vector<GiNaC::ex> gradient;  // d function / d x, one entry per state
};

// The rows kept along one vector field, grouped by output (the measurements'
// order), each output's rows by order.
struct ObservabilityChains {
    std::vector<ObservabilityRow> rows;
    std::vector<int> indices;   // rows per output: the observability indices
    size_t rank = 0;            // generic rank = rows.size()
    // Where rank == n: the determinant of the rows as a square matrix
    // (cofactor expansion) and where it vanishes or is undefined, with the
    // states and the inputs as the set's variables.
    GiNaC::ex determinant = 0;
    FactorSet drops;
};

// The rows along `field` (n x 1) of the functions `h`, as described above.
// `set_variables`: the symbols the drop set is in (the states, and the inputs
// for a field that holds them); `parameter_values` for the proofs that a
// factor never vanishes.
ObservabilityChains observability_chains(const std::vector<GiNaC::ex>& h, const GiNaC::matrix& field, const GiNaC::lst& x,
                                         const GiNaC::lst& set_variables, const GiNaC::lst& parameter_values);

// z = Phi(x) (the drift chains), z' = A z + B phi(x) + (input terms): A the
// chains' shift, phi_i = L_f^(k_i) h_i the last row of chain i, and row r's
// input term L_g Phi_r u.
struct ObservabilityNormalForm {
    bool available = false;
    std::string diagnostic;                 // why not, where not available
    std::vector<int> indices;               // chain lengths, per output
    std::vector<GiNaC::ex> coordinates;     // Phi(x), n entries, chains in order
    std::vector<std::string> coordinate_names;  // "L_f^2 y" for the report and analyze
    GiNaC::matrix jacobian;                 // dPhi/dx (n x n)
    GiNaC::ex determinant;                  // det dPhi/dx
    std::vector<SingularFactor> singular_set;
    std::vector<DroppedFactor> dropped;
    std::vector<GiNaC::ex> last_rows;       // phi_i(x), per output (0 for one without rows, index 0)
    GiNaC::matrix input_gains;              // n x m: L_{g_j} Phi_r
    // Per row: its input gain is a function of the coordinates of order <= its
    // own (the triangular form under which the high-gain observer converges
    // for every input); rows without input are triangular.
    std::vector<bool> triangular;
    bool inputs_in_last_rows_only = true;   // input gains 0 above each chain's last row
    std::string input_dependence;           // the above in words
};

struct Observability {
    std::vector<size_t> measured;           // indices into Model::outputs
    std::vector<std::string> names;         // their names
    size_t states = 0;
    ObservabilityChains codistribution;     // along f + g u, u symbols
    bool full_rank = false;                 // generic rank n
    // The codistribution's determinant is 0 for every x at the spec's
    // parameters (a factor without states or inputs that is 0 there).
    bool drops_everywhere = false;
    ObservabilityNormalForm normal_form;    // along f
    std::vector<std::string> summary;       // sentences for analyze and derivation.md
};

// The analysis of `measured` (indices into model.outputs, in the order given).
// Throws ExpressionTooLarge (analysis/lie.hpp) for a derivative too large.
Observability observability(const Model& model, const std::vector<size_t>& measured);

// The outputs an [[observer]] table's `measurements` names, or nothing where
// the key is absent or names something that is not an output (the observer's
// synthesis reports that at its line).
std::optional<std::vector<size_t>> measured_outputs(const Model& model, const ControllerRequest& observer);

// The codistribution at a point (`symbol == value` for every state, input and
// parameter: Point::substitution): its rank there (exact values, 60 digits),
// and the singular values of its rows scaled per state, each column by half
// the width of its state's `range` (1 for a state without one) and then each
// row to unit length, so that they are dimensionless and at most sqrt(rows):
// the smallest is how little the measured chain moves for a unit move across
// the region in the worst direction (0 where the rank drops).
struct ObservabilityAtPoint {
    bool defined = true;                    // every entry has a value there
    size_t rank = 0;
    double smallest_singular_value = 0;
    double largest_singular_value = 0;
};
ObservabilityAtPoint observability_at(const Model& model, const Observability& o, const GiNaC::lst& point);

}  // namespace ctrlgen
