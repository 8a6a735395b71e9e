#include "print/cpp_printer.hpp"

#include "emit/layout.hpp"
#include "symbolic/functions.hpp"
#include "symbolic/calculus.hpp"

#include <fmt/format.h>

#include <map>
#include <optional>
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

std::string cpp_type(const lower::Type& t) {
    using Kind = lower::Type::Kind;
    switch (t.kind) {
        case Kind::none: return "void";
        case Kind::scalar: return "Scalar";
        case Kind::boolean: return "bool";
        case Kind::integer: return "int";
        case Kind::mode: return "Mode";
        case Kind::vector: {
            static const std::map<std::string, std::string> named = {
                {"kStates", "StateVector"}, {"kInputs", "InputVector"}, {"kDisturbances", "DisturbanceVector"},
                {"kOutputs", "OutputVector"}, {"kControllerStates", "ControllerStateVector"}, {"kMeasurements", "MeasurementVector"}};
            // A size of another module (ekf's kMeasurements) by its value: the alias is that module's.
            if (const auto it = named.find(t.rows_name); it != named.end() && t.module.empty()) return it->second + "<Scalar>";
            return fmt::format("ctrlgen::Vector<Scalar, {}>", t.rows);
        }
        case Kind::matrix:
            return "ctrlgen::Matrix<Scalar, " + (t.rows_name.empty() ? std::to_string(t.rows) : t.rows_name) + ", " +
                   (t.cols_name.empty() ? std::to_string(t.cols) : t.cols_name) + ">";
        case Kind::record: {
            const std::string name = t.module.empty() ? t.name : t.module + "::" + t.name;
            return t.scalar_free ? name : name + "<Scalar>";
        }
    }
    throw std::logic_error("unknown type");
}

std::string cpp_place(const lower::Place& place) {
    std::string s = place.root;
    if (!place.field.empty()) s += "." + place.field;
    if (!place.index_scope.empty()) return s + "[" + place.index_scope + "::" + place.index_name + "]";
    if (place.index.size() == 1) s += fmt::format("[{}]", place.index[0]);
    if (place.index.size() == 2) s += fmt::format("({}, {})", place.index[0], place.index[1]);
    return s;
}

namespace {

// A function of the spec language as the function table spells it
// (std::sqrt, ctrlgen::sin, ctrlgen::sign); the runtime's other kernels are ctrlgen::.
std::string function_name(const std::string& name) {
    if (find_function(name)) return cpp_spelling(name);
    return "ctrlgen::" + name;
}

std::string constant_text(const Expr& e) {
    if (e.name == "pi") return "Scalar(3.14159265358979323846)";
    if (e.name == "true" || e.name == "false") return e.name;
    if (e.name == "zero") return e.place.root + "<Scalar>{}";
    if (!e.place.root.empty()) return "Scalar(" + e.place.root + "::" + e.place.field + ")";
    throw std::logic_error("unknown constant " + e.name);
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
        case Expr::Kind::constant: return constant_text(e);
        case Expr::Kind::read: return cpp_place(e.place);
        case Expr::Kind::sum: return sum_text(pool, e);
        case Expr::Kind::product: return product_text(pool, e);
        case Expr::Kind::group: return "(" + cpp_expression(pool, e.args[0]) + ")";
        case Expr::Kind::call: return function_name(e.name) + "(" + joined(pool, e.args, ", ") + ")";
        case Expr::Kind::relation:
            return cpp_expression(pool, e.args[0]) + " " + e.name + " " + cpp_expression(pool, e.args[1]);
        case Expr::Kind::logical: return joined(pool, e.args, " " + e.name + " ");
        case Expr::Kind::negation: return "!" + cpp_expression(pool, e.args[0]);
        case Expr::Kind::mode_value: return (e.module.empty() ? "" : e.module + "::") + "Mode::" + e.name;
        case Expr::Kind::mode_index: return "static_cast<Scalar>(" + cpp_place(e.place) + ")";
        case Expr::Kind::invoke: return (e.module.empty() ? "" : e.module + "::") + e.name + "(" + joined(pool, e.args, ", ") + ")";
        case Expr::Kind::list: return "{{" + joined(pool, e.args, ", ") + "}}";
    }
    throw std::logic_error("unknown expression kind");
}

