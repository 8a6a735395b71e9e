#include "symbolic/calculus.hpp"

#include "symbolic/definition.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <cctype>
#include <string>

#include <unordered_map>
#include <unordered_set>
#include <stdexcept>
#include <vector>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// sign(c) for a real numeric c, exact.
int numeric_sign(const numeric& c) { return c.is_zero() ? 0 : (c.is_positive() ? 1 : -1); }

// The numeric factor of a product (1 when there is none).
numeric coefficient_of(const ex& e) {
    if (is_exactly_a<numeric>(e)) return ex_to<numeric>(e);
    if (is_exactly_a<mul>(e)) {
        const ex last = e.op(e.nops() - 1);
        if (is_exactly_a<numeric>(last)) return ex_to<numeric>(last);
    }
    return numeric(1);
}

ex sign_eval(const ex& arg) {
    if (is_exactly_a<numeric>(arg) && ex_to<numeric>(arg).is_real())
        return numeric_sign(ex_to<numeric>(arg));
    if (arg.info(info_flags::positive)) return 1;
    if (arg.info(info_flags::negative)) return -1;
    if (is_ex_the_function(arg, sign)) return arg;
    const numeric c = coefficient_of(arg);
    if (c.is_real() && !c.is_equal(numeric(1)) && !c.is_zero())
        return numeric_sign(c) * sign(arg / c);
    return sign(arg).hold();
}

ex sign_evalf(const ex& arg) {
    if (is_exactly_a<numeric>(arg) && ex_to<numeric>(arg).is_real())
        return numeric_sign(ex_to<numeric>(arg));
    return sign(arg).hold();
}

ex sign_derivative(const ex&, unsigned) { return 0; }

void sign_print_latex(const ex& arg, const print_context& c) {
    c.s << "\\operatorname{sign}(";
    arg.print(c);
    c.s << ")";
}

ex side_eval(const ex& arg) {
    if (is_exactly_a<numeric>(arg) && ex_to<numeric>(arg).is_real()) return ex_to<numeric>(arg).is_negative() ? -1 : 1;
    if (arg.info(info_flags::nonnegative)) return 1;
    if (arg.info(info_flags::negative)) return -1;
    return side(arg).hold();
}

ex side_evalf(const ex& arg) {
    if (is_exactly_a<numeric>(arg) && ex_to<numeric>(arg).is_real()) return ex_to<numeric>(arg).is_negative() ? -1 : 1;
    return side(arg).hold();
}

// side(x)^k for an integer k: side() is +1 or -1, so an odd power is side(x)
// and an even one 1. A band law held at epsilon side(x) then multiplies by
// side(x) where it divided (a VDIV of 14 cycles on a Cortex-M4F, a VMUL of 1).
ex side_power(const ex& arg, const ex& exponent) {
    if (is_exactly_a<numeric>(exponent) && ex_to<numeric>(exponent).is_integer())
        return ex_to<numeric>(exponent).is_odd() ? side(arg).hold() : ex(1);
    return power(side(arg).hold(), exponent).hold();
}

void side_print_latex(const ex& arg, const print_context& c) {
    c.s << "\\operatorname{side}(";
    arg.print(c);
    c.s << ")";
}

// Whether project(rate, estimate, low, high) stops at these numbers.
bool project_stops(const numeric& rate, const numeric& estimate, const numeric& low, const numeric& high) {
    return (estimate >= high && !rate.is_negative()) || (estimate <= low && !rate.is_positive());
}

bool all_real(std::initializer_list<ex> args) {
    for (const ex& a : args)
        if (!is_exactly_a<numeric>(a) || !ex_to<numeric>(a).is_real()) return false;
    return true;
}

ex project_eval(const ex& rate, const ex& estimate, const ex& low, const ex& high) {
    if (rate.is_zero()) return 0;
    if (all_real({rate, estimate, low, high}))
        return project_stops(ex_to<numeric>(rate), ex_to<numeric>(estimate), ex_to<numeric>(low), ex_to<numeric>(high))
            ? ex(0) : rate;
    return project(rate, estimate, low, high).hold();
}

