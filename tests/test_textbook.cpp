// The textbook corpus (tests/textbook/*.toml): plants from the standard books
// and benchmark papers, each spec's header citing its source and the
// published answers, which the table below repeats as data and asserts:
//
//   - the relative degrees and the singular set the analysis derives;
//   - that the operating point of the table is an equilibrium of the spec
//     and zeroes its outputs, and that the table's zero-dynamics eigenvalues
//     are those of the plant linearised there (the transmission zeros:
//     eigenvalues of the linearised i/o-linearized loop other than the
//     placed poles), so a wrong expected answer is caught here and not
//     blamed on the analysis;
//   - the zero-dynamics verdict and its eigenvalues at the operating point
//     (through zero_dynamics_found(), the one place that reads NormalForm);
//   - the flat outputs the books give, found by the flatness analysis;
//   - every law that should be generated, run in closed loop against the
//     spec's own rate (RK4), evaluated by GiNaC continuously and sampled and
//     held, from a state near the operating point: it converges to the set
//     point (or follows the reference) and stays in its regular mode;
//   - at the operating point, a regulating law asks for its inputs;
//   - (TextbookGuard) the refusals of `ctrlgen generate`: exit 1 at the
//     controller's FILE:LINE with the reason; (TextbookWarning) the marginal
//     ones generated with a warning; the others generated silently;
//   - one output per spec in 5 runs of `ctrlgen generate`.
// Which of these fail today, and why, is in tests/textbook/README.md.
#include "analysis/analyses.hpp"
#include "lower/interpreter.hpp"
#include "lower/lower.hpp"
#include "run_ctrlgen.hpp"
#include "spec/parse.hpp"
#include "support.hpp"
#include "symbolic/numeric_form.hpp"

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <filesystem>
#include <functional>
#include <map>
#include <random>
#include <regex>
#include <string>
#include <vector>

using namespace ctrlgen;
using GiNaC::ex;
using GiNaC::lst;

