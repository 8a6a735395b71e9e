// Runtime parameters computed ahead (issue 11): every generated controller has
// Coefficients<Scalar>, coefficients(p, c) and overloads of evaluate, control
// and step (and controller_rates) that take the coefficients as k. For every
// controller in generated/ (the X-macro list of generated_headers.hpp), in
// float and double, at states spread over the model's operating region:
//   - the k overloads give the plain calls' mode and u (to the bit here; see
//     kTolerance), and step() leaves the same memory behind (the next step
//     agrees too);
//   - after a parameter or a gain changes (each in turn, by 10 %), the k
//     overloads with the recomputed coefficients agree with the plain calls at
//     the changed values, and some change moves u: the coefficients do
//     follow the parameters, and a caller that forgets to recompute them gets
//     the old law (checked too, so that the test is not vacuous).
#include "generated_headers.hpp"
#include "regions.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <string>
#include <type_traits>

using namespace ctrlgen::test;  // the regions, Sequence (regions.hpp)

namespace {

constexpr int kStates = 500;

// Equal as numbers, or both NaN.
template <typename Scalar>
bool same(Scalar a, Scalar b) noexcept {
    return a == b || (std::isnan(a) && std::isnan(b));
}

// The largest relative difference the k overloads showed, and how many inputs
// differed at all, over the test so far (printed at its end).
struct Differences {
    double largest = 0;
    long differing = 0, compared = 0;
};
Differences differences;

// coefficients() computes each coefficient as the plain call does (the same
// factors shared as temporaries, a division by a parameter kept a division),
// so the k overloads give the plain calls' u to the bit on x86-64 (every law,
// as the printed counts show). The tolerance leaves room for a compiler that
// contracts a multiply-add differently in the two: 1e-15 relative in double,
// two roundings in float; the mode must be the same.
template <typename Scalar>
constexpr double kTolerance = sizeof(Scalar) == sizeof(float) ? 2.4e-7 : 1e-15;

template <typename Result>
::testing::AssertionResult same_result(const Result& plain, const Result& with_k) {
    if (plain.mode != with_k.mode)
        return ::testing::AssertionFailure() << "mode " << static_cast<int>(plain.mode) << " vs "
                                             << static_cast<int>(with_k.mode);
    for (size_t j = 0; j < std::size(plain.u.data); ++j) {
        const auto a = plain.u.data[j], b = with_k.u.data[j];
        using Scalar = std::decay_t<decltype(a)>;
        ++differences.compared;
        if (same(a, b)) continue;
        ++differences.differing;
        const double scale = std::max(std::abs(static_cast<double>(a)), std::abs(static_cast<double>(b)));
        const double relative = std::abs(static_cast<double>(a) - static_cast<double>(b)) / scale;
        differences.largest = std::max(differences.largest, std::isnan(relative) ? 1.0 : relative);
        if (!(relative <= kTolerance<Scalar>))
            return ::testing::AssertionFailure() << "u[" << j << "] " << a << " vs " << b << " (relative " << relative
                                                 << ")";
    }
    return ::testing::AssertionSuccess();
}

// A struct of Scalars (Params, Gains, a Reference) as an array of them.
template <typename Scalar, typename Struct>
constexpr size_t scalars_in() {
    if constexpr (std::is_empty_v<Struct>) {
        return 0;  // the Params of a spec without parameters (the kinematic unicycle)
    } else {
        static_assert(std::is_trivially_copyable_v<Struct> && sizeof(Struct) % sizeof(Scalar) == 0);
        return sizeof(Struct) / sizeof(Scalar);
    }
}
template <typename Scalar, typename Struct>
Scalar get(const Struct& s, size_t i) {
    Scalar v;
    std::memcpy(&v, reinterpret_cast<const char*>(&s) + i * sizeof(Scalar), sizeof(Scalar));
    return v;
}
template <typename Scalar, typename Struct>
void set(Struct& s, size_t i, Scalar v) {
    std::memcpy(reinterpret_cast<char*>(&s) + i * sizeof(Scalar), &v, sizeof(Scalar));
}

template <typename Scalar>
class Coefficients : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(Coefficients, Scalars);

}  // namespace

