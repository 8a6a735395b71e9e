#include "spec/names.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <set>

namespace ctrlgen {

namespace {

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

#include "spec/reserved_names.inc"

// Macros: those of the headers generated code includes, as
// tools/list_reserved_names.sh found them, and those of the other standard
// C headers a firmware build includes beside them (<cassert>, <cerrno>,
// <climits>, <cfloat>, <cstdio>, <csignal>, <clocale>, <ctime>,
// <cstdarg>, <csetjmp>), which the reader cannot see but the
// compiler of the generated code will.
const std::set<std::string>& reserved_macros() {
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
const std::set<std::string>& generated_everywhere() {
    static const std::set<std::string> names = {"Scalar", "ctrlgen", "std"};
    return names;
}

// What model.hpp declares in the model's namespace, beside which each
// controller's namespace is declared (emit/cpp_emitter.cpp, model_header;
// tests/test_names.cpp finds every identifier generated headers use).
const std::set<std::string>& model_namespace_names() {
    static const std::set<std::string> names = {
        "kStates", "kInputs", "kDisturbances", "kOutputs", "state", "input", "disturbance", "output",
        "StateVector", "InputVector", "DisturbanceVector", "OutputVector", "Params", "drift", "input_matrix",
        "rate", "outputs", "state_jacobian", "output_jacobian",
        // The files of the model's folder beside the controllers' headers.
        "model", "derivation"};
    return names;
}

// Global names of the standard headers, and the program's entry point.
const std::set<std::string>& global_names() {
    static const std::set<std::string> names = {CTRLGEN_RESERVED_GLOBALS "main"};
    return names;
}

}  // namespace

bool is_cpp_identifier(const std::string& name) {
    if (name.empty() || cpp_keywords().count(name)) return false;
    if (!(std::isalpha(static_cast<unsigned char>(name[0])) || name[0] == '_')) return false;
    for (char c : name)
        if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
    // Names with a double underscore or _Capital are reserved to the implementation.
    if (name.find("__") != std::string::npos) return false;
    if (name.size() > 1 && name[0] == '_' && std::isupper(static_cast<unsigned char>(name[1]))) return false;
    return true;
}

std::string staged_file_name(const std::string& file_name, const std::string& process_id) {
    return "." + file_name + ".ctrlgen-tmp-" + process_id;
}

size_t longest_file_name(const std::string& name, NameRole role) {
    switch (role) {
    case NameRole::model: return name.size();  // the folder NAME/, made as it is
    case NameRole::controller: return staged_file_name(name + ".hpp", std::string(kMaxProcessIdDigits, '9')).size();
    default: return 0;
    }
}

std::string why_unusable(const std::string& name, NameRole role) {
    if (cpp_keywords().count(name)) return "is a C++ keyword";
    if (!is_cpp_identifier(name)) return "is not a C++ identifier";
    if (const size_t longest = longest_file_name(name, role); longest > kMaxFileName) {
        const size_t most = name.size() - (longest - kMaxFileName);
        if (role == NameRole::model)
            return fmt::format("is {} characters long: a model's name is its folder's, at most {} characters (the longest "
                               "file name a file system holds)", name.size(), most);
        return fmt::format("is {} characters long: a controller's name can be at most {} characters (its header NAME.hpp "
                           "is written first as {}, and a file name holds at most {} bytes)",
                           name.size(), most, staged_file_name("NAME.hpp", "PID"), kMaxFileName);
    }
    if (reserved_macros().count(name))
        return "is a macro of the standard C and C++ headers (the preprocessor would replace it in the generated code)";
    if (generated_everywhere().count(name))
        return "is a name every generated header uses (the scalar type `Scalar`, the namespaces `ctrlgen` and `std`)";
    switch (role) {
    case NameRole::model:
        if (global_names().count(name))
            return name == "main" ? "is the program's entry point, at global scope"
                                  : "is declared at global scope by the standard headers the generated code includes";
        break;
    case NameRole::controller:
        if (model_namespace_names().count(name))
            return "is a name the generated model.hpp uses in the model's namespace, where the controller's "
                   "namespace goes (and a file of the model's folder)";
        break;
    case NameRole::parameter:
        if (name == "Params") return "is the name of the struct whose field it would be";
        break;
    case NameRole::quantity:
        break;
    }
    return {};
}

}  // namespace ctrlgen
