// The pass that names the sums several of a law's expressions share
// (passes/factor_sums.hpp): the multiplications it removes, counted by hand
// on a small law and measured on amb_voltage4's, and the factored law equal
// to the law at random points.
#include "passes/factor_sums.hpp"
#include "pipeline.hpp"
#include "support.hpp"
#include "symbolic/canonical.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

using namespace ctrlgen;
using namespace GiNaC;
using ctrlgen::test::spec_path;

namespace {

std::set<std::string> parameter_names(const Law& law, const Model* model = nullptr) {
    std::set<std::string> names;
    for (const LawParameter& p : law.parameters) names.insert(p.name);
    if (model)
        for (const Parameter& p : model->parameters) names.insert(p.name);
    return names;
}

ex measure(Law& law, const std::string& name) {
    law.measurements.push_back(Variable{name, realsymbol(name), "", "", {}, std::nullopt});
    return law.measurements.back().symbol;
}

ex signal(Law& law, const std::string& name, const ex& e) {
    law.signals.push_back({name, realsymbol(name), e, ""});
    return law.signals.back().symbol;
}

// Two forces of four coils, as output_feedback_backstepping writes them per
// coil: f = p1 e1 + p3 e3 + p5 e5 + p7 e7 and tau = l (p1 e1 + p3 e3) - m (p5 e5 + p7 e7).
Law two_forces() {
    Law law;
    law.name = "forces";
    std::vector<ex> p, e;
    for (int k : {1, 3, 5, 7}) p.push_back(measure(law, "p" + std::to_string(k))), e.push_back(measure(law, "e" + std::to_string(k)));
    const ex l = add_parameter(law, "l", 0.3, ""), m = add_parameter(law, "m", 0.2, "");
    const ex f = signal(law, "f", p[0] * e[0] + p[1] * e[1] + p[2] * e[2] + p[3] * e[3]);
    const ex tau = signal(law, "tau", l * p[0] * e[0] + l * p[1] * e[1] - m * p[2] * e[2] - m * p[3] * e[3]);
    law.plant_inputs = {"u1", "u2"};
    law.modes.push_back({"regular", {}, {f + tau, f - tau}, ""});
    return law;
}

// The law's outputs and every signal it had, by name, at a point.
std::map<std::string, double> values(const Law& law, const lst& point) {
    const LawValue v = evaluate(law, point);
    std::map<std::string, double> out;
    for (size_t i = 0; i < law.signals.size(); ++i) out[law.signals[i].name] = v.signals[i];
    for (size_t k = 0; k < v.outputs.size(); ++k) out["output " + std::to_string(k)] = v.outputs[k];
    return out;
}

void expect_equal_at(const Law& law, const Law& factored, const lst& point) {
    const std::map<std::string, double> want = values(law, point), got = values(factored, point);
    for (const auto& [name, value] : want) {
        ASSERT_TRUE(got.count(name)) << name;
        EXPECT_NEAR(got.at(name), value, 1e-12 * (std::abs(value) + 1)) << name;
    }
}

}  // namespace

// By hand: f costs 4 products, tau 8 (each term a coefficient times p e);
// factored, the two pair sums cost 2 each, f none and tau 2 (l S1 - m S2).
TEST(FactorSums, PairsSharedByTwoForcesAreNamedOnce) {
    const Law law = two_forces();
    const std::set<std::string> parameters = parameter_names(law);
    EXPECT_EQ(multiplications(law, parameters), 12);
    const Law factored = factor_sums(law, parameters);
    EXPECT_EQ(multiplications(factored, parameters), 6);
    ASSERT_EQ(factored.signals.size(), 4u);
    EXPECT_EQ(factored.signals[0].name, "f_sum1");
    EXPECT_EQ(to_text(factored.signals[0].expr), to_text(law.measurements[0].symbol * law.measurements[1].symbol +
                                                          law.measurements[2].symbol * law.measurements[3].symbol));
    EXPECT_EQ(factored.signals[1].name, "f_sum2");
    EXPECT_EQ(factored.signals[2].name, "f");
    std::mt19937 random(7);
    std::uniform_real_distribution<double> any(-2, 2);
    for (int trial = 0; trial < 5; ++trial) {
        lst point;
        for (const Variable& y : law.measurements) point.append(y.symbol == any(random));
        for (const LawParameter& q : law.parameters) point.append(q.symbol == q.value);
        expect_equal_at(law, factored, point);
    }
}

