#include "symbolic/factor_set.hpp"

#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/definition.hpp"
#include "symbolic/expression_size.hpp"
#include "symbolic/function_algebra.hpp"
#include "symbolic/positivity.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <set>
#include <unordered_map>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// The non-polynomial parts of an expression (function calls, roots,
// definitions, constants) replaced by symbols, so that normal() and factor()
// see a rational function (GiNaC's factor() leaves anything else as it is).
// Atoms are known by canonical text: equal atoms, one symbol.
class Atoms {
public:
    ex replace(const ex& e) {
        if (is_a<symbol>(e)) return e;
        if (is_a<numeric>(e) && ex_to<numeric>(e).is_rational()) return e;
        if (is_a<add>(e) || is_a<mul>(e)) {
            exvector ops;
            for (size_t i = 0; i < e.nops(); ++i) ops.push_back(replace(e.op(i)));
            return is_a<add>(e) ? ex(add(ops)) : ex(mul(ops));
        }
        if (is_a<power>(e) && is_a<numeric>(e.op(1)) && ex_to<numeric>(e.op(1)).is_integer())
            return pow(replace(e.op(0)), e.op(1));
        const std::string key = to_text(e);
        const auto found = symbols_.find(key);
        if (found != symbols_.end()) return found->second;
        const symbol s;
        symbols_.emplace(key, s);
        back_[s] = e;
        return s;
    }
    ex restore(const ex& e) const { return back_.empty() ? e : e.subs(back_, subs_options::no_pattern); }

private:
    std::map<std::string, ex> symbols_;
    exmap back_;
};

// Between p and -p (both expanded), the one whose canonical text is shorter
// or, equally long, smaller.
bool minus_is_canonical(const ex& p, const ex& minus) {
    const std::string a = to_text(p), b = to_text(minus);
    return b.size() < a.size() || (b.size() == a.size() && b < a);
}

// normal_factor of a polynomial in the atoms' symbols.
NormalFactor normal_of(const ex& polynomial, const Atoms& atoms) {
    const ex expanded = polynomial.expand();
    if (is_a<numeric>(expanded)) return {1, ex_to<numeric>(expanded)};
    numeric content = 1;
    if (is_a<add>(expanded)) {
        const ex c = expanded.integer_content();
        if (is_a<numeric>(c) && !c.is_zero()) content = ex_to<numeric>(c);
    } else if (is_a<mul>(expanded)) {  // a monomial: its coefficient
        for (size_t i = 0; i < expanded.nops(); ++i)
            if (is_a<numeric>(expanded.op(i))) content = ex_to<numeric>(expanded.op(i));
    }
    const ex primitive = atoms.restore((expanded / content).expand());
    const ex minus = atoms.restore((-expanded / content).expand());
    if (minus_is_canonical(primitive, minus)) return {minus, -content};
    return {primitive, content};
}

// The factors of a factor() result with their exponents (numbers into `constant`).
void pieces_of(const ex& f, int exponent, numeric& constant, std::vector<std::pair<ex, int>>& out) {
    if (is_a<numeric>(f)) {
        constant *= ex_to<numeric>(f).power(exponent);
    } else if (is_a<mul>(f)) {
        for (size_t i = 0; i < f.nops(); ++i) pieces_of(f.op(i), exponent, constant, out);
    } else if (is_a<power>(f) && is_a<numeric>(f.op(1)) && ex_to<numeric>(f.op(1)).is_integer()) {
        pieces_of(f.op(0), exponent * ex_to<numeric>(f.op(1)).to_int(), constant, out);
    } else {
        out.emplace_back(f, exponent);
    }
}

bool has_definition(const ex& e) {
    if (is_exactly_a<definition>(e)) return true;
    for (size_t i = 0; i < e.nops(); ++i)
        if (has_definition(e.op(i))) return true;
    return false;
}

// reduce_trig() with definitions as atoms: has() and subs() see through a
// definition (symbolic/definition.hpp), which would write it out and walk
// its whole tree; the identity is applied to what the expression itself says.
struct HideDefinitions : map_function {
    exmap back;
    std::map<const void*, ex> hidden;
    ex operator()(const ex& e) override {
        if (!is_exactly_a<definition>(e)) return e.nops() ? e.map(*this) : e;
        const void* id = ex_to<definition>(e).identity();
        const auto found = hidden.find(id);
        if (found != hidden.end()) return found->second;
        const symbol s;
        hidden.emplace(id, s);
        back[s] = e;
        return s;
    }
};

ex reduced_trig(const ex& e) {
    if (!has_definition(e)) return reduce_trig(e);
    HideDefinitions hide;
    const ex hidden = hide(e);
    const ex reduced = reduce_trig(hidden);
    return reduced.is_equal(hidden) ? e : reduced.subs(hide.back, subs_options::no_pattern);
}

