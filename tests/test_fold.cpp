// Parameters with `fold = true` become constants in the generated code: the
// folded law must not read them from Params and must compute the same numbers
// as the run-time-parameter law (compiled here with the host compiler).
#include "run_ctrlgen.hpp"
#include "support.hpp"

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

namespace fs = std::filesystem;

namespace {

std::string read(const fs::path& path) {
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

// specs/amb_flux3.toml renamed and with m, N, Ag and mu0 folded.
std::string folded_spec() {
    std::string spec = read(ctrlgen::test::spec_path("amb_flux3.toml"));
    spec = std::regex_replace(spec, std::regex("name   = \"amb_flux3\""), "name   = \"amb_flux3_folded\"");
    for (const char* p : {"m  ", "N  ", "Ag ", "mu0"})
        spec = std::regex_replace(spec, std::regex("\n" + std::string(p) + " = \\{([^}]*)\\}"), "\n" + std::string(p) + " = {$1, fold = true }");
    return spec;
}

const char* const kDriver = R"(#include "amb_flux3/fl.hpp"
#include "amb_flux3_folded/fl.hpp"
#include <cmath>
#include <cstdio>
int main() {
    double worst = 0;
    for (int k = 0; k < 1000; ++k) {
        amb_flux3::StateVector<double> x;
        amb_flux3_folded::StateVector<double> y;
        const double x1 = 5e-4 * std::sin(k * 1.1), x2 = 0.01 * std::cos(k * 0.7), x3 = 2e-5 * std::sin(k * 0.37) * (k % 3 ? 1 : 0.01);
        x[0] = y[0] = x1; x[1] = y[1] = x2; x[2] = y[2] = x3;
        const double u = amb_flux3::fl::evaluate(amb_flux3::Params<double>{}, amb_flux3::fl::Gains<double>{}, x).u[0];
        const double v = amb_flux3_folded::fl::evaluate(amb_flux3_folded::Params<double>{}, amb_flux3_folded::fl::Gains<double>{}, y).u[0];
        worst = std::fmax(worst, std::fabs(u - v) / std::fmax(std::fabs(u), 1e-300));
    }
    std::printf("%.3g\n", worst);
    return worst < 1e-13 ? 0 : 1;
}
)";

}  // namespace

TEST(Fold, FoldedParametersAreConstantsWithTheSameValues) {
    const fs::path dir = fs::path(CTRLGEN_TEST_OUTPUT_DIR) / "fold";
    fs::remove_all(dir);
    fs::create_directories(dir);
    const std::string spec = folded_spec();
    size_t folds = 0;
    for (size_t at = spec.find("fold = true"); at != std::string::npos; at = spec.find("fold = true", at + 1)) ++folds;
    ASSERT_EQ(folds, 4u) << spec;
    { std::ofstream(dir / "folded.toml") << spec; }
    const auto generated = ctrlgen::test::run_ctrlgen({"generate", (dir / "folded.toml").string(), "-o", dir.string()});
    ASSERT_EQ(generated.exit_code, 0) << generated.err;

    const std::string law = read(dir / "amb_flux3_folded" / "fl.hpp"), model = read(dir / "amb_flux3_folded" / "model.hpp");
    for (const char* p : {"p.m", "p.N", "p.Ag", "p.mu0"}) {
        EXPECT_EQ(law.find(p), std::string::npos) << p << " is folded but still read";
        EXPECT_EQ(model.find(p), std::string::npos) << p;
    }
    EXPECT_NE(model.find("Folded into the code as constants (fold = true in the spec): m = 2.5, N = 108, Ag = 0.0014, mu0 = 1.25e-06."),
              std::string::npos);
    EXPECT_NE(model.find("Scalar s0 = Scalar(0.00058);"), std::string::npos) << "s0 is not folded";

    { std::ofstream(dir / "driver.cpp") << kDriver; }
    const std::string compile = std::string("'") + CTRLGEN_CXX + "' -std=c++17 -O2 -Wall -Wextra -Wconversion -Werror -I'" +
                                dir.string() + "' -I'" + CTRLGEN_SOURCE_DIR + "/generated' -I'" + CTRLGEN_SOURCE_DIR +
                                "/runtime' '" + (dir / "driver.cpp").string() + "' -o '" + (dir / "driver").string() + "'";
    ASSERT_EQ(std::system(compile.c_str()), 0) << compile;
    EXPECT_EQ(std::system(("'" + (dir / "driver").string() + "' > '" + (dir / "driver.out").string() + "'").c_str()), 0)
        << "the folded law differs from the run-time-parameter law by " << read(dir / "driver.out");
}

