#include "analysis/normal_form.hpp"

#include "analysis/lie.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/zero_test.hpp"
#include "symbolic/canonical.hpp"

#include <Eigen/Dense>
#include <fmt/format.h>

#include <complex>
#include <sstream>

namespace ctrlgen {

using namespace GiNaC;

namespace {

unsigned rank_of(const std::vector<ex>& functions, const lst& x) {
    matrix F(static_cast<unsigned>(functions.size()), 1);
    for (unsigned i = 0; i < functions.size(); ++i) F(i, 0) = functions[i];
    return static_cast<unsigned>(generic_rank(jacobian(F, x)));
}

// Eigenvalues of J with algebraic and geometric multiplicities.
struct Eigen_ {
    std::complex<double> value;
    int algebraic = 0;
    int geometric = 0;
};

std::vector<Eigen_> eigen_structure(const Eigen::MatrixXd& J) {
    std::vector<Eigen_> out;
    if (J.rows() == 0) return out;
    Eigen::EigenSolver<Eigen::MatrixXd> solver(J, false);
    const double scale = 1.0 + J.cwiseAbs().maxCoeff();
    const double tolerance = 1e-8 * scale;
    for (Eigen::Index i = 0; i < J.rows(); ++i) {
        const std::complex<double> l = solver.eigenvalues()(i);
        bool found = false;
        for (Eigen_& e : out)
            if (std::abs(e.value - l) < 1e-6 * scale) {
                ++e.algebraic;
                found = true;
            }
        if (!found) out.push_back({l, 1, 0});
    }
    for (Eigen_& e : out) {
        const Eigen::MatrixXcd shifted =
            J.cast<std::complex<double>>() - e.value * Eigen::MatrixXcd::Identity(J.rows(), J.cols());
        Eigen::FullPivLU<Eigen::MatrixXcd> lu(shifted);
        lu.setThreshold(tolerance / scale);
        e.geometric = static_cast<int>(J.rows() - lu.rank());
    }
    return out;
}

std::string complex_text(std::complex<double> c) {
    if (std::abs(c.imag()) < 1e-12 * (1 + std::abs(c.real()))) return fmt::format("{:.6g}", c.real());
    return fmt::format("{:.6g}{:+.6g}i", c.real(), c.imag());
}

}  // namespace

NormalForm normal_form(const NormalFormInput& in) {
    NormalForm nf;
    const Decoupling& d = in.decoupling;
    if (!d.defined || d.singular_everywhere || d.A.rows() != d.A.cols()) {
        nf.diagnostic = "no normal form: " + (d.diagnostic.empty() ? std::string("no vector relative degree") : d.diagnostic);
        return nf;
    }
    const size_t n = in.states.nops();
    std::vector<ex> coordinates;
    for (const OutputDegree& o : in.outputs)
        for (int k = 0; k < *o.relative_degree; ++k) coordinates.push_back(o.lie_f[static_cast<size_t>(k)]);
    nf.linear_part = coordinates.size();
    if (rank_of(coordinates, in.states) < coordinates.size()) {
        nf.diagnostic = "no normal form: the output derivatives are not independent coordinates";
        return nf;
    }

    // Complete with states, preferring those no input acts on (L_g x_k = 0),
    // which keeps the inputs out of the internal dynamics.
    std::vector<size_t> order;
    for (int pass = 0; pass < 2; ++pass)
        for (size_t k = 0; k < n; ++k) {
            bool untouched = true;
            for (const ex& u : in.inputs)
                untouched = untouched && vanishes(derivative(in.rate(static_cast<unsigned>(k), 0), ex_to<symbol>(u)));
            if ((pass == 0) == untouched) order.push_back(k);
        }
    std::vector<size_t> eta_states;
    for (size_t k : order) {
        if (coordinates.size() == n) break;
        std::vector<ex> trial = coordinates;
        trial.push_back(in.states.op(k));
        if (rank_of(trial, in.states) == trial.size()) {
            coordinates = trial;
            eta_states.push_back(k);
        }
    }
    if (coordinates.size() != n) {
        nf.diagnostic = "no normal form: could not complete the coordinates with states";
        return nf;
    }
    nf.coordinates = coordinates;
    for (size_t i = 0; i < n; ++i) nf.z.append(realsymbol("z" + std::to_string(i + 1)));
    for (size_t j = 0; j < in.inputs.nops(); ++j) nf.v.append(realsymbol("v" + std::to_string(j + 1)));
    if (nf.linear_part == n) {
        nf.available = true;
        nf.stable = true;
        nf.stability = "no zero dynamics: the relative degrees sum to n, the whole state is linearised";
        return nf;
    }

    // x(z): eta are states, the rest solved from xi(x) = z (linear in them).
    lst substitution;
    lst unknowns;
    for (size_t j = 0; j < eta_states.size(); ++j)
        substitution.append(in.states.op(eta_states[j]) == nf.z.op(nf.linear_part + j));
    for (size_t k = 0; k < n; ++k)
        if (std::find(eta_states.begin(), eta_states.end(), k) == eta_states.end()) unknowns.append(in.states.op(k));
    lst equations;
    for (size_t i = 0; i < nf.linear_part; ++i) equations.append(coordinates[i].subs(substitution) == nf.z.op(i));
    lst solved;
    try {
        solved = ex_to<lst>(lsolve(equations, unknowns));
    } catch (const std::exception&) {
        nf.diagnostic = "normal-form coordinates found, but x(z) could not be solved symbolically (not linear in the remaining states)";
        return nf;
    }
    if (solved.nops() != unknowns.nops()) {
        nf.diagnostic = "normal-form coordinates found, but x(z) has no unique solution";
        return nf;
    }
    lst inverse;
    for (size_t k = 0; k < n; ++k) {
        const ex s = in.states.op(k);
        ex value = s.subs(substitution);
        for (const ex& eq : solved)
            if (eq.op(0).is_equal(s)) value = eq.op(1);
        inverse.append(s == simplify_nonsmooth(value.normal()));
    }
    nf.inverse = inverse;

    // Internal dynamics under u = A^-1 (v - b).
    matrix v(static_cast<unsigned>(nf.v.nops()), 1);
    for (unsigned j = 0; j < nf.v.nops(); ++j) v(j, 0) = nf.v.op(j);
    const matrix law = linearizing_law(d, v);
    lst u_is_law;
    for (unsigned j = 0; j < in.inputs.nops(); ++j) u_is_law.append(in.inputs.op(j) == law(j, 0));
    lst xi_zero;
    for (size_t i = 0; i < nf.linear_part; ++i) xi_zero.append(nf.z.op(i) == 0);
    for (const ex& vj : nf.v) xi_zero.append(vj == 0);
    for (size_t j = 0; j < eta_states.size(); ++j) {
        const ex rate = in.rate(static_cast<unsigned>(eta_states[j]), 0);
        const ex in_z = rate.subs(u_is_law).subs(inverse);
        // No normal(): substituting x(z) into the rate already cancels what
        // cancels, and keeps the form (23) of the paper.
        nf.internal.push_back(simplify_nonsmooth(in_z));
        try {
            nf.zero_dynamics.push_back(simplify_nonsmooth(nf.internal.back().subs(xi_zero)));
        } catch (const std::exception&) {  // the law divides by a factor that vanishes with the outputs
            nf.zero_dynamics.clear();
            nf.available = true;
            nf.stable = false;
            nf.stability = "no zero dynamics: the internal dynamics divide by zero where the outputs and their derivatives "
                           "vanish (the linearizing law is singular on the whole output-zeroing manifold), so holding these "
                           "outputs at zero is not possible with this law";
            return nf;
        }
    }

    // Stability of the zero dynamics from their linearisation at eta = 0, d = 0.
    const size_t q = eta_states.size();
    if (q == 0) {
        nf.available = true;
        nf.stable = true;
        nf.stability = "no zero dynamics: the relative degrees sum to n, the whole state is linearised";
        return nf;
    }
    lst at_origin = in.parameter_values;
    for (size_t j = 0; j < q; ++j) at_origin.append(nf.z.op(nf.linear_part + j) == 0);
    for (const ex& dist : in.disturbances) at_origin.append(dist == 0);
    Eigen::MatrixXd J(q, q);
    try {
        for (size_t r = 0; r < q; ++r)
            for (size_t c = 0; c < q; ++c)
                J(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) =
                    to_double(derivative(nf.zero_dynamics[r], ex_to<symbol>(nf.z.op(nf.linear_part + c))), at_origin);
    } catch (const std::exception&) {
        // The linearising law divides by zero at the origin (det A(0) = 0):
        // the zero dynamics exist off the singular set, but their
        // linearisation at eta = 0 does not.
        nf.available = true;
        nf.stable = false;
        nf.stability = "zero dynamics not linearised: they cannot be evaluated at eta = 0 (the linearizing law divides by zero "
                       "there: the origin is on the singular set of the decoupling matrix), so their stability is not decided";
        return nf;
    }
    bool unstable = false, marginal = false;
    std::string structure;
    for (const Eigen_& e : eigen_structure(J)) {
        for (int k = 0; k < e.algebraic; ++k) nf.eigenvalues.push_back(complex_text(e.value));
        if (e.value.real() > 1e-9) unstable = true;
        else if (std::abs(e.value.real()) <= 1e-9) {
            if (e.geometric < e.algebraic) {
                unstable = true;
                structure += fmt::format("; the eigenvalue {} has algebraic multiplicity {} but only {} eigenvector{}",
                                         complex_text(e.value), e.algebraic, e.geometric, e.geometric == 1 ? "" : "s");
                if (std::abs(e.value) < 1e-12 && e.geometric == 1)
                    structure += fmt::format(" (a chain of {} integrators{})", e.algebraic,
                                             e.algebraic == 2 ? ", a double integrator" : "");
            } else {
                marginal = true;
            }
        }
    }
    std::vector<std::string> drivers;
    for (const ex& dist : in.disturbances)
        for (const ex& zd : nf.zero_dynamics)
            if (zd.has(dist)) {
                drivers.push_back(to_text(dist));
                break;
            }
    std::string driven;
    for (size_t i = 0; i < drivers.size(); ++i) driven += (i ? ", " : "") + drivers[i];
    std::string eig;
    for (size_t i = 0; i < nf.eigenvalues.size(); ++i) eig += (i ? ", " : "") + nf.eigenvalues[i];
    if (unstable) {
        nf.stability = "UNSTABLE zero dynamics: linearised at eta = 0 the eigenvalues are " + eig + structure +
                       (driven.empty() ? "" : "; driven by the disturbance " + driven) +
                       ". Holding these outputs at zero lets the internal states drift: i/o linearization of these outputs does not stabilise the plant";
    } else if (marginal) {
        nf.stability = "marginal zero dynamics (eigenvalues " + eig +
                       " on the imaginary axis, linearisation inconclusive)" +
                       (driven.empty() ? "" : "; driven by the disturbance " + driven);
    } else {
        nf.stable = true;
        nf.stability = "locally exponentially stable zero dynamics (eigenvalues " + eig + ")";
    }
    nf.available = true;
    return nf;
}

}  // namespace ctrlgen
