// The C runtime (runtime/ctrlgen/runtime.h) against the C++ one
// (runtime/ctrlgen/runtime.hpp): every kernel, double and float, at random
// inputs and at the edges (NaN, infinities, signed zeros, bounds met
// exactly), bit for bit. The C kernels are compiled as C99 by the C compiler
// (tests/c99/runtime_kernels.c) and linked in.
#include "c99/runtime_kernels.h"
#include "ctrlgen/runtime.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <regex>
#include <sstream>
#include <string>

namespace {

template <typename S>
bool same_bits(S a, S b) {
    return std::memcmp(&a, &b, sizeof(S)) == 0;
}

// A random scalar: mostly ordinary values of either sign and wide range,
// sometimes an edge (0, -0, NaN, an infinity, 1, -1).
template <typename S>
S random_scalar(std::mt19937& rng) {
    std::uniform_int_distribution<int> pick(0, 19);
    const int which = pick(rng);
    const S edges[] = {S(0), S(-0.0), std::numeric_limits<S>::quiet_NaN(), std::numeric_limits<S>::infinity(),
                       -std::numeric_limits<S>::infinity(), S(1), S(-1)};
    if (which < 7 && which % 2 == 0) return edges[which];
    std::uniform_real_distribution<double> mantissa(-1.0, 1.0);
    std::uniform_int_distribution<int> exponent(-6, 6);
    return static_cast<S>(std::ldexp(mantissa(rng), exponent(rng)));
}

// A finite random scalar in [-2, 2]; with `coarse`, a multiple of 1/4, so
// that comparisons meet equality often (bounds met exactly).
template <typename S>
S finite_scalar(std::mt19937& rng, bool coarse) {
    if (coarse) return static_cast<S>(std::uniform_int_distribution<int>(-8, 8)(rng)) / S(4);
    return static_cast<S>(std::uniform_real_distribution<double>(-2.0, 2.0)(rng));
}

struct DoubleKernels {
    using S = double;
    static bool all_finite(const S* v, int n, S more) { return c_all_finite_d(v, n, more); }
    static bool limit(S* u, S lo, S hi) { return c_limit_d(u, lo, hi); }
    static S sign(S x) { return c_sign_d(x); }
    static S side(S x) { return c_side_d(x); }
    static S project(S r, S e, S lo, S hi) { return c_project_d(r, e, lo, hi); }
    static S project_step(S e, S i, S lo, S hi) { return c_project_step_d(e, i, lo, hi); }
    static S saturate(S x, S lo, S hi) { return c_saturate_d(x, lo, hi); }
    static void hold_step(const S* ad, const S* bd, const S* z, const S* w, int n, int m, S* out) {
        c_hold_step_d(ad, bd, z, w, n, m, out);
    }
    static void zero_order_hold(const S* a, const S* b, int n, int m, S h, S* ad, S* bd) {
        c_zero_order_hold_d(a, b, n, m, h, ad, bd);
    }
    using Rate = c_linear_rate_d;
    static void heun_step(const Rate* r, S t, S* x, S h) { c_heun_step_d(r, t, x, h); }
};

struct FloatKernels {
    using S = float;
    static bool all_finite(const S* v, int n, S more) { return c_all_finite_f(v, n, more); }
    static bool limit(S* u, S lo, S hi) { return c_limit_f(u, lo, hi); }
    static S sign(S x) { return c_sign_f(x); }
    static S side(S x) { return c_side_f(x); }
    static S project(S r, S e, S lo, S hi) { return c_project_f(r, e, lo, hi); }
    static S project_step(S e, S i, S lo, S hi) { return c_project_step_f(e, i, lo, hi); }
    static S saturate(S x, S lo, S hi) { return c_saturate_f(x, lo, hi); }
    static void hold_step(const S* ad, const S* bd, const S* z, const S* w, int n, int m, S* out) {
        c_hold_step_f(ad, bd, z, w, n, m, out);
    }
    static void zero_order_hold(const S* a, const S* b, int n, int m, S h, S* ad, S* bd) {
        c_zero_order_hold_f(a, b, n, m, h, ad, bd);
    }
    using Rate = c_linear_rate_f;
    static void heun_step(const Rate* r, S t, S* x, S h) { c_heun_step_f(r, t, x, h); }
};

template <typename K>
class CRuntime : public ::testing::Test {};
using ScalarKernels = ::testing::Types<DoubleKernels, FloatKernels>;
TYPED_TEST_SUITE(CRuntime, ScalarKernels);

TYPED_TEST(CRuntime, ScalarKernelsEqualTheCppKernelsBitForBit) {
    using S = typename TypeParam::S;
    std::mt19937 rng(24);
    for (int trial = 0; trial < 20000; ++trial) {
        const bool coarse = trial % 2 == 0;
        const S x = trial % 3 == 0 ? random_scalar<S>(rng) : finite_scalar<S>(rng, coarse);
        S lo = finite_scalar<S>(rng, coarse), hi = finite_scalar<S>(rng, coarse);
        if (lo > hi) std::swap(lo, hi);
        const S e = finite_scalar<S>(rng, coarse), r = trial % 5 == 0 ? random_scalar<S>(rng) : finite_scalar<S>(rng, coarse);
        ASSERT_TRUE(same_bits(TypeParam::sign(x), ctrlgen::sign(x))) << x;
        ASSERT_TRUE(same_bits(TypeParam::side(x), ctrlgen::side(x))) << x;
        ASSERT_TRUE(same_bits(TypeParam::saturate(x, lo, hi), ctrlgen::saturate(x, lo, hi))) << x;
        ASSERT_TRUE(same_bits(TypeParam::project(r, e, lo, hi), ctrlgen::project(r, e, lo, hi))) << r << " " << e;
        ASSERT_TRUE(same_bits(TypeParam::project_step(e, r, lo, hi), ctrlgen::project_step(e, r, lo, hi)))
                << e << " " << r << " [" << lo << ", " << hi << "]";
        if (!std::isnan(x)) {
            S c_u = x, cpp_u = x;
            ASSERT_EQ(TypeParam::limit(&c_u, lo, hi), ctrlgen::limit(cpp_u, lo, hi));
            ASSERT_TRUE(same_bits(c_u, cpp_u));
        }
    }
}

// all_finite(v, more...) of C++ against the C form all_finite(v, n, sum of
// x - x over the more): the same answer for every mix of finite and not.
TYPED_TEST(CRuntime, AllFiniteAgreesWithTheVariadicCppKernel) {
    using S = typename TypeParam::S;
    std::mt19937 rng(7);
    int not_finite = 0;
    for (int trial = 0; trial < 20000; ++trial) {
        ctrlgen::Vector<S, 8> v8;
        ctrlgen::Vector<S, 3> v3;
        for (int i = 0; i < 8; ++i) v8[i] = trial % 4 == 0 ? random_scalar<S>(rng) : finite_scalar<S>(rng, false);
        for (int i = 0; i < 3; ++i) v3[i] = trial % 4 == 1 ? random_scalar<S>(rng) : finite_scalar<S>(rng, false);
        const S a = trial % 7 == 0 ? random_scalar<S>(rng) : finite_scalar<S>(rng, false);
        const S b = trial % 9 == 0 ? random_scalar<S>(rng) : finite_scalar<S>(rng, false);
        const bool cpp8 = ctrlgen::all_finite(v8, a, b), cpp3 = ctrlgen::all_finite(v3), cpp3a = ctrlgen::all_finite(v3, a);
        not_finite += !cpp8;
        ASSERT_EQ(TypeParam::all_finite(v8.data, 8, (a - a) + (b - b)), cpp8);
        ASSERT_EQ(TypeParam::all_finite(v3.data, 3, S(0)), cpp3);
        ASSERT_EQ(TypeParam::all_finite(v3.data, 3, a - a), cpp3a);
    }
    EXPECT_GT(not_finite, 1000);  // both answers were exercised
}

TYPED_TEST(CRuntime, HoldKernelsEqualTheCppKernelsBitForBit) {
    using S = typename TypeParam::S;
    std::mt19937 rng(5);
    for (int trial = 0; trial < 500; ++trial) {
        constexpr int N = 3, M = 2;
        ctrlgen::Matrix<S, N, N> A, Ad;
        ctrlgen::Matrix<S, N, M> B, Bd;
        ctrlgen::Vector<S, N> z;
        ctrlgen::Vector<S, M> w;
        // Entries up to 400 and steps up to 0.1: norms up to ~100, several squarings.
        const S magnitude = static_cast<S>(std::ldexp(1.0, trial % 9));
        for (S& a : A.data) a = magnitude * finite_scalar<S>(rng, false);
        for (S& b : B.data) b = magnitude * finite_scalar<S>(rng, false);
        for (int i = 0; i < N; ++i) z[i] = finite_scalar<S>(rng, false);
        for (int i = 0; i < M; ++i) w[i] = finite_scalar<S>(rng, false);
        const S h = static_cast<S>(std::uniform_real_distribution<double>(1e-4, 0.1)(rng));
        ctrlgen::zero_order_hold(A, B, h, Ad, Bd);
        S c_ad[N * N], c_bd[N * M], c_out[N];
        TypeParam::zero_order_hold(A.data, B.data, N, M, h, c_ad, c_bd);
        for (int i = 0; i < N * N; ++i) ASSERT_TRUE(same_bits(c_ad[i], Ad.data[i])) << trial << " Ad " << i;
        for (int i = 0; i < N * M; ++i) ASSERT_TRUE(same_bits(c_bd[i], Bd.data[i])) << trial << " Bd " << i;
        const ctrlgen::Vector<S, N> next = ctrlgen::hold_step(Ad, Bd, z, w);
        TypeParam::hold_step(c_ad, c_bd, z.data, w.data, N, M, c_out);
        for (int i = 0; i < N; ++i) ASSERT_TRUE(same_bits(c_out[i], next[i]));
    }
}

TYPED_TEST(CRuntime, HeunStepEqualsTheCppKernelBitForBit) {
    using S = typename TypeParam::S;
    std::mt19937 rng(11);
    for (int trial = 0; trial < 500; ++trial) {
        constexpr int N = 4;
        typename TypeParam::Rate rate{};
        rate.n = N;
        for (int i = 0; i < N * N; ++i) rate.a[i] = finite_scalar<S>(rng, false);
        rate.t_coefficient = finite_scalar<S>(rng, false);
        const auto cpp_rate = [&](S t, const ctrlgen::Vector<S, N>& x) {
            ctrlgen::Vector<S, N> out;
            for (int i = 0; i < N; ++i) {
                S sum = S(0);
                for (int j = 0; j < N; ++j) sum += rate.a[i * N + j] * x[j];
                out[i] = sum + rate.t_coefficient * t;
            }
            return out;
        };
        ctrlgen::Vector<S, N> x;
        for (int i = 0; i < N; ++i) x[i] = finite_scalar<S>(rng, false);
        const S t = finite_scalar<S>(rng, false), h = static_cast<S>(0.01 * (1 + trial % 10));
        const ctrlgen::Vector<S, N> next = ctrlgen::heun_step(cpp_rate, t, x, h);
        TypeParam::heun_step(&rate, t, x.data, h);
        for (int i = 0; i < N; ++i) ASSERT_TRUE(same_bits(x[i], next[i])) << trial << " " << i;
    }
}

std::string read_text(const std::string& path) {
    std::ifstream in(path);
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
}

TEST(CRuntimeText, VersionIsTheCppRuntimes) { EXPECT_EQ(c_runtime_version(), CTRLGEN_RUNTIME_VERSION); }

// The float half of runtime.h is the double half with float types, `f`
// literals and fabsf: the two cannot drift apart unnoticed.
TEST(CRuntimeText, FloatKernelsAreTheDoubleKernelsInFloat) {
    const std::string text = read_text(std::string(CTRLGEN_SOURCE_DIR) + "/runtime/ctrlgen/runtime.h");
    const std::string double_mark = "/* ---------------------------------------------------------------- double */";
    const std::string float_mark = "/* ---------------------------------------------------------------- float */";
    const size_t d = text.find(double_mark), f = text.find(float_mark), end = text.rfind("#endif");
    ASSERT_NE(d, std::string::npos);
    ASSERT_NE(f, std::string::npos);
    const std::string doubles = text.substr(d + double_mark.size(), f - d - double_mark.size());
    const std::string floats = text.substr(f + float_mark.size(), end - f - float_mark.size());
    std::string expected = std::regex_replace(doubles, std::regex(R"(\bdouble\b)"), "float");
    expected = std::regex_replace(expected, std::regex(R"((ctrlgen_[a-z_]+)_d\b)"), "$1_f");
    expected = std::regex_replace(expected, std::regex(R"(([0-9]+\.[0-9]+))"), "$1f");
    expected = std::regex_replace(expected, std::regex(R"(\bfabs\()"), "fabsf(");
    EXPECT_EQ(floats, expected);
    EXPECT_NE(doubles.find("ctrlgen_zero_order_hold_d"), std::string::npos);
}

}  // namespace
