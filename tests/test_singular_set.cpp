// Singular sets simplified and proved (symbolic/factor_set.hpp,
// symbolic/positivity.hpp) and the bands placed around them
// (synthesis/linearizing.hpp): denominators factored, sin^2 + cos^2 = 1
// applied, definitions written out where factors cancel, a factor dropped
// only with a proof, and a band law that is the same in every process.
#include "pipeline.hpp"
#include "spec/parse.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/definition.hpp"
#include "symbolic/factor_set.hpp"
#include "symbolic/positivity.hpp"
#include "synthesis/linearizing.hpp"
#include "run_ctrlgen.hpp"
#include "support.hpp"

#include <fmt/format.h>

#include <cmath>
#include <random>

using namespace GiNaC;
using namespace ctrlgen;
using ctrlgen::test::same_expression;

namespace {

const realsymbol x1("x1"), x2("x2"), x3("x3"), phi("phi"), T("T");
const realsymbol b_("beta"), sigma("sigma"), M("M"), m("m"), a("a"), eps("eps"), E("E"), R("R");

std::vector<std::string> descriptions(const FactorSet& s) {
    std::vector<std::string> out;
    for (const SingularFactor& f : s.factors) out.push_back(f.description);
    return out;
}

std::vector<std::string> dropped(const FactorSet& s) {
    std::vector<std::string> out;
    for (const DroppedFactor& f : s.dropped) out.push_back(to_text(f.factor));
    return out;
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

}  // namespace

TEST(Positivity, IntervalsProveWhatCannotVanishAndNothingElse) {
    const lst none;
    EXPECT_TRUE(never_zero(pow(x1, 2) + 1, none));
    EXPECT_FALSE(never_zero(pow(x1, 2) - 1, none));   // vanishes at x1 = 1
    EXPECT_FALSE(never_zero(pow(x1, 2), none));       // at x1 = 0
    EXPECT_TRUE(never_zero(exp(x1) + pow(x2, 2), none));  // (0, inf) + [0, inf): open at 0
    EXPECT_FALSE(never_zero(exp(x1) - 1, none));      // at x1 = 0
    EXPECT_TRUE(never_zero(-cosh(x1) - pow(x2, 4), none));
    EXPECT_FALSE(never_zero(sin(x1) + 1, none));      // -1 is attained
    EXPECT_TRUE(never_zero(sin(x1) + numeric(1001, 1000), none));
    EXPECT_TRUE(never_zero(1 / (pow(x1, 2) + 1), none));
    EXPECT_TRUE(never_zero(sqrt(pow(x1, 2) + 1), none));
    // A parameter without a value is any real number.
    EXPECT_FALSE(never_zero(M + m * pow(sin(phi), 2), none));
    EXPECT_TRUE(never_zero(M + m * pow(sin(phi), 2), lst{M == 2, m == 1}));
    EXPECT_FALSE(never_zero(M - m * pow(sin(phi), 2), lst{M == 1, m == 2}));  // m > M: sin^2 = 1/2 zeroes it
    EXPECT_TRUE(never_zero(1 - a * pow(cos(x3), 2), lst{a == 0.5}));
    EXPECT_FALSE(never_zero(1 - a * pow(cos(x3), 2), lst{a == 2}));
    EXPECT_FALSE(never_zero(1 - a * pow(cos(x3), 2), lst{a == 1}));       // cos = +-1 zeroes it
    const auto reason = never_zero(M + m * pow(sin(phi), 2), lst{M == 2, m == 1});
    ASSERT_TRUE(reason);
    EXPECT_TRUE(contains(*reason, "[2, 3]")) << *reason;
    EXPECT_TRUE(contains(*reason, "sin and cos lie in [-1, 1]")) << *reason;
}

TEST(SingularSet, DenominatorsAreFactoredAndConstantsDropped) {
    // beta*x1 - 2*sigma*x1 = x1*(beta - 2 sigma): the set is x1 = 0.
    const lst x{x1, x2};
    const FactorSet s = zero_set(x2 / (b_ * x1 - 2 * sigma * x1), x, lst{b_ == 1.1, sigma == 0.2});
    EXPECT_EQ(descriptions(s), (std::vector<std::string>{"x1 = 0", "x2 = 0"}));
    ASSERT_EQ(s.dropped.size(), 1u);
    EXPECT_TRUE(normal_factor(s.dropped[0].factor).factor.is_equal(normal_factor(b_ - 2 * sigma).factor));
    EXPECT_TRUE(contains(s.dropped[0].reason, "does not depend on the states: 0.7")) << s.dropped[0].reason;
    EXPECT_TRUE(s.vanishing_constants.empty());
    // beta = 2 sigma exactly (0.4 = 2 * 0.2 as the decimals the spec writes):
    // singular for every x.
    const FactorSet zero = zero_set(1 / (b_ * x1 - 2 * sigma * x1), x, lst{b_ == 0.4, sigma == 0.2});
    ASSERT_EQ(zero.vanishing_constants.size(), 1u);
    EXPECT_EQ(descriptions(zero), std::vector<std::string>{"x1 = 0"});
}

TEST(SingularSet, TrigonometricIdentitiesApply) {
    // eps*(cos^2 + sin^2) = eps: no singular factor in x1.
    const FactorSet s = zero_set(eps * (pow(cos(x1), 2) + pow(sin(x1), 2)), lst{x1}, lst{eps == 0.1});
    EXPECT_TRUE(s.factors.empty());
    EXPECT_TRUE(s.vanishing_constants.empty());
    // (cos^2 + sin^2 - 1 + x1)/x1 = 1: the identity cancels the pole.
    const FactorSet cancelled = zero_set((pow(cos(x2), 2) + pow(sin(x2), 2) - 1 + x1) / x1, lst{x1, x2}, lst());
    EXPECT_TRUE(cancelled.factors.empty()) << descriptions(cancelled).size();
}

TEST(SingularSet, FactorsThatCannotVanishAreDroppedWithTheirProof) {
    const lst x{phi, x3, T};
    const lst values{M == 2, m == 1, a == 0.5, E == 3, R == 8.3};
    // (M + m sin^2 phi) (1 - a cos^2 x3) exp(-E/(R T)) T: only T = 0.
    const ex det = (M + m * pow(sin(phi), 2)) * (1 - a * pow(cos(x3), 2)) * exp(-E / (R * T)) * T;
    const FactorSet s = zero_set(det, x, values);
    EXPECT_EQ(descriptions(s), std::vector<std::string>{"T = 0"});
    ASSERT_EQ(s.dropped.size(), 3u);
    std::string reasons;
    for (const DroppedFactor& d : s.dropped) reasons += to_text(d.factor) + ": " + d.reason + "\n";
    EXPECT_TRUE(contains(reasons, "exp > 0")) << reasons;
    EXPECT_TRUE(contains(reasons, "sin and cos lie in [-1, 1]")) << reasons;
    EXPECT_TRUE(contains(reasons, "[0.5, 1]")) << reasons;  // 1 - a cos^2 with a = 1/2
    EXPECT_TRUE(contains(reasons, "[2, 3]")) << reasons;    // M + m sin^2
    // The same factors where they can vanish are kept, as written.
    const FactorSet kept = zero_set((M - m * pow(sin(phi), 2)) * (1 - a * pow(cos(x3), 2)), x, lst{M == 1, m == 2, a == 2});
    ASSERT_EQ(kept.factors.size(), 2u);
    EXPECT_TRUE(kept.dropped.empty());
    bool has_cos = false;
    for (const SingularFactor& f : kept.factors) has_cos = has_cos || f.factor.has(cos(x3));
    EXPECT_TRUE(has_cos) << "the factor is reported as the spec writes it";
    // cosh never vanishes.
    EXPECT_TRUE(zero_set(cosh(x3) * x3, x, values).dropped.size() == 1u);
}

TEST(SingularSet, DefinitionsAreWrittenOutWhereFactorsCancel) {
    const lst x{x1, x2};
    // D = x1*(beta - 2 sigma): the set of 1/D is x1 = 0, not D = 0.
    const ex D = named("D", x1 * (b_ - 2 * sigma));
    EXPECT_EQ(descriptions(zero_set(x2 / D, x, lst{b_ == 1, sigma == 0.2})), (std::vector<std::string>{"x1 = 0", "x2 = 0"}));
    // P = k x1, Q = x1: P/Q = k, no singular set.
    const realsymbol k("k");
    const ex P = named("P", k * x1), Q = named("Q", x1 * (1 + pow(x2, 2)));
    EXPECT_TRUE(zero_set(P / Q, x, lst{k == 3}).factors.empty());
    // L = 1 + 1/(1 + x1): one factor of its own beside its pole, so it keeps its name...
    const ex L = named("L", 1 + 1 / (1 + x1));
    EXPECT_EQ(descriptions(zero_set(1 / (L * pow(1 + x1, 2)), x, lst())), (std::vector<std::string>{"L = 0", "x1 = -1"}));
    // ...unless its pole cancels: L (1 + x1) = 2 + x1.
    EXPECT_EQ(descriptions(zero_set(1 / (L * (1 + x1)), x, lst())), std::vector<std::string>{"x1 = -2"});
}

TEST(SingularSet, FactorizationDoesNotDependOnTheFormItCameIn) {
    const ex written = b_ * x1 - 2 * sigma * x1;
    const ex product = -x1 * (2 * sigma - b_);
    const Factorization a = factorize(written), b = factorize(product);
    ASSERT_EQ(a.factors.size(), b.factors.size());
    EXPECT_EQ(a.constant, b.constant);
    for (size_t i = 0; i < a.factors.size(); ++i) {
        EXPECT_EQ(to_text(a.factors[i].first), to_text(b.factors[i].first));
        EXPECT_EQ(a.factors[i].second, b.factors[i].second);
    }
}

TEST(Band, RegularizedHoldsTheFactorInAnyForm) {
    const lst x{x1, x2};
    const realsymbol v("v");
    // u = v/(beta x1 - 2 sigma x1): x1 is held at eps side(x1).
    const auto held = regularized(v / (b_ * x1 - 2 * sigma * x1), x1, eps, x);
    ASSERT_TRUE(held);
    EXPECT_TRUE(same_expression(*held, v / ((b_ - 2 * sigma) * eps * side(x1))));
    // Inside a definition: u = v/D with D = x1 (1 + x2^2).
    const ex D = named("D", x1 * (1 + pow(x2, 2)));
    const auto through = regularized(v / D + x2, x1, eps, x);
    ASSERT_TRUE(through);
    EXPECT_TRUE(same_expression(*through, v / ((1 + pow(x2, 2)) * eps * side(x1)) + x2));
    // |.| of the factor: |2 x1| -> 2 eps.
    const auto magnitude = regularized(v / abs(2 * x1 * x2), x1, eps, x);
    ASSERT_TRUE(magnitude);
    EXPECT_TRUE(same_expression(*magnitude, v / (2 * eps * abs(x2))));
    // A band around 2 x1 holds 2 x1 at eps: x1 at eps/2.
    const auto scaled = regularized(v / x1, 2 * x1, eps, x);
    ASSERT_TRUE(scaled);
    EXPECT_TRUE(same_expression(*scaled, 2 * v / (eps * side(2 * x1))));
    // Not one factor: refused.
    EXPECT_FALSE(regularized(v / x1, x1 * x2, eps, x));
}

namespace {

const char* const kTwoPartSpec = R"(name = "two_parts"
[parameters]
k = 2
[[state]]
name = "x1"
rate = "x2"
[[state]]
name = "x2"
rate = "x1*(x1 - 1)*(1 + sin(x1)^2)*u"
[[input]]
name = "u"
[[output]]
name = "y"
expr = "x1 - 2"
[[controller]]
name = "io"
method = "io_linearization"
poles = [[-1, -2]]
[controller.singular_band]
epsilon = 0.1
)";

std::string with_around(const std::string& around) {
    std::string spec = kTwoPartSpec;
    return spec + "around = \"" + around + "\"\n";
}

}  // namespace

