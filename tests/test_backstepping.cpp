// method = "backstepping" (issue 23, item 2): integrator backstepping on a
// strict-feedback chain, on three plants:
// - tests/backstepping/book2.toml: x1' = x1^2 - x1^3 + x2, x2' = theta u, the
//   first example of Krstic, Kanellakopoulos and Kokotovic (1995), regulated
//   and tracking;
// - tests/backstepping/chain3.toml: three states with state-dependent g_i,
//   declared out of chain order;
// - specs/flexible_joint.toml: the single-link flexible-joint robot, 4 states,
//   with the motor's torque limited.
// For each: alpha_1 against its closed form (and u for the book's example);
// V = sum z_i^2/2 and dV/dt along the closed loop, derived here by the chain
// rule, against -sum c_i z_i^2 (symbolically and at random points); the
// generated code, double and float, against GiNaC's evaluation of the Law at
// random points; the closed loop against the generated plant with V(t) <=
// V(0) exp(-2 min c t); tracking a sinusoid. Then the refusals: plants that
// are not strict-feedback, each naming the term that breaks the form, and
// g_i that can vanish. Last the adaptive variant (`unknown`, tuning
// functions) on tests/backstepping/adaptive2.toml (x1' = x2 + theta x1^2,
// x2' = u) and chain3.toml's `adaptive`: closed forms, dV/dt with the
// estimation error, generated code and its controller_rates() against GiNaC,
// closed loops with the true parameter far from the estimate's start.
#include "bs_adaptive2/adaptive.hpp"
#include "bs_adaptive2/model.hpp"
#include "bs_book2/model.hpp"
#include "bs_book2/regulate.hpp"
#include "bs_book2/track.hpp"
#include "bs_chain3/adaptive.hpp"
#include "bs_chain3/model.hpp"
#include "bs_chain3/track.hpp"
#include "flexible_joint/model.hpp"
#include "flexible_joint/track.hpp"
#include "ctrlgen/simulate.hpp"
#include "run_ctrlgen.hpp"
#include "spec/parse.hpp"
#include "support.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <cstdio>
#include <filesystem>
#include <random>

using namespace GiNaC;
using namespace ctrlgen;
using ctrlgen::test::close;
using ctrlgen::test::same_expression;

