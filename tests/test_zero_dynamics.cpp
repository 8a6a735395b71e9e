// The zero dynamics judged at their equilibrium (analysis/equilibrium.hpp,
// analysis/zero_dynamics.hpp) and the pipeline's guard, on small plants whose
// answers are worked out by hand in each test's comment.
#include "analysis/derivation.hpp"
#include "pipeline.hpp"
#include "run_ctrlgen.hpp"
#include "spec/parse.hpp"

#include <gtest/gtest.h>

#include <complex>
#include <string>

using namespace ctrlgen;
using ctrlgen::test::file_bytes;
using ctrlgen::test::RunResult;
using ctrlgen::test::run_ctrlgen;
using ctrlgen::test::ScratchDir;

namespace {

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// Two tanks in cascade, the upper one's level held at 1: x1 = 1, u = a1, and
// a1 sqrt(x1) = a2 sqrt(x2) gives x2 = (a1/a2)^2 = 4. The zero dynamics
// x2' = a1 - a2 sqrt(x2) have the eigenvalue -a2/(2 sqrt(4)) = -1/16. The
// origin is on the edge of the domain (d sqrt(x)/dx is infinite at 0): the
// equilibrium must be found by the search.
const char* const kTanks = R"toml(name = "tanks"
[parameters]
a1 = 0.5
a2 = 0.25
[[state]]
name = "x1"
rate = "u - a1*sqrt(x1)"
[[state]]
name = "x2"
rate = "a1*sqrt(x1) - a2*sqrt(x2)"
[[input]]
name = "u"
[[output]]
name = "upper"
expr = "x1 - 1"
[[output]]
name = "lower"
expr = "x2 - 4"
[[controller]]
name = "upper_level"
method = "io_linearization"
outputs = ["upper"]
poles = [[-1]]
)toml";

// x1' = x2, x2' = -x1 - x2 + u, y = x2 - 2 x1: y = 0 means x2 = 2 x1, so the
// zero dynamics are x1' = 2 x1, eigenvalue +2: non-minimum phase.
const char* const kNonMinimumPhase = R"toml(name = "nmp"
[[state]]
name = "x1"
rate = "x2"
[[state]]
name = "x2"
rate = "-x1 - x2 + u"
[[input]]
name = "u"
[[output]]
name = "y"
expr = "x2 - 2*x1"
[[controller]]
name = "io"
method = "io_linearization"
poles = [[-3]]
)toml";

// x1' = -x1 + u, x2' = x2 (1 - x2) x1, y = x1 - 1: x1 = 1, u = 1 and x2 = 0
// (zero dynamics x2' = x2 (1 - x2): eigenvalue +1) or x2 = 1 (eigenvalue -1).
const char* const kTwoEquilibria = R"toml(name = "two"
[[state]]
name = "x1"
rate = "-x1 + u"
[[state]]
name = "x2"
rate = "x2*(1 - x2)*x1"
[[input]]
name = "u"
[[output]]
name = "y"
expr = "x1 - 1"
[[controller]]
name = "io"
method = "io_linearization"
poles = [[-2]]
)toml";

// x1' = x2, x2' = x1 u, y = x1: det A = x1, and the equilibrium y = 0 is x1 = 0.
const char* const kSingularAtRest = R"toml(name = "singular"
[[state]]
name = "x1"
rate = "x2"
[[state]]
name = "x2"
rate = "x1*u"
[[input]]
name = "u"
[[output]]
name = "y"
expr = "x1"
[[controller]]
name = "io"
method = "io_linearization"
poles = [[-1, -2]]
)toml";

std::string with_key(const std::string& spec, const std::string& line) { return spec + line + "\n"; }

Derivation derivation_of(const std::string& spec, const std::vector<size_t>& outputs = {}) {
    return derive(parse_spec(spec, "test.toml"), outputs);
}

}  // namespace

TEST(Equilibrium, TanksUnderSquareRootsAreFoundInsideTheDomain) {
    const Derivation d = derivation_of(kTanks, {0});
    const ZeroDynamicsVerdict& v = d.zero_dynamics;
    ASSERT_TRUE(v.equilibrium.found) << v.verdict;
    EXPECT_NEAR(v.equilibrium.x[0], 1.0, 1e-9);
    EXPECT_NEAR(v.equilibrium.x[1], 4.0, 1e-9);
    EXPECT_NEAR(v.equilibrium.u[0], 0.5, 1e-9);
    EXPECT_EQ(v.kind, ZeroDynamicsKind::stable) << v.verdict;
    ASSERT_EQ(v.eigenvalues.size(), 1u);
    EXPECT_NEAR(v.eigenvalues[0].real(), -1.0 / 16, 1e-9);
    // The lower tank's level has relative degree 2 = n: no zero dynamics.
    EXPECT_EQ(derivation_of(kTanks, {1}).zero_dynamics.kind, ZeroDynamicsKind::none);
}

