#include "lower/expression_graph.hpp"

#include "lower/block_lowering.hpp"

#include "emit/layout.hpp"
#include "emit/printed_form.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/definition.hpp"
#include "symbolic/double_range.hpp"
#include "symbolic/functions.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>

namespace ctrlgen {

using namespace GiNaC;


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
                                 std::set<std::string> parameters, lower::LoweringOptions options)
    : constants_(std::move(constants)), parameters_(std::move(parameters)), options_(options) {
    for (const auto& [symbol, text] : access) {
        // The previous mode, compared with a mode's index in a guard.
        constexpr const char* kModeRead = "static_cast<Scalar>(";
        if (text.rfind(kModeRead, 0) == 0) {
            access_.emplace(symbol, lower::place_of(text.substr(20, text.size() - 21)));
            mode_reads_.insert(symbol);
        } else {
            access_.emplace(symbol, lower::place_of(text));
        }
    }
    parameters_.insert("__pi");
}

const Term& ExpressionGraph::term_of(const ex& e) {
    if (const auto known = terms_.find(&ex_to<basic>(e)); known != terms_.end()) return known->second;
    // Each definition replaced by the printed form of its own expression: one
    // subterm, which CSE computes once however many expressions use it.
    auto rewritten = [&](const ex& x) { return options_.cost_driven_rewrites ? printed_form(x, parameters_) : x; };
    const ex printed = rewritten(constants_.nops() ? e.subs(constants_) : e);
    ex inlined = replace_definitions(printed, rewritten);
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
    const bool grouping = options_.parameter_grouping;
    if (t.op == Term::Op::mul && grouping)
        if (const auto inner = coefficient_into_sum(t)) {
            const int id = add(*inner);
            by_key_[t.key] = id;
            return id;
        }
    Node n{t.op, t.value, t.name, {}, fixed(t), t.key};
    if (t.op == Term::Op::mul && grouping) n.args = product_factors(t);
    else if (t.op == Term::Op::add && grouping) n.args = sum_terms(t);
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
// more terms have none (a term's sum factor of such terms counts as one:
// absorbs()).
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
        if (divides_after(a, coefficient)) return std::nullopt;
        bare_terms += absorbs(a, coefficient) ? 0 : 1;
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

// Whether t times the number `by` divides by a parameter, where t
// multiplies by a coefficient: 2/epsilon r times 1/2 is r/epsilon.
bool ExpressionGraph::divides_after(const Term& t, const numeric& by) const {
    if (t.op != Term::Op::mul) return false;
    numeric number = by;
    const Term* constant = nullptr;
    for (const Term& f : t.args) {
        if (f.op == Term::Op::number) number *= f.value;
        else if (fixed(f) && constant) return false;  // two parameters stay a coefficient
        else if (fixed(f)) constant = &f;
    }
    return constant && abs(number).is_equal(numeric(1)) && constant->op == Term::Op::power && constant->value.is_negative();
}

// Whether the number `by` multiplies t at no cost: t has a constant of its
// own that the number combines with (a number, a parameter), or is a product
// with a sum of such terms, which the number goes on into (1/2 of
// (a x + b r) x is (a/2 x + b/2 r) x). Not where the product would be left
// dividing by a parameter (1/2 of 2/epsilon r is r/epsilon, a division,
// where 2/epsilon was a coefficient computed ahead).
bool ExpressionGraph::absorbs(const Term& t, const numeric& by) const {
    if (fixed(t)) return true;
    if (t.op != Term::Op::mul || divides_after(t, by)) return false;
    for (const Term& f : t.args)
        if (f.op == Term::Op::number ? !abs(f.value).is_equal(numeric(1)) : fixed(f)) return true;  // a constant of its own
    for (const Term& f : t.args)
        if (f.op == Term::Op::add && !by_key_.count(f.key) &&
            std::all_of(f.args.begin(), f.args.end(), [&](const Term& a) { return absorbs(a, by); }))
            return true;
    return false;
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

// A varying term as its coefficient (its parameters and its number's
// magnitude; none without a parameter) and the rest with the number's sign.
std::optional<std::pair<Term, Term>> ExpressionGraph::coefficient_of(const Term& t) const {
    if (t.op != Term::Op::mul) return std::nullopt;
    numeric number = 1;
    std::vector<Term> coefficient, rest;
    for (const Term& a : t.args) {
        if (a.op == Term::Op::number) number *= a.value;
        else (fixed(a) ? coefficient : rest).push_back(a);
    }
    // A number alone is no coefficient here: coefficient_into_sum() moves numbers into sums, and
    // taking them out again would undo it, over and over.
    if (coefficient.empty() || rest.empty()) return std::nullopt;
    coefficient.push_back(number_term(abs(number)));
    rest.push_back(number_term(number.is_negative() ? -1 : 1));
    return std::make_pair(product_term(std::move(coefficient)), product_term(std::move(rest)));
}

// The varying terms of a sum in their order, those of one coefficient up to
// its sign as that coefficient times the sum of their rests, at the first's
// place: k x1 - k r1 is k (x1 - r1), one product less (a tracking error,
// which the expanded form splits into a term per signal).
std::vector<Term> ExpressionGraph::common_coefficients(const std::vector<const Term*>& varying) const {
    std::map<std::string, std::vector<size_t>> members;  // coefficient's key -> its terms
    std::vector<std::optional<std::pair<Term, Term>>> split;
    for (size_t i = 0; i < varying.size(); ++i) {
        split.push_back(coefficient_of(*varying[i]));
        if (split.back()) members[split.back()->first.key].push_back(i);
    }
    std::vector<Term> out;
    for (size_t i = 0; i < varying.size(); ++i) {
        const std::vector<size_t>* group = split[i] ? &members.at(split[i]->first.key) : nullptr;
        if (!group || group->size() < 2) {
            out.push_back(*varying[i]);
        } else if (group->front() == i) {
            std::vector<Term> rests;
            for (size_t j : *group) rests.push_back(split[j]->second);
            // In the sign a product gives it, so that k (x1 - r1) and -k (x1 - r1) share x1 - r1.
            bool flipped = false;
            const Term rest = signed_sum(sum_term(std::move(rests)), flipped);
            out.push_back(product_term({number_term(flipped ? -1 : 1), split[i]->first, rest}));
        }
    }
    return out;
}

// The operands of a sum: the sum of its terms that do not change within a
// call first (one number when the parameters are constants), then the others,
// those of one coefficient grouped (common_coefficients).
std::vector<int> ExpressionGraph::sum_terms(const Term& sum) {
    std::vector<Term> fixed_terms;
    std::vector<const Term*> varying;
    for (const Term& a : sum.args) {
        if (fixed(a)) fixed_terms.push_back(a);
        else varying.push_back(&a);
    }
    const std::vector<Term> grouped = common_coefficients(varying);
    std::vector<int> args;
    if (varying.empty() || fixed_terms.size() < 2) {
        if (grouped.size() == varying.size()) {
            for (const Term& a : sum.args) args.push_back(add(a));
            return args;
        }
        for (const Term& a : fixed_terms) args.push_back(add(a));
    } else {
        args.push_back(add(sum_term(std::move(fixed_terms))));
    }
    for (const Term& a : grouped) args.push_back(add(a));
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
    if (op == "^" && args.size() == 2 && args[0].find('*') != std::string::npos) return "(" + args[0] + ")^" + args[1];
    if (op == "*" || op == "^") return out;
    return op + "(" + out + ")";
}

std::string infix(const std::string& key) {
    size_t at = 0;
    std::string out = infix(key, at);
    for (size_t pi = out.find("__pi"); pi != std::string::npos; pi = out.find("__pi")) out.replace(pi, 4, "pi");
    return out;
}

}  // namespace

std::string key_formula(const std::string& key) { return infix(key); }

Term ExpressionGraph::term(int id) const {
    const Node& n = node(id);
    Term t{n.op, n.value, n.name == "__pi" ? "pi" : n.name, {}, n.key};
    for (int a : n.args) t.args.push_back(term(a));
    return t;
}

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
                if (const FunctionEntry* f = find_function(n.name)) {
                    std::vector<double> args;
                    for (size_t k = 0; k < n.args.size(); ++k) args.push_back(arg(k));
                    v = f->value(args.data());
                }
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

const lower::Place& ExpressionGraph::place(const std::string& symbol) const {
    const auto it = access_.find(symbol);
    if (it == access_.end()) throw std::logic_error("the lowering has no place for the symbol `" + symbol + "`");
    return it->second;
}

namespace {
bool leaf(const ExpressionGraph::Node& n) { return n.op == Term::Op::number || n.op == Term::Op::symbol; }
}  // namespace

bool CoefficientSet::is_coefficient(const ExpressionGraph::Node& n) {
    return n.fixed && !leaf(n) && n.op != Term::Op::relation;
}

lower::Place CoefficientSet::use(const ExpressionGraph& graph, int id) {
    const std::string& key = graph.node(id).key;
    const auto known = by_key_.find(key);
    if (known != by_key_.end()) return lower::Place{"k", "k" + std::to_string(known->second), {}};
    const size_t index = count_++;
    by_key_.emplace(key, index);
    pending_.emplace_back(id, index);
    forms_.push_back(to_text(graph.term(id)));
    return lower::Place{"k", "k" + std::to_string(index), {}};
}

void CoefficientSet::finish(const ExpressionGraph& graph) {
    LoweringBlock block(graph, *target_, nullptr, &counter_);
    std::vector<int> roots;
    for (const auto& [id, index] : pending_) roots.push_back(id);
    block.plan(roots);
    for (const auto& [id, index] : pending_) {
        // Not itself named: where another coefficient divides by it, it divides
        // as in the plain call (1/p.m, not a temporary multiplied by).
        const lower::ExprId value = block.unnamed_expression(id);
        for (lower::Statement& t : block.take_statements()) statements_.push_back(std::move(t));
        statements_.push_back(lower::Statement::assign(lower::Place{"k", "k" + std::to_string(index), {}}, value));
    }
    pending_.clear();
}

}  // namespace ctrlgen
