#include "targets/name_policy.hpp"

#include <cctype>
#include <regex>
#include <set>

namespace ctrlgen {

const char* role_text(NameRole role) {
    switch (role) {
    case NameRole::model: return "model";
    case NameRole::controller: return "[[controller]]";
    case NameRole::parameter: return "parameter";
    case NameRole::state: return "state";
    case NameRole::input: return "input";
    case NameRole::disturbance: return "disturbance";
    case NameRole::output: return "output";
    case NameRole::definition: return "definition";
    case NameRole::local: return "local";
    }
    return "name";
}

namespace {

// ---- C++ ------------------------------------------------------------------

const std::set<std::string>& cpp_keywords() {
    static const std::set<std::string> keywords = {
        "alignas", "alignof", "and", "and_eq", "asm", "auto", "bitand", "bitor", "bool", "break", "case", "catch",
        "char", "char8_t", "char16_t", "char32_t", "class", "compl", "concept", "const", "consteval", "constexpr",
        "constinit", "const_cast", "continue", "co_await", "co_return", "co_yield", "decltype", "default", "delete",
        "do", "double", "dynamic_cast", "else", "enum", "explicit", "export", "extern", "false", "float", "for",
        "friend", "goto", "if", "inline", "int", "long", "mutable", "namespace", "new", "noexcept", "not", "not_eq",
        "nullptr", "operator", "or", "or_eq", "private", "protected", "public", "register", "reinterpret_cast",
        "requires", "return", "short", "signed", "sizeof", "static", "static_assert", "static_cast", "struct",
        "switch", "template", "this", "thread_local", "throw", "true", "try", "typedef", "typeid", "typename",
        "union", "unsigned", "using", "virtual", "void", "volatile", "wchar_t", "while", "xor", "xor_eq"};
    return keywords;
}

#include "targets/cpp_reserved_names.inc"

// Macros: those of the headers generated code includes, as
// tools/list_reserved_names.sh found them, and those of the other standard
// C headers a firmware build includes beside them (<cassert>, <cerrno>,
// <climits>, <cfloat>, <cstdio>, <csignal>, <clocale>, <ctime>,
// <cstdarg>, <csetjmp>), which the reader cannot see but the
// compiler of the generated code will.
const std::set<std::string>& cpp_macros() {
    static const std::set<std::string> macros = {
        CTRLGEN_RESERVED_MACROS
        "assert", "errno", "EDOM", "ERANGE", "EILSEQ", "CHAR_BIT", "CHAR_MAX", "CHAR_MIN", "SCHAR_MAX",
        "SCHAR_MIN", "UCHAR_MAX", "SHRT_MAX", "SHRT_MIN", "USHRT_MAX", "INT_MAX", "INT_MIN", "UINT_MAX",
        "LONG_MAX", "LONG_MIN", "ULONG_MAX", "LLONG_MAX", "LLONG_MIN", "ULLONG_MAX", "MB_LEN_MAX", "FLT_MAX",
        "FLT_MIN", "FLT_EPSILON", "FLT_DIG", "FLT_RADIX", "FLT_MANT_DIG", "DBL_MAX", "DBL_MIN", "DBL_EPSILON",
        "DBL_DIG", "DBL_MANT_DIG", "LDBL_MAX", "LDBL_MIN", "LDBL_EPSILON", "DECIMAL_DIG", "EOF", "BUFSIZ",
        "FILENAME_MAX", "FOPEN_MAX", "L_tmpnam", "TMP_MAX", "SEEK_SET", "SEEK_CUR", "SEEK_END", "stdin", "stdout",
        "stderr", "SIGABRT", "SIGFPE", "SIGILL", "SIGINT", "SIGSEGV", "SIGTERM", "SIG_DFL", "SIG_ERR", "SIG_IGN",
        "LC_ALL", "LC_COLLATE", "LC_CTYPE", "LC_MONETARY", "LC_NUMERIC", "LC_TIME", "CLOCKS_PER_SEC", "TIME_UTC",
        "va_arg", "va_copy", "va_end", "va_start", "setjmp", "NDEBUG"};
    return macros;
}

// Identifiers of every generated header and function: the scalar type
// parameter and the runtime's and the standard library's namespaces.
const std::set<std::string>& cpp_generated_everywhere() {
    static const std::set<std::string> names = {"Scalar", "ctrlgen", "std"};
    return names;
}

// What model.hpp declares in the model's namespace, beside which each
// controller's namespace is declared (the C++ emitter's model header;
// tests/test_names.cpp finds every identifier generated headers use).
const std::set<std::string>& cpp_model_namespace_names() {
    static const std::set<std::string> names = {
        "kStates", "kInputs", "kDisturbances", "kOutputs", "state", "input", "disturbance", "output",
        "StateVector", "InputVector", "DisturbanceVector", "OutputVector", "Params", "drift", "input_matrix",
        "rate", "outputs", "state_jacobian", "output_jacobian",
        // The files of the model's folder beside the controllers' headers.
        "model", "derivation"};
    return names;
}

// Global names of the standard headers, and the program's entry point.
const std::set<std::string>& cpp_global_names() {
    static const std::set<std::string> names = {CTRLGEN_RESERVED_GLOBALS "main"};
    return names;
}

// The names the generated C++ gives its own arguments and locals (the C++
// emitter's functions): the records p, c, k, r, memory, out, the vectors x,
// y, u, z, d, e, the step dt, the temporaries t0, t1, ... and a step's
// next_* and mid_* values.
bool is_generated_cpp_local(const std::string& name) {
    static const std::set<std::string> names = {"p", "c", "k", "x", "y", "r", "u", "z", "d", "e", "memory", "out", "dt"};
    static const std::regex temporary("t[0-9]+|next_.*|mid_.*");
    return names.count(name) || std::regex_match(name, temporary);
}

std::string cpp_why_reserved(const std::string& name, NameRole role) {
    if (cpp_keywords().count(name)) return "is a C++ keyword";
    if (cpp_macros().count(name))
        return "is a macro of the standard C and C++ headers (the preprocessor would replace it in the generated code)";
    if (cpp_generated_everywhere().count(name))
        return "is a name every generated header uses (the scalar type `Scalar`, the namespaces `ctrlgen` and `std`)";
    switch (role) {
    case NameRole::model:
        if (cpp_global_names().count(name))
            return name == "main" ? "is the program's entry point, at global scope"
                                  : "is declared at global scope by the standard headers the generated code includes";
        break;
    case NameRole::controller:
        if (cpp_model_namespace_names().count(name))
            return "is a name the generated model.hpp uses in the model's namespace, where the controller's "
                   "namespace goes (and a file of the model's folder)";
        break;
    case NameRole::parameter:
        if (name == "Params") return "is the name of the struct whose field it would be";
        break;
    case NameRole::local:
        if (is_generated_cpp_local(name))
            return "is a name the C++ backend's code gives its own arguments and locals (p, c, k, x, y, r, u, z, d, "
                   "e, memory, out, dt, t0, t1, ..., next_*, mid_*)";
        break;
    default: break;
    }
    return {};
}

// ---- C99 ------------------------------------------------------------------

#include "targets/c99_reserved_names.inc"

// C99's keywords and C11's that are not reserved identifiers anyway
// (_Bool, _Atomic, ... are: an underscore and a capital).
const std::set<std::string>& c_keywords() {
    static const std::set<std::string> keywords = {
        "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else", "enum",
        "extern", "float", "for", "goto", "if", "inline", "int", "long", "register", "restrict", "return",
        "short", "signed", "sizeof", "static", "struct", "switch", "typedef", "union", "unsigned", "void",
        "volatile", "while"};
    return keywords;
}

struct CHeader {
    const char* name;
    std::set<std::string> macros, identifiers;
};

// The headers the C99 backend's code includes, each with the macros it
// defines and the identifiers it declares (tools/list_reserved_names.sh).
const std::vector<CHeader>& c_headers() {
    static const std::vector<CHeader> headers = {
        {"<math.h>", {CTRLGEN_C99_MATH_MACROS}, {CTRLGEN_C99_MATH_IDENTIFIERS}},
        {"<stdint.h>", {CTRLGEN_C99_STDINT_MACROS}, {CTRLGEN_C99_STDINT_IDENTIFIERS}},
        {"<stdbool.h>", {CTRLGEN_C99_STDBOOL_MACROS}, {CTRLGEN_C99_STDBOOL_IDENTIFIERS}},
        {"<stddef.h>", {CTRLGEN_C99_STDDEF_MACROS}, {CTRLGEN_C99_STDDEF_IDENTIFIERS}},
        {"<float.h>", {CTRLGEN_C99_FLOAT_MACROS}, {CTRLGEN_C99_FLOAT_IDENTIFIERS}},
    };
    return headers;
}

const std::set<std::string>& c_predefined_macros() {
    static const std::set<std::string> names = {CTRLGEN_C99_PREDEFINED_MACROS};
    return names;
}

// The names the generated C gives its own arguments and locals: the records
// (p parameters, c gains, k coefficients, r reference, memory, out), the
// vectors (x state, y measurements, u inputs, z controller states, d
// disturbances, e), the step dt, the temporaries t0, t1, ... and a step's
// next_* and mid_* values: the lowered program's, which both printers print.
bool is_generated_c_local(const std::string& name) {
    static const std::set<std::string> names = {"p", "c", "k", "x", "y", "r", "u", "z", "d", "e", "memory", "out", "dt"};
    static const std::regex temporary("t[0-9]+|next_.*|mid_.*");
    return names.count(name) || std::regex_match(name, temporary);
}

// C99 7.26: names the included headers may declare in a later edition, so
// reserved now. <stdint.h>: macros INT..._MAX, _MIN, _C (and UINT...).
bool is_future_stdint_macro(const std::string& name) {
    static const std::regex macro("U?INT[A-Z0-9_]*_(MAX|MIN|C)");
    return std::regex_match(name, macro);
}
// <stdint.h>: typedef names int..._t and uint..._t, at file scope.
bool is_future_stdint_typedef(const std::string& name) {
    static const std::regex type("u?int[A-Za-z0-9_]*_t");
    return std::regex_match(name, type);
}

const char* const kIncludes = ", which the C99 backend's code includes";

std::string c_macro_reason(const std::string& name) {
    for (const CHeader& h : c_headers())
        if (h.macros.count(name))
            return std::string("is a macro of C99's ") + h.name + kIncludes + " (the preprocessor would replace it)";
    if (c_predefined_macros().count(name))
        return "is a macro GCC predefines in its GNU mode (-std=gnu99), in which the C99 backend's code may be compiled";
    if (is_future_stdint_macro(name))
        return "is reserved for a macro of C99's <stdint.h> (C99 7.26.8: INT..._MAX, _MIN, _C)";
    if (name.rfind("CTRLGEN_", 0) == 0) return "begins with `CTRLGEN_`, the prefix of the C runtime's macros";
    return {};
}

// A name at file scope, or a local that hides one the code calls.
std::string c_file_scope_reason(const std::string& name, bool local) {
    for (const CHeader& h : c_headers())
        if (h.identifiers.count(name))
            return std::string("is declared at file scope by C99's ") + h.name + kIncludes +
                   (local ? " (a local of that name would hide it)" : "");
    if (is_future_stdint_typedef(name)) return "is reserved for a typedef of C99's <stdint.h> (C99 7.26.8: int..._t, uint..._t)";
    if (name.rfind("ctrlgen_", 0) == 0) return "begins with `ctrlgen_`, the prefix of the C runtime's functions";
    return {};
}

std::string c_why_reserved(const std::string& name, NameRole role) {
    if (c_keywords().count(name)) return "is a C99 keyword";
    if (std::string macro = c_macro_reason(name); !macro.empty()) return macro;
    switch (role) {
    case NameRole::model:
        // Reserved at file scope: every identifier that starts with an underscore.
        if (name[0] == '_') return "begins with an underscore, which C99 reserves at file scope (7.1.3)";
        if (name == "main") return "is the program's entry point, at file scope";
        return c_file_scope_reason(name, false);
    case NameRole::local:
        if (is_generated_c_local(name))
            return "is a name the C99 backend's code gives its own arguments and locals (p, c, k, x, y, r, u, z, d, "
                   "e, memory, out, dt, t0, t1, ..., next_*, mid_*)";
        return c_file_scope_reason(name, true);
    default: break;
    }
    return {};
}

}  // namespace

const std::vector<NamePolicy>& name_policies() {
    static const std::vector<NamePolicy> policies = {{"C++", &cpp_why_reserved}, {"C99", &c_why_reserved}};
    return policies;
}

std::optional<NameClash> name_clash(const std::string& name, NameRole role) {
    std::optional<NameClash> clash;
    for (const NamePolicy& policy : name_policies()) {
        std::string reason = policy.why_reserved(name, role);
        if (reason.empty()) continue;
        if (!clash) clash = NameClash{policy.backend, std::move(reason), {}};
        else clash->also.push_back(policy.backend);
    }
    return clash;
}

}  // namespace ctrlgen