// A piece of e with its exponent in e, summed over its occurrences: a piece
// whose exponents sum to 0 cancels (x1/x1 after sin^2 + cos^2 = 1).
struct Piece {
    ex factor;
    numeric exponent = 0;
};
using Pieces = std::map<std::string, Piece>;  // by the normal form of the piece modulo sin^2 + cos^2 = 1

void add_piece(const ex& f, const numeric& k, Pieces& out) {
    Piece& p = out[to_text(normal_factor(reduced_trig(f)).factor)];
    if (p.exponent.is_zero() && p.factor.is_zero()) p.factor = f;
    p.exponent += k;
}

// The pieces whose zeros are the zeros and poles of e: the factors of every
// sum (in their normal form), the bases of powers, the arguments of |.|, the
// atoms, each with its exponent. A sum is reduced modulo sin^2 + cos^2 = 1
// before it is factored; a factor of the reduced sum that is the reduction of
// a factor of the sum as written is kept as written.
void zero_pieces(const ex& e, const numeric& k, const lst& values, Pieces& out) {
    if (is_a<numeric>(e)) return;
    if (is_a<mul>(e)) {
        for (size_t i = 0; i < e.nops(); ++i) zero_pieces(e.op(i), k, values, out);
    } else if (is_a<power>(e) && is_a<numeric>(e.op(1))) {
        zero_pieces(e.op(0), k * ex_to<numeric>(e.op(1)), values, out);
    } else if (is_ex_the_function(e, abs)) {
        zero_pieces(e.op(0), k, values, out);
    } else if (is_a<add>(e)) {
        const ex reduced = reduced_trig(e);
        const Factorization r = factorize(reduced);
        // The sum as written is factored only to show a factor that may
        // vanish in the spec's form (factoring it costs as much again).
        bool shown = false;
        for (const auto& [f, j] : r.factors) shown = shown || (is_a<add>(f) && !never_zero(f, values));
        std::vector<std::pair<ex, int>> as_written;
        if (shown && !reduced.is_equal(e)) as_written = factorize(e).factors;
        for (const auto& [f, j] : r.factors) {
            if (!is_a<add>(f)) {
                zero_pieces(f, k * j, values, out);
                continue;
            }
            ex piece = f;
            for (const auto& [g, i] : as_written)
                if (is_a<add>(g) && to_text(normal_factor(reduced_trig(g)).factor) == to_text(f)) piece = g;
            add_piece(piece, k * j, out);
        }
    } else {
        add_piece(e, k, out);
    }
}

// The value of a factor without states at the parameters, when they all have one.
std::optional<numeric> constant_value(const ex& c, const lst& values) {
    exmap exact;
    for (const ex& v : values)
        if (is_a<relational>(v) && is_a<numeric>(v.rhs()))
            exact[v.lhs()] = ex_to<numeric>(v.rhs()).is_rational() ? ex_to<numeric>(v.rhs())
                                                                    : exact_decimal(ex_to<numeric>(v.rhs()).to_double());
    try {
        const ex value = c.subs(exact, subs_options::no_pattern).evalf();
        if (is_a<numeric>(value) && ex_to<numeric>(value).is_real()) return ex_to<numeric>(value);
    } catch (const std::exception&) {  // undefined at the parameters: no value
    }
    return std::nullopt;
}

// The pieces sorted into the set, the dropped and the vanishing constants.
FactorSet classify(const Pieces& pieces, const lst& x, const lst& values) {
    FactorSet set;
    for (const auto& [key, piece] : pieces) {
        const ex& p = piece.factor;
        if (piece.exponent.is_zero()) {
            if (depends_on(p, x)) set.dropped.push_back({p, "cancels: it divides the numerator and the denominator alike"});
            continue;
        }
        if (!depends_on(p, x)) {
            if (is_a<numeric>(p)) continue;
            const auto value = constant_value(p, values);
            if (!value) continue;  // a symbol without a value (a gain): not the model's to judge
            const bool zero = value->is_zero() || (!value->is_rational() && std::fabs(value->to_double()) < 1e-12 &&
                                                   !never_zero(p, values));
            if (zero) set.vanishing_constants.push_back(p);
            else if (is_a<add>(without_definitions(p)))  // a sum can vanish at some values: say it does not at these
                set.dropped.push_back({p, fmt::format("does not depend on the states: {:.6g} at the spec's parameters",
                                                      value->to_double())});
            continue;
        }
        if (auto reason = never_zero(p, values)) {
            set.dropped.push_back({p, *reason});
            continue;
        }
        const ex reduced = reduced_trig(p);
        if (!reduced.is_equal(p))
            if (auto reason = never_zero(reduced, values)) {
                set.dropped.push_back({p, "with sin^2 + cos^2 = 1 it is " + to_text(reduced) + ": " + *reason});
                continue;
            }
        set.factors.push_back({p, describe(p, x)});
    }
    return set;
}

