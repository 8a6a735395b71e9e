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
// Integration of exact forms.

// d u / d x when u is linear in x (the slope is free of x and not zero).
std::optional<ex> slope(const ex& u, const symbol& x) {
    const ex a = simplify(derivative(u, x));
    if (a.has(x) || a.is_zero()) return std::nullopt;
    return a;
}

// Antiderivative in x of the few kinds of terms exact chain starts have in
// practice; empty for anything else.
std::optional<ex> antiderivative(const ex& e, const symbol& x) {
    if (!e.has(x)) return e * x;
    if (e.is_equal(x)) return pow(x, 2) / 2;
    if (is_a<add>(e)) {
        ex sum = 0;
        for (const ex& t : e) {
            const std::optional<ex> part = antiderivative(t, x);
            if (!part) return std::nullopt;
            sum += *part;
        }
        return sum;
    }
    if (is_a<mul>(e)) {
        ex constant = 1, varying = 1;
        int factors = 0;
        for (const ex& t : e) {
            if (t.has(x)) {
                varying *= t;
                ++factors;
            } else {
                constant *= t;
            }
        }
        if (factors == 1) {
            const std::optional<ex> inner = antiderivative(varying, x);
            return inner ? std::optional<ex>(constant * *inner) : std::nullopt;
        }
        const ex expanded = e.expand();
        return expanded.is_equal(e) ? std::nullopt : antiderivative(expanded, x);
    }
    if (is_a<power>(e)) {
        const ex base = e.op(0), p = e.op(1);
        const std::optional<ex> a = slope(base, x);
        if (p.has(x) || !a) return std::nullopt;
        if (p.is_equal(-1)) return log(abs(base)) / *a;  // d log|u| = du / u
        return pow(base, p + 1) / ((p + 1) * *a);
    }
    if (is_a<function>(e) && e.nops() == 1) {
        const std::optional<ex> a = slope(e.op(0), x);
        if (!a) return std::nullopt;
        if (is_ex_the_function(e, exp)) return e / *a;
        if (is_ex_the_function(e, sin)) return -cos(e.op(0)) / *a;
        if (is_ex_the_function(e, cos)) return sin(e.op(0)) / *a;
    }
    return std::nullopt;
}

// exp(A) with exp(c log u) written u^c: the factor of dx1/x1 is x1, not
// exp(log|x1|).
ex exp_of(const ex& A) {
    const auto factor_of = [](const ex& t) -> ex {
        if (is_ex_the_function(t, log)) return t.op(0);
        if (is_a<mul>(t) && t.nops() == 2)
            for (size_t i = 0; i < 2; ++i)
                if (is_ex_the_function(t.op(i), log) && is_a<numeric>(t.op(1 - i))) return pow(t.op(i).op(0), t.op(1 - i));
        return exp(t);
    };
    ex out = 1;
    if (is_a<add>(A))
        for (const ex& t : A) out *= factor_of(t);
    else
        out = factor_of(A);
    return simplify_nonsmooth(out);
}

