#include "lower/program.hpp"

#include <stdexcept>

namespace ctrlgen::lower {

Place place_of(const std::string& text) {
    Place p;
    const size_t open = text.find_first_of("[(");
    const std::string head = text.substr(0, open);
    const size_t dot = head.find('.');
    p.root = head.substr(0, dot);
    if (dot != std::string::npos) p.field = head.substr(dot + 1);
    if (open != std::string::npos) {
        const size_t close = text.find_first_of("])", open);
        if (close == std::string::npos || close + 1 != text.size()) throw std::logic_error("not a place: " + text);
        const std::string inside = text.substr(open + 1, close - open - 1);
        const size_t comma = inside.find(',');
        p.index.push_back(std::stoi(inside.substr(0, comma)));
        if (comma != std::string::npos) p.index.push_back(std::stoi(inside.substr(comma + 1)));
    }
    if (p.root.empty() || p.root.find_first_of(" <>*/+-") != std::string::npos) throw std::logic_error("not a place: " + text);
    return p;
}

ExprId ExprPool::number(const GiNaC::numeric& v) {
    Expr e;
    e.kind = Expr::Kind::number;
    e.value = v;
    return add(std::move(e));
}

ExprId ExprPool::truth(bool value) {
    Expr e;
    e.kind = Expr::Kind::constant;
    e.name = value ? "true" : "false";
    return add(std::move(e));
}

ExprId ExprPool::read(Place p) {
    Expr e;
    e.kind = Expr::Kind::read;
    e.place = std::move(p);
    return add(std::move(e));
}

ExprId ExprPool::group(ExprId inner) {
    Expr e;
    e.kind = Expr::Kind::group;
    e.args = {inner};
    return add(std::move(e));
}

ExprId ExprPool::call(std::string name, std::vector<ExprId> args) {
    Expr e;
    e.kind = Expr::Kind::call;
    e.name = std::move(name);
    e.args = std::move(args);
    return add(std::move(e));
}

ExprId ExprPool::relation(std::string op, ExprId lhs, ExprId rhs) {
    Expr e;
    e.kind = Expr::Kind::relation;
    e.name = std::move(op);
    e.args = {lhs, rhs};
    return add(std::move(e));
}

ExprId ExprPool::logical(std::string op, std::vector<ExprId> args) {
    Expr e;
    e.kind = Expr::Kind::logical;
    e.name = std::move(op);
    e.args = std::move(args);
    return add(std::move(e));
}

ExprId ExprPool::negation(ExprId inner) {
    Expr e;
    e.kind = Expr::Kind::negation;
    e.args = {inner};
    return add(std::move(e));
}

ExprId ExprPool::mode_value(std::string name, std::string module) {
    Expr e;
    e.kind = Expr::Kind::mode_value;
    e.name = std::move(name);
    e.module = std::move(module);
    return add(std::move(e));
}

ExprId ExprPool::product(bool negative, std::vector<ExprId> numerator, std::vector<ExprId> denominator, bool grouped) {
    auto splice = [&](const std::vector<ExprId>& factors) {
        std::vector<ExprId> out;
        for (ExprId f : factors) {
            const Expr& e = (*this)[f];
            if (e.kind == Expr::Kind::product && !e.negative && e.denominator.empty() && !e.args.empty())
                out.insert(out.end(), e.args.begin(), e.args.end());
            else
                out.push_back(f);
        }
        return out;
    };
    Expr e;
    e.kind = Expr::Kind::product;
    e.negative = negative;
    e.args = splice(numerator);
    e.denominator = splice(denominator);
    e.grouped = grouped;
    return add(std::move(e));
}

ExprId ExprPool::sum(std::vector<ExprId> terms, std::vector<bool> negated) {
    Expr e;
    e.kind = Expr::Kind::sum;
    e.args = std::move(terms);
    e.negated = std::move(negated);
    return add(std::move(e));
}

bool ExprPool::multiplies(ExprId id) const {
    const Expr& e = (*this)[id];
    if (e.kind == Expr::Kind::product && (e.args.size() >= 2 || e.denominator.size() >= 2)) return true;
    for (ExprId a : e.args)
        if (multiplies(a)) return true;
    for (ExprId a : e.denominator)
        if (multiplies(a)) return true;
    return false;
}

ExprId ExprPool::invoke(std::string function, std::vector<ExprId> args, std::string module) {
    Expr e;
    e.kind = Expr::Kind::invoke;
    e.name = std::move(function);
    e.module = std::move(module);
    e.args = std::move(args);
    return add(std::move(e));
}

Statement Statement::declare(Type t, std::string name, ExprId value) {
    Statement s;
    s.kind = Kind::declare;
    s.type = std::move(t);
    s.name = std::move(name);
    s.value = value;
    return s;
}

Statement Statement::assign(Place target, ExprId value) {
    Statement s;
    s.kind = Kind::assign;
    s.place = std::move(target);
    s.value = value;
    return s;
}

Statement Statement::if_then(ExprId condition, Block then_block, std::string text) {
    Statement s;
    s.kind = Kind::if_;
    s.value = condition;
    s.then_block = std::move(then_block);
    s.text = std::move(text);
    return s;
}

Statement Statement::ret(std::optional<ExprId> value) {
    Statement s;
    s.kind = Kind::ret;
    s.value = value;
    return s;
}

Statement Statement::ret_named(std::string name) {
    Statement s;
    s.kind = Kind::ret;
    s.name = std::move(name);
    return s;
}

Statement Statement::call(std::string kernel, std::vector<ExprId> args) {
    Statement s;
    s.kind = Kind::call;
    s.name = std::move(kernel);
    s.args = std::move(args);
    return s;
}

Statement Statement::comment(std::string text) {
    Statement s;
    s.kind = Kind::comment;
    s.text = std::move(text);
    return s;
}

bool* lowering_option(LoweringOptions& options, const std::string& name) {
    if (name == "cost_driven_rewrites") return &options.cost_driven_rewrites;
    if (name == "parameter_grouping") return &options.parameter_grouping;
    if (name == "shared_temporaries") return &options.shared_temporaries;
    if (name == "shared_reciprocals") return &options.shared_reciprocals;
    if (name == "paired_reciprocals") return &options.paired_reciprocals;
    if (name == "grouped_inputs") return &options.grouped_inputs;
    if (name == "shared_selection") return &options.shared_selection;
    return nullptr;
}

OperationCounts& OperationCounts::operator+=(const OperationCounts& o) {
    additions += o.additions;
    multiplications += o.multiplications;
    divisions += o.divisions;
    calls += o.calls;
    comparisons += o.comparisons;
    return *this;
}

OperationCounts count_operations(const ExprPool& pool, ExprId id) {
    OperationCounts c;
    const Expr& e = pool[id];
    for (ExprId a : e.args) c += count_operations(pool, a);
    for (ExprId a : e.denominator) c += count_operations(pool, a);
    switch (e.kind) {
        case Expr::Kind::sum: c.additions += static_cast<int>(e.args.size()) - 1; break;
        case Expr::Kind::product: {
            const int top = static_cast<int>(e.args.size()), bottom = static_cast<int>(e.denominator.size());
            c.multiplications += (top > 1 ? top - 1 : 0) + (bottom > 1 ? bottom - 1 : 0);
            c.divisions += bottom > 0 ? 1 : 0;
            break;
        }
        case Expr::Kind::call: c.calls += 1; break;
        case Expr::Kind::relation: c.comparisons += 1; break;
        default: break;
    }
    return c;
}

OperationCounts count_operations(const ExprPool& pool, const Block& block) {
    OperationCounts c;
    for (const Statement& s : block) {
        if (s.value) c += count_operations(pool, *s.value);
        for (ExprId a : s.args) c += count_operations(pool, a);
        c += count_operations(pool, s.then_block);
        c += count_operations(pool, s.else_block);
    }
    return c;
}

}  // namespace ctrlgen::lower
