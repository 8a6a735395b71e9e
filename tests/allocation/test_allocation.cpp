// Generated code must never touch the heap (README.md, "Using a generated header"). Every
// function of every header in generated/ (the X-macro lists of
// generated_headers.hpp) is called 10^5 times, for float and double, on states
// spread over the model's operating region, with the global allocation
// functions replaced by counting ones (counting_allocator.cpp); no call into
// the heap may happen in between. CountingAllocator checks that the counts do
// see heap use, so a zero means something.
#include "counting_allocator.hpp"
#include "generated_headers.hpp"
#include "regions.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <new>
#include <type_traits>
#include <utility>

using namespace ctrlgen::test;  // the regions, Sequence, uniform_vector (regions.hpp)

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

// The sum of a ctrlgen::Vector's or ctrlgen::Matrix's entries.
template <typename VectorOrMatrix>
double checksum(const VectorOrMatrix& v) noexcept {
    double sum = 0;
    for (const auto e : v.data) sum += static_cast<double>(e);
    return sum;
}

// The sum of a Coefficients' fields (Scalars, none in an empty one).
template <typename Scalar, typename Coefficients>
double coefficient_sum(const Coefficients& k) noexcept {
    double sum = 0;
    for (size_t i = 0; (i + 1) * sizeof(Scalar) <= sizeof k; ++i) {
        Scalar v;
        std::memcpy(&v, reinterpret_cast<const char*>(&k) + i * sizeof(Scalar), sizeof v);
        sum += static_cast<double>(v);
    }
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
        /* Runtime parameters: the coefficients computed ahead, and the calls that take them. */   \
        expect_heap_free(#spec "::" #controller "::coefficients", [&](Sequence& s) {               \
            static_cast<void>(s);                                                                  \
            return coefficient_sum<Scalar>(spec::controller::coefficients(p, c));                  \
        });                                                                                        \
        const auto k = spec::controller::coefficients(p, c);                                       \
        expect_controller_heap_free(#spec "::" #controller "::evaluate(k)", [&](Sequence& s) {     \
            const auto y = spec::controller::measure(p, spec##_region<Scalar>(s));                 \
            return spec::controller::evaluate(k, p, c, y, memory);                                 \
        });                                                                                        \
        expect_heap_free(#spec "::" #controller "::step(k)", [&](Sequence& s) {                    \
            const auto y = spec::controller::measure(p, spec##_region<Scalar>(s));                 \
            spec::controller::ControllerMemory<Scalar> fresh{};                                    \
            return checksum(spec::controller::step(k, p, c, y, fresh, Scalar(1e-5)).u);            \
        });                                                                                        \
    }

// An observer's update() over a sequence of samples in the region (its memory evolving), and a loop's step().
#define TEST_OBSERVER(spec, observer)                                                              \
    TYPED_TEST(HeapFree, spec##_##observer) {                                                      \
        using Scalar = TypeParam;                                                                  \
        const spec::Params<Scalar> p{};                                                            \
        const spec::observer::Gains<Scalar> c{};                                                   \
        spec::observer::Memory<Scalar> memory{};                                                   \
        expect_heap_free(#spec "::" #observer "::update", [&](Sequence& s) {                       \
            const auto y = spec::observer::measure(p, spec##_region<Scalar>(s));                   \
            const auto u = uniform_vector<spec::InputVector<Scalar>>(s, kMaxVoltage);              \
            return checksum(spec::observer::update(p, c, y, u, memory, Scalar(5e-5)).x);           \
        });                                                                                        \
    }

#define TEST_LOOP(spec, controller, observer)                                                      \
    TYPED_TEST(HeapFree, spec##_##controller##_loop) {                                             \
        using Scalar = TypeParam;                                                                  \
        const spec::Params<Scalar> p{};                                                            \
        const spec::controller::Gains<Scalar> c{};                                                 \
        const spec::observer::Gains<Scalar> oc{};                                                  \
        spec::controller::Loop<Scalar> loop{};                                                     \
        expect_heap_free(#spec "::" #controller "::step(loop)", [&](Sequence& s) {                 \
            const auto y = spec::observer::measure(p, spec##_region<Scalar>(s));                   \
            return checksum(spec::controller::step(p, c, oc, y, loop, Scalar(5e-5)).u);            \
        });                                                                                        \
    }

CTRLGEN_FOR_EACH_MODEL(TEST_MODEL)
CTRLGEN_FOR_EACH_CONTROLLER(TEST_CONTROLLER)
CTRLGEN_FOR_EACH_OBSERVER(TEST_OBSERVER)
CTRLGEN_FOR_EACH_LOOP(TEST_LOOP)