namespace {

std::string textbook(const std::string& file) { return std::string(CTRLGEN_SOURCE_DIR) + "/tests/textbook/" + file; }

// The zero-dynamics verdicts of issue 21: none (the relative degrees sum to
// n), exponentially stable (minimum phase), unstable (non-minimum phase, a
// zero eigenvalue with a Jordan block included), marginal (simple
// eigenvalues on the imaginary axis), undecided; `singular` for a plant whose
// operating point lies on the singular set (no verdict is asserted).
enum class Verdict { none, stable, unstable, marginal, undecided, singular };

const char* name_of(Verdict v) {
    switch (v) {
        case Verdict::none: return "none";
        case Verdict::stable: return "stable";
        case Verdict::unstable: return "unstable";
        case Verdict::marginal: return "marginal";
        case Verdict::undecided: return "undecided";
        case Verdict::singular: return "singular";
    }
    return "?";
}

using Complex = std::complex<double>;

struct Plant {
    const char* spec;                        // file in tests/textbook
    const char* source;                      // the book or paper (the spec's header has the section)
    std::vector<std::string> outputs;        // the controller's outputs (its `outputs` key); empty: all the spec's
    std::vector<int> relative_degrees;       // of those outputs, in order
    std::vector<std::string> singular_set;   // factors whose zero sets make up the singular set
    Verdict verdict;
    std::vector<Complex> eigenvalues;        // of the zero dynamics at the operating point
    std::map<std::string, double> point;     // the operating point: states and inputs (0 where not named)
    std::string flat_output;                 // one the book gives, single-input plants ("" for none asserted)
};

// The published answers. The numbers with many digits are computed in each
// spec's header from its own equations and parameters.
const std::vector<Plant>& plants() {
    static const std::vector<Plant> table = {
        {"khalil_normal_form.toml", "Khalil 13.2", {}, {2}, {}, Verdict::stable, {-1.0}, {}, ""},
        {"van_der_pol.toml", "Khalil 1.2.4, 13.2", {}, {2}, {}, Verdict::none, {}, {}, "x1"},
        {"van_der_pol_singular.toml", "Khalil 13.2", {}, {1}, {"x2"}, Verdict::singular, {}, {}, ""},
        {"isidori_normal_form.toml", "Isidori 4.1", {}, {2}, {}, Verdict::stable, {-1.0}, {}, ""},
        {"boost_current.toml", "Ortega et al. 1998", {"y_i"}, {1}, {"v"}, Verdict::stable, {-2.0 / (30.0 * 1e-4)},
         {{"i", 2.0}, {"v", 30.0}, {"u", 0.5}}, ""},
        {"boost_voltage.toml", "Ortega et al. 1998", {}, {1}, {"i"}, Verdict::unstable, {30.0 * 225.0 / (0.01 * 900.0)},
         {{"i", 2.0}, {"v", 30.0}, {"u", 0.5}}, ""},
        {"boost_energy.toml", "Sira-Ramirez 2006", {}, {2}, {"v", "i + E*R*C/(2*L)"}, Verdict::none, {},
         {{"i", 2.0}, {"v", 30.0}, {"u", 0.5}}, "L*i^2/2 + C*v^2/2"},
        {"buck.toml", "Sira-Ramirez 2006", {}, {2}, {}, Verdict::none, {}, {{"i", 1.2}, {"v", 12.0}, {"u", 0.5}}, "v"},
        {"van_de_vusse.toml", "Doyle et al. 1995", {}, {1}, {"CB"}, Verdict::stable, {-1.756820922315768},
         {{"CA", 5.536218600054317}, {"CB", 1.2}, {"u", 2.177929583371054}}, ""},
        {"van_de_vusse_nmp.toml", "Doyle et al. 1995", {}, {1}, {"CB"}, Verdict::unstable, {2.8177104930208077},
         {{"CA", 2.9998940882601395}, {"CB", 1.117}, {"u", 0.5713921876008202}}, ""},
        {"chemostat.toml", "Bastin & Dochain 1990", {}, {1}, {"X"}, Verdict::stable, {-1.0 / 3.0},
         {{"X", 4.0}, {"S", 2.0}, {"D", 1.0 / 3.0}}, ""},
        {"spacecraft_mrp.toml", "Schaub & Junkins 2003", {}, {2, 2, 2}, {}, Verdict::none, {}, {}, ""},
        {"rigid_body_two_torques.toml", "Byrnes & Isidori 1991", {}, {1, 2}, {"w1"}, Verdict::singular, {}, {}, ""},
        {"duffing.toml", "Khalil 1.2.3", {}, {2}, {}, Verdict::none, {}, {}, "x1"},
        {"moore_greitzer.toml", "Krstic et al. 1995", {}, {2}, {}, Verdict::none, {}, {}, "Phi"},
        {"ship_heading.toml", "Fossen 2011, ch. 7", {}, {2}, {}, Verdict::none, {}, {{"psi", 0.5}}, "psi"},
        {"lorenz.toml", "Lorenz 1963", {}, {2}, {}, Verdict::stable, {-8.0 / 3.0}, {}, ""},
        {"lorenz_singular.toml", "Lorenz 1963", {}, {2}, {"x1"}, Verdict::singular, {}, {}, "x3 - x1^2/(2*sigma)"},
        {"tunnel_diode.toml", "Khalil 1.2.2, Ex. 2.1", {}, {2}, {}, Verdict::none, {},
         {{"x1", 0.285}, {"x2", 0.6110966504688746}, {"u", 1.2016449757033119}}, "x1"},
        {"tunnel_diode_current.toml", "Khalil 1.2.2, Ex. 2.1", {}, {1}, {}, Verdict::stable, {-3.5983934915973004},
         {{"x1", 0.063}, {"x2", 0.76087131632347}, {"u", 1.204306974485205}}, ""},
        {"tunnel_diode_current_q2.toml", "Khalil 1.2.2, Ex. 2.1", {}, {1}, {}, Verdict::unstable, {1.8207233266874996},
         {{"x1", 0.285}, {"x2", 0.6110966504688746}, {"u", 1.2016449757033119}}, ""},
        {"two_mass_benchmark.toml", "Wie & Bernstein 1992", {}, {4}, {}, Verdict::none, {}, {}, "x2"},
        {"slotine_li_internal.toml", "Slotine & Li 6.1.3", {}, {1}, {}, Verdict::marginal, {0.0}, {}, ""},
        {"tora.toml", "Bupp et al. 1998", {}, {2}, {"cos(x3)"}, Verdict::unstable, {0.0, 0.0}, {}, ""},
        {"tora_rotor.toml", "Bupp et al. 1998", {}, {2}, {}, Verdict::marginal, {{0.0, 1.0}, {0.0, -1.0}}, {}, ""},
        {"tora_flat.toml", "Jankovic et al. 1996", {}, {4}, {"cos(x3)"}, Verdict::none, {}, {}, "x1 + eps*sin(x3)"},
        {"acrobot.toml", "Spong 1995", {}, {2}, {}, Verdict::unstable, {2.7114272919423588, -2.7114272919423588},
         {{"q1", 3.14159265358979323846 / 2}}, ""},
        // At rest the arm holds gravity: tau1 = (m1 l1 + m2 d) g cos(theta), f2 = m2 g sin(theta).
        {"polar_arm.toml", "Craig 2005, ch. 6", {}, {2, 2}, {}, Verdict::none, {},
         {{"theta", 0.3}, {"d", 0.5}, {"tau1", 1.1 * 9.81 * std::cos(0.3)}, {"f2", 9.81 * std::sin(0.3)}}, ""},
    };
    return table;
}

// gtest prints a parameter by this (the spec's name, not its bytes).
void PrintTo(const Plant& p, std::ostream* os) { *os << p.spec; }

const Plant& plant(const std::string& spec) {
    for (const Plant& p : plants())
        if (spec == p.spec) return p;
    throw std::logic_error("no plant " + spec + " in the table");
}

const Model& model_of(const std::string& spec) {
    static std::map<std::string, Model> cache;
    auto it = cache.find(spec);
    if (it == cache.end()) it = cache.emplace(spec, parse_spec_file(textbook(spec))).first;
    return it->second;
}

// The analyses of the spec's model, without synthesis: a spec whose law the
// guard refuses still has its plant analysed.
Analyses& analyses_of(const std::string& spec) {
    static std::map<std::string, std::unique_ptr<Analyses>> cache;
    auto& slot = cache[spec];
    if (!slot) slot = std::make_unique<Analyses>(model_of(spec));
    return *slot;
}

// The controller's outputs as indices into model.outputs (empty: all).
std::vector<size_t> output_indices(const Model& m, const Plant& p) {
    std::vector<size_t> indices;
    for (const std::string& name : p.outputs)
        for (size_t i = 0; i < m.outputs.size(); ++i)
            if (m.outputs[i].name == name) indices.push_back(i);
    if (indices.size() != p.outputs.size()) throw std::logic_error(std::string(p.spec) + ": an unknown output in the table");
    return indices;
}

const Derivation& derivation_of(const Plant& p) { return analyses_of(p.spec).derivation(output_indices(model_of(p.spec), p)); }

// Parameters, and the operating point's states and inputs (0 where the table
// names none), disturbances 0.
lst operating_point(const Model& m, const Plant& p) {
    lst at = m.parameter_values();
    auto value = [&](const std::string& name) {
        const auto it = p.point.find(name);
        return it == p.point.end() ? 0.0 : it->second;
    };
    for (const State& s : m.states) at.append(s.symbol == value(s.name));
    for (const Variable& u : m.inputs) at.append(u.symbol == value(u.name));
    for (const Variable& d : m.disturbances) at.append(d.symbol == 0);
    return at;
}

double value_or_nan(const ex& e, const lst& at) {
    try {
        return value_at(e, at);
    } catch (const std::exception&) {
        return std::nan("");
    }
}

ex expression(const Model& m, const std::string& text) {
    return parse_expression(m, text, Location{m.file, 0}, "the test's expected expression");
}

// ---- the zero-dynamics adapter -------------------------------------------

struct ZeroDynamicsFound {
    Verdict verdict = Verdict::undecided;
    std::vector<Complex> eigenvalues;
    std::string text;  // what the analysis says
};

ZeroDynamicsFound zero_dynamics_found(const Model&, const Derivation& d) {
    ZeroDynamicsFound found;
    const ZeroDynamicsVerdict& v = d.zero_dynamics;
    found.text = v.verdict;
    found.eigenvalues = v.eigenvalues;
    switch (v.kind) {
        case ZeroDynamicsKind::none: found.verdict = Verdict::none; break;
        case ZeroDynamicsKind::stable: found.verdict = Verdict::stable; break;
        case ZeroDynamicsKind::unstable: found.verdict = Verdict::unstable; break;
        case ZeroDynamicsKind::marginal: found.verdict = Verdict::marginal; break;
        case ZeroDynamicsKind::undecided: found.verdict = v.on_singular_set() ? Verdict::singular : Verdict::undecided; break;
    }
    return found;
}

// Every expected eigenvalue matched by a distinct found one (and as many).
::testing::AssertionResult same_eigenvalues(std::vector<Complex> found, const std::vector<Complex>& expected,
                                            double tolerance) {
    auto text = [](const std::vector<Complex>& v) {
        std::string s;
        for (const Complex& c : v) s += "(" + std::to_string(c.real()) + ", " + std::to_string(c.imag()) + ") ";
        return s;
    };
    const std::string all = "found " + text(found) + "expected " + text(expected);
    if (found.size() != expected.size()) return ::testing::AssertionFailure() << all;
    for (const Complex& e : expected) {
        auto best = std::min_element(found.begin(), found.end(),
                                     [&](const Complex& a, const Complex& b) { return std::abs(a - e) < std::abs(b - e); });
        if (std::abs(*best - e) > tolerance * std::max(1.0, std::abs(e))) return ::testing::AssertionFailure() << all;
        found.erase(best);
    }
    return ::testing::AssertionSuccess();
}

// ---- relative degrees and singular sets -----------------------------------

// Random states around the operating point (each state within max(1, |x_op|)
// of it); where an expression is undefined there, same_zero_set skips it.
std::vector<lst> sample_points(const Model& m, const Plant& p, int count) {
    std::mt19937 rng(2112);
    std::uniform_real_distribution<double> unit(-1, 1);
    std::vector<lst> points;
    const lst at = operating_point(m, p);
    while (static_cast<int>(points.size()) < count) {
        lst q = m.parameter_values();
        for (const State& s : m.states) {
            const double centre = value_at(s.symbol, at);
            q.append(s.symbol == centre + std::max(1.0, std::abs(centre)) * unit(rng));
        }
        points.push_back(q);
    }
    return points;
}

// The derived factor has the expected factor's zero set: their ratio keeps one
// sign and stays within a bounded range at random points (a unit, such as
// -eps/(1 - eps^2 cos^2 x3) for the TORA's cos(x3)).
bool same_zero_set(const ex& derived, const ex& expected, const std::vector<lst>& points) {
    double low = INFINITY, high = 0;
    int sign = 0, used = 0;
    for (const lst& q : points) {
        const double d = value_or_nan(derived, q), e = value_or_nan(expected, q);
        if (!std::isfinite(d) || !std::isfinite(e) || std::abs(e) < 1e-9) continue;
        const double r = d / e;
        const int s = r > 0 ? 1 : r < 0 ? -1 : 0;
        if (s == 0 || (sign != 0 && s != sign)) return false;
        sign = s;
        low = std::min(low, std::abs(r));
        high = std::max(high, std::abs(r));
        ++used;
    }
    return used > 10 && high <= 1e6 * low;
}

}  // namespace