// The integrating factors worth trying on a form that is not exact, in this
// order (the first that makes it exact is taken):
//  - the denominators of its coefficients, each and squared, then their
//    product: the echelon form of a stored energy, dx1 + (C x2 / (L x1)) dx2,
//    times L x1 is d(L x1^2/2 + C x2^2/2);
//  - 1 / w_k for a coefficient w_k: dx1 + x1^2 dx2 divided by x1^2 is
//    d(x2 - 1/x1);
//  - with two differentials P dx_i + Q dx_j in those two states only, the
//    textbook factor of one variable: exp(int (P_j - Q_i)/Q dx_i) when that
//    ratio is free of x_j, and likewise in x_j.
// Each is kept once (by canonical text), in an order of the form's own terms.
std::vector<ex> integrating_factor_trials(const Row& omega, const lst& x) {
    std::vector<ex> trials;
    std::vector<std::string> seen{"1"};
    const auto add = [&](const ex& mu) {
        const ex t = tidy(mu);
        if (!depends_on(t, x)) return;
        const std::string key = to_text(t);
        if (std::find(seen.begin(), seen.end(), key) != seen.end()) return;
        seen.push_back(key);
        trials.push_back(t);
    };
    std::vector<ex> denominators;
    for (const ex& w : omega) {
        if (w.is_zero()) continue;
        const ex den = tidy(w).numer_denom().op(1);
        if (!depends_on(den, x)) continue;
        const bool known = std::any_of(denominators.begin(), denominators.end(), [&](const ex& d) { return to_text(d) == to_text(den); });
        if (!known) denominators.push_back(den);
    }
    for (const ex& d : denominators) {
        add(d);
        add(pow(d, 2));
    }
    if (denominators.size() > 1) {
        ex product = 1;
        for (const ex& d : denominators) product *= d;
        add(product);
    }
    for (const ex& w : omega)
        if (!w.is_zero()) add(1 / w);
    std::vector<size_t> terms;
    for (size_t i = 0; i < omega.size(); ++i)
        if (!omega[i].is_zero()) terms.push_back(i);
    if (terms.size() == 2) {
        lst others;
        for (size_t i = 0; i < x.nops(); ++i)
            if (i != terms[0] && i != terms[1]) others.append(x.op(i));
        const ex P = omega[terms[0]], Q = omega[terms[1]];
        if (!depends_on(P, others) && !depends_on(Q, others)) {
            const ex xi = x.op(terms[0]), xj = x.op(terms[1]);  // as ex: a copied symbol would lose its realsymbol type
            const ex curl = derivative(P, ex_to<symbol>(xj)) - derivative(Q, ex_to<symbol>(xi));
            const ex by_xi = tidy(curl / Q), by_xj = tidy(-curl / P);
            if (!by_xi.has(xj))
                if (const std::optional<ex> A = antiderivative(by_xi, ex_to<symbol>(xi))) add(exp_of(*A));
            if (!by_xj.has(xi))
                if (const std::optional<ex> A = antiderivative(by_xj, ex_to<symbol>(xj))) add(exp_of(*A));
        }
    }
    return trials;
}

}  // namespace

bool integrable(const OneForm& omega, const lst& x) {
    const Row& w = omega.coefficients;
    const auto curl = [&](size_t i, size_t j) {
        return derivative(w[j], ex_to<symbol>(x.op(i))) - derivative(w[i], ex_to<symbol>(x.op(j)));
    };
    for (size_t i = 0; i < w.size(); ++i)
        for (size_t j = i + 1; j < w.size(); ++j)
            for (size_t k = j + 1; k < w.size(); ++k)
                if (!vanishes(w[i] * curl(j, k) - w[j] * curl(i, k) + w[k] * curl(i, j))) return false;
    return true;
}

std::optional<IntegratedForm> integrate(const OneForm& omega, const lst& x) {
    if (const std::optional<ex> y = potential(omega, x)) return IntegratedForm{*y, 1};
    if (!integrable(omega, x)) return std::nullopt;  // no factor makes it exact
    for (const ex& mu : integrating_factor_trials(omega.coefficients, x)) {
        Row scaled;
        for (const ex& c : omega.coefficients) scaled.push_back(tidy(mu * c));
        if (const std::optional<ex> y = potential(OneForm{scaled}, x)) return IntegratedForm{*y, mu};
    }
    return std::nullopt;
}