std::set<std::string> keys_of(const std::vector<SingularFactor>& factors) {
    std::set<std::string> keys;
    for (const SingularFactor& f : factors) keys.insert(to_text(f.factor));
    return keys;
}

void sort_set(FactorSet& set) {
    std::sort(set.factors.begin(), set.factors.end(), [](const SingularFactor& a, const SingularFactor& b) {
        return a.description != b.description ? a.description < b.description : canonical_less(a.factor, b.factor);
    });
    std::sort(set.dropped.begin(), set.dropped.end(),
              [](const DroppedFactor& a, const DroppedFactor& b) { return canonical_less(a.factor, b.factor); });
    std::sort(set.vanishing_constants.begin(), set.vanishing_constants.end(), canonical_less);
}

// Expressions with definitions written out are bounded: a mass matrix's
// solved intermediates can be large, and factoring them would cost more
// than the whole analysis. Past this, the definitions stay atoms.
constexpr size_t kLargestExpansion = 4000;
// Nor is a written-out expression factored whose total degree in its atoms
// (functions and symbols) passes this: definitions that square the one
// before (d_k = sin(d_(k-1)) + d_(k-1)^2) reach degree 2^k in few nodes, and
// GiNaC's factor() runs for minutes on them.
constexpr long kLargestExpansionDegree = 16;

// An upper bound of the total degree of e as a polynomial in the states and
// the functions (parameters are coefficients), its definitions written out;
// memoized by node.
class DegreeBound {
public:
    explicit DegreeBound(const lst& x) : x_(x) {}
    long of(const ex& e) {
        if (is_a<numeric>(e)) return 0;
        if (is_a<symbol>(e)) return x_.has(e) ? 1 : 0;
        if (is_a<function>(e)) return 1;
        const void* key = is_exactly_a<definition>(e) ? ex_to<definition>(e).identity() : &ex_to<basic>(e);
        if (const auto found = known_.find(key); found != known_.end()) return found->second;
        long d = 1;
        if (is_exactly_a<definition>(e)) {
            d = of(ex_to<definition>(e).expression());
        } else if (is_a<add>(e)) {
            d = 0;
            for (size_t i = 0; i < e.nops(); ++i) d = std::max(d, of(e.op(i)));
        } else if (is_a<mul>(e)) {
            d = 0;
            for (size_t i = 0; i < e.nops(); ++i) d = std::min(d + of(e.op(i)), 1L << 40);
        } else if (is_a<power>(e) && is_a<numeric>(e.op(1)) && ex_to<numeric>(e.op(1)).is_integer()) {
            d = std::min(std::labs(ex_to<numeric>(e.op(1)).to_long()) * of(e.op(0)), 1L << 40);
        }
        known_.emplace(key, d);
        alive_.push_back(e);
        return d;
    }

private:
    const lst& x_;
    std::unordered_map<const void*, long> known_;
    std::vector<ex> alive_;
};

// A factor that is a definition (or has one) is replaced by the factors of
// its expression written out, unless that is one factor not already in the
// set, with no constant beside it: D = x1*(beta - 2*sigma) is the set x1 = 0,
// but L = L1 + L0*a/(a + x1) stays L = 0 (its pole x1 = -a is in the set).
// `single_piece`: e has one factor with states, which is then the whole.
FactorSet with_definitions_expanded(FactorSet set, const ex& e, bool single_piece, const lst& x, const lst& values) {
    bool any = false;
    for (const SingularFactor& f : set.factors) any = any || has_definition(f.factor);
    if (!any || tree_size(e, kLargestExpansion, Definitions::written_out) > kLargestExpansion ||
        DegreeBound(x).of(e) > kLargestExpansionDegree)
        return set;
    // Written out as a whole, factors of the numerator and the denominator
    // may cancel: then the written-out set is the set. (With one piece the
    // whole is that piece, written out below.)
    const FactorSet whole = single_piece ? FactorSet() : zero_set(without_definitions(e), x, values);
    std::set<std::string> expanded_keys;
    FactorSet out;
    out.dropped = set.dropped;
    out.vanishing_constants = set.vanishing_constants;
    for (const SingularFactor& f : set.factors) {
        if (!has_definition(f.factor)) {
            expanded_keys.insert(to_text(f.factor));
            out.factors.push_back(f);
            continue;
        }
        const FactorSet own = zero_set(without_definitions(f.factor), x, values);
        size_t new_factors = 0;
        for (const auto& k : keys_of(own.factors)) {
            expanded_keys.insert(k);
            bool known = false;
            for (const SingularFactor& other : set.factors) known = known || to_text(other.factor) == k;
            new_factors += known ? 0 : 1;
        }
        // One factor of its own (its poles, if any, already in the set) and
        // no constant written out: the name says it (L = 0).
        if (new_factors == 1 && own.dropped.empty() && own.vanishing_constants.empty()) {
            out.factors.push_back(f);
        } else {
            out.factors.insert(out.factors.end(), own.factors.begin(), own.factors.end());
            for (const DroppedFactor& d : own.dropped)
                out.dropped.push_back({d.factor, d.reason + "; a factor of " + to_text(f.factor) + " with its definitions written out"});
            if (own.factors.empty() && own.dropped.empty())
                out.dropped.push_back({f.factor, "written out, " + to_text(without_definitions(f.factor)) + " has no factor that can vanish"});
        }
    }
    if (!single_piece && keys_of(whole.factors) != expanded_keys) return whole;
    // Written out, a definition's factors may repeat a factor already there.
    std::set<std::string> seen;
    std::vector<SingularFactor> unique;
    for (const SingularFactor& f : out.factors)
        if (seen.insert(to_text(f.factor)).second) unique.push_back(f);
    out.factors = unique;
    return out;
}

}  // namespace