TEST(Textbook, TheCorpusHasItsPlants) {
    // Issue 21: at least 15 plants whose laws should be generated, 5 that
    // must be refused. (Counted from the table, so that it stays true.)
    int generated = 0, refused = 0;
    for (const Plant& p : plants()) {
        if (p.verdict == Verdict::none || p.verdict == Verdict::stable) ++generated;
        if (p.verdict == Verdict::unstable || p.verdict == Verdict::singular) ++refused;
    }
    EXPECT_GE(generated, 15);
    EXPECT_GE(refused, 5);
}

TEST(Textbook, EverySpecOfTheFolderIsInTheTable) {
    std::vector<std::string> missing;
    for (const auto& entry : std::filesystem::directory_iterator(textbook("")))
        if (entry.path().extension() == ".toml") {
            bool listed = false;
            for (const Plant& p : plants()) listed = listed || entry.path().filename() == p.spec;
            if (!listed) missing.push_back(entry.path().filename().string());
        }
    EXPECT_TRUE(missing.empty()) << ::testing::PrintToString(missing);
}

// One test per plant (ctest lists them by the spec's name).
class TextbookPlant : public ::testing::TestWithParam<Plant> {};

std::string test_name(const std::string& spec) {
    std::string name = spec.substr(0, spec.find('.'));
    for (char& c : name)
        if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
    return name;
}