namespace {

// ---------------------------------------------------------------------------
// First integrals of an integrable codistribution, by flows.
//
// H in echelon form is span{dx_p + sum_(q free) a_pq dx_q}; it annihilates
// z_q = d/dx_q - sum_p a_pq d/dx_p. When H is integrable these commute
// ([z_q, z_r] lies in the distribution and has no d/dx_free part, so it is 0),
// and flowing x along each z_q until x_q reaches a section value lands on
// {x_free = const}, where the pivot coordinates label the leaves: y_p(x) =
// x_p at the end of the flows is constant along every z_q, and the dy_p span H.
// This finds starts that are combinations of the echelon basis
// (d(x1 + x2 x3) = (dx1 + x2 dx3) + x3 dx2) and integrating factors
// (d(x1 exp(x2)) = exp(x2) (dx1 + x1 dx2)).

// x_p(s) solving dx_p/ds = -(alpha(s) x_p + beta(s)) with x_p(xq) = xp:
// with mu = exp(A), A' = alpha, (mu x_p)' = -mu beta.
std::optional<ex> solve_linear(const ex& alpha, const ex& beta, const ex& xp, const ex& xq, const symbol& s) {
    if (alpha.is_zero()) {
        const std::optional<ex> B = antiderivative(beta, s);
        if (!B) return std::nullopt;
        return xp - (*B - B->subs(s == xq));
    }
    const std::optional<ex> A = antiderivative(alpha, s);
    if (!A) return std::nullopt;
    if (beta.is_zero()) return xp * exp(A->subs(s == xq) - *A);
    const ex mu = exp(*A);
    const std::optional<ex> C = antiderivative(simplify(mu * beta), s);
    if (!C) return std::nullopt;
    return (mu.subs(s == xq) * xp - (*C - C->subs(s == xq))) / mu;
}

// The end point x_i == value of the flow of z_q from x to x_q = section. The
// pivot coordinates are solved one at a time, each when its equation
// dx_p/ds = -a_pq is linear in x_p and free of the unsolved others; empty
// when none is. Throws where the section is singular (log 0, 1/0).
std::optional<lst> flow_to_section(const Echelon& H, size_t q, const ex& section, const lst& x) {
    const realsymbol s("s");
    std::map<size_t, ex> solved;  // pivot column -> x_p(s)
    std::vector<size_t> open;     // rows whose pivot is not solved
    for (size_t r = 0; r < H.rows.size(); ++r) open.push_back(r);
    lst along{x.op(q) == s};
    bool progress = true;
    while (!open.empty() && progress) {
        progress = false;
        for (auto r = open.begin(); r != open.end(); ++r) {
            const size_t p = H.pivots[*r];
            const ex a = tidy(H.rows[*r][q].subs(along));
            bool coupled = false;
            for (size_t other : open) coupled = coupled || (other != *r && a.has(x.op(H.pivots[other])));
            const ex alpha = tidy(derivative(a, ex_to<symbol>(x.op(p))));
            if (coupled || alpha.has(x.op(p))) continue;
            const std::optional<ex> xs = solve_linear(alpha, tidy(a - alpha * x.op(p)), x.op(p), x.op(q), s);
            if (!xs) continue;
            solved[p] = *xs;
            along.append(x.op(p) == *xs);
            open.erase(r);
            progress = true;
            break;
        }
    }
    if (!open.empty()) return std::nullopt;
    lst end;
    for (size_t i = 0; i < x.nops(); ++i) {
        if (i == q) end.append(x.op(i) == section);
        else if (solved.count(i)) end.append(x.op(i) == solved[i].subs(s == section));
        else end.append(x.op(i) == x.op(i));
    }
    return end;
}

Row gradient_row(const ex& y, const lst& x) {
    Row out;
    for (const ex& xi : x) out.push_back(tidy(derivative(y, ex_to<symbol>(xi))));
    return out;
}

// y_p constant along every z_q, with independent differentials.
bool are_first_integrals(const std::vector<ex>& ys, const Echelon& H, const lst& x) {
    const std::vector<Row> Z = kernel(H.rows, x.nops());
    std::vector<Row> differentials;
    for (const ex& y : ys) {
        differentials.push_back(gradient_row(y, x));
        for (const Row& z : Z)
            if (!vanishes(dot(differentials.back(), z))) return false;
    }
    return generic_rank(differentials, x.nops()) == ys.size();
}

std::optional<std::vector<ex>> first_integrals(const Codistribution& H, const lst& x) {
    Echelon E;
    for (const OneForm& w : H.basis) {
        E.rows.push_back(w.coefficients);
        const auto pivot = std::find_if(w.coefficients.begin(), w.coefficients.end(), [](const ex& c) { return !c.is_zero(); });
        E.pivots.push_back(static_cast<size_t>(pivot - w.coefficients.begin()));
    }
    std::vector<ex> point(x.begin(), x.end());  // where the flows so far take x
    for (size_t q = 0; q < x.nops(); ++q) {
        if (std::find(E.pivots.begin(), E.pivots.end(), q) != E.pivots.end()) continue;
        std::optional<lst> end;
        try {
            end = flow_to_section(E, q, 0, x);
        } catch (const std::exception&) {  // singular at x_q = 0: another section
            try {
                end = flow_to_section(E, q, 1, x);
            } catch (const std::exception&) {
                return std::nullopt;
            }
        }
        if (!end) return std::nullopt;
        lst at;
        for (size_t j = 0; j < x.nops(); ++j) at.append(x.op(j) == point[j]);
        for (size_t i = 0; i < x.nops(); ++i) point[i] = end->op(i).rhs().subs(at);
    }
    std::vector<ex> ys;
    for (size_t p : E.pivots) ys.push_back(tidy(point[p]));
    if (!are_first_integrals(ys, E, x)) return std::nullopt;
    return ys;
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

OneForm lie_derivative(const OneForm& omega, const matrix& F, const lst& x) {
    const size_t n = x.nops();
    OneForm out;
    for (size_t i = 0; i < n; ++i) {
        const symbol& xi = ex_to<symbol>(x.op(i));
        ex sum = 0;
        for (size_t k = 0; k < n; ++k) {
            const symbol& xk = ex_to<symbol>(x.op(k));
            const ex Fk = F(static_cast<unsigned>(k), 0);
            if (!Fk.is_zero()) sum += Fk * derivative(omega.coefficients[i], xk);
            if (!omega.coefficients[k].is_zero()) sum += omega.coefficients[k] * derivative(Fk, xi);
        }
        out.coefficients.push_back(tidy(sum));
    }
    return out;
}

bool closed(const OneForm& omega, const lst& x) {
    const Row& w = omega.coefficients;
    for (size_t i = 0; i < w.size(); ++i)
        for (size_t j = i + 1; j < w.size(); ++j)
            if (!vanishes(derivative(w[i], ex_to<symbol>(x.op(j))) - derivative(w[j], ex_to<symbol>(x.op(i)))))
                return false;
    return true;
}

// Integrates along x_1, then x_2, ...: once y accounts for the dx_1..dx_(i-1)
// parts, closedness makes the remaining w_i - dy/dx_i free of x_1..x_(i-1).
std::optional<ex> potential(const OneForm& omega, const lst& x) {
    if (!closed(omega, x)) return std::nullopt;
    ex y = 0;
    for (size_t i = 0; i < x.nops(); ++i) {
        const symbol& xi = ex_to<symbol>(x.op(i));
        const ex rest = tidy(omega.coefficients[i] - derivative(y, xi));
        if (rest.is_zero()) continue;
        const std::optional<ex> part = antiderivative(rest, xi);
        if (!part) return std::nullopt;
        y += *part;
    }
    y = simplify_nonsmooth(y);
    for (size_t i = 0; i < x.nops(); ++i)
        if (!vanishes(derivative(y, ex_to<symbol>(x.op(i))) - omega.coefficients[i])) return std::nullopt;
    return y;
}

std::string to_text(const OneForm& omega, const lst& x) {
    std::string out;
    for (size_t i = 0; i < omega.coefficients.size(); ++i) {
        const ex& c = omega.coefficients[i];
        if (c.is_zero()) continue;
        const std::string d = "d" + to_text(x.op(i));
        const std::string term = c.is_equal(1) ? d : c.is_equal(-1) ? "-" + d : "(" + to_text(c) + ")*" + d;
        out += (out.empty() ? "" : " + ") + term;
    }
    return out.empty() ? "0" : out;
}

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
