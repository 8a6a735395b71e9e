// The interpreter is a model of the generated code: a lowered function run
// by it (generator/lower/interpreter.hpp) gives the bits the compiled header
// printed from the same program gives, in double and in float, at random
// points: the same operations in the same order, each rounded alike. Here
// for the plants whose headers the tests build (model.hpp of seven specs).
#include "amb_flux3/model.hpp"
#include "amb_flywheel/model.hpp"
#include "amb_selfsensing4/model.hpp"
#include "amb_switching_axis/model.hpp"
#include "amb_voltage1/model.hpp"
#include "amb_voltage4/model.hpp"
#include "planar_arm3/model.hpp"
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

}  // namespace

TEST(InterpretedCode, PlantsBitForBitInDouble) { check_plants<double>(); }
TEST(InterpretedCode, PlantsBitForBitInFloat) { check_plants<float>(); }
