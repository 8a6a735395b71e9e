#include "analysis/observability.hpp"

#include "analysis/decoupling.hpp"
#include "analysis/lie.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/zero_test.hpp"

#include <Eigen/Dense>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace ctrlgen {

using namespace GiNaC;

namespace {

std::vector<ex> gradient_row(const ex& function, const lst& x) {
    const matrix d = gradient(function, x);
    std::vector<ex> row;
    for (unsigned j = 0; j < d.cols(); ++j) row.push_back(d(0, j));
    return row;
}

matrix square_of(const std::vector<ObservabilityRow>& rows, size_t n) {
    matrix M(static_cast<unsigned>(rows.size()), static_cast<unsigned>(n));
    for (unsigned r = 0; r < rows.size(); ++r)
        for (unsigned j = 0; j < n; ++j) M(r, j) = rows[r].gradient[j];
    return M;
}

std::string joined(const std::vector<std::string>& parts, const std::string& separator) {
    std::string s;
    for (const std::string& p : parts) s += (s.empty() ? "" : separator) + p;
    return s;
}

std::string row_name(int order, const std::string& output) {
    if (order == 0) return output;
    if (order == 1) return "L_f " + output;
    return fmt::format("L_f^{} {}", order, output);
}

// The rank of the rows of order <= `order` stays when the gradient of `gain`
// joins them: the gain is a function of those coordinates (almost everywhere).
bool function_of_rows_up_to(const std::vector<ObservabilityRow>& rows, int order, const ex& gain, const lst& x) {
    std::vector<std::vector<ex>> below;
    for (const ObservabilityRow& r : rows)
        if (r.order <= order) below.push_back(r.gradient);
    const size_t rank = below.size();
    below.push_back(gradient_row(gain, x));
    return generic_rank(below, x.nops()) == rank;
}

// The input terms of the normal form, row by row, and what they say.
void input_dependence(ObservabilityNormalForm& nf, const std::vector<ObservabilityRow>& rows, const Model& model) {
    const lst x = model.state_symbols();
    const size_t m = model.inputs.size();
    nf.input_gains = matrix(static_cast<unsigned>(rows.size()), static_cast<unsigned>(m));
    std::vector<std::string> early, not_triangular;
    for (unsigned r = 0; r < rows.size(); ++r) {
        bool enters = false, triangular = true;
        for (unsigned j = 0; j < m; ++j) {
            const ex gain = simplify_nonsmooth(lie_derivative(rows[r].function, column(model.g, j), x));
            nf.input_gains(r, j) = gain;
            if (vanishes(gain)) {
                nf.input_gains(r, j) = 0;
                continue;
            }
            enters = true;
            triangular = triangular && function_of_rows_up_to(rows, rows[r].order, gain, x);
        }
        nf.triangular.push_back(triangular);
        const bool last = r + 1 == rows.size() || rows[r + 1].output != rows[r].output;
        if (enters && !last) early.push_back(nf.coordinate_names[r]);
        if (!triangular) not_triangular.push_back(nf.coordinate_names[r]);
    }
    nf.inputs_in_last_rows_only = early.empty();
    if (early.empty())
        nf.input_dependence = "the inputs enter only the last row of each chain (z' = A z + B phi(x, u)): the observer "
                              "canonical form, observable for every input";
    else if (not_triangular.empty())
        nf.input_dependence = "the inputs enter above the last row (the rates of " + joined(early, ", ") +
                              "), triangularly: each row's input gain is a function of the coordinates up to its own "
                              "order, so the plant is observable for every input (uniformly observable)";
    else
        nf.input_dependence = "the inputs enter above the last row (the rates of " + joined(early, ", ") +
                              ") and not triangularly (the input gains of " + joined(not_triangular, ", ") +
                              " depend on later coordinates): the plant is observable only for some inputs, and a "
                              "high-gain observer's convergence is not guaranteed for every input";
}

ObservabilityNormalForm drift_normal_form(const Model& model, const std::vector<ex>& h, const std::vector<std::string>& names,
                                          size_t codistribution_rank) {
    ObservabilityNormalForm nf;
    const lst x = model.state_symbols();
    const size_t n = x.nops();
    const ObservabilityChains chains = observability_chains(h, model.f, x, x, model.parameter_values());
    if (chains.rank < n) {
        nf.diagnostic = codistribution_rank == n
                            ? fmt::format("the drift's chains h, L_f h, ... have rank {} < n = {}, while the "
                                          "codistribution along f + g u has rank n: the plant is observable only with "
                                          "input (for some inputs), and has no observability normal form",
                                          chains.rank, n)
                            : fmt::format("not observable from these outputs (rank {} < n = {}): no observability normal form",
                                          codistribution_rank, n);
        return nf;
    }
    nf.available = true;
    nf.indices = chains.indices;
    for (const ObservabilityRow& r : chains.rows) {
        nf.coordinates.push_back(r.function);
        nf.coordinate_names.push_back(row_name(r.order, names[r.output]));
    }
    nf.jacobian = square_of(chains.rows, n);
    nf.determinant = chains.determinant;
    nf.singular_set = chains.drops.factors;
    nf.dropped = chains.drops.dropped;
    for (size_t i = 0; i < h.size(); ++i) {
        // A measurement that adds no row (index 0) has no chain, and no phi.
        const auto last = std::find_if(chains.rows.rbegin(), chains.rows.rend(), [&](const ObservabilityRow& r) { return r.output == i; });
        nf.last_rows.push_back(last == chains.rows.rend() ? ex(0) : lie_derivative(last->function, model.f, x));
    }
    input_dependence(nf, chains.rows, model);
    return nf;
}

std::vector<std::string> summary_of(const Observability& o) {
    std::vector<std::string> s;
    std::vector<std::string> indices;
    for (size_t i = 0; i < o.names.size(); ++i) indices.push_back(fmt::format("{}: {}", o.names[i], o.codistribution.indices[i]));
    s.push_back(fmt::format("the observability codistribution of {} (the Lie derivatives along f + g u, the inputs as "
                            "symbols held constant) has generic rank {} of {}; observability indices {}",
                            joined(o.names, ", "), o.codistribution.rank, o.states, joined(indices, ", ")));
    std::vector<std::string> where;
    for (const SingularFactor& f : o.codistribution.drops.factors) where.push_back(f.description);
    if (!o.full_rank)
        s.push_back("the state is not observable from these outputs: " + std::to_string(o.states - o.codistribution.rank) +
                    " direction(s) of the state never reach the measurements");
    else if (o.drops_everywhere)
        s.push_back("its determinant has a factor without states that is 0 at the spec's parameters: the rank drops for every x there");
    else if (where.empty())
        s.push_back("it has full rank everywhere (no factor of its determinant can vanish)");
    else
        s.push_back("it drops rank where " + joined(where, " or ") +
                    ": the state is only weakly observable near there, where an observer must lean on the model and the known inputs");
    if (o.normal_form.available) {
        std::string z;
        for (const std::string& name : o.normal_form.coordinate_names) z += (z.empty() ? "" : ", ") + name;
        std::vector<std::string> singular;
        for (const SingularFactor& f : o.normal_form.singular_set) singular.push_back(f.description);
        s.push_back("observability normal form z = (" + z + ")" +
                    (singular.empty() ? ", dPhi/dx invertible everywhere" : ", dPhi/dx singular where " + joined(singular, " or ")) +
                    "; " + o.normal_form.input_dependence);
    } else {
        s.push_back(o.normal_form.diagnostic);
    }
    return s;
}

}  // namespace

