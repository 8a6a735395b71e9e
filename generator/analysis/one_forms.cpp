// One-forms on the state space: Lie derivatives, closedness, potentials, integrating
// factors, and the first integrals of an integrable codistribution. The flatness
// analysis (flatness.cpp) integrates its chain starts with these; they know nothing
// of chains or inputs.
#include "analysis/flatness.hpp"

#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/function_algebra.hpp"
#include "symbolic/zero_test.hpp"

#include <algorithm>
#include <map>

namespace ctrlgen {

using namespace GiNaC;

namespace {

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

}  // namespace

// The coefficients of dy.
Row gradient_row(const ex& y, const lst& x) {
    Row out;
    for (const ex& xi : x) out.push_back(tidy(derivative(y, ex_to<symbol>(xi))));
    return out;
}

namespace {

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

}  // namespace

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

}  // namespace ctrlgen