INSTANTIATE_TEST_SUITE_P(Corpus, TextbookPlant, ::testing::ValuesIn(plants()),
                         [](const ::testing::TestParamInfo<Plant>& info) { return test_name(info.param.spec); });

TEST_P(TextbookPlant, OperatingPointIsAnEquilibriumWithTheOutputsAtZero) {
    // Checks the table against the spec: the rate vanishes at the operating
    // point, and so does every output (the set point) but the tracked ones.
    const Plant& p = GetParam();
    const Model& m = model_of(p.spec);
    const lst at = operating_point(m, p);
    for (const State& s : m.states) EXPECT_NEAR(value_at(s.rate, at), 0.0, 1e-9) << "rate of " << s.name;
    if (std::string(p.spec) == "boost_energy.toml" || std::string(p.spec) == "polar_arm.toml") return;  // tracked
    for (const Output& y : m.outputs) EXPECT_NEAR(value_at(y.expr, at), 0.0, 1e-9) << "output " << y.name;
}

TEST_P(TextbookPlant, RelativeDegreesAndSingularSet) {
    const Plant& p = GetParam();
    SCOPED_TRACE(std::string(p.spec) + " (" + p.source + ")");
    const Model& m = model_of(p.spec);
    const Derivation& d = derivation_of(p);
    ASSERT_EQ(d.outputs.size(), p.relative_degrees.size());
    for (size_t i = 0; i < d.outputs.size(); ++i) {
        ASSERT_TRUE(d.outputs[i].relative_degree.has_value()) << d.outputs[i].diagnostic;
        EXPECT_EQ(*d.outputs[i].relative_degree, p.relative_degrees[i]) << "output " << d.output_names[i];
    }
    std::vector<std::string> derived;
    for (const SingularFactor& f : d.decoupling.singular_set) derived.push_back(f.description);
    const std::vector<lst> points = sample_points(m, p, 200);
    std::vector<bool> matched(d.decoupling.singular_set.size(), false);
    for (const std::string& text : p.singular_set) {
        const ex expected = expression(m, text);
        bool found = false;
        for (size_t j = 0; j < matched.size() && !found; ++j)
            if (!matched[j] && same_zero_set(d.decoupling.singular_set[j].factor, expected, points)) found = matched[j] = true;
        EXPECT_TRUE(found) << "the singular set has no factor " << text << " = 0";
    }
    EXPECT_EQ(derived.size(), p.singular_set.size()) << "derived: " << ::testing::PrintToString(derived);
    // A refusal for a singular operating point: some factor vanishes there.
    if (p.verdict == Verdict::singular) {
        bool on = false;
        for (const SingularFactor& f : d.decoupling.singular_set) on = on || value_or_nan(f.factor, operating_point(m, p)) == 0;
        EXPECT_TRUE(on) << "the operating point is not on the derived singular set";
    }
}

namespace {

// The plant linearised at the operating point: dx/dt = A x + B u, y = C x.
struct Linearization {
    Eigen::MatrixXd A, B, C;
};

Linearization linearised(const Model& m, const std::vector<size_t>& outputs, const lst& at) {
    const Eigen::Index n = static_cast<Eigen::Index>(m.states.size());
    std::vector<size_t> rows = outputs;
    if (rows.empty())
        for (size_t i = 0; i < m.outputs.size(); ++i) rows.push_back(i);
    Linearization l{Eigen::MatrixXd(n, n), Eigen::MatrixXd(n, static_cast<Eigen::Index>(m.inputs.size())),
                    Eigen::MatrixXd(static_cast<Eigen::Index>(rows.size()), n)};
    auto d = [&](const ex& e, const Variable& v) { return value_at(derivative(e, v.symbol), at); };
    for (Eigen::Index i = 0; i < n; ++i) {
        const ex& rate = m.states[static_cast<size_t>(i)].rate;
        for (Eigen::Index j = 0; j < n; ++j) l.A(i, j) = d(rate, m.states[static_cast<size_t>(j)]);
        for (Eigen::Index j = 0; j < l.B.cols(); ++j) l.B(i, j) = d(rate, m.inputs[static_cast<size_t>(j)]);
    }
    for (Eigen::Index i = 0; i < l.C.rows(); ++i)
        for (Eigen::Index j = 0; j < n; ++j) l.C(i, j) = d(m.outputs[rows[static_cast<size_t>(i)]].expr, m.states[static_cast<size_t>(j)]);
    return l;
}

// The transmission zeros of the linearised plant with the given relative
// degrees: the eigenvalues of its i/o-linearized loop, with poles placed at
// `placed` for every output, other than the placed ones. These are the
// eigenvalues of the zero dynamics linearised at the operating point.
std::vector<Complex> transmission_zeros(const Linearization& l, const std::vector<int>& degrees, double placed) {
    const Eigen::Index m = l.C.rows(), n = l.A.rows();
    Eigen::MatrixXd D(m, l.B.cols()), K = Eigen::MatrixXd::Zero(m, n);
    std::vector<Complex> poles;
    for (Eigen::Index i = 0; i < m; ++i) {
        const int r = degrees[static_cast<size_t>(i)];
        // (s - p_1) ... (s - p_r), p_k = placed (1 + k/8): coefficients c[0..r].
        std::vector<double> c = {1.0};
        for (int k = 0; k < r; ++k) {
            const double p = placed * (1 + k / 8.0);
            poles.push_back(p);
            std::vector<double> next(c.size() + 1, 0.0);
            for (size_t j = 0; j < c.size(); ++j) next[j + 1] += c[j], next[j] -= p * c[j];
            c = next;
        }
        Eigen::RowVectorXd row = l.C.row(i);  // C_i A^k
        for (int k = 0; k < r; ++k) {
            K.row(i) += c[static_cast<size_t>(k)] * row;
            if (k == r - 1) D.row(i) = row * l.B;
            row = row * l.A;
        }
        K.row(i) += row;  // C_i A^r
    }
    const Eigen::MatrixXd closed = l.A - l.B * D.inverse() * K;
    Eigen::EigenSolver<Eigen::MatrixXd> solver(closed);
    std::vector<Complex> all;
    for (Eigen::Index i = 0; i < n; ++i) all.push_back(solver.eigenvalues()(i));
    for (const Complex& p : poles) {
        auto best = std::min_element(all.begin(), all.end(),
                                     [&](const Complex& a, const Complex& b) { return std::abs(a - p) < std::abs(b - p); });
        all.erase(best);
    }
    return all;
}

double largest_magnitude(const std::vector<Complex>& v) {
    double m = 1;
    for (const Complex& c : v) m = std::max(m, std::abs(c));
    return m;
}

}  // namespace

