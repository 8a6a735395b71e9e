// synthesise()'s post-condition on the Lyapunov certificates
// (synthesis/lyapunov_check.hpp): every law of specs/ and tests/backstepping/
// that supplies V passes it (exact V: backstepping, with tracking and with
// tuning functions; V computed in double: output_feedback_backstepping), and
// a law whose rate or V was tampered with is refused, at the [[controller]]
// line, as a bug in the method.
#include "pipeline.hpp"
#include "spec/parse.hpp"
#include "symbolic/calculus.hpp"
#include "support.hpp"
#include "synthesis/lyapunov_check.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

using namespace GiNaC;
using namespace ctrlgen;

namespace {

std::vector<std::string> spec_files() {
    std::vector<std::string> out;
    for (const char* folder : {"/specs", "/tests/backstepping"})
        for (const auto& entry : std::filesystem::directory_iterator(std::string(CTRLGEN_SOURCE_DIR) + folder))
            if (entry.path().extension() == ".toml") out.push_back(entry.path().string());
    std::sort(out.begin(), out.end());
    return out;
}

struct Certified {
    Compiled compiled;
    size_t law;
};

// Every law with a V, compiled once.
const std::vector<Certified>& certified() {
    static const std::vector<Certified> all = [] {
        std::vector<Certified> out;
        for (const std::string& spec : spec_files()) {
            const Compiled c = compile_spec(spec);
            for (size_t k = 0; k < c.laws.size(); ++k)
                if (!c.laws[k].lyapunov.empty()) out.push_back({c, k});
        }
        return out;
    }();
    return all;
}

const ControllerRequest& request_of(const Certified& c) {
    for (const ControllerRequest& r : c.compiled.model.controllers)
        if (r.name == c.compiled.laws[c.law].name) return r;
    throw std::runtime_error("no request");
}

TEST(LyapunovCheck, EveryLawWithAVPasses) {
    size_t exact = 0, numeric = 0, tracking = 0, adaptive = 0;
    for (const Certified& c : certified()) {
        const Law& law = c.compiled.laws[c.law];
        const auto mismatch = lyapunov_rate_mismatch(c.compiled.model, law);
        EXPECT_FALSE(mismatch) << c.compiled.model.name << "::" << law.name << ": " << *mismatch;
        ++(law.lyapunov_rate_tolerance > 0 ? numeric : exact);
        tracking += !law.references.empty();
        adaptive += !law.states.empty() && law.lyapunov_rate_tolerance == 0;
    }
    // book2 regulate/track, chain3 track/adaptive, adaptive2, flexible_joint; amb_voltage1, amb_voltage4 (two).
    EXPECT_EQ(exact, 6u);
    EXPECT_EQ(numeric, 3u);
    EXPECT_GE(tracking, 3u);
    EXPECT_EQ(adaptive, 2u);
}

// The law with its rate (or V) of mode 0 replaced.
Law tampered(const Law& law, const ex& V, const ex& rate) {
    Law out = law;
    out.lyapunov[0] = V;
    out.lyapunov_rate[0] = rate;
    return out;
}

TEST(LyapunovCheck, ATamperedRateIsRefused) {
    for (const Certified& c : certified()) {
        const Law& law = c.compiled.laws[c.law];
        const Model& m = c.compiled.model;
        const std::string what = m.name + "::" + law.name;
        const ex V = law.lyapunov[0], rate = law.lyapunov_rate[0];
        // A rate 1 % off; V doubled with its rate kept; for an exact V, a
        // rate off by V/100 (a V computed in double is checked to 1e-6 of
        // the chain rule's terms, whose size at the zero test's points is
        // 1e12 and more on the bearings: V/100 is below that).
        std::vector<std::pair<std::string, Law>> wrongs = {{"rate 1 % off", tampered(law, V, rate * 101 / 100)},
                                                           {"2 V", tampered(law, 2 * V, rate)}};
        if (law.lyapunov_rate_tolerance == 0) wrongs.push_back({"rate - V/100", tampered(law, V, rate - V / 100)});
        for (const auto& [how, wrong] : wrongs) {
            EXPECT_TRUE(lyapunov_rate_mismatch(m, wrong)) << what << ": " << how;
            try {
                check_lyapunov_rates(m, request_of(c), wrong);
                ADD_FAILURE() << what << ": not refused";
            } catch (const SpecError& e) {
                const std::string at = request_of(c).where.str() + ": [[controller]] `" + law.name + "`";
                EXPECT_EQ(std::string(e.what()).rfind(at, 0), 0u) << e.what();
                EXPECT_NE(std::string(e.what()).find("a bug in the method `" + law.method + "`"), std::string::npos) << e.what();
                EXPECT_NE(std::string(e.what()).find("mode `" + law.modes[0].name + "`"), std::string::npos) << e.what();
            }
        }
        // The untampered law passes the same call.
        EXPECT_NO_THROW(check_lyapunov_rates(m, request_of(c), law)) << what;
    }
}

TEST(LyapunovCheck, TheReferenceMovesAndItsHighestDerivativeIsUnknown) {
    // V of a tracking law reads y_d..y_d^(n-1); one reading y_d^(n) cannot be differentiated along the loop.
    for (const Certified& c : certified()) {
        const Law& law = c.compiled.laws[c.law];
        if (law.references.empty()) continue;
        const auto& d = law.references[0].derivatives;
        const Law wrong = tampered(law, law.lyapunov[0] + pow(d.back(), 2), law.lyapunov_rate[0]);
        const auto mismatch = lyapunov_rate_mismatch(c.compiled.model, wrong);
        ASSERT_TRUE(mismatch);
        EXPECT_NE(mismatch->find("highest derivative of the reference"), std::string::npos) << *mismatch;
        // The rate as if the reference were held (its derivatives' terms
        // dropped) is not dV/dt: the check lets the reference move.
        ex moving = 0;
        for (size_t k = 0; k + 1 < d.size(); ++k) moving += derivative(law.lyapunov[0], d[k]) * d[k + 1];
        ASSERT_FALSE(moving.is_zero()) << law.name;
        EXPECT_TRUE(lyapunov_rate_mismatch(c.compiled.model, tampered(law, law.lyapunov[0], law.lyapunov_rate[0] - moving)))
            << c.compiled.model.name << "::" << law.name;
    }
}

TEST(LyapunovCheck, ALawWithoutAVIsNotChecked) {
    const Compiled& c = ctrlgen::test::compiled("two_link_arm.toml");
    for (const Law& law : c.laws) {
        ASSERT_TRUE(law.lyapunov.empty());
        EXPECT_FALSE(lyapunov_rate_mismatch(c.model, law));
    }
}

TEST(LyapunovCheck, AMismatchedCountIsRefused) {
    const Certified& c = certified().front();
    Law wrong = c.compiled.laws[c.law];
    wrong.lyapunov_rate.clear();
    const auto mismatch = lyapunov_rate_mismatch(c.compiled.model, wrong);
    ASSERT_TRUE(mismatch);
    EXPECT_NE(mismatch->find("1 Lyapunov functions and 0 rates for 1 modes"), std::string::npos) << *mismatch;
}

}  // namespace