namespace {

std::string statement_text(const ExprPool& pool, const Statement& s, const std::string& indent);

// A statement on the line of an `if` without braces: `place = value;`, `call(...);`, `return x;`.
std::optional<std::string> inline_statement(const ExprPool& pool, const Statement& s) {
    switch (s.kind) {
        case Statement::Kind::assign: return cpp_place(s.place) + " = " + cpp_expression(pool, *s.value) + ";";
        case Statement::Kind::call:
            return (s.own ? s.name : function_name(s.name)) + "(" + joined(pool, s.args, ", ") + ");";
        case Statement::Kind::ret:
            if (!s.name.empty()) return "return " + s.name + ";";
            return std::nullopt;
        default: return std::nullopt;
    }
}

std::string if_text(const ExprPool& pool, const Statement& s, const std::string& indent) {
    const std::string condition = cpp_expression(pool, *s.value);
    if (s.then_block.size() == 1 && s.else_block.empty() && s.text.empty())
        if (const auto one = inline_statement(pool, s.then_block[0])) {
            const std::string& note = s.then_block[0].trailing.empty() ? s.trailing : s.then_block[0].trailing;
            return statement(indent, "if (", condition, ") " + *one + (note.empty() ? "" : "  // " + note));
        }
    std::string t = statement(indent, "if (", condition, ") {" + (s.text.empty() ? "" : "  // " + s.text));
    t += cpp_statements(pool, s.then_block, indent + "    ");
    if (!s.else_block.empty()) t += indent + "} else {\n" + cpp_statements(pool, s.else_block, indent + "    ");
    return t + indent + "}\n";
}

// A sum of products on lines broken between its terms, never inside one.
std::string between_terms(const ExprPool& pool, const Statement& s, const std::string& indent) {
    std::vector<std::string> terms;
    const Expr& e = pool[*s.value];
    if (e.kind == Expr::Kind::sum) {
        for (ExprId a : e.args) terms.push_back(cpp_expression(pool, a));
    } else {
        terms.push_back(cpp_expression(pool, *s.value));
    }
    std::string out, line = indent + cpp_place(s.place) + " = " + terms[0];
    for (size_t t = 1; t < terms.size(); ++t) {
        const bool last = t + 1 == terms.size();
        if (line.size() + 3 + terms[t].size() + (last ? 1 : 2) > kLineWidth) {
            out += line + " +\n";
            line = indent + "        " + terms[t];
        } else {
            line += " + " + terms[t];
        }
    }
    return out + line + ";\n";
}

// `return a &&\n           b ...;`: one operand of the conjunction per line.
std::string operand_per_line(const ExprPool& pool, const Statement& s, const std::string& indent) {
    const Expr& e = pool[*s.value];
    if (e.kind != Expr::Kind::logical) return indent + "return " + cpp_expression(pool, *s.value) + ";\n";
    std::string body;
    for (size_t i = 0; i < e.args.size(); ++i)
        body += (i ? " " + e.name + "\n" + indent + "       " : indent + "return ") + cpp_expression(pool, e.args[i]);
    return body + ";\n";
}

// z = heun_step(rates, ...) of a Runge-Kutta-like kernel over a rate function of the module: the function as a lambda.
std::string heun_text(const ExprPool& pool, const Statement& s, const std::string& indent) {
    const Expr& step = pool[*s.value];
    const Expr& rates = pool[step.args[0]];
    std::string t = indent + "const auto rates = [&](Scalar, const ControllerStateVector<Scalar>& at) noexcept {\n";
    t += indent + "    return " + cpp_expression(pool, step.args[0]) + ";\n" + indent + "};\n";
    static_cast<void>(rates);
    return t + indent + cpp_place(s.place) + " = ctrlgen::heun_step(rates, Scalar(0), " + cpp_expression(pool, step.args[1]) +
           ", " + cpp_expression(pool, step.args[2]) + ");\n";
}

std::string declare_text(const ExprPool& pool, const Statement& s, const std::string& indent) {
    const std::string head = (s.mutable_local ? "" : "const ") + cpp_type(s.type) + " " + s.name;
    if (!s.value) return indent + head + "{};\n";
    if (pool[*s.value].kind == Expr::Kind::list) return statement(indent, head, cpp_expression(pool, *s.value), ";");
    return statement(indent, head + " = ", cpp_expression(pool, *s.value), ";");
}

std::string statement_text(const ExprPool& pool, const Statement& s, const std::string& indent) {
    const std::string trailing = s.trailing.empty() ? "" : "  // " + s.trailing;
    switch (s.kind) {
        case Statement::Kind::declare: return declare_text(pool, s, indent);
        case Statement::Kind::assign:
            if (s.layout == Statement::Layout::between_terms) return between_terms(pool, s, indent);
            if (pool[*s.value].kind == Expr::Kind::call && pool[*s.value].name == "heun_step") return heun_text(pool, s, indent);
            return statement(indent, cpp_place(s.place) + " = ", cpp_expression(pool, *s.value), ";" + trailing);
        case Statement::Kind::if_: return if_text(pool, s, indent);
        case Statement::Kind::ret:
            if (!s.name.empty()) return indent + "return " + s.name + ";" + trailing + "\n";
            if (!s.value) return indent + "return;\n";
            if (s.layout == Statement::Layout::operand_per_line) return operand_per_line(pool, s, indent);
            if (pool[*s.value].kind == Expr::Kind::list) {
                const Expr& list = pool[*s.value];
                return statement(indent, "return {{", joined(pool, list.args, ", "), "}};");
            }
            return indent + "return " + cpp_expression(pool, *s.value) + ";" + trailing + "\n";
        case Statement::Kind::call:
            return statement(indent, (s.own ? s.name : function_name(s.name)) + "(", joined(pool, s.args, ", "), ");" + trailing);
        case Statement::Kind::comment: return s.wrap ? comment(indent, s.text) : indent + "// " + s.text + "\n";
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