ex project_evalf(const ex& rate, const ex& estimate, const ex& low, const ex& high) {
    return project_eval(rate.evalf(), estimate.evalf(), low.evalf(), high.evalf());
}

// d/d rate: 1 where the projection passes the rate, 0 where it stops it.
ex project_derivative(const ex& rate, const ex& estimate, const ex& low, const ex& high, unsigned parameter) {
    if (parameter != 0) return 0;
    auto holds = [](const ex& e) { return (1 + side(e)) / 2; };  // 1 where e >= 0
    return 1 - holds(estimate - high) * holds(rate) - holds(low - estimate) * holds(-rate);
}

void print_latex_call(const char* name, std::initializer_list<ex> args, const print_context& c) {
    c.s << "\\operatorname{" << name << "}(";
    bool first = true;
    for (const ex& a : args) {
        if (!first) c.s << ", ";
        first = false;
        a.print(c);
    }
    c.s << ")";
}

void project_print_latex(const ex& r, const ex& e, const ex& l, const ex& h, const print_context& c) {
    print_latex_call("project", {r, e, l, h}, c);
}

ex project_step_eval(const ex& estimate, const ex& increment, const ex& low, const ex& high) {
    if (all_real({estimate, increment, low, high})) {
        const numeric z = ex_to<numeric>(estimate), d = ex_to<numeric>(increment);
        const numeric lo = ex_to<numeric>(low), hi = ex_to<numeric>(high);
        const numeric next = project_stops(d, z, lo, hi) ? z : z + d;
        if (next > hi && z <= hi) return hi;
        if (next < lo && z >= lo) return lo;
        return next;
    }
    return project_step(estimate, increment, low, high).hold();
}

ex project_step_evalf(const ex& estimate, const ex& increment, const ex& low, const ex& high) {
    return project_step_eval(estimate.evalf(), increment.evalf(), low.evalf(), high.evalf());
}

ex project_step_derivative(const ex&, const ex&, const ex&, const ex&, unsigned) {
    throw std::logic_error("project_step() is not differentiated");
}

void project_step_print_latex(const ex& z, const ex& d, const ex& l, const ex& h, const print_context& c) {
    print_latex_call("project\\_step", {z, d, l, h}, c);
}

}  // namespace

REGISTER_FUNCTION(side, eval_func(side_eval)
                            .evalf_func(side_evalf)
                            .power_func(side_power)
                            .derivative_func(sign_derivative)
                            .print_func<print_latex>(side_print_latex))

REGISTER_FUNCTION(project, eval_func(project_eval)
                               .evalf_func(project_evalf)
                               .derivative_func(project_derivative)
                               .print_func<print_latex>(project_print_latex))

REGISTER_FUNCTION(project_step, eval_func(project_step_eval)
                                    .evalf_func(project_step_evalf)
                                    .derivative_func(project_step_derivative)
                                    .print_func<print_latex>(project_step_print_latex))

REGISTER_FUNCTION(sign, eval_func(sign_eval)
                            .evalf_func(sign_evalf)
                            .derivative_func(sign_derivative)
                            .print_func<print_latex>(sign_print_latex))