TEST(Band, AroundAcceptsAnyFactorOfTheSet) {
    // det A = x1 (x1 - 1) (1 + sin^2 x1): the set is x1 = 0 or x1 = 1 (1 + sin^2 dropped).
    // The output holds x1 at 2, off both parts (at x1 = 0 the guard would
    // refuse a band around x1 - 1: the operating point is on the other part).
    for (const std::string around : {"x1", "x1 - 1", "2 - 2*x1"}) {
        const Compiled c = compile_model(parse_spec(with_around(around), "two_parts.toml"));
        const auto& set = c.derivation.decoupling.singular_set;
        ASSERT_EQ(set.size(), 2u);
        ASSERT_EQ(c.laws.size(), 1u);
        const Law& law = c.laws[0];
        ASSERT_EQ(law.modes.size(), 2u) << around;
        EXPECT_FALSE(law.modes[0].outputs[0].is_equal(law.modes[1].outputs[0])) << around << ": the band law is the regular law";
        // On the factor's zero set the band law is finite.
        const double zero = around == "x1" ? 0.0 : 1.0;
        lst point{c.model.parameters[0].symbol == 2, c.model.states[0].symbol == zero, c.model.states[1].symbol == 0.3};
        for (const LawParameter& p : law.parameters) point.append(p.symbol == p.value);
        for (const Signal& sig : law.signals) point.append(sig.symbol == 1.5);  // v_y
        const ex band_u = law.modes[0].outputs[0].subs(side(wild()) == 1);
        double u = NAN;
        try {
            u = to_double(band_u, point);
        } catch (const std::exception& e) {
            ADD_FAILURE() << around << ": " << to_text(band_u) << ": " << e.what();
        }
        EXPECT_TRUE(std::isfinite(u)) << around;
    }
    // Several parts and no `around`: still refused, naming them.
    try {
        compile_model(parse_spec(kTwoPartSpec, "two_parts.toml"));
        ADD_FAILURE() << "no refusal";
    } catch (const SpecError& e) {
        EXPECT_TRUE(contains(e.what(), "2 parts (x1 = 0, x1 = 1)")) << e.what();
    }
    // A factor that is not in the set, and one that never vanishes.
    for (const auto& [around, message] : std::vector<std::pair<std::string, std::string>>{
             {"x1 + x2", "is not a factor of the singular set (x1 = 0, x1 = 1)"},
             {"1 + sin(x1)^2", "never vanishes"}}) {
        try {
            compile_model(parse_spec(with_around(around), "two_parts.toml"));
            ADD_FAILURE() << around << ": no refusal";
        } catch (const SpecError& e) {
            EXPECT_TRUE(contains(e.what(), message)) << e.what();
        }
    }
}

