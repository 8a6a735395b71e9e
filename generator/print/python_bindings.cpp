#include "print/python_bindings.hpp"

#include "print/cpp_header.hpp"
#include "print/cpp_printer.hpp"

#include <stdexcept>

namespace ctrlgen::print {

namespace {

using lower::Function;
using lower::Module;
using Kind = lower::Type::Kind;

// A C++ string literal of `text` (UTF-8 kept; a control character a space).
std::string literal(const std::string& text) {
    std::string s = "\"";
    for (const char c : text) {
        if (c == '"' || c == '\\') s += '\\', s += c;
        else if (c == '\n') s += "\\n";
        else if (static_cast<unsigned char>(c) < 0x20) s += ' ';
        else s += c;
    }
    return s + "\"";
}

std::string joined(const std::vector<std::string>& lines) {
    std::string s;
    for (const std::string& line : lines) s += (s.empty() ? "" : "\n") + line;
    return s;
}

// Whether the C++ header refuses its float instantiation (a parameter-only value beyond float's range).
bool refuses_float(const Module& module) {
    for (const Function& f : module.functions)
        if (!f.outside_float.empty()) return true;
    return false;
}

bool is_array(const lower::Type& t) { return t.kind == Kind::vector || t.kind == Kind::matrix; }

// A record: its class, a property per field (NumPy arrays for vectors and matrices, scalars refusing
// a value that is not finite), `_fields` and repr. A record without scalars is one C++ type for both
// modules: bound in the double module, the float module names the same class.
std::string record_binding(const lower::Record& r) {
    const std::string type = r.scalar_dependent ? r.name + "<Scalar>" : r.name;
    std::string s = "    {\n";
    std::string indent = "        ";
    if (!r.scalar_dependent) {
        s += "        if constexpr (!std::is_same_v<Scalar, double>) {\n            m.attr(\"" + r.name + "\") = f64.attr(\"" +
             r.name + "\");\n        } else {\n";
        indent = "            ";
    }
    s += indent + "py::class_<" + type + "> r(m, \"" + r.name + "\", " + literal(joined(r.doc)) + ", py::module_local());\n";
    s += indent + "r.def(py::init<>());\n";
    std::string names;
    for (const lower::Field& f : r.fields) {
        const std::string member = "&" + type + "::" + f.name;
        const std::string doc = literal(f.doc);
        if (is_array(f.type))
            s += indent + "ctrlgen::python::vector_property(r, \"" + f.name + "\", \"" + r.name + "\", " + member + ", " + doc + ");\n";
        else if (f.type.kind == Kind::scalar)
            s += indent + "ctrlgen::python::scalar_property(r, \"" + f.name + "\", \"" + r.name + "\", " + member + ", " + doc + ");\n";
        else s += indent + "r.def_readwrite(\"" + f.name + "\", " + member + ", " + doc + ");\n";
        names += ", \"" + f.name + "\"";
    }
    s += indent + "r.attr(\"_fields\") = py::make_tuple(" + (names.empty() ? "" : names.substr(2)) + ");\n";
    s += indent + "ctrlgen::python::readable(r, \"" + r.name + "\");\n";
    if (!r.scalar_dependent) s += "        }\n";
    return s + "    }\n";
}

// The Mode enumeration (scope ""): one C++ enum for both modules, bound in the double one.
std::string mode_binding(const lower::Enumeration& modes) {
    std::string s = "    if constexpr (std::is_same_v<Scalar, double>) {\n";
    s += "        py::enum_<Mode> e(m, \"Mode\", " + literal(joined(modes.doc)) + ", py::module_local());\n";
    for (const std::string& v : modes.values) s += "        e.value(\"" + v + "\", Mode::" + v + ");\n";
    return s + "    } else {\n        m.attr(\"Mode\") = f64.attr(\"Mode\");\n    }\n";
}

// Index names (state_names, input_names, ...), constants, and the design-time values.
std::string names_binding(const Module& module) {
    std::string s;
    for (const lower::Enumeration& e : module.enumerations) {
        if (e.scope.empty()) continue;
        std::string names, docs;
        for (size_t i = 0; i < e.values.size(); ++i) {
            names += (i ? ", " : "") + literal(e.values[i]);
            docs += (i ? ", " : "") + literal(i < e.docs.size() ? e.docs[i] : "");
        }
        s += "    m.attr(\"" + e.scope + "_names\") = py::make_tuple(" + names + ");\n";
        s += "    m.attr(\"" + e.scope + "_docs\") = py::make_tuple(" + docs + ");\n";
    }
    bool design_time = false;
    for (const lower::Constant& c : module.constants) {
        const std::string value = c.type.kind == Kind::boolean ? "py::bool_(" + c.value + ")"
                                  : c.type.kind == Kind::integer ? "py::int_(" + c.value + ")"
                                                                 : "py::float_(static_cast<double>(" + c.value + "))";
        if (c.scope == "design_time") {
            if (!design_time) s += "    py::dict design_time;\n";
            design_time = true;
            s += "    design_time[\"" + c.name + "\"] = " + value + ";\n";
        } else if (c.scope.empty()) {
            s += "    m.attr(\"" + c.name + "\") = " + value + ";\n";
        }
    }
    if (design_time) s += "    m.attr(\"design_time\") = design_time;\n";
    return s;
}

// The name an argument has in Python: its own, or what the C++ leaves unnamed where the function does not
// read it (a law without states: its Memory, the period dt).
std::string python_name(const lower::Argument& a, size_t index) {
    if (!a.name.empty()) return a.name;
    if (a.type.kind == Kind::record) return "memory";
    return a.type.kind == Kind::scalar ? "dt" : "arg" + std::to_string(index);
}

// One function as a Python overload: arrays and numbers checked on the way in (ctrlgen/python.hpp), a
// vector or matrix result returned as a new array, a record as the bound class.
std::string function_binding(const Function& f) {
    std::string parameters, arguments, keywords;
    for (size_t i = 0; i < f.arguments.size(); ++i) {
        const lower::Argument& a = f.arguments[i];
        const std::string name = python_name(a, i), type = cpp_type(a.type);
        if (is_array(a.type) && a.output) throw std::logic_error("python: an output array argument of " + f.name);
        std::string parameter = a.output ? type + "& " + name : "const " + type + "& " + name;
        std::string argument = name;
        if (is_array(a.type)) {
            parameter = "const ctrlgen::python::ArrayOf<" + type + ">& " + name;
            argument = "ctrlgen::python::from_array<" + type + ">(" + name + ", \"" + name + "\")";
        } else if (a.type.kind == Kind::scalar) {
            parameter = "Scalar " + name;
            argument = "ctrlgen::python::finite(" + name + ", \"" + name + "\")";
        }
        parameters += (i ? ", " : "") + parameter;
        arguments += (i ? ", " : "") + argument;
        keywords += ", py::arg(\"" + name + "\")";
    }
    const std::string call = f.name + "(" + arguments + ")";
    std::string body;
    if (f.result.kind == Kind::none) body = call + ";";
    else if (is_array(f.result)) body = "return ctrlgen::python::to_array(" + call + ");";
    else body = "return " + call + ";";
    return "    m.def(\"" + f.name + "\", [](" + parameters + ") { " + body + " }" + keywords + ", " + literal(f.doc) + ");\n";
}

// `template <typename Scalar> void bind_python(m, f64)` in the module's namespace.
std::string module_binding(const Module& module) {
    const bool law = !module.law.empty();
    std::string s = "namespace " + module.model + " {\n" + (law ? "namespace " + module.law + " {\n" : "");
    s += "\ntemplate <typename Scalar>\nvoid bind_python(py::module_& m, py::module_& f64) {\n";
    s += "    static_cast<void>(f64);\n";
    s += names_binding(module);
    for (const lower::Enumeration& e : module.enumerations)
        if (e.scope.empty()) s += mode_binding(e);
    for (const lower::Record& r : module.records) s += record_binding(r);
    for (const Function& f : module.functions) s += function_binding(f);
    s += "}\n\n";
    return s + (law ? "}  // namespace " + module.law + "\n" : "") + "}  // namespace " + module.model + "\n\n";
}

// The preprocessor condition under which a law's or an observer's submodule is compiled: always, unless
// CTRLGEN_PYTHON_SELECT is defined; then where CTRLGEN_PYTHON_<name> is, or that of a law whose loop
// uses it (ctrlgen.build(spec, laws=[...]): a module of the laws a script needs compiles in a fraction
// of the time).
std::string selected(const Module& module, const std::vector<const Module*>& laws) {
    std::string condition = "!defined(CTRLGEN_PYTHON_SELECT) || defined(CTRLGEN_PYTHON_" + module.law + ")";
    for (const Module* law : laws)
        for (const std::string& used : law->uses)
            if (used == module.law) condition += " || defined(CTRLGEN_PYTHON_" + law->law + ")";
    return condition;
}

std::string submodule_doc(const Module& module) {
    std::string doc = (module.law.empty() ? module.model : module.law) + " (" + module.spec_identity + ")";
    for (const std::string& paragraph : module.banner) doc += "\n\n" + paragraph;
    return literal(doc);
}

}  // namespace

std::string python_module_source(const Module& model, const std::vector<const Module*>& observers,
                                 const std::vector<const Module*>& laws) {
    std::vector<const Module*> modules = observers;
    modules.insert(modules.end(), laws.begin(), laws.end());
    std::string s = cpp_banner(model.spec_identity);
    s += "// The Python module `" + model.model + "` (pybind11): the headers of this folder bound for double\n"
         "// and, in its submodule f32, for float (docs/python.md). Build it with `python3 -m ctrlgen build\n"
         "// SPEC`, or by hand: c++ -O2 -std=c++17 -shared -fPIC $(python3 -m pybind11 --includes)\n"
         "// -I RUNTIME python_module.cpp -o " + model.model + "$(python3-config --extension-suffix).\n";
    s += "#include <type_traits>\n\n#include \"ctrlgen/python.hpp\"\n#include \"model.hpp\"\n";
    for (const Module* m : modules) s += "#include \"" + m->law + ".hpp\"\n";
    s += "\nnamespace py = pybind11;\n\n";
    s += module_binding(model);
    for (const Module* m : modules) s += module_binding(*m);
    s += "PYBIND11_MODULE(" + model.model + ", m) {\n";
    s += "    m.doc() = " + submodule_doc(model) + ";\n";
    s += "    py::module_ f32 = m.def_submodule(\"f32\", \"the same in float (Scalar = float)\");\n";
    s += "    " + model.model + "::bind_python<double>(m, m);\n";
    s += "#ifndef CTRLGEN_PYTHON_DOUBLE_ONLY\n    " + model.model + "::bind_python<float>(f32, m);\n#endif\n";
    for (const Module* module : modules) {
        const std::string name = module->law, qualified = model.model + "::" + name;
        s += "#if " + selected(*module, laws) + "\n";
        s += "    {\n        py::module_ sub = m.def_submodule(\"" + name + "\", " + submodule_doc(*module) + ");\n";
        s += "        " + qualified + "::bind_python<double>(sub, sub);\n";
        if (refuses_float(*module))
            s += "        sub.attr(\"float_refused\") = py::str(\"its C++ header refuses float: a parameter-only value beyond "
                 "float's range\");\n";
        else
            s += "#ifndef CTRLGEN_PYTHON_DOUBLE_ONLY\n        py::module_ sub32 = f32.def_submodule(\"" + name + "\", " +
                 submodule_doc(*module) + ");\n        " + qualified + "::bind_python<float>(sub32, sub);\n#endif\n";
        s += "    }\n#endif\n";
    }
    return s + "}\n";
}

}  // namespace ctrlgen::print
