// Property test on models nobody tuned: a few hundred random control-affine
// models (2 to 7 states, 1 to 3 inputs; polynomial, trigonometric, exp, sqrt
// and abs terms; definitions), fixed seed, through the whole analysis. For
// each, the derivation must agree with an evaluation of the spec's own
// definitions and rates at random points:
//   - L_f^k h is the derivative of L_f^(k-1) h along f (central differences),
//   - L_gj L_f^(r-1) h is the derivative of L_f^(r-1) h along g_j,
//   - below the relative degree, the derivatives along every g_j are zero
//     (the zero test's verdicts),
//   - where the decoupling matrix is regular, the linearizing law gives
//     y^(r) = v.
// The time of each analysis is what bench/random_models.sh measures; here a
// hang would hit the CTest timeout.
#include "support.hpp"

#include "analysis/lie.hpp"
#include "spec/parse.hpp"
#include "symbolic/numeric_form.hpp"

#include <fmt/format.h>

#include <random>

using namespace GiNaC;
using namespace ctrlgen;

namespace {

class RandomModel {
public:
    explicit RandomModel(unsigned seed) : random_(seed) {}

    std::string spec(int index) {
        states_ = uniform_int(2, 7);
        inputs_ = std::min(uniform_int(1, 3), states_);
        std::string s = fmt::format("name = \"random_{}\"\n\n[parameters]\n", index);
        parameters_ = uniform_int(0, 3);
        for (int p = 0; p < parameters_; ++p) s += fmt::format("p{} = {}\n", p + 1, coefficient(0.2, 3));
        s += "\n[definitions]\n";
        definitions_ = uniform_int(0, 2);
        for (int d = 0; d < definitions_; ++d) s += fmt::format("d{} = \"{}\"\n", d + 1, term(false));
        for (int i = 0; i < states_; ++i) {
            std::string rate = drift(i);
            for (int j = 0; j < inputs_; ++j)
                if (chance(i == states_ - 1 || j == i % inputs_ ? 0.8 : 0.3)) rate += fmt::format(" + ({})*u{}", gain(), j + 1);
            s += fmt::format("\n[[state]]\nname = \"x{}\"\nrate = \"{}\"\n", i + 1, rate);
        }
        for (int j = 0; j < inputs_; ++j) s += fmt::format("\n[[input]]\nname = \"u{}\"\n", j + 1);
        for (int j = 0; j < inputs_; ++j) s += fmt::format("\n[[output]]\nname = \"y{}\"\nexpr = \"{}\"\n", j + 1, output(j));
        return s;
    }

private:
    int uniform_int(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(random_); }
    bool chance(double p) { return std::uniform_real_distribution<double>(0, 1)(random_) < p; }
    std::string coefficient(double lo, double hi) {
        const double c = std::uniform_real_distribution<double>(lo, hi)(random_);
        return fmt::format("{:.2f}", chance(0.5) ? -c : c);
    }
    std::string state() { return fmt::format("x{}", uniform_int(1, states_)); }
    std::string symbol_or_parameter() {
        if (parameters_ > 0 && chance(0.3)) return fmt::format("p{}", uniform_int(1, parameters_));
        return state();
    }
    // One term of the structures the issue lists.
    std::string term(bool may_use_definitions) {
        if (may_use_definitions && definitions_ > 0 && chance(0.2)) return fmt::format("d{}", uniform_int(1, definitions_));
        switch (uniform_int(0, 7)) {
        case 0: return fmt::format("{}*{}", coefficient(0.1, 2), state());
        case 1: return fmt::format("{}*{}*{}", coefficient(0.1, 2), state(), symbol_or_parameter());
        case 2: return fmt::format("{}*{}^{}", coefficient(0.1, 2), state(), uniform_int(2, 3));
        case 3: return fmt::format("{}*sin({}*{} + {})", coefficient(0.1, 2), coefficient(0.2, 2), state(), state());
        case 4: return fmt::format("{}*cos({})", coefficient(0.1, 2), state());
        case 5: return fmt::format("{}*exp(-{}^2)", coefficient(0.1, 2), state());
        case 6: return fmt::format("{}*sqrt(1 + {}^2)", coefficient(0.1, 2), state());
        default: return fmt::format("{}*{}*abs({})", coefficient(0.1, 2), state(), state());
        }
    }
    std::string drift(int i) {
        // A chain x_i' = x_(i+1) + ... keeps many models of high relative degree.
        std::string s = i + 1 < states_ && chance(0.7) ? fmt::format("x{}", i + 2) : term(true);
        for (int k = uniform_int(0, 2); k > 0; --k) s += " + " + term(true);
        return s;
    }
    std::string gain() {
        switch (uniform_int(0, 4)) {
        case 0: return coefficient(0.5, 2);
        case 1: return fmt::format("2 + cos({})", state());
        case 2: return fmt::format("1 + {}^2", state());
        case 3: return fmt::format("sin({})", state());
        default: return fmt::format("{} + {}", coefficient(0.5, 2), state());
        }
    }
    std::string output(int j) {
        if (j == 0 || chance(0.7)) return fmt::format("x{}", j + 1);
        return fmt::format("x{} + {}*x{}", j + 1, coefficient(0.1, 1), uniform_int(1, states_));
    }

