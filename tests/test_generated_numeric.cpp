// Generated code against GiNaC's own evaluation of the same expressions, at
// random points of each model's operating region (fluxes of both signs, a third
// of the points within epsilon of the singular set), in double (relative error
// <= 1e-12) and float (<= 1e-4); and every Lie derivative against a central
// finite difference of the one before it along f.
#include "amb_flux3/fl.hpp"
#include "amb_flux3/fl_paper.hpp"
#include "amb_flux3/fl_sign_band.hpp"
#include "amb_flux3/model.hpp"
#include "amb_selfsensing4/currents.hpp"
#include "amb_selfsensing4/flat.hpp"
#include "amb_selfsensing4/flat_placed.hpp"
#include "amb_selfsensing4/flat_x1_x3.hpp"
#include "amb_flywheel/model.hpp"
#include "amb_switching_axis/model.hpp"
#include "amb_voltage1/model.hpp"
#include "amb_selfsensing4/model.hpp"
#include "support.hpp"

#include <functional>

using namespace GiNaC;
using namespace ctrlgen;
using ctrlgen::test::close;
using ctrlgen::test::compiled;

namespace {

constexpr int kPoints = 300;

struct Point {
    std::vector<double> x, u, d;
};

// Uniform in [-wide, wide]; where near > 0, every third point in [-near, near].
struct Range {
    double wide;
    double near = 0;
};

std::vector<Point> random_points(const Model& m, const std::vector<Range>& states, double input, double load,
                                 unsigned seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    std::vector<Point> points;
    for (int k = 0; k < kPoints; ++k) {
        Point p;
        for (const Range& r : states) p.x.push_back((r.near > 0 && k % 3 == 0 ? r.near : r.wide) * unit(rng));
        for (size_t j = 0; j < m.inputs.size(); ++j) p.u.push_back(input * unit(rng));
        for (size_t j = 0; j < m.disturbances.size(); ++j) p.d.push_back(load * unit(rng));
        points.push_back(p);
    }
    return points;
}

lst substitution(const Model& m, const Point& p) {
    lst s = m.parameter_values();
    for (size_t i = 0; i < m.states.size(); ++i) s.append(m.states[i].symbol == p.x[i]);
    for (size_t i = 0; i < m.inputs.size(); ++i) s.append(m.inputs[i].symbol == p.u[i]);
    for (size_t i = 0; i < m.disturbances.size(); ++i) s.append(m.disturbances[i].symbol == p.d[i]);
    return s;
}

template <typename Vector>
Vector vector_of(const std::vector<double>& v) {
    Vector out{};
    for (int i = 0; i < Vector::size(); ++i) out[i] = static_cast<std::remove_reference_t<decltype(out[0])>>(v[static_cast<size_t>(i)]);
    return out;
}

template <typename Container>
std::vector<double> doubles(const Container& c, int n) {
    std::vector<double> out;
    for (int i = 0; i < n; ++i) out.push_back(static_cast<double>(c.data[i]));
    return out;
}

// What a generated function returned at a point, and what GiNaC says; judged
// when the comparison ends, each entry relative to its value with a floor of
// the tolerance times 1 % of the entry's largest magnitude over the points
// (where a float result cancels terms of that size, its error is theirs).
class Comparison {
public:
    Comparison(std::string what, double tolerance) : what_(std::move(what)), tolerance_(tolerance) {}
    void compare(const std::vector<double>& got, const std::vector<double>& want) {
        ASSERT_EQ(got.size(), want.size()) << what_;
        if (scale_.size() < want.size()) scale_.resize(want.size(), 0.0);
        for (size_t i = 0; i < got.size(); ++i) {
            seen_.push_back({i, got[i], want[i]});
            scale_[i] = std::max(scale_[i], std::abs(want[i]));
        }
    }
    ~Comparison() {
        int failures = 0;
        for (const auto& [i, got, want] : seen_) {
            const auto verdict = close(got, want, tolerance_, std::max(1e-300, 0.01 * scale_[i]));
            if (!verdict && failures++ < 3) ADD_FAILURE() << what_ << "[" << i << "]: " << verdict.message();
        }
        EXPECT_EQ(failures, 0) << what_;
        EXPECT_GE(static_cast<int>(seen_.size()), kPoints) << what_;
    }

private:
    struct Seen {
        size_t index;
        double got, want;
    };
    std::string what_;
    double tolerance_;
    std::vector<Seen> seen_;
    std::vector<double> scale_;
};

std::vector<double> evaluated(const std::vector<ex>& exprs, const lst& at) {
    std::vector<double> out;
    for (const ex& e : exprs) out.push_back(to_double(e, at));
    return out;
}

std::vector<ex> entries(const matrix& M) {
    std::vector<ex> out;
    for (unsigned i = 0; i < M.rows(); ++i)
        for (unsigned j = 0; j < M.cols(); ++j) out.push_back(M(i, j));
    return out;
}

// The plant's four functions, generated, against f, g, the full rate and h.
template <typename Scalar, typename Plant>
void check_plant(const Model& m, const std::vector<Point>& points, double tolerance) {
    using S = typename Plant::template State<Scalar>;
    const typename Plant::template Params<Scalar> p{};
    std::vector<ex> h;
    for (const Output& o : m.outputs) h.push_back(o.expr);
    const int n = static_cast<int>(m.states.size()), inputs = static_cast<int>(m.inputs.size());
    Comparison drift("drift", tolerance), input_matrix("input_matrix", tolerance), rate("rate", tolerance),
        outputs("outputs", tolerance);
    for (const Point& pt : points) {
        const lst at = substitution(m, pt);
        const S x = vector_of<S>(pt.x);
        drift.compare(doubles(Plant::drift(p, x), n), evaluated(entries(m.f), at));
        input_matrix.compare(doubles(Plant::input_matrix(p, x), n * inputs), evaluated(entries(m.g), at));
        rate.compare(doubles(Plant::rate(p, x, vector_of<typename Plant::template Input<Scalar>>(pt.u),
                                         vector_of<typename Plant::template Disturbance<Scalar>>(pt.d)),
                             n),
                     evaluated(entries(m.rate), at));
        outputs.compare(doubles(Plant::outputs(p, x), static_cast<int>(h.size())), evaluated(h, at));
    }
}

// A generated controller against GiNaC's evaluation of its Law: mode, inputs
// and signals. guard_margin > 0 (float) tolerates a generated mode other than
// GiNaC's at a few points (at most 2 %), where rounding crosses a guard. evaluate(params, x, previous_mode)
// returns the Output and the mode the law remembers afterwards (laws without
// memory ignore previous_mode and return their mode); for laws that remember
// their mode every point is tried with a random previous mode.
template <typename Scalar, typename Plant, typename Evaluate>
void check_law(const Model& m, const Law& law, const std::vector<Point>& points, double tolerance,
               double guard_margin, const Evaluate& evaluate) {
    using S = typename Plant::template State<Scalar>;
    Comparison inputs(law.name + ".u", tolerance), signals(law.name + " signals", tolerance);
    int mode_mismatches = 0, rounded_to_another_mode = 0;
    std::vector<int> visits(law.modes.size(), 0);
    std::mt19937 rng(7);
    for (const Point& pt : points) {
        lst at = substitution(m, pt);
        for (const LawParameter& q : law.parameters) at.append(q.symbol == q.value);
        const int previous = law.remembers_mode ? static_cast<int>(rng() % law.modes.size()) : 0;
        if (law.remembers_mode) at.append(law.previous_mode == previous);
        const LawValue want = ctrlgen::evaluate(law, at);
        const auto [got, remembered] = evaluate(typename Plant::template Params<Scalar>{}, vector_of<S>(pt.x), previous);
        ++visits[want.mode];
        if (static_cast<size_t>(got.mode) != want.mode) {
            // In float a point this close to a guard may round to the other side.
            if (guard_margin > 0) {
                ++rounded_to_another_mode;
                continue;
            }
            if (mode_mismatches++ < 3)
                ADD_FAILURE() << law.name << ": generated mode " << static_cast<int>(got.mode) << ", GiNaC " << want.mode;
        }
        if (remembered != static_cast<int>(got.mode) && mode_mismatches++ < 3)
            ADD_FAILURE() << law.name << ": remembers mode " << remembered << " after mode " << static_cast<int>(got.mode);
        inputs.compare(doubles(got.u, static_cast<int>(law.plant_inputs.size())), want.outputs);
        std::vector<double> reported;
        for (size_t k = 0; k < law.signals.size(); ++k)
            if (law.signals[k].in_output) reported.push_back(want.signals[k]);
        signals.compare(Plant::signals(got), reported);
    }
    EXPECT_EQ(mode_mismatches, 0) << law.name;
    EXPECT_LE(rounded_to_another_mode, static_cast<int>(points.size()) / 50) << law.name << ": float picks another mode too often";
    for (size_t k = 0; k < visits.size(); ++k) EXPECT_GT(visits[k], 0) << law.name << ": no point in mode " << law.modes[k].name;
}

struct Flux3 {
    template <typename S> using Params = amb_flux3::Params<S>;
    template <typename S> using State = amb_flux3::StateVector<S>;
    template <typename S> using Input = amb_flux3::InputVector<S>;
    template <typename S> using Disturbance = amb_flux3::DisturbanceVector<S>;
    template <typename... A> static auto drift(const A&... a) { return amb_flux3::drift(a...); }
    template <typename... A> static auto input_matrix(const A&... a) { return amb_flux3::input_matrix(a...); }
    template <typename... A> static auto rate(const A&... a) { return amb_flux3::rate(a...); }
    template <typename... A> static auto outputs(const A&... a) { return amb_flux3::outputs(a...); }
    template <typename Out> static std::vector<double> signals(const Out& o) { return {static_cast<double>(o.v_y)}; }
    static std::vector<Point> points() {
        const Model& m = compiled("amb_flux3.toml").model;
        const double s0 = 0.00058, epsilon = 1e-6;
        return random_points(m, {{0.95 * s0}, {0.05}, {2e-4, 1.5 * epsilon}}, 10.0, 1.0, 1);
    }
};

struct SelfSensing4 {
    template <typename S> using Params = amb_selfsensing4::Params<S>;
    template <typename S> using State = amb_selfsensing4::StateVector<S>;
    template <typename S> using Input = amb_selfsensing4::InputVector<S>;
    template <typename S> using Disturbance = amb_selfsensing4::DisturbanceVector<S>;
    template <typename... A> static auto drift(const A&... a) { return amb_selfsensing4::drift(a...); }
    template <typename... A> static auto input_matrix(const A&... a) { return amb_selfsensing4::input_matrix(a...); }
    template <typename... A> static auto rate(const A&... a) { return amb_selfsensing4::rate(a...); }
    template <typename... A> static auto outputs(const A&... a) { return amb_selfsensing4::outputs(a...); }
    template <typename Out> static std::vector<double> signals(const Out& o) {
        return {static_cast<double>(o.v_y1), static_cast<double>(o.v_y2)};
    }
    static std::vector<Point> points() {
        const Model& m = compiled("amb_selfsensing4.toml").model;
        const double s0 = 0.00058;
        const double epsilon = 1e-7;  // the flat laws' band
        return random_points(m, {{0.95 * s0}, {0.05}, {2e-4, 1.5 * epsilon}, {2e-4, 1.5 * epsilon}}, 10.0, 1.0, 2);
    }
};

// (params, x, previous_mode) -> {Output, remembered mode} for a law without memory.
template <typename Evaluate>
auto memoryless(const Evaluate& evaluate) {
    return [evaluate](const auto& p, const auto& x, int) {
        const auto out = evaluate(p, x);
        return std::pair{out, static_cast<int>(out.mode)};
    };
}

const Law& law_named(const Compiled& c, const std::string& name) {
    for (const Law& l : c.laws)
        if (l.name == name) return l;
    throw std::runtime_error("no controller " + name);
}

template <typename Scalar>
void check_flux3(double tolerance, double guard_margin) {
    const Compiled& c = compiled("amb_flux3.toml");
    const auto points = Flux3::points();
    check_plant<Scalar, Flux3>(c.model, points, tolerance);
    check_law<Scalar, Flux3>(c.model, law_named(c, "fl"), points, tolerance, guard_margin,
                             memoryless([](const auto& p, const auto& x) { return amb_flux3::fl::evaluate(p, amb_flux3::fl::Gains<Scalar>{}, x); }));
    check_law<Scalar, Flux3>(c.model, law_named(c, "fl_paper"), points, tolerance, guard_margin, memoryless([](const auto& p, const auto& x) {
        return amb_flux3::fl_paper::evaluate(p, amb_flux3::fl_paper::Gains<Scalar>{}, x);
    }));
    check_law<Scalar, Flux3>(c.model, law_named(c, "fl_sign_band"), points, tolerance, guard_margin,
                             memoryless([](const auto& p, const auto& x) {
                                 return amb_flux3::fl_sign_band::evaluate(p, amb_flux3::fl_sign_band::Gains<Scalar>{}, x);
                             }));
}

// The flat law's signals in its Output: the distances from the two singular
// sets (where they are heading is computed only inside a band, not output).
struct SelfSensing4Flat : SelfSensing4 {
    template <typename Out> static std::vector<double> signals(const Out& o) {
        return {static_cast<double>(o.distance_a1), static_cast<double>(o.distance_a2)};
    }
};

// The single flat law (x1, x3): its one distance.
struct SelfSensing4FlatX1X3 : SelfSensing4 {
    template <typename Out> static std::vector<double> signals(const Out& o) { return {static_cast<double>(o.distance_a1)}; }
};

template <typename Scalar>
void check_selfsensing4(double tolerance, double guard_margin) {
    const Compiled& c = compiled("amb_selfsensing4.toml");
    const auto points = SelfSensing4::points();
    check_plant<Scalar, SelfSensing4>(c.model, points, tolerance);
    check_law<Scalar, SelfSensing4>(c.model, law_named(c, "currents"), points, tolerance, 0, memoryless([](const auto& p, const auto& x) {
        return amb_selfsensing4::currents::evaluate(p, amb_selfsensing4::currents::Gains<Scalar>{}, x);
    }));
    check_law<Scalar, SelfSensing4Flat>(c.model, law_named(c, "flat"), points, tolerance, guard_margin,
                                        [](const auto& p, const auto& x, int previous) {
                                            namespace law = amb_selfsensing4::flat;
                                            law::Memory memory{static_cast<law::Mode>(previous)};
                                            const auto out = law::evaluate(p, law::Gains<Scalar>{}, x, memory);
                                            return std::pair{out, static_cast<int>(memory.mode)};
                                        });
    check_law<Scalar, SelfSensing4Flat>(c.model, law_named(c, "flat_placed"), points, tolerance, guard_margin,
                                        [](const auto& p, const auto& x, int previous) {
                                            namespace law = amb_selfsensing4::flat_placed;
                                            law::Memory memory{static_cast<law::Mode>(previous)};
                                            const auto out = law::evaluate(p, law::Gains<Scalar>{}, x, memory);
                                            return std::pair{out, static_cast<int>(memory.mode)};
                                        });
    check_law<Scalar, SelfSensing4FlatX1X3>(c.model, law_named(c, "flat_x1_x3"), points, tolerance, guard_margin,
                                            memoryless([](const auto& p, const auto& x) {
                                                namespace law = amb_selfsensing4::flat_x1_x3;
                                                return law::evaluate(p, law::Gains<Scalar>{}, x);
                                            }));
}

// The plants of the other specs (their controllers are checked in their own
// tests: test_adaptive.cpp); currents u = i^2 up to 4 A^2, base accelerations
// up to 20 m/s^2.
#define PLANT_TRAITS(NAME, NS)                                                                          \
    struct NAME {                                                                                       \
        template <typename S> using Params = NS::Params<S>;                                             \
        template <typename S> using State = NS::StateVector<S>;                                         \
        template <typename S> using Input = NS::InputVector<S>;                                         \
        template <typename S> using Disturbance = NS::DisturbanceVector<S>;                             \
        template <typename... A> static auto drift(const A&... a) { return NS::drift(a...); }           \
        template <typename... A> static auto input_matrix(const A&... a) { return NS::input_matrix(a...); } \
        template <typename... A> static auto rate(const A&... a) { return NS::rate(a...); }             \
        template <typename... A> static auto outputs(const A&... a) { return NS::outputs(a...); }       \
    };
PLANT_TRAITS(Flywheel, amb_flywheel)
PLANT_TRAITS(SwitchingAxis, amb_switching_axis)
PLANT_TRAITS(Voltage1, amb_voltage1)
#undef PLANT_TRAITS

template <typename Scalar>
void check_bearing_plants(double tolerance) {
    const double gap = 0.9 * 0.0005;  // X0 = Y0 = 0.5 mm
    const Model& flywheel = compiled("amb_flywheel.toml").model;
    std::vector<Range> ranges(4, Range{gap});
    ranges.resize(8, Range{0.05});
    check_plant<Scalar, Flywheel>(flywheel, random_points(flywheel, ranges, 4.0, 20.0, 3), tolerance);
    const Model& axis = compiled("amb_switching_axis.toml").model;
    check_plant<Scalar, SwitchingAxis>(axis, random_points(axis, {{gap}, {0.05}}, 4.0, 20.0, 4), tolerance);
    const Model& voltage = compiled("amb_voltage1.toml").model;
    check_plant<Scalar, Voltage1>(voltage, random_points(voltage, {{gap}, {0.05}, {1.0}, {1.0}}, 20.0, 1.0, 5), tolerance);
}

}  // namespace

