#include "emit/printed_form.hpp"

#include "symbolic/definition.hpp"

#include "symbolic/canonical.hpp"
#include "symbolic/double_range.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <unordered_map>
#include <vector>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// Within one printed_form() call, parameters_only() and evaluation_cost() of
// a subexpression are computed once: the rewriting asks them of every node
// and of every candidate, each a walk of the whole subtree, which made the
// emission quadratic in the depth of the expressions. Keyed by the node,
// which the memo keeps alive so that no address is reused for another.
struct Memo {
    const std::set<std::string>* parameters = nullptr;
    std::unordered_map<const basic*, bool> only;
    std::unordered_map<const basic*, int> cost;
    // Canonical keys of the polynomial forms' atoms, by value: expand()
    // makes new nodes for the same atoms at every node it is asked about.
    std::unordered_map<ex, std::string, std::hash<ex>, ex_is_equal> key;
    std::vector<ex> alive;
};
Memo* active_memo = nullptr;

Memo* memo_for(const std::set<std::string>& parameters) {
    return active_memo && active_memo->parameters == &parameters ? active_memo : nullptr;
}

// Makes a memo the active one for a scope.
class ActiveMemo {
public:
    explicit ActiveMemo(const std::set<std::string>& parameters) : outer_(active_memo) {
        memo_.parameters = &parameters;
        active_memo = &memo_;
    }
    ~ActiveMemo() { active_memo = outer_; }
    ActiveMemo(const ActiveMemo&) = delete;
    ActiveMemo& operator=(const ActiveMemo&) = delete;

private:
    Memo memo_;
    Memo* outer_;
};

bool uncached_parameters_only(const ex& e, const std::set<std::string>& parameters) {
    if (is_a<numeric>(e)) return true;
    if (is_a<symbol>(e)) return parameters.count(ex_to<symbol>(e).get_name()) > 0;
    if (is_a<relational>(e) || e.nops() == 0) return false;
    for (size_t i = 0; i < e.nops(); ++i)
        if (!parameters_only(e.op(i), parameters)) return false;
    return true;
}

int uncached_evaluation_cost(const ex& e, const std::set<std::string>& parameters);

// f(e, parameters), from the active memo's `table` when there is one.
template <class Value, class Compute>
Value memoized(std::unordered_map<const basic*, Value> Memo::*table, const ex& e, const std::set<std::string>& parameters,
               Compute compute) {
    Memo* memo = e.nops() > 0 ? memo_for(parameters) : nullptr;
    if (!memo) return compute(e, parameters);
    auto& known = memo->*table;
    const basic* key = &ex_to<basic>(e);
    if (const auto it = known.find(key); it != known.end()) return it->second;
    const Value result = compute(e, parameters);
    memo->alive.push_back(e);
    known.emplace(key, result);
    return result;
}

}  // namespace

bool parameters_only(const ex& e, const std::set<std::string>& parameters) {
    return memoized(&Memo::only, e, parameters, uncached_parameters_only);
}

int evaluation_cost(const ex& e, const std::set<std::string>& parameters) {
    return memoized(&Memo::cost, e, parameters, uncached_evaluation_cost);
}

