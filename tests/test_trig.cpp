// The runtime's sine and cosine (runtime/ctrlgen/runtime.hpp: ctrlgen::sin,
// ctrlgen::cos; runtime.h: ctrlgen_sin_f, ...): every float of the reduced
// range |x| <= kTrigReducedLimit from 2^-12 on (and every 16th below) against the exact value (double's sin and
// cos, or their Taylor series near 0), within the error docs/performance.md
// states; the C kernels bit for bit the C++ ones there; the kernels compiled
// with every multiply-add fused (-DCTRLGEN_TRIG_FUSED) within a bound too; odd
// and even exactly; and beyond the range, NaN, infinity, double and
// -DCTRLGEN_LIBM_TRIG the C library's values.
#include "ctrlgen/runtime.hpp"
#include "lower/interpreter.hpp"
#include "trig/trig_kernels.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace {

std::uint32_t bits_of(float x) {
    std::uint32_t b;
    std::memcpy(&b, &x, sizeof b);
    return b;
}

float float_of(std::uint32_t b) {
    float x;
    std::memcpy(&x, &b, sizeof x);
    return x;
}

bool same_bits(float a, float b) { return bits_of(a) == bits_of(b); }

// sin and cos of a float, exact to far below a float's last place: double's
// (glibc: within one double ulp, 2^-29 of a float's), and below 2^-6 the Taylor
// series to x^8 (the next term is below 2^-60 of the value), which is faster.
double exact_sin(float xf) {
    const double x = xf, w = x * x;
    if (std::fabs(x) >= 0x1p-6) return std::sin(x);
    return x * (1 - w / 6 * (1 - w / 20 * (1 - w / 42 * (1 - w / 72))));
}

double exact_cos(float xf) {
    const double x = xf, w = x * x;
    if (std::fabs(x) >= 0x1p-6) return std::cos(x);
    return 1 - w / 2 * (1 - w / 12 * (1 - w / 30 * (1 - w / 56)));
}

// |y - exact| in units of the last place of a float at `exact`: 2^(e - 24)
// for |exact| in [2^(e-1), 2^e), at least the smallest subnormal's (2^-149);
// from the bits of the double, not frexp and ldexp (a billion calls).
double ulps(float y, double exact) {
    std::uint64_t b;
    std::memcpy(&b, &exact, sizeof b);
    const std::int64_t exponent = static_cast<std::int64_t>((b >> 52) & 0x7ff);  // 2^(exponent - 1023) <= |exact|
    const std::int64_t ulp_exponent = std::max<std::int64_t>(exponent - 23, 1023 - 149);
    const std::uint64_t ulp_bits = static_cast<std::uint64_t>(ulp_exponent) << 52;
    double ulp;
    std::memcpy(&ulp, &ulp_bits, sizeof ulp);
    return std::fabs(static_cast<double>(y) - exact) / ulp;
}

struct Worst {
    double ulps = 0;
    float at = 0;
    void see(double e, float x) {
        if (e > ulps) ulps = e, at = x;
    }
};

std::string hex(float x) {
    char text[32];
    std::snprintf(text, sizeof text, "%a", static_cast<double>(x));
    return text;
}

const std::uint32_t kLimitBits = bits_of(ctrlgen::kTrigReducedLimit);

// The floats the accuracy tests run over: every float of [2^-12,
// kTrigReducedLimit] and every 16th below, from +0 (228 million, where every
// float of the range would be 1.13 billion, seven in eight of them below
// 2^-12). Below 2^-12 the kernels reduce nothing (j = 0, r = x, lo = 0) and
// sin x = x (1 - x^2/6 ...) differs from x by less than half an ulp: what
// happens there happens in every binade of the sample alike. The tests of
// bits (C against C++, symmetry), whose differences would come from the order
// of operations and show at many floats, take every 5th and every 64th.
constexpr std::uint32_t kDenseFrom = 0x39800000u;  // 2^-12

