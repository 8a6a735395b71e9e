// Writes the C++ source of test_c99_equals_cpp: for every spec given, every
// function of its model's and its laws' lowered modules, double and float,
// called through the C++ header (generated/) and through the C99 files
// (`generate --language c99`) at the same random arguments, every result and
// every argument the function writes compared bit for bit (two NaNs are
// equal). The calls are printed from the modules' functions and records, so
// a function, an argument or a field added to the program is compared
// without anyone listing it.
//
//   c99_compare_source OUT.cpp SPEC...
#include "generated_c.hpp"
#include "lower/lower.hpp"
#include "pipeline.hpp"
#include "print/c_names.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <iostream>
#include <set>

using namespace ctrlgen;
using lower::Type;
namespace c = ctrlgen::print::c;

namespace {

bool is_array(const Type& t) { return t.kind == Type::Kind::vector || t.kind == Type::Kind::matrix; }

// The C++ spellings of the module's types, for scalar type S.
struct CppNames {
    const lower::Module& module;
    const c::Names& names;
    // The namespace of a record of this module (`of` empty) or of the used module `of`, else of the model.
    std::string space(const std::string& record, const std::string& of = {}) const {
        if (!of.empty()) return "::" + module.model + "::" + of + "::";
        for (const lower::Record& r : module.records)
            if (r.name == record) return "::" + module.model + (module.law.empty() ? "" : "::" + module.law) + "::";
        return "::" + module.model + "::";
    }
    // The module's namespace: the model's, or the law's inside it.
    std::string functions() const { return "::" + module.model + (module.law.empty() ? "" : "::" + module.law) + "::"; }
    std::string type(const Type& t, const c::Scalar& s) const {
        const std::string scalar = s.type;
        switch (t.kind) {
            case Type::Kind::scalar: return scalar;
            case Type::Kind::boolean: return "bool";
            case Type::Kind::integer: return "int";
            case Type::Kind::mode: return functions() + "Mode";
            case Type::Kind::vector: return fmt::format("ctrlgen::Vector<{}, {}>", scalar, names.rows(t));
            case Type::Kind::matrix: return fmt::format("ctrlgen::Matrix<{}, {}, {}>", scalar, names.rows(t), names.cols(t));
            case Type::Kind::record: {
                const lower::Record* r = names.record(t.name, t.module);
                return space(t.name, t.module) + t.name + (t.scalar_free || (r && !r->scalar_dependent) ? "" : "<" + scalar + ">");
            }
            case Type::Kind::none: return "void";
        }
        return "void";
    }
};

int mode_count(const lower::Module& m) {
    for (const lower::Enumeration& e : m.enumerations)
        if (e.name == "Mode") return static_cast<int>(e.values.size());
    return 1;
}

// Sets the C++ value `cpp` and the C value `cc` of type t to one random value.
// `near_default`: the record's fields keep their defaults' magnitude (Params, Gains).
std::string fill(const CppNames& n, const Type& t, const std::string& cpp, const std::string& cc, bool near_default,
                 const c::Scalar& s) {
    const std::string S = s.type;
    switch (t.kind) {
        case Type::Kind::scalar:
            return near_default ? fmt::format("    r.near({}, {});\n", cpp, cc) : fmt::format("    r.any({}, {});\n", cpp, cc);
        case Type::Kind::boolean: return fmt::format("    {} = {} = r.flip();\n", cpp, cc);
        case Type::Kind::integer: return fmt::format("    {} = {} = r.index(4);\n", cpp, cc);
        case Type::Kind::mode:
            return fmt::format("    {{ const int m = r.index({}); {} = static_cast<{}>(m); {} = static_cast<{}>(m); }}\n",
                               mode_count(n.module), cpp, n.type(t, s), cc, n.names.mode_type());
        case Type::Kind::vector:
        case Type::Kind::matrix:
            return fmt::format("    for (int i = 0; i < {}; ++i) r.{}({}.data[i], {}[i]);\n", n.names.entries(t),
                               near_default ? "near" : "any", cpp, cc);
        case Type::Kind::record: {
            std::string text;
            if (const lower::Record* r = n.names.record(t.name, t.module))
                for (const lower::Field& f : r->fields)
                    text += fill(n, f.type, cpp + "." + f.name, cc + "." + f.name, near_default, s);
            return text;
        }
        case Type::Kind::none: return "";
    }
    return "";
}

// Expects the C++ value and the C value of type t to be the same.
std::string compare(const CppNames& n, const Type& t, const std::string& cpp, const std::string& cc, const std::string& what) {
    switch (t.kind) {
        case Type::Kind::scalar: return fmt::format("    expect_same({}, {}, \"{}\", trial);\n", cpp, cc, what);
        case Type::Kind::boolean:
        case Type::Kind::integer:
        case Type::Kind::mode:
            return fmt::format("    EXPECT_EQ(static_cast<int>({}), static_cast<int>({})) << \"{}\" << \" trial \" << trial;\n",
                               cpp, cc, what);
        case Type::Kind::vector:
        case Type::Kind::matrix:
            return fmt::format("    for (int i = 0; i < {}; ++i) expect_same({}.data[i], {}[i], \"{}\", trial, i);\n",
                               n.names.entries(t), cpp, cc, what);
        case Type::Kind::record: {
            std::string text;
            if (const lower::Record* r = n.names.record(t.name, t.module))
                for (const lower::Field& f : r->fields)
                    text += compare(n, f.type, cpp + "." + f.name, cc + "." + f.name, what + "." + f.name);
            return text;
        }
        case Type::Kind::none: return "";
    }
    return "";
}

std::string c_declaration(const c::Names& names, const Type& t, const std::string& name, const c::Scalar& s) {
    if (is_array(t)) return names.value_type(t, s) + " " + name + "[" + std::to_string(std::max(1, names.entries(t))) + "] = {0}";
    if (t.kind == Type::Kind::record) return names.value_type(t, s) + " " + name + " = {}";
    return names.value_type(t, s) + " " + name + " = {}";
}

// The body of one test: random arguments, both calls, the comparisons.
std::string call_both(const CppNames& n, const lower::Function& f, const c::Scalar& s) {
    std::string text, cpp_args, c_args;
    for (size_t i = 0; i < f.arguments.size(); ++i) {
        const lower::Argument& a = f.arguments[i];
        const std::string name = a.name.empty() ? "unnamed" + std::to_string(i) : a.name;
        const std::string cpp = name + "_cpp", cc = name + "_c";
        text += "    " + n.type(a.type, s) + " " + cpp + "{};\n    " + c_declaration(n.names, a.type, cc, s) + ";\n";
        const bool near = a.type.kind == Type::Kind::record && (a.type.name == "Params" || a.type.name == "Gains");
        text += fill(n, a.type, cpp, cc, near, s);
        if (a.type.kind == Type::Kind::scalar && (a.name == "dt" || a.name.empty())) text += "    " + cpp + " = " + cc + " = r.step();\n";
        cpp_args += (cpp_args.empty() ? "" : ", ") + cpp;
        c_args += (c_args.empty() ? "" : ", ") + std::string(a.type.kind == Type::Kind::record ? "&" : "") + cc;
    }
    const std::string cpp_call = n.functions() + f.name + "(" + cpp_args + ")";
    const std::string c_call = n.names.function_name(f, s);
    if (f.result.kind == Type::Kind::none) {
        text += "    " + cpp_call + ";\n    " + c_call + "(" + c_args + ");\n";
    } else if (is_array(f.result)) {
        text += "    const auto result_cpp = " + cpp_call + ";\n    " + c_declaration(n.names, f.result, "result_c", s) +
                ";\n    " + c_call + "(" + c_args + (c_args.empty() ? "" : ", ") + "result_c);\n";
    } else {
        text += "    const auto result_cpp = " + cpp_call + ";\n    const auto result_c = " + c_call + "(" + c_args + ");\n";
    }
    if (f.result.kind != Type::Kind::none) text += compare(n, f.result, "result_cpp", "result_c", f.name);
    for (size_t i = 0; i < f.arguments.size(); ++i) {
        const lower::Argument& a = f.arguments[i];
        const std::string name = a.name.empty() ? "unnamed" + std::to_string(i) : a.name;
        if (a.output) text += compare(n, a.type, name + "_cpp", name + "_c", f.name + ": " + name);
    }
    return text;
}

// The function's name in a test's: its C name without the prefix and the scalar's suffix (evaluate_k, step_loop).
std::string test_stem(const c::Names& names, const lower::Function& f) {
    const std::string name = names.function_name(f, c::double_scalar());
    return name.substr(names.prefix().size(), name.size() - names.prefix().size() - 2);
}

// Whether the function carries its state from call to call in an output record: an observer's update()
// (its Memory), a loop's step() (its Loop). Their variants with coefficients ahead are compared at random
// arguments only (a sequence would need k computed from p and c).
bool carries_state(const lower::Function& f) {
    return f.variant.empty() ? f.name == "update" : f.variant == "loop";
}

// The body of a sequence test of such a function: kSequences runs of kSteps calls, each run from the
// defaults of the carried record (C++ `T{}`, C `T_defaults()`: compared first), the records read near
// their defaults for the run, the vectors and scalars read random per call, the measurement y not finite
// at every 7th call (a NaN, then an infinity: the fault mode), dt drawn per run and again half way (the
// observer's prepare() again); the result and the carried record compared after every call.
std::string sequence_both(const CppNames& n, const lower::Function& f, const c::Scalar& s) {
    std::string setup, defaults, per_call, cpp_args, c_args, carried;
    for (const lower::Argument& a : f.arguments) {
        const std::string cpp = a.name + "_cpp", cc = a.name + "_c";
        cpp_args += (cpp_args.empty() ? "" : ", ") + cpp;
        c_args += (c_args.empty() ? "" : ", ") + std::string(a.type.kind == Type::Kind::record ? "&" : "") + cc;
        if (a.output && a.type.kind == Type::Kind::record) {
            const lower::Record* r = n.names.record(a.type.name, a.type.module);
            const bool given = r && n.names.has_defaults(*r);
            setup += "    " + n.type(a.type, s) + " " + cpp + "{};\n    " + n.names.value_type(a.type, s) + " " + cc + " = " +
                     (given ? n.names.defaults_function(*r, s, a.type.module) + "()" : "{}") + ";\n";
            defaults += compare(n, a.type, cpp, cc, f.name + " defaults: " + a.name);
            carried += compare(n, a.type, cpp, cc, f.name + ": " + a.name);
            continue;
        }
        setup += "    " + n.type(a.type, s) + " " + cpp + "{};\n    " + c_declaration(n.names, a.type, cc, s) + ";\n";
        if (a.type.kind == Type::Kind::record) {
            setup += fill(n, a.type, cpp, cc, a.type.name == "Params" || a.type.name == "Gains", s);
        } else if (a.type.kind == Type::Kind::scalar && a.name == "dt") {
            setup += "    " + cpp + " = " + cc + " = r.step();\n";
            per_call += "      if (step == kSteps / 2) " + cpp + " = " + cc + " = r.step();\n";
        } else {
            per_call += fill(n, a.type, cpp, cc, false, s);
            if (a.name == "y" && is_array(a.type))
                per_call += fmt::format("      if (step % 7 == 6) {0}.data[step % {2}] = {1}[step % {2}] = non_finite<{3}>(step);\n", cpp, cc,
                                        n.names.entries(a.type), s.type);
        }
    }
    const std::string call = "    const auto result_cpp = " + n.functions() + f.name + "(" + cpp_args + ");\n    const auto result_c = " +
                             n.names.function_name(f, s) + "(" + c_args + ");\n";
    // The fault mode reached (a non-finite y) and another one too: the sequence is not all faults.
    const std::string fault = "static_cast<int>(" + n.functions() + "Mode::fault)";
    const std::string modes = "      (static_cast<int>(result_cpp.mode) == " + fault + " ? faults : others) += 1;\n";
    return "  int faults = 0, others = 0;\n  for (int run = 0; run < kSequences; ++run) {\n    r.scale_for(run);\n" + setup +
           "    {\n    const int trial = -1;\n" + defaults + "    }\n    for (int step = 0; step < kSteps; ++step) {\n" +
           "    const int trial = run * kSteps + step;\n" + per_call + call + compare(n, f.result, "result_cpp", "result_c", f.name) +
           carried + modes + "    }\n  }\n  EXPECT_GE(faults, kSequences * (kSteps / 7)) << \"a fault at every non-finite y\";\n" +
           "  EXPECT_GT(others, 0) << \"every call a fault\";\n";
}

// `used`: the modules m uses (a loop's observer), in m.uses' order.
std::string module_tests(const lower::Module& m, const lower::Module* model, const std::vector<const lower::Module*>& used = {}) {
    const c::Names names(m, model, used);
    const CppNames n{m, names};
    std::string text;
    // Every function C has (a forwarding one whose C name is another's it leaves out), both scalars but a
    // float twin the C++ refuses; a function that carries its state, also in sequence.
    for (const c::Scalar& s : {c::double_scalar(), c::float_scalar()})
        for (const lower::Function* printed : names.printed()) {
            const lower::Function& f = *printed;
            if (s.is_float && !f.outside_float.empty()) continue;
            const std::string test = fmt::format("{}_{}_{}{}", m.model, m.law.empty() ? "model" : m.law, test_stem(names, f), s.suffix);
            if (f.compile_time && f.result.kind == Type::Kind::boolean && f.arguments.empty()) continue;
            text += "TEST(C99EqualsCpp, " + test + ") {\n  Random r(" + std::to_string(text.size() % 1000) +
                    ");\n  compared = {};\n  for (int trial = 0; trial < kTrials; ++trial) {\n    r.scale_for(trial);\n" +
                    call_both(n, f, s) + "  }\n  report(compared);\n}\n\n";
            if (carries_state(f))
                text += "TEST(C99EqualsCpp, " + test + "_in_sequence) {\n  Random r(" + std::to_string(text.size() % 1000) +
                        ");\n  compared = {};\n" + sequence_both(n, f, s) + "  report(compared);\n}\n\n";
        }
    return text;
}

// The C side of tools/target/harness.cpp for one law: the law's step() in C
// called by measured(), a C function, with the parameters, gains and memory
// in RAM (globals of external linkage, set at run time by
// ctrlgen_harness_prepare()), the measurement harness.cpp writes into
// ctrlgen_measurement, and u and the mode stored where it reads them. The
// model's and the law's .c files are included, one translation unit, so that
// step() can be inlined into measured() as the C++ harness inlines it.
std::string harness_glue(const lower::Module& law, const lower::Module& model, const c::Scalar& s) {
    const c::Names names(law, &model);
    const lower::Function* step = nullptr;
    for (const lower::Function* f : names.printed())  // the step() C has (a forwarding one for a law without states)
        if (f->name == "step" && f->variant.empty()) step = f;
    if (!step) throw std::runtime_error(law.model + "/" + law.law + " has no step()");
    std::string globals, prepare, args;
    for (const lower::Argument& a : step->arguments) {
        std::string value;
        if (a.type.kind == Type::Kind::record) {
            const std::string global = "ctrlgen_" + a.name;
            const lower::Record* r = names.record(a.type.name);
            bool defaults = false;
            for (const lower::Field& f : r ? r->fields : std::vector<lower::Field>{}) defaults = defaults || f.initial;
            globals += names.value_type(a.type, s) + " " + global + ";\n";
            const bool own = std::any_of(law.records.begin(), law.records.end(),
                                         [&](const lower::Record& l) { return l.name == a.type.name; });
            const std::string prefix = own ? names.prefix() : names.model_prefix();
            if (defaults) prepare += "    " + global + " = " + prefix + a.type.name + "_defaults" + (r->scalar_dependent ? s.suffix : "") + "();\n";
            value = "&" + global;
        } else if (is_array(a.type)) {
            globals += s.type + " ctrlgen_measurement[" + std::to_string(std::max(1, names.entries(a.type))) + "];\n";
            value = "ctrlgen_measurement";
        } else {
            value = c::literal(GiNaC::numeric(5, 100000), s);  // dt: 50 us, a 20 kHz period
        }
        args += (args.empty() ? "" : ", ") + value;
    }
    for (const lower::Function& f : law.functions)
        if (f.name == "prepare" && names.is_printed(f)) prepare += "    " + names.function_name(f, s) + "(&ctrlgen_memory, " + c::literal(GiNaC::numeric(5, 100000), s) + ");\n";
    std::string text = "/* Written by tests/c99/compare_source.cpp --harness: do not edit. */\n";
    text += "#include \"" + law.model + "/model.c\"\n";
    // The modules the law calls into (a loop's observer): their definitions in the one translation unit too.
    for (const std::string& used : law.uses) text += "#include \"" + law.model + "/" + used + ".c\"\n";
    text += "#include \"" + law.model + "/" + law.law + ".c\"\n\n" + globals;
    int inputs = 1;
    if (const lower::Record* control = step->result.kind == Type::Kind::record ? names.record(step->result.name) : nullptr)
        for (const lower::Field& f : control->fields)
            if (f.name == "u") inputs = names.entries(f.type);
    text += s.type + " ctrlgen_u[" + std::to_string(inputs) + "];\nint ctrlgen_mode;\n\n";
    text += "void ctrlgen_harness_prepare(void);\nvoid measured(void);\n\n";
    text += "void ctrlgen_harness_prepare(void)\n{\n" + prepare + "}\n\n";
    text += "__attribute__((noinline)) void measured(void)\n{\n    const " + names.value_type(step->result, s) + " out = " +
            names.function_name(*step, s) + "(" + args + ");\n";
    text += "    int i;\n    for (i = 0; i < (int)(sizeof out.u / sizeof out.u[0]); ++i) {\n        ctrlgen_u[i] = out.u[i];\n    }\n";
    return text + "    ctrlgen_mode = (int)out.mode;\n}\n";
}

}  // namespace