namespace {

const Compiled& compiled_at(const std::string& path) {
    static std::map<std::string, Compiled> cache;
    auto it = cache.find(path);
    if (it == cache.end()) it = cache.emplace(path, compile_spec(path)).first;
    return it->second;
}
const Compiled& book2() { return compiled_at(std::string(CTRLGEN_SOURCE_DIR) + "/tests/backstepping/book2.toml"); }
const Compiled& chain3() { return compiled_at(std::string(CTRLGEN_SOURCE_DIR) + "/tests/backstepping/chain3.toml"); }
const Compiled& adaptive2() { return compiled_at(std::string(CTRLGEN_SOURCE_DIR) + "/tests/backstepping/adaptive2.toml"); }
const Compiled& joint() { return compiled_at(ctrlgen::test::spec_path("flexible_joint.toml")); }

const Law& law_named(const Compiled& c, const std::string& name) {
    for (const Law& l : c.laws)
        if (l.name == name) return l;
    throw std::runtime_error("no law " + name);
}

ex symbol_of(const Model& m, const std::string& name) {
    const Variable* v = m.find(name);
    if (!v) throw std::runtime_error("no " + name);
    return v->symbol;
}

// A signal of the law in the states, parameters, gains and reference: its
// expression with the earlier signals substituted.
ex full_signal(const Law& law, const std::string& name) {
    size_t at = 0;
    while (at < law.signals.size() && law.signals[at].name != name) ++at;
    if (at == law.signals.size()) throw std::runtime_error("no signal " + name);
    ex e = law.signals[at].expr;
    for (size_t k = at; k-- > 0;) e = e.subs(law.signals[k].symbol == law.signals[k].expr);
    return e;
}
// Any expression of the law's signals in the states, parameters, gains, estimates and reference.
ex full_expr(const Law& law, ex e) {
    for (size_t k = law.signals.size(); k-- > 0;) e = e.subs(law.signals[k].symbol == law.signals[k].expr);
    return e;
}
ex gain(const Law& law, const std::string& name) {
    for (const LawParameter& p : law.parameters)
        if (p.name == name) return p.symbol;
    throw std::runtime_error("no gain " + name);
}
ex reference(const Law& law, size_t k) { return law.references.at(0).derivatives.at(k); }

// --- alpha_1 and u against their closed forms ---------------------------------

TEST(Backstepping, BookExampleAlpha1AndU) {
    const Model& m = book2().model;
    const ex x1 = symbol_of(m, "x1"), x2 = symbol_of(m, "x2"), theta = symbol_of(m, "theta");
    {
        const Law& law = law_named(book2(), "regulate");
        const ex c1 = gain(law, "c1"), c2 = gain(law, "c2");
        // The book's alpha_1 = -c1 x1 - x1^2 + x1^3 (f1 cancelled, -c1 z1 left).
        EXPECT_TRUE(same_expression(full_signal(law, "alpha1"), -c1 * x1 - pow(x1, 2) + pow(x1, 3)));
        const ex z1 = x1, z2 = x2 + c1 * x1 + pow(x1, 2) - pow(x1, 3);
        const ex u = (-c2 * z2 - z1 + (-c1 - 2 * x1 + 3 * pow(x1, 2)) * (pow(x1, 2) - pow(x1, 3) + x2)) / theta;
        EXPECT_TRUE(same_expression(full_signal(law, "alpha2"), u));
        EXPECT_TRUE(law.references.empty());
    }
    {
        const Law& law = law_named(book2(), "track");
        ASSERT_EQ(law.references.size(), 1u);
        ASSERT_EQ(law.references[0].derivatives.size(), 3u);  // y_d, y_d', y_d''
        const ex c1 = gain(law, "c1");
        EXPECT_TRUE(same_expression(full_signal(law, "alpha1"),
                                    -c1 * (x1 - reference(law, 0)) - pow(x1, 2) + pow(x1, 3) + reference(law, 1)));
    }
}

TEST(Backstepping, ChainWithStateDependentGains) {
    const Model& m = chain3().model;
    const Law& law = law_named(chain3(), "track");
    const ex xa = symbol_of(m, "xa"), a = symbol_of(m, "a");
    const ex alpha1 = (-gain(law, "c1") * (xa - reference(law, 0)) - a * xa + pow(xa, 3) + reference(law, 1)) / (1 + pow(xa, 2));
    EXPECT_TRUE(same_expression(full_signal(law, "alpha1"), alpha1));
    // The chain found from the output: xa -> xb -> xc, although declared xc, xa, xb.
    EXPECT_TRUE(same_expression(full_signal(law, "z2"), symbol_of(m, "xb") - alpha1));
    EXPECT_TRUE(same_expression(full_signal(law, "z3"), symbol_of(m, "xc") - full_signal(law, "alpha2")));
}

TEST(Backstepping, FlexibleJointAlpha1) {
    const Model& m = joint().model;
    const Law& law = law_named(joint(), "track");
    const ex x1 = symbol_of(m, "x1");
    EXPECT_TRUE(same_expression(full_signal(law, "alpha1"), -gain(law, "c1") * (x1 - reference(law, 0)) + reference(law, 1)));
    // alpha2 = (-c2 z2 - g1 z1 - f2 + d alpha1/dt)/g2 with g1 = 1, f2 = -(MgL/I) sin(x1) - (k/I) x1, g2 = k/I and
    // alpha1's partials -c1 (x1), c1 (y_d), 1 (y_d').
    const ex I = symbol_of(m, "I"), k = symbol_of(m, "k"), MgL = symbol_of(m, "MgL");
    const ex z1 = x1 - reference(law, 0), z2 = symbol_of(m, "x2") - full_signal(law, "alpha1");
    const ex f2 = -(MgL / I) * sin(x1) - (k / I) * x1;
    const ex alpha2 = (-gain(law, "c2") * z2 - z1 - f2 - gain(law, "c1") * (symbol_of(m, "x2") - reference(law, 1)) + reference(law, 2)) /
                      (k / I);
    EXPECT_TRUE(same_expression(full_signal(law, "alpha2"), alpha2));
}

// --- V and dV/dt ---------------------------------------------------------------

struct LawCase {
    const Compiled* compiled;
    std::string law;
};
std::vector<LawCase> all_laws() {
    return {{&book2(), "regulate"}, {&book2(), "track"}, {&chain3(), "track"}, {&joint(), "track"},
            {&adaptive2(), "adaptive"}, {&chain3(), "adaptive"}};
}

// dV/dt along the closed loop (no input limit), by the chain rule: the
// plant's rates with u the law's, and y_d^(k)' = y_d^(k+1).
ex closed_loop_rate(const Model& m, const Law& law, const ex& V) {
    const ex u = full_signal(law, law.signals.back().name);
    ex rate = 0;
    for (unsigned i = 0; i < m.states.size(); ++i)
        rate += derivative(V, ex_to<symbol>(m.states[i].symbol)) * (m.f(i, 0) + m.g(i, 0) * u);
    if (!law.references.empty()) {
        const auto& d = law.references[0].derivatives;
        for (size_t k = 0; k + 1 < d.size(); ++k) rate += derivative(V, d[k]) * d[k + 1];
    }
    for (const ControllerState& s : law.states) rate += derivative(V, s.symbol) * full_expr(law, s.derivative).subs(m.inputs[0].symbol == u);
    return rate;
}

std::string name_of_estimate(const ControllerState& s) { return s.name.substr(0, s.name.size() - 4); }

// The estimate <name>_hat's parameter <name> (its true value, the model's symbol).
ex estimated(const Model& m, const ControllerState& s) { return symbol_of(m, s.name.substr(0, s.name.size() - 4)); }

TEST(Backstepping, LyapunovRateIsMinusSumCZSquared) {
    std::mt19937 rng(23);
    std::uniform_real_distribution<double> state(-1.5, 1.5), ref(-1, 1);
    for (const LawCase& c : all_laws()) {
        const Model& m = c.compiled->model;
        const Law& law = law_named(*c.compiled, c.law);
        const size_t n = m.states.size();
        ex V = 0, bound = 0;
        for (size_t i = 0; i < n; ++i) {
            const ex z = full_signal(law, "z" + std::to_string(i + 1));
            V += pow(z, 2) / 2;
            bound += gain(law, "c" + std::to_string(i + 1)) * pow(z, 2);
        }
        for (const ControllerState& s : law.states)  // the estimation error's term
            V += pow(estimated(m, s) - s.symbol, 2) / (2 * gain(law, "gamma_" + name_of_estimate(s)));
        ASSERT_EQ(law.lyapunov.size(), 1u);
        EXPECT_TRUE(same_expression(law.lyapunov[0], V)) << c.law;
        EXPECT_TRUE(same_expression(law.lyapunov_rate[0], -bound)) << c.law;
        const ex rate = closed_loop_rate(m, law, V);
        EXPECT_TRUE(same_expression(rate + bound, 0)) << m.name << "::" << c.law;
        // At random points, the gains too: dV/dt + sum c z^2 = 0 to rounding, dV/dt <= 0.
        for (int trial = 0; trial < 20; ++trial) {
            lst at = m.parameter_values();
            for (const State& s : m.states) at.append(s.symbol == state(rng));
            for (const LawParameter& p : law.parameters) at.append(p.symbol == (p.name[0] == 'c' ? 0.5 + 5 * (ref(rng) + 1) : p.value));
            for (const Reference& r : law.references)
                for (const auto& d : r.derivatives) at.append(d == ref(rng));
            for (const ControllerState& s : law.states) at.append(s.symbol == 3 * ref(rng));
            for (const ControllerState& s : law.states)  // the true value anywhere, not the spec's
                for (size_t k = 0; k < at.nops(); ++k)
                    if (at.op(k).lhs().is_equal(estimated(m, s))) at.let_op(k) = estimated(m, s) == 3 * ref(rng);
            const double dV = to_double(rate, at), b = to_double(bound, at);
            EXPECT_LE(dV, 1e-9 * b) << m.name << "::" << c.law;
            EXPECT_TRUE(close(dV, -b, 1e-9, 1e-12)) << m.name << "::" << c.law;
        }
    }
}

// --- Generated code against GiNaC ---------------------------------------------

// GiNaC's evaluation of the law at a point: the spec's parameters and gains.
lst point_of(const Model& m, const Law& law, const std::vector<double>& x, const std::vector<double>& ref) {
    lst at = m.parameter_values();
    for (size_t i = 0; i < m.states.size(); ++i) at.append(m.states[i].symbol == x[i]);
    for (const LawParameter& q : law.parameters) at.append(q.symbol == q.value);
    if (!law.references.empty())
        for (size_t k = 0; k < law.references[0].derivatives.size(); ++k) at.append(law.references[0].derivatives[k] == ref[k]);
    return at;
}

// The generated Output's signals z1, alpha1, ..., zn, alphan as a list.
template <typename Out>
std::vector<double> signals2(const Out& o) { return {o.z1, o.alpha1, o.z2, o.alpha2}; }
template <typename Out>
std::vector<double> signals3(const Out& o) { return {o.z1, o.alpha1, o.z2, o.alpha2, o.z3, o.alpha3}; }
template <typename Out>
std::vector<double> signals4(const Out& o) { return {o.z1, o.alpha1, o.z2, o.alpha2, o.z3, o.alpha3, o.z4, o.alpha4}; }

// Runs `generated(x, ref)` (u, mode index, in-output signals, in Scalar) against
// evaluate() at random points; float to a looser tolerance.
template <int N, int R, typename Generated>
void compare_at_random_points(const Compiled& c, const std::string& name, double spread, const Generated& generated) {
    const Law& law = law_named(c, name);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> state(-spread, spread), ref(-1, 1);
    int saturated = 0;
    for (int trial = 0; trial < 200; ++trial) {
        std::vector<double> x(N), r(R);
        for (double& v : x) v = state(rng);
        for (double& v : r) v = ref(rng);
        const LawValue want = evaluate(law, point_of(c.model, law, x, r));
        for (const bool in_float : {false, true}) {
            const auto [u, mode, signals] = generated(x, r, in_float);
            const double tolerance = in_float ? 2e-3 : 1e-12;
            EXPECT_EQ(mode, want.mode + (want.saturated ? law.modes.size() : 0)) << name;
            EXPECT_TRUE(close(u, want.outputs[0], tolerance, 1)) << c.model.name << "::" << name << (in_float ? " float" : " double");
            size_t k = 0;
            for (size_t s = 0; s < law.signals.size(); ++s)
                if (law.signals[s].in_output)
                    EXPECT_TRUE(close(signals.at(k++), want.signals[s], tolerance, 1)) << law.signals[s].name;
            EXPECT_EQ(k, signals.size());
        }
        saturated += want.saturated;
    }
    if (c.model.inputs[0].range) EXPECT_GT(saturated, 0) << "the input limit was never met";
}

struct Generated {
    double u;
    size_t mode;
    std::vector<double> signals;
};

template <typename Scalar, int N, int R>
std::pair<ctrlgen::Vector<Scalar, N>, ctrlgen::Vector<Scalar, R>> vectors(const std::vector<double>& x, const std::vector<double>& r) {
    ctrlgen::Vector<Scalar, N> xs;
    ctrlgen::Vector<Scalar, R> rs;
    for (int i = 0; i < N; ++i) xs[i] = static_cast<Scalar>(x[static_cast<size_t>(i)]);
    for (int i = 0; i < R; ++i) rs[i] = static_cast<Scalar>(r[static_cast<size_t>(i)]);
    return {xs, rs};
}

TEST(Backstepping, GeneratedCodeMatchesGiNaC) {
    namespace b2 = bs_book2;
    compare_at_random_points<2, 3>(book2(), "regulate", 1.5, [](const auto& x, const auto& r, bool in_float) {
        auto run = [&](auto zero) {
            using S = decltype(zero);
            const auto [xs, rs] = vectors<S, 2, 3>(x, r);
            const auto o = b2::regulate::evaluate(b2::Params<S>{}, b2::regulate::Gains<S>{}, xs);
            return Generated{static_cast<double>(o.u[0]), static_cast<size_t>(o.mode), signals2(o)};
        };
        return in_float ? run(0.0f) : run(0.0);
    });
    compare_at_random_points<2, 3>(book2(), "track", 1.5, [](const auto& x, const auto& r, bool in_float) {
        auto run = [&](auto zero) {
            using S = decltype(zero);
            const auto [xs, rs] = vectors<S, 2, 3>(x, r);
            b2::track::Reference<S> ref;
            ref.y = rs;
            const auto o = b2::track::evaluate(b2::Params<S>{}, b2::track::Gains<S>{}, xs, ref);
            return Generated{static_cast<double>(o.u[0]), static_cast<size_t>(o.mode), signals2(o)};
        };
        return in_float ? run(0.0f) : run(0.0);
    });
    compare_at_random_points<3, 4>(chain3(), "track", 1.5, [](const auto& x, const auto& r, bool in_float) {
        auto run = [&](auto zero) {
            using S = decltype(zero);
            const auto [xs, rs] = vectors<S, 3, 4>(x, r);
            bs_chain3::track::Reference<S> ref;
            ref.y = rs;
            const auto o = bs_chain3::track::evaluate(bs_chain3::Params<S>{}, bs_chain3::track::Gains<S>{}, xs, ref);
            return Generated{static_cast<double>(o.u[0]), static_cast<size_t>(o.mode), signals3(o)};
        };
        return in_float ? run(0.0f) : run(0.0);
    });
    compare_at_random_points<4, 5>(joint(), "track", 1.0, [](const auto& x, const auto& r, bool in_float) {
        auto run = [&](auto zero) {
            using S = decltype(zero);
            const auto [xs, rs] = vectors<S, 4, 5>(x, r);
            flexible_joint::track::Reference<S> ref;
            ref.y = rs;
            const auto o = flexible_joint::track::evaluate(flexible_joint::Params<S>{}, flexible_joint::track::Gains<S>{}, xs, ref);
            return Generated{static_cast<double>(o.u[0]), static_cast<size_t>(o.mode), signals4(o)};
        };
        return in_float ? run(0.0f) : run(0.0);
    });
}

// --- Closed loops against the generated plant ---------------------------------

// y_d = A sin(w t) and its derivatives 0..R-1.
template <int R>
ctrlgen::Vector<double, R> sinusoid(double amplitude, double w, double t) {
    ctrlgen::Vector<double, R> d;
    double scale = amplitude;
    for (int k = 0; k < R; ++k, scale *= w) d[k] = scale * std::sin(w * t + k * M_PI / 2);
    return d;
}

// Integrates x' = rate(x, law(x, r(t))) with RK4 (the law evaluated at every
// stage: continuous time) and checks V(t) <= V(0) exp(-2 min c t) at every step
// (to the integration's error, 1e-4 of the bound). `law(t, x)` returns {u, V}.
// Then the output's error `error(t, x)` at the end against what the bound
// allows, |z1| <= sqrt(2 V(0)) exp(-min c t). Returns that error.
template <int N, typename LawFn, typename Plant, typename Error>
double decay_check(ctrlgen::Vector<double, N> x, double t_end, double c_min, const LawFn& law, const Plant& plant,
                   const Error& error) {
    const double h = 1e-4;
    const double V0 = law(0.0, x).second;
    EXPECT_GT(V0, 1e-3) << "start off the trajectory";
    const long steps = static_cast<long>(t_end / h + 0.5);
    for (long k = 1; k <= steps; ++k) {
        const double t0 = static_cast<double>(k - 1) * h;
        x = ctrlgen::rk4_step([&](double t, const ctrlgen::Vector<double, N>& s) { return plant(s, law(t, s).first); }, t0, x, h);
        const double t = static_cast<double>(k) * h;
        const double V = law(t, x).second, bound = V0 * std::exp(-2 * c_min * t);
        if (!(V <= bound * (1 + 1e-4) + 1e-24)) {
            ADD_FAILURE() << "V(" << t << ") = " << V << " above V(0) exp(-2 c t) = " << bound;
            return INFINITY;
        }
    }
    const double e = error(t_end, x);
    EXPECT_LE(e, std::sqrt(2 * V0) * std::exp(-c_min * t_end) * (1 + 1e-4)) << "|y - y_d| at the end";
    return e;
}

template <typename Out>
double lyapunov2(const Out& o) { return (o.z1 * o.z1 + o.z2 * o.z2) / 2; }
template <typename Out>
double lyapunov3(const Out& o) { return (o.z1 * o.z1 + o.z2 * o.z2 + o.z3 * o.z3) / 2; }
template <typename Out>
double lyapunov4(const Out& o) { return (o.z1 * o.z1 + o.z2 * o.z2 + o.z3 * o.z3 + o.z4 * o.z4) / 2; }

TEST(Backstepping, BookExampleRegulatesWithTheLyapunovBound) {
    namespace b2 = bs_book2;
    const b2::Params<double> p{};
    const b2::regulate::Gains<double> gains{};
    const auto law = [&](double, const b2::StateVector<double>& x) {
        const auto o = b2::regulate::evaluate(p, gains, x);
        return std::pair{o.u, lyapunov2(o)};
    };
    const auto plant = [&](const b2::StateVector<double>& x, const b2::InputVector<double>& u) {
        return b2::rate(p, x, u, b2::DisturbanceVector<double>{});
    };
    // From x1 = 1.5 (where x1^2 - x1^3 pushes back) and from x1 = -1.5 (where it pushes away).
    for (const double x1 : {1.5, -1.5}) {
        const double error = decay_check<2>(b2::StateVector<double>{{x1, -1.0}}, 10.0, std::min(gains.c1, gains.c2), law, plant,
                                            [](double, const b2::StateVector<double>& x) { return std::abs(x[0]); });
        std::printf("book2 regulate from x1 = %g: |y| after 10 s %.3g\n", x1, error);
    }
}

TEST(Backstepping, TracksASinusoid) {
    {  // the book's example, y_d = 0.5 sin(2 t)
        namespace b2 = bs_book2;
        const b2::Params<double> p{};
        const b2::track::Gains<double> gains{};
        const auto law = [&](double t, const b2::StateVector<double>& x) {
            b2::track::Reference<double> r;
            r.y = sinusoid<3>(0.5, 2, t);
            const auto o = b2::track::evaluate(p, gains, x, r);
            return std::pair{o.u, lyapunov2(o)};
        };
        const auto plant = [&](const b2::StateVector<double>& x, const b2::InputVector<double>& u) {
            return b2::rate(p, x, u, b2::DisturbanceVector<double>{});
        };
        const double error = decay_check<2>(b2::StateVector<double>{{-0.8, 0.5}}, 6.0, 3.0, law, plant,
                       [](double t, const b2::StateVector<double>& x) { return std::abs(x[0] - sinusoid<1>(0.5, 2, t)[0]); });
        std::printf("book2 track: |y - y_d| after 6 s %.3g\n", error);
    }
    {  // the 3-state chain, y_d = 0.8 sin(1.5 t)
        namespace c3 = bs_chain3;
        const c3::Params<double> p{};
        const c3::track::Gains<double> gains{};
        const auto law = [&](double t, const c3::StateVector<double>& x) {
            c3::track::Reference<double> r;
            r.y = sinusoid<4>(0.8, 1.5, t);
            const auto o = c3::track::evaluate(p, gains, x, r);
            return std::pair{o.u, lyapunov3(o)};
        };
        const auto plant = [&](const c3::StateVector<double>& x, const c3::InputVector<double>& u) {
            return c3::rate(p, x, u, c3::DisturbanceVector<double>{});
        };
        // States in the spec's order (xc, xa, xb); the output is xa.
        const double error = decay_check<3>(c3::StateVector<double>{{0.5, 1.0, -0.5}}, 8.0, 2.0, law, plant,
                       [](double t, const c3::StateVector<double>& x) { return std::abs(x[1] - sinusoid<1>(0.8, 1.5, t)[0]); });
        std::printf("chain3 track: |y - y_d| after 8 s %.3g\n", error);
    }
    {  // the flexible joint, y_d = 0.5 sin(3 t), the torque limit out of the way (Gains u_low, u_high)
        namespace fj = flexible_joint;
        const fj::Params<double> p{};
        fj::track::Gains<double> gains{};
        gains.u_low = -1e9, gains.u_high = 1e9;
        const auto law = [&](double t, const fj::StateVector<double>& x) {
            fj::track::Reference<double> r;
            r.y = sinusoid<5>(0.5, 3, t);
            const auto o = fj::track::evaluate(p, gains, x, r);
            EXPECT_EQ(o.mode, fj::track::Mode::regular);
            return std::pair{o.u, lyapunov4(o)};
        };
        const auto plant = [&](const fj::StateVector<double>& x, const fj::InputVector<double>& u) {
            return fj::rate(p, x, u, fj::DisturbanceVector<double>{});
        };
        const double error = decay_check<4>(fj::StateVector<double>{{0.3, 0, 0.3, 0}}, 5.0, 4.0, law, plant,
                       [](double t, const fj::StateVector<double>& x) { return std::abs(x[0] - sinusoid<1>(0.5, 3, t)[0]); });
        std::printf("flexible_joint track: |y - y_d| after 5 s %.3g\n", error);
    }
}

// The spec's +-10 N m: far from the trajectory the law asks for more, is
// clamped and says so; sampled at 1 kHz from 0.1 rad off the trajectory, it
// meets the limit for a few periods and then tracks.
TEST(Backstepping, FlexibleJointUnderItsTorqueLimit) {
    namespace fj = flexible_joint;
    const fj::Params<double> p{};
    const fj::track::Gains<double> gains{};
    EXPECT_EQ(gains.u_low, -10.0);
    EXPECT_EQ(gains.u_high, 10.0);
    const auto far = fj::track::evaluate(p, gains, fj::StateVector<double>{{1.0, 0, -1.0, 0}}, fj::track::Reference<double>{});
    EXPECT_EQ(far.mode, fj::track::Mode::regular_saturated);
    EXPECT_EQ(far.u[0], far.alpha4 > 0 ? 10.0 : -10.0);
    EXPECT_GT(std::abs(far.alpha4), 10.0);
    // The torque held over each 1 ms period, from rest at 0.1 rad, y_d = 0.2 sin(2 t).
    fj::StateVector<double> x{{0.1, 0, 0.1, 0}};
    double worst_late = 0;
    int saturated = 0;
    const double dt = 1e-3;
    ctrlgen::simulate(
        x, 6.0, dt,
        [&](double t, const fj::StateVector<double>& s) {
            fj::track::Reference<double> r;
            r.y = sinusoid<5>(0.2, 2, t);
            const auto c = fj::track::control(p, gains, s, r);
            saturated += c.mode == fj::track::Mode::regular_saturated;
            return c.u;
        },
        [&](double, const fj::StateVector<double>& s, const fj::InputVector<double>& u) {
            return fj::rate(p, s, u, fj::DisturbanceVector<double>{});
        },
        [&](double t, const fj::StateVector<double>& s, const fj::InputVector<double>& u) {
            EXPECT_LE(std::abs(u[0]), 10.0);
            if (t > 4) worst_late = std::max(worst_late, std::abs(s[0] - sinusoid<1>(0.2, 2, t)[0]));
        });
    std::printf("flexible_joint sampled at 1 kHz: |y - y_d| after 4 s at most %.3g, %d periods saturated\n", worst_late, saturated);
    EXPECT_GT(saturated, 0) << "the start asks for more than 10 N m";
    EXPECT_LT(worst_late, 1e-5);
}

// --- Refusals -------------------------------------------------------------------

// A two- or three-state spec with the given rates and a backstepping controller.
std::string spec_with(const std::vector<std::string>& rates, const std::string& output = "x1",
                      const std::string& controller_extra = "") {
    std::string s = "name = \"p\"\n\n[parameters]\nk = 2\n\n";
    for (size_t i = 0; i < rates.size(); ++i)
        s += "[[state]]\nname = \"x" + std::to_string(i + 1) + "\"\nrate = \"" + rates[i] + "\"\n\n";
    s += "[[input]]\nname = \"u\"\n\n[[output]]\nname = \"y\"\nexpr = \"" + output + "\"\n\n";
    std::string c = "[";
    for (size_t i = 0; i < rates.size(); ++i) c += (i ? ", " : "") + std::string("1");
    s += "[[controller]]\nname = \"bs\"\nmethod = \"backstepping\"\nc = " + c + "]\n" + controller_extra;
    return s;
}

// The refusal, which must be at the [[controller]] line (or `at`'s line).
std::string refusal(const std::string& spec, const std::string& at = "[[controller]]") {
    const Model model = parse_spec(spec, "bad.toml");
    const size_t offset = spec.find(at);
    const int line = 1 + static_cast<int>(std::count(spec.begin(), spec.begin() + static_cast<long>(offset), '\n'));
    try {
        compile_model(model);
    } catch (const SpecError& e) {
        const std::string message = e.what();
        EXPECT_EQ(message.rfind("bad.toml:" + std::to_string(line) + ": ", 0), 0u) << message;
        return message;
    }
    ADD_FAILURE() << "accepted:\n" << spec;
    return {};
}

::testing::AssertionResult contains(const std::string& message, const std::string& part) {
    if (message.find(part) != std::string::npos) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << "`" << part << "` not in:\n" << message;
}

TEST(Backstepping, RefusesPlantsThatAreNotStrictFeedback) {
    // The example: dx1/dt reads x3 beyond the next state x2.
    EXPECT_TRUE(contains(refusal(spec_with({"x2 + x1*x3", "x3", "u"})),
                         "this method needs a strict-feedback chain: dx1/dt depends on x3 (x1*x3); in strict-feedback form "
                         "it depends only on x1 and the next state of the chain, x2"));
    // dx2/dt reads the last state x4 through a sine.
    EXPECT_TRUE(contains(refusal(spec_with({"x2", "x3 + sin(x4)", "x4", "u"})), "dx2/dt depends on x4 (sin(x4))"));
    // Not affine in the next state.
    EXPECT_TRUE(contains(refusal(spec_with({"x2^3", "u"})), "dx1/dt must be affine in x2, the next state of the chain"));
    // The input reached too early: relative degree 1 < 2.
    EXPECT_TRUE(contains(refusal(spec_with({"x2 + u", "-x2"})),
                         "dx1/dt depends on the input u, so the chain x1 ends after 1 of 2 states (x2 not in it"));
    // A state the chain never reaches.
    EXPECT_TRUE(contains(refusal(spec_with({"-x1", "x1 + u"})),
                         "dx1/dt depends neither on the input u nor on a state beyond the chain x1 (x2 not reached from the output)"));
    EXPECT_TRUE(contains(refusal(spec_with({"x2", "-x1", "u"})),
                         "dx2/dt depends neither on the input u nor on a state beyond the chain x1 -> x2 (x3 not reached"));
    // The output is not a state.
    EXPECT_TRUE(contains(refusal(spec_with({"x2", "u"}, "x1 + x2")), "output `y` = x1 + x2 is not a state"));
    // Two outputs and no `outputs`; then `outputs` choosing the one that is a chain's start.
    std::string two = spec_with({"x2", "u"});
    two.replace(two.find("[[controller]]"), 0, "[[output]]\nname = \"v\"\nexpr = \"x2\"\n\n");
    EXPECT_TRUE(contains(refusal(two), "this method controls one output, the first state of a strict-feedback chain; the spec has 2: "
                                       "name one with `outputs` (outputs that are states: `y`, `v`)"));
    EXPECT_NO_THROW(compile_model(parse_spec(two + "outputs = [\"y\"]\n", "good.toml")));
    // Two inputs.
    std::string inputs = spec_with({"x2 + w", "u"});
    inputs.replace(inputs.find("[[output]]"), 0, "[[input]]\nname = \"w\"\n\n");
    EXPECT_TRUE(contains(refusal(inputs), "this method needs one input (a strict-feedback chain ends in u); the model has 2"));
}

TEST(Backstepping, RefusesAVanishingG) {
    // g2 = x1 vanishes on x1 = 0.
    EXPECT_TRUE(contains(refusal(spec_with({"x2", "x1*u"})),
                         "this method divides by g2 = x1 (the coefficient of u in dx2/dt), which can vanish (x1 = 0)"));
    EXPECT_TRUE(contains(refusal(spec_with({"(x1 - 1)*x2", "u"})), "g1 = -1 + x1 (the coefficient of x2 in dx1/dt), which can vanish (x1 = 1)"));
    // g1 = 1 + x1^2 and g2 = 2 + cos(x1) are proved nonzero: accepted.
    EXPECT_NO_THROW(compile_model(parse_spec(spec_with({"(1 + x1^2)*x2", "(2 + cos(x1))*u"}), "good.toml")));
    // A g that is 0 at the spec's parameters.
    EXPECT_TRUE(contains(refusal(spec_with({"(k - 2)*x2", "u"})), "which is 0 at the spec's parameters"));
}

TEST(Backstepping, RefusesBadGains) {
    std::string spec = spec_with({"x2", "u"});
    EXPECT_TRUE(contains(refusal(spec.replace(spec.find("c = [1, 1]"), 10, "c = [1, 1, 1]"), "c = ["),
                         "key `c`: the chain has 2 states, so it needs 2 gains, got 3"));
    spec = spec_with({"x2", "u"});
    EXPECT_TRUE(contains(refusal(spec.replace(spec.find("c = [1, 1]"), 10, "c = [1, 0]"), "c = ["), "c2 must be positive"));
    spec = spec_with({"x2", "u"});
    EXPECT_TRUE(contains(refusal(spec.replace(spec.find("c = [1, 1]"), 10, "gains = [1, 1]"), "gains ="),
                         "unknown key `gains` for method `backstepping`"));
}

// --- The adaptive variant: unknown = [...], tuning functions -------------------------

TEST(BacksteppingAdaptive, BookExampleClosedForms) {
    const Model& m = adaptive2().model;
    const Law& law = law_named(adaptive2(), "adaptive");
    const ex x1 = symbol_of(m, "x1"), x2 = symbol_of(m, "x2");
    ASSERT_EQ(law.states.size(), 1u);
    EXPECT_EQ(law.states[0].name, "theta_hat");
    EXPECT_EQ(law.states[0].initial, 1.0);  // the spec's theta
    EXPECT_TRUE(law.states[0].integrates);
    const ex th = law.states[0].symbol, gamma = gain(law, "gamma_theta"), c1 = gain(law, "c1"), c2 = gain(law, "c2");
    const ex yd0 = reference(law, 0), yd1 = reference(law, 1), yd2 = reference(law, 2);
    // KKK's design with phi1 = x1^2, phi2 = 0: alpha1 = -c1 z1 - theta_hat x1^2 + y_d'.
    const ex z1 = x1 - yd0, alpha1 = -c1 * z1 - th * pow(x1, 2) + yd1, z2 = x2 - alpha1;
    EXPECT_TRUE(same_expression(full_signal(law, "alpha1"), alpha1));
    const ex da1_dx1 = -c1 - 2 * th * x1, da1_dth = -pow(x1, 2);
    const ex tau1 = pow(x1, 2) * z1, w2 = -da1_dx1 * pow(x1, 2), tau2 = tau1 + w2 * z2;
    EXPECT_TRUE(same_expression(full_signal(law, "tau1_theta"), tau1));
    EXPECT_TRUE(same_expression(full_signal(law, "tau2_theta"), tau2));
    EXPECT_TRUE(same_expression(full_expr(law, law.states[0].derivative), gamma * tau2));
    const ex alpha2 = -c2 * z2 - z1 + da1_dx1 * (x2 + th * pow(x1, 2)) + c1 * yd1 + yd2 + da1_dth * gamma * tau2;
    EXPECT_TRUE(same_expression(full_signal(law, "alpha2"), alpha2));
    // The true theta is read nowhere: the law is designed with its value only as the estimate's start.
    EXPECT_FALSE(full_signal(law, "alpha2").has(symbol_of(m, "theta")));
    ASSERT_EQ(law.design_time.size(), 1u);
    EXPECT_EQ(law.design_time[0].name, "theta");
}

// The generated law, its outputs and controller_rates(), against evaluate() at
// random states, estimates and references.
template <int N, typename Run>
void compare_adaptive(const Compiled& c, const std::string& name, const Run& run) {
    const Law& law = law_named(c, name);
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> state(-1.5, 1.5), ref(-1, 1);
    for (int trial = 0; trial < 200; ++trial) {
        std::vector<double> x(N), r(N + 1);
        for (double& v : x) v = state(rng);
        for (double& v : r) v = ref(rng);
        const double estimate = 3 * ref(rng);
        lst at = point_of(c.model, law, x, r);
        at.append(law.states[0].symbol == estimate);
        const LawValue want = evaluate(law, at);
        for (const bool in_float : {false, true}) {
            const auto [u, rate, signals] = run(x, r, estimate, in_float);
            const double tolerance = in_float ? 2e-3 : 1e-12;
            EXPECT_TRUE(close(u, want.outputs[0], tolerance, 1)) << name;
            EXPECT_TRUE(close(rate, want.state_rates[0], tolerance, 1)) << name << ": controller_rates()";
            size_t k = 0;
            for (size_t s = 0; s < law.signals.size(); ++s)
                if (law.signals[s].in_output) EXPECT_TRUE(close(signals.at(k++), want.signals[s], tolerance, 1)) << law.signals[s].name;
            EXPECT_EQ(k, signals.size());
        }
    }
}

struct AdaptiveValue {
    double u, rate;
    std::vector<double> signals;
};

TEST(BacksteppingAdaptive, GeneratedCodeMatchesGiNaC) {
    compare_adaptive<2>(adaptive2(), "adaptive", [](const auto& x, const auto& r, double estimate, bool in_float) {
        auto run = [&](auto zero) {
            using S = decltype(zero);
            namespace a2 = bs_adaptive2;
            const auto [xs, rs] = vectors<S, 2, 3>(x, r);
            a2::adaptive::Reference<S> ref;
            ref.y = rs;
            a2::adaptive::Memory<S> memory;
            memory.theta_hat = static_cast<S>(estimate);
            const a2::Params<S> p{};
            const a2::adaptive::Gains<S> c{};
            const auto o = a2::adaptive::evaluate(p, c, xs, ref, memory);
            const auto rates = a2::adaptive::controller_rates(p, c, xs, ref, o.u, {{memory.theta_hat}});
            return AdaptiveValue{static_cast<double>(o.u[0]), static_cast<double>(rates[0]),
                                 {o.z1, o.tau1_theta, o.alpha1, o.z2, o.tau2_theta, o.alpha2}};
        };
        return in_float ? run(0.0f) : run(0.0);
    });
    compare_adaptive<3>(chain3(), "adaptive", [](const auto& x, const auto& r, double estimate, bool in_float) {
        auto run = [&](auto zero) {
            using S = decltype(zero);
            namespace c3 = bs_chain3;
            const auto [xs, rs] = vectors<S, 3, 4>(x, r);
            c3::adaptive::Reference<S> ref;
            ref.y = rs;
            c3::adaptive::Memory<S> memory;
            memory.a_hat = static_cast<S>(estimate);
            const c3::Params<S> p{};
            const c3::adaptive::Gains<S> c{};
            const auto o = c3::adaptive::evaluate(p, c, xs, ref, memory);
            const auto rates = c3::adaptive::controller_rates(p, c, xs, ref, o.u, {{memory.a_hat}});
            return AdaptiveValue{static_cast<double>(o.u[0]), static_cast<double>(rates[0]),
                                 {o.z1, o.tau1_a, o.alpha1, o.z2, o.tau2_a, o.alpha2, o.z3, o.tau3_a, o.alpha3}};
        };
        return in_float ? run(0.0f) : run(0.0);
    });
}

// The plant with its true parameter far from the estimate's start, the law
// and its estimate integrated together (RK4, continuous time): V with the
// estimation error never increases, the estimate stays within what V(0)
// allows, and the output converges to the sinusoid.
// Returns `error(t_end, s)` at the end.
template <int N, typename LawFn, typename Plant, typename Error>
double adaptive_closed_loop(ctrlgen::Vector<double, N + 1> s, double t_end, double gamma, double truth, const LawFn& law,
                            const Plant& plant, const Error& error) {
    const double h = 1e-4;
    auto V = [&](double t, const ctrlgen::Vector<double, N + 1>& at) {
        const double e = at[N] - truth;
        return law(t, at).second + e * e / (2 * gamma);
    };
    const double V0 = V(0, s);
    double last = V0;
    const long steps = static_cast<long>(t_end / h + 0.5);
    for (long k = 1; k <= steps; ++k) {
        s = ctrlgen::rk4_step([&](double t, const ctrlgen::Vector<double, N + 1>& at) { return plant(at, law(t, at).first); },
                              static_cast<double>(k - 1) * h, s, h);
        const double now = V(static_cast<double>(k) * h, s);
        if (!(now <= last * (1 + 1e-7) + 1e-20)) {
            ADD_FAILURE() << "V rose at t = " << static_cast<double>(k) * h << ": " << last << " -> " << now;
            return INFINITY;
        }
        last = now;
        EXPECT_LE(std::abs(s[N] - truth), std::sqrt(2 * gamma * V0) * (1 + 1e-6));
    }
    return error(t_end, s);
}

TEST(BacksteppingAdaptive, ConvergesWithTheTrueParameterUnknown) {
    {
        namespace a2 = bs_adaptive2;
        a2::Params<double> truth{};
        truth.theta = 3;  // the law starts from the spec's 1
        a2::adaptive::Gains<double> c{};
        c.u_low = -1e9, c.u_high = 1e9;  // the spec's +-50 out of the way: continuous time, no clamp
        // s = (x1, x2, theta_hat); law(t, s) = ({u, theta_hat'}, sum z^2/2)
        const auto law = [&](double t, const ctrlgen::Vector<double, 3>& s) {
            a2::adaptive::Reference<double> r;
            r.y = sinusoid<3>(0.5, 2, t);
            a2::adaptive::Memory<double> memory;
            memory.theta_hat = s[2];
            const a2::StateVector<double> x{{s[0], s[1]}};
            const auto o = a2::adaptive::evaluate(a2::Params<double>{}, c, x, r, memory);
            const auto rate = a2::adaptive::controller_rates(a2::Params<double>{}, c, x, r, o.u, {{s[2]}});
            return std::pair{std::pair{o.u, rate[0]}, (o.z1 * o.z1 + o.z2 * o.z2) / 2};
        };
        const auto plant = [&](const ctrlgen::Vector<double, 3>& s, const std::pair<a2::InputVector<double>, double>& u) {
            const auto dx = a2::rate(truth, a2::StateVector<double>{{s[0], s[1]}}, u.first, a2::DisturbanceVector<double>{});
            return ctrlgen::Vector<double, 3>{{dx[0], dx[1], u.second}};
        };
        const double error = adaptive_closed_loop<2>({{0.8, 0, 1.0}}, 40.0, c.gamma_theta, truth.theta, law, plant,
                                                     [](double t, const auto& s) { return std::abs(s[0] - 0.5 * std::sin(2 * t)); });
        std::printf("adaptive2, theta = 3 estimated from 1: |y - y_d| after 40 s %.3g\n", error);
        EXPECT_LT(error, 1e-4);
    }
    {
        namespace c3 = bs_chain3;
        c3::Params<double> truth{};
        truth.a = 1.5;  // the law starts from the spec's 0.5
        const c3::adaptive::Gains<double> c{};
        const auto law = [&](double t, const ctrlgen::Vector<double, 4>& s) {
            c3::adaptive::Reference<double> r;
            r.y = sinusoid<4>(0.8, 1.5, t);
            c3::adaptive::Memory<double> memory;
            memory.a_hat = s[3];
            const c3::StateVector<double> x{{s[0], s[1], s[2]}};
            const auto o = c3::adaptive::evaluate(c3::Params<double>{}, c, x, r, memory);
            const auto rate = c3::adaptive::controller_rates(c3::Params<double>{}, c, x, r, o.u, {{s[3]}});
            return std::pair{std::pair{o.u, rate[0]}, (o.z1 * o.z1 + o.z2 * o.z2 + o.z3 * o.z3) / 2};
        };
        const auto plant = [&](const ctrlgen::Vector<double, 4>& s, const std::pair<c3::InputVector<double>, double>& u) {
            const auto dx = c3::rate(truth, c3::StateVector<double>{{s[0], s[1], s[2]}}, u.first, c3::DisturbanceVector<double>{});
            return ctrlgen::Vector<double, 4>{{dx[0], dx[1], dx[2], u.second}};
        };
        // States in the spec's order (xc, xa, xb), then a_hat; the output is xa.
        const double final_error = adaptive_closed_loop<3>({{0.5, 1.0, -0.5, 0.5}}, 20.0, c.gamma_a, truth.a, law, plant,
                                                           [](double t, const auto& s) { return std::abs(s[1] - 0.8 * std::sin(1.5 * t)); });
        std::printf("chain3 adaptive, a = 1.5 estimated from 0.5: |y - y_d| after 20 s %.3g\n", final_error);
        EXPECT_LT(final_error, 1e-4);
    }
}

// step() with the spec's +-50: the estimate advances by Heun's step of its
// rate where u is free and holds where u is clamped; sampled at 1 kHz from
// rest, theta = 3 in the plant, the loop meets the limit and still tracks.
TEST(BacksteppingAdaptive, StepHoldsTheEstimateWhileClamped) {
    namespace a2 = bs_adaptive2;
    const a2::Params<double> p{};
    const a2::adaptive::Gains<double> c{};
    a2::adaptive::Reference<double> r;
    r.y = sinusoid<3>(0.5, 2, 0.3);
    const double dt = 1e-3;
    {
        a2::adaptive::Memory<double> memory;
        const a2::StateVector<double> x{{0.2, 0.1}};
        const auto o = a2::adaptive::evaluate(p, c, x, r, memory);
        ASSERT_EQ(o.mode, a2::adaptive::Mode::regular);
        const double rate = a2::adaptive::controller_rates(p, c, x, r, o.u, {{memory.theta_hat}})[0];
        ASSERT_NE(rate, 0.0);
        const double before = memory.theta_hat;
        a2::adaptive::step(p, c, x, r, memory, dt);
        const double second = a2::adaptive::controller_rates(p, c, x, r, o.u, {{before + dt * rate}})[0];
        EXPECT_TRUE(close(memory.theta_hat - before, dt * (rate + second) / 2, 1e-12)) << "Heun's step of the rate";
    }
    {
        a2::adaptive::Memory<double> memory;
        const a2::StateVector<double> x{{2.0, -3.0}};
        const auto o = a2::adaptive::evaluate(p, c, x, r, memory);
        ASSERT_EQ(o.mode, a2::adaptive::Mode::regular_saturated);
        EXPECT_GT(std::abs(o.alpha2), 50.0);
        a2::adaptive::step(p, c, x, r, memory, dt);
        EXPECT_EQ(memory.theta_hat, 1.0);
    }
    a2::Params<double> truth{};
    truth.theta = 3;
    a2::adaptive::Memory<double> memory;
    int saturated = 0;
    double worst_late = 0;
    ctrlgen::simulate(
        a2::StateVector<double>{{1.2, 0}}, 40.0, dt,
        [&](double t, const a2::StateVector<double>& x) {
            a2::adaptive::Reference<double> ref;
            ref.y = sinusoid<3>(0.5, 2, t);
            const auto out = a2::adaptive::step(p, c, x, ref, memory, dt);
            saturated += out.mode == a2::adaptive::Mode::regular_saturated;
            return out.u;
        },
        [&](double, const a2::StateVector<double>& x, const a2::InputVector<double>& u) {
            return a2::rate(truth, x, u, a2::DisturbanceVector<double>{});
        },
        [&](double t, const a2::StateVector<double>& x, const a2::InputVector<double>&) {
            if (t > 35) worst_late = std::max(worst_late, std::abs(x[0] - 0.5 * std::sin(2 * t)));
        });
    std::printf("adaptive2 sampled at 1 kHz within +-50: %d periods clamped, |y - y_d| after 35 s at most %.3g, theta_hat %.4g\n",
                saturated, worst_late, memory.theta_hat);
    EXPECT_GT(saturated, 0);
    EXPECT_LT(worst_late, 1e-3);
}

TEST(BacksteppingAdaptive, Refusals) {
    auto with = [&](const std::string& extra) { return spec_with({"x2 + k*x1^2", "u"}, "x1", extra); };
    EXPECT_TRUE(contains(refusal(with("unknown = [\"k\"]\n"), "unknown ="), "needs the adaptation gain `gamma`"));
    EXPECT_TRUE(contains(refusal(with("unknown = [\"q\"]\ngamma = 1\n"), "unknown ="), "`q` is not a parameter of the spec"));
    EXPECT_TRUE(contains(refusal(with("gamma = 1\n"), "gamma ="), "there are none"));
    EXPECT_TRUE(contains(refusal(with("unknown = [\"k\"]\ngamma = 0\n"), "gamma ="), "key `gamma`: must be positive"));
    // theta in g: the book's x2' = theta u.
    EXPECT_TRUE(contains(refusal(spec_with({"x2", "k*u"}, "x1", "unknown = [\"k\"]\ngamma = 1\n"), "unknown ="),
                         "`k` is in g2 = k (what multiplies u in dx2/dt): the adaptive design estimates parameters of the f_i only"));
    EXPECT_TRUE(contains(refusal(spec_with({"x2 + k^2*x1", "u"}, "x1", "unknown = [\"k\"]\ngamma = 1\n"), "unknown ="),
                         "`k` enters dx1/dt nonlinearly"));
    EXPECT_TRUE(contains(refusal(spec_with({"x2", "u"}, "x1", "unknown = [\"k\"]\ngamma = 1\n"), "unknown ="),
                         "`k` enters no rate of the chain"));
}

// --- The same bytes from every process ---------------------------------------------

// The test laws (the adaptive ones too), generated in 12 processes with
// address randomisation on: one byte form each (specs/flexible_joint.toml is
// in Determinism.SeveralProcessesWriteTheSameBytes).
TEST(Backstepping, SameBytesInEveryProcess) {
    ASSERT_TRUE(ctrlgen::test::address_randomisation_on());
    const ctrlgen::test::ScratchDir dir;
    for (const char* name : {"book2", "chain3", "adaptive2"}) {
        const std::string spec = std::string(CTRLGEN_SOURCE_DIR) + "/tests/backstepping/" + name + ".toml";
        std::map<std::string, std::string> first;
        for (int run = 0; run < 12; ++run) {
            const std::string out = dir.file(std::string(name) + "_" + std::to_string(run));
            const ctrlgen::test::RunResult r = ctrlgen::test::run_ctrlgen({"generate", spec, "-o", out});
            ASSERT_EQ(r.exit_code, 0) << r.err;
            std::map<std::string, std::string> files;
            for (const auto& entry : std::filesystem::recursive_directory_iterator(out))
                if (entry.is_regular_file())
                    files[std::filesystem::relative(entry.path(), out).string()] = ctrlgen::test::file_bytes(entry.path().string());
            if (run == 0) first = files;
            EXPECT_EQ(files, first) << name << ": run " << run << " wrote other bytes";
        }
        EXPECT_GE(first.size(), 3u);
    }
}

}  // namespace
