// One generated law on a bare Cortex-M4F (QEMU's mps2-an386), for
// tools/target_cost.sh: startup, semihosting exit, and a driver that calls
// the law's step() kCalls times from states of the spec's operating region,
// its memory carried over from call to call (prepared for the period where
// the law has prepare()), parameters and gains in RAM (so that they are
// loaded, as in firmware that can change them: see main()). Every call goes
// through measured(), which target_cost.sh finds in the trace; the states are
// prepared outside it.
//
// Built with -DCTRLGEN_SPEC=amb_flux3 -DCTRLGEN_CONTROLLER=fl
// -DCTRLGEN_HEADER='"amb_flux3/fl.hpp"' [-DCTRLGEN_SCALAR=double]
// [-DCTRLGEN_COEFFICIENTS: step() with the law's parameter-only coefficients
// computed ahead, law::coefficients(params, gains) once before the loop, in RAM
// as firmware that tunes its parameters keeps them] [-DCTRLGEN_CONSTANT_PARAMETERS:
// the parameters and gains `const`, which the compiler folds into the code, as
// in firmware whose parameters are fixed when it is built]; with
// -DCTRLGEN_KNOWN_COUNT instead, measured() is a routine of known instruction
// count, to validate the counting. With -DCTRLGEN_C99 the law called is the
// C99 one (tools/target_cost.sh --language c99): measured() is then C, linked in.
#include <cstdint>
#include <type_traits>

#ifndef CTRLGEN_KNOWN_COUNT
#include CTRLGEN_HEADER
#endif

#ifndef CTRLGEN_SCALAR
#define CTRLGEN_SCALAR float
#endif