template <typename Check>
void for_each_float(const Check& check, std::uint32_t dense_step = 1, std::uint32_t sparse_step = 16) {
    for (std::uint32_t b = 0; b < kDenseFrom; b += sparse_step) check(float_of(b));
    for (std::uint32_t b = kDenseFrom; b <= kLimitBits; b += dense_step) check(float_of(b));
}

// The stated bounds (docs/performance.md, "A sine and cosine of bounded
// cost"): the kernels as compiled here, and with every multiply-add fused.
constexpr double kMaxUlps = 0.97, kMaxUlpsFused = 1.0;

// The floats of [0, kTrigReducedLimit] (for_each_float); the negative ones
// follow by symmetry (SinIsOddAndCosEvenBitForBit).
TEST(Trig, EveryFloatOfTheRangeWithinTheStatedUlps) {
    Worst sine, cosine;
    for_each_float([&](float x) {
        sine.see(ulps(ctrlgen::sin(x), exact_sin(x)), x);
        cosine.see(ulps(ctrlgen::cos(x), exact_cos(x)), x);
    });
    EXPECT_LE(sine.ulps, kMaxUlps) << "sin at " << hex(sine.at);
    EXPECT_LE(cosine.ulps, kMaxUlps) << "cos at " << hex(cosine.at);
    // Not 0: the reference does see the kernels' rounding (a check that cannot fail would).
    EXPECT_GT(sine.ulps, 0.5);
    EXPECT_GT(cosine.ulps, 0.5);
    std::printf("sin: at most %.4f ulp (at %s), cos: at most %.4f ulp (at %s)\n", sine.ulps, hex(sine.at).c_str(),
                cosine.ulps, hex(cosine.at).c_str());
}

TEST(Trig, SinIsOddAndCosEvenBitForBit) {
    std::uint64_t odd = 0, even = 0;
    for_each_float([&](float x) {
        odd += !same_bits(ctrlgen::sin(-x), -ctrlgen::sin(x));
        even += !same_bits(ctrlgen::cos(-x), ctrlgen::cos(x));
    }, 5, 64);
    EXPECT_EQ(odd, 0u);
    EXPECT_EQ(even, 0u);
    EXPECT_TRUE(std::signbit(ctrlgen::sin(-0.0f)));
    EXPECT_EQ(ctrlgen::cos(0.0f), 1.0f);
}

// The C twin gives the C++ kernels' bits for the floats of the range, both signs.
TEST(Trig, CKernelsEqualTheCppKernelsBitForBit) {
    std::uint64_t differ = 0;
    float first = 0;
    for_each_float([&](float magnitude) {
        for (const float x : {magnitude, -magnitude}) {
            if (same_bits(trig_c_sin_f_plain(x), ctrlgen::sin(x)) && same_bits(trig_c_cos_f_plain(x), ctrlgen::cos(x)))
                continue;
            if (differ++ == 0) first = x;
        }
    }, 5, 64);
    EXPECT_EQ(differ, 0u) << "first at " << hex(first);
}

// A compiler that fuses multiply-adds where the kernels cannot tell it not to
// (without GCC 12's __builtin_assoc_barrier, or with -DCTRLGEN_TRIG_FUSED; on a
// Cortex-M4F -ffp-contract=fast is GCC's default) rounds differently; the C
// kernels built so (with -mfma on an x86-64 host that has it) are within kMaxUlpsFused.
TEST(Trig, FusedMultiplyAddsWithinTheStatedUlps) {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
    if (!__builtin_cpu_supports("fma")) GTEST_SKIP() << "this processor has no FMA unit";
#else
    GTEST_SKIP() << "the fused build is made on x86-64 only";
#endif
    Worst sine, cosine;
    std::uint64_t fused_differs = 0;
    for_each_float([&](float x) {
        const float s = trig_c_sin_f_fused(x), c = trig_c_cos_f_fused(x);
        sine.see(ulps(s, exact_sin(x)), x);
        cosine.see(ulps(c, exact_cos(x)), x);
        fused_differs += !same_bits(s, ctrlgen::sin(x));
    });
    EXPECT_LE(sine.ulps, kMaxUlpsFused) << "sin at " << hex(sine.at);
    EXPECT_LE(cosine.ulps, kMaxUlpsFused) << "cos at " << hex(cosine.at);
    EXPECT_GT(fused_differs, 0u) << "the fused build is not fused: it checks nothing the plain one does not";
    std::printf("fused: sin at most %.4f ulp (at %s), cos at most %.4f ulp (at %s); %llu sines differ from the plain build\n",
                sine.ulps, hex(sine.at).c_str(), cosine.ulps, hex(cosine.at).c_str(),
                static_cast<unsigned long long>(fused_differs));
}