TEST_P(TextbookPlant, ExpectedZeroDynamicsAreThoseOfTheLinearisedPlant) {
    // The table's eigenvalues, computed by hand from the spec's equations,
    // against the transmission zeros of the spec linearised at the table's
    // operating point (symbolic derivatives, numeric eigenvalues).
    const Plant& p = GetParam();
    if (p.verdict == Verdict::singular) GTEST_SKIP() << "no relative degree at the operating point";
    const Model& m = model_of(p.spec);
    const Linearization l = linearised(m, output_indices(m, p), operating_point(m, p));
    const double placed = -10 * largest_magnitude(p.eigenvalues);
    EXPECT_TRUE(same_eigenvalues(transmission_zeros(l, p.relative_degrees, placed), p.eigenvalues, 1e-6));
}

TEST_P(TextbookPlant, ZeroDynamicsVerdictAtTheOperatingPoint) {
    // Today's analysis linearises at eta = 0, not at the zero dynamics'
    // equilibrium: the plants whose operating point is elsewhere fail here.
    const Plant& p = GetParam();
    if (p.verdict == Verdict::singular) GTEST_SKIP() << "the operating point is singular: refused, no verdict";
    SCOPED_TRACE(std::string(p.spec) + " (" + p.source + ")");
    const Model& m = model_of(p.spec);
    const ZeroDynamicsFound found = zero_dynamics_found(m, derivation_of(p));
    EXPECT_EQ(name_of(found.verdict), std::string(name_of(p.verdict))) << found.text;
    if (p.verdict != Verdict::none) EXPECT_TRUE(same_eigenvalues(found.eigenvalues, p.eigenvalues, 1e-4)) << found.text;
}

TEST_P(TextbookPlant, FlatOutputTheBookGives) {
    // The flatness analysis finds a flat output whose differential is a
    // multiple of the book's (d y_found ^ d y_book = 0): the same output up to
    // a function of it (a constant factor, an offset such as -Vd).
    const Plant& p = GetParam();
    if (p.flat_output.empty()) GTEST_SKIP() << "no flat output asserted";
    SCOPED_TRACE(std::string(p.spec) + ": flat output " + p.flat_output);
    const Model& m = model_of(p.spec);
    const FlatnessAnalysis& flat = analyses_of(p.spec).flatness();
    const ex book = expression(m, p.flat_output);
    bool found = false;
    std::vector<std::string> offered;
    for (const FlatOutputCandidate& c : flat.candidates) {
        if (!c.valid || c.outputs.size() != 1) continue;
        offered.push_back(to_text(c.outputs[0]));
        bool parallel = true;
        for (const State& a : m.states)
            for (const State& b : m.states)
                parallel = parallel && vanishes(derivative(c.outputs[0], a.symbol) * derivative(book, b.symbol) -
                                                derivative(c.outputs[0], b.symbol) * derivative(book, a.symbol));
        found = found || parallel;
    }
    EXPECT_TRUE(found) << "offered: " << ::testing::PrintToString(offered) << "; " << flat.diagnostic;
}

