// Decisions at a point do not follow GiNaC's term order: `eval` at points on
// the singular set of random models, each point in 20 processes of the real
// executable with address randomisation on (GiNaC orders terms by hash
// values that follow addresses, so a decision taken on a double rounded in
// that order flipped between runs: relative degree 1 with L_g h = 1e-19 and
// u = 9.6e16 in 7 of 20 runs). Every run must give one answer: the same
// relative degrees, diagnostics, modes and defined or undefined values, and
// the same numbers (to 1e-12; double rounding may differ in the last bit).
#include "random_specs.hpp"
#include "run_ctrlgen.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <random>
#include <string>
#include <vector>

using nlohmann::json;
using namespace ctrlgen::test;

namespace {

// Random models whose singular set has a rational point we know exactly:
// each output's L_g L_f^(r-1) h is a factor x_k - b x_m - c (+ sin^2 + cos^2
// - 1 of a state, which the exact test must see as 0), and the point puts
// x_m = t, x_k = b t + c. The drift has the transcendental terms whose double
// values follow the term order.
class SingularModel {
public:
    explicit SingularModel(unsigned seed) : random_(seed) {}

    struct Case {
        std::string spec;
        std::string at;  // --at, on the singular set of output 1
    };

    Case make(int index) {
        const int inputs = uniform(1, 2);
        const int states = 2 * inputs + uniform(0, 1);  // a chain x1' = x2 + ... per output, then the rest
        std::vector<long> value(static_cast<size_t>(states));
        for (long& v : value) v = uniform(-150, 150);
        std::string s = fmt::format("name = \"singular_{}\"\n\n[parameters]\np1 = {}\n", index, hundredths(uniform(20, 300)));
        std::vector<std::string> rate(static_cast<size_t>(states));
        for (int j = 0; j < inputs; ++j) {
            const int top = 2 * j, bottom = 2 * j + 1;  // y_j = x_top, relative degree 2 through x_bottom
            rate[static_cast<size_t>(top)] = fmt::format("x{} + {}*sin(x{})", bottom + 1, hundredths(uniform(10, 200)), top + 1);
            // The factor x_k - b x_m - c (not 0 at the origin, the operating
            // point); on output 1 the point makes it 0: x_m = t, x_k = b t + c.
            const int k = uniform(0, states - 1);
            int m = uniform(0, states - 2);
            if (m >= k) ++m;
            const long b = uniform(10, 200), c = uniform(10, 100) * (uniform(0, 1) ? 1 : -1);
            if (j == 0) {
                const long t = uniform(-100, 100);
                value[static_cast<size_t>(k)] = b * t + 100 * c;  // in 1/10000
                value[static_cast<size_t>(m)] = 100 * t;
                scaled_.assign(value.size(), false);
                scaled_[static_cast<size_t>(k)] = scaled_[static_cast<size_t>(m)] = true;
            }
            const int circle = uniform(1, states);
            const std::string factor = fmt::format("(x{} - {}*x{} - ({}) + sin(x{})^2 + cos(x{})^2 - 1)", k + 1, hundredths(b),
                                                   m + 1, hundredths(c), circle, circle);
            rate[static_cast<size_t>(bottom)] = drift(states) + fmt::format(" + {}*u{}", factor, j + 1);
        }
        for (int i = 2 * inputs; i < states; ++i) rate[static_cast<size_t>(i)] = drift(states);
        for (int i = 0; i < states; ++i) s += fmt::format("\n[[state]]\nname = \"x{}\"\nrate = \"{}\"\n", i + 1, rate[static_cast<size_t>(i)]);
        for (int j = 0; j < inputs; ++j) s += fmt::format("\n[[input]]\nname = \"u{}\"\n", j + 1);
        for (int j = 0; j < inputs; ++j) s += fmt::format("\n[[output]]\nname = \"y{}\"\nexpr = \"x{}\"\n", j + 1, 2 * j + 1);
        s += "\n[[controller]]\nname = \"law\"\nmethod = \"io_linearization\"\noutputs = [";
        for (int j = 0; j < inputs; ++j) s += fmt::format("{}\"y{}\"", j ? ", " : "", j + 1);
        s += "]\npoles = [";
        for (int j = 0; j < inputs; ++j) s += fmt::format("{}[-2, -3]", j ? ", " : "");
        s += "]\n";
        std::string at;
        for (int i = 0; i < states; ++i) {
            const long v = value[static_cast<size_t>(i)];
            const std::string text = scaled_[static_cast<size_t>(i)]
                                         ? fmt::format("{}{}.{:04d}", v < 0 ? "-" : "", std::labs(v) / 10000, std::labs(v) % 10000)
                                         : hundredths(v);
            at += fmt::format("{}x{}={}", i ? "," : "", i + 1, text);
        }
        return {s, at};
    }

private:
    int uniform(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(random_); }
    std::string state(int states) { return fmt::format("x{}", uniform(1, states)); }
    std::string drift(int states) {
        std::string s = fmt::format("{}*{}", hundredths(uniform(-200, 200)), state(states));
        for (int k = uniform(1, 3); k > 0; --k) {
            const std::string c = hundredths(uniform(10, 200)), x = state(states), y = state(states);
            switch (uniform(0, 4)) {
            case 0: s += fmt::format(" + {}*sin({}*{} + {})", c, hundredths(uniform(20, 200)), x, y); break;
            case 1: s += fmt::format(" - {}*exp(-{}^2)*{}", c, x, y); break;
            case 2: s += fmt::format(" + {}*sqrt(1 + {}^2)*p1", c, x); break;
            case 3: s += fmt::format(" - {}*{}*cos({})", c, x, y); break;
            default: s += fmt::format(" + {}*{}*{}", c, x, y); break;
            }
        }
        return s;
    }

