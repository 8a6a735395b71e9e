// Parameters a law does not follow at run time (issue 21, item 9): for every
// law of specs/, every Params field changed by 10 % changes the law's inputs
// or its states' rates (GiNaC's evaluate(law, point), at random states where
// the law is finite), unless the law lists it as design-time or it is not
// read at all (parameters_not_read(), which must then change nothing); the
// 4-DOF voltage law's design-time list is m, J_r, J_a, omega, with the
// design point's values; and the generated design_matches() holds the
// defaults to it, at compile time and at run time, while the generated law
// indeed ignores a change of those fields.
#include "amb_flywheel/pid_xu.hpp"
#include "amb_switching_axis/adaptive.hpp"
#include "amb_voltage4/backstepping.hpp"
#include "amb_voltage4/backstepping_spinning.hpp"
#include "amb_flux3/fl.hpp"
#include "emit/cpp_emitter.hpp"
#include "support.hpp"
#include "synthesis/law.hpp"

#include <algorithm>
#include <filesystem>
#include <map>
#include <random>

using namespace GiNaC;
using namespace ctrlgen;
using ctrlgen::test::compiled;

namespace {

namespace fs = std::filesystem;

std::vector<std::string> spec_names() {
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(std::string(CTRLGEN_SOURCE_DIR) + "/specs"))
        if (entry.path().extension() == ".toml") names.push_back(entry.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

const Law& law_named(const Compiled& c, const std::string& name) {
    for (const Law& l : c.laws)
        if (l.name == name) return l;
    throw std::runtime_error("no controller " + name);
}

// A value of magnitude 10^-e, e uniform in [0, 6], of either sign: states of
// every scale the specs use (gaps of 1e-4 m, currents of amperes).
double any_scale(std::mt19937_64& rng) {
    std::uniform_real_distribution<double> exponent(0.0, 6.0), unit(-1.0, 1.0);
    return unit(rng) * std::pow(10.0, -exponent(rng));
}

// What the law computes at a point: its inputs before they are clamped to
// their ranges (a clamped input is the range's, whatever the parameters) and
// its states' rates.
std::vector<double> law_values(const Law& law, const lst& point) {
    Law unclamped = law;
    for (auto& range : unclamped.input_ranges) range.reset();
    const LawValue v = evaluate(unclamped, point);
    std::vector<double> out = v.outputs;
    out.insert(out.end(), v.state_rates.begin(), v.state_rates.end());
    return out;
}

// The part of a point that is not the model's parameters: the measurements
// (the states, or the outputs at a random state), the law's parameters and
// states, the references (zero) and the previous mode (the initial one).
std::optional<lst> random_law_point(const Model& model, const Law& law, std::mt19937_64& rng) {
    lst state = model.parameter_values();
    for (const State& s : model.states) state.append(s.symbol == any_scale(rng));
    lst point;
    for (const Variable& y : law.measurements) {
        if (!law.reads_outputs) {
            point.append(y.symbol == ex(y.symbol).subs(state));
            continue;
        }
        for (const Output& o : model.outputs)
            if (o.name == y.name) {
                const ex value = o.expr.subs(state).evalf();
                if (!is_a<numeric>(value) || !ex_to<numeric>(value).is_real()) return std::nullopt;
                point.append(y.symbol == value);
            }
    }
    for (const LawParameter& q : law.parameters) point.append(q.symbol == q.value);
    for (const ControllerState& z : law.states)
        point.append(z.symbol == (z.initial != 0 ? z.initial * (1 + 0.2 * any_scale(rng)) : any_scale(rng)));
    for (const Reference& r : law.references)
        for (const realsymbol& d : r.derivatives) point.append(d == 0);
    if (law.remembers_mode) point.append(law.previous_mode == static_cast<int>(law.initial_mode));
    return point;
}

// The model's parameters at their values, `changed` (an index) 10 % higher
// (0.1 where the value is 0), then `rest`.
lst with_parameters(const Model& model, std::optional<size_t> changed, const lst& rest) {
    lst point;
    for (size_t i = 0; i < model.parameters.size(); ++i) {
        const Parameter& p = model.parameters[i];
        const double v = changed == i ? (p.value != 0 ? 1.1 * p.value : 0.1) : p.value;
        point.append(p.symbol == numeric_of(v));
    }
    for (const ex& e : rest) point.append(e);
    return point;
}

bool all_finite(const std::vector<double>& v) {
    return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

bool differ(const std::vector<double>& a, const std::vector<double>& b) {
    for (size_t i = 0; i < a.size(); ++i)
        if (!(std::abs(a[i] - b[i]) <= 1e-12 * std::max(std::abs(a[i]), std::abs(b[i])))) return true;
    return false;
}

TEST(DesignTime, EveryParamsFieldChangesTheLawUnlessListed) {
    int laws = 0;
    for (const std::string& spec : spec_names()) {
        const Compiled& c = compiled(spec);
        for (const Law& law : c.laws) {
            ++laws;
            const std::vector<std::string> not_read = parameters_not_read(c.model, law);
            std::mt19937_64 rng(20261223);
            std::vector<lst> points;
            std::vector<std::vector<double>> base;
            for (int attempt = 0; attempt < 2000 && points.size() < 6; ++attempt) {
                const std::optional<lst> rest = random_law_point(c.model, law, rng);
                if (!rest) continue;
                try {
                    const std::vector<double> values = law_values(law, with_parameters(c.model, std::nullopt, *rest));
                    if (!all_finite(values)) continue;
                    points.push_back(*rest);
                    base.push_back(values);
                } catch (const std::exception&) {
                    continue;  // outside the law's domain
                }
            }
            ASSERT_EQ(points.size(), 6u) << spec << " " << law.name << ": too few points where the law is finite";
            for (size_t i = 0; i < c.model.parameters.size(); ++i) {
                const Parameter& p = c.model.parameters[i];
                if (p.fold) continue;  // not a field of Params
                const bool design_time = std::any_of(law.design_time.begin(), law.design_time.end(),
                                                     [&](const DesignTimeParameter& d) { return d.name == p.name; });
                const bool unread = std::find(not_read.begin(), not_read.end(), p.name) != not_read.end();
                EXPECT_FALSE(design_time && unread) << spec << " " << law.name << ": " << p.name;
                int changed = 0;
                for (size_t k = 0; k < points.size(); ++k) {
                    std::vector<double> values;
                    try {
                        values = law_values(law, with_parameters(c.model, i, points[k]));
                    } catch (const std::exception&) {
                        ++changed;  // the change moved the point out of the law's domain: it reads p
                        continue;
                    }
                    changed += differ(values, base[k]);
                }
                if (unread)
                    EXPECT_EQ(changed, 0) << spec << " " << law.name << ": `" << p.name << "` is listed as not read";
                else if (!design_time)
                    EXPECT_GT(changed, 0) << spec << " " << law.name << ": `" << p.name
                                          << "` is neither design-time nor listed as not read, yet changing it by 10 % "
                                             "changes nothing";
            }
        }
    }
    EXPECT_GE(laws, 25);
}

TEST(DesignTime, VoltageRotorLawListsTheRotorsParameters) {
    const Compiled& c = compiled("amb_voltage4.toml");
    for (const auto& [name, omega] : {std::pair{"backstepping", 0.0}, std::pair{"backstepping_spinning", 600.0}}) {
        const Law& law = law_named(c, name);
        std::map<std::string, double> listed;
        for (const DesignTimeParameter& d : law.design_time) listed[d.name] = d.value;
        const std::map<std::string, double> expected{{"m", 10.78}, {"J_r", 0.150573}, {"J_a", 0.0275912}, {"omega", omega}};
        EXPECT_EQ(listed, expected) << name;
        // What the law reads: the bearing distance, the coils; nothing is left unread.
        EXPECT_TRUE(parameters_not_read(c.model, law).empty()) << name;
        EXPECT_NE(design_time_summary(law).find("J_a = 0.0275912"), std::string::npos);
    }
    // One bearing axis: only the mass is in A and B (the coils' numbers are read).
    const Law& axis = law_named(compiled("amb_voltage1.toml"), "backstepping");
    ASSERT_EQ(axis.design_time.size(), 1u);
    EXPECT_EQ(axis.design_time[0].name, "M");
}

TEST(DesignTime, PlacedGainsAndEstimatesAreDesignTimeGivenGainsAreNot) {
    // The PID with `bandwidth` places its gains on the linearisation at the
    // spec's values (K, M, I_r, l_u, X0) with omega neglected; the adaptive
    // law estimates theta = K a_u; the flux law reads every field but s0,
    // which nothing uses.
    std::vector<std::string> pid;
    for (const DesignTimeParameter& d : law_named(compiled("amb_flywheel.toml"), "pid_xu").design_time) pid.push_back(d.name);
    EXPECT_EQ(pid, (std::vector<std::string>{"M", "I_r", "l_u", "K", "X0", "omega"}));
    EXPECT_EQ(law_named(compiled("amb_flywheel.toml"), "pid_xu").design_time.back().value, 0.0);
    std::vector<std::string> adaptive;
    for (const DesignTimeParameter& d : law_named(compiled("amb_switching_axis.toml"), "adaptive").design_time)
        adaptive.push_back(d.name);
    EXPECT_EQ(adaptive, (std::vector<std::string>{"M", "I_r", "l_u", "K"}));
    const Compiled& flux = compiled("amb_flux3.toml");
    EXPECT_TRUE(law_named(flux, "fl").design_time.empty());
    EXPECT_EQ(parameters_not_read(flux.model, law_named(flux, "fl")), std::vector<std::string>{"s0"});
}

// The header's first comment and derivation.md say what the law does not follow.
TEST(DesignTime, HeaderAndReportListThem) {
    const Compiled& voltage = compiled("amb_voltage4.toml");
    const std::string header = controller_header(voltage.model, law_named(voltage, "backstepping"));
    const std::string top = header.substr(0, header.find("#pragma once"));
    EXPECT_NE(top.find("// Design-time constants: these values of Params fields were used when this law was generated"),
              std::string::npos)
        << top;
    EXPECT_NE(top.find("m = 10.78, J_r = 0.150573: in the rotor's B"), std::string::npos) << top;
    EXPECT_NE(top.find("J_a = 0.0275912, omega = 0: in the rotor's A"), std::string::npos) << top;
    EXPECT_EQ(top.find("Not read by this law"), std::string::npos) << top;
    const std::vector<std::string> files_of = [&] {
        std::vector<std::string> texts;
        for (const auto& [path, text] : generated_files(compiled("amb_flywheel.toml"))) texts.push_back(path + "\n" + text);
        return texts;
    }();
    int found = 0;
    for (const std::string& file : files_of) {
        if (file.rfind("amb_flywheel/pid_xu.hpp\n", 0) == 0) {
            EXPECT_NE(file.find("// Not read by this law (nor used in its design): I_a, l_l, Y0, clearance."), std::string::npos);
            EXPECT_NE(file.find("constexpr int kDesignTimeParameters = 6;"), std::string::npos);
            ++found;
        }
        if (file.rfind("amb_flywheel/derivation.md\n", 0) == 0) {
            EXPECT_NE(file.find("**Design-time constants.**"), std::string::npos);
            EXPECT_NE(file.find("omega = 0: neglected (`neglect`): 0 in the model the gains were placed on"), std::string::npos);
            EXPECT_NE(file.find("Not read by this law (nor used in its design): $I_{a}$, $l_{l}$, $Y_{0}$"), std::string::npos);
            ++found;
        }
    }
    EXPECT_EQ(found, 2);
    // A law that reads every field it depends on says nothing of the kind.
    const Compiled& flux = compiled("amb_flux3.toml");
    const std::string fl = controller_header(flux.model, law_named(flux, "fl"));
    EXPECT_EQ(fl.find("Design-time constants"), std::string::npos);
    EXPECT_NE(fl.find("// Not read by this law (nor used in its design): s0."), std::string::npos);
}

// The generated check: the defaults match the design of `backstepping`, not
// the spinning law's omega = 600; any design-time field changed by 10 %
// breaks it; a field the law reads does not.
static_assert(amb_voltage4::backstepping::design_matches(amb_voltage4::Params<float>{}));
static_assert(amb_voltage4::backstepping::kDesignTimeParameters == 4);
static_assert(!amb_voltage4::backstepping_spinning::design_matches(amb_voltage4::Params<double>{}));
static_assert(amb_flux3::fl::kDesignTimeParameters == 0 && amb_flux3::fl::design_matches(amb_flux3::Params<float>{}));

template <typename Scalar>
void check_design_matches() {
    namespace law = amb_voltage4::backstepping;
    using Params = amb_voltage4::Params<Scalar>;
    EXPECT_TRUE(law::design_matches(Params{}));
    for (Scalar Params::*field : {&Params::m, &Params::J_r, &Params::J_a}) {
        Params p;
        p.*field = p.*field * Scalar(1.1);
        EXPECT_FALSE(law::design_matches(p));
        p.*field = p.*field / Scalar(1.1);  // back, to rounding
        EXPECT_TRUE(law::design_matches(p));
    }
    Params spinning;
    spinning.omega = Scalar(600);
    EXPECT_FALSE(law::design_matches(spinning));
    EXPECT_TRUE(amb_voltage4::backstepping_spinning::design_matches(spinning));
    Params read;
    read.l = read.l * Scalar(1.1);  // the law reads l: no design-time field
    EXPECT_TRUE(law::design_matches(read));
    Params not_a_number;
    not_a_number.m = std::numeric_limits<Scalar>::quiet_NaN();
    EXPECT_FALSE(law::design_matches(not_a_number));
}

TEST(DesignTime, GeneratedDesignMatches) {
    check_design_matches<float>();
    check_design_matches<double>();
}

// The trap the check is for: the generated law gives the same voltages with
// m 10 % higher (it was designed with m), and other voltages with l.
TEST(DesignTime, GeneratedLawIgnoresItsDesignTimeFields) {
    namespace law = amb_voltage4::backstepping;
    const amb_voltage4::Params<double> p;
    const law::Gains<double> c;
    law::Memory<double> memory;
    memory.xk_f_x_1 = 1e-3, memory.xk_tau_y_2 = -2e-4;
    amb_voltage4::StateVector<double> x{};
    x[0] = 1e-5, x[4] = -2e-5, x[8] = 0.3, x[10] = -0.2;
    const auto y = law::measure(p, x);
    const auto out = law::evaluate(p, c, y, memory);
    auto heavier = p;
    heavier.m *= 1.1, heavier.J_r *= 1.1, heavier.J_a *= 1.1, heavier.omega = 100;
    const auto same = law::evaluate(heavier, c, y, memory);
    auto longer = p;
    longer.l *= 1.1;
    const auto other = law::evaluate(longer, c, y, memory);
    bool any_other = false;
    for (int i = 0; i < 8; ++i) {
        EXPECT_EQ(same.u[i], out.u[i]) << i;
        any_other = any_other || other.u[i] != out.u[i];
    }
    EXPECT_TRUE(any_other);
    EXPECT_FALSE(law::design_matches(heavier));
}

}  // namespace