namespace {

// ---- closed loops ----------------------------------------------------------

// y_d(t) and its derivatives 0..order, per reference of a tracking law.
using Trajectory = std::function<std::vector<std::vector<double>>(double t)>;

// offset + amplitude sin(omega t) and its derivatives up to `order`.
std::vector<double> sinusoid(double offset, double amplitude, double omega, int order, double t) {
    std::vector<double> d;
    for (int k = 0; k <= order; ++k) d.push_back((k == 0 ? offset : 0.0) + amplitude * std::pow(omega, k) * std::sin(omega * t + k * M_PI / 2));
    return d;
}

struct ClosedLoopRun {
    const char* spec;
    const char* controller;
    std::map<std::string, double> start;  // the initial state's offset from the operating point
    double duration, step, period;        // [s or the spec's time unit]: RK4 step; sample-and-hold period
    double continuous_error, sampled_error;  // bounds on the final error (scaled, below)
    Trajectory reference;                 // empty: regulation (tracking laws get y_d = their set point)
};

void PrintTo(const ClosedLoopRun& r, std::ostream* os) { *os << r.spec << " " << r.controller; }

const std::vector<ClosedLoopRun>& runs() {
    static const std::vector<ClosedLoopRun> table = {
        {"khalil_normal_form.toml", "io", {{"x1", 0.3}, {"x2", 0.2}, {"x3", -0.1}}, 20, 0.01, 0.05, 1e-6, 1e-4, {}},
        {"van_der_pol.toml", "io", {{"x1", 0.5}, {"x2", -0.5}}, 10, 0.01, 0.05, 1e-6, 1e-4, {}},
        {"van_der_pol.toml", "flat", {{"x1", 0.5}, {"x2", -0.5}}, 10, 0.01, 0.05, 1e-6, 1e-4, {}},
        {"isidori_normal_form.toml", "io", {{"x1", 0.2}, {"x2", -0.2}, {"x3", 0.3}}, 20, 0.01, 0.05, 1e-6, 1e-4, {}},
        {"boost_current.toml", "current", {{"i", 0.2}, {"v", -2.0}}, 0.03, 1e-5, 5e-5, 1e-6, 1e-4, {}},
        {"boost_energy.toml", "flat", {{"i", 0.2}, {"v", -2.0}}, 0.03, 1e-5, 5e-5, 1e-6, 1e-4,
         [](double) { return std::vector<std::vector<double>>{{0.065, 0, 0}}; }},
        {"buck.toml", "io", {{"i", 0.3}, {"v", -1.0}}, 0.01, 5e-6, 2e-5, 1e-6, 1e-4, {}},
        {"buck.toml", "flat", {{"i", 0.3}, {"v", -1.0}}, 0.01, 5e-6, 2e-5, 1e-6, 1e-4, {}},
        {"van_de_vusse.toml", "io", {{"CA", -0.3}, {"CB", 0.05}}, 15, 0.01, 0.05, 1e-6, 1e-4, {}},
        {"chemostat.toml", "io", {{"X", 0.4}, {"S", -0.2}}, 60, 0.02, 0.1, 1e-6, 1e-4, {}},
        {"spacecraft_mrp.toml", "io", {{"s1", 0.2}, {"s2", -0.1}, {"s3", 0.15}, {"w1", 0.05}, {"w3", -0.05}}, 20, 0.01, 0.05,
         1e-6, 1e-4, {}},
        {"duffing.toml", "track", {{"x1", 0.3}}, 8, 0.005, 0.02, 1e-6, 3e-3,
         [](double t) { return std::vector<std::vector<double>>{sinusoid(0, 0.5, 2, 2, t)}; }},
        {"moore_greitzer.toml", "flat", {{"Phi", 0.4}, {"Psi", -0.3}}, 10, 0.01, 0.05, 1e-6, 1e-4, {}},
        {"ship_heading.toml", "io", {{"psi", -0.2}, {"r", 0.01}}, 300, 0.1, 0.5, 1e-6, 1e-4, {}},
        {"lorenz.toml", "io", {{"x1", 1.0}, {"x2", -1.0}, {"x3", 2.0}}, 10, 0.002, 0.01, 1e-6, 1e-4, {}},
        {"tunnel_diode.toml", "io", {{"x1", 0.05}, {"x2", -0.05}}, 25, 0.01, 0.05, 1e-6, 1e-4, {}},
        {"tunnel_diode_current.toml", "io", {{"x1", 0.02}, {"x2", 0.03}}, 25, 0.01, 0.05, 1e-6, 1e-4, {}},
        {"two_mass_benchmark.toml", "flat", {{"x1", 0.2}, {"x2", 0.5}}, 20, 0.01, 0.05, 1e-6, 1e-4, {}},
        // y + y'' = eps sin(x3) must stay within +-eps: the cart may start only
        // a little off (from x1 = 0.3 the rotor is driven through cos(x3) = 0).
        {"tora_flat.toml", "flat", {{"x1", 0.02}, {"x3", 0.05}}, 25, 0.01, 0.05, 1e-6, 1e-4, {}},
        {"polar_arm.toml", "computed_torque", {{"theta", 0.1}, {"d", -0.05}}, 6, 0.002, 0.01, 1e-6, 1e-3,
         [](double t) {
             return std::vector<std::vector<double>>{sinusoid(0.3, 0.1, 1, 2, t), sinusoid(0.5, 0.05, 2, 2, t)};
         }},
    };
    return table;
}

// The plant's rate as the generated model.hpp computes it: the lowered
// model's rate() (lower_model()) run by the interpreter, with Params at the
// spec's values and no disturbance.
class PlantRate {
public:
    explicit PlantRate(const Model& m)
        : module_(lower::lower_model(m)), program_(module_), rate_(program_.function("rate")),
          params_(program_.defaults("Params")), no_disturbance_(program_.zero(rate_.arguments.at(3).type)) {}
    PlantRate(const PlantRate&) = delete;  // program_ refers to module_
    std::vector<double> operator()(const std::vector<double>& x, const std::vector<double>& u) const {
        using V = lower::Value<double>;
        return program_.run(rate_, {{"p", params_}, {"x", V::vector(x)}, {"u", V::vector(u)}, {"d", no_disturbance_}})
            .result.numbers;
    }

private:
    const lower::Module module_;
    const lower::Interpreter<double> program_;
    const lower::Function& rate_;
    const lower::Value<double> params_, no_disturbance_;
};

// The law as GiNaC evaluates it (evaluate(law, point)), at a state and a time.
struct LawAt {
    std::vector<double> u;
    bool regular = true;  // its regular mode (not a band), no input clamped, finite
};

LawAt law_at(const Model& m, const Law& law, const ClosedLoopRun& run, const std::vector<double>& x, double t) {
    lst point = m.parameter_values();
    for (const LawParameter& q : law.parameters) point.append(q.symbol == q.value);
    for (const Variable& v : law.measurements) point.append(v.symbol == x[static_cast<size_t>(m.state_index(v.symbol))]);
    if (!law.references.empty()) {
        const std::vector<std::vector<double>> r = run.reference(t);
        for (size_t i = 0; i < law.references.size(); ++i)
            for (size_t k = 0; k < law.references[i].derivatives.size(); ++k)
                point.append(law.references[i].derivatives[k] == r.at(i).at(k));
    }
    const LawValue v = evaluate(law, point);
    const std::string mode = law.modes[v.mode].name;
    LawAt out{v.outputs, (mode == "regular" || mode == "a1" || mode == "a2") && !v.saturated};
    for (double u : out.u) out.regular = out.regular && std::isfinite(u);
    return out;
}

std::vector<double> rk4(const std::function<std::vector<double>(const std::vector<double>&, double)>& f,
                        const std::vector<double>& x, double t, double h) {
    auto plus = [](std::vector<double> a, const std::vector<double>& b, double s) {
        for (size_t i = 0; i < a.size(); ++i) a[i] += s * b[i];
        return a;
    };
    const auto k1 = f(x, t), k2 = f(plus(x, k1, h / 2), t + h / 2), k3 = f(plus(x, k2, h / 2), t + h / 2),
               k4 = f(plus(x, k3, h), t + h);
    std::vector<double> next = x;
    for (size_t i = 0; i < x.size(); ++i) next[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    return next;
}

struct Outcome {
    double error = INFINITY;  // at the end: the largest of |x - x_op| / max(1, |x_op|), or of the outputs' errors when tracking
    bool regular = true;      // every evaluation in the regular mode
    bool finite = true;
};

// The closed loop from the operating point plus run.start: the law evaluated
// at every RK4 stage (period 0), or sampled every `period` and held.
Outcome closed_loop(const Model& m, const Law& law, const ClosedLoopRun& run, const std::vector<double>& x_op, double period) {
    const PlantRate rate(m);
    std::vector<double> x = x_op;
    for (size_t i = 0; i < m.states.size(); ++i) {
        const auto it = run.start.find(m.states[i].name);
        if (it != run.start.end()) x[i] += it->second;
    }
    Outcome out;
    const long steps = std::lround(run.duration / run.step), per_sample = period > 0 ? std::lround(period / run.step) : 1;
    std::vector<double> held;
    for (long k = 0; k < steps && out.finite; ++k) {
        const double t = static_cast<double>(k) * run.step;
        if (period > 0 && k % per_sample == 0) {
            const LawAt u = law_at(m, law, run, x, t);
            out.regular = out.regular && u.regular;
            held = u.u;
        }
        x = rk4([&](const std::vector<double>& s, double tau) {
                    if (period > 0) return rate(s, held);
                    const LawAt u = law_at(m, law, run, s, tau);
                    out.regular = out.regular && u.regular;
                    return rate(s, u.u);
                }, x, t, run.step);
        for (double v : x) out.finite = out.finite && std::isfinite(v);
    }
    if (!out.finite) return out;
    out.error = 0;
    if (run.reference) {
        const auto r = run.reference(run.duration);
        lst at = m.parameter_values();
        for (size_t i = 0; i < m.states.size(); ++i) at.append(m.states[i].symbol == x[i]);
        for (size_t i = 0; i < m.outputs.size(); ++i)
            out.error = std::max(out.error, std::abs(value_at(m.outputs[i].expr, at) - r.at(i).at(0)) / std::max(1.0, std::abs(r[i][0])));
    } else {
        for (size_t i = 0; i < x.size(); ++i) out.error = std::max(out.error, std::abs(x[i] - x_op[i]) / std::max(1.0, std::abs(x_op[i])));
    }
    return out;
}

}  // namespace

class TextbookClosedLoop : public ::testing::TestWithParam<ClosedLoopRun> {};

INSTANTIATE_TEST_SUITE_P(Corpus, TextbookClosedLoop, ::testing::ValuesIn(runs()),
                         [](const ::testing::TestParamInfo<ClosedLoopRun>& info) {
                             return test_name(info.param.spec) + "_" + info.param.controller;
                         });

// boost_energy and tora_flat are refused today ("the singular set has several
// parts": their singular sets are read syntactically, issue 21 item 3).
TEST_P(TextbookClosedLoop, GeneratedLawConverges) {
    const ClosedLoopRun& run = GetParam();
    const Plant& p = plant(run.spec);
    Compiled compiled;
    try {
        compiled = compile_spec(textbook(run.spec));
    } catch (const std::exception& e) {
        FAIL() << "not generated: " << e.what();
    }
    const Model& m = compiled.model;
    const Law* law = nullptr;
    for (const Law& l : compiled.laws)
        if (l.name == run.controller) law = &l;
    ASSERT_NE(law, nullptr);
    ASSERT_EQ(law->references.empty(), !run.reference) << "the table's reference and the law's tracking disagree";
    std::vector<double> x_op;
    const lst at = operating_point(m, p);
    for (const State& s : m.states) x_op.push_back(value_at(s.symbol, at));
    if (!run.reference || std::string(run.spec) == "boost_energy.toml") {
        // At rest at the operating point the law asks for the operating point's inputs.
        const LawAt rest = law_at(m, *law, run, x_op, 0);
        for (size_t j = 0; j < m.inputs.size(); ++j)
            EXPECT_NEAR(rest.u[j], value_at(m.inputs[j].symbol, at), 1e-9 * std::max(1.0, std::abs(value_at(m.inputs[j].symbol, at))))
                << m.inputs[j].name << " at the operating point";
    }
    const Outcome continuous = closed_loop(m, *law, run, x_op, 0);
    EXPECT_TRUE(continuous.finite);
    EXPECT_TRUE(continuous.regular) << "left the regular mode";
    EXPECT_LT(continuous.error, run.continuous_error);
    const Outcome sampled = closed_loop(m, *law, run, x_op, run.period);
    EXPECT_TRUE(sampled.finite);
    EXPECT_TRUE(sampled.regular) << "left the regular mode (sampled every " << run.period << ")";
    EXPECT_LT(sampled.error, run.sampled_error) << "sampled every " << run.period;
    std::printf("%-26s %-16s final error: continuous %.2e, sampled at %g: %.2e\n", run.spec, run.controller,
                continuous.error, run.period, sampled.error);
}

namespace {

// ---- refusals ----------------------------------------------------------------

struct GuardCase {
    const char* spec;
    const char* reason;            // a word the message must have: "zero dynamics" or "singular"
    std::vector<double> numbers;   // the eigenvalues (real parts, moduli of the imaginary) it must show
    const char* factor;            // for a singular point: the factor it must name ("" otherwise)
};

void PrintTo(const GuardCase& r, std::ostream* os) { *os << r.spec; }

const std::vector<GuardCase>& refusals() {
    static const std::vector<GuardCase> table = {
        {"boost_voltage.toml", "zero dynamics", {750}, ""},
        {"van_de_vusse_nmp.toml", "zero dynamics", {2.8177}, ""},
        {"acrobot.toml", "zero dynamics", {2.7114}, ""},
        {"tunnel_diode_current_q2.toml", "zero dynamics", {1.8207}, ""},
        {"tora.toml", "zero dynamics", {0}, ""},
        {"van_der_pol_singular.toml", "singular", {}, "x2"},
        {"lorenz_singular.toml", "singular", {}, "x1"},
        {"rigid_body_two_torques.toml", "singular", {}, "w1"},
    };
    return table;
}

// Every number written in the text.
std::vector<double> numbers_in(const std::string& text) {
    std::vector<double> out;
    static const std::regex number(R"([-+]?[0-9]+(\.[0-9]+)?([eE][-+]?[0-9]+)?)");
    for (auto it = std::sregex_iterator(text.begin(), text.end(), number); it != std::sregex_iterator(); ++it)
        out.push_back(std::stod(it->str()));
    return out;
}

bool shows(const std::string& text, double value) {
    for (double v : numbers_in(text))
        if (std::abs(std::abs(v) - std::abs(value)) <= 1e-3 * std::max(1.0, std::abs(value))) return true;
    return false;
}

std::string controller_location(const std::string& path) {
    const Model m = parse_spec_file(path);
    return path + ":" + std::to_string(m.controllers.at(0).where.line) + ":";
}

}  // namespace

// These fail until `generate` guards the zero dynamics and the operating
// point (issue 21 item 2): today every one of them is generated silently.
class TextbookGuard : public ::testing::TestWithParam<GuardCase> {};

INSTANTIATE_TEST_SUITE_P(Corpus, TextbookGuard, ::testing::ValuesIn(refusals()),
                         [](const ::testing::TestParamInfo<GuardCase>& info) { return test_name(info.param.spec); });

TEST_P(TextbookGuard, GenerateRefusesWithTheReason) {
    const GuardCase& r = GetParam();
    const std::string path = textbook(r.spec);
    const test::ScratchDir out;
    const test::RunResult run = test::run_ctrlgen({"generate", path, "-o", out.path()});
    EXPECT_EQ(run.exit_code, 1) << run.err;
    EXPECT_TRUE(run.err.rfind(controller_location(path), 0) == 0)
        << "not at the controller's " << controller_location(path) << ": " << run.err;
    EXPECT_NE(run.err.find(r.reason), std::string::npos) << run.err;
    for (double v : r.numbers) EXPECT_TRUE(shows(run.err, v)) << "does not show " << v << ": " << run.err;
    if (*r.factor) EXPECT_NE(run.err.find(r.factor), std::string::npos) << run.err;
}

TEST(TextbookWarning, MarginalZeroDynamicsAreGeneratedWithAWarning) {
    const std::vector<std::pair<const char*, double>> marginal = {{"slotine_li_internal.toml", 0.0}, {"tora_rotor.toml", 1.0}};
    for (const auto& [spec, eigenvalue] : marginal) {
        SCOPED_TRACE(spec);
        const test::ScratchDir out;
        const test::RunResult run = test::run_ctrlgen({"generate", textbook(spec), "-o", out.path()});
        EXPECT_EQ(run.exit_code, 0) << run.err;
        EXPECT_NE(run.err.find("marginal"), std::string::npos) << "no warning: " << run.err;
        EXPECT_TRUE(shows(run.err, eigenvalue)) << run.err;
    }
}

TEST_P(TextbookPlant, GeneratedWithoutWarningWhenItShouldBe) {
    // exit 0 and nothing on stderr: no refusal, no warning.
    const Plant& p = GetParam();
    if (p.verdict != Verdict::none && p.verdict != Verdict::stable) GTEST_SKIP() << "refused or warned (TextbookGuard)";
    const test::ScratchDir out;
    const test::RunResult run = test::run_ctrlgen({"generate", textbook(p.spec), "-o", out.path()});
    EXPECT_EQ(run.exit_code, 0) << run.err;
    EXPECT_EQ(run.err, "");
}

namespace {

// Everything one `ctrlgen generate` run gives: exit code, stderr and every
// file written, by path.
std::string generate_bytes(const std::string& spec) {
    const test::ScratchDir out;
    const test::RunResult run = test::run_ctrlgen({"generate", textbook(spec), "-o", out.path()});
    std::map<std::string, std::string> files;
    for (const auto& entry : std::filesystem::recursive_directory_iterator(out.path()))
        if (entry.is_regular_file()) files[entry.path().string().substr(out.path().size())] = test::file_bytes(entry.path().string());
    std::string all = std::to_string(run.exit_code) + "\n" + run.err;
    for (const auto& [path, bytes] : files) all += "\n--- " + path + "\n" + bytes;
    return all;
}

}  // namespace

TEST_P(TextbookPlant, SameBytesFromEveryRun) {
    // Issue 21 item 7: one output per spec, run after run (the processes
    // differ in their address layout, so GiNaC's term order can differ).
    const Plant& p = GetParam();
    const std::string first = generate_bytes(p.spec);
    for (int k = 1; k < 5; ++k) EXPECT_EQ(generate_bytes(p.spec), first) << "run " << k + 1 << " differs from run 1";
}