ObservabilityChains observability_chains(const std::vector<ex>& h, const matrix& field, const lst& x, const lst& set_variables,
                                         const lst& parameter_values) {
    const size_t n = x.nops(), p = h.size();
    std::vector<ex> current = h;
    std::vector<bool> active(p, true);
    std::vector<std::vector<ObservabilityRow>> per_output(p);
    std::vector<std::vector<ex>> kept;  // in the order tried, for the rank tests
    for (int k = 0; k < static_cast<int>(n) && kept.size() < n; ++k)
        for (size_t i = 0; i < p && kept.size() < n; ++i) {
            if (!active[i]) continue;
            if (k > 0) current[i] = lie_derivative(current[i], field, x);
            std::vector<ex> row = gradient_row(current[i], x);
            kept.push_back(row);
            if (generic_rank(kept, n) < kept.size()) {
                kept.pop_back();
                active[i] = false;
                continue;
            }
            per_output[i].push_back({i, k, current[i], std::move(row)});
        }
    ObservabilityChains chains;
    for (std::vector<ObservabilityRow>& rows : per_output) {
        chains.indices.push_back(static_cast<int>(rows.size()));
        for (ObservabilityRow& r : rows) chains.rows.push_back(std::move(r));
    }
    chains.rank = chains.rows.size();
    if (chains.rank == n && n > 0) {
        chains.determinant = simplify_nonsmooth(cofactor_determinant(square_of(chains.rows, n)));
        chains.drops = zero_set(chains.determinant, set_variables, parameter_values);
    }
    return chains;
}

