// Every generated law is safe in float: instantiated with float it agrees with
// its double instantiation at 10^4 states of each spec's operating region
// (regions.hpp), to 1e-4 of the largest |u_j| at that state (or of the spec's
// u_floor where that is larger, regions.hpp), with every input
// finite. Both see the same state (the double law gets the float-rounded
// state), so the difference is the law's own rounding. States where the two
// pick different modes (a guard such as |x3| <= epsilon decided differently
// by the last bit) are counted, not compared, and must be rare.
#include "generated_headers.hpp"
#include "regions.hpp"
#include "rotor16/io.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

using namespace ctrlgen::test;

namespace {

constexpr int kStates = 10000;

template <typename Vec>
auto to_float(const Vec& v) {
    ctrlgen::Vector<float, Vec::size()> out{};
    for (int i = 0; i < Vec::size(); ++i) out[i] = static_cast<float>(v[i]);
    return out;
}

template <typename Vec>
auto to_double(const Vec& v) {
    ctrlgen::Vector<double, Vec::size()> out{};
    for (int i = 0; i < Vec::size(); ++i) out[i] = static_cast<double>(v[i]);
    return out;
}

}  // namespace

#define TEST_CONTROLLER(spec, controller)                                                               \
    TEST(FloatAgreesWithDouble, spec##_##controller) {                                                  \
        namespace law = spec::controller;                                                               \
        const spec::Params<double> pd{};                                                                \
        const spec::Params<float> pf{};                                                                 \
        const law::Gains<double> cd{};                                                                  \
        const law::Gains<float> cf{};                                                                   \
        Sequence s;                                                                                     \
        double worst = 0;                                                                               \
        int other_mode = 0;                                                                             \
        for (int k = 0; k < kStates; ++k) {                                                             \
            const auto xf = to_float(spec##_region<double>(s));                                         \
            const auto xd = to_double(xf);                                                              \
            law::ControllerMemory<double> md{};                                                         \
            law::ControllerMemory<float> mf{};                                                          \
            const auto ud = law::control(pd, cd, law::measure(pd, xd), md);                             \
            const auto uf = law::control(pf, cf, law::measure(pf, xf), mf);                             \
            for (int j = 0; j < decltype(uf.u)::size(); ++j) ASSERT_TRUE(std::isfinite(uf.u[j])) << k; \
            if (ud.mode != uf.mode) {                                                                   \
                ++other_mode;                                                                           \
                continue;                                                                               \
            }                                                                                           \
            double scale = u_floor<spec::Params<double>>;                                               \
            for (int j = 0; j < decltype(ud.u)::size(); ++j) scale = std::max(scale, std::abs(ud.u[j]));  \
            for (int j = 0; j < decltype(ud.u)::size(); ++j)                                            \
                if (scale > 0) worst = std::max(worst, std::abs(static_cast<double>(uf.u[j]) - ud.u[j]) / scale); \
        }                                                                                               \
        EXPECT_LE(worst, 1e-4) << #spec "::" #controller;                                               \
        EXPECT_LE(other_mode, kStates / 1000) << #spec "::" #controller ": modes differ";              \
        std::printf("%s::%s: largest float error %.2e of max |u|, %d states in another mode\n", #spec, \
                    #controller, worst, other_mode);                                                    \
    }

CTRLGEN_FOR_EACH_CONTROLLER(TEST_CONTROLLER)

// The 16-state rotor of bench/models/rotor16.sh (amb_voltage4's model with an
// exact linearisation, relative degrees 3,3,3,3,1,1,1,1), over amb_voltage4's region.
namespace rotor16 {
template <typename Scalar>
StateVector<Scalar> rotor16_region(Sequence& s) noexcept {
    const auto x = amb_voltage4_region<Scalar>(s);
    StateVector<Scalar> out{};
    for (int i = 0; i < kStates; ++i) out[i] = x[i];
    return out;
}
}  // namespace rotor16
using rotor16::rotor16_region;
TEST_CONTROLLER(rotor16, io)