namespace {

// d/dx of one expression: each node differentiated once, by address (the
// product rule and the chain rule meet the same factors, exp(exp(x1)) in
// every term of a derivative of exp(exp(exp(x1))), again and again);
// `alive` keeps the nodes so that no address is reused for another.
class Differentiator {
public:
    explicit Differentiator(const symbol& x) : x(x) {}
    ex of(const ex& e) {
        if (e.nops() == 0 || is_exactly_a<definition>(e)) return of_node(e);
        const basic* node = &ex_to<basic>(e);
        if (const auto found = done_.find(node); found != done_.end()) return found->second;
        const ex d = of_node(e);
        done_.emplace(node, d);
        alive_.push_back(e);
        return d;
    }

private:
    ex of_node(const ex& e);
    const symbol& x;
    std::unordered_map<const basic*, ex> done_;
    std::vector<ex> alive_;
};

ex Differentiator::of_node(const ex& e) {
    if (!e.has(x)) return 0;
    if (is_a<symbol>(e)) return e.is_equal(x) ? 1 : 0;
    if (is_exactly_a<definition>(e)) return derivative_of_definition(ex_to<definition>(e), x);
    // Sums are built once from all their terms: adding term by term would
    // rebuild the sum each time, quadratic in the number of terms.
    if (is_a<add>(e)) {
        exvector terms;
        for (size_t i = 0; i < e.nops(); ++i) terms.push_back(of(e.op(i)));
        return dynallocate<add>(std::move(terms));
    }
    if (is_a<mul>(e)) {
        exvector terms;
        for (size_t i = 0; i < e.nops(); ++i) {
            const ex inner = of(e.op(i));
            if (inner.is_zero()) continue;
            exvector factors{inner};
            for (size_t j = 0; j < e.nops(); ++j)
                if (j != i) factors.push_back(e.op(j));
            terms.push_back(dynallocate<mul>(std::move(factors)));
        }
        return dynallocate<add>(std::move(terms));
    }
    if (is_a<power>(e)) {
        const ex base = e.op(0), exponent = e.op(1);
        if (!exponent.has(x)) return exponent * pow(base, exponent - 1) * of(base);
        return e * (of(exponent) * log(base) + exponent * of(base) / base);
    }
    if (is_ex_the_function(e, abs)) return sign(e.op(0)) * of(e.op(0));
    if (is_ex_the_function(e, sign) || is_ex_the_function(e, side)) return 0;
    if (is_a<function>(e)) {
        // Chain rule, with GiNaC differentiating the outer function only: its
        // arguments are replaced by fresh symbols so that GiNaC never
        // differentiates an abs itself.
        const function& fn = ex_to<function>(e);
        exvector placeholders;
        lst back;
        for (size_t i = 0; i < e.nops(); ++i) {
            realsymbol t;
            placeholders.push_back(t);
            back.append(t == e.op(i));
        }
        const ex outer = function(fn.get_serial(), placeholders);
        ex sum = 0;
        for (size_t i = 0; i < e.nops(); ++i) {
            const ex inner = of(e.op(i));
            if (inner.is_zero()) continue;
            sum += outer.diff(ex_to<symbol>(placeholders[i])).subs(back) * inner;
        }
        return sum;
    }
    throw std::runtime_error("cannot differentiate this kind of expression");
}

}  // namespace

ex derivative(const ex& e, const symbol& x) { return Differentiator(x).of(e); }

