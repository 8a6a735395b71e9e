#include "print/c_printer.hpp"

#include "emit/layout.hpp"
#include "print/c_function.hpp"
#include "print/c_names.hpp"
#include "print/cpp_header.hpp"

#include <cctype>
#include <set>
#include <stdexcept>

namespace ctrlgen::print {

using namespace c;
using lower::Type;

namespace {

std::string upper(std::string s) {
    for (char& ch : s) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
    return s;
}

// The C runtime version these files are printed for (runtime/ctrlgen/runtime.h).
constexpr int kRuntimeVersion = 6;

// The C++ header's first lines (which output_folder.hpp recognises as
// ctrlgen's), then the module's paragraphs.
std::string banner(const lower::Module& m) {
    std::string s = cpp_banner(m.spec_identity);
    for (const std::string& paragraph : m.banner) s += comment("", paragraph);
    return s;
}

std::string doc_lines(const std::string& indent, const std::string& doc) {
    return doc.empty() ? std::string() : comment(indent, doc);
}

std::string doc_lines(const std::string& indent, const std::vector<std::string>& lines) {
    std::string s;
    for (const std::string& line : lines) s += comment(indent, line);
    return s;
}

std::string field_line(const std::string& declaration, const std::string& doc) {
    return "    " + declaration + ";" + (doc.empty() ? "" : "  // " + comment_safe(doc)) + "\n";
}

std::string constants(const Names& names) {
    std::string s;
    for (const lower::Constant& c : names.module().constants) {
        s += doc_lines("", c.doc);
        const std::string name = names.constant_name(c.scope.empty() ? c.name : c.scope + "_" + c.name);
        if (c.type.kind == Type::Kind::integer) {
            s += "enum { " + name + " = " + c.value + " };\n";
        } else {
            const bool floating = c.type.kind == Type::Kind::scalar && c.value.find_first_of(".eE") == std::string::npos;
            s += "#define " + name + " (" + c.value + (floating ? ".0" : "") + ")\n";
        }
    }
    return s.empty() ? s : s + "\n";
}

std::string enumeration(const Names& names, const lower::Enumeration& e) {
    if (e.values.empty()) return "";  // C has no empty enumeration (a model without disturbances)
    const bool mode = e.name == "Mode";
    const std::string scope = mode ? "mode" : (e.scope.empty() ? e.name : e.scope);
    std::string s = doc_lines("", e.doc) + (mode || !e.name.empty() ? "typedef enum {\n" : "enum {\n");
    for (size_t i = 0; i < e.values.size(); ++i) {
        const std::string doc = i < e.docs.size() ? e.docs[i] : std::string();
        s += "    " + names.prefix() + scope + "_" + e.values[i] + " = " + std::to_string(i) +
             (i + 1 < e.values.size() ? "," : "") + (doc.empty() ? "" : "  // " + comment_safe(doc)) + "\n";
    }
    if (mode) return s + "} " + names.mode_type() + ";\n\n";
    return s + (e.name.empty() ? "};\n\n" : "} " + names.prefix() + e.name + ";\n\n");
}

std::string record(const Names& names, const lower::Record& r, const Scalar& s) {
    const std::string type = names.record_type(r.name, s);
    std::string text = doc_lines("", r.doc) + "typedef struct {\n";
    for (const lower::Field& f : r.fields) {
        text += doc_lines("    ", f.comment_above);
        const std::string base = names.value_type(f.type, s);
        const bool array = f.type.kind == Type::Kind::vector || f.type.kind == Type::Kind::matrix;
        const std::string shape = f.type.kind == Type::Kind::matrix
                                          ? std::to_string(names.rows(f.type)) + " x " + std::to_string(names.cols(f.type)) + ", row-major"
                                          : std::string();
        const std::string doc = shape.empty() ? f.doc : (f.doc.empty() ? shape : f.doc + " (" + shape + ")");
        text += field_line(base + " " + f.name + (array ? names.extent(f.type) : ""), doc);
    }
    if (r.fields.empty()) text += field_line("uint8_t unused", "C has no empty struct");
    return text + "} " + type + ";\n\n";
}

// The record with its fields' defaults (a number or a Mode enumerator each; a field of a record with
// defaults, that record's defaults function), the rest zero.
std::string defaults_definition(const Names& names, const lower::Record& r, const Scalar& s) {
    const std::string type = names.record_type(r.name, s);
    std::string text = type + " " + names.defaults_function(r, s) + "(void)\n{\n    " + type + " r = {0};\n";
    for (const lower::Field& f : r.fields) {
        if (const lower::Record* inner = names.field_record(f); !f.initial && inner && names.has_defaults(*inner)) {
            text += "    r." + f.name + " = " + names.defaults_function(*inner, s, f.type.module) + "();\n";
            continue;
        }
        if (!f.initial) continue;
        const lower::Expr& e = names.module().expressions[*f.initial];
        const std::string value = e.kind == lower::Expr::Kind::mode_value ? names.mode_value(e.name) : literal(e.value, s);
        if (e.kind != lower::Expr::Kind::mode_value && e.kind != lower::Expr::Kind::number)
            throw std::logic_error("c printer: the default of " + r.name + "." + f.name + " is no number");
        text += "    r." + f.name + " = " + value + ";\n";
    }
    return text + "    return r;\n}\n\n";
}

// The functions printed: every function the name policy keeps (c_names.hpp)
// in both scalar types, but a float twin the C++ header refuses.
struct Printed {
    const lower::Function* function;
    Scalar scalar;
};

std::vector<Printed> printed_functions(const Names& names) {
    std::vector<Printed> out;
    for (const Scalar& s : {double_scalar(), float_scalar()})
        for (const lower::Function* f : names.printed())
            if (!s.is_float || f->outside_float.empty()) out.push_back({f, s});
    return out;
}

std::string prototypes(const Names& names) {
    std::string s;
    for (const Scalar& sc : {double_scalar(), float_scalar()})
        for (const lower::Record& r : names.module().records)
            if (names.has_defaults(r) && (r.scalar_dependent || !sc.is_float))
                s += "// " + r.name + " with its fields' defaults.\n" + names.record_type(r.name, sc) + " " +
                     names.defaults_function(r, sc) + "(void);\n\n";
    for (const Printed& p : printed_functions(names))
        s += doc_lines("", p.function->notes) + doc_lines("", p.function->doc) +
             FunctionPrinter(names, p.scalar, *p.function).prototype() + ";\n\n";
    for (const lower::Function& f : names.module().functions)
        if (!f.outside_float.empty()) {
            std::string why = names.function_name(f, float_scalar()) + " is not generated: in float, ";
            for (size_t i = 0; i < f.outside_float.size(); ++i) why += (i ? "; " : "") + f.outside_float[i];
            s += comment("", why + " (beyond float's range).") + "\n";
        }
    return s;
}

std::string header(const Names& names, const std::string& file) {
    const lower::Module& m = names.module();
    const std::string guard = upper(names.prefix()) + "H";
    std::string s = banner(m) + "#ifndef " + guard + "\n#define " + guard + "\n\n";
    s += "#include <math.h>\n#include <stdbool.h>\n#include <stdint.h>\n\n#include \"ctrlgen/runtime.h\"\n";
    if (!m.law.empty()) s += "#include \"model.h\"\n";
    for (const std::string& used : m.uses) s += "#include \"" + used + ".h\"\n";
    const std::string version = std::to_string(kRuntimeVersion);
    s += "\n#if CTRLGEN_RUNTIME_C_VERSION != " + version + "\n#error \"" + file +
         " was generated for ctrlgen's C runtime version " + version + "\"\n#endif\n\n";
    s += "#ifdef __cplusplus\nextern \"C\" {\n#endif\n\n";
    s += constants(names);
    for (const lower::Enumeration& e : m.enumerations) s += enumeration(names, e);
    for (const Scalar& sc : {double_scalar(), float_scalar()})
        for (const lower::Record& r : m.records)
            if (r.scalar_dependent || !sc.is_float) s += record(names, r, sc);
    s += prototypes(names);
    return s + "#ifdef __cplusplus\n}\n#endif\n\n#endif  // " + guard + "\n";
}

// fault(out) of a record with the inputs u and the mode (Output, Control):
// u zeroed, the mode `fault`. The C++ header's one template, a function per
// record and scalar type here, of internal linkage.
// The records a fault(out) of the module is called on: the named result's or an argument's type.
void fault_records(const lower::Module& m, const lower::Function& f, const lower::Block& block, std::set<std::string>& out) {
    for (const lower::Statement& st : block) {
        if (st.kind == lower::Statement::Kind::call && st.name == "fault" && st.args.size() == 1) {
            const std::string& root = m.expressions[st.args[0]].place.root;
            if (root == f.result_name) out.insert(f.result.name);
            for (const lower::Argument& a : f.arguments)
                if (a.name == root) out.insert(a.type.name);
        }
        fault_records(m, f, st.then_block, out);
        fault_records(m, f, st.else_block, out);
    }
}

std::string fault_helpers(const Names& names, const Scalar& s) {
    std::set<std::string> called;
    for (const lower::Function* f : names.printed()) fault_records(names.module(), *f, f->body, called);
    std::string text;
    for (const lower::Record& r : names.module().records) {
        if (!called.count(r.name)) continue;
        const lower::Field* u = nullptr;
        bool mode = false;
        for (const lower::Field& f : r.fields) {
            if (f.name == "u" && f.type.kind == Type::Kind::vector) u = &f;
            mode = mode || (f.name == "mode" && f.type.kind == Type::Kind::mode);
        }
        if (!u || !mode) continue;
        text += "static void " + fault_helper(names, r.name, s) + "(" + names.record_type(r.name, s) + " *out)\n{\n";
        for (int i = 0; i < names.entries(u->type); ++i)
            text += "    out->u[" + std::to_string(i) + "] = " + literal(GiNaC::numeric(0), s) + ";\n";
        text += "    out->mode = " + names.mode_value("fault") + ";\n}\n\n";
    }
    return text;
}

std::string source(const Names& names, const std::string& header_name) {
    std::string s = banner(names.module()) + "#include \"" + header_name + "\"\n\n";
    for (const Scalar& sc : {double_scalar(), float_scalar()}) s += fault_helpers(names, sc);
    for (const Scalar& sc : {double_scalar(), float_scalar()})
        for (const lower::Record& r : names.module().records)
            if (names.has_defaults(r) && (r.scalar_dependent || !sc.is_float)) s += defaults_definition(names, r, sc);
    for (const Printed& p : printed_functions(names)) s += FunctionPrinter(names, p.scalar, *p.function).definition() + "\n";
    while (s.size() > 1 && s[s.size() - 2] == '\n') s.pop_back();
    return s;
}

}  // namespace

std::vector<std::pair<std::string, std::string>> print_c(const lower::Module& module, const lower::Module* model,
                                                         std::vector<const lower::Module*> used) {
    const Names names(module, model, std::move(used));
    const std::string stem = module.law.empty() ? "model" : module.law;
    return {{stem + ".h", header(names, stem + ".h")}, {stem + ".c", source(names, stem + ".h")}};
}

}  // namespace ctrlgen::print