    std::mt19937 random_;
    int states_ = 0, inputs_ = 0, parameters_ = 0, definitions_ = 0;
};

// The directional derivative of e along the vector field F at a point, by
// central differences of e's numeric form.
double along(const NumericForm& e, const std::vector<double>& field, std::vector<double> point, double step) {
    std::vector<double> plus = point, minus = point;
    for (size_t i = 0; i < field.size(); ++i) {
        plus[i] += step * field[i];
        minus[i] -= step * field[i];
    }
    return (e.evaluate(plus)[0] - e.evaluate(minus)[0]) / (2 * step);
}

}  // namespace

TEST(RandomModels, DerivationAgreesWithTheSpecsOwnEquations) {
    RandomModel generator(20261218);
    std::mt19937 points(7);
    int models = 0, checked_lie = 0, checked_zero = 0, checked_law = 0, with_degree = 0;
    for (int index = 0; index < 300; ++index) {
        const std::string text = generator.spec(index);
        SCOPED_TRACE(text);
        Compiled c;
        try {
            c = compile_model(parse_spec(text, "random.toml"));
        } catch (const std::exception& e) {  // every generated model is control affine: nothing may be refused
            ADD_FAILURE() << e.what() << " in\n" << text;
            continue;
        }
        ++models;
        const Model& m = c.model;
        const lst x = m.state_symbols();
        const size_t n = m.states.size();
        // Every symbol a derivation may contain, parameters at their values.
        std::vector<ex> variables(x.begin(), x.end());
        std::vector<double> parameter_values;
        for (const Parameter& p : m.parameters) variables.push_back(p.symbol), parameter_values.push_back(p.value);
        // The plant as the spec writes it, compiled once.
        std::vector<ex> drift, gains;
        for (unsigned i = 0; i < n; ++i) drift.push_back(m.f(i, 0));
        for (unsigned j = 0; j < m.g.cols(); ++j)
            for (unsigned i = 0; i < n; ++i) gains.push_back(m.g(i, j));
        const NumericForm f(drift, variables), g(gains, variables);
        // The relative degree's defining property: L_g L_f^(r-1) h is not
        // identically zero, so at some of the points it is not 0.
        std::vector<double> largest_gain(c.derivation.outputs.size(), 0.0);
        for (int trial = 0; trial < 3; ++trial) {
            std::vector<double> point;
            for (size_t i = 0; i < n; ++i) point.push_back(std::uniform_real_distribution<double>(-1.2, 1.2)(points));
            point.insert(point.end(), parameter_values.begin(), parameter_values.end());
            std::vector<double> fx = f.evaluate(point), gx = g.evaluate(point);
            fx.resize(variables.size(), 0.0);  // parameters do not move
            const auto column = [&](size_t j) {
                std::vector<double> v(gx.begin() + static_cast<long>(j * n), gx.begin() + static_cast<long>((j + 1) * n));
                v.resize(variables.size(), 0.0);
                return v;
            };
            for (size_t out = 0; out < c.derivation.outputs.size(); ++out) {
                const OutputDegree& o = c.derivation.outputs[out];
                const size_t last = o.relative_degree ? static_cast<size_t>(*o.relative_degree) : o.lie_f.size() - 1;
                for (size_t k = 0; k < last; ++k) {
                    const NumericForm lower({o.lie_f[k]}, variables), higher({o.lie_f[k + 1]}, variables);
                    const double fd = along(lower, fx, point, 1e-5), derived = higher.evaluate(point)[0];
                    if (!std::isfinite(fd) || !std::isfinite(derived)) continue;  // a pole nearby (abs kinks are measure zero)
                    EXPECT_NEAR(derived, fd, 1e-4 * (1 + std::fabs(fd))) << "L_f^" << k + 1 << " h of " << to_text(o.h);
                    ++checked_lie;
                    for (size_t j = 0; j < m.g.cols() && k + 1 < last; ++j) {
                        const double across = along(lower, column(j), point, 1e-5);
                        if (!std::isfinite(across)) continue;
                        EXPECT_NEAR(across, 0.0, 1e-5 * (1 + std::fabs(fd))) << "L_g" << j + 1 << " L_f^" << k << " h below the relative degree";
                        ++checked_zero;
                    }
                }
                if (!o.relative_degree) continue;
                ++with_degree;
                const NumericForm top({o.lie_f[last - 1]}, variables);
                for (size_t j = 0; j < o.lg_lf.size(); ++j) {
                    const double fd = along(top, column(j), point, 1e-5);
                    const double derived = NumericForm({o.lg_lf[j]}, variables).evaluate(point)[0];
                    if (!std::isfinite(fd) || !std::isfinite(derived)) continue;
                    largest_gain[out] = std::max(largest_gain[out], std::fabs(derived));
                    EXPECT_NEAR(derived, fd, 1e-4 * (1 + std::fabs(fd))) << "L_g" << j + 1 << " L_f^" << last - 1 << " h";
                }
            }
            // The linearizing law gives y^(r) = v: A u + b = v at this point.
            const Decoupling& d = c.derivation.decoupling;
            if (!d.defined || d.singular_everywhere || d.A.rows() != d.A.cols()) continue;
            matrix v(d.A.rows(), 1);
            for (unsigned i = 0; i < d.A.rows(); ++i) v(i, 0) = 0.3 * (i + 1) - 0.5;
            const matrix u = linearizing_law(d, v);
            std::vector<ex> check;
            for (unsigned i = 0; i < d.A.rows(); ++i) {
                ex row = d.b(i, 0);
                for (unsigned j = 0; j < d.A.cols(); ++j) row += d.A(i, j) * u(j, 0);
                check.push_back(row);
            }
            const NumericForm closed(check, variables);
            const NumericForm determinant({d.determinant}, variables);
            const double det = determinant.evaluate(point)[0];
            if (!std::isfinite(det) || std::fabs(det) < 1e-3) continue;  // near the singular set
            const std::vector<double> got = closed.evaluate(point);
            for (unsigned i = 0; i < got.size(); ++i)
                if (std::isfinite(got[i])) EXPECT_NEAR(got[i], 0.3 * (i + 1) - 0.5, 1e-7) << "y" << i + 1 << "^(r) = v";
            ++checked_law;
        }
        for (size_t out = 0; out < largest_gain.size(); ++out)
            if (c.derivation.outputs[out].relative_degree)
                EXPECT_GT(largest_gain[out], 1e-9) << "L_g L_f^(r-1) h of " << to_text(c.derivation.outputs[out].h)
                                                   << " vanishes at every point: the relative degree is too low";
    }
    EXPECT_EQ(models, 300);
    // The property must have had something to check.
    EXPECT_GT(checked_lie, 1000);
    EXPECT_GT(checked_zero, 300);
    EXPECT_GT(checked_law, 100);
    EXPECT_GT(with_degree, 300);
    std::printf("%d models: %d Lie derivatives, %d zeros below the relative degree, %d laws checked\n", models,
                checked_lie, checked_zero, checked_law);
}