// Two terms in different proportions in the two sums: nothing to share.
TEST(FactorSums, TermsInOtherProportionsStay) {
    Law law;
    const ex a = measure(law, "a"), b = measure(law, "b"), x = measure(law, "x"), y = measure(law, "y");
    const ex l = add_parameter(law, "l", 0.3, ""), m = add_parameter(law, "m", 0.2, "");
    signal(law, "f", a * x + b * y);
    signal(law, "g", l * a * x + m * b * y);
    const Law factored = factor_sums(law, parameter_names(law));
    ASSERT_EQ(factored.signals.size(), 2u);
    for (size_t i = 0; i < 2; ++i) EXPECT_EQ(to_text(factored.signals[i].expr), to_text(law.signals[i].expr));
}

// A name the law or the spec has is not taken.
TEST(FactorSums, NamesAvoidTheReservedOnes) {
    const Law law = two_forces();
    const Law factored = factor_sums(law, parameter_names(law), {"f_sum1"});
    EXPECT_EQ(factored.signals[0].name, "f_sum2");
    EXPECT_EQ(factored.signals[1].name, "f_sum3");
}

// amb_voltage4's law as the method writes it (f_e and q_b per coil): the
// pass names the sums per pair (phi e, e w) and per velocity, and removes
// multiplications; the factored law equals the law at random states.
TEST(FactorSums, VoltageLawOfFourBearingsCoils) {
    const Compiled c = compile_spec(spec_path("amb_voltage4.toml"));
    const Law& law = c.laws.front();
    const std::set<std::string> parameters = parameter_names(law, &c.model);
    const Law factored = factor_sums(law, parameters);
    const int before = multiplications(law, parameters), after = multiplications(factored, parameters);
    // Measured when the pass took the sums per pair over from the method
    // (every use counted: the generated header's operations went 705 -> 689).
    EXPECT_EQ(before, 492);
    EXPECT_EQ(after, 436);
    std::vector<std::string> named;
    for (const Signal& s : factored.signals)
        if (std::none_of(law.signals.begin(), law.signals.end(), [&](const Signal& t) { return t.name == s.name; })) named.push_back(s.name);
    EXPECT_EQ(named.size(), 12u);
    EXPECT_EQ(std::count_if(named.begin(), named.end(), [](const std::string& n) { return n.rfind("f_e_", 0) == 0; }), 4);
    EXPECT_EQ(std::count_if(named.begin(), named.end(), [](const std::string& n) { return n.rfind("qb_", 0) == 0; }), 4);
    std::mt19937 random(11);
    for (int trial = 0; trial < 4; ++trial) {
        lst point;
        for (const Parameter& q : c.model.parameters) point.append(q.symbol == q.value);
        for (const LawParameter& q : law.parameters) point.append(q.symbol == q.value);
        for (const Variable& y : law.measurements) {
            // Positions within 0.1 mm, currents around 1 A.
            const bool current = y.name.rfind("current", 0) == 0;
            point.append(y.symbol == (current ? std::uniform_real_distribution<double>(0.5, 1.5)(random)
                                              : std::uniform_real_distribution<double>(-1e-4, 1e-4)(random)));
        }
        for (const ControllerState& z : law.states) point.append(z.symbol == std::uniform_real_distribution<double>(-1e-3, 1e-3)(random));
        expect_equal_at(law, factored, point);
    }
}

// The same law in, the same law out: the choices follow canonical texts.
TEST(FactorSums, SameLawSameSums) {
    const Compiled c = compile_spec(spec_path("amb_voltage4.toml"));
    const std::set<std::string> parameters = parameter_names(c.laws.front(), &c.model);
    const Law first = factor_sums(c.laws.front(), parameters), second = factor_sums(c.laws.front(), parameters);
    ASSERT_EQ(first.signals.size(), second.signals.size());
    for (size_t i = 0; i < first.signals.size(); ++i) {
        EXPECT_EQ(first.signals[i].name, second.signals[i].name);
        EXPECT_EQ(to_text(first.signals[i].expr), to_text(second.signals[i].expr));
    }
}