// A coefficient a float cannot hold: the generated functions refuse float at
// compile time, naming it, and work in double. The spec's k^2/m = 1e-50 would
// underflow to 0 in float (the law then divides by it).
TEST(FloatRange, CoefficientsOutsideFloatAreACompileTimeErrorInFloat) {
    const fs::path dir = fs::path(CTRLGEN_TEST_OUTPUT_DIR) / "float_range";
    fs::remove_all(dir);
    fs::create_directories(dir);
    {
        std::ofstream(dir / "tiny.toml") << "name = \"tiny\"\n[parameters]\nk = 1e-25\nm = 1\n"
                                            "[[state]]\nname = \"x1\"\nrate = \"x2\"\n[[state]]\nname = \"x2\"\nrate = \"k^2*u/m\"\n"
                                            "[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"x1\"\n"
                                            "[[controller]]\nname = \"fl\"\nmethod = \"io_linearization\"\npoles = [[-1, -2]]\n";
    }
    const auto generated = ctrlgen::test::run_ctrlgen({"generate", (dir / "tiny.toml").string(), "-o", dir.string()});
    ASSERT_EQ(generated.exit_code, 0) << generated.err;
    const std::string law = read(dir / "tiny" / "fl.hpp"), model = read(dir / "tiny" / "model.hpp");
    EXPECT_NE(law.find("static_assert(sizeof(Scalar) > sizeof(float), \"tiny::fl: at the spec's parameters"), std::string::npos) << law;
    EXPECT_NE(model.find("static_assert(sizeof(Scalar) > sizeof(float), \"tiny::rate: at the spec's parameters"), std::string::npos);
    for (const char* scalar : {"double", "float"}) {
        { std::ofstream(dir / "use.cpp") << "#include \"tiny/fl.hpp\"\nint main() {\n    tiny::Params<" << scalar << "> p;\n"
                                            "    tiny::fl::Gains<" << scalar << "> c;\n    tiny::StateVector<" << scalar << "> x{};\n"
                                            "    return tiny::fl::evaluate(p, c, x).u[0] == 0 ? 0 : 1;\n}\n"; }
        const std::string compile = std::string("'") + CTRLGEN_CXX + "' -std=c++17 -fsyntax-only -I'" + dir.string() + "' -I'" +
                                    CTRLGEN_SOURCE_DIR + "/runtime' '" + (dir / "use.cpp").string() + "' 2> '" +
                                    (dir / "errors.txt").string() + "'";
        const int status = std::system(compile.c_str());
        if (std::string(scalar) == "double") {
            EXPECT_EQ(status, 0) << read(dir / "errors.txt");
        } else {
            EXPECT_NE(status, 0);
            EXPECT_NE(read(dir / "errors.txt").find("outside float's range"), std::string::npos) << read(dir / "errors.txt");
        }
    }
}

// Spec text inside generated comments cannot carry code: a newline in a title
// or unit would end the comment (the rest compiled), a trailing backslash would
// continue it over the next line of code. The headers compile cleanly (-Wall
// -Wextra -Werror: -Wcomment flags a comment that continues) and use every field.
TEST(CommentSafety, SpecTextCannotInjectCodeIntoComments) {
    const fs::path dir = fs::path(CTRLGEN_TEST_OUTPUT_DIR) / "comment_safety";
    fs::remove_all(dir);
    fs::create_directories(dir);
    {
        std::ofstream(dir / "inject.toml")
            << "name = \"inject\"\ntitle = \"a title\\nstatic_assert(false, \\\"injected\\\");\"\n"
               "[parameters]\nk = { value = 2, unit = \"N\\n#error injected\" }\n"
               "m = { value = 1, doc = \"mass \\\\\" }\nr = 3\n"
               "[[state]]\nname = \"x1\"\nrate = \"x2\"\n[[state]]\nname = \"x2\"\nrate = \"(u - k*x1 - r*x2)/m\"\n"
               "[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"x1\"\n"
               "[[controller]]\nname = \"fl\"\nmethod = \"io_linearization\"\npoles = [[-1, -2]]\n";
    }
    const auto generated = ctrlgen::test::run_ctrlgen({"generate", (dir / "inject.toml").string(), "-o", dir.string()});
    ASSERT_EQ(generated.exit_code, 0) << generated.err;
    const std::string model = read(dir / "inject" / "model.hpp");
    EXPECT_NE(model.find("// a title static_assert(false"), std::string::npos) << model;
    EXPECT_EQ(model.find("\n#error"), std::string::npos);
    EXPECT_NE(model.find("mass \\."), std::string::npos);
    { std::ofstream(dir / "use.cpp") << "#include \"inject/fl.hpp\"\nint main() {\n    const inject::Params<double> p;\n"
                                        "    return p.k + p.m + p.r == 6 ? 0 : 1;\n}\n"; }
    const std::string compile = std::string("'") + CTRLGEN_CXX + "' -std=c++17 -Wall -Wextra -Werror -I'" + dir.string() + "' -I'" +
                                CTRLGEN_SOURCE_DIR + "/runtime' '" + (dir / "use.cpp").string() + "' -o '" + (dir / "use").string() + "'";
    ASSERT_EQ(std::system(compile.c_str()), 0) << compile;
    EXPECT_EQ(std::system(("'" + (dir / "use").string() + "'").c_str()), 0);
}
