#include "lower/block_lowering.hpp"

#include <algorithm>
#include <stdexcept>

namespace ctrlgen {

using namespace GiNaC;
using lower::ExprId;

namespace {
bool leaf(const ExpressionGraph::Node& n) { return n.op == Term::Op::number || n.op == Term::Op::symbol; }
bool integer_power(const ExpressionGraph::Node& n) { return n.op == Term::Op::power && n.value.is_integer(); }
// Sums bind loosest: they need parentheses inside products and powers.
bool needs_parentheses(const ExpressionGraph::Node& n) { return n.op == Term::Op::add || n.op == Term::Op::relation; }
}  // namespace

LoweringBlock::LoweringBlock(const ExpressionGraph& graph, lower::ExprPool& pool, const LoweringBlock* parent, int* counter)
    : graph_(graph), pool_(pool), parent_(parent), counter_(counter ? counter : &own_counter_),
      coefficients_(parent ? parent->coefficients_ : nullptr) {}

bool LoweringBlock::defined(int id) const {
    return (coefficients_ && CoefficientSet::is_coefficient(graph_.node(id))) || named(id);
}

bool LoweringBlock::named(int id) const {
    for (const LoweringBlock* b = this; b; b = b->parent_)
        if (b->names_.count(id)) return true;
    return false;
}

const std::pair<int, int>* LoweringBlock::scaled(int id) const {
    for (const LoweringBlock* b = this; b; b = b->parent_)
        if (const auto it = b->scaled_.find(id); it != b->scaled_.end()) return &it->second;
    return nullptr;
}

// factor * shared, the factor grouped as a product's parameter factor is.
ExprId LoweringBlock::scaled_expression(const std::pair<int, int>& scale) {
    const ExprId shared = lower(scale.second);
    if (scale.first < 0) return shared;
    const auto& factor = graph_.node(scale.first);
    ++operations_;
    if (factor.op == Term::Op::number) return pool_.product(false, {pool_.number(factor.value), shared});
    const ExprId e = lower(scale.first);
    return pool_.product(false, {factor.op == Term::Op::mul && !defined(scale.first) ? pool_.group(e) : e, shared});
}

void LoweringBlock::count(int id, std::map<int, int>& uses, std::set<int>& seen) const {
    ++uses[id];
    if (!seen.insert(id).second || defined(id) || scaled(id)) return;
    for (int a : graph_.node(id).args) count(a, uses, seen);
}

void LoweringBlock::plan(const std::vector<int>& roots) {
    std::map<int, int> uses;
    std::set<int> seen;
    for (int r : roots) count(r, uses, seen);
    for (const auto& [id, n] : uses) {
        const auto& node = graph_.node(id);
        if (leaf(node) || defined(id)) continue;
        if (n >= 2 && graph_.options().shared_temporaries) hoist_.insert(id);
        // The base of x^k is computed once, whatever it is.
        if (integer_power(node) && !leaf(graph_.node(node.args[0]))) hoist_.insert(node.args[0]);
    }
    // A varying base with two or more negative powers: its reciprocal once,
    // and its powers by products (amb_voltage4: 16 divisions fewer). In the
    // signals' block only: in a mode's branch it cost more on the target
    // (docs/performance.md, "Why the code looks as it does").
    std::map<int, std::set<long>> negative_powers;
    for (const auto& [id, n] : uses) {
        const auto& node = graph_.node(id);
        if (integer_power(node) && node.value.is_negative() && !node.fixed && !defined(id))
            negative_powers[node.args[0]].insert(node.value.to_long());
    }
    if (!graph_.options().shared_reciprocals) return;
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

void LoweringBlock::pair_within(const std::vector<int>& roots) {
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

// Whether node `id` can be lowered here and now: none of its symbols is a
// name lowered later.
bool LoweringBlock::printable(int id) const {
    if (named(id)) return true;
    const auto& n = graph_.node(id);
    if (n.op == Term::Op::symbol) return !later_.count(n.name);
    for (int a : n.args)
        if (!printable(a)) return false;
    return true;
}

ExprId LoweringBlock::read_local(const std::string& name) { return pool_.read(lower::Place{name, {}, {}}); }

// `const tN = value;`, and a read of tN.
ExprId LoweringBlock::declare(ExprId value, bool boolean) {
    const std::string name = "t" + std::to_string((*counter_)++);
    statements_.push_back(lower::Statement::declare(boolean ? lower::Type::boolean() : lower::Type::scalar(), name, value));
    return read_local(name);
}

// The node as a temporary (declared now if it is not one yet).
ExprId LoweringBlock::named_expression(int id) {
    if (leaf(graph_.node(id)) || defined(id)) return lower(id);
    const ExprId e = lower(id);
    if (named(id)) return e;
    const ExprId t = declare(e);
    names_[id] = pool_[t].place.root;
    return t;
}

bool LoweringBlock::shares_reciprocal(int base) const {
    for (const LoweringBlock* b = this; b; b = b->parent_)
        if (b->shared_reciprocal_.count(base)) return true;
    return false;
}

// Two reciprocals for one division: 1/a = b/(a b), 1/b = a/(a b), three
// products for a division (on a Cortex-M4F a division costs 14 products).
// Pairs only, so that a b stays in float's range wherever 1/a and 1/b are.
// The partner: the first other base, by node, printable here. (Lowering a
// and b may need other reciprocals, even 1/a: those nested calls pair among
// the rest or divide, and a taken partner divides.)
std::optional<ExprId> LoweringBlock::paired_reciprocal(int base) {
    if (parent_ || !graph_.options().paired_reciprocals || pairing_.count(base) || !printable(base)) return std::nullopt;
    for (int partner : shared_reciprocal_) {
        if (partner == base || reciprocal_names_.count(partner) || pairing_.count(partner) || !printable(partner) ||
            (pair_scope_ && !pair_scope_->count(partner)))
            continue;
        pairing_.insert(base), pairing_.insert(partner);
        const ExprId a = named_expression(base), b = named_expression(partner);
        pairing_.erase(base), pairing_.erase(partner);
        if (const auto done = reciprocal_names_.find(base); done != reciprocal_names_.end()) return read_local(done->second);
        if (reciprocal_names_.count(partner)) return std::nullopt;
        const ExprId both = declare(pool_.product(false, {}, {a, b}, true));
        const ExprId over_a = declare(pool_.product(false, {b, both}));
        const ExprId over_b = declare(pool_.product(false, {a, both}));
        operations_ += 4;
        reciprocal_names_[base] = pool_[over_a].place.root, reciprocal_names_[partner] = pool_[over_b].place.root;
        return over_a;
    }
    return std::nullopt;
}

ExprId LoweringBlock::reciprocal(int base) {
    for (const LoweringBlock* b = this; b; b = b->parent_) {
        const auto it = b->reciprocal_names_.find(base);
        if (it != b->reciprocal_names_.end()) return read_local(it->second);
    }
    if (const auto paired = paired_reciprocal(base)) return *paired;
    ExprId e = lower(base);
    if (!defined(base) && graph_.node(base).op == Term::Op::add) e = pool_.group(e);
    const ExprId t = declare(pool_.product(false, {}, {e}));
    ++operations_;
    reciprocal_names_[base] = pool_[t].place.root;
    return t;
}

// x^k for integer k > 0 as products: k copies of x up to x^4, beyond that by
// repeated squaring into temporaries (x^1000 is 15 products).
ExprId LoweringBlock::repeated(ExprId b, long k) {
    ++operations_;
    if (k == 1) return b;
    if (k <= 4) return pool_.product(false, std::vector<ExprId>(static_cast<size_t>(k), b));
    std::vector<ExprId> result;
    ExprId square = b;
    for (long e = k; e > 0; e >>= 1) {
        if (e & 1) result.push_back(square);
        if (e > 1) square = declare(pool_.product(false, {square, square}));
    }
    return result.size() == 1 ? result[0] : pool_.product(false, result);
}

lower::Block LoweringBlock::take_statements() {
    lower::Block out;
    out.swap(statements_);
    return out;
}

ExprId LoweringBlock::expression(int root) { return lower(root); }

ExprId LoweringBlock::unnamed_expression(int root) { return named(root) ? lower(root) : node_expression(root); }

ExprId LoweringBlock::lower(int id) {
    if (coefficients_ && CoefficientSet::is_coefficient(graph_.node(id)))
        return pool_.read(coefficients_->use(graph_, id));
    for (const LoweringBlock* b = this; b; b = b->parent_) {
        const auto it = b->names_.find(id);
        if (it != b->names_.end()) return read_local(it->second);
    }
    if (const auto* scale = scaled(id)) return scaled_expression(*scale);
    if (const auto& n = graph_.node(id); integer_power(n) && n.value.is_equal(numeric(-1)) && shares_reciprocal(n.args[0]))
        return reciprocal(n.args[0]);
    if (hoist_.count(id)) {
        const ExprId t = declare(node_expression(id), graph_.node(id).op == Term::Op::relation);
        names_[id] = pool_[t].place.root;
        return t;
    }
    return node_expression(id);
}

ExprId LoweringBlock::factor(int child) {
    const ExprId e = lower(child);
    return (!defined(child) && needs_parentheses(graph_.node(child))) ? pool_.group(e) : e;
}

// A factor of a product, and whether it belongs to the denominator.
ExprId LoweringBlock::product_part(int child, bool& denominator, bool parameter_group) {
    const auto& c = graph_.node(child);
    denominator = false;
    // A reciprocal used more than once is computed once (a division), and
    // the products multiply by it: one division per denominator. (Not for
    // parameters: their products stay one factor, one division, which a
    // compiler folds when they are constants. Nor for a parameter-only
    // reciprocal read from k: 1/k.kN or 1/p.m divides, as the plain call and
    // the folded one do, and rounds as they do.)
    if (c.op == Term::Op::power && c.value.is_negative() && !named(child) && !(hoist_.count(child) && !c.fixed) &&
        !(c.value.is_integer() && shares_reciprocal(c.args[0])) && !(c.fixed && !parameter_group && graph_.options().parameter_reciprocals)) {
        denominator = true;
        const numeric e = -c.value;
        if (e.is_integer()) return e.is_equal(numeric(1)) ? factor(c.args[0]) : repeated(factor(c.args[0]), e.to_long());
        if (e.is_equal(numeric(1, 2))) return pool_.call("sqrt", {lower(c.args[0])});
        return pool_.call("pow", {lower(c.args[0]), pool_.number(e)});
    }
    return factor(child);
}

ExprId LoweringBlock::product(const ExpressionGraph::Node& p, bool flip) {
    numeric coefficient = flip ? -1 : 1;
    std::vector<ExprId> numerator, denominator;
    for (int a : p.args) {
        if (graph_.node(a).op == Term::Op::number) {
            coefficient *= graph_.node(a).value;
            continue;
        }
        if (graph_.node(a).op == Term::Op::mul) {  // the parameters' factor (see product_factors)
            const ExprId e = lower(a);
            numerator.push_back(defined(a) ? e : pool_.group(e));
            continue;
        }
        bool below = false;
        const ExprId e = product_part(a, below, p.fixed);  // within a parameters' factor, one division for all
        (below ? denominator : numerator).push_back(e);
    }
    const bool minus = coefficient.is_equal(numeric(-1));
    if (!minus && !coefficient.is_equal(numeric(1))) numerator.insert(numerator.begin(), pool_.number(coefficient));
    // n factors over m: n - 1 products, m - 1 more below and one division.
    operations_ += static_cast<int>(std::max<size_t>(numerator.size(), 1) - 1 + denominator.size());
    if (denominator.empty() && !minus && numerator.size() == 1) return numerator[0];
    // One factor x*x (a square) needs the parenthesis as much as two factors.
    const bool grouped = denominator.size() > 1 || (denominator.size() == 1 && pool_.multiplies(denominator[0]));
    return pool_.product(minus, numerator, denominator, grouped);
}

bool LoweringBlock::negative(int child) const {
    const auto& c = graph_.node(child);
    if (defined(child) || hoist_.count(child) || scaled(child)) return false;
    if (c.op == Term::Op::number) return c.value.is_negative();
    if (c.op == Term::Op::mul)
        for (int a : c.args)
            if (graph_.node(a).op == Term::Op::number && graph_.node(a).value.is_negative()) return true;
    return false;
}

ExprId LoweringBlock::sum(const ExpressionGraph::Node& n) {
    // A negative first term leads with a term that is not, where there is
    // one (a - 0.5 x y, not -0.5 x y + a): a product then prints with its
    // number's magnitude, as the same product does elsewhere, and a compiler
    // shares the two.
    std::vector<int> terms = n.args;
    if (!terms.empty() && negative(terms.front())) {
        const auto lead = std::find_if(terms.begin(), terms.end(), [&](int a) {
            const auto& c = graph_.node(a);
            return !negative(a) && !(c.op == Term::Op::add && !defined(a));
        });
        if (lead != terms.end()) std::rotate(terms.begin(), lead, lead + 1);
    }
    std::vector<ExprId> args;
    std::vector<bool> negated;
    for (int a : terms) {
        const auto& c = graph_.node(a);
        const bool first = args.empty();
        if (c.op == Term::Op::add && !defined(a)) {  // the parameters' terms (see sum_terms)
            args.push_back(pool_.group(lower(a)));
            negated.push_back(false);
        } else if (!first && negative(a)) {
            args.push_back(c.op == Term::Op::number ? pool_.number(-c.value) : product(c, true));
            negated.push_back(true);
        } else {
            args.push_back(lower(a));
            negated.push_back(false);
        }
        ++operations_;
    }
    return args.size() == 1 ? args[0] : pool_.sum(args, negated);
}

ExprId LoweringBlock::power(const ExpressionGraph::Node& n) {
    const ExprId base = n.args[0];
    if (n.value.is_integer()) {
        const long k = n.value.to_long();
        if (k > 0) return repeated(factor(base), k);
        if (shares_reciprocal(base)) return repeated(reciprocal(base), -k);
        if (k == -1) return pool_.product(false, {}, {factor(base)});
        return pool_.product(false, {}, {repeated(factor(base), -k)}, true);
    }
    if (n.value.is_equal(numeric(1, 2))) return pool_.call("sqrt", {lower(base)});
    if (n.value.is_equal(numeric(-1, 2))) return pool_.product(false, {}, {pool_.call("sqrt", {lower(base)})});
    if ((n.value * 2).is_integer() && n.value.is_positive()) {
        const long k = (n.value - numeric(1, 2)).to_long();
        const ExprId whole = repeated(factor(base), k);
        return pool_.product(false, {whole, pool_.call("sqrt", {lower(base)})});
    }
    return pool_.call("pow", {lower(base), pool_.number(n.value)});
}

ExprId LoweringBlock::node_expression(int id) {
    const auto& n = graph_.node(id);
    switch (n.op) {
        case Term::Op::number: return pool_.number(n.value);
        case Term::Op::symbol: {
            if (n.name == "__pi") {
                lower::Expr pi;
                pi.kind = lower::Expr::Kind::constant;
                pi.name = "pi";
                return pool_.add(pi);
            }
            const ExprId read = pool_.read(graph_.place(n.name));
            if (!graph_.reads_mode(n.name)) return read;
            lower::Expr mode;
            mode.kind = lower::Expr::Kind::mode_index;
            mode.place = graph_.place(n.name);
            return pool_.add(mode);
        }
        case Term::Op::add: return sum(n);
        case Term::Op::mul: return product(n, false);
        case Term::Op::power: return power(n);
        case Term::Op::call: {
            std::vector<ExprId> args;
            for (int a : n.args) args.push_back(lower(a));
            ++operations_;
            return pool_.call(n.name, args);
        }
        case Term::Op::relation: {
            const ExprId lhs = lower(n.args[0]);
            return pool_.relation(n.name, lhs, lower(n.args[1]));
        }
    }
    throw std::logic_error("unknown node");
}

}  // namespace ctrlgen
