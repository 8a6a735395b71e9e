#include "lower/lift.hpp"

#include "symbolic/calculus.hpp"
#include "symbolic/functions.hpp"

#include <fmt/format.h>

#include <optional>
#include <stdexcept>

namespace ctrlgen::lower {

using namespace GiNaC;

std::string place_key(const Place& place) {
    std::string s = place.root;
    if (!place.field.empty()) s += "." + place.field;
    if (place.index.size() == 1) s += fmt::format("[{}]", place.index[0]);
    if (place.index.size() == 2) s += fmt::format("({}, {})", place.index[0], place.index[1]);
    return s;
}

namespace {

// A call as its GiNaC function (the function table's).
ex call_of(const std::string& name, const exvector& a) {
    const FunctionEntry* f = find_function(name);
    if (!f) throw std::logic_error("lift: no expression for a call of " + name);
    return f->make(a);
}

ex constant_of(const Expr& e) {
    if (e.name == "pi") return Pi;
    if (e.name == "true") return 1;
    if (e.name == "false" || e.name == "zero") return 0;
    return realsymbol(e.place.root + "::" + e.place.field);
}

ex relation_of(const std::string& op, const ex& a, const ex& b) {
    if (op == "<") return a < b;
    if (op == "<=") return a <= b;
    if (op == ">") return a > b;
    if (op == ">=") return a >= b;
    if (op == "==") return a == b;
    return a != b;
}

}  // namespace

ex lift(const ExprPool& pool, ExprId id, const std::map<std::string, ex>& values) {
    const Expr& e = pool[id];
    auto arg = [&](ExprId a) { return lift(pool, a, values); };
    switch (e.kind) {
        case Expr::Kind::number: return e.value;
        case Expr::Kind::constant: return constant_of(e);
        case Expr::Kind::read:
        case Expr::Kind::mode_index: {
            const std::string key = place_key(e.place);
            const auto it = values.find(key);
            return it != values.end() ? it->second : ex(realsymbol(key));
        }
        case Expr::Kind::sum: {
            ex s = 0;
            for (size_t i = 0; i < e.args.size(); ++i) s += e.negated[i] ? -arg(e.args[i]) : arg(e.args[i]);
            return s;
        }
        case Expr::Kind::product: {
            ex p = e.negative ? -1 : 1;
            for (ExprId a : e.args) p *= arg(a);
            for (ExprId a : e.denominator) p /= arg(a);
            return p;
        }
        case Expr::Kind::group: return arg(e.args[0]);
        case Expr::Kind::call: {
            exvector a;
            for (ExprId x : e.args) a.push_back(arg(x));
            return call_of(e.name, a);
        }
        case Expr::Kind::relation: return relation_of(e.name, arg(e.args[0]), arg(e.args[1]));
        // A path takes both ways at every if: what a condition is decides no value it computes.
        case Expr::Kind::logical:
        case Expr::Kind::negation: return realsymbol("condition");
        default: throw std::logic_error("lift: a " + std::to_string(static_cast<int>(e.kind)) + " is no expression");
    }
}

namespace {

struct Walk {
    const ExprPool& pool;
    size_t limit;
    std::vector<LiftedPath> returned;

    // A condition that reads a local (`t0`, true) or its negation (`!t0`, false).
    std::optional<std::pair<std::string, bool>> tested_local(ExprId condition) const {
        bool holds = true;
        const Expr* e = &pool[condition];
        if (e->kind == Expr::Kind::negation) holds = false, e = &pool[e->args[0]];
        if (e->kind != Expr::Kind::read || !e->place.field.empty() || !e->place.index.empty()) return std::nullopt;
        return std::make_pair(e->place.root, holds);
    }

    void check() const {
        if (returned.size() > limit) throw std::length_error("lift_paths: more paths than the limit");
    }

    // The paths that fall through `block` from `start`; those that return go to `returned`.
    std::vector<LiftedPath> run(const Block& block, LiftedPath start) {
        std::vector<LiftedPath> current{std::move(start)};
        for (const Statement& s : block) {
            std::vector<LiftedPath> next;
            for (LiftedPath& path : current) step(s, path, next);
            current = std::move(next);
            if (current.size() + returned.size() > limit) throw std::length_error("lift_paths: more paths than the limit");
        }
        return current;
    }

    // A local set to true or false: the ifs that test it on this path take that way only.
    void remember_truth(const std::string& local, const std::optional<ExprId>& value, LiftedPath& path) const {
        path.decided.erase(local);
        if (!value || pool[*value].kind != Expr::Kind::constant) return;
        if (pool[*value].name == "true" || pool[*value].name == "false") path.decided[local] = pool[*value].name == "true";
    }

    void step(const Statement& s, LiftedPath& path, std::vector<LiftedPath>& next) {
        switch (s.kind) {
            case Statement::Kind::declare:
                path.values[s.name] = s.value ? lift(pool, *s.value, path.values) : ex(0);
                remember_truth(s.name, s.value, path);
                break;
            case Statement::Kind::assign:
                if (pool[*s.value].kind == Expr::Kind::mode_value) path.mode = pool[*s.value].name;
                else path.values[place_key(s.place)] = lift(pool, *s.value, path.values);
                remember_truth(place_key(s.place), s.value, path);
                break;
            case Statement::Kind::call:
                if (s.own && s.name == "fault") path.mode = "fault";
                break;
            case Statement::Kind::ret: returned.push_back(path); check(); return;
            case Statement::Kind::if_: {
                const auto local = tested_local(*s.value);
                const auto known = local ? path.decided.find(local->first) : path.decided.end();
                for (const bool then : {true, false}) {
                    if (known != path.decided.end() && known->second != (then == local->second)) continue;
                    LiftedPath way = path;
                    if (local) way.decided[local->first] = then == local->second;
                    for (LiftedPath& p : run(then ? s.then_block : s.else_block, std::move(way))) next.push_back(std::move(p));
                }
                return;
            }
            case Statement::Kind::comment: break;
        }
        next.push_back(std::move(path));
    }
};

}  // namespace

std::vector<LiftedPath> lift_paths(const ExprPool& pool, const Block& block, std::map<std::string, ex> values, size_t limit) {
    Walk walk{pool, limit, {}};
    LiftedPath start;
    start.values = std::move(values);
    for (LiftedPath& p : walk.run(block, start)) walk.returned.push_back(std::move(p));  // the end of a void function
    return walk.returned;
}

}  // namespace ctrlgen::lower