    std::mt19937 random_;
    std::vector<bool> scaled_;
};

// Equal JSON, numbers to 1e-12 relative (or 1e-12 absolute near 0).
::testing::AssertionResult same_answer(const json& a, const json& b, const std::string& where = "") {
    if (a.is_number() && b.is_number()) {
        const double x = a.get<double>(), y = b.get<double>();
        if (std::fabs(x - y) <= 1e-12 * (1 + std::fabs(x))) return ::testing::AssertionSuccess();
        return ::testing::AssertionFailure() << where << ": " << x << " vs " << y;
    }
    if (a.type() != b.type()) return ::testing::AssertionFailure() << where << ": " << a.dump() << " vs " << b.dump();
    if (a.is_object()) {
        if (a.size() != b.size()) return ::testing::AssertionFailure() << where << ": " << a.dump() << " vs " << b.dump();
        for (const auto& [key, value] : a.items()) {
            if (!b.contains(key)) return ::testing::AssertionFailure() << where << "." << key << " missing";
            const auto r = same_answer(value, b[key], where + "." + key);
            if (!r) return r;
        }
        return ::testing::AssertionSuccess();
    }
    if (a.is_array()) {
        if (a.size() != b.size()) return ::testing::AssertionFailure() << where << ": " << a.dump() << " vs " << b.dump();
        for (size_t i = 0; i < a.size(); ++i) {
            const auto r = same_answer(a[i], b[i], where + "[" + std::to_string(i) + "]");
            if (!r) return r;
        }
        return ::testing::AssertionSuccess();
    }
    if (a == b) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << where << ": " << a.dump() << " vs " << b.dump();
}

}  // namespace

TEST(PointDecisions, EvalAtSingularPointsGivesOneAnswerInTwentyProcesses) {
    ASSERT_TRUE(address_randomisation_on())
        << "address randomisation is off (randomize_va_space 0 or setarch -R): the runs could not differ";
    const ScratchDir dir;
    SingularModel models(2127);
    constexpr int kModels = 6, kRuns = 20;
    for (int i = 0; i < kModels; ++i) {
        const SingularModel::Case c = models.make(i);
        const std::string spec = dir.write(fmt::format("singular_{}.toml", i), c.spec);
        json first;
        for (int run = 0; run < kRuns; ++run) {
            const RunResult r = run_ctrlgen({"eval", spec, "--at", c.at, "--json"});
            ASSERT_EQ(r.exit_code, 0) << r.err << "\n" << c.spec;
            const json j = json::parse(r.out);
            if (run == 0) {
                first = j;
                // The point is on the singular set: output 1 has no relative
                // degree there and the law has no value (it divides by 0).
                EXPECT_TRUE(j["outputs"][0]["relative_degree"].is_null()) << c.spec << "\n--at " << c.at << "\n" << j["outputs"].dump();
                EXPECT_EQ(j["outputs"][0]["lg_lf"][0], 0.0) << c.at;
                EXPECT_TRUE(j["controllers"]["law"]["u"].is_null()) << c.spec << "\n--at " << c.at << "\n" << j["controllers"].dump();
                continue;
            }
            EXPECT_TRUE(same_answer(first, j)) << "run " << run << " of model " << i << " at " << c.at << "\n" << c.spec;
        }
    }
}