namespace {

// abs(c*u) = |c| abs(u), abs(u^k) = abs(u)^k, sign(u^k) = sign(u)^k.
ex normalize_nonsmooth_call(const ex& e) {
    if (is_ex_the_function(e, abs)) {
        const ex arg = e.op(0);
        const numeric c = coefficient_of(arg);
        if (c.is_real() && !c.is_zero() && !c.is_equal(numeric(1)) && !is_exactly_a<numeric>(arg))
            return abs(c) * abs(arg / c);
        if (is_a<power>(arg) && arg.op(1).info(info_flags::integer))
            return pow(abs(arg.op(0)), arg.op(1));
    }
    if (is_ex_the_function(e, sign)) {
        const ex arg = e.op(0);
        if (is_a<power>(arg) && arg.op(1).info(info_flags::integer))
            return pow(sign(arg.op(0)), arg.op(1));
    }
    return e;
}

struct Factor {
    ex base;
    ex exponent;
};

Factor split_power(const ex& e) {
    if (is_a<power>(e)) return {e.op(0), e.op(1)};
    return {e, 1};
}

long integer_of(const ex& e) { return ex_to<numeric>(e).to_long(); }

// The product of `terms`, with the factors in u, |u| and sign(u) combined.
ex combine_product(const exvector& terms) {
    std::vector<Factor> factors;
    ex product = 1;
    for (const ex& t : terms) {
        factors.push_back(split_power(t));
        product *= t;
    }

    // The arguments u of every abs(u)^k and sign(u)^k with integer k.
    std::vector<ex> bases;
    auto known = [&](const ex& u) {
        for (const ex& b : bases)
            if (b.is_equal(u)) return true;
        return false;
    };
    for (const Factor& f : factors) {
        if (!f.exponent.info(info_flags::integer)) continue;
        if ((is_ex_the_function(f.base, abs) || is_ex_the_function(f.base, sign)) && !known(f.base.op(0)))
            bases.push_back(f.base.op(0));
    }
    if (bases.empty()) return product;

    ex result = 1;
    std::vector<bool> used(factors.size(), false);
    for (const ex& u : bases) {
        long plain = 0, absolute = 0, signs = 0;
        for (size_t i = 0; i < factors.size(); ++i) {
            const Factor& f = factors[i];
            if (used[i] || !f.exponent.info(info_flags::integer)) continue;
            if (f.base.is_equal(u)) {
                plain += integer_of(f.exponent);
            } else if (is_ex_the_function(f.base, abs) && f.base.op(0).is_equal(u)) {
                absolute += integer_of(f.exponent);
            } else if (is_ex_the_function(f.base, sign) && f.base.op(0).is_equal(u)) {
                signs += integer_of(f.exponent);
            } else {
                continue;
            }
            used[i] = true;
        }
        // u^plain |u|^absolute sign(u)^signs = u^q sign(u)^t, t in {0, 1}.
        const long q = plain + absolute;
        const long t = ((absolute + signs) % 2 + 2) % 2;
        if (t == 0)
            result *= pow(u, q);
        else if (q > 0)
            result *= pow(u, q - 1) * abs(u);
        else if (q == 0)
            result *= sign(u);
        else
            result *= pow(u, q + 1) / abs(u);
    }
    for (size_t i = 0; i < factors.size(); ++i)
        if (!used[i]) result *= pow(factors[i].base, factors[i].exponent);
    return result;
}

// Each node rewritten once, by address (a derivative shares subexpressions
// that a tree walk would rewrite at every place they occur); `alive` keeps
// the nodes so that no address is reused for another.
struct NonsmoothRewrite : public map_function {
    std::unordered_map<const basic*, ex> done;
    std::vector<ex> alive;
    ex operator()(const ex& e) override {
        if (e.nops() == 0) return e;
        const basic* node = &ex_to<basic>(e);
        if (const auto found = done.find(node); found != done.end()) return found->second;
        ex mapped = normalize_nonsmooth_call(e.map(*this));
        if (is_a<power>(mapped)) mapped = combine_product({mapped});
        else if (is_a<mul>(mapped)) mapped = combine_product(exvector(mapped.begin(), mapped.end()));
        done.emplace(node, mapped);
        alive.push_back(e);
        return mapped;
    }
};

// Calls found(node) for the nodes of e, each shared node once, until it
// returns true (has() and op() recursion walk a shared subtree every time it
// is reached, which on the DAG a long derivation builds is exponential);
// into a definition's expression only with `into_definitions`. `alive`
// keeps the visited temporaries (add::op builds some), so that no address is
// reused for another node.
template <class Found>
bool any_node(const ex& e, bool into_definitions, Found found) {
    std::unordered_set<const basic*> seen;
    std::vector<ex> open{e}, alive;
    while (!open.empty()) {
        const ex t = open.back();
        open.pop_back();
        if (found(t)) return true;
        if (t.nops() == 0 || (!into_definitions && is_exactly_a<definition>(t)) || !seen.insert(&ex_to<basic>(t)).second)
            continue;
        alive.push_back(t);
        for (size_t i = 0; i < t.nops(); ++i) open.push_back(t.op(i));
    }
    return false;
}

// Whether e has an abs or a sign outside its definitions (the rewrite does
// not enter one: map() stops at it): without one, it has nothing to do.
bool has_nonsmooth_call(const ex& e) {
    return any_node(e, false, [](const ex& t) { return is_ex_the_function(t, abs) || is_ex_the_function(t, sign); });
}

}  // namespace

ex simplify_nonsmooth(const ex& e) {
    if (!has_nonsmooth_call(e)) return e;
    const ex current = NonsmoothRewrite()(e);
    // The rewrite can create new products (abs(c*u) -> |c| abs(u)); a second
    // pass reaches a fixed point for everything the spec language produces.
    return NonsmoothRewrite()(current);
}

ex simplify(const ex& e) { return simplify_nonsmooth(simplify_nonsmooth(e).expand()); }

