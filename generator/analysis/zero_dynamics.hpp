// The verdict on a choice of outputs' zero dynamics, judged where the law
// holds the outputs: at the equilibrium with the outputs at their set point
// (analysis/equilibrium.hpp), not at x = 0. There the internal dynamics on
// the zero-output manifold are linearised: symbolically from the normal
// form's zero dynamics where x(z) was solved, numerically otherwise (the
// closed loop under the linearising law, restricted to the tangent space of
// the manifold, which it leaves invariant). The eigenvalues give the verdict:
// exponentially stable (minimum phase), unstable (an eigenvalue in the right
// half-plane, or one on the imaginary axis with a Jordan block: a double
// integrator drifts), marginal (simple eigenvalues on the imaginary axis: the
// linearisation does not decide), or undecided with the reason.
#pragma once

#include "analysis/decoupling.hpp"
#include "analysis/equilibrium.hpp"
#include "analysis/normal_form.hpp"
#include "analysis/relative_degree.hpp"
#include "spec/model.hpp"

#include <complex>
#include <optional>
#include <string>
#include <vector>

namespace ctrlgen {

enum class ZeroDynamicsKind { none, stable, unstable, marginal, undecided };

// "none", "stable", "unstable", "marginal", "undecided": the JSON and report words.
const char* zero_dynamics_word(ZeroDynamicsKind kind);

struct ZeroDynamicsVerdict {
    ZeroDynamicsKind kind = ZeroDynamicsKind::undecided;
    std::vector<double> set_point;             // y*, one per output
    Equilibrium equilibrium;                   // x*, u*
    // The singular factors of the decoupling matrix that vanish at x* (their
    // descriptions): the law is not defined at the operating point.
    std::vector<std::string> singular_at_equilibrium;
    bool on_singular_set() const { return !singular_at_equilibrium.empty(); }
    std::vector<std::complex<double>> eigenvalues;  // of the linearised zero dynamics, 12 significant digits
    std::string method;                        // "symbolic" or "numeric", where eigenvalues were computed
    std::string verdict;                       // the whole sentence, with the point and the eigenvalues
};

// The set point the analysis judges at: per output, h at the spec's
// [operating_point] where the table gives every state h depends on, 0
// otherwise (regulation to y = 0).
std::vector<double> default_set_point(const Model& model, const std::vector<OutputDegree>& outputs);

ZeroDynamicsVerdict judge_zero_dynamics(const Model& model, const std::vector<OutputDegree>& outputs,
                                        const Decoupling& decoupling, const NormalForm& normal_form,
                                        const std::vector<double>& set_point);

// e at the equilibrium (d = 0, the spec's parameters); nothing where it is
// not finite there.
std::optional<double> value_at_equilibrium(const Model& model, const Equilibrium& at, const GiNaC::ex& e);

// The rank of the controllability matrix [B, AB, ...] of the linearisation at
// the equilibrium (0 where it cannot be evaluated): n means a linear design
// there stabilises the plant locally.
size_t controllability_rank_at(const Model& model, const Equilibrium& at);

// "-3, 1+2i, 1-2i": eigenvalues as the verdict prints them.
std::string eigenvalues_text(const std::vector<std::complex<double>>& values);

}  // namespace ctrlgen