extern "C" {
extern std::uint32_t _data_load, _data_start, _data_end, _bss_start, _bss_end, _stack_top;
extern void (*__init_array_start[])(), (*__init_array_end[])();
int main();

// Semihosting: r0 the operation, r1 its argument, bkpt 0xab.
static int semihost(int operation, const void* argument) {
    register int r0 asm("r0") = operation;
    register const void* r1 asm("r1") = argument;
    asm volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

[[noreturn]] void reset_handler() {
    // CPACR: full access to the FPU (CP10, CP11), before any float instruction.
    *reinterpret_cast<volatile std::uint32_t*>(0xE000ED88) |= (0xFu << 20);
    asm volatile("dsb\n\tisb" ::: "memory");
    for (std::uint32_t *from = &_data_load, *to = &_data_start; to < &_data_end;) *to++ = *from++;
    for (std::uint32_t* to = &_bss_start; to < &_bss_end;) *to++ = 0;
    for (auto f = __init_array_start; f < __init_array_end; ++f) (*f)();
    const int code = main();
    const std::uint32_t exit_block[2] = {0x20026, static_cast<std::uint32_t>(code)};  // ADP_Stopped_ApplicationExit
    for (;;) semihost(0x20, exit_block);                                              // SYS_EXIT_EXTENDED
}

[[noreturn]] void fault_handler() {
    const std::uint32_t exit_block[2] = {0x20026, 3};
    for (;;) semihost(0x20, exit_block);
}

__attribute__((section(".vectors"), used)) const void* const vectors[16] = {
    &_stack_top, reinterpret_cast<const void*>(&reset_handler), reinterpret_cast<const void*>(&fault_handler),
    reinterpret_cast<const void*>(&fault_handler), reinterpret_cast<const void*>(&fault_handler),
    reinterpret_cast<const void*>(&fault_handler), reinterpret_cast<const void*>(&fault_handler)};

// newlib's libm reports errors through errno, which lives in its reent structure.
int* __errno() {
    static int value;
    return &value;
}
}

namespace {

constexpr int kCalls = 64;

// x_{k+1} = 1664525 x_k + 1013904223: uniform numbers without libc.
struct Sequence {
    std::uint32_t state = 12345;
    double uniform(double lo, double hi) {
        state = 1664525u * state + 1013904223u;
        return lo + (hi - lo) * static_cast<double>(state >> 8) / 16777216.0;
    }
};

volatile float sink;

#ifdef CTRLGEN_KNOWN_COUNT
// 3 + 5 * 4 + 1 = 24 instructions from the entry to the return, by construction.
__attribute__((noinline, naked)) void measured() {
    asm volatile(
        "movs r0, #4\n\t"
        "movs r1, #0\n\t"
        "movs r2, #1\n"
        "1:\n\t"
        "adds r1, r1, r2\n\t"
        "adds r2, r2, #1\n\t"
        "eors r3, r1, r2\n\t"
        "subs r0, r0, #1\n\t"
        "bne 1b\n\t"
        "bx lr\n");
}
}  // namespace

int main() {
    for (int i = 0; i < kCalls; ++i) measured();
    return 0;
}

#else

namespace spec = CTRLGEN_SPEC;
namespace law = CTRLGEN_SPEC::CTRLGEN_CONTROLLER;
using Scalar = CTRLGEN_SCALAR;

// A state of the spec's operating region (as tests/allocation/test_allocation.cpp),
// told apart by the spec's parameters and size.
template <class P>
spec::StateVector<Scalar> region(Sequence& s) {
    spec::StateVector<Scalar> x{};
    constexpr double gap = 0.9, velocity = 0.05, flux = 1.5e-3;
    const P p{};
    auto u = [&](double bound) { return static_cast<Scalar>(s.uniform(-bound, bound)); };
    if constexpr (requires { p.mc; }) {  // cart_pole_lqr: a box around the upright
        const double scale[4] = {1, 2, 0.9, 2};
        for (int i = 0; i < 4; ++i) x[i] = u(scale[i]);
    } else if constexpr (spec::kStates == 6 && requires { p.eps; }) {  // pvtol_hover: near hover
        for (int i = 0; i < 6; ++i) x[i] = u(0.5);
    } else if constexpr (requires { p.eps; }) {  // tora_lqr: a box around the origin
        const double scale[4] = {5, 2, 3.14159, 2};
        for (int i = 0; i < 4; ++i) x[i] = u(scale[i]);
    } else if constexpr (requires { p.lc1; }) {  // acrobot_lqr: near the upright
        x = {{static_cast<Scalar>(1.5708 + s.uniform(-0.3, 0.3)), u(0.3), u(2), u(2)}};
    } else if constexpr (requires { p.s0; } && spec::kStates == 3) {  // amb_flux3: 1 in 8 in the band |x3| <= 1e-6
        const double band = s.uniform(0, 1) < 0.125 ? 1e-6 : flux;
        x = {{u(gap * p.s0), u(velocity), u(band)}};
    } else if constexpr (requires { p.s0; }) {  // amb_selfsensing4
        x = {{u(gap * p.s0), u(velocity), u(flux), u(flux)}};
    } else if constexpr (requires { p.l1; } && spec::kStates == 4) {  // two_link_arm
        for (int i = 0; i < 2; ++i) x[i] = u(3.1), x[i + 2] = u(3);
    } else if constexpr (requires { p.L0; }) {  // levitated_ball, as regions.hpp: 1 in 4 in the band |x3| <= 0.01 A
        const double gap = s.uniform(0.01, 0.1);
        const bool band = s.uniform(0, 1) < 0.25;
        const double holding = std::sqrt(2 * p.m * p.g0 / (p.L0 * p.a)) * (p.a + gap);
        x = {{static_cast<Scalar>(gap), u(velocity * 10), band ? u(0.01) : static_cast<Scalar>(s.uniform(0, 2 * holding))}};
    } else if constexpr (requires { p.l1; }) {  // planar_arm3
        for (int i = 0; i < 3; ++i) x[i] = u(3.1), x[i + 3] = u(3);
    } else if constexpr (requires { p.Km; }) {  // dc_motor_speed, as regions.hpp
        x = {{u(3), u(30)}};
    } else if constexpr (requires { p.R0; }) {  // thermal_plant, as regions.hpp: 280 K to 520 K
        x = {{static_cast<Scalar>(s.uniform(280, 520))}};
    } else if constexpr (requires { p.A; } && spec::kStates == 1) {  // tank_level: levels of 5 cm to 5 m
        x = {{static_cast<Scalar>(s.uniform(0.05, 5))}};
    } else if constexpr (requires { p.MgL; }) {  // flexible_joint, as regions.hpp: angles within 1 rad, rates 3 rad/s
        x = {{u(1), u(3), u(1), u(3)}};
    } else if constexpr (requires { p.Ix; }) {  // quadrotor, as regions.hpp: positions, attitudes within 0.5 rad
        for (int i = 0; i < spec::kStates; ++i) x[i] = u(i < 3 ? 2 : i < 6 ? 0.5 : 1);
    } else if constexpr (requires { p.eps; }) {  // pvtol
        x = {{u(2), u(2), u(0.5), u(1), u(1), u(1)}};
    } else if constexpr (std::is_empty_v<P> && spec::kStates == 3) {  // unicycle
        x = {{u(5), u(5), u(3.14)}};
    } else if constexpr (spec::kStates == 2) {  // amb_switching_axis
        x = {{u(gap * p.X0), u(velocity)}};
    } else if constexpr (spec::kStates == 4) {  // amb_voltage1
        x = {{u(gap * p.X0), u(velocity), u(1), u(1)}};
    } else if constexpr (spec::kStates == 8) {  // amb_flywheel
        for (int i = 0; i < 8; ++i) x[i] = i < 4 ? u(gap * 0.0005) : u(velocity);
    } else {  // amb_voltage4
        const double t = 0.4 * gap * p.X0, tilt = t / p.l;
        const double scale[8] = {t, velocity, t, velocity, tilt, velocity / p.l, tilt, velocity / p.l};
        for (int i = 0; i < 8; ++i) x[i] = u(scale[i]);
        for (int i = 8; i < spec::kStates; ++i) x[i] = u(1);
    }
    return x;
}

#ifdef CTRLGEN_CONSTANT_PARAMETERS
const spec::Params<Scalar> params;
const law::Gains<Scalar> gains;
#else
spec::Params<Scalar> params;
law::Gains<Scalar> gains;
#endif
law::ControllerMemory<Scalar> memory{};
law::Measurements<Scalar> measurement;
// What firmware uses of a call: the inputs and the mode (the signals are
// diagnostics, which the compiler drops where it inlines the law).
decltype(law::step(params, gains, measurement, memory, Scalar(0)).u) u;
decltype(law::step(params, gains, measurement, memory, Scalar(0)).mode) mode;

#ifdef CTRLGEN_COEFFICIENTS
law::Coefficients<Scalar> coefficients;
#endif

#ifdef CTRLGEN_C99
}  // namespace
// The law in C (tools/target_cost.sh --language c99): measured() and the
// globals it reads and writes are the C glue's (tests/c99/compare_source.cpp
// --harness), which calls the C law's step() on ctrlgen_measurement.
extern "C" {
void measured(void);
void ctrlgen_harness_prepare(void);
extern Scalar ctrlgen_measurement[];
extern Scalar ctrlgen_u[];
}
namespace {
#else
__attribute__((noinline)) void measured() {
#ifdef CTRLGEN_COEFFICIENTS
    const auto out = law::step(coefficients, params, gains, measurement, memory, Scalar(5e-5));
#else
    const auto out = law::step(params, gains, measurement, memory, Scalar(5e-5));
#endif
    u = out.u;
    mode = out.mode;
}
#endif

}  // namespace