// The numeric route (the closed loop on the zero-output manifold) gives the
// eigenvalues the symbolic route (the normal form's zero dynamics) gives.
TEST(ZeroDynamics, NumericLinearisationAgreesWithTheSymbolicOne) {
    for (const char* spec : {kTanks, kNonMinimumPhase}) {
        const Model m = parse_spec(spec, "test.toml");
        const Derivation d = derive(m, std::vector<size_t>{0});
        ASSERT_EQ(d.zero_dynamics.method, "symbolic") << d.zero_dynamics.verdict;
        const ZeroDynamicsVerdict numeric = judge_zero_dynamics(m, d.outputs, d.decoupling, NormalForm{}, d.zero_dynamics.set_point);
        EXPECT_EQ(numeric.method, "numeric");
        EXPECT_EQ(numeric.kind, d.zero_dynamics.kind) << numeric.verdict;
        ASSERT_EQ(numeric.eigenvalues.size(), d.zero_dynamics.eigenvalues.size());
        for (size_t i = 0; i < numeric.eigenvalues.size(); ++i)
            EXPECT_LT(std::abs(numeric.eigenvalues[i] - d.zero_dynamics.eigenvalues[i]), 1e-9) << m.name;
    }
}

TEST(ZeroDynamics, NonMinimumPhaseIsUnstableWithItsEigenvalue) {
    const ZeroDynamicsVerdict v = derivation_of(kNonMinimumPhase).zero_dynamics;
    EXPECT_EQ(v.kind, ZeroDynamicsKind::unstable);
    ASSERT_EQ(v.eigenvalues.size(), 1u);
    EXPECT_NEAR(v.eigenvalues[0].real(), 2.0, 1e-12);
    EXPECT_TRUE(contains(v.verdict, "the eigenvalues are 2")) << v.verdict;
}

// Without [operating_point] both equilibria are judged and, as they differ,
// the verdict says so; the table chooses.
TEST(ZeroDynamics, SeveralEquilibriaOfDifferentVerdictsAreUndecidedUntilTheSpecSays) {
    const ZeroDynamicsVerdict both = derivation_of(kTwoEquilibria).zero_dynamics;
    EXPECT_EQ(both.kind, ZeroDynamicsKind::undecided) << both.verdict;
    EXPECT_TRUE(contains(both.verdict, "2 equilibria hold the outputs at their set point")) << both.verdict;
    EXPECT_TRUE(contains(both.verdict, "x2 = 0") && contains(both.verdict, "x2 = 1")) << both.verdict;
    EXPECT_TRUE(contains(both.verdict, "[operating_point]")) << both.verdict;
    const ZeroDynamicsVerdict at_one = derivation_of(with_key(kTwoEquilibria, "[operating_point]\nx2 = 0.9")).zero_dynamics;
    EXPECT_EQ(at_one.kind, ZeroDynamicsKind::stable) << at_one.verdict;
    EXPECT_NEAR(at_one.equilibrium.x[1], 1.0, 1e-9);
    ASSERT_EQ(at_one.eigenvalues.size(), 1u);
    EXPECT_NEAR(at_one.eigenvalues[0].real(), -1.0, 1e-9);
    const ZeroDynamicsVerdict at_zero = derivation_of(with_key(kTwoEquilibria, "[operating_point]\nx2 = 0")).zero_dynamics;
    EXPECT_EQ(at_zero.kind, ZeroDynamicsKind::unstable) << at_zero.verdict;
    EXPECT_NEAR(at_zero.eigenvalues.at(0).real(), 1.0, 1e-9);
}

