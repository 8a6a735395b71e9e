// Every name the reader accepts gives code that compiles and computes the
// law; every other name is refused with FILE:LINE. One spec per role and name:
// a 2-state plant x1' = x2, x2' = u/q + fe, q = p1*p1, y = x1 with an exact
// linearisation, where the name under test replaces one of p1, x1, u, fe, y,
// q, the controller `fl` or the model's name. The names are C++'s keywords,
// every macro the host compiler's standard headers define (found here with
// -dM, so a list in the reader that misses one fails), and every identifier
// the generated headers of generated/ and the runtime use.
#include "run_ctrlgen.hpp"
#include "support.hpp"

#include "output_folder.hpp"
#include "spec/parse.hpp"

#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>

namespace fs = std::filesystem;
using namespace ctrlgen;
using GiNaC::lst;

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

std::set<std::string> identifiers_of(const std::string& code) {
    // Comments hold spec text and prose, not identifiers of the code.
    const std::string without_comments = std::regex_replace(code, std::regex("//[^\n]*"), "");
    std::set<std::string> names;
    const std::regex identifier("[A-Za-z_][A-Za-z0-9_]*");
    for (auto it = std::sregex_iterator(without_comments.begin(), without_comments.end(), identifier);
         it != std::sregex_iterator(); ++it)
        names.insert(it->str());
    return names;
}

std::set<std::string> keywords() {
    return {"alignas", "alignof", "and", "and_eq", "asm", "auto", "bitand", "bitor", "bool", "break", "case",
            "catch", "char", "char8_t", "char16_t", "char32_t", "class", "compl", "concept", "const", "consteval",
            "constexpr", "constinit", "const_cast", "continue", "co_await", "co_return", "co_yield", "decltype",
            "default", "delete", "do", "double", "dynamic_cast", "else", "enum", "explicit", "export", "extern",
            "false", "float", "for", "friend", "goto", "if", "inline", "int", "long", "mutable", "namespace", "new",
            "noexcept", "not", "not_eq", "nullptr", "operator", "or", "or_eq", "private", "protected", "public",
            "register", "reinterpret_cast", "requires", "return", "short", "signed", "sizeof", "static",
            "static_assert", "static_cast", "struct", "switch", "template", "this", "thread_local", "throw", "true",
            "try", "typedef", "typeid", "typename", "union", "unsigned", "using", "virtual", "void", "volatile",
            "wchar_t", "while", "xor", "xor_eq"};
}

// The macros of the headers generated code includes, on this machine, in GNU
// mode (GCC's default, which adds `linux` and `unix`).
std::set<std::string> macros() {
    const std::string command = std::string("printf '#include <cmath>\\n#include <cstdint>\\n#include <cstdlib>\\n' | '") +
                                CTRLGEN_CXX + "' -std=gnu++17 -dM -E -x c++ - 2>/dev/null";
    std::set<std::string> names;
    std::istringstream lines(command_output(command));
    const std::regex define("#define ([A-Za-z][A-Za-z0-9_]*)");
    std::smatch m;
    for (std::string line; std::getline(lines, line);)
        if (std::regex_search(line, m, define)) names.insert(m[1]);
    return names;
}

// Identifiers the generator writes itself: those of the runtime's headers and
// those that the generated headers of at least two models share (a model's
// own names, qa_v_xG say, come from its spec).
std::set<std::string> generated_identifiers() {
    std::map<std::string, std::set<std::string>> models_using;
    for (const auto& folder : fs::directory_iterator(fs::path(CTRLGEN_SOURCE_DIR) / "generated")) {
        if (!folder.is_directory()) continue;
        for (const auto& file : fs::directory_iterator(folder.path()))
            if (file.path().extension() == ".hpp")
                for (const std::string& name : identifiers_of(test::file_bytes(file.path().string())))
                    models_using[name].insert(folder.path().filename().string());
    }
    std::set<std::string> names;
    for (const auto& [name, models] : models_using)
        if (models.size() >= 2) names.insert(name);
    for (const auto& file : fs::directory_iterator(fs::path(CTRLGEN_SOURCE_DIR) / "runtime" / "ctrlgen"))
        for (const std::string& name : identifiers_of(test::file_bytes(file.path().string()))) names.insert(name);
    return names;
}

const std::vector<std::string>& corpus() {
    static const std::vector<std::string> names = [] {
        std::set<std::string> all = keywords();
        for (const std::string& n : macros()) all.insert(n);
        for (const std::string& n : generated_identifiers()) all.insert(n);
        // Temporaries t0 ... t281 and their kind: a few stand for all.
        std::vector<std::string> out;
        const std::regex numbered("[a-z]+([0-9]+)");
        std::smatch m;
        for (const std::string& n : all)
            if (!std::regex_match(n, m, numbered) || std::stoi(m[1]) < 3) out.push_back(n);
        return out;
    }();
    return names;
}

struct Names {
    std::string model = "tiny", controller = "fl", parameter = "p1", state = "x1", input = "u",
                disturbance = "fe", output = "y", definition = "q";
};

Names with(const std::string& role, const std::string& name) {
    Names n;
    std::map<std::string, std::string*> slot = {{"model", &n.model},         {"controller", &n.controller},
                                                {"parameter", &n.parameter}, {"state", &n.state},
                                                {"input", &n.input},         {"disturbance", &n.disturbance},
                                                {"output", &n.output},       {"definition", &n.definition}};
    *slot.at(role) = name;
    return n;
}

