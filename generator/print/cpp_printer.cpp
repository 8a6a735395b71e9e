#include "print/cpp_printer.hpp"

#include "emit/layout.hpp"
#include "symbolic/calculus.hpp"

#include <fmt/format.h>

#include <stdexcept>

namespace ctrlgen {

using namespace GiNaC;
using lower::Expr;
using lower::ExprId;
using lower::ExprPool;
using lower::Statement;

std::string scalar_literal(const numeric& n) {
    if (n.is_integer() && abs(n) < numeric(1000000000000000LL)) return "Scalar(" + std::to_string(n.to_long()) + ")";
    return fmt::format("Scalar({})", double_of(n));
}

std::string cpp_place(const lower::Place& place) {
    std::string s = place.root;
    if (!place.field.empty()) s += "." + place.field;
    if (place.index.size() == 1) s += fmt::format("[{}]", place.index[0]);
    if (place.index.size() == 2) s += fmt::format("({}, {})", place.index[0], place.index[1]);
    return s;
}

namespace {

// The runtime's kernels are ctrlgen::, the math functions std::.
std::string function_name(const std::string& name) {
    const bool kernel = name == "sign" || name == "side" || name.rfind("project", 0) == 0;
    return (kernel ? "ctrlgen::" : "std::") + name;
}

std::string joined(const ExprPool& pool, const std::vector<ExprId>& args, const std::string& separator) {
    std::string s;
    for (size_t i = 0; i < args.size(); ++i) s += (i ? separator : "") + cpp_expression(pool, args[i]);
    return s;
}

std::string sum_text(const ExprPool& pool, const Expr& e) {
    std::string s;
    for (size_t i = 0; i < e.args.size(); ++i) {
        const std::string term = cpp_expression(pool, e.args[i]);
        s += i == 0 ? term : (e.negated[i] ? " - " : " + ") + term;
    }
    return s;
}

std::string product_text(const ExprPool& pool, const Expr& e) {
    std::string s = e.negative ? "-" : "";
    s += e.args.empty() ? "Scalar(1)" : joined(pool, e.args, "*");
    if (e.denominator.empty()) return s;
    const std::string below = joined(pool, e.denominator, "*");
    return s + "/" + (e.grouped ? "(" + below + ")" : below);
}

}  // namespace

std::string cpp_expression(const ExprPool& pool, ExprId id) {
    const Expr& e = pool[id];
    switch (e.kind) {
        case Expr::Kind::number: return scalar_literal(e.value);
        case Expr::Kind::constant:
            if (e.name == "pi") return "Scalar(3.14159265358979323846)";
            throw std::logic_error("unknown constant " + e.name);
        case Expr::Kind::read: return cpp_place(e.place);
        case Expr::Kind::sum: return sum_text(pool, e);
        case Expr::Kind::product: return product_text(pool, e);
        case Expr::Kind::group: return "(" + cpp_expression(pool, e.args[0]) + ")";
        case Expr::Kind::call: return function_name(e.name) + "(" + joined(pool, e.args, ", ") + ")";
        case Expr::Kind::relation:
            return cpp_expression(pool, e.args[0]) + " " + e.name + " " + cpp_expression(pool, e.args[1]);
        case Expr::Kind::logical: return joined(pool, e.args, " " + e.name + " ");
        case Expr::Kind::negation: return "!" + cpp_expression(pool, e.args[0]);
        case Expr::Kind::mode_value: return "Mode::" + e.name;
        case Expr::Kind::mode_index: return "static_cast<Scalar>(" + cpp_place(e.place) + ")";
    }
    throw std::logic_error("unknown expression kind");
}

namespace {

std::string type_name(const lower::Type& t) {
    switch (t.kind) {
        case lower::Type::Kind::scalar: return "Scalar";
        case lower::Type::Kind::boolean: return "bool";
        case lower::Type::Kind::mode: return "Mode";
        default: throw std::logic_error("a local of this type has no C++ spelling yet");
    }
}

std::string statement_text(const ExprPool& pool, const Statement& s, const std::string& indent) {
    switch (s.kind) {
        case Statement::Kind::declare:
            return statement(indent, (s.mutable_local ? "" : "const ") + type_name(s.type) + " " + s.name + " = ",
                             cpp_expression(pool, *s.value), ";");
        case Statement::Kind::assign:
            return statement(indent, cpp_place(s.place) + " = ", cpp_expression(pool, *s.value), ";");
        case Statement::Kind::if_: {
            std::string t = statement(indent, "if (", cpp_expression(pool, *s.value),
                                      ") {" + (s.text.empty() ? "" : "  // " + s.text));
            t += cpp_statements(pool, s.then_block, indent + "    ");
            if (!s.else_block.empty()) t += indent + "} else {\n" + cpp_statements(pool, s.else_block, indent + "    ");
            return t + indent + "}\n";
        }
        case Statement::Kind::ret:
            if (!s.name.empty()) return indent + "return " + s.name + ";\n";
            if (!s.value) return indent + "return;\n";
            return statement(indent, "return ", cpp_expression(pool, *s.value), ";");
        case Statement::Kind::call: return statement(indent, function_name(s.name) + "(", joined(pool, s.args, ", "), ");");
        case Statement::Kind::comment: return comment(indent, s.text);
    }
    throw std::logic_error("unknown statement kind");
}

}  // namespace

std::string cpp_statements(const ExprPool& pool, const lower::Block& block, const std::string& indent) {
    std::string out;
    for (const Statement& s : block) out += statement_text(pool, s, indent);
    return out;
}

}  // namespace ctrlgen
