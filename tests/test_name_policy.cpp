// targets/name_policy: the backends' name policies. The C99 policy against
// the C compiler of the machine: every macro the headers of the generated C
// define is refused in every role, and every name the policy accepts as a
// struct member or a file-scope name compiles as one (gcc -std=c99 and
// -std=gnu99, -Werror); the reader reports a clash at FILE:LINE naming the
// backend that reserves the name.
#include "run_ctrlgen.hpp"
#include "support.hpp"

#include "spec/names.hpp"
#include "spec/parse.hpp"
#include "targets/name_policy.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

using namespace ctrlgen;
namespace fs = std::filesystem;

namespace {

std::string command_output(const std::string& command) {
    std::string out;
    FILE* pipe = ::popen(command.c_str(), "r");
    if (!pipe) return out;
    char buffer[4096];
    for (size_t n; (n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;) out.append(buffer, n);
    ::pclose(pipe);
    return out;
}

const char* const kIncludes = "#include <math.h>\n#include <stdint.h>\n#include <stdbool.h>\n#include <stddef.h>\n"
                              "#include <float.h>\n";

// The macros the generated C's headers define on this machine (GCC's own,
// with a leading underscore, left out: no spec name can be one).
std::set<std::string> c_macros(const std::string& standard) {
    const std::string command = std::string("printf '") + std::regex_replace(kIncludes, std::regex("\n"), "\\n") +
                                "' | gcc -std=" + standard + " -dM -E -x c - 2>/dev/null";
    std::set<std::string> names;
    std::istringstream lines(command_output(command));
    const std::regex define("#define ([A-Za-z][A-Za-z0-9_]*)");
    std::smatch m;
    for (std::string line; std::getline(lines, line);)
        if (std::regex_search(line, m, define)) names.insert(m[1]);
    return names;
}

// Every identifier of the preprocessed headers (functions, typedefs,
// parameters' names, ...), C's keywords and the macros: names to try.
std::set<std::string> c_corpus() {
    std::set<std::string> names = c_macros("gnu99");
    const std::string command = std::string("printf '") + std::regex_replace(kIncludes, std::regex("\n"), "\\n") +
                                "' | gcc -std=gnu99 -E -P -x c - 2>/dev/null";
    const std::string code = command_output(command);
    const std::regex identifier("[A-Za-z][A-Za-z0-9_]*");
    for (auto it = std::sregex_iterator(code.begin(), code.end(), identifier); it != std::sregex_iterator(); ++it)
        names.insert(it->str());
    for (const char* k : {"restrict", "inline", "bool", "true", "false", "_Bool", "main", "x", "t3", "next_z"})
        names.insert(k);
    return names;
}

TEST(NamePolicy, EveryMacroOfTheGeneratedCsHeadersIsRefusedInEveryRole) {
    for (const std::string standard : {"c99", "gnu99"}) {
        const std::set<std::string> macros = c_macros(standard);
        ASSERT_GT(macros.size(), 100u) << "gcc -dM found too few macros";
        for (const std::string& name : macros) {
            if (name[0] == '_') continue;
            for (NameRole role : {NameRole::model, NameRole::controller, NameRole::parameter, NameRole::state,
                                  NameRole::output, NameRole::definition, NameRole::local})
                EXPECT_TRUE(name_clash(name, role)) << standard << ": " << role_text(role) << " `" << name << "`";
        }
    }
}

// Every name the C99 policy lets through as a struct member, a file-scope
// name (the model) or a local compiles as one, warning-free.
TEST(NamePolicy, EveryNameTheC99PolicyAcceptsCompilesInItsRole) {
    const NamePolicy& c99 = name_policies().at(1);
    ASSERT_EQ(std::string(c99.backend), "C99");
    std::string members, file_scope, locals;
    size_t accepted_members = 0, refused_model = 0;
    for (const std::string& name : c_corpus()) {
        if (!is_identifier(name)) continue;
        if (c99.why_reserved(name, NameRole::parameter).empty()) {
            members += "    double " + name + ";\n";
            ++accepted_members;
        }
        if (c99.why_reserved(name, NameRole::model).empty())
            file_scope += "extern double " + name + "_x;\ndouble " + name + "(void);\n";
        else
            ++refused_model;
        // A local beside calls of every kind of function the generated C makes.
        if (c99.why_reserved(name, NameRole::local).empty())
            locals += "    { double " + name + " = x; x = sqrt(fabs(" + name + ")) + sinf((float)x) + pow(x, 2.0); }\n";
    }
    EXPECT_GT(accepted_members, 200u);
    EXPECT_GT(refused_model, 200u) << "the functions of <math.h> are file-scope names";
    const fs::path dir = fs::path(CTRLGEN_TEST_OUTPUT_DIR) / "name_policy";
    fs::create_directories(dir);
    std::ofstream(dir / "c99.c") << kIncludes << "struct members {\n" << members << "};\n" << file_scope
                                 << "double locals(double x);\ndouble locals(double x) {\n" << locals << "    return x;\n}\n";
    for (const std::string standard : {"c99", "gnu99"}) {
        const std::string log = (dir / ("c99_" + standard + ".log")).string();
        const std::string compile = "gcc -std=" + standard + " -Wall -Wextra -Wpedantic -Wconversion -Werror -fsyntax-only '" +
                                    (dir / "c99.c").string() + "' 2> '" + log + "'";
        EXPECT_EQ(std::system(compile.c_str()), 0) << compile << "\n" << test::file_bytes(log).substr(0, 4000);
    }
}

TEST(NamePolicy, TheOwnNamesOfTheGeneratedCodeAreLocalsOnly) {
    for (const char* name : {"p", "k", "u", "z", "memory", "out", "dt", "t0", "t17", "next_z1", "mid_eta"}) {
        const std::optional<NameClash> local = name_clash(name, NameRole::local);
        ASSERT_TRUE(local) << name;
        EXPECT_EQ(local->backend, "C++") << name;
        EXPECT_EQ(local->also, std::vector<std::string>{"C99"}) << name;
        EXPECT_FALSE(name_clash(name, NameRole::parameter)) << name;
    }
    // A local `sinf` hides a function of <math.h> in C, not in C++ (which calls std::sin).
    for (const char* name : {"sinf", "fabs"}) {
        const std::optional<NameClash> local = name_clash(name, NameRole::local);
        ASSERT_TRUE(local) << name;
        EXPECT_EQ(local->backend, "C99") << name;
    }
    EXPECT_FALSE(name_clash("sinf", NameRole::parameter));
    EXPECT_FALSE(name_clash("t", NameRole::local));
}

std::string spec_with_parameter(const std::string& name) {
    return "name = \"m\"\n[parameters]\nk1 = 1\n" + name + " = 2\n[[state]]\nname = \"x1\"\nrate = \"-k1*x1\"\n";
}

std::string refusal(const std::string& spec) {
    try {
        parse_spec(spec, "x.toml");
    } catch (const SpecError& e) {
        return e.what();
    }
    return "accepted";
}

TEST(NamePolicy, TheReaderNamesTheBackendThatReservesAName) {
    EXPECT_EQ(refusal(spec_with_parameter("restrict")), "x.toml:4: parameter name `restrict` is a C99 keyword; rename it");
    EXPECT_EQ(refusal(spec_with_parameter("bool")),
              "x.toml:4: parameter name `bool` is a C++ keyword; the C99 backend reserves it too; rename it");
    EXPECT_EQ(refusal(spec_with_parameter("INT24_MAX")),
              "x.toml:4: parameter name `INT24_MAX` is reserved for a macro of C99's <stdint.h> (C99 7.26.8: "
              "INT..._MAX, _MIN, _C); rename it");
    EXPECT_EQ(refusal(spec_with_parameter("CTRLGEN_LIMIT")),
              "x.toml:4: parameter name `CTRLGEN_LIMIT` begins with `CTRLGEN_`, the prefix of the C runtime's macros; "
              "rename it");
    const std::string nan = refusal(spec_with_parameter("NAN"));
    EXPECT_TRUE(nan.rfind("x.toml:4: parameter name `NAN` is a macro of the standard C and C++ headers", 0) == 0) << nan;
    EXPECT_NE(nan.find("the C99 backend reserves it too; rename it"), std::string::npos) << nan;
    // A struct member may have the name of a function; a model, at file scope in C, may not.
    EXPECT_EQ(refusal(spec_with_parameter("fmaf")), "accepted");
    const std::string model = refusal("name = \"uint24_t\"\n[[state]]\nname = \"x1\"\nrate = \"-x1\"\n");
    EXPECT_EQ(model, "x.toml:1: key `name`: model name `uint24_t` is reserved for a typedef of C99's <stdint.h> (C99 "
                     "7.26.8: int..._t, uint..._t); rename it (it becomes the namespace of the generated code)");
}

}  // namespace
