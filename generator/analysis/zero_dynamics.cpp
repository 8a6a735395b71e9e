#include "analysis/zero_dynamics.hpp"

#include "analysis/controllability.hpp"
#include "analysis/lie.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/numeric_form.hpp"

#include <Eigen/Dense>
#include <fmt/format.h>

#include <cmath>
#include <optional>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// Expressions of the model's symbols (and any extra symbols given values)
// evaluated at one point: x*, u*, d = 0, the spec's parameter values.
class AtPoint {
public:
    AtPoint(const Model& model, const Equilibrium& e, const std::vector<std::pair<ex, double>>& extra = {}) {
        for (size_t i = 0; i < model.states.size(); ++i) add(model.states[i].symbol, e.x[i]);
        for (size_t j = 0; j < model.inputs.size(); ++j) add(model.inputs[j].symbol, e.u[j]);
        for (const Variable& d : model.disturbances) add(d.symbol, 0);
        for (const Parameter& p : model.parameters) add(p.symbol, p.value);
        for (const auto& [symbol, value] : extra) add(symbol, value);
    }
    // Values of the expressions; nothing where one is not finite.
    std::optional<std::vector<double>> values(const std::vector<ex>& expressions) const {
        try {
            const NumericForm form(expressions, variables_);
            std::vector<double> v = form.evaluate(point_);
            for (double d : v)
                if (!std::isfinite(d)) return std::nullopt;
            return v;
        } catch (const std::exception&) {
            return std::nullopt;
        }
    }
    // |value| below 1e-8 of the size of its terms (its rounding bound scaled
    // back to the terms' magnitude): zero at this point, as far as a point
    // known to rounding can tell. Not finite: treated as zero (undefined there).
    bool vanishes_here(const ex& e) const {
        try {
            const NumericForm form({e}, variables_);
            const NumericForm::Bounded b = form.evaluate_bounded(point_)[0];
            if (!std::isfinite(b.value) || !std::isfinite(b.error)) return true;
            const double terms = b.error / 0x1p-53;
            return std::fabs(b.value) <= 1e-8 * terms;
        } catch (const std::exception&) {
            return true;
        }
    }

private:
    void add(const ex& symbol, double value) {
        variables_.push_back(symbol);
        point_.push_back(value);
    }
    std::vector<ex> variables_;
    std::vector<double> point_;
};

struct EigenStructure {
    std::complex<double> value;
    int algebraic = 0;
    int geometric = 0;
};

std::vector<EigenStructure> eigen_structure(const Eigen::MatrixXd& J) {
    std::vector<EigenStructure> out;
    if (J.rows() == 0) return out;
    Eigen::EigenSolver<Eigen::MatrixXd> solver(J, false);
    const double scale = 1.0 + J.cwiseAbs().maxCoeff();
    for (Eigen::Index i = 0; i < J.rows(); ++i) {
        const std::complex<double> l = solver.eigenvalues()(i);
        bool found = false;
        for (EigenStructure& e : out)
            if (std::abs(e.value - l) < 1e-6 * scale) ++e.algebraic, found = true;
        if (!found) out.push_back({l, 1, 0});
    }
    for (EigenStructure& e : out) {
        const Eigen::MatrixXcd shifted =
            J.cast<std::complex<double>>() - e.value * Eigen::MatrixXcd::Identity(J.rows(), J.cols());
        Eigen::FullPivLU<Eigen::MatrixXcd> lu(shifted);
        lu.setThreshold(1e-8);
        e.geometric = static_cast<int>(J.rows() - lu.rank());
    }
    // Deterministic order: by real part (largest first), then imaginary part.
    std::sort(out.begin(), out.end(), [](const EigenStructure& a, const EigenStructure& b) {
        return a.value.real() != b.value.real() ? a.value.real() > b.value.real() : a.value.imag() > b.value.imag();
    });
    return out;
}

std::string complex_text(std::complex<double> c, double scale) {
    const double re = std::fabs(c.real()) < 1e-9 * scale ? 0.0 : c.real();
    const double im = std::fabs(c.imag()) < 1e-9 * scale ? 0.0 : c.imag();
    if (im == 0) return stable_text(re);
    const std::string imaginary = stable_text(im);
    return stable_text(re) + (imaginary[0] == '-' ? "" : "+") + imaginary + "i";
}

