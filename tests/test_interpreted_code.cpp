// The interpreter is a model of the generated code: a lowered function run
// by it (generator/lower/interpreter.hpp) gives the bits the compiled header
// printed from the same program gives, in double and in float, at random
// points: the same operations in the same order, each rounded alike. Here
// for the headers the tests build: model.hpp of seven specs, and 22 laws
// over 25 control periods each (step() and evaluate(), plain and with
// coefficients: the states advanced by the exact hold, Heun's method or the
// projection, anti-windup, hysteresis, saturation and the fault test); and
// the three observers with their loops over 100 samples each (update(), and the
// loop's step(), which calls the observer's module bound to the interpreter).
#include "amb_flux3/ekf.hpp"
#include "amb_flux3/fl.hpp"
#include "amb_flux3/fl_gap.hpp"
#include "amb_flux3/fl_paper.hpp"
#include "amb_flux3/fl_sign_band.hpp"
#include "amb_flux3/model.hpp"
#include "amb_flywheel/adaptive_xl.hpp"
#include "amb_flywheel/adaptive_xu.hpp"
#include "amb_flywheel/adaptive_yl.hpp"
#include "amb_flywheel/adaptive_yu.hpp"
#include "amb_flywheel/model.hpp"
#include "amb_flywheel/pid_xl.hpp"
#include "amb_flywheel/pid_xu.hpp"
#include "amb_flywheel/pid_yl.hpp"
#include "amb_flywheel/pid_yu.hpp"
#include "amb_selfsensing4/currents.hpp"
#include "amb_selfsensing4/flat.hpp"
#include "amb_selfsensing4/flat_placed.hpp"
#include "amb_selfsensing4/flat_placed_selfsensing.hpp"
#include "amb_selfsensing4/flat_x1_x3.hpp"
#include "amb_selfsensing4/model.hpp"
#include "amb_selfsensing4/selfsensing.hpp"
#include "amb_switching_axis/adaptive.hpp"
#include "amb_switching_axis/adaptive_track.hpp"
#include "amb_switching_axis/model.hpp"
#include "amb_switching_axis/pid.hpp"
#include "amb_voltage1/backstepping.hpp"
#include "amb_voltage1/model.hpp"
#include "amb_voltage4/backstepping.hpp"
#include "amb_voltage4/backstepping_spinning.hpp"
#include "amb_voltage4/model.hpp"
#include "pendulum/ekf.hpp"
#include "pendulum/model.hpp"
#include "pendulum/upright_angle.hpp"
#include "planar_arm3/computed_torque.hpp"
#include "planar_arm3/model.hpp"
#include "generated_c.hpp"
#include "lower/interpreter.hpp"
#include "lower/lower.hpp"
#include "support.hpp"

#include <cstring>
#include <random>

using namespace ctrlgen;
using ctrlgen::test::compiled;