namespace {

int uncached_evaluation_cost(const ex& e, const std::set<std::string>& parameters) {
    // A definition is computed once, where it is defined: an atom here.
    if (parameters_only(e, parameters) || is_a<symbol>(e) || is_exactly_a<definition>(e)) return 0;
    int cost = 0;
    if (is_a<add>(e)) {
        for (size_t i = 0; i < e.nops(); ++i) cost += evaluation_cost(e.op(i), parameters) + (i ? 1 : 0);
        return cost;
    }
    if (is_a<mul>(e)) {
        int factors = 0;
        ex last;  // the last factor that is not a constant
        bool constant = false, number_only = true, sum = false;
        for (size_t i = 0; i < e.nops(); ++i) {
            const ex& f = e.op(i);
            if (parameters_only(f, parameters)) {
                constant = constant || !f.is_equal(-1);
                number_only = number_only && is_a<numeric>(f);
                continue;
            }
            sum = sum || is_a<add>(f);
            ++factors;
            last = f;
            // x^-k is a division by x^k: one operation like a product.
            if (is_a<power>(f) && is_a<numeric>(f.op(1)) && ex_to<numeric>(f.op(1)).is_negative())
                cost += evaluation_cost(pow(f.op(0), -f.op(1)), parameters);
            else cost += evaluation_cost(f, parameters);
        }
        // A number times a sum goes into the sum's terms when printed (GiNaC
        // keeps it outside: 1/2 (a x + b y)), where it combines with their constants.
        if (number_only && sum) constant = false;
        // -1/x is a division as 1/x is (the sign is free: a - b): the cost of
        // a sum must not depend on which of S and -S GiNaC holds, which
        // follows its term order.
        const bool lone_division = factors == 1 && !constant && is_a<power>(last) && is_a<numeric>(last.op(1)) &&
                                   ex_to<numeric>(last.op(1)).is_negative();
        return cost + factors - 1 + (constant ? 1 : 0) + (lone_division ? 1 : 0);
    }
    if (is_a<power>(e) && is_a<numeric>(e.op(1))) {
        const numeric k = ex_to<numeric>(e.op(1));
        const int base = evaluation_cost(e.op(0), parameters);
        if (k.is_pos_integer()) return base + static_cast<int>(std::min<long>(k.to_long() - 1, 8));
        if (k.is_integer()) return base + 1 + static_cast<int>(std::min<long>(-k.to_long() - 1, 8));
        return base + 2;
    }
    for (size_t i = 0; i < e.nops(); ++i) cost += evaluation_cost(e.op(i), parameters);
    return cost + 1;
}

// An upper bound of the number of terms expand(e) has, to skip expansions
// that would blow up.
double expanded_terms(const ex& e) {
    if (is_a<add>(e)) {
        double n = 0;
        for (size_t i = 0; i < e.nops(); ++i) n += expanded_terms(e.op(i));
        return n;
    }
    if (is_a<mul>(e)) {
        double n = 1;
        for (size_t i = 0; i < e.nops(); ++i) n *= expanded_terms(e.op(i));
        return n;
    }
    if (is_a<power>(e) && is_a<numeric>(e.op(1)) && ex_to<numeric>(e.op(1)).is_pos_integer())
        return std::pow(expanded_terms(e.op(0)), ex_to<numeric>(e.op(1)).to_double());
    return 1;
}

// sign_free_key(e), once per distinct atom in a printed_form() call: the
// polynomial forms of many nodes share their atoms. Up to sign: GiNaC gives
// a sum inside a product the sign its term order prefers, so a choice keyed
// on the sum's own key (the atom most terms share, on a tie; the sum to
// distribute into, on a tie) followed the run and printed the same algebra
// in two byte forms.
std::string canonical_key(const ex& e) {
    Memo* memo = active_memo;
    if (!memo || e.nops() == 0) return sign_free_key(e);
    if (const auto it = memo->key.find(e); it != memo->key.end()) return it->second;
    std::string key = sign_free_key(e);
    memo->key.emplace(e, key);
    return key;
}

// A term of an expanded sum: its parameter factor times powers of atoms.
struct Monomial {
    ex coefficient = 1;
    std::map<std::string, std::pair<ex, long>> powers;  // canonical key -> (atom, exponent)
};

Monomial monomial(const ex& term, const std::set<std::string>& parameters) {
    Monomial m;
    const ex factors = is_a<mul>(term) ? term : lst{term};
    for (size_t i = 0; i < factors.nops(); ++i) {
        const ex& f = factors.op(i);
        if (parameters_only(f, parameters)) {
            m.coefficient *= f;
            continue;
        }
        ex atom = f;
        long k = 1;
        if (is_a<power>(f) && is_a<numeric>(f.op(1)) && ex_to<numeric>(f.op(1)).is_pos_integer()) {
            atom = f.op(0);
            k = ex_to<numeric>(f.op(1)).to_long();
        }
        auto& entry = m.powers[canonical_key(atom)];
        entry.first = atom;
        entry.second += k;
    }
    return m;
}

ex rebuilt(const Monomial& m) {
    ex e = m.coefficient;
    for (const auto& [key, p] : m.powers) e *= pow(p.first, p.second);
    return e;
}

// Greedy multivariate Horner: factor out the atom most terms share (ties by
// canonical key), to the lowest power they have it in, and recurse.
ex horner(const std::vector<Monomial>& terms) {
    std::map<std::string, int> count;
    for (const Monomial& m : terms)
        for (const auto& [key, p] : m.powers) ++count[key];
    std::string best;
    int most = 1;
    for (const auto& [key, n] : count)
        if (n > most) most = n, best = key;
    if (best.empty()) {
        ex sum = 0;
        for (const Monomial& m : terms) sum += rebuilt(m);
        return sum;
    }
    long lowest = 0;
    ex atom;
    for (const Monomial& m : terms) {
        const auto it = m.powers.find(best);
        if (it == m.powers.end()) continue;
        if (lowest == 0 || it->second.second < lowest) lowest = it->second.second;
        atom = it->second.first;
    }
    std::vector<Monomial> with, without;
    for (Monomial m : terms) {
        const auto it = m.powers.find(best);
        if (it == m.powers.end()) {
            without.push_back(std::move(m));
            continue;
        }
        if ((it->second.second -= lowest) == 0) m.powers.erase(it);
        with.push_back(std::move(m));
    }
    ex e = pow(atom, lowest) * horner(with);
    if (!without.empty()) e += horner(without);
    return e;
}

// The polynomial form of e (numerator expanded, in Horner form; divisions kept
// outside), or e itself when expanding would blow up or there is no sum.
ex polynomial_form(const ex& e, const std::set<std::string>& parameters) {
    ex numerator = 1, denominator = 1;
    const ex factors = is_a<mul>(e) ? e : lst{e};
    for (size_t i = 0; i < factors.nops(); ++i) {
        const ex& f = factors.op(i);
        if (is_a<power>(f) && is_a<numeric>(f.op(1)) && ex_to<numeric>(f.op(1)).is_negative() && !parameters_only(f, parameters))
            denominator *= f;
        else numerator *= f;
    }
    if (expanded_terms(numerator) > 48) return e;
    const ex expanded = expand(numerator);
    if (!is_a<add>(expanded)) return e;
    std::vector<Monomial> terms;
    for (size_t i = 0; i < expanded.nops(); ++i) terms.push_back(monomial(expanded.op(i), parameters));
    return horner(terms) * denominator;
}

// The product with its parameter factor moved into one of its sums, and on
// into the terms' own sums, when that is cheaper: (4/N) (N a x - (b - k x) y)
// = 4 a x - ((4 b/N) - (4 k/N) x) y. The product as it is otherwise.
ex distributed(const ex& product, const std::set<std::string>& parameters) {
    if (!is_a<mul>(product)) return product;
    ex fixed = 1, rest = 1;
    std::vector<ex> sums;
    for (size_t i = 0; i < product.nops(); ++i) {
        const ex& f = product.op(i);
        if (parameters_only(f, parameters)) fixed *= f;
        else if (is_a<add>(f)) sums.push_back(f);
        else rest *= f;
    }
    if (fixed.is_equal(1) || fixed.is_equal(-1) || sums.empty()) return product;
    // Canonical order, not GiNaC's, and blind to the sign GiNaC chose for each sum.
    std::sort(sums.begin(), sums.end(), [](const ex& a, const ex& b) { return canonical_key(a) < canonical_key(b); });
    ex best = product;
    int cost = evaluation_cost(product, parameters);
    for (size_t k = 0; k < sums.size(); ++k) {
        ex sum = 0;
        for (size_t i = 0; i < sums[k].nops(); ++i) sum += distributed(fixed * sums[k].op(i), parameters);
        ex candidate = sum * rest;
        for (size_t j = 0; j < sums.size(); ++j)
            if (j != k) candidate *= sums[j];
        const int c = evaluation_cost(candidate, parameters);
        if (c < cost) best = candidate, cost = c;
    }
    return best;
}

// The parameter parts (a product's constant factor, a sum's constant terms)
// in lowest terms when that is shorter: fewer operations where the
// parameters are loaded at run time, the same where they are folded.
struct LowestTerms : map_function {
    const std::set<std::string>& parameters;
    explicit LowestTerms(const std::set<std::string>& p) : parameters(p) {}
    ex lowest(const ex& constant) const {
        if (!is_a<add>(constant) && !is_a<mul>(constant)) return constant;
        const ex n = normal(constant);
        return evaluation_cost(n, {}) < evaluation_cost(constant, {}) ? n : constant;
    }
    ex operator()(const ex& e) override {
        if (parameters_only(e, parameters)) return lowest(e);
        if (!is_a<add>(e) && !is_a<mul>(e)) return e.map(*this);
        ex fixed = is_a<add>(e) ? 0 : 1, rest = fixed;
        for (size_t i = 0; i < e.nops(); ++i) {
            const ex& part = e.op(i);
            const bool constant = parameters_only(part, parameters);
            if (is_a<add>(e)) (constant ? fixed : rest) += constant ? part : (*this)(part);
            else (constant ? fixed : rest) *= constant ? part : (*this)(part);
        }
        return is_a<add>(e) ? lowest(fixed) + rest : lowest(fixed) * rest;
    }
};

// The factors every term of a sum has, pulled out: a*b*x + a*b^2*y ->
// a*b*(x + b*y). GiNaC's collect_common_factors does this too, but which
// factor it takes follows the order of the terms, which follows GiNaC's hash
// values, which follow addresses: the generated bytes changed with the build
// and the run. Here a factor is known by its canonical key. Numbers stay in
// their terms: the rational content of decimal coefficients is a tiny number
// times huge integers (8e-51 * 1.2e50 ...), outside float's range.
ex common_factors(const ex& sum) {
    struct Factor {
        ex base;
        numeric exponent;
        size_t terms = 0;
    };
    std::map<std::string, Factor> common;
    for (size_t t = 0; t < sum.nops(); ++t) {
        const ex& term = sum.op(t);
        const ex factors = is_a<mul>(term) ? term : lst{term};
        std::map<std::string, std::pair<ex, numeric>> own;
        for (size_t i = 0; i < factors.nops(); ++i) {
            const ex& f = factors.op(i);
            if (is_a<numeric>(f)) continue;
            const bool integer_power = is_a<power>(f) && is_a<numeric>(f.op(1)) && ex_to<numeric>(f.op(1)).is_integer();
            const ex base = integer_power ? f.op(0) : f;
            const numeric exponent = integer_power ? ex_to<numeric>(f.op(1)) : numeric(1);
            auto& entry = own[canonical_key(base)];
            entry.first = base;
            entry.second = entry.second + exponent;
        }
        for (const auto& [key, f] : own) {
            auto it = common.find(key);
            if (t == 0) {
                common.emplace(key, Factor{f.first, f.second, 1});
            } else if (it != common.end() && it->second.terms == t) {
                // The exponent nearest zero of the same sign; none across signs.
                const numeric& e = it->second.exponent;
                if ((e > 0) != (f.second > 0)) continue;
                it->second.exponent = e > 0 ? std::min(e, f.second) : std::max(e, f.second);
                it->second.terms = t + 1;
            }
        }
    }
    ex factor = 1;
    for (const auto& [key, f] : common)
        if (f.terms == sum.nops()) factor *= pow(f.base, f.exponent);
    if (factor.is_equal(ex(1))) return sum;
    ex rest = 0;
    for (size_t t = 0; t < sum.nops(); ++t) rest += sum.op(t) / factor;
    return factor * rest;
}

struct PrintedForm : map_function {
    const std::set<std::string>& parameters;
    // Each node rewritten once, however often it occurs (an expression is a
    // graph: a derivative shares its factors many times); by address, with
    // the nodes kept alive so that no address is reused.
    std::unordered_map<const basic*, ex> done;
    std::vector<ex> alive;
    explicit PrintedForm(const std::set<std::string>& p) : parameters(p) {}
    ex operator()(const ex& e) override {
        if (e.nops() == 0) return rewritten(e);
        const basic* key = &ex_to<basic>(e);
        if (const auto found = done.find(key); found != done.end()) return found->second;
        const ex result = rewritten(e);
        alive.push_back(e);
        done.emplace(key, result);
        return result;
    }
    ex rewritten(const ex& e) {
        if (parameters_only(e, parameters)) return e;
        const ex mapped = e.map(*this);
        if (!is_a<add>(mapped) && !is_a<mul>(mapped)) return mapped;
        // The cheapest; on a tie the earlier, closer to the derivation's form.
        ex best = mapped;
        int cost = evaluation_cost(mapped, parameters);
        for (const ex& candidate : {is_a<add>(mapped) ? common_factors(mapped) : distributed(mapped, parameters),
                                    polynomial_form(mapped, parameters)}) {
            const int c = evaluation_cost(candidate, parameters);
            if (c < cost) best = candidate, cost = c;
        }
        return best;
    }
};

}  // namespace

ex printed_form(const ex& e, const std::set<std::string>& parameters) {
    const ActiveMemo memo(parameters);
    PrintedForm form(parameters);
    LowestTerms lowest(parameters);
    const ex printed = lowest(form(e));
    // A rewrite multiplies numbers (1e300 (x + 1e10 y) expanded): one that
    // takes a number out of double's range, where e's are inside, is not
    // taken; the pipeline has checked e's (generated_numbers.hpp).
    if (number_outside_double(printed) && !number_outside_double(e)) return e;
    return printed;
}

}  // namespace ctrlgen
