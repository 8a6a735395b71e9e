// Generated code must never touch the heap (DESIGN.md, "Generated code"). Every
// function of every header in generated/ (the X-macro lists of
// generated_headers.hpp) is called 10^5 times, for float and double, on states
// spread over the model's operating region, with the global allocation
// functions replaced by counting ones (counting_allocator.cpp); no call into
// the heap may happen in between. CountingAllocator checks that the counts do
// see heap use, so a zero means something.
#include "counting_allocator.hpp"
#include "generated_headers.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <type_traits>
#include <utility>

namespace {

using ctrlgen::test::heap_calls;
using ctrlgen::test::reset_heap_calls;

constexpr int kCalls = 100000;

// Runs f and expects exactly one allocation and one deallocation from it.
template <typename AllocateAndFree>
void expect_counted_once(const char* what, AllocateAndFree&& f) {
    reset_heap_calls();
    f();
    const auto seen = heap_calls();
    EXPECT_EQ(seen.allocations, 1u) << what;
    EXPECT_EQ(seen.deallocations, 1u) << what;
}

// The volatile pointers keep the compiler from eliding the new/delete pairs.
TEST(CountingAllocator, CountsEveryFormOfHeapUse) {
    struct alignas(4 * __STDCPP_DEFAULT_NEW_ALIGNMENT__) OverAligned {
        char bytes[4 * __STDCPP_DEFAULT_NEW_ALIGNMENT__];
    };
    expect_counted_once("new int", [] { int* volatile p = new int(1); delete p; });
    expect_counted_once("new int[]", [] { int* volatile p = new int[4]; delete[] p; });
    expect_counted_once("nothrow new", [] { int* volatile p = new (std::nothrow) int(1); delete p; });
    expect_counted_once("aligned new", [] { OverAligned* volatile p = new OverAligned; delete p; });
    expect_counted_once("aligned new[]", [] { OverAligned* volatile p = new OverAligned[2]; delete[] p; });
    expect_counted_once("malloc", [] { void* volatile p = std::malloc(8); std::free(p); });
    expect_counted_once("calloc", [] { void* volatile p = std::calloc(2, 8); std::free(p); });
    expect_counted_once("realloc", [] { void* volatile p = std::realloc(nullptr, 8); std::free(p); });
}

// A 64-bit linear congruential generator (Knuth's MMIX constants): the same
// sequence on every platform, unlike <random>'s distributions.
class Sequence {
public:
    // The next value, uniform in [lo, hi), as a Scalar.
    template <typename Scalar>
    Scalar uniform(double lo, double hi) noexcept {
        state_ = state_ * 6364136223846793005u + 1442695040888963407u;
        return static_cast<Scalar>(lo + (hi - lo) * static_cast<double>(state_ >> 11) * 0x1p-53);
    }

private:
    std::uint64_t state_ = 0x853c49e6748fea9bu;
};

// A ctrlgen::Vector with every entry uniform in [-half_width, half_width).
template <typename Vec>
Vec uniform_vector(Sequence& s, double half_width) noexcept {
    using Scalar = std::remove_all_extents_t<decltype(Vec::data)>;
    Vec v{};
    for (auto& e : v.data) e = s.uniform<Scalar>(-half_width, half_width);
    return v;
}

// Operating regions: the rotor within 90% of the air gap s0, a few cm/s, fluxes
// of either sign up to about 1 T over the pole area (1.4e-3 m^2), voltages and
// load forces of either sign.
constexpr double kMaxGapFraction = 0.9;
constexpr double kMaxVelocity = 0.05;  // m/s
constexpr double kMaxFlux = 1.5e-3;    // Wb
constexpr double kMaxVoltage = 50;     // V
constexpr double kMaxForce = 20;       // N

// One SPEC_region per spec in generated/ (the tests below call it by that
// name, so a new spec fails to compile here until it has one).

template <typename Scalar>
amb_flux3::StateVector<Scalar> amb_flux3_region(Sequence& s) noexcept {
    const double max_position = kMaxGapFraction * amb_flux3::Params<double>{}.s0;
    // A quarter of the points in the controllers' singular band |x3| <= 1e-6,
    // so the band branch of each law runs as often as it would near zero flux.
    const double max_flux = s.uniform<double>(0, 1) < 0.25 ? 1e-6 : kMaxFlux;
    return {{s.uniform<Scalar>(-max_position, max_position), s.uniform<Scalar>(-kMaxVelocity, kMaxVelocity),
             s.uniform<Scalar>(-max_flux, max_flux)}};
}

template <typename Scalar>
amb_selfsensing4::StateVector<Scalar> amb_selfsensing4_region(Sequence& s) noexcept {
    const double max_position = kMaxGapFraction * amb_selfsensing4::Params<double>{}.s0;
    return {{s.uniform<Scalar>(-max_position, max_position), s.uniform<Scalar>(-kMaxVelocity, kMaxVelocity),
             s.uniform<Scalar>(-kMaxFlux, kMaxFlux), s.uniform<Scalar>(-kMaxFlux, kMaxFlux)}};
}

template <typename Scalar>
amb_switching_axis::StateVector<Scalar> amb_switching_axis_region(Sequence& s) noexcept {
    const double max_position = kMaxGapFraction * amb_switching_axis::Params<double>{}.X0;
    return {{s.uniform<Scalar>(-max_position, max_position), s.uniform<Scalar>(-kMaxVelocity, kMaxVelocity)}};
}

template <typename Scalar>
amb_flywheel::StateVector<Scalar> amb_flywheel_region(Sequence& s) noexcept {
    // Bearing displacements within the gap, velocities as for the other rotors.
    const double max_position = kMaxGapFraction * 0.0005;
    amb_flywheel::StateVector<Scalar> x{};
    for (int i = 0; i < amb_flywheel::kStates; ++i)
        x[i] = i < amb_flywheel::kStates / 2 ? s.uniform<Scalar>(-max_position, max_position)
                                             : s.uniform<Scalar>(-kMaxVelocity, kMaxVelocity);
    return x;
}

template <typename Scalar>
amb_voltage1::StateVector<Scalar> amb_voltage1_region(Sequence& s) noexcept {
    const double max_position = kMaxGapFraction * amb_voltage1::Params<double>{}.X0;
    return {{s.uniform<Scalar>(-max_position, max_position), s.uniform<Scalar>(-kMaxVelocity, kMaxVelocity),
             s.uniform<Scalar>(-1, 1), s.uniform<Scalar>(-1, 1)}};  // currents around the bias [A]
}

template <typename Scalar>
planar_arm3::StateVector<Scalar> planar_arm3_region(Sequence& s) noexcept {
    // Any joint angles, joint rates up to 3 rad/s.
    planar_arm3::StateVector<Scalar> x{};
    for (int i = 0; i < 3; ++i) x[i] = s.uniform<Scalar>(-3.14159, 3.14159);
    for (int i = 3; i < 6; ++i) x[i] = s.uniform<Scalar>(-3, 3);
    return x;
}

template <typename Scalar>
amb_voltage4::StateVector<Scalar> amb_voltage4_region(Sequence& s) noexcept {
    // Translations and tilts whose bearing displacements stay inside the gap,
    // currents around the bias.
    const amb_voltage4::Params<double> p{};
    const double translation = 0.4 * kMaxGapFraction * p.X0, tilt = 0.4 * kMaxGapFraction * p.X0 / p.l;
    amb_voltage4::StateVector<Scalar> x{};
    const double scale[8] = {translation, kMaxVelocity, translation, kMaxVelocity, tilt, kMaxVelocity / p.l, tilt, kMaxVelocity / p.l};
    for (int i = 0; i < 8; ++i) x[i] = s.uniform<Scalar>(-scale[i], scale[i]);
    for (int i = 8; i < amb_voltage4::kStates; ++i) x[i] = s.uniform<Scalar>(-1, 1);
    return x;
}

// The sum of a ctrlgen::Vector's or ctrlgen::Matrix's entries.
template <typename VectorOrMatrix>
double checksum(const VectorOrMatrix& v) noexcept {
    double sum = 0;
    for (const auto e : v.data) sum += static_cast<double>(e);
    return sum;
}

// Calls call(sequence) kCalls times, each result a double, and expects no call
// into the heap from right before the loop to right after it. The results go
// into a volatile sink so that no call can be optimised away.
template <typename Call>
void expect_heap_free(const char* what, Call&& call) {
    Sequence sequence;
    volatile double sink = 0;
    reset_heap_calls();
    for (int i = 0; i < kCalls; ++i) sink = sink + call(sequence);
    const auto seen = heap_calls();
    EXPECT_EQ(seen.allocations, 0u) << what << " allocated";
    EXPECT_EQ(seen.deallocations, 0u) << what << " deallocated";
    EXPECT_TRUE(std::isfinite(sink)) << what << ": the inputs left its operating region";
}

template <typename Mode, typename = void>
struct has_band : std::false_type {};
template <typename Mode>
struct has_band<Mode, std::void_t<decltype(Mode::band)>> : std::true_type {};

template <typename Mode, typename = void>
struct has_regular : std::false_type {};
template <typename Mode>
struct has_regular<Mode, std::void_t<decltype(Mode::regular)>> : std::true_type {};

constexpr unsigned bit(unsigned mode) noexcept { return 1u << mode; }

// expect_heap_free for a controller's evaluate(x); also expects each of its
// band and regular branches (those it has) to have run, since a branch that
// never ran proves nothing.
template <typename Evaluate>
void expect_controller_heap_free(const char* what, Evaluate&& evaluate) {
    using Mode = decltype(evaluate(std::declval<Sequence&>()).mode);
    unsigned visited = 0;
    expect_heap_free(what, [&](Sequence& s) {
        const auto out = evaluate(s);
        visited |= bit(static_cast<unsigned>(out.mode));
        return checksum(out.u) + static_cast<double>(out.mode);
    });
    if constexpr (has_band<Mode>::value) {
        EXPECT_TRUE(visited & bit(static_cast<unsigned>(Mode::band))) << what << " never ran in the band";
    }
    if constexpr (has_regular<Mode>::value) {
        EXPECT_TRUE(visited & bit(static_cast<unsigned>(Mode::regular))) << what << " never ran regular";
    }
}

template <typename Scalar>
class HeapFree : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(HeapFree, Scalars);

}  // namespace