int main() {
    Sequence s;
    float sum = 0;
#ifndef CTRLGEN_CONSTANT_PARAMETERS
    // Firmware that can change its parameters writes them somewhere. Without
    // a write, GCC sees that these globals of this file keep their initial
    // values, makes them read-only and folds them into the law, which then
    // measures cheaper than firmware runs it (docs/performance.md, "Why the
    // code looks as it does: measurements"): a write it cannot rule out (sink
    // is volatile, and never negative) keeps them in RAM.
    if (sink < 0) params = spec::Params<Scalar>{}, gains = law::Gains<Scalar>{};
#endif
    // What firmware does before its control loop: a law with linear states
    // computes their discretisation for the period here, not in a call.
#ifdef CTRLGEN_C99
    ctrlgen_harness_prepare();  // the C globals' defaults, and prepare() where the law has it
    for (int i = 0; i < kCalls; ++i) {
        measurement = law::measure(params, region<spec::Params<double>>(s));
        for (int k = 0; k < measurement.size(); ++k) ctrlgen_measurement[k] = measurement[k];
        measured();
        sum += static_cast<float>(ctrlgen_u[0]);
    }
#else
    law::prepare(memory, Scalar(5e-5));
#ifdef CTRLGEN_COEFFICIENTS
    coefficients = law::coefficients(params, gains);  // and again whenever a parameter or gain changes
#endif
    for (int i = 0; i < kCalls; ++i) {
        measurement = law::measure(params, region<spec::Params<double>>(s));
        measured();
        sum += static_cast<float>(u[0]);
    }
#endif
    sink = sum;
    return 0;
}
#endif
