// One generated law on a bare Cortex-M4F (QEMU's mps2-an386), for
// tools/target_cost.sh: startup, semihosting exit, and a driver that calls
// the law's step() once per row of the table of measurements
// tools/target/worst_inputs.cpp wrote for it (inputs::kMeasurements, which
// reach every mode of the law at least 8 times), its memory carried over
// from call to call (prepared for the period where the law has prepare()),
// parameters and gains in RAM (so that they are loaded, as in firmware that
// can change them: see main()). Every call goes through measured(), which
// target_cost.sh finds in the trace; the measurements are copied in outside
// it. After each call the mode is compared with the one the host's search
// found (inputs::kModes): where they differ, the target would measure other
// modes than the ones searched, and main() says where and exits 4.
//
// Built with -DCTRLGEN_SPEC=amb_flux3 -DCTRLGEN_CONTROLLER=fl
// -DCTRLGEN_HEADER='"amb_flux3/fl.hpp"' -DCTRLGEN_INPUTS='"inputs.hpp"'
// [-DCTRLGEN_SCALAR=double]
// [-DCTRLGEN_COEFFICIENTS: step() with the law's parameter-only coefficients
// computed ahead, law::coefficients(params, gains) once before the loop, in RAM
// as firmware that tunes its parameters keeps them] [-DCTRLGEN_CONSTANT_PARAMETERS:
// the parameters and gains `const`, which the compiler folds into the code, as
// in firmware whose parameters are fixed when it is built]; with
// -DCTRLGEN_KNOWN_COUNT instead, measured() is a routine of known instruction
// count, to validate the counting. With -DCTRLGEN_C99 the law called is the
// C99 one (tools/target_cost.sh --language c99): measured() is then C, linked in.
// With -DCTRLGEN_OBSERVER=ekf -DCTRLGEN_MEASURED=... (law.hpp) the call is the
// law's loop step(): its estimator's update() and the law, one budget line.
#include <bit>
#include <cstdint>
#include <type_traits>

#ifndef CTRLGEN_KNOWN_COUNT
#include "law.hpp"
#include CTRLGEN_INPUTS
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

volatile float sink;

#if defined(CTRLGEN_C99) && defined(CTRLGEN_OBSERVER)
#error "the C99 law's loop step() is not measured here"
#endif

#ifdef CTRLGEN_KNOWN_COUNT
constexpr int kCalls = 64;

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

using namespace target;

#ifdef CTRLGEN_CONSTANT_PARAMETERS
const spec::Params<Scalar> params;
const law::Gains<Scalar> gains;
#else
spec::Params<Scalar> params;
law::Gains<Scalar> gains;
#endif
#if defined(CTRLGEN_CONSTANT_PARAMETERS) && defined(CTRLGEN_OBSERVER)
const ObserverGains observer_gains;
#else
ObserverGains observer_gains;
#endif
Memory memory{};
Measurement measurement;
Coefficients coefficients;
// What firmware uses of a call: the inputs and the mode (the signals are
// diagnostics, which the compiler drops where it inlines the law).
decltype(step_once(coefficients, params, gains, observer_gains, measurement, memory).u) u;
decltype(step_once(coefficients, params, gains, observer_gains, measurement, memory).mode) mode;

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
extern int ctrlgen_mode;
extern unsigned char ctrlgen_memory[];  // the C law's memory: the C++ one's fields, in their order
}
namespace {
#else
// The inputs are taken one by one, as firmware hands each to its actuator:
// `u = out.u`, a copy of the Vector as one aggregate, went through the stack
// (GCC copies a struct by integer registers, so each float in an FPU register
// was stored, loaded and stored again: 4 to 11 estimated cycles a call that
// were the harness's, not the law's).
__attribute__((noinline)) void measured() {
    const auto out = step_once(coefficients, params, gains, observer_gains, measurement, memory);
    for (int j = 0; j < out.u.size(); ++j) u[j] = out.u[j];
    mode = out.mode;
}
#endif

// Row `call` of the table into the measurement the law reads, and the memory
// seeded where the search seeded it (as firmware sets an integrator to its
// actuator's present value: worst_inputs.cpp).
void load(int call) {
    static_assert(sizeof memory == inputs::kMemoryBytes);
    if (inputs::kSeeds[call] >= 0) __builtin_memcpy(&memory, inputs::kSeedMemory[inputs::kSeeds[call]], sizeof memory);
    using Bits = std::remove_cv_t<std::remove_reference_t<decltype(inputs::kMeasurements[0][0])>>;
    static_assert(sizeof(Bits) == sizeof(Scalar) && inputs::kEntries == Measurement::size());
    for (int k = 0; k < inputs::kEntries; ++k) measurement[k] = std::bit_cast<Scalar>(inputs::kMeasurements[call][k]);
}

// "call N: mode M, the host's search found K\n" on the semihosting console (SYS_WRITE0).
void report_mode(int call, int found, int expected) {
    char text[64];
    int n = 0;
    auto put = [&](const char* s) { while (*s && n < 60) text[n++] = *s++; };
    auto number = [&](int v) {
        char digits[12];
        int d = 0;
        do digits[d++] = static_cast<char>('0' + v % 10), v /= 10; while (v > 0 && d < 11);
        while (d > 0 && n < 60) text[n++] = digits[--d];
    };
    put("harness: call "), number(call), put(": mode "), number(found), put(", the host's search found "), number(expected);
    text[n++] = '\n';
    text[n] = 0;
    semihost(0x04, text);
}

}  // namespace

int main() {
    float sum = 0;
    int status = 0;
#ifndef CTRLGEN_CONSTANT_PARAMETERS
    // Firmware that can change its parameters writes them somewhere. Without
    // a write, GCC sees that these globals of this file keep their initial
    // values, makes them read-only and folds them into the law, which then
    // measures cheaper than firmware runs it (docs/performance.md, "Why the
    // code looks as it does: measurements"): a write it cannot rule out (sink
    // is volatile, and never negative) keeps them in RAM.
    if (sink < 0) params = spec::Params<Scalar>{}, gains = law::Gains<Scalar>{};
#ifdef CTRLGEN_OBSERVER
    if (sink < 0) observer_gains = ObserverGains{};
#endif
#endif
    // What firmware does before its control loop: a law with linear states
    // computes their discretisation for the period here, not in a call.
#ifdef CTRLGEN_C99
    ctrlgen_harness_prepare();  // the C globals' defaults, and prepare() where the law has it
    for (int i = 0; i < inputs::kCalls; ++i) {
        load(i);
        for (int k = 0; k < measurement.size(); ++k) ctrlgen_measurement[k] = measurement[k];
        if (inputs::kSeeds[i] >= 0) __builtin_memcpy(ctrlgen_memory, &memory, sizeof memory);
        measured();
        sum += static_cast<float>(ctrlgen_u[0]);
        if (ctrlgen_mode != inputs::kModes[i]) report_mode(i, ctrlgen_mode, inputs::kModes[i]), status = 4;
    }
#else
    prepare_memory(memory);
#ifdef CTRLGEN_COEFFICIENTS
    coefficients = coefficients_of(params, gains, observer_gains);  // and again whenever a parameter or gain changes
#endif
    for (int i = 0; i < inputs::kCalls; ++i) {
        load(i);
        measured();
        sum += static_cast<float>(u[0]);
        if (static_cast<int>(mode) != inputs::kModes[i]) report_mode(i, static_cast<int>(mode), inputs::kModes[i]), status = 4;
    }
#endif
    sink = sum;
    return status;
}
#endif
