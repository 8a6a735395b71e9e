#include "lower/program.hpp"

namespace ctrlgen::lower {

ExprId ExprPool::number(const GiNaC::numeric& v) {
    Expr e;
    e.kind = Expr::Kind::number;
    e.value = v;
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

ExprId ExprPool::mode_value(std::string name) {
    Expr e;
    e.kind = Expr::Kind::mode_value;
    e.name = std::move(name);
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