std::string spec(const Names& n) {
    return fmt::format(R"(name = "{model}"
[parameters]
{parameter} = 2.5
[definitions]
{definition} = "{parameter}*{parameter}"
[[state]]
name = "{state}"
rate = "x2"
[[state]]
name = "x2"
rate = "{input}/{definition} + {disturbance}"
[[input]]
name = "{input}"
[[disturbance]]
name = "{disturbance}"
[[output]]
name = "{output}"
expr = "{state}"
[[controller]]
name = "{controller}"
method = "io_linearization"
poles = [[-1, -2]]
)",
                       fmt::arg("model", n.model), fmt::arg("controller", n.controller),
                       fmt::arg("parameter", n.parameter), fmt::arg("state", n.state), fmt::arg("input", n.input),
                       fmt::arg("disturbance", n.disturbance), fmt::arg("output", n.output),
                       fmt::arg("definition", n.definition));
}

constexpr double kX1 = 0.3, kX2 = 0.1;

double reference_u(const Compiled& c) {
    lst at = c.model.parameter_values();
    at.append(c.model.states[0].symbol == kX1);
    at.append(c.model.states[1].symbol == kX2);
    for (const Variable& d : c.model.disturbances) at.append(d.symbol == 0);
    for (const LawParameter& p : c.laws[0].parameters) at.append(p.symbol == p.value);
    return evaluate(c.laws[0], at).outputs.at(0);
}

class SpecNames : public ::testing::TestWithParam<std::string> {};

TEST_P(SpecNames, EveryAcceptedNameGivesTheLawEveryOtherAFileLineError) {
    const std::string role = GetParam();
    const fs::path dir = fs::path(CTRLGEN_TEST_OUTPUT_DIR) / "names" / role;
    fs::remove_all(dir);
    fs::create_directories(dir);
    std::string includes, calls;
    std::map<std::string, double> expected;  // model namespace -> u
    std::set<std::string> refused;
    const std::regex file_line("names\\.toml:[0-9]+: .+");
    for (size_t i = 0; i < corpus().size(); ++i) {
        const std::string& name = corpus()[i];
        Names n = with(role, name);
        if (role != "model") n.model = "names_" + std::to_string(i);
        Compiled c;
        try {
            c = compile_model(parse_spec(spec(n), "names.toml"));
        } catch (const SpecError& e) {
            EXPECT_TRUE(std::regex_match(std::string(e.what()), file_line)) << name << ": " << e.what();
            refused.insert(name);
            continue;
        } catch (const std::exception& e) {
            ADD_FAILURE() << role << " `" << name << "`: not a spec error: " << e.what();
            continue;
        }
        write_model_files({ModelFiles{c.model.name, generated_files(c)}}, dir.string());
        expected[n.model] = reference_u(c);
        includes += "#include \"" + n.model + "/" + n.controller + ".hpp\"\n";
        calls += fmt::format(
            "    {{ {0}::StateVector<double> x{{}}; x[0] = {2}; x[1] = {3};\n"
            "      std::printf(\"%s %.17g\\n\", \"{0}\", {0}::{1}::evaluate({0}::Params<double>{{}}, "
            "{0}::{1}::Gains<double>{{}}, x).u[0]); }}\n",
            n.model, n.controller, kX1, kX2);
    }
    // The names the generated code cannot hold, whatever their role.
    for (const char* bad : {"NULL", "INFINITY", "M_PI", "Scalar", "int", "linux"})
        EXPECT_TRUE(refused.count(bad)) << role << " `" << bad << "` was accepted";
    ASSERT_GT(expected.size(), 100u) << "the corpus should give mostly usable names";

    std::ofstream(dir / "driver.cpp") << "#include <cstdio>\n" << includes << "int main() {\n" << calls << "}\n";
    const std::string compile = std::string("'") + CTRLGEN_CXX +
                                "' -std=gnu++17 -O0 -Wall -Wextra -Wpedantic -Wconversion -Werror -I'" + dir.string() +
                                "' -I'" + CTRLGEN_SOURCE_DIR + "/runtime' '" + (dir / "driver.cpp").string() + "' -o '" +
                                (dir / "driver").string() + "' 2> '" + (dir / "compile.log").string() + "'";
    ASSERT_EQ(std::system(compile.c_str()), 0) << compile << "\n" << test::file_bytes((dir / "compile.log").string()).substr(0, 4000);
    std::istringstream lines(command_output("'" + (dir / "driver").string() + "'"));
    size_t compared = 0;
    for (std::string model; lines >> model;) {
        double u = 0;
        lines >> u;
        ASSERT_TRUE(expected.count(model)) << model;
        EXPECT_TRUE(test::close(u, expected.at(model), 1e-12)) << role << " in " << model << ": generated " << u
                                                                << ", GiNaC " << expected.at(model);
        ++compared;
    }
    EXPECT_EQ(compared, expected.size());
    // The plant's law at that point, by hand: u = q (-2 x1 - 3 x2), q = 6.25.
    EXPECT_TRUE(test::close(expected.begin()->second, 6.25 * (-2 * kX1 - 3 * kX2), 1e-12));
}

INSTANTIATE_TEST_SUITE_P(Roles, SpecNames,
                         ::testing::Values("parameter", "state", "input", "disturbance", "output", "definition",
                                           "controller", "model"));

}  // namespace
