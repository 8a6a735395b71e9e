// A law's module as CONTROLLER.hpp, an observer's as OBSERVER.hpp (print/cpp_header.hpp).
#include "print/cpp_header.hpp"

#include "emit/layout.hpp"
#include "print/cpp_printer.hpp"

#include <fmt/format.h>

#include <stdexcept>

namespace ctrlgen {

using lower::Function;
using lower::Module;

namespace {

const lower::Record& record(const Module& module, const std::string& name) {
    for (const lower::Record& r : module.records)
        if (r.name == name) return r;
    throw std::logic_error("the module has no record " + name);
}

const lower::Record* find_record(const Module& module, const std::string& name) {
    for (const lower::Record& r : module.records)
        if (r.name == name) return &r;
    return nullptr;
}

const lower::Enumeration* find_enumeration(const Module& module, const std::string& scope) {
    for (const lower::Enumeration& e : module.enumerations)
        if (e.scope == scope && (scope.empty() ? e.name == "Mode" : true)) return &e;
    return nullptr;
}

const lower::Constant& constant(const Module& module, const std::string& name) {
    for (const lower::Constant& c : module.constants)
        if (c.name == name && c.scope.empty()) return c;
    throw std::logic_error("the module has no constant " + name);
}

std::string lines(const std::vector<std::string>& comment_lines, const std::string& indent = "") {
    std::string s;
    for (const std::string& line : comment_lines) s += indent + "// " + line + "\n";
    return s;
}

std::string field_text(const Module& module, const lower::Field& f) {
    std::string declaration = cpp_type(f.type) + " " + f.name;
    if (f.initial) declaration += " = " + cpp_expression(module.expressions, *f.initial) + ";";
    else declaration += f.zeroed ? "{};" : ";";
    return lines(f.comment_above, "    ") + cpp_field("    ", declaration, cpp_doc_comment(f.doc));
}

std::string record_text(const Module& module, const lower::Record& r) {
    std::string s = lines(r.doc) + (r.scalar_dependent ? "template <typename Scalar>\n" : "") + "struct " + r.name + " {";
    if (r.fields.empty() && !r.scalar_dependent) return s + "};\n\n";
    s += "\n";
    for (const lower::Field& f : r.fields) s += field_text(module, f);
    return s + "};\n\n";
}

// An argument as C++ declares it: const T& name, T& name, Scalar dt, or the type alone.
std::string argument_text(const lower::Argument& a) {
    const std::string type = cpp_type(a.type);
    const bool by_value = a.type.kind == lower::Type::Kind::scalar;
    std::string s = by_value ? type : (a.output ? "" : "const ") + type + "&";
    return a.name.empty() ? s : s + " " + a.name;
}

// `template <typename Scalar>\ninline Result<Scalar> name(LEAD,` then the other arguments on continuation lines of
// at most kLineWidth columns, and `) noexcept {`. LEAD: p and c, or k.
std::string signature(const Function& f) {
    const bool with_k = f.arguments[0].name == "k";
    const size_t lead = with_k ? 1 : 2;
    std::string s = "template <typename Scalar>\ninline " + cpp_type(f.result) + " " + f.name + "(";
    for (size_t i = 0; i < lead; ++i) s += (i ? ", " : "") + argument_text(f.arguments[i]);
    s += ",\n";
    const std::string indent(32, ' ');
    std::string line = indent;
    for (size_t i = lead; i < f.arguments.size(); ++i) {
        const std::string piece = argument_text(f.arguments[i]) + (i + 1 < f.arguments.size() ? "," : ") noexcept {");
        if (line.size() > indent.size() && line.size() + 1 + piece.size() > kLineWidth) {
            s += line + "\n";
            line = indent;
        }
        line += (line.size() > indent.size() ? " " : "") + piece;
    }
    return s + line + "\n";
}

std::string one_line_signature(const Function& f) {
    std::string args;
    for (const lower::Argument& a : f.arguments) args += (args.empty() ? "" : ", ") + argument_text(a);
    return "template <typename Scalar>\n" + std::string(f.compile_time ? "constexpr " : "inline ") + cpp_type(f.result) + " " +
           f.name + "(" + args + ") noexcept {";
}

// The plain step() of a law with states: its own two lines.
std::string step_signature(const Module& module, const Function& f) {
    const lower::Argument& measured = f.arguments[2];
    return "template <typename Scalar>\ninline Control<Scalar> step(const Params<Scalar>& p, const Gains<Scalar>& c, " +
           argument_text(measured) + ",\n                           " + (module.shape.tracks ? "const Reference<Scalar>& r, " : "") +
           "Memory<Scalar>& memory, Scalar dt) noexcept {\n";
}

std::string function_text(const Module& module, const Function& f) {
    std::string s = lines(f.notes);
    if (!f.doc.empty()) s += comment("", f.doc);
    const bool law_call = f.arguments.size() > 2 && (f.arguments[0].name == "k" || f.arguments[0].name == "p") &&
                          (f.arguments[0].name == "k" || f.arguments[1].name == "c");
    if (f.name == "step" && f.variant.empty() && !f.forwarding && module.shape.has_states) s += step_signature(module, f);
    else if (law_call) s += signature(f);
    else s += one_line_signature(f) + (f.body.empty() ? "}\n\n" : "\n");
    if (f.body.empty()) return s;
    if (f.forwarding) return s + "    return " + cpp_expression(module.expressions, *f.body[0].value) + ";\n}\n\n";
    s += cpp_float_guard(f.outside_float, module.model + "::" + module.law);
    for (const lower::Argument& a : f.arguments)
        if (!a.used && !a.name.empty()) s += "    static_cast<void>(" + a.name + ");\n";
    if (!f.result_name.empty()) s += "    " + cpp_type(f.result) + " " + f.result_name + "{};\n";
    return s + cpp_statements(module.expressions, f.body, "    ") + "}\n\n";
}

}  // namespace

namespace {

std::string head(const Module& module) {
    std::string s = cpp_banner(module.spec_identity);
    for (const std::string& paragraph : module.banner) s += comment("", paragraph);
    s += "#pragma once\n\n#include <cmath>\n#include <cstdint>\n\n#include \"ctrlgen/runtime.hpp\"\n#include \"model.hpp\"\n";
    for (const std::string& used : module.uses) s += "#include \"" + used + ".hpp\"\n";
    s += "\nnamespace " + module.model + " {\nnamespace " + module.law + " {\n\n";
    s += record_text(module, record(module, "Gains"));
    if (const auto* reference = find_record(module, "Reference")) s += record_text(module, *reference);
    if (const auto* measured = find_enumeration(module, "measurement")) {
        s += lines(measured->doc);
        s += "constexpr int kMeasurements = " + constant(module, "kMeasurements").value + ";\nnamespace measurement {\n";
        s += enumeration("enum : int { ", measured->values, " };") + "}  // namespace measurement\n";
        s += "template <typename Scalar>\nusing MeasurementVector = ctrlgen::Vector<Scalar, kMeasurements>;\n\n";
    }
    const lower::Enumeration& modes = *find_enumeration(module, "");
    s += lines(modes.doc) + enumeration("enum class Mode : std::uint8_t { ", modes.values, " };") + "\n";
    s += record_text(module, record(module, "Output")) + record_text(module, record(module, "Control"));
    // In place, so that every return of evaluate() and control() returns the one named result (a copy per return
    // costs more than the law on the target).
    s += "// What evaluate() and control() return on a fault: u zero, the mode `fault` (the signals\n"
         "// of an Output are kept, for the diagnosis).\n"
         "template <typename Result>\nconstexpr void fault(Result& out) noexcept {\n"
         "    out.u = {};\n    out.mode = Mode::fault;\n}\n\n";
    if (module.shape.has_states) {
        s += "constexpr int kControllerStates = " + constant(module, "kControllerStates").value + ";\n";
        s += "namespace controller_state {\n" + enumeration("enum : int { ", find_enumeration(module, "controller_state")->values, " };") +
             "}  // namespace controller_state\n";
        s += "template <typename Scalar>\nusing ControllerStateVector = ctrlgen::Vector<Scalar, kControllerStates>;\n\n";
    }
    if (module.shape.has_states || module.shape.remembers_mode) s += record_text(module, record(module, "Memory"));
    return s;
}

bool takes_unnamed_memory(const Function& f) {
    for (const lower::Argument& a : f.arguments)
        if (a.name.empty() && a.type.kind == lower::Type::Kind::record) return true;
    return false;
}

std::string design_check(const Module& module, const Function& f) {
    std::string s =
        "// The Params fields this law was designed with and does not read (the comment at the top):\n"
        "// design_matches(p) is false when p holds another value of one of them (beyond 1e-6 of it).\n"
        "// Check it where the parameters are set, not per call; it is constexpr, so constant\n"
        "// parameters can be held to the design by static_assert(design_matches(p)).\n";
    s += "constexpr int kDesignTimeParameters = " + constant(module, "kDesignTimeParameters").value + ";\n";
    std::string values;
    for (const lower::Constant& c : module.constants)
        if (c.scope == "design_time") values += "constexpr double " + c.name + " = " + c.value + ";\n";
    if (!values.empty()) s += "namespace design_time {\n" + values + "}  // namespace design_time\n";
    std::string text = function_text(module, f);
    return s + text.substr(0, text.size() - 1);  // one blank line follows, not two
}

std::string measure_text(const Module& module, const Function& f) {
    const std::string measured = cpp_type(f.result);
    std::string s = "// What evaluate() measures and what it keeps, spelled the same for every controller.\n";
    s += "template <typename Scalar>\nusing Measurements = " + measured + ";\n";
    std::string text = function_text(module, f);
    const std::string declared = "inline " + measured + " measure(";
    text.replace(text.find(declared), declared.size(), "inline Measurements<Scalar> measure(");
    s += text.substr(0, text.size() - 1);
    s += "template <typename Scalar>\nusing ControllerMemory = " + std::string(module.shape.has_states ? "Memory<Scalar>" : "Memory") + ";\n";
    for (const char* name : {"kTracks", "kHasStates"}) {
        const lower::Constant& c = constant(module, name);
        s += "constexpr bool " + c.name + " = " + c.value + ";" + (c.doc.empty() ? "" : "  // " + c.doc) + "\n";
    }
    return s;
}

}  // namespace

std::string cpp_law_header(const Module& module) {
    std::string s = head(module);
    bool memory_printed = false;  // a law without states or mode: its Memory before the first call that takes one
    for (const Function& f : module.functions) {
        if (f.name == "coefficients") s += record_text(module, record(module, "Coefficients"));
        if (f.forwarding && f.name == "evaluate" && takes_unnamed_memory(f) && !memory_printed) {
            s += record_text(module, record(module, "Memory"));
            memory_printed = true;
        }
        if (f.variant == "loop") s += record_text(module, record(module, "Loop"));  // before the first loop step()
        if (f.name == "measure") s += measure_text(module, f);
        else if (f.name == "design_matches") s += design_check(module, f) + "\n";
        else s += function_text(module, f);
    }
    return s + "}  // namespace " + module.law + "\n}  // namespace " + module.model + "\n";
}

std::string cpp_observer_header(const Module& module) {
    std::string s = cpp_banner(module.spec_identity);
    for (const std::string& paragraph : module.banner) s += comment("", paragraph);
    s += "#pragma once\n\n#include <cmath>\n#include <cstdint>\n\n#include \"ctrlgen/runtime.hpp\"\n#include \"model.hpp\"\n\n";
    s += "namespace " + module.model + " {\nnamespace " + module.law + " {\n\n";
    s += record_text(module, record(module, "Gains"));
    const lower::Enumeration& measured = *find_enumeration(module, "measurement");
    s += lines(measured.doc) + "constexpr int kMeasurements = " + constant(module, "kMeasurements").value + ";\nnamespace measurement {\n";
    s += enumeration("enum : int { ", measured.values, " };") + "}  // namespace measurement\n";
    s += "template <typename Scalar>\nusing MeasurementVector = ctrlgen::Vector<Scalar, kMeasurements>;\n\n";
    const lower::Enumeration& modes = *find_enumeration(module, "");
    s += lines(modes.doc) + enumeration("enum class Mode : std::uint8_t { ", modes.values, " };") + "\n";
    s += record_text(module, record(module, "Memory")) + record_text(module, record(module, "Estimate"));
    for (const Function& f : module.functions) {
        if (f.name == "coefficients") s += record_text(module, record(module, "Coefficients"));
        s += function_text(module, f);
    }
    return s + "}  // namespace " + module.law + "\n}  // namespace " + module.model + "\n";
}

}  // namespace ctrlgen
