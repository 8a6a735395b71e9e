#include "print/c_function.hpp"

#include "symbolic/functions.hpp"

#include "emit/layout.hpp"

#include <set>
#include <stdexcept>

namespace ctrlgen::print::c {

using lower::Expr;
using lower::ExprId;
using lower::Statement;
using lower::Type;

namespace {

// The spec language's functions that C's <math.h> has, by their spec name:
// the double function, whose float twin ends in `f` (sqrtf).
// The runtime's kernels of scalars only (runtime/ctrlgen/runtime.h).
const std::set<std::string>& scalar_kernels() {
    static const std::set<std::string> table = {"sign", "side", "project", "project_step", "saturate"};
    return table;
}

bool is_array(const Type& t) { return t.kind == Type::Kind::vector || t.kind == Type::Kind::matrix; }

// `head` and the parameters joined by ", ", a line broken only between two
// parameters where it would pass the line width, continued eight columns in.
std::string parameter_lines(const std::string& head, const std::vector<std::string>& parameters, const std::string& tail) {
    std::string text = head, line = head;
    for (size_t i = 0; i < parameters.size(); ++i) {
        const std::string item = parameters[i] + (i + 1 < parameters.size() ? "," : tail);
        if (i > 0 && line.size() + 1 + item.size() > kLineWidth) {
            text += "\n        ";
            line = "        ";
        } else if (i > 0) {
            text += " ";
            line += " ";
        }
        text += item;
        line += item;
    }
    return text;
}

}  // namespace

std::string fault_helper(const Names& names, const std::string& record, const Scalar& s) {
    return names.prefix() + "fault_" + record + s.suffix;
}

FunctionPrinter::FunctionPrinter(const Names& names, Scalar scalar, const lower::Function& function)
    : names_(names), scalar_(std::move(scalar)), function_(function), result_is_array_(is_array(function.result)) {
    for (size_t i = 0; i < function.arguments.size(); ++i)
        scope_[argument_name(i)] = {function.arguments[i].type, function.arguments[i].type.kind == Type::Kind::record};
    if (!function.result_name.empty()) scope_[function.result_name] = {function.result, false};
}

std::string FunctionPrinter::argument_name(size_t i) const {
    // C names every parameter of a definition (C++ leaves an unused one unnamed).
    const std::string& name = function_.arguments[i].name;
    return name.empty() ? "unused_" + std::to_string(i) : name;
}

std::string FunctionPrinter::result_array() const {
    return function_.result_name.empty() ? "result" : function_.result_name;
}

std::string FunctionPrinter::declarator(const Type& t, const std::string& name) const {
    const std::string type = names_.value_type(t, scalar_);
    if (!is_array(t)) return type + " " + name;
    return type + " " + name + names_.extent(t);
}

std::string FunctionPrinter::prototype() const {
    std::vector<std::string> parameters;
    for (size_t i = 0; i < function_.arguments.size(); ++i) {
        const lower::Argument& a = function_.arguments[i];
        std::string one;
        if (a.type.kind == Type::Kind::record)
            one = (a.output ? "" : "const ") + names_.value_type(a.type, scalar_) + " *" + argument_name(i);
        else
            one = (is_array(a.type) && !a.output ? "const " : "") + declarator(a.type, argument_name(i));
        parameters.push_back(one);
    }
    // An array result is written into a last argument (C returns no arrays).
    if (result_is_array_) parameters.push_back(declarator(function_.result, result_array()));
    if (parameters.empty()) parameters.push_back("void");
    const std::string result = result_is_array_ ? "void" : names_.value_type(function_.result, scalar_);
    return parameter_lines(result + " " + names_.function_name(function_, scalar_) + "(", parameters, ")");
}

std::string FunctionPrinter::definition() {
    lines_.clear();
    read_roots_.clear();
    // The named result, declared first and zeroed (an array result is the caller's: zeroed entry by entry).
    if (!function_.result_name.empty()) {
        if (result_is_array_)
            for (int i = 0; i < names_.entries(function_.result); ++i)
                lines_ += "    " + function_.result_name + "[" + std::to_string(i) + "] = " +
                          literal(GiNaC::numeric(0), scalar_) + ";\n";
        else
            lines_ += "    " + declarator(function_.result, function_.result_name) + " = {0};\n";
    }
    block(function_.body, "    ");
    // The arguments the body does not read: unused in the program, or passed
    // on by a forwarding call C prints in its place (which may not read them).
    std::string unused;
    for (size_t i = 0; i < function_.arguments.size(); ++i)
        if (!function_.arguments[i].used || !read_roots_.count(argument_name(i))) unused += "    (void)" + argument_name(i) + ";\n";
    // CTRLGEN_C_INLINE (runtime.h: inline, always inlined by GCC and Clang, unless defined otherwise) lets
    // the compiler inline the function within a file as the C++ header's inline functions are; the definition
    // stays external (its header declares it without inline, C99 6.7.4).
    return "CTRLGEN_C_INLINE " + prototype() + "\n{\n" + unused + lines_ + "}\n";
}

// ---------------------------------------------------------------- statements

void FunctionPrinter::block(const lower::Block& statements, const std::string& indent) {
    for (const Statement& s : statements) statement(s, indent);
}

void FunctionPrinter::statement(const Statement& s, const std::string& indent) {
    switch (s.kind) {
        case Statement::Kind::declare: declare(s, indent); return;
        case Statement::Kind::assign: assign(s, indent); return;
        case Statement::Kind::if_: if_(s, indent); return;
        case Statement::Kind::ret: ret(s, indent); return;
        case Statement::Kind::call: call_statement(s, indent); return;
        case Statement::Kind::comment: comment(s, indent); return;
    }
}

// A statement's trailing comment goes after its last line.
static std::string with_trailing(std::string lines, const std::string& trailing) {
    if (trailing.empty()) return lines;
    lines.pop_back();
    return lines + "  // " + comment_safe(trailing) + "\n";
}

void FunctionPrinter::declare(const Statement& s, const std::string& indent) {
    scope_[s.name] = {s.type, false};
    if (is_array(s.type)) {
        if (s.value && names_.module().expressions[*s.value].kind == Expr::Kind::list) {
            lines_ += ctrlgen::statement(indent, (s.mutable_local ? "" : "const ") + declarator(s.type, s.name) + " = ",
                                         expr(*s.value), ";");
            return;
        }
        lines_ += indent + declarator(s.type, s.name) + " = {0};\n";  // the form MISRA C:2012 rule 9.3 allows
        if (s.value) set_array(s.name, s.type, *s.value, indent);
        return;
    }
    const std::string head = (s.mutable_local ? "" : "const ") + declarator(s.type, s.name) + " = ";
    const std::string value = s.value ? expr(*s.value) : (s.type.kind == Type::Kind::record ? "{0}" : "0");
    lines_ += with_trailing(ctrlgen::statement(indent, head, value, ";"), s.trailing);
}

void FunctionPrinter::assign(const Statement& s, const std::string& indent) {
    const Type target = type_of(s.place);
    if (is_array(target)) return set_array(place(s.place), target, *s.value, indent);
    lines_ += with_trailing(ctrlgen::statement(indent, place(s.place) + " = ", expr(*s.value), ";"), s.trailing);
}

void FunctionPrinter::set_array(const std::string& target, const Type& type, ExprId value, const std::string& indent) {
    const Expr& e = names_.module().expressions[value];
    if (e.kind == Expr::Kind::invoke) {
        lines_ += ctrlgen::statement(indent, "", module_call(resolve(e.name, e.args, e.module), e.args, target), ";");
        return;
    }
    if (e.kind == Expr::Kind::call)
        if (const lower::Function* callee = names_.function(e.name, ""); callee && is_array(callee->result)) {
            lines_ += ctrlgen::statement(indent, "", module_call(*callee, e.args, target), ";");
            return;
        }
    if (e.kind == Expr::Kind::list) {
        for (size_t i = 0; i < e.args.size(); ++i)
            lines_ += ctrlgen::statement(indent, target + "[" + std::to_string(i) + "] = ", expr(e.args[i]), ";");
        return;
    }
    if (e.kind != Expr::Kind::read)
        throw std::logic_error("c printer: an array set from neither a function's result nor an array: " + target);
    const std::string source = read(e);
    for (int i = 0; i < names_.entries(type); ++i)
        lines_ += indent + target + "[" + std::to_string(i) + "] = " + source + "[" + std::to_string(i) + "];\n";
}

void FunctionPrinter::if_(const Statement& s, const std::string& indent) {
    // `a | b` of booleans (every limit applied, none skipped) is an int in C (MISRA C:2012 rules 10.1 and
    // 14.4): each operand into a bool first, in order, then their `||`.
    const Expr& condition = names_.module().expressions[*s.value];
    std::string test = expr(*s.value);
    if (condition.kind == Expr::Kind::logical && condition.name == "|") {
        test.clear();
        for (ExprId a : condition.args) {
            const std::string name = "either_" + std::to_string(either_++);
            lines_ += ctrlgen::statement(indent, "const bool " + name + " = ", expr(a), ";");
            test += (test.empty() ? "" : " || ") + name;
        }
    }
    std::string open = ctrlgen::statement(indent, "if (", test, ") {");
    if (!s.text.empty()) open = with_trailing(open, s.text);
    lines_ += open;
    block(s.then_block, indent + "    ");
    if (!s.else_block.empty()) {
        lines_ += indent + "} else {\n";
        block(s.else_block, indent + "    ");
    }
    lines_ += indent + "}\n";
}

void FunctionPrinter::ret(const Statement& s, const std::string& indent) {
    // An array result is already in its argument.
    if (result_is_array_ || (!s.value && s.name.empty())) {
        if (s.value) set_array(result_array(), function_.result, *s.value, indent);
        lines_ += indent + "return;\n";
        return;
    }
    lines_ += ctrlgen::statement(indent, "return ", s.value ? expr(*s.value) : s.name, ";");
}

void FunctionPrinter::call_statement(const Statement& s, const std::string& indent) {
    if (s.name == "fault" && s.args.size() == 1) {
        // fault(out): the C++ header's template over Output and Control, one helper per record here.
        const Expr& out = names_.module().expressions[s.args[0]];
        const lower::Argument parameter{"out", type_of(out.place), true, true};
        lines_ += with_trailing(indent + fault_helper(names_, type_of(out.place).name, scalar_) + "(" +
                                    argument_for(parameter, s.args[0]) + ");\n", s.trailing);
        return;
    }
    if (s.own) {
        lines_ += with_trailing(ctrlgen::statement(indent, "", module_call(resolve(s.name, s.args), s.args, ""), ";"), s.trailing);
        return;
    }
    Expr as_call;
    as_call.kind = Expr::Kind::call;
    as_call.name = s.name;
    as_call.args = s.args;
    lines_ += with_trailing(ctrlgen::statement(indent, "", call(as_call), ";"), s.trailing);
}

void FunctionPrinter::comment(const Statement& s, const std::string& indent) { lines_ += ctrlgen::comment(indent, s.text); }

// ---------------------------------------------------------------- expressions

std::string FunctionPrinter::expr(ExprId id) const {
    const Expr& e = names_.module().expressions[id];
    switch (e.kind) {
        case Expr::Kind::number: return number(e);
        case Expr::Kind::constant: return constant(e);
        case Expr::Kind::read: return read(e);
        case Expr::Kind::sum: return sum(e);
        case Expr::Kind::product: return product(e);
        case Expr::Kind::group: return "(" + expr(e.args.at(0)) + ")";
        case Expr::Kind::call: return call(e);
        case Expr::Kind::relation: return relation(e);
        case Expr::Kind::logical: return logical(e);
        case Expr::Kind::negation: return "!" + expr(e.args.at(0));
        case Expr::Kind::mode_value: return names_.mode_value(e.name, e.module);
        case Expr::Kind::mode_index: return mode_index(e);
        case Expr::Kind::invoke: return module_call(resolve(e.name, e.args, e.module), e.args, "");
        case Expr::Kind::list: return list(e);
    }
    throw std::logic_error("c printer: an expression of no kind");
}

std::string FunctionPrinter::number(const Expr& e) const { return literal(e.value, scalar_); }

std::string FunctionPrinter::constant(const Expr& e) const {
    // The C++ printer's Scalar(3.14159265358979323846): pi to double, then to the scalar.
    if (e.name == "pi") return scalar_.is_float ? "3.1415927f" : "3.141592653589793";
    if (e.name == "true" || e.name == "false") return e.name;
    // A zero record (the Reference a forwarding call passes): a compound literal.
    if (e.name == "zero") return "(" + names_.record_type(e.place.root, scalar_) + "){0}";
    // A constant of a group (design_time::M): the #define, converted as Scalar(design_time::M) converts it.
    if (!e.place.root.empty())
        return (scalar_.is_float ? "(float)" : "") + names_.constant_name(e.place.root + "_" + e.place.field);
    throw std::logic_error("c printer: unknown constant `" + e.name + "`");
}

std::string FunctionPrinter::read(const Expr& e) const { return place(e.place); }

std::string FunctionPrinter::sum(const Expr& e) const {
    std::string s = expr(e.args.at(0));
    for (size_t i = 1; i < e.args.size(); ++i)
        s += (i < e.negated.size() && e.negated[i] ? " - " : " + ") + expr(e.args[i]);
    return s;
}

std::string FunctionPrinter::product(const Expr& e) const {
    std::string top;
    for (ExprId a : e.args) top += (top.empty() ? "" : "*") + expr(a);
    if (top.empty()) top = literal(GiNaC::numeric(1), scalar_);
    std::string s = (e.negative ? "-" : "") + top;
    if (e.denominator.empty()) return s;
    std::string bottom;
    for (ExprId d : e.denominator) bottom += (bottom.empty() ? "" : "*") + expr(d);
    return s + "/" + (e.grouped ? "(" + bottom + ")" : bottom);
}

std::string FunctionPrinter::relation(const Expr& e) const {
    return expr(e.args.at(0)) + " " + e.name + " " + expr(e.args.at(1));
}

std::string FunctionPrinter::logical(const Expr& e) const {
    std::string s;
    for (ExprId a : e.args) s += (s.empty() ? "" : " " + e.name + " ") + expr(a);
    return s;
}

std::string FunctionPrinter::list(const Expr& e) const {
    std::string s;
    for (ExprId a : e.args) s += (s.empty() ? "" : ", ") + expr(a);
    return "{" + s + "}";
}

// The module's function `name` that takes these arguments: C++ picks the
// overload (the coefficients variant takes k), C needs the one by its name.
const lower::Function& FunctionPrinter::resolve(const std::string& name, const std::vector<ExprId>& args,
                                                const std::string& of) const {
    const lower::Function* best = nullptr;
    for (const lower::Function* candidate : names_.callable(of)) {
        const lower::Function& f = *candidate;
        if (f.name != name || f.arguments.size() != args.size()) continue;
        bool fits = true;
        for (size_t i = 0; i < args.size(); ++i) {
            const Expr& a = names_.module().expressions[args[i]];
            if (a.kind != Expr::Kind::read || !a.place.field.empty() || !a.place.index.empty()) continue;
            const auto bound = scope_.find(a.place.root);
            if (bound == scope_.end()) continue;
            const Type& given = bound->second.type;
            const Type& wanted = f.arguments[i].type;
            fits = fits && given.kind == wanted.kind && given.name == wanted.name;
        }
        if (fits && (!best || (best->forwarding && !f.forwarding))) best = &f;
    }
    if (!best) throw std::logic_error("c printer: no function `" + name + "` of these arguments");
    return *best;
}

std::string FunctionPrinter::mode_index(const Expr& e) const {
    // The C++ printer's static_cast<Scalar>(mode): the enumerator's value.
    return "(" + scalar_.type + ")" + place(e.place);
}

std::string FunctionPrinter::call(const Expr& e) const {
    // A function of the spec language as the function table spells it in C (sqrtf, fabs, ctrlgen_sin_f); the
    // runtime's kernels (ctrlgen_sign_f, ...) take their arguments as kernel_call() passes them.
    if (find_function(e.name) && !scalar_kernels().count(e.name)) {
        std::string list;
        for (ExprId a : e.args) list += (list.empty() ? "" : ", ") + expr(a);
        return c_spelling(e.name, scalar_.is_float) + "(" + list + ")";
    }
    if (const lower::Function* callee = names_.function(e.name, "")) return module_call(*callee, e.args, "");
    return kernel_call(e);
}

std::string FunctionPrinter::kernel_call(const Expr& e) const {
    const std::string kernel = "ctrlgen_" + e.name + scalar_.suffix;
    std::string list;
    const auto add = [&](const std::string& a) { list += (list.empty() ? "" : ", ") + a; };
    if (scalar_kernels().count(e.name)) {
        for (ExprId a : e.args) add(expr(a));
    } else if (e.name == "all_finite") {
        return all_finite(e);
    } else if (e.name == "limit") {
        // limit(u, low, high) clamps u in place: its address.
        add("&" + expr(e.args.at(0)));
        for (size_t i = 1; i < e.args.size(); ++i) add(expr(e.args[i]));
    } else if (e.name == "zero_order_hold" && e.args.size() == 5) {
        // (A, B, h, Ad, Bd): the sizes after the matrices, as runtime.h takes them.
        const Type b = type_of(names_.module().expressions[e.args[1]].place);
        add(expr(e.args[0]));
        add(expr(e.args[1]));
        add(std::to_string(names_.rows(b)));
        add(std::to_string(names_.cols(b)));
        for (size_t i = 2; i < 5; ++i) add(expr(e.args[i]));
    } else {
        throw std::logic_error("c printer: no C spelling of the kernel `" + e.name + "`");
    }
    return kernel + "(" + list + ")";
}

std::string FunctionPrinter::all_finite(const Expr& e) const {
    // all_finite(v, more...): v with its size, then the x - x of the more summed (-0 when none: the
    // compiler drops sum + -0, which is exact for every sum, but must add +0, which turns -0 into +0).
    const Expr& vector = names_.module().expressions[e.args.at(0)];
    const int size = vector.kind == Expr::Kind::read ? names_.entries(type_of(vector.place)) : 1;
    std::string more;
    for (size_t i = 1; i < e.args.size(); ++i) {
        const std::string x = expr(e.args[i]);
        more += (more.empty() ? "(" : " + (") + x + " - " + x + ")";
    }
    if (more.empty()) more = "-" + literal(GiNaC::numeric(0), scalar_);
    return "ctrlgen_all_finite" + scalar_.suffix + "(" + expr(e.args[0]) + ", " + std::to_string(size) + ", " +
           more + ")";
}

std::string FunctionPrinter::module_call(const lower::Function& callee, const std::vector<ExprId>& args,
                                         const std::string& result_array) const {
    // A forwarding function C leaves out (its name is another's): the call it forwards to, its arguments
    // the caller's where it passes on its own (a zero Reference as it is).
    if (callee.forwarding && !names_.is_printed(callee)) {
        const Expr& inner = names_.module().expressions[*callee.body.back().value];
        std::vector<ExprId> passed;
        for (ExprId a : inner.args) {
            const Expr& e = names_.module().expressions[a];
            ExprId given = a;
            for (size_t j = 0; j < callee.arguments.size(); ++j)
                if (e.kind == Expr::Kind::read && !callee.arguments[j].name.empty() && e.place.root == callee.arguments[j].name &&
                    e.place.field.empty() && e.place.index.empty())
                    given = args.at(j);
            passed.push_back(given);
        }
        return module_call(resolve(inner.name, passed), passed, result_array);
    }
    std::string list;
    for (size_t i = 0; i < args.size(); ++i) {
        const std::string a = i < callee.arguments.size() ? argument_for(callee.arguments[i], args[i]) : expr(args[i]);
        list += (list.empty() ? "" : ", ") + a;
    }
    if (!result_array.empty()) list += (list.empty() ? "" : ", ") + result_array;
    return names_.function_name(callee, scalar_) + "(" + list + ")";
}

std::string FunctionPrinter::argument_for(const lower::Argument& parameter, ExprId value) const {
    const Expr& e = names_.module().expressions[value];
    if (parameter.type.kind == Type::Kind::record && e.kind == Expr::Kind::constant) return "&" + expr(value);
    if (parameter.type.kind != Type::Kind::record || e.kind != Expr::Kind::read) return expr(value);
    // A record goes by address: a record argument is a pointer already, a local one is not.
    const auto bound = scope_.find(e.place.root);
    const bool pointer = e.place.field.empty() && bound != scope_.end() && bound->second.pointer;
    return (pointer ? "" : "&") + place(e.place);
}

// ---------------------------------------------------------------- places

std::string FunctionPrinter::place(const lower::Place& p) const {
    read_roots_.insert(p.root);
    std::string s = p.root;
    const auto bound = scope_.find(p.root);
    if (bound == scope_.end())
        if (const lower::Constant* c = names_.constant(p.root)) {
            s = names_.constant_name(c->name);
            // A scalar constant is a double #define: converted as Scalar(constant) converts it.
            if (c->type.kind == Type::Kind::scalar && scalar_.is_float) s = "(float)" + s;
        }
    if (!p.field.empty()) s += (bound != scope_.end() && bound->second.pointer ? "->" : ".") + p.field;
    if (!p.index_scope.empty()) return s + "[" + names_.index_name(p.index_scope, p.index_name) + "]";
    if (p.index.size() == 1) s += "[" + std::to_string(p.index[0]) + "]";
    if (p.index.size() == 2) s += "[" + std::to_string(p.index[0] * names_.cols(container_type(p)) + p.index[1]) + "]";
    return s;
}

Type FunctionPrinter::type_of(const lower::Place& p) const {
    return p.index.empty() ? container_type(p) : Type::scalar();
}

Type FunctionPrinter::container_type(const lower::Place& p) const {
    const auto bound = scope_.find(p.root);
    if (bound == scope_.end()) return Type::scalar();
    Type t = bound->second.type;
    if (!p.field.empty()) {
        const lower::Record* r = t.kind == Type::Kind::record ? names_.record(t.name, t.module) : nullptr;
        t = Type::scalar();  // a field of the model's Params, which this module does not declare: a scalar
        if (r)
            for (const lower::Field& f : r->fields)
                if (f.name == p.field) t = f.type;
    }
    return t;
}

}  // namespace ctrlgen::print::c