#define TEST_MODEL(spec)                                                                           \
    TYPED_TEST(HeapFree, spec##_model) {                                                           \
        using Scalar = TypeParam;                                                                  \
        const spec::Params<Scalar> p{};                                                            \
        expect_heap_free(#spec "::drift", [&](Sequence& s) {                                       \
            return checksum(spec::drift(p, spec##_region<Scalar>(s)));                             \
        });                                                                                        \
        expect_heap_free(#spec "::input_matrix", [&](Sequence& s) {                                \
            return checksum(spec::input_matrix(p, spec##_region<Scalar>(s)));                      \
        });                                                                                        \
        expect_heap_free(#spec "::rate", [&](Sequence& s) {                                        \
            const auto x = spec##_region<Scalar>(s);                                               \
            const auto u = uniform_vector<spec::InputVector<Scalar>>(s, kMaxVoltage);              \
            const auto d = uniform_vector<spec::DisturbanceVector<Scalar>>(s, kMaxForce);          \
            return checksum(spec::rate(p, x, u, d));                                               \
        });                                                                                        \
        expect_heap_free(#spec "::outputs", [&](Sequence& s) {                                     \
            return checksum(spec::outputs(p, spec##_region<Scalar>(s)));                           \
        });                                                                                        \
    }

#define TEST_CONTROLLER(spec, controller)                                                          \
    TYPED_TEST(HeapFree, spec##_##controller) {                                                    \
        using Scalar = TypeParam;                                                                  \
        const spec::Params<Scalar> p{};                                                            \
        const spec::controller::Gains<Scalar> c{};                                                 \
        spec::controller::ControllerMemory<Scalar> memory{};                                       \
        expect_controller_heap_free(#spec "::" #controller "::evaluate", [&](Sequence& s) {        \
            const auto y = spec::controller::measure(p, spec##_region<Scalar>(s));           \
            return spec::controller::evaluate(p, c, y, memory);                                    \
        });                                                                                        \
        /* From the initial memory each time: random measurements are no trajectory to adapt on. */ \
        expect_heap_free(#spec "::" #controller "::step", [&](Sequence& s) {                       \
            const auto y = spec::controller::measure(p, spec##_region<Scalar>(s));           \
            spec::controller::ControllerMemory<Scalar> fresh{};                                    \
            return checksum(spec::controller::step(p, c, y, fresh, Scalar(1e-5)).u);               \
        });                                                                                        \
    }

CTRLGEN_FOR_EACH_MODEL(TEST_MODEL)
CTRLGEN_FOR_EACH_CONTROLLER(TEST_CONTROLLER)