namespace {

// A permanent-magnet synchronous motor in the dq frame with Ld != Lq.
const char* const kPmsm = R"(name = "pmsm"
[parameters]
R     = 0.5
Ld    = 0.004
Lq    = 0.0065
p     = 4
psi_m = 0.1
J     = 0.001
B     = 0.0001
w_ref = 100
[[state]]
name = "id"
rate = "(vd - R*id + p*w*Lq*iq)/Ld"
[[state]]
name = "iq"
rate = "(vq - R*iq - p*w*(Ld*id + psi_m))/Lq"
[[state]]
name = "w"
rate = "(1.5*p*((Ld - Lq)*id*iq + psi_m*iq) - B*w - TL)/J"
[[input]]
name = "vd"
[[input]]
name = "vq"
[[disturbance]]
name = "TL"
[[output]]
name = "speed"
expr = "w - w_ref"
[[output]]
name = "d_current"
expr = "id"
[[controller]]
name = "flat"
method = "flat_linearization"
alternatives = [["w - w_ref", "id"]]
poles = [[-50, -60], [-80]]
[controller.singular_band]
epsilon = 0.5
)";

}  // namespace

TEST(Band, PmsmBandLawIsTheBandLaw) {
    const Compiled c = compile_model(parse_spec(kPmsm, "pmsm.toml"));
    ASSERT_EQ(c.laws.size(), 1u);
    const Law& law = c.laws[0];
    ASSERT_EQ(law.modes.size(), 2u);
    ASSERT_EQ(law.modes[0].name, "a1_band");
    lst values = c.model.parameter_values();
    for (const LawParameter& p : law.parameters) values.append(p.symbol == p.value);
    const ex id = c.model.states[0].symbol, iq = c.model.states[1].symbol, w = c.model.states[2].symbol;
    auto value = [&](const ex& e, double at_id) {
        lst point = values;
        point.append(id == at_id);
        point.append(iq == 3.0);
        point.append(w == 90.0);
        return to_double(e, point);
    };
    // The factor (Ld - Lq) id + psi_m is 0 at id = 40 A: the band law is finite there.
    EXPECT_TRUE(std::isfinite(value(law.modes[0].outputs[1].subs(side(wild()) == 1), 40.0)));
    // At the band's edge, (Ld - Lq) id + psi_m = +0.5 at id = -160 A, the band law is the regular law.
    const double band_edge = value(law.modes[0].outputs[1], -160.0), regular_edge = value(law.modes[1].outputs[1], -160.0);
    EXPECT_TRUE(ctrlgen::test::close(band_edge, regular_edge, 1e-9)) << band_edge << " vs " << regular_edge;
    // Inside the band it is not the regular law.
    EXPECT_FALSE(ctrlgen::test::close(value(law.modes[0].outputs[1], 0.0), value(law.modes[1].outputs[1], 0.0), 1e-6));
    // The band's epsilon in the spec's terms: the factor and the interval of id.
    bool stated = false;
    for (const LawParameter& p : law.parameters)
        if (p.name == "epsilon") stated = contains(p.doc, "|(Ld - Lq)*id + psi_m| <= epsilon") && contains(p.doc, "id in [-160, 240]");
    EXPECT_TRUE(stated);
}