namespace {

template <typename Scalar>
using Val = lower::Value<Scalar>;

template <typename Scalar>
bool same_bits(Scalar a, Scalar b) {
    return std::memcmp(&a, &b, sizeof a) == 0 || (std::isnan(a) && std::isnan(b));
}

template <typename Vector>
Vector random_vector(std::mt19937_64& rng, double scale) {
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    Vector v{};
    for (int i = 0; i < Vector::size(); ++i) v[i] = static_cast<std::remove_reference_t<decltype(v[0])>>(scale * unit(rng));
    return v;
}

template <typename Container>
Val<std::remove_cv_t<std::remove_reference_t<decltype(std::declval<Container>().data[0])>>> value_of(const Container& c, int n) {
    using Scalar = std::remove_cv_t<std::remove_reference_t<decltype(c.data[0])>>;
    return Val<Scalar>::vector(std::vector<Scalar>(c.data, c.data + n));
}

// Counts entries whose bits differ between the compiled function and the interpreted one.
template <typename Scalar, typename Container>
int differing(const Container& compiled_result, const Val<Scalar>& interpreted, int n, const std::string& what) {
    int differ = 0;
    if (static_cast<int>(interpreted.numbers.size()) != n) {
        ADD_FAILURE() << what << ": " << interpreted.numbers.size() << " entries, compiled " << n;
        return n;
    }
    for (int i = 0; i < n; ++i)
        if (!same_bits(compiled_result.data[i], interpreted.numbers[static_cast<size_t>(i)]) && differ++ < 3)
            ADD_FAILURE() << what << "[" << i << "]: compiled " << compiled_result.data[i] << ", interpreted "
                          << interpreted.numbers[static_cast<size_t>(i)];
    return differ;
}

// The six functions of the plant, compiled (Plant's) and interpreted from lower_model(), at 200 random points.
template <typename Scalar, typename Plant>
void check_plant(const std::string& spec, double state_scale) {
    const Model& m = compiled(spec).model;
    const lower::Module module = lower::lower_model(m);
    const lower::Interpreter<Scalar> program(module);
    using State = typename Plant::template State<Scalar>;
    using Input = typename Plant::template Input<Scalar>;
    using Disturbance = typename Plant::template Disturbance<Scalar>;
    const typename Plant::template Params<Scalar> p{};
    Val<Scalar> params = Val<Scalar>::record_of("Params");
    for (const Parameter& q : m.parameters)
        if (!q.fold) params.set(q.name, Val<Scalar>::scalar(static_cast<Scalar>(q.value)));
    std::mt19937_64 rng(11);
    int differ = 0;
    const int n = State::size(), inputs = Input::size(), outputs = static_cast<int>(m.outputs.size());
    for (int k = 0; k < 200; ++k) {
        const State x = random_vector<State>(rng, state_scale);
        const Input u = random_vector<Input>(rng, 4.0);
        const Disturbance d = random_vector<Disturbance>(rng, 1.0);
        const auto run = [&](const std::string& name, bool with_inputs) {
            typename lower::Interpreter<Scalar>::Bindings b{{"p", params}, {"x", value_of(x, n)}};
            if (with_inputs) {
                b["u"] = value_of(u, inputs);
                b["d"] = value_of(d, Disturbance::size());
            }
            return program.run(name, b).result;
        };
        differ += differing(Plant::drift(p, x), run("drift", false), n, spec + " drift");
        differ += differing(Plant::input_matrix(p, x), run("input_matrix", false), n * inputs, spec + " input_matrix");
        differ += differing(Plant::rate(p, x, u, d), run("rate", true), n, spec + " rate");
        differ += differing(Plant::outputs(p, x), run("outputs", false), outputs, spec + " outputs");
        differ += differing(Plant::state_jacobian(p, x, u, d), run("state_jacobian", true), n * n, spec + " state_jacobian");
        differ += differing(Plant::output_jacobian(p, x), run("output_jacobian", false), outputs * n, spec + " output_jacobian");
    }
    EXPECT_EQ(differ, 0) << spec;
}

#define PLANT_TRAITS(NAME, NS)                                                                              \
    struct NAME {                                                                                           \
        template <typename S> using Params = NS::Params<S>;                                                 \
        template <typename S> using State = NS::StateVector<S>;                                             \
        template <typename S> using Input = NS::InputVector<S>;                                             \
        template <typename S> using Disturbance = NS::DisturbanceVector<S>;                                 \
        template <typename... A> static auto drift(const A&... a) { return NS::drift(a...); }               \
        template <typename... A> static auto input_matrix(const A&... a) { return NS::input_matrix(a...); } \
        template <typename... A> static auto rate(const A&... a) { return NS::rate(a...); }                 \
        template <typename... A> static auto outputs(const A&... a) { return NS::outputs(a...); }           \
        template <typename... A> static auto state_jacobian(const A&... a) { return NS::state_jacobian(a...); } \
        template <typename... A> static auto output_jacobian(const A&... a) { return NS::output_jacobian(a...); } \
    };
PLANT_TRAITS(Flux3, amb_flux3)
PLANT_TRAITS(Flywheel, amb_flywheel)
PLANT_TRAITS(SelfSensing4, amb_selfsensing4)
PLANT_TRAITS(SwitchingAxis, amb_switching_axis)
PLANT_TRAITS(Voltage1, amb_voltage1)
PLANT_TRAITS(Voltage4, amb_voltage4)
PLANT_TRAITS(Arm, planar_arm3)
#undef PLANT_TRAITS

template <typename Scalar>
void check_plants() {
    const double gap = 4e-4;  // within every bearing's air gap
    check_plant<Scalar, Flux3>("amb_flux3.toml", gap);
    check_plant<Scalar, Flywheel>("amb_flywheel.toml", gap);
    check_plant<Scalar, SelfSensing4>("amb_selfsensing4.toml", gap);
    check_plant<Scalar, SwitchingAxis>("amb_switching_axis.toml", gap);
    check_plant<Scalar, Voltage1>("amb_voltage1.toml", gap);
    check_plant<Scalar, Voltage4>("amb_voltage4.toml", gap);
    check_plant<Scalar, Arm>("planar_arm3.toml", 1.0);
}

// ---------------------------------------------------------------- laws

// The function `name` (variant) of the module whose arguments are `names`
// (an unnamed one, which the function does not read, stands for any).
const lower::Function& function_of(const lower::Module& module, const std::string& name, const std::string& variant,
                                   const std::vector<std::string>& names) {
    for (const lower::Function& f : module.functions) {
        if (f.name != name || f.variant != variant || f.arguments.size() != names.size()) continue;
        bool same = true;
        for (size_t i = 0; i < names.size(); ++i) same = same && (f.arguments[i].name == names[i] || f.arguments[i].name.empty());
        if (same) return f;
    }
    throw std::runtime_error("no " + name + " (" + variant + ") of those arguments");
}

// The bindings f takes of `all` (an unnamed argument is not read: left unbound).
template <typename Scalar>
typename lower::Interpreter<Scalar>::Bindings taken(const lower::Function& f, const typename lower::Interpreter<Scalar>::Bindings& all) {
    typename lower::Interpreter<Scalar>::Bindings out;
    for (const lower::Argument& a : f.arguments)
        if (const auto it = all.find(a.name); !a.name.empty() && it != all.end()) out.insert(*it);
    return out;
}

// Compiled u and mode against the interpreted Output or Control.
template <typename Scalar, typename Result>
int differing_result(const Result& compiled_result, const lower::Interpreter<Scalar>& program, const Val<Scalar>& interpreted,
                     const std::string& what) {
    const Val<Scalar>& u = interpreted.at("u");
    int differ = differing(compiled_result.u, u, static_cast<int>(u.numbers.size()), what + " u");
    if (static_cast<long>(compiled_result.mode) != interpreted.at("mode").whole && differ++ < 3)
        ADD_FAILURE() << what << ": compiled mode " << static_cast<int>(compiled_result.mode) << ", interpreted "
                      << program.mode_name(interpreted.at("mode").whole);
    return differ;
}

// A law over 25 control periods at random measurements (scale `scale`),
// compiled and interpreted side by side from the same Memory{}: step()
// (its Control, and through the next periods the Memory it left) and
// evaluate() at every period; the plain calls and those with coefficients.
template <typename Scalar, typename L>
void check_law_steps(double scale) {
    const Compiled& c = compiled(L::spec);
    const Law* law = nullptr;
    for (const Law& l : c.laws)
        if (l.name == L::law) law = &l;
    ASSERT_NE(law, nullptr) << L::law;
    const lower::Module model = lower::lower_model(c.model), module = lower::lower_law(c.model, printed_law(c.model, *law));
    const lower::Interpreter<Scalar> program(module, &model);
    const std::string y_name = law->reads_outputs ? "y" : "x";
    const typename L::template Params<Scalar> p{};
    const typename L::template Gains<Scalar> gains{};
    const Val<Scalar> params = program.defaults("Params"), gains_value = program.defaults("Gains");
    std::mt19937_64 rng(23);
    int differ = 0, faults = 0;
    for (const bool with_k : {false, true}) {
        typename L::template Memory<Scalar> memory{};
        Val<Scalar> memory_value = program.defaults("Memory");
        const std::string variant = with_k ? "coefficients" : "";
        std::vector<std::string> names = {"p", "c", y_name, "memory", "dt"};
        if (with_k) names.insert(names.begin(), "k");
        const lower::Function& step = function_of(module, "step", variant, names);
        names.pop_back();
        const lower::Function& evaluate = function_of(module, "evaluate", variant, names);
        const auto k = L::coefficients(p, gains);
        const Val<Scalar> k_value = program.run("coefficients", {{"p", params}, {"c", gains_value}}).result;
        for (int period = 0; period < 25; ++period) {
            const auto y = random_vector<typename L::template Measured<Scalar>>(rng, scale);
            const Scalar dt = Scalar(1e-4);
            typename lower::Interpreter<Scalar>::Bindings b{{"p", params}, {"c", gains_value}, {y_name, value_of(y, static_cast<int>(y.size()))},
                                                            {"memory", memory_value}};
            if (with_k) b["k"] = k_value;
            const std::string what = std::string(L::spec) + " " + L::law + (with_k ? " (k)" : "") + " period " + std::to_string(period);
            const auto out = with_k ? L::evaluate(k, p, gains, y, memory) : L::evaluate(p, gains, y, memory);
            differ += differing_result(out, program, program.run(evaluate, taken<Scalar>(evaluate, b)).result, what + " evaluate()");
            b["dt"] = Val<Scalar>::scalar(dt);
            const auto control = with_k ? L::step(k, p, gains, y, memory, dt) : L::step(p, gains, y, memory, dt);
            auto run = program.run(step, taken<Scalar>(step, b));
            differ += differing_result(control, program, run.result, what + " step()");
            if (run.outputs.count("memory")) memory_value = run.outputs.at("memory");
            faults += program.mode_name(run.result.at("mode").whole) == "fault";
        }
    }
    EXPECT_EQ(differ, 0) << L::spec << " " << L::law;
    EXPECT_LT(faults, 25) << L::spec << " " << L::law << ": every period a fault";
}

#define LAW_TRAITS(NAME, SPEC, NS, LAW, MEMORY, MEASURED)                                                \
    struct NAME {                                                                                          \
        static constexpr const char* spec = SPEC;                                                          \
        static constexpr const char* law = #LAW;                                                           \
        template <typename S> using Params = NS::Params<S>;                                                \
        template <typename S> using Gains = NS::LAW::Gains<S>;                                             \
        template <typename S> using Memory = MEMORY;                                                       \
        template <typename S> using Measured = MEASURED;                                                   \
        template <typename... A> static auto coefficients(const A&... a) { return NS::LAW::coefficients(a...); } \
        template <typename... A> static auto evaluate(A&&... a) { return NS::LAW::evaluate(a...); }       \
        template <typename... A> static auto step(A&&... a) { return NS::LAW::step(a...); }               \
    };
LAW_TRAITS(Fl, "amb_flux3.toml", amb_flux3, fl, amb_flux3::fl::Memory, amb_flux3::StateVector<S>)
LAW_TRAITS(FlPaper, "amb_flux3.toml", amb_flux3, fl_paper, amb_flux3::fl_paper::Memory, amb_flux3::StateVector<S>)
LAW_TRAITS(FlSignBand, "amb_flux3.toml", amb_flux3, fl_sign_band, amb_flux3::fl_sign_band::Memory, amb_flux3::StateVector<S>)
LAW_TRAITS(Currents, "amb_selfsensing4.toml", amb_selfsensing4, currents, amb_selfsensing4::currents::Memory,
           amb_selfsensing4::StateVector<S>)
LAW_TRAITS(Flat, "amb_selfsensing4.toml", amb_selfsensing4, flat, amb_selfsensing4::flat::Memory, amb_selfsensing4::StateVector<S>)
LAW_TRAITS(FlatPlaced, "amb_selfsensing4.toml", amb_selfsensing4, flat_placed, amb_selfsensing4::flat_placed::Memory,
           amb_selfsensing4::StateVector<S>)
LAW_TRAITS(FlatX1X3, "amb_selfsensing4.toml", amb_selfsensing4, flat_x1_x3, amb_selfsensing4::flat_x1_x3::Memory,
           amb_selfsensing4::StateVector<S>)
LAW_TRAITS(AxisAdaptive, "amb_switching_axis.toml", amb_switching_axis, adaptive, amb_switching_axis::adaptive::Memory<S>,
           amb_switching_axis::adaptive::MeasurementVector<S>)
LAW_TRAITS(AxisAdaptiveTrack, "amb_switching_axis.toml", amb_switching_axis, adaptive_track,
           amb_switching_axis::adaptive_track::Memory<S>, amb_switching_axis::adaptive_track::MeasurementVector<S>)
LAW_TRAITS(AxisPid, "amb_switching_axis.toml", amb_switching_axis, pid, amb_switching_axis::pid::Memory<S>,
           amb_switching_axis::pid::MeasurementVector<S>)
LAW_TRAITS(AdaptiveXu, "amb_flywheel.toml", amb_flywheel, adaptive_xu, amb_flywheel::adaptive_xu::Memory<S>,
           amb_flywheel::adaptive_xu::MeasurementVector<S>)
LAW_TRAITS(AdaptiveXl, "amb_flywheel.toml", amb_flywheel, adaptive_xl, amb_flywheel::adaptive_xl::Memory<S>,
           amb_flywheel::adaptive_xl::MeasurementVector<S>)
LAW_TRAITS(AdaptiveYu, "amb_flywheel.toml", amb_flywheel, adaptive_yu, amb_flywheel::adaptive_yu::Memory<S>,
           amb_flywheel::adaptive_yu::MeasurementVector<S>)
LAW_TRAITS(AdaptiveYl, "amb_flywheel.toml", amb_flywheel, adaptive_yl, amb_flywheel::adaptive_yl::Memory<S>,
           amb_flywheel::adaptive_yl::MeasurementVector<S>)
LAW_TRAITS(PidXu, "amb_flywheel.toml", amb_flywheel, pid_xu, amb_flywheel::pid_xu::Memory<S>, amb_flywheel::pid_xu::MeasurementVector<S>)
LAW_TRAITS(PidXl, "amb_flywheel.toml", amb_flywheel, pid_xl, amb_flywheel::pid_xl::Memory<S>, amb_flywheel::pid_xl::MeasurementVector<S>)
LAW_TRAITS(PidYu, "amb_flywheel.toml", amb_flywheel, pid_yu, amb_flywheel::pid_yu::Memory<S>, amb_flywheel::pid_yu::MeasurementVector<S>)
LAW_TRAITS(PidYl, "amb_flywheel.toml", amb_flywheel, pid_yl, amb_flywheel::pid_yl::Memory<S>, amb_flywheel::pid_yl::MeasurementVector<S>)
LAW_TRAITS(Voltage1Law, "amb_voltage1.toml", amb_voltage1, backstepping, amb_voltage1::backstepping::Memory<S>,
           amb_voltage1::backstepping::MeasurementVector<S>)
LAW_TRAITS(Voltage4Law, "amb_voltage4.toml", amb_voltage4, backstepping, amb_voltage4::backstepping::Memory<S>,
           amb_voltage4::backstepping::MeasurementVector<S>)
LAW_TRAITS(Voltage4Spinning, "amb_voltage4.toml", amb_voltage4, backstepping_spinning,
           amb_voltage4::backstepping_spinning::Memory<S>, amb_voltage4::backstepping_spinning::MeasurementVector<S>)
LAW_TRAITS(ComputedTorque, "planar_arm3.toml", planar_arm3, computed_torque, planar_arm3::computed_torque::Memory,
           planar_arm3::StateVector<S>)
#undef LAW_TRAITS

template <typename Scalar>
void check_laws() {
    const double gap = 2e-4;
    check_law_steps<Scalar, Fl>(gap);
    check_law_steps<Scalar, FlPaper>(gap);
    check_law_steps<Scalar, FlSignBand>(gap);
    check_law_steps<Scalar, Currents>(gap);
    check_law_steps<Scalar, Flat>(gap);
    check_law_steps<Scalar, FlatPlaced>(gap);
    check_law_steps<Scalar, FlatX1X3>(gap);
    check_law_steps<Scalar, AxisAdaptive>(gap);
    check_law_steps<Scalar, AxisAdaptiveTrack>(gap);
    check_law_steps<Scalar, AxisPid>(gap);
    check_law_steps<Scalar, AdaptiveXu>(gap);
    check_law_steps<Scalar, AdaptiveXl>(gap);
    check_law_steps<Scalar, AdaptiveYu>(gap);
    check_law_steps<Scalar, AdaptiveYl>(gap);
    check_law_steps<Scalar, PidXu>(gap);
    check_law_steps<Scalar, PidXl>(gap);
    check_law_steps<Scalar, PidYu>(gap);
    check_law_steps<Scalar, PidYl>(gap);
    check_law_steps<Scalar, Voltage1Law>(gap);
    check_law_steps<Scalar, Voltage4Law>(gap);
    check_law_steps<Scalar, Voltage4Spinning>(gap);
    check_law_steps<Scalar, ComputedTorque>(0.5);
}

// ---------------------------------------------------------------- observers and loops

// The compiled observer's Estimate against the interpreted one: x, the innovation and the mode.
template <typename Scalar, typename Estimate>
int differing_estimate(const Estimate& compiled_estimate, const lower::Interpreter<Scalar>& observer, const Val<Scalar>& interpreted,
                       const std::string& what) {
    int differ = differing(compiled_estimate.x, interpreted.at("x"), compiled_estimate.x.size(), what + " x");
    differ += differing(compiled_estimate.innovation, interpreted.at("innovation"), compiled_estimate.innovation.size(),
                        what + " innovation");
    if (static_cast<long>(compiled_estimate.mode) != interpreted.at("mode").whole && differ++ < 3)
        ADD_FAILURE() << what << ": compiled mode " << static_cast<int>(compiled_estimate.mode) << ", interpreted "
                      << observer.mode_name(interpreted.at("mode").whole);
    return differ;
}

// An observer's update() and its loop's step() over 100 samples each, compiled and interpreted side by side from
// Memory{} and Loop{}: the measurements the model's outputs at a random state (each state of `scale`) plus noise
// of a hundredth of them, a random input (of `input`) to update(), one measurement not finite at every 9th sample
// (the fault mode, the estimate held). The loop's module is interpreted with the observer's bound to it.
template <typename Scalar, typename O>
void check_observer_loop(double scale, double input) {
    const Compiled& c = compiled(O::spec);
    const Observer* observer = nullptr;
    for (const Observer& o : c.observers)
        if (o.name == O::observer) observer = &o;
    const Law* law = nullptr;
    for (const Law& l : c.laws)
        if (l.name == O::loop) law = &l;
    ASSERT_NE(observer, nullptr) << O::observer;
    ASSERT_NE(law, nullptr) << O::loop;
    const lower::Module model = lower::lower_model(c.model);
    const std::vector<lower::Module> observers{lower::lower_observer(c.model, *observer)};
    const lower::Module loop_module = lower::lower_law(c.model, printed_law(c.model, *law));
    ASSERT_EQ(used_modules(loop_module, observers).size(), 1u) << O::loop << " uses " << O::observer;
    const lower::Interpreter<Scalar> estimator(observers[0], &model);
    lower::Interpreter<Scalar> loop_program(loop_module, &model);
    const lower::Interpreter<Scalar> unbound(loop_module, &model);
    loop_program.bind(observers[0]);
    const typename O::template Params<Scalar> p{};
    const typename O::template ObserverGains<Scalar> oc{};
    const typename O::template LawGains<Scalar> lc{};
    typename O::template Memory<Scalar> memory{};
    typename O::template Loop<Scalar> loop{};
    const Val<Scalar> params = estimator.defaults("Params"), oc_value = estimator.defaults("Gains");
    const Val<Scalar> lc_value = loop_program.defaults("Gains");
    Val<Scalar> memory_value = estimator.defaults("Memory"), loop_value = loop_program.defaults("Loop");
    // Without the observer's module bound, its update() is no function to run: an error that says so.
    try {
        const std::vector<Scalar> y0(observer->measured.size(), Scalar(0));
        unbound.run(unbound.function("step", "loop"), {{"p", params}, {"c", lc_value}, {"oc", oc_value}, {"y", Val<Scalar>::vector(y0)},
                                                       {"loop", loop_value}, {"dt", Val<Scalar>::scalar(Scalar(5e-5))}});
        ADD_FAILURE() << O::loop << ": the loop step ran without its observer bound";
    } catch (const lower::InterpreterError& e) {
        EXPECT_NE(std::string(e.what()).find("not bound"), std::string::npos) << e.what();
    }
    std::mt19937_64 rng(29);
    std::normal_distribution<double> noise(0.0, 0.01);
    int differ = 0, faults = 0, estimating = 0;
    for (int sample = 0; sample < 100; ++sample) {
        const auto x = random_vector<typename O::template State<Scalar>>(rng, scale);
        const auto outputs = O::outputs(p, x);
        typename O::template Measured<Scalar> y{};
        for (int j = 0; j < y.size(); ++j) {
            const Scalar clean = outputs[static_cast<int>(observer->measured[static_cast<size_t>(j)])];
            y[j] = static_cast<Scalar>(clean * (1.0 + noise(rng)));
        }
        if (sample % 9 == 8) y[sample % y.size()] = std::numeric_limits<Scalar>::quiet_NaN();
        const auto u = random_vector<typename O::template Input<Scalar>>(rng, input);
        const Scalar dt = Scalar(5e-5);
        const std::string what = std::string(O::spec) + " sample " + std::to_string(sample);
        const auto estimate = O::update(p, oc, y, u, memory, dt);
        auto run = estimator.run("update", {{"p", params}, {"c", oc_value}, {"y", value_of(y, y.size())}, {"u", value_of(u, u.size())},
                                           {"memory", memory_value}, {"dt", Val<Scalar>::scalar(dt)}});
        differ += differing_estimate(estimate, estimator, run.result, what + " " + O::observer + " update()");
        memory_value = run.outputs.at("memory");
        faults += estimator.mode_name(run.result.at("mode").whole) == "fault";
        estimating += estimator.mode_name(run.result.at("mode").whole) == "estimating";
        const auto control = O::step(p, lc, oc, y, loop, dt);
        auto step = loop_program.run(loop_program.function("step", "loop"), {{"p", params}, {"c", lc_value}, {"oc", oc_value},
                                                                          {"y", value_of(y, y.size())}, {"loop", loop_value},
                                                                          {"dt", Val<Scalar>::scalar(dt)}});
        differ += differing_result(control, loop_program, step.result, what + " " + O::loop + " step()");
        loop_value = step.outputs.at("loop");
        differ += differing(loop.estimate, loop_value.at("estimate"), loop.estimate.size(), what + " loop.estimate");
        differ += differing(loop.applied, loop_value.at("applied"), loop.applied.size(), what + " loop.applied");
    }
    EXPECT_EQ(differ, 0) << O::spec << " " << O::observer << ", " << O::loop;
    EXPECT_EQ(faults, 11) << "every 9th sample not finite: the fault mode, and no other";
    EXPECT_GT(estimating, 0);
}

#define OBSERVER_TRAITS(NAME, SPEC, NS, OBSERVER, LOOP)                                                    \
    struct NAME {                                                                                          \
        static constexpr const char* spec = SPEC;                                                          \
        static constexpr const char* observer = #OBSERVER;                                                 \
        static constexpr const char* loop = #LOOP;                                                         \
        template <typename S> using Params = NS::Params<S>;                                                \
        template <typename S> using State = NS::StateVector<S>;                                            \
        template <typename S> using Input = NS::InputVector<S>;                                            \
        template <typename S> using Measured = NS::OBSERVER::MeasurementVector<S>;                         \
        template <typename S> using ObserverGains = NS::OBSERVER::Gains<S>;                                \
        template <typename S> using Memory = NS::OBSERVER::Memory<S>;                                      \
        template <typename S> using LawGains = NS::LOOP::Gains<S>;                                         \
        template <typename S> using Loop = NS::LOOP::Loop<S>;                                              \
        template <typename... A> static auto outputs(const A&... a) { return NS::outputs(a...); }         \
        template <typename... A> static auto update(A&&... a) { return NS::OBSERVER::update(a...); }      \
        template <typename... A> static auto step(A&&... a) { return NS::LOOP::step(a...); }              \
    };
OBSERVER_TRAITS(FluxGap, "amb_flux3.toml", amb_flux3, ekf, fl_gap)
OBSERVER_TRAITS(SelfSensing, "amb_selfsensing4.toml", amb_selfsensing4, selfsensing, flat_placed_selfsensing)
OBSERVER_TRAITS(Pendulum, "pendulum.toml", pendulum, ekf, upright_angle)
#undef OBSERVER_TRAITS

template <typename Scalar>
void check_observers() {
    check_observer_loop<Scalar, FluxGap>(2e-4, 4.0);
    check_observer_loop<Scalar, SelfSensing>(2e-4, 4.0);
    check_observer_loop<Scalar, Pendulum>(0.5, 1.0);
}

}  // namespace

TEST(InterpretedCode, PlantsBitForBitInDouble) { check_plants<double>(); }
TEST(InterpretedCode, PlantsBitForBitInFloat) { check_plants<float>(); }
TEST(InterpretedCode, LawsBitForBitInDouble) { check_laws<double>(); }
TEST(InterpretedCode, LawsBitForBitInFloat) { check_laws<float>(); }
TEST(InterpretedCode, ObserversAndLoopsBitForBitInDouble) { check_observers<double>(); }
TEST(InterpretedCode, ObserversAndLoopsBitForBitInFloat) { check_observers<float>(); }
