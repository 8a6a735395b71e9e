// The flatness analysis: the sequence H_k (through the distributions D_k), the
// Brunovsky chains, and the flat-output candidates they start; the one-forms it
// integrates are one_forms.cpp's.
#include "analysis/flatness.hpp"

#include <fmt/format.h>

#include "analysis/lie.hpp"
#include "analysis/relative_degree.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/function_algebra.hpp"
#include "symbolic/zero_test.hpp"

#include <algorithm>
#include <cstdint>
#include <map>

namespace ctrlgen {

using namespace GiNaC;

namespace {

Row column_row(const matrix& M, unsigned j) {
    Row out;
    for (unsigned i = 0; i < M.rows(); ++i) out.push_back(M(i, j));
    return out;
}

matrix as_column(const Row& v) {
    matrix out(static_cast<unsigned>(v.size()), 1);
    for (unsigned i = 0; i < v.size(); ++i) out(i, 0) = v[i];
    return out;
}

std::vector<Row> rows_of(const Codistribution& H) {
    std::vector<Row> out;
    for (const OneForm& w : H.basis) out.push_back(w.coefficients);
    return out;
}

Codistribution span_of(const std::vector<Row>& rows, size_t n) {
    Codistribution H;
    for (Row& r : echelon(rows, n).rows) H.basis.push_back({std::move(r)});
    return H;
}

Row lie_row(const Row& w, const matrix& F, const lst& x) {
    return lie_derivative(OneForm{w}, F, x).coefficients;
}

// ---------------------------------------------------------------------------
// The sequence H_k, through the distributions D_k = ann(H_k).
//
// For omega in H_k = ann(D_k) and Z in D_k, (L_X omega) . Z = X(omega . Z) -
// omega . [X, Z] = -omega . [X, Z], so L_X omega is in H_k exactly when omega
// annihilates [X, D_k]. Hence D_1 = 0 and
//
//   D_(k+1) = D_k + span{g_j} + [f, D_k] + sum_j [g_j, D_k],
//
// H_k is integrable iff D_k is involutive, and dim H_k = n - dim D_k. The
// distributions need only brackets (differentiation, which keeps a spec's
// definitions named) and generic ranks (evaluation): no elimination, whose
// entries swell on a mass-matrix model (every entry of M^-1 a quotient of
// named factors that normal() cannot cancel against each other). The bases
// of H_k are eliminated afterwards, one kernel each, and only the chains
// need them.

struct Distribution {
    std::vector<Row> basis;  // vector fields, independent at generic x
    bool involutive = true;
};

// [X, Y]_i = L_X Y_i - L_Y X_i, not expanded: a spec's definitions stay
// factors, and the ranks below are taken by evaluation anyway.
Row bracket_row(const Row& X, const Row& Y, const lst& x) {
    const matrix Xc = as_column(X), Yc = as_column(Y);
    Row out;
    for (size_t i = 0; i < X.size(); ++i) {
        const ex along_x = Y[i].is_zero() ? ex(0) : ctrlgen::lie_derivative(Y[i], Xc, x);
        const ex along_y = X[i].is_zero() ? ex(0) : ctrlgen::lie_derivative(X[i], Yc, x);
        out.push_back(along_x - along_y);
    }
    return out;
}

// The fields of `candidates` that raise the generic rank of `basis`, in order.
std::vector<Row> extended_basis(std::vector<Row> basis, const std::vector<Row>& candidates, size_t n) {
    std::vector<Row> all = basis;
    all.insert(all.end(), candidates.begin(), candidates.end());
    const size_t rank = generic_rank(all, n);
    if (rank == all.size()) return all;
    for (const Row& c : candidates) {
        if (basis.size() == rank) break;
        basis.push_back(c);
        if (generic_rank(basis, n) < basis.size()) basis.pop_back();
    }
    return basis;
}

// Frobenius on the basis: every bracket of two basis fields lies in their span.
bool is_involutive(const std::vector<Row>& basis, const lst& x) {
    const size_t n = x.nops();
    if (basis.size() <= 1 || basis.size() == n) return true;
    std::vector<Row> with_brackets = basis;
    for (size_t a = 0; a < basis.size(); ++a)
        for (size_t b = a + 1; b < basis.size(); ++b) with_brackets.push_back(bracket_row(basis[a], basis[b], x));
    return generic_rank(with_brackets, n) == basis.size();
}

Distribution next_distribution(const Distribution& D, const matrix& f, const matrix& g, const lst& x) {
    std::vector<Row> candidates;
    if (D.basis.empty())
        for (unsigned j = 0; j < g.cols(); ++j) candidates.push_back(column_row(g, j));
    for (const Row& Z : D.basis) candidates.push_back(bracket_row(column_row(f, 0), Z, x));
    // g_j lies in D_k for k >= 2, so [g_j, D_k] adds to D_k only where D_k is not involutive.
    if (!D.involutive)
        for (unsigned j = 0; j < g.cols(); ++j)
            for (const Row& Z : D.basis) candidates.push_back(bracket_row(column_row(g, j), Z, x));
    Distribution next;
    next.basis = extended_basis(D.basis, candidates, x.nops());
    next.involutive = is_involutive(next.basis, x);
    return next;
}

// ---------------------------------------------------------------------------
// Brunovsky chains: dim H_k = sum_i max(kappa_i - k + 1, 0) for chains of
// lengths kappa_i, so dim H_k - dim H_(k+1) chains have length >= k.

int dim_at(const std::vector<int>& dims, int k) {
    return k >= 1 && k <= static_cast<int>(dims.size()) ? dims[static_cast<size_t>(k - 1)] : 0;
}
int at_least(const std::vector<int>& dims, int k) { return dim_at(dims, k) - dim_at(dims, k + 1); }
int exactly(const std::vector<int>& dims, int k) { return at_least(dims, k) - at_least(dims, k + 1); }

// Index sets of size k out of n, in lexicographic order.
std::vector<std::vector<size_t>> subsets(size_t n, size_t k) {
    std::vector<std::vector<size_t>> out;
    if (k > n) return out;
    std::vector<bool> chosen(n, false);
    std::fill(chosen.begin(), chosen.begin() + static_cast<long>(k), true);
    do {
        std::vector<size_t> s;
        for (size_t i = 0; i < n; ++i)
            if (chosen[i]) s.push_back(i);
        out.push_back(s);
    } while (std::prev_permutation(chosen.begin(), chosen.end()));
    return out;
}

// A possible chain start, with the function it is the differential of (up
// to a factor) when one was found.
struct Start {
    Row form;
    std::optional<ex> output;
    ex integrating_factor = 1;  // d output = integrating_factor * form
};

// The forms to choose the starts in H_k from: the differentials of its first
// integrals when the flows find them, else its echelon basis, each
// integrated on its own where an integrating factor makes it exact.
std::vector<Start> start_pool(const Codistribution& H, const lst& x) {
    std::vector<Start> pool;
    if (const std::optional<std::vector<ex>> ys = first_integrals(H, x)) {
        for (const ex& y : *ys) pool.push_back({gradient_row(y, x), y});
        return pool;
    }
    for (const OneForm& w : H.basis) {
        const std::optional<IntegratedForm> y = integrate(w, x);
        pool.push_back({w.coefficients, y ? std::optional<ex>(y->output) : std::nullopt, y ? y->integrating_factor : ex(1)});
    }
    return pool;
}

// The ways to start the `count` chains of length exactly k: sets of pool
// forms of H_k that complete S_k = H_(k+1) + L_f H_(k+1) (the derivatives of
// the longer chains) to a basis of H_k. As in section 3.2.2: dx1, dx2 and
// d(x1'') do not span H_1, and dx3 or dx4 completes them.
std::vector<std::vector<Start>> starts_of_length(const std::vector<Codistribution>& H, int k, int count,
                                                 const matrix& f, const lst& x) {
    const size_t n = x.nops();
    const std::vector<Start> pool = start_pool(H[static_cast<size_t>(k - 1)], x);
    std::vector<Row> S;
    if (static_cast<size_t>(k) < H.size())
        for (const Row& beta : rows_of(H[static_cast<size_t>(k)])) {
            S.push_back(beta);
            S.push_back(lie_row(beta, f, x));
        }
    const size_t base = generic_rank(S, n);
    std::vector<std::vector<Start>> out;
    for (const std::vector<size_t>& s : subsets(pool.size(), static_cast<size_t>(count))) {
        std::vector<Row> trial = S;
        std::vector<Start> chosen;
        for (size_t i : s) {
            trial.push_back(pool[i].form);
            chosen.push_back(pool[i]);
        }
        if (generic_rank(trial, n) == base + static_cast<size_t>(count)) out.push_back(chosen);
    }
    return out;
}

// ---------------------------------------------------------------------------
// Diagnostics.

std::string join(const std::vector<int>& values) {
    std::string out;
    for (size_t i = 0; i < values.size(); ++i) out += (i ? ", " : "") + std::to_string(values[i]);
    return out;
}

std::string dimensions_text(const std::vector<int>& dims) { return "dim H_k = " + join(dims) + " for k = 1.." + std::to_string(dims.size()); }

// Why the sequence shows there is no static feedback linearization; empty when it does not.
// With one input, dynamic feedback linearizes only what static feedback does
// (Charlet, Levine & Marino 1989), so a flat output would be a static one.
std::string obstruction(const FlatnessAnalysis& a, size_t inputs) {
    std::string why;
    for (size_t k = 0; k < a.H.size(); ++k)
        if (!a.H[k].integrable) {
            why = "H_" + std::to_string(k + 1) +
                  " is not integrable (the distribution it annihilates is not involutive), so no static feedback "
                  "linearizes the system; " +
                  (inputs == 1 ? std::string("with a single input no dynamic feedback does either (Charlet, Levine and "
                                             "Marino 1989), so the system is not flat: it has no flat output, not even "
                                             "one that depends on the input and its derivatives")
                               : std::string("it may still be flat, with flat outputs that need a dynamic extension "
                                             "(inputs delayed through integrators): searched for below"));
            break;
        }
    const int last = a.dimensions.back();
    if (last != 0) {
        const size_t k = a.H.size();
        if (!why.empty()) why += "; and ";
        why += "the sequence stops at H_" + std::to_string(k) + " = H_" + std::to_string(k - 1) + " of dimension " +
               std::to_string(last) + ", not 0: these one-forms never meet an input however often they are "
               "differentiated (the system is not accessible), so it has no flat outputs and a dynamic extension "
               "does not help either";
    }
    return why.empty() ? why : "not static feedback linearizable: " + why + " (" + dimensions_text(a.dimensions) + ")";
}

FlatOutputCandidate candidate_from(const std::vector<Start>& starts, const matrix& f, const matrix& g, const lst& x,
                                   const lst& parameter_values) {
    std::vector<ex> outputs;
    for (size_t i = 0; i < starts.size(); ++i) {
        if (!starts[i].output) {
            FlatOutputCandidate c;
            for (const Start& s : starts) c.starts.push_back({s.form});
            const OneForm w{starts[i].form};
            c.diagnostic = "the start of chain " + std::to_string(i + 1) + ", " + to_text(w, x) +
                           ", is not integrated: the flows along the distribution H_k annihilates did not solve "
                           "symbolically, and the form is not exact" +
                           (integrable(w, x) ? ", nor made exact by any integrating factor tried (the denominators of its "
                                               "coefficients, their squares and product, the reciprocals of its coefficients, "
                                               "for a form in two states a factor of one of them)"
                                             : ", nor integrable on its own (w ^ dw != 0, so no integrating factor exists)") +
                           "; the chain is returned as this one-form";
            return c;
        }
        outputs.push_back(*starts[i].output);
    }
    FlatOutputCandidate c = verify_flat_outputs(outputs, f, g, x, parameter_values);
    for (const Start& s : starts) {
        c.starts.push_back({s.form});
        c.integrating_factors.push_back(s.integrating_factor);
    }
    return c;
}

// Every combination of one choice per chain length, longest chains first.
std::vector<std::vector<Start>> combinations(const std::vector<std::vector<std::vector<Start>>>& levels, size_t cap) {
    std::vector<std::vector<Start>> out{{}};
    for (const auto& choices : levels) {
        std::vector<std::vector<Start>> next;
        for (const std::vector<Start>& prefix : out)
            for (const std::vector<Start>& choice : choices) {
                if (next.size() == cap) break;
                std::vector<Start> c = prefix;
                c.insert(c.end(), choice.begin(), choice.end());
                next.push_back(c);
            }
        out = next;
    }
    return out;
}

void find_chains(FlatnessAnalysis& a, const matrix& f, const matrix& g, const lst& x, const lst& parameter_values) {
    constexpr size_t cap = 16;
    const int longest = static_cast<int>(a.dimensions.size()) - 1;  // the last H_k is 0
    std::vector<std::vector<std::vector<Start>>> levels;
    std::vector<int> lengths;
    // Each level tries every choice of `count` forms of its pool, a rank test
    // of n x n symbolic rows each; beyond this much work (n^2 per test) the
    // search is left out and said so: a 4-DOF rotor with 8 coils (n = 16)
    // would take hours.
    const double n = static_cast<double>(x.nops());
    const double most_choices = 50000 / (n * n);
    for (int k = longest; k >= 1; --k) {
        const int count = exactly(a.dimensions, k);
        if (count <= 0) continue;
        const double pool = a.dimensions[static_cast<size_t>(k - 1)];
        double choices = 1;
        for (int i = 0; i < count; ++i) choices = choices * (pool - i) / (i + 1);
        if (choices > most_choices) {
            a.diagnostic = "static feedback linearizable (" + dimensions_text(a.dimensions) + "); the chains are not searched: " +
                           fmt::format("choosing {} of the {} forms of H_{} is {:.0f} rank tests of {} states (more than {:.0f})", count,
                                       pool, k, choices, n, most_choices);
            return;
        }
        levels.push_back(starts_of_length(a.H, k, count, f, x));
        for (int i = 0; i < count; ++i) lengths.push_back(k);
        if (levels.back().empty()) {
            a.diagnostic = "static feedback linearizable (" + dimensions_text(a.dimensions) +
                           "), but no set of H_" + std::to_string(k) + "'s basis forms completes the derivatives of "
                           "the longer chains: the elimination lost a rank, so no chains are reported";
            return;
        }
    }
    const std::vector<Start> first = combinations(levels, 1).front();
    for (size_t i = 0; i < lengths.size(); ++i) a.chains.push_back({lengths[i], OneForm{first[i].form}});
    for (const std::vector<Start>& starts : combinations(levels, cap)) a.candidates.push_back(candidate_from(starts, f, g, x, parameter_values));

    size_t valid = 0;
    for (const FlatOutputCandidate& c : a.candidates) valid += c.valid ? 1 : 0;
    a.diagnostic = "static feedback linearizable: " + dimensions_text(a.dimensions) +
                   ", every H_k integrable; Brunovsky chains of lengths " + join(lengths) + "; " +
                   std::to_string(a.candidates.size()) + " flat-output candidate(s), " + std::to_string(valid) +
                   " verified";
    if (lengths.size() < g.cols())
        a.diagnostic += "; only " + std::to_string(lengths.size()) + " chains for " + std::to_string(g.cols()) +
                        " inputs: the columns of g are dependent, so some inputs are redundant";
}

// D_k to the first full or repeated one (H_k to the first zero or repeated one).
std::vector<Distribution> distributions(const matrix& f, const matrix& g, const lst& x) {
    const size_t n = x.nops();
    std::vector<Distribution> D{Distribution{}};
    // D_k is a subspace of D_(k+1): equal dimensions mean equal spaces, and every later one is the same.
    while (D.back().basis.size() != n) {
        Distribution next = next_distribution(D.back(), f, g, x);
        const bool stationary = next.basis.size() == D.back().basis.size();
        D.push_back(std::move(next));
        if (stationary) break;
    }
    return D;
}

std::string swelled(size_t nodes, const std::string& what) {
    return fmt::format("{} grew past {} nodes (the symbolic elimination swells on this model)", what, nodes);
}

}  // namespace

FlatOutputCandidate verify_flat_outputs(const std::vector<ex>& h, const matrix& f, const matrix& g, const lst& x,
                                        const lst& parameter_values) {
    FlatOutputCandidate c;
    c.outputs = h;
    const size_t n = x.nops(), m = g.cols();
    if (h.size() != m) {
        c.diagnostic = "not flat outputs: " + std::to_string(h.size()) + " functions for " + std::to_string(m) +
                       " inputs (a flat output has one component per input)";
        return c;
    }
    std::vector<OutputDegree> degrees;
    std::vector<std::string> names;
    int sum = 0;
    for (const ex& y : h) {
        degrees.push_back(relative_degree(y, f, g, x));
        names.push_back(to_text(y));
        if (!degrees.back().relative_degree) {
            c.diagnostic = "not flat outputs: " + names.back() + " has " + degrees.back().diagnostic;
            return c;
        }
        c.relative_degrees.push_back(*degrees.back().relative_degree);
        sum += c.relative_degrees.back();
    }
    const Decoupling d = decoupling(degrees, m, x, parameter_values);
    c.decoupling = d.A;
    const std::string degrees_text = "relative degrees (" + join(c.relative_degrees) + ")";
    if (sum != static_cast<int>(n)) {
        c.diagnostic = "not flat outputs: " + degrees_text + " sum to " + std::to_string(sum) + ", not n = " +
                       std::to_string(n) +
                       (sum < static_cast<int>(n)
                            ? ": linearizing them leaves zero dynamics of dimension " + std::to_string(static_cast<int>(n) - sum)
                            : "");
        return c;
    }
    if (d.singular_everywhere) {
        c.diagnostic = "not flat outputs: " + degrees_text + " sum to n = " + std::to_string(n) + ", but " + d.diagnostic;
        return c;
    }
    for (const SingularFactor& s : d.singular_set)
        if (!is_ex_the_function(s.factor, exp)) c.singular_set.push_back(s);  // exp(u) is never 0
    c.valid = true;
    std::string where;
    for (const SingularFactor& s : c.singular_set) where += (where.empty() ? "" : ", ") + s.description;
    c.diagnostic = "flat outputs: " + degrees_text + " sum to n = " + std::to_string(n) + " and the decoupling matrix " +
                   (where.empty() ? "is regular everywhere" : "is singular only where " + where);
    return c;
}

FlatnessAnalysis flatness(const matrix& f, const matrix& g, const lst& x, const lst& parameter_values) {
    // The elimination normalises its entries symbolically; on models with
    // many transcendental atoms they swell, and normal() of one can take
    // minutes. Bounded: what the elimination gives is then left out and said
    // so; the verdict, from the distributions alone, stands.
    constexpr size_t largest_entry = 8000;
    const SizeBound bound(largest_entry);
    const size_t n = x.nops();
    FlatnessAnalysis a;
    const std::vector<Distribution> D = distributions(f, g, x);
    for (const Distribution& d : D) {
        Codistribution H;
        H.integrable = d.involutive;
        H.basis_computed = false;
        a.H.push_back(H);
        a.dimensions.push_back(static_cast<int>(n - d.basis.size()));
    }
    // The bases: only the chains need them, so from the first H_k that is
    // not integrable on (the verdict is then "not static feedback
    // linearizable") they are left out, as they are where they swell.
    bool bases = true;
    try {
        for (size_t k = 0; k < D.size(); ++k) {
            if (!a.H[k].integrable) break;
            if (D[k].basis.size() < n) a.H[k].basis = span_of(kernel(D[k].basis, n), n).basis;  // H_k = 0 when D_k is all
            a.H[k].basis_computed = true;
        }
    } catch (const SizeBoundExceeded&) {
        bases = false;
    }
    for (size_t k = 0; k < D.size(); ++k) {
        if (D[k].basis.size() == n) a.H[k].basis_computed = true;  // H_k = 0: nothing to eliminate
        if (!a.H[k].basis_computed) a.H[k].basis.clear();
    }
    a.diagnostic = obstruction(a, g.cols());
    if (!a.diagnostic.empty()) return a;
    a.static_feedback_linearizable = true;
    const std::string verdict = "static feedback linearizable (" + dimensions_text(a.dimensions) + ", every H_k integrable)";
    if (!bases) {
        a.diagnostic = verdict + "; the chains are not searched: " + swelled(largest_entry, "an entry of a basis of H_k") +
                       "; flat outputs can still be given as `alternatives` and are then checked";
        return a;
    }
    try {
        find_chains(a, f, g, x, parameter_values);
    } catch (const SizeBoundExceeded&) {
        a.chains.clear();
        a.candidates.clear();
        a.diagnostic = verdict + "; the chains are not completed: " + swelled(largest_entry, "an entry of a chain start") +
                       "; flat outputs can still be given as `alternatives` and are then checked";
    }
    return a;
}

}  // namespace ctrlgen