TEST(Band, PmsmGeneratesTheSameLawInEveryProcess) {
    const test::ScratchDir dir;
    const std::string spec = dir.write("pmsm.toml", kPmsm);
    std::string first;
    for (int run = 0; run < 20; ++run) {
        const std::string out = dir.file("out" + std::to_string(run));
        const test::RunResult r = test::run_ctrlgen({"generate", spec, "-o", out});
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const std::string header = test::file_bytes(out + "/pmsm/flat.hpp");
        ASSERT_FALSE(header.empty());
        if (run == 0) {
            first = header;
            // The band branch holds the factor: it divides by epsilon, not by the factor.
            EXPECT_TRUE(contains(header, "/c.epsilon")) << "the band branch is a copy of the regular law";
        } else {
            EXPECT_EQ(header, first) << "run " << run << " wrote another law";
        }
    }
}

namespace {

std::string gain_spec(const std::string& beta_value) {
    return R"(name = "gain"
[parameters]
beta  = )" + beta_value + R"(
sigma = 0.2
M     = 2
m     = 1
[[state]]
name = "x1"
rate = "x2"
[[state]]
name = "x2"
rate = "(beta*x1 - 2*sigma*x1)*(M + m*sin(x1)^2)*u"
[[input]]
name = "u"
[[output]]
name = "y"
expr = "x1"
[[controller]]
name = "io"
method = "io_linearization"
poles = [[-1, -2]]
[controller.singular_band]
epsilon = 0.01
)";
}

}  // namespace