Observability observability(const Model& model, const std::vector<size_t>& measured) {
    Observability o;
    o.measured = measured;
    o.states = model.states.size();
    std::vector<ex> h;
    for (size_t i : measured) {
        o.names.push_back(model.outputs[i].name);
        h.push_back(model.outputs[i].expr);
    }
    const lst x = model.state_symbols(), u = model.input_symbols();
    matrix full = model.f;
    for (unsigned r = 0; r < full.rows(); ++r) {
        for (unsigned j = 0; j < u.nops(); ++j) full(r, 0) += model.g(r, j) * u.op(j);
        full(r, 0) = simplify_nonsmooth(full(r, 0));
    }
    lst set_variables = x;
    for (const ex& input : u) set_variables.append(input);
    o.codistribution = observability_chains(h, full, x, set_variables, model.parameter_values());
    o.full_rank = o.codistribution.rank == o.states;
    o.drops_everywhere = o.full_rank && !o.codistribution.drops.vanishing_constants.empty();
    o.normal_form = drift_normal_form(model, h, o.names, o.codistribution.rank);
    o.summary = summary_of(o);
    return o;
}

std::optional<std::vector<size_t>> measured_outputs(const Model& model, const ControllerRequest& observer) {
    const Value* v = observer.keys.find("measurements");
    if (!v || v->kind != Value::Kind::array || v->items.empty()) return std::nullopt;
    std::vector<size_t> measured;
    for (const Value& item : v->items) {
        if (item.kind != Value::Kind::string) return std::nullopt;
        const auto y = std::find_if(model.outputs.begin(), model.outputs.end(), [&](const Output& out) { return out.name == item.string; });
        if (y == model.outputs.end()) return std::nullopt;
        const size_t index = static_cast<size_t>(y - model.outputs.begin());
        if (std::find(measured.begin(), measured.end(), index) != measured.end()) return std::nullopt;
        measured.push_back(index);
    }
    return measured;
}

ObservabilityAtPoint observability_at(const Model& model, const Observability& o, const lst& point) {
    ObservabilityAtPoint at;
    const size_t n = o.states, rows = o.codistribution.rows.size();
    std::vector<std::vector<ex>> exact(rows, std::vector<ex>(n));
    Eigen::MatrixXd scaled(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(n));
    try {
        for (size_t r = 0; r < rows; ++r)
            for (size_t j = 0; j < n; ++j) {
                exact[r][j] = o.codistribution.rows[r].gradient[j].subs(point);
                const auto& range = model.states[j].range;
                const double scale = range ? (range->second - range->first) / 2 : 1.0;
                scaled(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(j)) = to_double(exact[r][j], point) * scale;
            }
    } catch (const std::exception&) {  // a pole, or a value that is not real
        at.defined = false;
        return at;
    }
    if (!scaled.allFinite()) {
        at.defined = false;
        return at;
    }
    at.rank = rows == 0 ? 0 : generic_rank(exact, n);
    for (Eigen::Index r = 0; r < scaled.rows(); ++r)
        if (scaled.row(r).norm() > 0) scaled.row(r) /= scaled.row(r).norm();
    if (rows == 0) return at;
    const Eigen::VectorXd sigma = Eigen::JacobiSVD<Eigen::MatrixXd>(scaled).singularValues();
    at.largest_singular_value = sigma(0);
    // The smallest of n: 0 when there are fewer rows than states.
    at.smallest_singular_value = rows < n ? 0.0 : sigma(sigma.size() - 1);
    return at;
}

}  // namespace ctrlgen