TEST(Guard, GenerateRefusesUnstableZeroDynamicsAtTheController) {
    ScratchDir dir;
    const std::string spec = dir.write("nmp.toml", kNonMinimumPhase);
    const RunResult run = run_ctrlgen({"generate", spec, "-o", dir.file("out")});
    EXPECT_EQ(run.exit_code, 1);
    EXPECT_EQ(run.err.rfind(spec + ":13: [[controller]] `io` (io_linearization): refused: outputs y: UNSTABLE zero dynamics", 0), 0u)
        << run.err;
    EXPECT_TRUE(contains(run.err, "the eigenvalues are 2")) << run.err;
    EXPECT_TRUE(contains(run.err, "a linear design at the equilibrium (its linearisation is controllable, rank 2")) << run.err;
    EXPECT_TRUE(contains(run.err, "zero_dynamics = \"accept_unstable\"")) << run.err;
    EXPECT_FALSE(std::filesystem::exists(dir.file("out/nmp/io.hpp")));
}

TEST(Guard, AcceptedUnstableZeroDynamicsAreGeneratedWithAWarningEverywhere) {
    ScratchDir dir;
    const std::string spec = dir.write("nmp.toml", with_key(kNonMinimumPhase, "zero_dynamics = \"accept_unstable\""));
    const RunResult run = run_ctrlgen({"generate", spec, "-o", dir.file("out")});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_EQ(run.err.rfind(spec + ": warning: [[controller]] `io` (io_linearization): outputs y: generated although the zero "
                                   "dynamics are unstable",
                            0),
              0u)
        << run.err;
    EXPECT_TRUE(contains(file_bytes(dir.file("out/nmp/io.hpp")), "// WARNING: [[controller]] `io`"));
    EXPECT_TRUE(contains(file_bytes(dir.file("out/nmp/derivation.md")), "**Warning:** [[controller]] `io`"));
}

TEST(Guard, AnOperatingPointOnTheSingularSetIsRefusedOutsideABandAndWarnedInside) {
    ScratchDir dir;
    const std::string bare = dir.write("singular.toml", kSingularAtRest);
    const RunResult refused = run_ctrlgen({"generate", bare, "-o", dir.file("out")});
    EXPECT_EQ(refused.exit_code, 1);
    EXPECT_TRUE(contains(refused.err, "singular.toml:13: [[controller]] `io` (io_linearization): refused: outputs y: the operating "
                                      "point x1 = 0, x2 = 0; u = 0 is on the singular set of the law (x1 = 0)"))
        << refused.err;
    const std::string banded = dir.write(
        "banded.toml", with_key(kSingularAtRest, "zero_dynamics = \"accept_unstable\"\n[controller.singular_band]\nepsilon = 0.01"));
    const RunResult warned = run_ctrlgen({"generate", banded, "-o", dir.file("out")});
    EXPECT_EQ(warned.exit_code, 0) << warned.err;
    EXPECT_TRUE(contains(warned.err, "is inside the singular band |x1| <= 0.01")) << warned.err;
}

// The refusal names the spec's other outputs that would work: z = x1 has
// relative degree 2 = n, no zero dynamics.
TEST(Guard, TheRefusalNamesTheOutputsThatWouldWork) {
    std::string spec = kNonMinimumPhase;
    spec.replace(spec.find("[[controller]]"), 14, "[[output]]\nname = \"z\"\nexpr = \"x1\"\n[[controller]]");
    ScratchDir dir;
    const RunResult run = run_ctrlgen({"generate", dir.write("nmp.toml", with_key(spec, "outputs = [\"y\"]")), "-o", dir.file("out")});
    EXPECT_EQ(run.exit_code, 1);
    EXPECT_TRUE(contains(run.err, "What would work instead: the spec's outputs z (none), whose zero dynamics are stable")) << run.err;
}

// analyze and eval show the plant and list the refusal; generate exits 1.
TEST(Guard, AnalyzeAndEvalListTheRefusalAndShowThePlant) {
    ScratchDir dir;
    const std::string spec = dir.write("nmp.toml", kNonMinimumPhase);
    const RunResult analyze = run_ctrlgen({"analyze", spec});
    EXPECT_EQ(analyze.exit_code, 0) << analyze.err;
    EXPECT_TRUE(contains(analyze.out, "relative degree 1")) << analyze.out;
    EXPECT_TRUE(contains(analyze.out, "controller io (io_linearization): REFUSED\n  " + spec + ":13: ")) << analyze.out;
    const RunResult eval = run_ctrlgen({"eval", spec, "--at", "x1=0.1"});
    EXPECT_EQ(eval.exit_code, 0) << eval.err;
    EXPECT_TRUE(contains(eval.out, "controller io: refused: " + spec + ":13: ")) << eval.out;
}