TEST(SingularSet, DecouplingReadsTheSpecsParameters) {
    // det A = (beta - 2 sigma) x1 (M + m sin^2 x1): the set is x1 = 0, the
    // other two factors are dropped with their reasons...
    const Compiled c = compile_model(parse_spec(gain_spec("1.1"), "gain.toml"));
    const Decoupling& d = c.derivation.decoupling;
    ASSERT_EQ(d.singular_set.size(), 1u);
    EXPECT_EQ(d.singular_set[0].description, "x1 = 0");
    std::string reasons;
    for (const DroppedFactor& f : d.dropped) reasons += to_text(f.factor) + ": " + f.reason + "\n";
    EXPECT_EQ(d.dropped.size(), 2u) << reasons;
    EXPECT_TRUE(contains(reasons, "0.7 at the spec's parameters")) << reasons;
    EXPECT_TRUE(contains(reasons, "positive for every state: its values lie in [2, 3]")) << reasons;
    // ...and the band, with no `around`, is around x1 and holds it although
    // the law divides by beta*x1 - 2*sigma*x1 (once "a form the band cannot hold").
    ASSERT_EQ(c.laws.size(), 1u);
    const Law& law = c.laws[0];
    ASSERT_EQ(law.modes.size(), 2u);
    lst point = c.model.parameter_values();
    for (const LawParameter& p : law.parameters) point.append(p.symbol == p.value);
    for (const Signal& s : law.signals) point.append(s.symbol == 0.5);
    point.append(c.model.states[0].symbol == 0);
    point.append(c.model.states[1].symbol == 0.25);
    EXPECT_TRUE(std::isfinite(to_double(law.modes[0].outputs[0].subs(side(wild()) == 1), point)));
    // With beta = 2 sigma at the spec's values A is singular for every x.
    Model singular = parse_spec(gain_spec("0.4"), "gain.toml");
    singular.controllers.clear();  // the plant only: its controller would be refused
    const Compiled zero = compile_model(singular);
    EXPECT_TRUE(zero.derivation.decoupling.singular_everywhere);
    EXPECT_TRUE(contains(zero.derivation.decoupling.diagnostic, "singular for every x at the spec's parameters"))
        << zero.derivation.decoupling.diagnostic;
}