Eigen::MatrixXd as_matrix(const std::vector<double>& v, size_t rows, size_t cols, size_t offset = 0) {
    Eigen::MatrixXd M(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
    for (size_t i = 0; i < rows; ++i)
        for (size_t j = 0; j < cols; ++j) M(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = v[offset + i * cols + j];
    return M;
}

// d rate/dx (n x n) then g (n x m), row by row: the linearisation's A and B.
std::vector<ex> rate_jacobian_and_g(const Model& model) {
    const size_t n = model.states.size(), m = model.inputs.size();
    const matrix Jrate = jacobian(model.rate, model.state_symbols());
    std::vector<ex> e;
    for (unsigned i = 0; i < n; ++i)
        for (unsigned j = 0; j < n; ++j) e.push_back(Jrate(i, j));
    for (unsigned i = 0; i < n; ++i)
        for (unsigned j = 0; j < m; ++j) e.push_back(model.g(i, j));
    return e;
}

// The closed loop under u = A^-1 (v - b), v = 0, linearised at x* and
// restricted to the tangent space of the zero-output manifold
// {h = y*, L_f^k h = 0}: J_cl = d rate/dx + g du/dx, du/dx = -A^-1 d(b + A u*)/dx.
std::optional<Eigen::MatrixXd> numeric_zero_dynamics(const Model& model, const std::vector<OutputDegree>& outputs,
                                                     const AtPoint& at, std::string& why) {
    const size_t n = model.states.size(), m = model.inputs.size(), p = outputs.size();
    const lst x = model.state_symbols();
    std::vector<ex> e = rate_jacobian_and_g(model);
    for (const OutputDegree& o : outputs) {
        ex w = o.lie_f.back();
        for (size_t j = 0; j < m; ++j) w += o.lg_lf[j] * model.inputs[j].symbol;
        const matrix dw = gradient(w, x);
        for (unsigned j = 0; j < n; ++j) e.push_back(dw(0, j));
    }
    for (const OutputDegree& o : outputs)
        for (size_t j = 0; j < m; ++j) e.push_back(o.lg_lf[j]);
    size_t rho = 0;
    for (const OutputDegree& o : outputs)
        for (int k = 0; k < *o.relative_degree; ++k, ++rho) {
            const matrix dxi = gradient(o.lie_f[static_cast<size_t>(k)], x);
            for (unsigned j = 0; j < n; ++j) e.push_back(dxi(0, j));
        }
    const auto v = at.values(e);
    if (!v) {
        why = "a derivative of the closed loop is not finite at the equilibrium (it is on the boundary of the model's domain)";
        return std::nullopt;
    }
    size_t offset = 0;
    const Eigen::MatrixXd rate_x = as_matrix(*v, n, n, offset);
    const Eigen::MatrixXd g = as_matrix(*v, n, m, offset += n * n);
    const Eigen::MatrixXd dW = as_matrix(*v, p, n, offset += n * m);
    const Eigen::MatrixXd A = as_matrix(*v, p, m, offset += p * n);
    const Eigen::MatrixXd dXi = as_matrix(*v, rho, n, offset += p * m);
    const Eigen::MatrixXd closed = rate_x - g * A.fullPivLu().solve(dW);
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(dXi, Eigen::ComputeFullV);
    svd.setThreshold(1e-10);
    if (static_cast<size_t>(svd.rank()) != rho) {
        why = "the outputs' derivatives are not independent at the equilibrium (no normal form there)";
        return std::nullopt;
    }
    const Eigen::MatrixXd V = svd.matrixV().rightCols(static_cast<Eigen::Index>(n - rho));
    return Eigen::MatrixXd(V.transpose() * closed * V);
}

// d(eta')/d(eta) of the normal form's internal dynamics at z = z(x*) (xi =
// (y*, 0, ...) there: x* is an equilibrium) and v = 0.
std::optional<Eigen::MatrixXd> symbolic_zero_dynamics(const NormalForm& nf, const Model& model, const Equilibrium& eq) {
    if (!nf.available || nf.internal.empty() || nf.inverse.nops() == 0) return std::nullopt;
    const auto z_values = AtPoint(model, eq).values(nf.coordinates);
    if (!z_values) return std::nullopt;
    std::vector<std::pair<ex, double>> extra;
    for (size_t i = 0; i < nf.coordinates.size(); ++i) extra.push_back({nf.z.op(i), (*z_values)[i]});
    for (const ex& vj : nf.v) extra.push_back({vj, 0.0});
    const size_t q = nf.internal.size();
    std::vector<ex> entries;
    for (size_t r = 0; r < q; ++r)
        for (size_t c = 0; c < q; ++c)
            entries.push_back(derivative(nf.internal[r], ex_to<symbol>(nf.z.op(nf.linear_part + c))));
    const auto v = AtPoint(model, eq, extra).values(entries);
    if (!v) return std::nullopt;
    return as_matrix(*v, q, q);
}

void give_verdict(ZeroDynamicsVerdict& out, const Eigen::MatrixXd& Z, const std::string& where) {
    bool unstable = false, marginal = false;
    std::string structure;
    const double scale = 1.0 + Z.cwiseAbs().maxCoeff();
    for (const EigenStructure& e : eigen_structure(Z)) {
        // 12 digits: their last bits follow the order of the terms (GiNaC's), the verdict must not.
        const std::complex<double> value(round_to_digits(e.value.real(), 12), round_to_digits(e.value.imag(), 12));
        for (int k = 0; k < e.algebraic; ++k) out.eigenvalues.push_back(value);
        const double re = e.value.real();
        if (re > 1e-9 * scale) unstable = true;
        else if (std::fabs(re) <= 1e-9 * scale) {
            if (e.geometric < e.algebraic) {
                unstable = true;
                structure += fmt::format("; the eigenvalue {} has algebraic multiplicity {} but only {} eigenvector{}",
                                         complex_text(e.value, scale), e.algebraic, e.geometric, e.geometric == 1 ? "" : "s");
                if (std::abs(e.value) < 1e-9 * scale && e.geometric == 1)
                    structure += fmt::format(" (a chain of {} integrators{})", e.algebraic, e.algebraic == 2 ? ", a double integrator" : "");
            } else {
                marginal = true;
            }
        }
    }
    const std::string eig = eigenvalues_text(out.eigenvalues);
    if (unstable) {
        out.kind = ZeroDynamicsKind::unstable;
        out.verdict = "UNSTABLE zero dynamics (non-minimum phase): linearised " + where + " the eigenvalues are " + eig + structure +
                      ". Holding these outputs at their set point lets the internal states drift: i/o linearization of these "
                      "outputs does not stabilise the plant";
    } else if (marginal) {
        out.kind = ZeroDynamicsKind::marginal;
        out.verdict = "marginal zero dynamics: linearised " + where + " the eigenvalues are " + eig +
                      ", simple ones on the imaginary axis: the linearisation does not decide their stability";
    } else {
        out.kind = ZeroDynamicsKind::stable;
        out.verdict = "locally exponentially stable zero dynamics (minimum phase): linearised " + where +
                      " the eigenvalues are " + eig;
    }
}

}  // namespace

const char* zero_dynamics_word(ZeroDynamicsKind kind) {
    switch (kind) {
        case ZeroDynamicsKind::none: return "none";
        case ZeroDynamicsKind::stable: return "stable";
        case ZeroDynamicsKind::unstable: return "unstable";
        case ZeroDynamicsKind::marginal: return "marginal";
        case ZeroDynamicsKind::undecided: return "undecided";
    }
    return "undecided";
}

std::string eigenvalues_text(const std::vector<std::complex<double>>& values) {
    double scale = 1;
    for (const auto& v : values) scale = std::max(scale, std::abs(v));
    std::string s;
    for (size_t i = 0; i < values.size(); ++i) s += (i ? ", " : "") + complex_text(values[i], scale);
    return s;
}

std::vector<double> default_set_point(const Model& model, const std::vector<OutputDegree>& outputs) {
    std::vector<double> y(outputs.size(), 0.0);
    if (!model.operating_point.given()) return y;
    Equilibrium hint;
    hint.x.assign(model.states.size(), 0.0);
    hint.u.assign(model.inputs.size(), 0.0);
    std::vector<bool> given(model.states.size(), false);
    for (const auto& [i, v] : model.operating_point.states) hint.x[i] = v, given[i] = true;
    for (const auto& [j, v] : model.operating_point.inputs) hint.u[j] = v;
    const AtPoint at(model, hint);
    for (size_t k = 0; k < outputs.size(); ++k) {
        // Only an output whose every state the table gives has a set point there.
        bool all_given = true;
        for (size_t i = 0; i < model.states.size(); ++i) all_given = all_given && (given[i] || !outputs[k].h.has(model.states[i].symbol));
        if (!all_given) continue;
        if (const auto value = at.values({outputs[k].h})) y[k] = (*value)[0];
    }
    return y;
}

}  // namespace ctrlgen