namespace {

// Calls found(symbol) for the symbols of e, through its definitions, until
// it returns true.
template <class Found>
bool any_symbol(const ex& e, Found found) {
    return any_node(e, true, [&](const ex& t) { return is_a<symbol>(t) && found(t); });
}

bool symbol_before(const ex& a, const ex& b) {
    const std::string& x = ex_to<symbol>(a).get_name();
    const std::string& y = ex_to<symbol>(b).get_name();
    return x != y ? x < y : ex_is_less()(a, b);
}

}  // namespace

bool depends_on(const ex& e, const lst& symbols) {
    if (symbols.nops() == 0) return false;
    // Not has(), which walks a shared subexpression once per path to it.
    return any_symbol(e, [&](const ex& t) {
        for (const ex& s : symbols)
            if (t.is_equal(s)) return true;
        return false;
    });
}

std::vector<ex> symbols_of(const std::vector<ex>& expressions) {
    exset found;
    for (const ex& e : expressions)
        any_symbol(e, [&](const ex& t) {
            found.insert(t);
            return false;
        });
    std::vector<ex> out(found.begin(), found.end());
    std::sort(out.begin(), out.end(), symbol_before);
    return out;
}

std::vector<ex> symbols_of(const ex& e) { return symbols_of(std::vector<ex>{e}); }

double to_double(const ex& e, const lst& substitution) {
    const ex v = e.subs(substitution, subs_options::no_pattern).evalf();
    if (!is_a<numeric>(v)) throw std::runtime_error("expression is not numeric after substitution");
    const numeric n = ex_to<numeric>(v);
    if (!n.is_real()) throw std::runtime_error("expression has a non-real value");
    return double_of(n);
}

std::string ginac_reason(const std::exception& error) {
    const std::string reason = error.what();
    const auto colon = reason.find("(): ");
    return colon == std::string::npos ? reason : reason.substr(colon + 4);
}

numeric exact_rational(double value) {
    // value = mantissa 2^(exponent - 53), both integers, exactly.
    int exponent = 0;
    const double fraction = std::frexp(value, &exponent);
    const numeric mantissa(static_cast<long>(std::ldexp(fraction, 53)));
    return mantissa * numeric(2).power(exponent - 53);
}

numeric numeric_of(double value) {
    return std::fpclassify(value) == FP_SUBNORMAL ? exact_rational(value) : numeric(value);
}

double double_of(const numeric& n) {
    const double d = n.to_double();
    if (n.is_zero() || std::fabs(d) >= std::numeric_limits<double>::min()) return d;
    // Scaled by 2^1074 (exact), converted, scaled back: the subnormal or 0.
    constexpr int subnormal_scale = 1074;
    return std::ldexp((n * numeric(2).power(subnormal_scale)).to_double(), -subnormal_scale);
}

numeric exact_decimal(double value) {
    return exact_decimal(fmt::format("{}", value));  // shortest round-trip form
}

numeric exact_decimal(const std::string& text) {
    const auto refused = [&] { return std::runtime_error("not a decimal number: " + text); };
    size_t i = 0;
    bool negative = false;
    if (i < text.size() && (text[i] == '-' || text[i] == '+')) negative = text[i++] == '-';
    std::string digits;
    long exponent = 0;
    bool after_point = false;
    for (; i < text.size(); ++i) {
        const char c = text[i];
        if (std::isdigit(static_cast<unsigned char>(c))) {
            digits += c;
            if (after_point) --exponent;
        } else if (c == '.' && !after_point) {
            after_point = true;
        } else {
            break;
        }
    }
    if (digits.empty()) throw refused();
    if (i < text.size()) {
        const std::string power = text.substr(i + 1);
        if ((text[i] != 'e' && text[i] != 'E') || power.empty() || std::isspace(static_cast<unsigned char>(power[0])))
            throw refused();
        size_t used = 0;
        try {
            exponent += std::stol(power, &used);
        } catch (const std::exception&) {
            throw refused();
        }
        if (used != power.size()) throw refused();
    }
    const numeric n = numeric(digits.c_str()) * numeric(10).power(numeric(exponent));
    return negative ? -n : n;
}

}  // namespace ctrlgen