namespace {

// A plant whose input gain is a linear factor written in one of several
// forms (expanded, collected, inside a definition, terms in another order)
// times a gain that cannot vanish: x1' = x2, x2' = f(x) + F(x1) G(x) u.
std::string random_band_spec(std::mt19937& random) {
    const std::vector<std::string> forms{"(a - b)*x1 + c", "a*x1 - b*x1 + c", "c + x1*(a - b)", "-b*x1 + c + a*x1",
                                         "(x1*a + c) - x1*b"};
    const std::vector<std::string> gains{"2 + cos(x2)", "1 + x2^2", "exp(-x1^2)", "3 - sin(x1)^2", "cosh(x2)"};
    const std::string factor = forms[random() % forms.size()], gain = gains[random() % gains.size()];
    const bool in_definition = random() % 2 == 0;
    // a != b, so that the factor depends on x1.
    const int a = 10 + static_cast<int>(random() % 90), b = a + 5 + static_cast<int>(random() % 40), c = 1 + static_cast<int>(random() % 99);
    std::string spec = fmt::format("name = \"band\"\n[parameters]\na = {}\nb = {}\nc = {}\n", a / 10.0, b / 10.0, c / 10.0);
    if (in_definition) spec += "[definitions]\nF = \"" + factor + "\"\n";
    spec += "[[state]]\nname = \"x1\"\nrate = \"x2\"\n[[state]]\nname = \"x2\"\nrate = \"-x1*x2 + (" +
            (in_definition ? std::string("F") : factor) + ")*(" + gain + ")*u\"\n";
    spec += "[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"x1\"\n";
    spec += "[[controller]]\nname = \"io\"\nmethod = \"io_linearization\"\npoles = [[-1, -2]]\n"
            "[controller.singular_band]\nepsilon = 0.25\n";
    return spec;
}

}  // namespace

TEST(Band, RandomFormsOfTheFactorGiveOneBandLawInEveryProcess) {
    std::mt19937 random(2112);
    const test::ScratchDir dir;
    for (int model = 0; model < 4; ++model) {
        const std::string text = random_band_spec(random);
        const std::string spec = dir.write("band" + std::to_string(model) + ".toml", text);
        // The band law holds the factor: finite where it is 0, x1 = c/(b - a).
        const Compiled c = compile_model(parse_spec(text, "band.toml"));
        ASSERT_EQ(c.laws.size(), 1u);
        const Law& law = c.laws[0];
        ASSERT_EQ(law.modes.size(), 2u);
        lst point = c.model.parameter_values();
        for (const LawParameter& p : law.parameters) point.append(p.symbol == p.value);
        for (const Signal& sig : law.signals) point.append(sig.symbol == 0.5);
        const ex at_root = c.model.parameters[2].symbol / (c.model.parameters[1].symbol - c.model.parameters[0].symbol);
        point.append(c.model.states[0].symbol == to_double(at_root, c.model.parameter_values()));
        point.append(c.model.states[1].symbol == 0.75);
        EXPECT_TRUE(std::isfinite(to_double(law.modes[0].outputs[0].subs(side(wild()) == 1), point))) << text;
        std::string first;
        for (int run = 0; run < 20; ++run) {
            const std::string out = dir.file("m" + std::to_string(model) + "_" + std::to_string(run));
            const test::RunResult r = test::run_ctrlgen({"generate", spec, "-o", out});
            ASSERT_EQ(r.exit_code, 0) << text << r.err;
            const std::string header = test::file_bytes(out + "/band/io.hpp");
            if (run == 0) {
                first = header;
            } else {
                ASSERT_EQ(header, first) << text << "run " << run << " wrote another law";
            }
        }
    }
}