// Beyond the range, and for NaN and infinity: the C library's sinf and cosf.
TEST(Trig, BeyondTheRangeTheCLibrary) {
    EXPECT_EQ(kLimitBits, ctrlgen::trig_detail::kTrigReducedLimitBits);  // the test the kernels make, on the bits
    EXPECT_EQ(ctrlgen::sin(ctrlgen::kTrigReducedLimit), trig_c_sin_f_plain(ctrlgen::kTrigReducedLimit));
    std::uint64_t differ = 0;
    for (std::uint32_t b = kLimitBits + 1; b < bits_of(std::numeric_limits<float>::infinity()); b += 4099) {
        const float x = float_of(b);
        for (const float y : {x, -x}) {
            differ += !same_bits(ctrlgen::sin(y), std::sin(y)) + !same_bits(ctrlgen::cos(y), std::cos(y));
            differ += !same_bits(trig_c_sin_f_plain(y), std::sin(y)) + !same_bits(trig_c_cos_f_plain(y), std::cos(y));
        }
    }
    EXPECT_EQ(differ, 0u);
    const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
    for (const float x : {nan, -nan, inf, -inf}) {
        EXPECT_TRUE(std::isnan(ctrlgen::sin(x))) << x;
        EXPECT_TRUE(std::isnan(ctrlgen::cos(x))) << x;
        EXPECT_TRUE(std::isnan(trig_c_sin_f_plain(x))) << x;
        EXPECT_TRUE(std::isnan(trig_c_cos_f_plain(x))) << x;
    }
}

// double is std::sin and std::cos (and their C twins sin and cos);
// -DCTRLGEN_LIBM_TRIG makes float's sinf and cosf too.
TEST(Trig, DoubleAndTheEscapeHatchAreTheCLibrary) {
    std::mt19937_64 random(25);
    std::uniform_real_distribution<double> angle(-1e3, 1e3);
    for (int i = 0; i < 100000; ++i) {
        const double x = angle(random);
        const float xf = static_cast<float>(x);
        ASSERT_EQ(ctrlgen::sin(x), std::sin(x)) << x;
        ASSERT_EQ(ctrlgen::cos(x), std::cos(x)) << x;
        ASSERT_EQ(trig_c_sin_d_plain(x), std::sin(x)) << x;
        ASSERT_EQ(trig_c_cos_d_plain(x), std::cos(x)) << x;
        ASSERT_TRUE(same_bits(trig_c_sin_f_libm(xf), std::sin(xf))) << xf;
        ASSERT_TRUE(same_bits(trig_c_cos_f_libm(xf), std::cos(xf))) << xf;
    }
}

// The interpreter (lower/calls.cpp) computes the runtime's sin and cos, so that
// the checks comparing generated code with it hold bit for bit.
TEST(Trig, TheInterpreterComputesTheRuntimes) {
    std::mt19937 random(11);
    std::uniform_real_distribution<float> angle(-300.0f, 300.0f);
    for (int i = 0; i < 20000; ++i) {
        const float x = angle(random);
        for (const char* name : {"sin", "cos"}) {
            std::vector<ctrlgen::lower::Value<float>> args{ctrlgen::lower::Value<float>::scalar(x)};
            const float interpreted = ctrlgen::lower::evaluate_call<float>(name, args).as_scalar();
            const float runtime = std::string(name) == "sin" ? ctrlgen::sin(x) : ctrlgen::cos(x);
            ASSERT_TRUE(same_bits(interpreted, runtime)) << name << "(" << hex(x) << ")";
        }
    }
}

}  // namespace