// The plain calls and the k overloads at kStates states (and a reference, for
// a tracking law); `changed` counts the states where u differs from `base`'s.
#define COMPARE_CALLS(spec, controller, P, C, K, MOVED, BASE_P, BASE_C)                            \
    do {                                                                                           \
        namespace law = spec::controller;                                                          \
        Sequence s;                                                                                \
        law::ControllerMemory<Scalar> plain_memory{}, k_memory{};                                  \
        for (int i = 0; i < kStates; ++i) {                                                        \
            const auto y = law::measure(P, spec##_region<Scalar>(s));                              \
            SCOPED_TRACE(#spec "::" #controller " state " + std::to_string(i));                    \
            if constexpr (law::kTracks) {                                                          \
                using R = law::Reference<Scalar>;                                                  \
                R r{};                                                                             \
                for (size_t j = 0; j < scalars_in<Scalar, R>(); ++j)                               \
                    set<Scalar>(r, j, s.template uniform<Scalar>(-1e-4, 1e-4));                  \
                EXPECT_TRUE(same_result(law::evaluate(P, C, y, r, plain_memory),                   \
                                        law::evaluate(K, P, C, y, r, k_memory)));                  \
                EXPECT_TRUE(same_result(law::control(P, C, y, r, plain_memory),                    \
                                        law::control(K, P, C, y, r, k_memory)));                   \
                EXPECT_TRUE(same_result(law::step(P, C, y, r, plain_memory, Scalar(5e-5)),         \
                                        law::step(K, P, C, y, r, k_memory, Scalar(5e-5))));        \
            }                                                                                      \
            const auto plain = law::evaluate(P, C, y, plain_memory);                               \
            EXPECT_TRUE(same_result(plain, law::evaluate(K, P, C, y, k_memory)));                  \
            EXPECT_TRUE(same_result(law::control(P, C, y, plain_memory),                           \
                                    law::control(K, P, C, y, k_memory)));                          \
            /* Two periods from the initial memory: the first leaves the same memory, or the */    \
            /* second differs. (Random measurements are no trajectory to adapt on.)          */    \
            law::ControllerMemory<Scalar> a{}, b{};                                                \
            for (int period = 0; period < 2; ++period)                                             \
                EXPECT_TRUE(same_result(law::step(P, C, y, a, Scalar(5e-5)),                       \
                                        law::step(K, P, C, y, b, Scalar(5e-5))));                  \
            if (MOVED) {                                                                           \
                law::ControllerMemory<Scalar> fresh{};                                             \
                const auto base = law::evaluate(BASE_P, BASE_C, y, fresh);                         \
                for (size_t j = 0; j < std::size(base.u.data); ++j)                                \
                    if (!same(base.u.data[j], plain.u.data[j])) {                                  \
                        ++*MOVED;                                                                  \
                        break;                                                                     \
                    }                                                                              \
            }                                                                                      \
        }                                                                                          \
    } while (false)

// Reference names a type in every controller's namespace (declared again where the law
// tracks, incomplete where it does not), so that the `if constexpr (law::kTracks)`
// branch compiles for every law; only tracking laws instantiate it.
#define TEST_COEFFICIENTS(spec, controller)                                                        \
    namespace spec {                                                                               \
    namespace controller {                                                                         \
    template <typename Scalar>                                                                     \
    struct Reference;                                                                              \
    }                                                                                              \
    }                                                                                              \
    TYPED_TEST(Coefficients, spec##_##controller) {                                                \
        using Scalar = TypeParam;                                                                  \
        namespace law = spec::controller;                                                          \
        const spec::Params<Scalar> p{};                                                            \
        const law::Gains<Scalar> c{};                                                              \
        const law::Coefficients<Scalar> k = law::coefficients(p, c);                               \
        COMPARE_CALLS(spec, controller, p, c, k, static_cast<int*>(nullptr), p, c);                \
        /* Each parameter, then each gain, 10 % larger: coefficients recomputed. */                \
        int moved = 0, stale_differs = 0;                                                          \
        constexpr size_t np = scalars_in<Scalar, spec::Params<Scalar>>();                          \
        constexpr size_t nc = scalars_in<Scalar, law::Gains<Scalar>>();                            \
        for (size_t i = 0; i < np + nc; ++i) {                                                     \
            SCOPED_TRACE((i < np ? "parameter " : "gain ") + std::to_string(i < np ? i : i - np)); \
            spec::Params<Scalar> p2 = p;                                                           \
            law::Gains<Scalar> c2 = c;                                                             \
            if (i < np) set<Scalar>(p2, i, get<Scalar>(p, i) * Scalar(1.1));                       \
            else set<Scalar>(c2, i - np, get<Scalar>(c, i - np) * Scalar(1.1));                    \
            const law::Coefficients<Scalar> k2 = law::coefficients(p2, c2);                        \
            COMPARE_CALLS(spec, controller, p2, c2, k2, &moved, p, c);                             \
            /* The old coefficients with the new parameters: not the new law somewhere, */         \
            /* where the law has coefficients that changed. */                                     \
            if (std::memcmp(&k, &k2, sizeof k) != 0) {                                             \
                const Differences counted = differences; /* these are meant to differ */           \
                Sequence s;                                                                        \
                for (int n = 0; n < kStates; ++n) {                                                \
                    const auto y = law::measure(p2, spec##_region<Scalar>(s));                     \
                    law::ControllerMemory<Scalar> m1{}, m2{};                                      \
                    if (!same_result(law::evaluate(p2, c2, y, m1), law::evaluate(k, p2, c2, y, m2))) { \
                        ++stale_differs;                                                           \
                        break;                                                                     \
                    }                                                                              \
                }                                                                                  \
                differences = counted;                                                             \
            }                                                                                      \
        }                                                                                          \
        EXPECT_GT(moved, 0) << "no parameter or gain changes u";                                   \
        std::printf("%s::%s: %ld of %ld inputs differ from the plain call's, by at most %.3g relative\n", \
                    #spec, #controller, differences.differing, differences.compared, differences.largest); \
        differences = {};                                                                          \
        if constexpr (sizeof(law::Coefficients<Scalar>) > 1) {                                     \
            EXPECT_GT(stale_differs, 0) << "the coefficients change nothing";                      \
        }                                                                                          \
    }

CTRLGEN_FOR_EACH_CONTROLLER(TEST_COEFFICIENTS)