namespace ctrlgen {

namespace {

// Why these outputs have no zero dynamics to judge, or nothing when they do.
std::optional<std::string> no_normal_form(const std::vector<OutputDegree>& outputs, const Decoupling& d, size_t inputs) {
    for (const OutputDegree& o : outputs)
        if (!o.relative_degree) return "an output has no relative degree (" + o.diagnostic + ")";
    if (outputs.size() < inputs)
        return fmt::format("{} outputs for {} inputs: the outputs leave {} input direction{} free, so holding them at their set "
                           "point does not fix the internal dynamics (name {} more output{}, or hold inputs fixed)",
                           outputs.size(), inputs, inputs - outputs.size(), inputs - outputs.size() == 1 ? "" : "s",
                           inputs - outputs.size(), inputs - outputs.size() == 1 ? "" : "s");
    if (outputs.size() > inputs)
        return fmt::format("{} outputs for {} inputs: they cannot all be held at independent set points, so there is no normal "
                           "form (choose {} of them)",
                           outputs.size(), inputs, inputs);
    if (d.singular_everywhere) return d.diagnostic;
    if (!d.defined) return d.diagnostic.empty() ? std::string("no decoupling matrix") : d.diagnostic;
    return std::nullopt;
}

}  // namespace

namespace {

// The verdict at out.equilibrium (found): kind, eigenvalues, the singular
// factors vanishing there and the sentence.
void judge_at(const Model& model, const std::vector<OutputDegree>& outputs, const Decoupling& d, const NormalForm& nf,
              ZeroDynamicsVerdict& out) {
    const AtPoint at(model, out.equilibrium);
    for (const SingularFactor& f : d.singular_set)
        if (at.vanishes_here(f.factor)) out.singular_at_equilibrium.push_back(f.description);
    const std::string where = "at the equilibrium " + equilibrium_text(model, out.equilibrium) + " (found from " +
                              out.equilibrium.how + ")";
    size_t rho = 0;
    for (const OutputDegree& o : outputs) rho += static_cast<size_t>(*o.relative_degree);
    if (rho == model.states.size()) {
        out.kind = ZeroDynamicsKind::none;
        out.verdict = "no zero dynamics: the relative degrees sum to n, the whole state is linearised (operating point " + where + ")";
        return;
    }
    if (out.on_singular_set()) {
        std::string factors;
        for (const std::string& f : out.singular_at_equilibrium) factors += (factors.empty() ? "" : ", ") + f;
        out.verdict = "undecided: " + where + " is on the singular set (" + factors +
                      "): the linearizing law is not defined there, so the zero dynamics cannot be linearised at it";
        return;
    }
    std::optional<Eigen::MatrixXd> Z = symbolic_zero_dynamics(nf, model, out.equilibrium);
    out.method = "symbolic";
    std::string why;
    if (!Z) {
        Z = numeric_zero_dynamics(model, outputs, at, why);
        out.method = "numeric";
    }
    if (!Z) {
        out.method.clear();
        out.verdict = "undecided: " + why + " (" + where + ")";
        return;
    }
    give_verdict(out, *Z, where + (out.method == "symbolic" ? ", symbolically from the zero dynamics in z," : ", on the zero-output manifold,"));
    std::string driven;
    for (const Variable& dist : model.disturbances)
        for (const ex& zd : nf.internal)
            if (zd.has(dist.symbol)) {
                driven += (driven.empty() ? "" : ", ") + dist.name;
                break;
            }
    if (!driven.empty()) out.verdict += "; driven by the disturbance " + driven;
}

// Several equilibria hold the outputs at their set point and the spec does
// not say which one the plant runs at: one verdict if they all agree, else
// undecided, listing each.
void judge_others(const Model& model, const std::vector<OutputDegree>& outputs, const Decoupling& d, const NormalForm& nf,
                  ZeroDynamicsVerdict& out) {
    // One entry per distinct verdict (kind, singular or not, eigenvalues), at
    // its nearest equilibrium: a pendulum's 2 pi copies say nothing new.
    const auto key = [](const ZeroDynamicsVerdict& v) {
        return std::string(zero_dynamics_word(v.kind)) + (v.on_singular_set() ? " singular " : " ") + eigenvalues_text(v.eigenvalues);
    };
    std::vector<ZeroDynamicsVerdict> distinct;
    size_t singular = 0;
    for (const Equilibrium& e : out.equilibrium.others) {
        ZeroDynamicsVerdict v;
        v.equilibrium = e;
        judge_at(model, outputs, d, nf, v);
        // The law is not defined there: not an operating point it can hold (a
        // bearing's rotor on the far pole piece, where the coil's gap is 0).
        if (v.on_singular_set() && !out.on_singular_set()) {
            ++singular;
            continue;
        }
        bool seen = key(v) == key(out);
        for (const ZeroDynamicsVerdict& w : distinct) seen = seen || key(w) == key(v);
        if (!seen) distinct.push_back(v);
    }
    const size_t others = out.equilibrium.others.size() - singular;
    if (singular > 0)
        out.verdict += fmt::format(" ({} other equilibri{} on the singular set, where the law is not defined, not judged)", singular,
                                   singular == 1 ? "um" : "a");
    if (distinct.empty()) {
        if (others == 0) return;
        out.verdict += fmt::format(" ({} other equilibri{} with the outputs at their set point give{} the same verdict)", others,
                                   others == 1 ? "um" : "a", others == 1 ? "s" : "");
        return;
    }
    const auto entry = [&](const ZeroDynamicsVerdict& v) {
        return "at " + equilibrium_text(model, v.equilibrium) + ": " +
               (v.on_singular_set() ? std::string("on the singular set") : zero_dynamics_word(v.kind)) +
               (v.eigenvalues.empty() ? "" : " (" + eigenvalues_text(v.eigenvalues) + ")");
    };
    std::string list = entry(out);
    for (const ZeroDynamicsVerdict& v : distinct) list += "; " + entry(v);
    out.kind = ZeroDynamicsKind::undecided;
    out.verdict = fmt::format("undecided: {} equilibria hold the outputs at their set point and their zero dynamics differ ({}): "
                              "which one the plant runs at decides; give its states and inputs in [operating_point]",
                              others + 1, list);
}

}  // namespace

ZeroDynamicsVerdict judge_zero_dynamics(const Model& model, const std::vector<OutputDegree>& outputs, const Decoupling& d,
                                        const NormalForm& nf, const std::vector<double>& set_point) {
    ZeroDynamicsVerdict out;
    out.set_point = set_point;
    if (const auto why = no_normal_form(outputs, d, model.inputs.size())) {
        out.verdict = "undecided: " + *why;
        return out;
    }
    std::vector<ex> h;
    size_t rho = 0;
    for (const OutputDegree& o : outputs) h.push_back(o.h), rho += static_cast<size_t>(*o.relative_degree);
    out.equilibrium = find_equilibrium(model, h, set_point, rho < model.states.size());
    if (!out.equilibrium.found) {
        out.verdict = "undecided: " + out.equilibrium.diagnostic;
        return out;
    }
    judge_at(model, outputs, d, nf, out);
    if (!out.equilibrium.others.empty()) judge_others(model, outputs, d, nf, out);
    return out;
}

std::optional<double> value_at_equilibrium(const Model& model, const Equilibrium& at, const ex& e) {
    const auto v = AtPoint(model, at).values({e});
    if (!v) return std::nullopt;
    return (*v)[0];
}

size_t controllability_rank_at(const Model& model, const Equilibrium& at) {
    const size_t n = model.states.size(), m = model.inputs.size();
    const auto v = AtPoint(model, at).values(rate_jacobian_and_g(model));
    if (!v) return 0;
    return controllability_rank(as_matrix(*v, n, n), as_matrix(*v, n, m, n * n));
}

}  // namespace ctrlgen