NormalFactor normal_factor(const ex& p) {
    Atoms atoms;
    const ex polynomial = atoms.replace(p);
    if (!is_a<add>(polynomial) && !is_a<mul>(polynomial) && !is_a<numeric>(polynomial)) return {p, 1};
    return normal_of(polynomial, atoms);
}

Factorization factorize(const ex& e) {
    Atoms atoms;
    const ex rational = atoms.replace(e);
    ex nd = lst{rational, 1};
    try {
        nd = rational.normal().numer_denom();
    } catch (const std::exception&) {  // a division by zero inside: take e as it is
    }
    Factorization out;
    std::map<std::string, std::pair<ex, int>> merged;
    for (int part = 0; part < 2; ++part) {
        ex factored = nd.op(part);
        try {
            factored = factor(factored);
        } catch (const std::exception&) {
        }
        std::vector<std::pair<ex, int>> pieces;
        numeric constant = 1;
        pieces_of(factored, part == 0 ? 1 : -1, constant, pieces);
        out.constant *= constant;
        for (const auto& [piece, k] : pieces) {
            const NormalFactor n = normal_of(piece, atoms);
            out.constant *= n.scale.power(k);
            if (is_a<numeric>(n.factor)) continue;
            auto& entry = merged[to_text(n.factor)];
            entry.first = n.factor;
            entry.second += k;
        }
    }
    for (const auto& [key, entry] : merged)  // std::map: in key order
        if (entry.second != 0) out.factors.push_back(entry);
    return out;
}

FactorSet zero_set(const ex& e, const lst& x, const lst& parameter_values) {
    // Factor by factor: a determinant is often a product of many factors
    // (one per output of a chain), and expanding the whole product
    // multiplies them out, which grows exponentially with their number.
    Pieces pieces;
    zero_pieces(simplify_nonsmooth(e), 1, parameter_values, pieces);
    size_t with_states = 0;
    for (const auto& [key, piece] : pieces) with_states += depends_on(piece.factor, x) ? 1 : 0;
    FactorSet set = with_definitions_expanded(classify(pieces, x, parameter_values), e, with_states == 1, x, parameter_values);
    sort_set(set);
    return set;
}

std::optional<LinearFactor> linear_in_one_state(const ex& factor, const lst& x) {
    // Written out, a factor through definitions that use each other several
    // times is far from linear, and substituting into it would build every
    // path through them.
    if (tree_size(factor, kLargestExpansion, Definitions::written_out) > kLargestExpansion) return std::nullopt;
    for (const ex& s : x) {
        if (!factor.has(s)) continue;
        try {
            const ex rest = factor.subs(s == 0);  // throws where the factor has a pole at s = 0
            if (depends_on(rest, x)) continue;     // before the derivative, which costs more
            const ex slope = simplify(derivative(factor, ex_to<symbol>(s)));
            if (!depends_on(slope, x) && !slope.is_zero()) return LinearFactor{s, slope, rest};
        } catch (const std::exception&) {  // not linear in s: the next state
        }
    }
    return std::nullopt;
}

std::string describe(const ex& factor, const lst& x) {
    // A factor linear in exactly one state reads better solved for it.
    if (const auto linear = linear_in_one_state(factor, x))
        return to_text(linear->state) + " = " + to_text(simplify(-linear->rest / linear->slope));
    return to_text(factor) + " = 0";
}

}  // namespace ctrlgen
