#include "emit/expression_graph.hpp"

#include "emit/layout.hpp"
#include "emit/printed_form.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/definition.hpp"
#include "symbolic/double_range.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>

namespace ctrlgen {

using namespace GiNaC;

std::string scalar_literal(const numeric& n) {
    if (n.is_integer() && abs(n) < numeric(1000000000000000LL)) return "Scalar(" + std::to_string(n.to_long()) + ")";
    return fmt::format("Scalar({})", double_of(n));
}

namespace {

// The constant pi in the code: named as no spec can name anything (a double
// underscore is not a spec identifier), so a spec's own `pi` stays its own,
// and printed as a literal with more digits than any Scalar holds. A GiNaC
// constant, not a symbol: a new symbol would shift the serial numbers, and
// with them the hashes and the term order, of every symbol made after it.
const constant& pi_in_code() {
    static const constant pi("__pi", PiEvalf);
    return pi;
}

}  // namespace

ExpressionGraph::ExpressionGraph(std::map<std::string, std::string> access, GiNaC::lst constants,
                                 std::set<std::string> parameters)
    : access_(std::move(access)), constants_(std::move(constants)), parameters_(std::move(parameters)) {
    access_.emplace("__pi", "Scalar(3.14159265358979323846)");
    parameters_.insert("__pi");
}

const Term& ExpressionGraph::term_of(const ex& e) {
    if (const auto known = terms_.find(&ex_to<basic>(e)); known != terms_.end()) return known->second;
    // Each definition replaced by the printed form of its own expression: one
    // subterm, which CSE computes once however many expressions use it.
    const ex printed = printed_form(constants_.nops() ? e.subs(constants_) : e, parameters_);
    ex inlined = replace_definitions(printed, [&](const ex& d) { return printed_form(d, parameters_); });
    if (inlined.has(Pi)) inlined = inlined.subs(Pi == pi_in_code());
    added_.push_back(e);
    return terms_.emplace(&ex_to<basic>(e), to_term(inlined)).first->second;
}

void ExpressionGraph::will_add(const std::vector<ex>& expressions) {
    std::vector<const Term*> open;
    for (const ex& e : expressions) open.push_back(&term_of(e));
    std::set<std::string> seen;
    while (!open.empty()) {
        const Term& t = *open.back();
        open.pop_back();
        if (!seen.insert(t.key).second) continue;
        if (t.op == Term::Op::add) unscaled_sums_.insert(t.key);
        bool scaled = false;
        if (t.op == Term::Op::mul)
            for (const Term& a : t.args) scaled = scaled || (a.op == Term::Op::number && !abs(a.value).is_equal(numeric(1)));
        for (const Term& a : t.args)
            if (!(scaled && a.op == Term::Op::add)) open.push_back(&a);
            else
                for (const Term& b : a.args) open.push_back(&b);
    }
}

int ExpressionGraph::add(const ex& e) {
    if (const auto known = by_expression_.find(&ex_to<basic>(e)); known != by_expression_.end()) return known->second;
    const int id = add(term_of(e));
    by_expression_.emplace(&ex_to<basic>(e), id);
    return id;
}

int ExpressionGraph::add(const Term& t) {
    const auto found = by_key_.find(t.key);
    if (found != by_key_.end()) return found->second;
    if (t.op == Term::Op::mul)
        if (const auto inner = coefficient_into_sum(t)) {
            const int id = add(*inner);
            by_key_[t.key] = id;
            return id;
        }
    Node n{t.op, t.value, t.name, {}, fixed(t), t.key};
    if (t.op == Term::Op::mul) n.args = product_factors(t);
    else if (t.op == Term::Op::add) n.args = sum_terms(t);
    else
        for (const Term& a : t.args) n.args.push_back(add(a));
    nodes_.push_back(n);
    const int id = static_cast<int>(nodes_.size() - 1);
    by_key_[t.key] = id;
    return id;
}

bool ExpressionGraph::fixed(const Term& t) const {
    if (t.op == Term::Op::number) return true;
    if (t.op == Term::Op::symbol) return parameters_.count(t.name) > 0;
    if (t.op == Term::Op::relation || t.args.empty()) return false;
    for (const Term& a : t.args)
        if (!fixed(a)) return false;
    return true;
}

namespace {

// Whether every number of `t` is one a double literal holds (symbolic/double_range.hpp).
bool fits_double(const Term& t) {
    if (t.op == Term::Op::number && !outside_double(t.value).empty()) return false;
    return std::all_of(t.args.begin(), t.args.end(), fits_double);
}

}  // namespace

// GiNaC keeps a number outside a sum (1/2 (a x + b y)); inside, it combines
// with the terms' constants (a x/2 + b y/2 costs no product), unless two or
// more terms have none.
std::optional<Term> ExpressionGraph::coefficient_into_sum(const Term& product) const {
    numeric coefficient = 1;
    const Term* sum = nullptr;
    std::vector<Term> others;
    // The sum the number goes into: the first that no other expression uses
    // as it is (of 1/2 (1 + sign s)(root - b), root - b, which both coils of
    // a pair scale alike, where 1 + sign s is used as it is); else the first,
    // unless the graph has it already (a gap, x - X0, that other terms divide
    // by: one product by it is cheaper than a sum of its terms scaled).
    const auto& args = product.args;
    auto it = std::find_if(args.begin(), args.end(), [&](const Term& a) {
        return a.op == Term::Op::add && !unscaled_sums_.count(a.key) && !by_key_.count(a.key);
    });
    if (it == args.end()) it = std::find_if(args.begin(), args.end(), [](const Term& a) { return a.op == Term::Op::add; });
    if (it != args.end()) sum = &*it;
    if (sum && by_key_.count(sum->key)) return std::nullopt;
    for (const Term& a : product.args) {
        if (a.op == Term::Op::number) coefficient *= a.value;
        else if (fixed(a)) return std::nullopt;  // the coefficient joins the parameters' factor instead
        else if (&a != sum) others.push_back(a);
    }
    if (!sum || abs(coefficient).is_equal(numeric(1))) return std::nullopt;
    int bare_terms = 0;
    for (const Term& a : sum->args) {
        bool has_constant = fixed(a);
        if (a.op == Term::Op::mul)
            for (const Term& f : a.args)
                has_constant = has_constant || (f.op == Term::Op::number ? !abs(f.value).is_equal(numeric(1)) : fixed(f));
        bare_terms += has_constant ? 0 : 1;
    }
    if (bare_terms > 1) return std::nullopt;
    std::vector<Term> terms;
    for (const Term& a : sum->args) {
        terms.push_back(scaled_term(a, coefficient));
        if (!fits_double(terms.back())) return std::nullopt;  // 1e300 (x + 1e10 y): the product stays
    }
    others.push_back(sum_term(std::move(terms)));
    return others.size() == 1 ? others[0] : product_term(std::move(others));
}

// The operands of a product: its sign, then the product of its factors that
// do not change within a call (parameters and the coefficient's magnitude),
// then the others. 4 R t2 x3^2 / (Ag^2 N^2) is (4 R / (Ag^2 N^2)) t2 x3^2.
std::vector<int> ExpressionGraph::product_factors(const Term& product) {
    numeric coefficient = 1;
    std::vector<Term> fixed_factors;
    std::vector<const Term*> varying;
    for (const Term& a : product.args) {
        if (a.op == Term::Op::number) coefficient *= a.value;
        else if (fixed(a)) fixed_factors.push_back(a);
        else varying.push_back(&a);
    }
    const bool unit = abs(coefficient).is_equal(numeric(1));
    std::vector<int> args;
    if (varying.empty() || fixed_factors.size() + (unit ? 0 : 1) < 2) {
        for (const Term& a : product.args) args.push_back(add(a));
        return args;
    }
    if (coefficient.is_negative()) args.push_back(add(number_term(-1)));
    if (!unit) fixed_factors.push_back(number_term(abs(coefficient)));
    args.push_back(add(product_term(std::move(fixed_factors))));
    for (const Term* a : varying) args.push_back(add(*a));
    return args;
}

// The operands of a sum: the sum of its terms that do not change within a
// call first (one number when the parameters are constants), then the others.
std::vector<int> ExpressionGraph::sum_terms(const Term& sum) {
    std::vector<Term> fixed_terms;
    std::vector<const Term*> varying;
    for (const Term& a : sum.args) {
        if (fixed(a)) fixed_terms.push_back(a);
        else varying.push_back(&a);
    }
    std::vector<int> args;
    if (varying.empty() || fixed_terms.size() < 2) {
        for (const Term& a : sum.args) args.push_back(add(a));
        return args;
    }
    args.push_back(add(sum_term(std::move(fixed_terms))));
    for (const Term* a : varying) args.push_back(add(*a));
    return args;
}

namespace {

// A canonical key, "(* (^ k -2) m)", as a formula, "k^-2*m", for messages.
std::string infix(const std::string& key, size_t& at) {
    if (key[at] != '(') {
        const size_t end = key.find_first_of(" )", at);
        std::string atom = key.substr(at, end - at);
        at = end;
        return atom;
    }
    ++at;
    const size_t end = key.find(' ', at);
    const std::string op = key.substr(at, end - at);
    at = end;
    std::vector<std::string> args;
    while (at < key.size() && key[at] == ' ') args.push_back(infix(key, ++at));
    ++at;  // ')'
    std::string out;
    const std::string join = op == "+" ? " + " : op == "*" ? "*" : op == "^" ? "^" : ", ";
    for (size_t i = 0; i < args.size(); ++i) out += (i ? join : "") + args[i];
    if (op == "+") return "(" + out + ")";
    if (op == "*" || op == "^") return out;
    return op + "(" + out + ")";
}

std::string infix(const std::string& key) {
    size_t at = 0;
    return infix(key, at);
}

}  // namespace

std::vector<std::string> ExpressionGraph::outside_float_range(const std::map<std::string, double>& values) const {
    std::vector<double> value(nodes_.size(), std::nan(""));
    std::vector<bool> known(nodes_.size(), false);
    // Nodes are added after their operands, so one pass in order evaluates them.
    for (size_t id = 0; id < nodes_.size(); ++id) {
        const Node& n = nodes_[id];
        if (!n.fixed) continue;
        double v = std::nan("");
        auto arg = [&](size_t k) { return value[static_cast<size_t>(n.args[k])]; };
        switch (n.op) {
            case Term::Op::number: v = n.value.to_double(); break;
            case Term::Op::symbol: {
                const auto it = values.find(n.name);
                if (it != values.end()) v = it->second;
                break;
            }
            case Term::Op::add: v = 0; for (size_t k = 0; k < n.args.size(); ++k) v += arg(k); break;
            case Term::Op::mul: v = 1; for (size_t k = 0; k < n.args.size(); ++k) v *= arg(k); break;
            case Term::Op::power: v = std::pow(arg(0), n.value.to_double()); break;
            case Term::Op::call:
                if (n.name == "sqrt") v = std::sqrt(arg(0));
                else if (n.name == "abs") v = std::abs(arg(0));
                else if (n.name == "exp") v = std::exp(arg(0));
                else if (n.name == "log") v = std::log(arg(0));
                break;
            case Term::Op::relation: break;
        }
        value[id] = v;
        known[id] = std::isfinite(v) || std::isinf(v);
    }
    std::map<int, std::string> key_of;
    for (const auto& [key, id] : by_key_) key_of.emplace(id, key);
    std::vector<std::string> found;
    constexpr double largest = 3.4028234663852886e38, smallest_normal = 1.1754943508222875e-38;
    for (size_t id = 0; id < nodes_.size(); ++id) {
        if (!known[id]) continue;
        const double magnitude = std::abs(value[id]);
        if (magnitude > largest || (magnitude > 0 && magnitude < smallest_normal)) {
            const auto key = key_of.find(static_cast<int>(id));
            found.push_back(fmt::format("{} = {:.4g}", key == key_of.end() ? "a constant" : infix(key->second), value[id]));
        }
    }
    return found;
}

const std::string& ExpressionGraph::access(const std::string& symbol) const {
    const auto it = access_.find(symbol);
    if (it == access_.end()) throw std::logic_error("the emitter has no C++ name for the symbol `" + symbol + "`");
    return it->second;
}

CppBlock::CppBlock(const ExpressionGraph& graph, std::string indent, const CppBlock* parent, int* counter)
    : graph_(graph), indent_(std::move(indent)), parent_(parent), counter_(counter ? counter : &own_counter_),
      coefficients_(parent ? parent->coefficients_ : nullptr) {}

namespace {
bool leaf(const ExpressionGraph::Node& n) { return n.op == Term::Op::number || n.op == Term::Op::symbol; }
bool integer_power(const ExpressionGraph::Node& n) { return n.op == Term::Op::power && n.value.is_integer(); }
}  // namespace

bool CoefficientSet::is_coefficient(const ExpressionGraph::Node& n) {
    return n.fixed && !leaf(n) && n.op != Term::Op::relation;
}

std::string CoefficientSet::use(const ExpressionGraph& graph, int id) {
    const std::string& key = graph.node(id).key;
    const auto known = by_key_.find(key);
    if (known != by_key_.end()) return "k.k" + std::to_string(known->second);
    const size_t index = count_++;
    by_key_.emplace(key, index);
    pending_.emplace_back(id, index);
    return "k.k" + std::to_string(index);
}

void CoefficientSet::finish(const ExpressionGraph& graph) {
    CppBlock block(graph, "    ", nullptr, &counter_);
    std::vector<int> roots;
    for (const auto& [id, index] : pending_) roots.push_back(id);
    block.plan(roots);
    for (const auto& [id, index] : pending_) {
        // Not itself named: where another coefficient divides by it, it divides
        // as in the plain call (1/p.m, not a temporary multiplied by).
        const std::string text = block.unnamed_expression(id);
        statements_ += block.take_lines();
        statements_ += statement("    ", "k.k" + std::to_string(index) + " = ", text, ";");
    }
    pending_.clear();
}

bool CppBlock::defined(int id) const {
    return (coefficients_ && CoefficientSet::is_coefficient(graph_.node(id))) || named(id);
}

bool CppBlock::named(int id) const {
    for (const CppBlock* b = this; b; b = b->parent_)
        if (b->names_.count(id)) return true;
    return false;
}

void CppBlock::count(int id, std::map<int, int>& uses, std::set<int>& seen) const {
    ++uses[id];
    if (!seen.insert(id).second || defined(id)) return;
    for (int a : graph_.node(id).args) count(a, uses, seen);
}

void CppBlock::plan(const std::vector<int>& roots) {
    std::map<int, int> uses;
    std::set<int> seen;
    for (int r : roots) count(r, uses, seen);
    for (const auto& [id, n] : uses) {
        const auto& node = graph_.node(id);
        if (leaf(node) || defined(id)) continue;
        if (n >= 2) hoist_.insert(id);
        // The base of x^k is computed once, whatever it is.
        if (integer_power(node) && !leaf(graph_.node(node.args[0]))) hoist_.insert(node.args[0]);
    }
    // A varying base with two or more negative powers: its reciprocal once,
    // and its powers by products (amb_voltage4: 16 divisions fewer). In the
    // signals' block only: in a mode's branch it measured worse on the
    // Cortex-M4F (levitated_ball 203 -> 289 cycles, GCC then divided again
    // where it had shared the branch's 1/x^2 with the signals').
    std::map<int, std::set<long>> negative_powers;
    for (const auto& [id, n] : uses) {
        const auto& node = graph_.node(id);
        if (integer_power(node) && node.value.is_negative() && !node.fixed && !defined(id))
            negative_powers[node.args[0]].insert(node.value.to_long());
    }
    for (const auto& [base, exponents] : negative_powers)
        if (exponents.size() >= 2 && !parent_) shared_reciprocal_.insert(base);
    // A varying 1/x used twice or more is one division, named, as well: it
    // pairs with the others (see reciprocal()).
    for (const auto& [id, n] : uses) {
        const auto& node = graph_.node(id);
        if (!parent_ && n >= 2 && integer_power(node) && node.value.is_equal(numeric(-1)) && !node.fixed && !defined(id))
            shared_reciprocal_.insert(node.args[0]);
    }
}

void CppBlock::pair_within(const std::vector<int>& roots) {
    std::set<int> reached;
    std::vector<int> open = roots;
    while (!open.empty()) {
        const int id = open.back();
        open.pop_back();
        if (!reached.insert(id).second) continue;
        for (int a : graph_.node(id).args) open.push_back(a);
    }
    pair_scope_ = std::move(reached);
}

// Whether node `id` can be printed here and now: none of its symbols is a
// name printed later.
bool CppBlock::printable(int id) const {
    if (named(id)) return true;
    const auto& n = graph_.node(id);
    if (n.op == Term::Op::symbol) return !later_.count(n.name);
    for (int a : n.args)
        if (!printable(a)) return false;
    return true;
}

// The node as a temporary's name (printed now if it is not one yet).
std::string CppBlock::named_text(int id) {
    if (leaf(graph_.node(id)) || defined(id)) return print(id, false);
    const std::string text = print(id, false);
    if (named(id)) return text;
    const std::string name = "t" + std::to_string((*counter_)++);
    lines_ += statement(indent_, "const Scalar " + name + " = ", text, ";");
    names_[id] = name;
    return name;
}

bool CppBlock::shares_reciprocal(int base) const {
    for (const CppBlock* b = this; b; b = b->parent_)
        if (b->shared_reciprocal_.count(base)) return true;
    return false;
}

std::string CppBlock::reciprocal(int base) {
    for (const CppBlock* b = this; b; b = b->parent_) {
        const auto it = b->reciprocal_names_.find(base);
        if (it != b->reciprocal_names_.end()) return it->second;
    }
    // Two reciprocals for one division: 1/a = b/(a b), 1/b = a/(a b), three
    // products for a division (14 cycles on a Cortex-M4F, 1 a product).
    // Pairs only, so that a b stays in float's range wherever 1/a and 1/b
    // are. The partner: the first other base, by node, printable here.
    // (Printing a and b may need other reciprocals, even 1/a: those nested
    // calls pair among the rest or divide, and a taken partner, divides.)
    if (!parent_ && !pairing_.count(base) && printable(base)) {
        for (int partner : shared_reciprocal_) {
            if (partner == base || reciprocal_names_.count(partner) || pairing_.count(partner) || !printable(partner) ||
                (pair_scope_ && !pair_scope_->count(partner)))
                continue;
            pairing_.insert(base), pairing_.insert(partner);
            const std::string a = named_text(base), b = named_text(partner);
            pairing_.erase(base), pairing_.erase(partner);
            if (const auto done = reciprocal_names_.find(base); done != reciprocal_names_.end()) return done->second;
            if (reciprocal_names_.count(partner)) break;
            const std::string both = "t" + std::to_string((*counter_)++);
            lines_ += statement(indent_, "const Scalar " + both + " = ", "Scalar(1)/(" + a + "*" + b + ")", ";");
            const std::string over_a = "t" + std::to_string((*counter_)++), over_b = "t" + std::to_string((*counter_)++);
            lines_ += statement(indent_, "const Scalar " + over_a + " = ", b + "*" + both, ";");
            lines_ += statement(indent_, "const Scalar " + over_b + " = ", a + "*" + both, ";");
            operations_ += 4;
            reciprocal_names_[base] = over_a, reciprocal_names_[partner] = over_b;
            return over_a;
        }
    }
    std::string text = print(base, false);
    if (!defined(base) && graph_.node(base).op == Term::Op::add) text = "(" + text + ")";
    const std::string name = "t" + std::to_string((*counter_)++);
    lines_ += statement(indent_, "const Scalar " + name + " = ", "Scalar(1)/" + text, ";");
    ++operations_;
    reciprocal_names_[base] = name;
    return name;
}

// x^k for integer k > 0 as products: k copies of x up to x^4, beyond that by
// repeated squaring into temporaries (x^1000 is 15 products).
std::string CppBlock::power_text(const std::string& b, long k) {
    ++operations_;
    if (k <= 4) {
        std::string s = b;
        for (long i = 1; i < k; ++i) s += "*" + b;
        return s;
    }
    std::string result, square = b;
    for (long e = k; e > 0; e >>= 1) {
        if (e & 1) result += (result.empty() ? "" : "*") + square;
        if (e > 1) {
            const std::string name = "t" + std::to_string((*counter_)++);
            lines_ += indent_ + "const Scalar " + name + " = " + square + "*" + square + ";\n";
            square = name;
        }
    }
    return result;
}

std::string CppBlock::take_lines() {
    std::string out;
    out.swap(lines_);
    return out;
}

std::string CppBlock::expression(int root) { return print(root, true); }

std::string CppBlock::unnamed_expression(int root) { return named(root) ? print(root, true) : text_of(root); }

std::string CppBlock::print(int id, bool) {
    if (coefficients_ && CoefficientSet::is_coefficient(graph_.node(id))) return coefficients_->use(graph_, id);
    for (const CppBlock* b = this; b; b = b->parent_) {
        const auto it = b->names_.find(id);
        if (it != b->names_.end()) return it->second;
    }
    if (const auto& n = graph_.node(id); integer_power(n) && n.value.is_equal(numeric(-1)) && shares_reciprocal(n.args[0]))
        return reciprocal(n.args[0]);
    if (hoist_.count(id)) {
        const std::string text = text_of(id);
        const std::string name = "t" + std::to_string((*counter_)++);
        const char* type = graph_.node(id).op == Term::Op::relation ? "bool" : "Scalar";
        lines_ += statement(indent_, std::string("const ") + type + " " + name + " = ", text, ";");
        names_[id] = name;
        return name;
    }
    return text_of(id);
}

namespace {
// Sums bind loosest: they need parentheses inside products and powers.
bool needs_parentheses(const ExpressionGraph::Node& n) { return n.op == Term::Op::add || n.op == Term::Op::relation; }
}  // namespace

std::string CppBlock::text_of(int id) {
    const auto& n = graph_.node(id);
    auto factor = [&](int child) {
        const std::string s = print(child, false);
        const bool named = defined(child);
        return (!named && needs_parentheses(graph_.node(child))) ? "(" + s + ")" : s;
    };
    auto repeated = [&](int base, long k) { return power_text(factor(base), k); };
    // A factor of a product: returns text and whether it belongs to the denominator.
    auto product_part = [&](int child, bool& denominator) -> std::string {
        const auto& c = graph_.node(child);
        denominator = false;
        // A reciprocal used more than once is computed once (a division),
        // and the products multiply by it: one division per denominator.
        // (Not for parameters: their products stay one factor, one division,
        // which a compiler folds when they are constants.)
        // (Nor for a parameter-only reciprocal read from k: 1/k.kN or 1/p.m
        // divides, as the plain call and the folded one do, and rounds as they do.)
        if (c.op == Term::Op::power && c.value.is_negative() && !named(child) && !(hoist_.count(child) && !c.fixed) &&
            !(c.value.is_integer() && shares_reciprocal(c.args[0]))) {
            denominator = true;
            const numeric e = -c.value;
            if (e.is_integer()) return e.is_equal(numeric(1)) ? factor(c.args[0]) : repeated(c.args[0], e.to_long());
            if (e.is_equal(numeric(1, 2))) return "std::sqrt(" + print(c.args[0], true) + ")";
            return "std::pow(" + print(c.args[0], true) + ", " + scalar_literal(e) + ")";
        }
        return factor(child);
    };
    auto product = [&](const ExpressionGraph::Node& p, bool flip) {
        numeric coefficient = flip ? -1 : 1;
        std::vector<std::string> numerator, denominator;
        for (int a : p.args) {
            if (graph_.node(a).op == Term::Op::number) {
                coefficient *= graph_.node(a).value;
                continue;
            }
            if (graph_.node(a).op == Term::Op::mul) {  // the parameters' factor (see product_factors)
                const std::string s = print(a, false);
                numerator.push_back(defined(a) ? s : "(" + s + ")");
                continue;
            }
            bool below = false;
            std::string s = product_part(a, below);
            (below ? denominator : numerator).push_back(s);
        }
        std::string sign;
        if (coefficient.is_equal(numeric(-1))) sign = "-";
        else if (!coefficient.is_equal(numeric(1))) numerator.insert(numerator.begin(), scalar_literal(coefficient));
        std::string top;
        for (const auto& s : numerator) top += (top.empty() ? "" : "*") + s;
        if (top.empty()) top = "Scalar(1)";
        // n factors over m: n - 1 products, m - 1 more below and one division.
        operations_ += static_cast<int>(std::max<size_t>(numerator.size(), 1) - 1 + denominator.size());
        if (denominator.empty()) return sign + top;
        std::string bottom;
        for (const auto& s : denominator) bottom += (bottom.empty() ? "" : "*") + s;
        // One factor x*x (a square) needs the parenthesis as much as two factors.
        const bool compound = denominator.size() > 1 || bottom.find('*') != std::string::npos;
        return sign + top + "/" + (compound ? "(" + bottom + ")" : bottom);
    };
    auto negative = [&](int child) {
        const auto& c = graph_.node(child);
        if (defined(child) || hoist_.count(child)) return false;
        if (c.op == Term::Op::number) return c.value.is_negative();
        if (c.op == Term::Op::mul)
            for (int a : c.args)
                if (graph_.node(a).op == Term::Op::number && graph_.node(a).value.is_negative()) return true;
        return false;
    };

    switch (n.op) {
        case Term::Op::number: return scalar_literal(n.value);
        case Term::Op::symbol: return graph_.access(n.name);
        case Term::Op::add: {
            std::string s;
            // A negative first term leads with a term that is not, where there
            // is one (a - 0.5 x y, not -0.5 x y + a): a product then prints
            // with its number's magnitude, as the same product does elsewhere,
            // and a compiler shares the two.
            std::vector<int> terms = n.args;
            if (!terms.empty() && negative(terms.front())) {
                const auto lead = std::find_if(terms.begin(), terms.end(), [&](int a) {
                    const auto& c = graph_.node(a);
                    return !negative(a) && !(c.op == Term::Op::add && !defined(a));
                });
                if (lead != terms.end()) std::rotate(terms.begin(), lead, lead + 1);
            }
            for (int a : terms) {
                const auto& c = graph_.node(a);
                if (c.op == Term::Op::add && !defined(a)) {  // the parameters' terms (see sum_terms)
                    s += (s.empty() ? "(" : " + (") + print(a, false) + ")";
                } else if (!s.empty() && negative(a)) {
                    s += " - " + (c.op == Term::Op::number ? scalar_literal(-c.value) : product(c, true));
                } else {
                    s += (s.empty() ? "" : " + ") + print(a, false);
                }
                ++operations_;
            }
            return s;
        }
        case Term::Op::mul: return product(n, false);
        case Term::Op::power: {
            if (n.value.is_integer()) {
                const long k = n.value.to_long();
                if (k > 0) return repeated(n.args[0], k);
                if (shares_reciprocal(n.args[0])) return power_text(reciprocal(n.args[0]), -k);
                return "Scalar(1)/" + (k == -1 ? factor(n.args[0]) : "(" + repeated(n.args[0], -k) + ")");
            }
            if (n.value.is_equal(numeric(1, 2))) return "std::sqrt(" + print(n.args[0], true) + ")";
            if (n.value.is_equal(numeric(-1, 2))) return "Scalar(1)/std::sqrt(" + print(n.args[0], true) + ")";
            if ((n.value * 2).is_integer() && n.value.is_positive()) {
                const long k = (n.value - numeric(1, 2)).to_long();
                return repeated(n.args[0], k) + "*std::sqrt(" + print(n.args[0], true) + ")";
            }
            return "std::pow(" + print(n.args[0], true) + ", " + scalar_literal(n.value) + ")";
        }
        case Term::Op::call: {
            std::string name = (n.name == "sign" || n.name == "side" || n.name.rfind("project", 0) == 0) ? "ctrlgen::" + n.name : "std::" + n.name;
            std::string s = name + "(";
            for (size_t i = 0; i < n.args.size(); ++i) s += (i ? ", " : "") + print(n.args[i], true);
            ++operations_;
            return s + ")";
        }
        case Term::Op::relation: return print(n.args[0], true) + " " + n.name + " " + print(n.args[1], true);
    }
    throw std::logic_error("unknown node");
}

}  // namespace ctrlgen
