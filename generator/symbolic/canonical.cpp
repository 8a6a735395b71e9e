#include "symbolic/canonical.hpp"

#include "symbolic/definition.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>

namespace ctrlgen {

using namespace GiNaC;

namespace {

std::string numeric_text(const numeric& n) {
    std::ostringstream s;
    s << n;
    return s.str();
}

std::string relation_operator(const relational& r) {
    // GiNaC's relational keeps its operator private; its printed form has it.
    std::ostringstream s;
    s << ex(r);
    const std::string t = s.str();
    for (const char* op : {"<=", ">=", "!=", "==", "<", ">"})
        if (t.find(op) != std::string::npos) return op;
    throw std::logic_error("unknown relational operator in " + t);
}

}  // namespace

Term number_term(const numeric& n) {
    Term t;
    t.op = Term::Op::number;
    t.value = n;
    t.key = numeric_text(n);
    return t;
}

namespace {

// The numeric coefficient of a term (1 if none) and the key of the rest.
numeric term_coefficient(const Term& t) {
    if (t.op == Term::Op::number) return t.value;
    if (t.op == Term::Op::mul)
        for (const Term& a : t.args)
            if (a.op == Term::Op::number) return a.value;
    return 1;
}

std::string unsigned_key(const Term& t) {
    if (t.op == Term::Op::number) return "#";
    if (t.op == Term::Op::mul) {
        std::vector<const Term*> factors;
        for (const Term& a : t.args)
            if (a.op != Term::Op::number) factors.push_back(&a);
        if (factors.size() == 1) return factors[0]->key;
        std::string k = "(*";
        for (const Term* a : factors) k += " " + a->key;
        return k + ")";
    }
    return t.key;
}

void finish(Term& t) {
    if (t.op == Term::Op::add) {
        // Terms by their key without the sign, so that a - b prints as such.
        std::sort(t.args.begin(), t.args.end(), [](const Term& a, const Term& b) {
            const std::string ka = unsigned_key(a), kb = unsigned_key(b);
            return ka != kb ? ka < kb : a.key < b.key;
        });
    } else if (t.op == Term::Op::mul) {
        // The coefficient first, then the factors by key.
        std::sort(t.args.begin(), t.args.end(), [](const Term& a, const Term& b) {
            const bool na = a.op == Term::Op::number, nb = b.op == Term::Op::number;
            return na != nb ? na : a.key < b.key;
        });
    }
    if (t.op == Term::Op::add || t.op == Term::Op::mul) {
        t.key = t.op == Term::Op::add ? "(+" : "(*";
        for (const Term& a : t.args) t.key += " " + a.key;
        t.key += ")";
    }
}

Term scaled(const Term& t, const numeric& factor) {
    if (t.op == Term::Op::number) return number_term(t.value * factor);
    Term m;
    m.op = Term::Op::mul;
    numeric c = factor;
    if (t.op == Term::Op::mul) {
        for (const Term& a : t.args) {
            if (a.op == Term::Op::number) c *= a.value;
            else m.args.push_back(a);
        }
    } else {
        m.args.push_back(t);
    }
    if (!c.is_equal(numeric(1))) m.args.push_back(number_term(c));
    if (m.args.size() == 1) return m.args[0];
    finish(m);
    return m;
}

// A sum's sign is not canonical in GiNaC: -(a - b) and (b - a) both occur,
// chosen by hash order. The canonical sum has a positive coefficient on its
// term with the smallest unsigned key; `flipped` says whether it was negated.
Term canonical_sum(Term sum, bool& flipped) {
    flipped = false;
    const Term* lead = nullptr;
    for (const Term& a : sum.args)
        if (!lead || unsigned_key(a) < unsigned_key(*lead)) lead = &a;
    if (lead && term_coefficient(*lead).is_negative()) {
        flipped = true;
        for (Term& a : sum.args) a = scaled(a, -1);
    }
    finish(sum);
    return sum;
}

// A product: its factors' terms flattened (nested products) and its numbers
// multiplied into one coefficient.
Term term_of_product(const ex& e) {
    Term t;
    // Factors that are sums (or integer powers of sums) in canonical sign;
    // the signs they shed go to the coefficient.
    t.op = Term::Op::mul;
    numeric coefficient = 1;
    for (size_t i = 0; i < e.nops(); ++i) {
        Term a = to_term(e.op(i));
        bool flipped = false;
        if (a.op == Term::Op::add) {
            a = canonical_sum(a, flipped);
            if (flipped) coefficient = -coefficient;
        } else if (a.op == Term::Op::power && a.args[0].op == Term::Op::add && a.value.is_integer()) {
            a.args[0] = canonical_sum(a.args[0], flipped);
            a.key = "(^ " + a.args[0].key + " " + numeric_text(a.value) + ")";
            if (flipped && a.value.is_odd()) coefficient = -coefficient;
        }
        if (a.op == Term::Op::number) {
            coefficient *= a.value;
        } else if (a.op == Term::Op::mul) {
            for (const Term& b : a.args) {
                if (b.op == Term::Op::number) coefficient *= b.value;
                else t.args.push_back(b);
            }
        } else {
            t.args.push_back(a);
        }
    }
    if (!coefficient.is_equal(numeric(1)) || t.args.empty()) t.args.push_back(number_term(coefficient));
    if (t.args.size() == 1) return t.args[0];
    if (coefficient.is_zero()) return number_term(0);
    finish(t);
    return t;
}

// A power: a numeric exponent as Op::power (an odd power of a sum in canonical
// sign, the sign outside), any other as the call pow(base, exponent).
Term term_of_power(const ex& e) {
    Term t;
    const ex exponent = e.op(1);
    if (is_a<numeric>(exponent)) {
        t.op = Term::Op::power;
        t.value = ex_to<numeric>(exponent);
        t.args.push_back(to_term(e.op(0)));
        bool flipped = false;
        if (t.args[0].op == Term::Op::add && t.value.is_integer()) {
            t.args[0] = canonical_sum(t.args[0], flipped);
            if (flipped && t.value.is_odd()) {
                // (-s)^k = -(s^k) for odd k.
                t.key = "(^ " + t.args[0].key + " " + numeric_text(t.value) + ")";
                Term m;
                m.op = Term::Op::mul;
                m.args = {t, number_term(-1)};
                finish(m);
                return m;
            }
        }
        t.key = "(^ " + t.args[0].key + " " + numeric_text(t.value) + ")";
    } else {
        t.op = Term::Op::call;
        t.name = "pow";
        t.args = {to_term(e.op(0)), to_term(exponent)};
        t.key = "(pow " + t.args[0].key + " " + t.args[1].key + ")";
    }
    return t;
}

}  // namespace

Term to_term(const ex& e) {
    Term t;
    if (is_a<numeric>(e)) {
        return number_term(ex_to<numeric>(e));
    } else if (is_a<symbol>(e)) {
        t.op = Term::Op::symbol;
        t.name = ex_to<symbol>(e).get_name();
        t.key = t.name;
    } else if (is_exactly_a<definition>(e)) {
        // Printed by its name (reports); code inlines definitions first.
        t.op = Term::Op::symbol;
        t.name = ex_to<definition>(e).name();
        t.key = t.name;
    } else if (is_a<add>(e)) {
        t.op = Term::Op::add;
        for (size_t i = 0; i < e.nops(); ++i) t.args.push_back(to_term(e.op(i)));
        finish(t);
    } else if (is_a<mul>(e)) {
        return term_of_product(e);
    } else if (is_a<power>(e)) {
        return term_of_power(e);
    } else if (is_a<function>(e)) {
        t.op = Term::Op::call;
        t.name = ex_to<function>(e).get_name();
        t.key = "(" + t.name;
        for (size_t i = 0; i < e.nops(); ++i) {
            t.args.push_back(to_term(e.op(i)));
            t.key += " " + t.args.back().key;
        }
        t.key += ")";
    } else if (is_a<relational>(e)) {
        t.op = Term::Op::relation;
        t.name = relation_operator(ex_to<relational>(e));
        t.args = {to_term(e.op(0)), to_term(e.op(1))};
        t.key = "(" + t.name + " " + t.args[0].key + " " + t.args[1].key + ")";
    } else if (is_a<constant>(e)) {
        // Spelled as the expression language spells it (`pi`, not GiNaC's
        // `Pi`), so that printed text parses back.
        t.op = Term::Op::symbol;
        std::ostringstream s;
        s << e;
        t.name = e.is_equal(Pi) ? "pi" : s.str();
        t.key = t.name;
    } else {
        std::ostringstream s;
        s << e;
        throw std::runtime_error("cannot put this expression in canonical form: " + s.str());
    }
    return t;
}

namespace {

// Binding strength, for parentheses: sum 1, product 2, power 3, atom 4.
int precedence(const Term& t) {
    switch (t.op) {
        case Term::Op::relation: return 0;
        case Term::Op::add: return 1;
        case Term::Op::mul: return 2;
        case Term::Op::power: return 3;
        case Term::Op::number:
            return (t.value.is_integer() && !t.value.is_negative()) ? 4 : (t.value.is_negative() ? 1 : 2);
        default: return 4;
    }
}

std::string wrap(const Term& t, int level) {
    const std::string s = to_text(t);
    return precedence(t) < level ? "(" + s + ")" : s;
}

bool negative_coefficient(const Term& t) {
    if (t.op == Term::Op::number) return t.value.is_negative();
    if (t.op == Term::Op::mul)
        for (const Term& a : t.args)
            if (a.op == Term::Op::number && a.value.is_negative()) return true;
    return false;
}

// The term with its sign flipped (for printing a - b).
Term negated(const Term& t) {
    Term n = t;
    if (t.op == Term::Op::number) {
        n.value = -t.value;
        n.key = numeric_text(n.value);
        return n;
    }
    for (auto it = n.args.begin(); it != n.args.end(); ++it)
        if (it->op == Term::Op::number) {
            it->value = -it->value;
            if (it->value.is_equal(numeric(1))) n.args.erase(it);
            else it->key = numeric_text(it->value);
            break;
        }
    if (n.args.size() == 1) return n.args[0];
    return n;
}

std::string product_text(const Term& t) {
    std::string numerator, denominator;
    int denominator_factors = 0;
    for (const Term& a : t.args) {
        if (a.op == Term::Op::power && a.value.is_negative()) {
            Term inverse = a;
            inverse.value = -a.value;
            const std::string s = inverse.value.is_equal(numeric(1)) ? wrap(a.args[0], 3) : wrap(inverse, 3);
            denominator += (denominator.empty() ? "" : "*") + s;
            ++denominator_factors;
        } else if (a.op == Term::Op::number && a.value.is_rational() && !a.value.is_integer()) {
            const numeric num = a.value.numer(), den = a.value.denom();
            if (!num.is_equal(numeric(1))) numerator += (numerator.empty() ? "" : "*") + numeric_text(num);
            denominator += (denominator.empty() ? "" : "*") + numeric_text(den);
            ++denominator_factors;
        } else if (a.op == Term::Op::number && a.value.is_equal(numeric(1))) {
        } else {
            numerator += (numerator.empty() ? "" : "*") + wrap(a, 2);
        }
    }
    if (numerator.empty()) numerator = "1";
    if (denominator.empty()) return numerator;
    return numerator + "/" + (denominator_factors > 1 ? "(" + denominator + ")" : denominator);
}

}  // namespace

std::string to_text(const Term& t) {
    switch (t.op) {
        case Term::Op::number: return numeric_text(t.value);
        case Term::Op::symbol: return t.name;
        case Term::Op::add: {
            std::string s;
            for (const Term& a : t.args) {
                if (s.empty()) s = wrap(a, 1);
                else if (negative_coefficient(a)) s += " - " + wrap(negated(a), 2);
                else s += " + " + wrap(a, 1);
            }
            return s;
        }
        case Term::Op::mul:
            if (negative_coefficient(t)) return "-" + wrap(negated(t), 2);
            return product_text(t);
        case Term::Op::power: {
            if (t.value.is_equal(numeric(1, 2))) return "sqrt(" + to_text(t.args[0]) + ")";
            if (t.value.is_negative()) {
                Term m;
                m.op = Term::Op::mul;
                m.args = {t};
                return product_text(m);
            }
            return wrap(t.args[0], 4) + "^" + (t.value.is_integer() ? numeric_text(t.value) : "(" + numeric_text(t.value) + ")");
        }
        case Term::Op::call: {
            std::string s = t.name + "(";
            for (size_t i = 0; i < t.args.size(); ++i) s += (i ? ", " : "") + to_text(t.args[i]);
            return s + ")";
        }
        case Term::Op::relation: return to_text(t.args[0]) + " " + t.name + " " + to_text(t.args[1]);
    }
    return {};
}

Term product_term(std::vector<Term> factors) {
    Term t;
    t.op = Term::Op::mul;
    numeric coefficient = 1;
    for (Term& f : factors) {
        if (f.op == Term::Op::number) coefficient *= f.value;
        else t.args.push_back(std::move(f));
    }
    if (coefficient.is_zero()) return number_term(0);
    if (!coefficient.is_equal(numeric(1)) || t.args.empty()) t.args.push_back(number_term(coefficient));
    if (t.args.size() == 1) return t.args[0];
    finish(t);
    return t;
}

Term sum_term(std::vector<Term> terms) {
    if (terms.size() == 1) return terms[0];
    Term t;
    t.op = Term::Op::add;
    t.args = std::move(terms);
    finish(t);
    return t;
}

Term scaled_term(const Term& t, const numeric& factor) { return scaled(t, factor); }

Term signed_sum(const Term& sum, bool& flipped) { return canonical_sum(sum, flipped); }

std::string to_text(const ex& e) { return to_text(to_term(e)); }

bool canonical_less(const ex& a, const ex& b) { return to_term(a).key < to_term(b).key; }

std::string sign_free_key(const ex& e) {
    Term t = to_term(e);
    bool flipped = false;
    if (t.op == Term::Op::add) return canonical_sum(t, flipped).key;
    if (t.op == Term::Op::power && t.args[0].op == Term::Op::add && t.value.is_integer())
        return "(^ " + canonical_sum(t.args[0], flipped).key + " " + numeric_text(t.value) + ")";
    return t.key;
}

}  // namespace ctrlgen