int main(int argc, char** argv) {
    if (argc == 6 && std::string(argv[1]) == "--harness") {
        // c99_compare_source --harness OUT.c SPEC LAW float|double
        const Compiled compiled = compile_spec(argv[3]);
        const lower::Module model = lower::lower_model(compiled.model);
        for (const Law& law : compiled.laws)
            if (law.name == argv[4]) {
                std::ofstream(argv[2]) << harness_glue(lower::lower_law(compiled.model, printed_law(compiled.model, law)), model,
                                                       std::string(argv[5]) == "double" ? c::double_scalar() : c::float_scalar());
                return 0;
            }
        std::cerr << "c99_compare_source: no law " << argv[4] << " in " << argv[3] << "\n";
        return 1;
    }
    if (argc < 3) {
        std::cerr << "usage: c99_compare_source OUT.cpp SPEC...\n       c99_compare_source --harness OUT.c SPEC LAW float|double\n";
        return 2;
    }
    std::string includes, tests;
    for (int i = 2; i < argc; ++i) {
        const Compiled compiled = compile_spec(argv[i]);
        const lower::Module model = lower::lower_model(compiled.model);
        const std::string name = compiled.model.name;
        includes += "#include \"" + name + "/model.hpp\"\n#include \"" + name + "/model.h\"\n";
        tests += module_tests(model, nullptr);
        std::vector<lower::Module> observers;
        for (const Observer& o : compiled.observers) {
            observers.push_back(lower::lower_observer(compiled.model, o));
            includes += "#include \"" + name + "/" + o.name + ".hpp\"\n#include \"" + name + "/" + o.name + ".h\"\n";
            tests += module_tests(observers.back(), &model);
        }
        for (const Law& law : compiled.laws) {
            includes += "#include \"" + name + "/" + law.name + ".hpp\"\n#include \"" + name + "/" + law.name + ".h\"\n";
            const lower::Module module = lower::lower_law(compiled.model, printed_law(compiled.model, law));
            tests += module_tests(module, &model, used_modules(module, observers));
        }
    }
    std::ofstream out(argv[1]);
    out << "// Written by tests/c99/compare_source.cpp: do not edit.\n#include \"c99/compare_support.hpp\"\n\n"
        << includes << "\nnamespace {\n\n" << tests << "}  // namespace\n";
    return out ? 0 : 1;
}