TEST(GeneratedNumeric, BearingPlantsDouble) { check_bearing_plants<double>(1e-12); }
TEST(GeneratedNumeric, BearingPlantsFloat) { check_bearing_plants<float>(1e-4); }
TEST(GeneratedNumeric, Flux3Double) { check_flux3<double>(1e-12, 0); }
TEST(GeneratedNumeric, Flux3Float) { check_flux3<float>(1e-4, 1e-5); }
TEST(GeneratedNumeric, SelfSensing4Double) { check_selfsensing4<double>(1e-12, 0); }
TEST(GeneratedNumeric, SelfSensing4Float) { check_selfsensing4<float>(1e-4, 1e-5); }

// L_f^(k+1) h = d/dt L_f^k h along f: a central difference of L_f^k h in the
// direction f(x), at random points, for every output of every spec.
TEST(LieDerivatives, AgreeWithFiniteDifferences) {
    for (const char* spec : {"amb_flux3.toml", "amb_selfsensing4.toml"}) {
        const Compiled& c = compiled(spec);
        const Model& m = c.model;
        const auto points = std::string(spec) == "amb_flux3.toml" ? Flux3::points() : SelfSensing4::points();
        int compared = 0;
        for (size_t k = 0; k < 60; ++k) {
            Point pt = points[k];
            if (std::string(spec) == "amb_flux3.toml") pt.x[2] = 1e-5 + std::abs(pt.x[2]);  // away from the kink of |x3|
            const lst at = substitution(m, pt);
            std::vector<double> f = evaluated(entries(m.f), at);
            double norm = 0;
            for (size_t i = 0; i < f.size(); ++i) norm = std::max(norm, std::abs(f[i]) / std::max(std::abs(pt.x[i]), 1e-9));
            const double delta = 1e-6 / std::max(norm, 1e-12);  // a relative step of 1e-6 in every state
            for (const OutputDegree& o : c.derivation.outputs)
                for (size_t j = 0; j + 1 < o.lie_f.size(); ++j) {
                    auto shifted = [&](double sign) {
                        Point q = pt;
                        for (size_t i = 0; i < f.size(); ++i) q.x[i] += sign * delta * f[i];
                        return to_double(o.lie_f[j], substitution(m, q));
                    };
                    const double difference = (shifted(1) - shifted(-1)) / (2 * delta);
                    const double derived = to_double(o.lie_f[j + 1], at);
                    EXPECT_TRUE(close(derived, difference, 1e-5, 1e-9 * std::abs(to_double(o.lie_f[j], at)) / delta))
                        << spec << ": L_f^" << j + 1 << " h at point " << k;
                    ++compared;
                }
        }
        EXPECT_GT(compared, 60) << spec;
    }
}
