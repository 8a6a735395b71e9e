// Input-output linearization by static state feedback (Isidori; eq. (6) of
// Mystkowski et al.): u = A(x)^-1 (v - b(x)), v_i = -sum_k alpha_i^k L_f^k h_i,
// with gains given directly or placed from poles, and a defined behaviour in a
// band around the singular set of A, where the law itself is undefined.
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/zero_test.hpp"
#include "synthesis/extended_law.hpp"
#include "synthesis/linearizing.hpp"
#include "synthesis/methods.hpp"

namespace ctrlgen {

using namespace GiNaC;

namespace {

// Computed torque: when the outputs are the positions q of a mass-matrix
// block M(x) w' = F0(x) + B(x) u (q' = w, one output per block state) and B
// is square and invertible, the linearising law u = A^-1 (v - b) with
// A = M^-1 B, b = M^-1 F0 is u = B^-1 (M v - F0): no inverse of M, and for
// forces tau - n, u = M v + n. Returns that law's inputs, or nothing.
std::optional<std::vector<ex>> computed_torque(const Model& model, const Derivation& d, const matrix& v) {
    if (model.mass_matrix_blocks.size() != 1) return std::nullopt;
    const MassMatrixBlock& block = model.mass_matrix_blocks[0];
    const size_t k = block.states.size();
    if (d.outputs.size() != k || model.inputs.size() != k) return std::nullopt;
    std::vector<long> row_of_output(k, -1);
    for (size_t i = 0; i < k; ++i) {
        const long q = model.state_index(d.outputs[i].lie_f.at(0));
        if (q < 0) return std::nullopt;
        const ex rate = model.rate(static_cast<unsigned>(q), 0);
        for (size_t r = 0; r < k; ++r)
            if (rate.is_equal(model.states[block.states[r]].symbol)) row_of_output[i] = static_cast<long>(r);
        if (row_of_output[i] < 0) return std::nullopt;
        for (size_t j = 0; j < i; ++j)
            if (row_of_output[j] == row_of_output[i]) return std::nullopt;
    }
    // B and F0 as the reader split the forces (k inputs: B is square).
    const matrix& B = block.input_matrix;
    matrix M_v_minus_F0(static_cast<unsigned>(k), 1);
    std::vector<ex> v_block(k);
    for (size_t i = 0; i < k; ++i) v_block[static_cast<size_t>(row_of_output[i])] = v(static_cast<unsigned>(i), 0);
    for (unsigned r = 0; r < k; ++r) {
        ex Mv = 0;
        for (unsigned l = 0; l < k; ++l) Mv += block.M(r, l) * v_block[l];
        M_v_minus_F0(r, 0) = Mv - block.drift_forces(r, 0);
    }
    if (generic_rank(B) < k) return std::nullopt;
    const matrix u = B.inverse().mul(M_v_minus_F0);
    std::vector<ex> out;
    for (unsigned j = 0; j < k; ++j) out.push_back(simplify_nonsmooth(u(j, 0)));
    return out;
}

// The outputs as the guard judges them: at their set point, which is 0 for a
// law that regulates to y = 0 and h at the spec's [operating_point] for one
// that tracks.
HeldOutputs held_outputs(const Model& model, const Derivation& d, bool tracking) {
    std::string names;
    for (const std::string& n : d.output_names) names += (names.empty() ? "" : ", ") + n;
    const std::vector<double> set_point = tracking ? default_set_point(model, d.outputs) : std::vector<double>(d.outputs.size(), 0.0);
    HeldOutputs held{"outputs " + names, d.zero_dynamics};
    if (set_point != d.zero_dynamics.set_point)
        held.zero_dynamics = judge_zero_dynamics(model, d.outputs, d.decoupling, d.normal_form, set_point);
    return held;
}

// The new inputs v_i = -sum_k alpha_i^k (L_f^k h_i - y_d) as named signals, so
// that the law's modes read them by name; their symbols.
matrix new_input_signals(const Derivation& d, const std::vector<std::vector<LawParameter>>& alpha, Law& law) {
    const matrix v_expr = new_inputs(d, alpha, law.references);
    matrix v(v_expr.rows(), 1);
    for (unsigned i = 0; i < v_expr.rows(); ++i) {
        const std::string name = "v_" + d.output_names[i];
        law.signals.push_back({name, realsymbol(name), v_expr(i, 0), "new input: y_" + d.output_names[i] + "^(r) = v in the linearised loop"});
        v(i, 0) = law.signals.back().symbol;
    }
    return v;
}

// The law as computed torque (computed_torque() found it): one mode, and no
// singular set, so a `singular_band` is refused.
void add_computed_torque(const ControllerKeys& keys, const std::vector<ex>& torque, Law& law) {
    if (keys.get("singular_band"))
        keys.fail(*keys.get("singular_band"), "singular_band",
                  "the outputs are the positions of the [[mass_matrix]] block: the law is computed torque "
                  "u = B^-1 (M v - F0), which is defined wherever M is (positive definite), so there is no singular set to surround");
    law.doc = "computed torque u = B^-1 (M(x) v - F0(x)), the input-output linearization of the mass-matrix block";
    law.report.push_back({"The outputs are the positions of the mass-matrix block M(x) w' = F0(x) + B u, so "
                          "u = A^-1 (v - b) with A = M^-1 B, b = M^-1 F0 is computed torque, u = B^-1 (M v - F0) "
                          "(M v + n for forces tau - n): the law multiplies by M and never inverts it, "
                          "and has no singular set.",
                          {}});
    law.modes.push_back({"regular", {}, torque, "u = B^-1 (M v - F0)"});
}

// The modes with a singular band: inside it (|factor| <= epsilon) the
// regularized law or u = -k sign(factor), outside it the regular law.
void add_band_modes(const ControllerKeys& keys, const Band& band, const Mode& regular, Law& law) {
    const Model& model = keys.model();
    const std::string factor = to_text(band.factor);
    const std::string meaning = band_meaning(model, band.factor, band.epsilon);
    LawParameter eps{"epsilon", realsymbol("epsilon"), band.epsilon, "half-width of the singular band " + meaning};
    law.parameters.push_back(eps);
    Mode in_band{"band", {abs(band.factor) <= eps.symbol}, {}, ""};
    if (band.law == "regularized") {
        // The law with the factor held at the band's edge where it divides:
        // continuous there, finite inside, and of the sign the outer loop
        // asks for, so the trajectory crosses the band instead of being held in it.
        for (const ex& u : regular.outputs) {
            const auto held = regularized(u, band.factor, eps.symbol, model.state_symbols());
            if (!held)
                keys.fail(*band.where, "singular_band", "law = \"regularized\": the law " + to_text(u) +
                                                            " divides by " + factor + " in a form the band cannot hold");
            in_band.outputs.push_back(*held);
        }
        in_band.doc = "u = A^-1 (v - b) with |" + factor + "| held at epsilon where it divides";
        law.report.push_back({"Singular band " + meaning + ": the law is evaluated with |" + factor +
                                  "| = epsilon wherever it divides by it, so the input is continuous at the band's edge, "
                                  "bounded inside it and pushes the flux through zero in the direction v asks for.",
                              {}});
    } else {
        if (model.inputs.size() != 1) keys.fail(*band.where, "singular_band.law", "law = \"sign\" is defined for one input only");
        LawParameter k{"k", realsymbol("k"), band.k, "gain of u = -k sign in the singular band"};
        law.parameters.push_back(k);
        in_band.outputs.push_back(-k.symbol * sign(band.factor));
        in_band.doc = "u = -k sign(" + factor + "), eq. (14) of Mystkowski et al.";
        law.report.push_back({"Singular band " + meaning + ": u = -k sign(" + factor +
                                  ") as eq. (14) of Mystkowski et al. proposes. It drives the factor towards zero and "
                                  "holds it there (see docs/paper-errata.md).",
                              {}});
    }
    law.held_outputs.back().band_factor = band.factor;
    law.held_outputs.back().band_epsilon = band.epsilon;
    law.modes.push_back(in_band);
    law.modes.push_back(regular);
}

}  // namespace

Law io_linearization(const Model& model, const ControllerRequest& request, Analyses& analyses) {
    const ControllerKeys keys(model, request,
                              {"outputs", "gains", "poles", "singular_band", "tracking", "zero_dynamics", "dynamic_extension"});
    if (keys.flag("dynamic_extension")) return extended_law(keys, analyses.dynamic_extension(keys.outputs()), &io_linearization);
    const Derivation& d = analyses.derivation(keys.outputs());
    for (size_t i = 0; i < d.outputs.size(); ++i)
        if (!d.outputs[i].relative_degree) keys.fail("output `" + d.output_names[i] + "`: " + d.outputs[i].diagnostic);
    if (d.decoupling.A.rows() != d.decoupling.A.cols()) keys.fail(d.decoupling.diagnostic);
    if (d.decoupling.singular_everywhere) keys.fail(d.decoupling.diagnostic + extension_proposal(analyses, keys.outputs()));

    Law law;
    law.name = request.name;
    law.method = request.method;
    law.doc = "input-output linearization u = A(x)^-1 (v - b(x))";
    for (const State& s : model.states) law.measurements.push_back(s);
    for (const Variable& u : model.inputs) law.plant_inputs.push_back(u.name);

    const auto alpha = gain_parameters(d, read_gains(keys, d, law.report));
    for (const auto& row : alpha) law.parameters.insert(law.parameters.end(), row.begin(), row.end());
    read_tracking(keys, d, law);
    law.accepts_unstable_zero_dynamics = keys.accepts_unstable_zero_dynamics();
    law.held_outputs.push_back(held_outputs(model, d, !law.references.empty()));
    const matrix v = new_input_signals(d, alpha, law);
    if (const auto torque = computed_torque(model, d, v)) {
        add_computed_torque(keys, *torque, law);
        return law;
    }
    Mode regular{"regular", {}, linearizing_inputs(d, v), "u = A^-1 (v - b)"};

    const auto band = read_band(keys, d, {"regularized", "sign"});
    if (!band) {
        if (!d.decoupling.singular_set.empty()) {
            std::string set;
            for (const auto& f : d.decoupling.singular_set) set += (set.empty() ? "" : ", ") + f.description;
            law.report.push_back({"The law is undefined on the singular set (" + set +
                                      "). No `singular_band` is given, so the generated code divides there: add one if the plant can reach it.",
                                  {}});
        }
        law.modes.push_back(regular);
        return law;
    }

    add_band_modes(keys, *band, regular, law);
    return law;
}

}  // namespace ctrlgen
