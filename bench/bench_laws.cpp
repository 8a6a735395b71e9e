// Google Benchmark of the checked-in generated code (generated/), against a
// hand-written version of the same third-order law measured in the same run.
//
// Every benchmark calls one function once per iteration, on the next state of
// a fixed table of 1024 states in the operating region (bench/inputs.hpp), and
// hands the result to benchmark::DoNotOptimize; time per iteration is time per
// call. Calls are independent of each other, so this is a throughput figure
// (out-of-order execution overlaps consecutive calls), not a latency.
//
// Names: <model>/<function>/<scalar>/<params>
//   params = numeric: Params and Gains are the spec's defaults as constexpr
//            objects, so the compiler folds them into the code (what a build
//            with fixed parameters gets; the CasADi comparison uses this);
//   params = runtime: Params and Gains are ordinary objects the compiler must
//            load from memory on every call (parameters tunable at run time).
// The laws are measured by their control output u (the hand-written law
// computes nothing else); tools/count_instructions.sh also counts the full
// Output struct (u, mode, v).
//
//   cmake --build BUILD --target bench_laws && BUILD/bench/bench_laws
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "amb_flux3/fl.hpp"
#include "amb_flux3/fl_paper.hpp"
#include "amb_flux3/fl_sign_band.hpp"
#include "amb_flux3/model.hpp"
#include "amb_selfsensing4/currents.hpp"
#include "amb_selfsensing4/flat.hpp"
#include "amb_selfsensing4/flat_placed.hpp"
#include "amb_selfsensing4/flat_x1_x3.hpp"
#include "amb_selfsensing4/model.hpp"
#include "hand_written.hpp"
#include "inputs.hpp"

namespace {

using ctrlgen_bench::kTableMask;

template <typename S>
ctrlgen_bench::Flux3Table<S> flux3_table;
template <typename S>
ctrlgen_bench::SelfSensing4Table<S> ss4_table;

// The spec's defaults as constant objects: the "numeric" parameters.
template <typename T>
constexpr T kDefaults{};

enum class Params { numeric, runtime };

// The parameter object a benchmark uses: the constexpr default, or (runtime)
// a copy whose address escapes, so the compiler cannot fold its values and,
// because DoNotOptimize clobbers memory every iteration, must reload them.
template <Params kMode, typename T>
struct Param {
    T value{};
    Param() {
        if constexpr (kMode == Params::runtime) benchmark::DoNotOptimize(value);
    }
    const T& get() const {
        if constexpr (kMode == Params::runtime) return value;
        else return kDefaults<T>;
    }
};

// Each call site gets its own inlined copy of the law, as at a firmware's
// single call site: without this GCC keeps one out-of-line copy of
// currents::evaluate shared by the numeric and the runtime benchmark, and the
// "numeric" one would not see constant parameters.
#define INLINE_ALL __attribute__((flatten))

// One call per iteration, over the table.
template <typename Call>
void over_table(benchmark::State& state, Call&& call) {
    unsigned i = 0;
    for (auto _ : state) {
        auto result = call(i & kTableMask);
        benchmark::DoNotOptimize(result);
        ++i;
    }
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}

template <typename Law, typename S, Params kMode>
void flux3_law(benchmark::State& state) {
    const Param<kMode, amb_flux3::Params<S>> p;
    const Param<kMode, typename Law::template G<S>> c;
    const auto& t = flux3_table<S>;
    over_table(state, [&](unsigned i) INLINE_ALL { return Law::evaluate(p.get(), c.get(), t.x[i]).u; });
}

struct Fl {
    template <typename S>
    using G = amb_flux3::fl::Gains<S>;
    template <typename S>
    static auto evaluate(const amb_flux3::Params<S>& p, const G<S>& c, const amb_flux3::StateVector<S>& x) {
        return amb_flux3::fl::evaluate(p, c, x);
    }
};
struct FlPaper {
    template <typename S>
    using G = amb_flux3::fl_paper::Gains<S>;
    template <typename S>
    static auto evaluate(const amb_flux3::Params<S>& p, const G<S>& c, const amb_flux3::StateVector<S>& x) {
        return amb_flux3::fl_paper::evaluate(p, c, x);
    }
};
struct FlSignBand {
    template <typename S>
    using G = amb_flux3::fl_sign_band::Gains<S>;
    template <typename S>
    static auto evaluate(const amb_flux3::Params<S>& p, const G<S>& c, const amb_flux3::StateVector<S>& x) {
        return amb_flux3::fl_sign_band::evaluate(p, c, x);
    }
};

template <typename S, Params kMode>
void flux3_hand(benchmark::State& state) {
    const Param<kMode, hand::Flux3Constants<S>> k;
    const auto& t = flux3_table<S>;
    over_table(state, [&](unsigned i) INLINE_ALL {
        const auto& x = t.x[i];
        return hand::flux3_fl(k.get(), x[0], x[1], x[2]);
    });
}

template <typename S, Params kMode>
void flux3_rate(benchmark::State& state) {
    const Param<kMode, amb_flux3::Params<S>> p;
    const auto& t = flux3_table<S>;
    over_table(state, [&](unsigned i) INLINE_ALL { return amb_flux3::rate(p.get(), t.x[i], t.u[i], t.d[i]); });
}

template <typename S, Params kMode>
void ss4_currents(benchmark::State& state) {
    const Param<kMode, amb_selfsensing4::Params<S>> p;
    const Param<kMode, amb_selfsensing4::currents::Gains<S>> c;
    const auto& t = ss4_table<S>;
    over_table(state, [&](unsigned i) INLINE_ALL { return amb_selfsensing4::currents::evaluate(p.get(), c.get(), t.x[i]).u; });
}

// A flat-output law with its Memory, kept across calls as in a control loop
// (the switched laws remember their mode; flat_x1_x3's Memory is empty).
template <typename Law, typename S, Params kMode>
void ss4_flat(benchmark::State& state) {
    const Param<kMode, amb_selfsensing4::Params<S>> p;
    const Param<kMode, typename Law::template G<S>> c;
    typename Law::Memory memory{};
    const auto& t = ss4_table<S>;
    over_table(state, [&](unsigned i) INLINE_ALL { return Law::evaluate(p.get(), c.get(), t.x[i], memory).u; });
}

#define FLAT_LAW(TYPE, NAME)                                                                                  \
    struct TYPE {                                                                                             \
        template <typename S>                                                                                 \
        using G = amb_selfsensing4::NAME::Gains<S>;                                                           \
        using Memory = amb_selfsensing4::NAME::Memory;                                                        \
        template <typename S>                                                                                 \
        static auto evaluate(const amb_selfsensing4::Params<S>& p, const G<S>& c,                             \
                             const amb_selfsensing4::StateVector<S>& x, Memory& m) {                          \
            return amb_selfsensing4::NAME::evaluate(p, c, x, m);                                              \
        }                                                                                                     \
    };
FLAT_LAW(Flat, flat)
FLAT_LAW(FlatPlaced, flat_placed)
FLAT_LAW(FlatX1X3, flat_x1_x3)
#undef FLAT_LAW

template <typename S, Params kMode>
void ss4_rate(benchmark::State& state) {
    const Param<kMode, amb_selfsensing4::Params<S>> p;
    const auto& t = ss4_table<S>;
    over_table(state, [&](unsigned i) INLINE_ALL { return amb_selfsensing4::rate(p.get(), t.x[i], t.u[i], t.d[i]); });
}

template <typename S>
const char* scalar_name() {
    return sizeof(S) == sizeof(double) ? "double" : "float";
}

// With --benchmark_repetitions, report the fastest repetition too: on a
// shared or virtual machine it is the least disturbed one.
double fastest(const std::vector<double>& v) { return v.empty() ? 0.0 : *std::min_element(v.begin(), v.end()); }

void add(const std::string& name, void (*fn)(benchmark::State&)) {
    benchmark::RegisterBenchmark(name.c_str(), fn)->ComputeStatistics("min", fastest);
}

template <typename S, Params kMode>
void register_all() {
    const std::string suffix =
        std::string("/") + scalar_name<S>() + (kMode == Params::numeric ? "/numeric" : "/runtime");
    add("amb_flux3/hand_written" + suffix, flux3_hand<S, kMode>);
    add("amb_flux3/fl" + suffix, flux3_law<Fl, S, kMode>);
    add("amb_flux3/fl_paper" + suffix, flux3_law<FlPaper, S, kMode>);
    add("amb_flux3/fl_sign_band" + suffix, flux3_law<FlSignBand, S, kMode>);
    add("amb_flux3/rate" + suffix, flux3_rate<S, kMode>);
    add("amb_selfsensing4/currents" + suffix, ss4_currents<S, kMode>);
    add("amb_selfsensing4/flat" + suffix, ss4_flat<Flat, S, kMode>);
    add("amb_selfsensing4/flat_placed" + suffix, ss4_flat<FlatPlaced, S, kMode>);
    add("amb_selfsensing4/flat_x1_x3" + suffix, ss4_flat<FlatX1X3, S, kMode>);
    add("amb_selfsensing4/rate" + suffix, ss4_rate<S, kMode>);
}

// The hand-written law must be the generated `fl`, or the ratio means nothing.
template <typename S>
bool hand_equals_generated(double tolerance) {
    const amb_flux3::Params<S> p;
    const amb_flux3::fl::Gains<S> c;
    const hand::Flux3Constants<S> k;
    double worst = 0;
    for (const auto& x : flux3_table<S>.x) {
        const double generated = static_cast<double>(amb_flux3::fl::evaluate(p, c, x).u[0]);
        const double by_hand = static_cast<double>(hand::flux3_fl(k, x[0], x[1], x[2]));
        const double err = std::abs(generated - by_hand) / (std::abs(by_hand) + 1e-30);
        if (err > worst) worst = err;
    }
    if (worst > tolerance) {
        std::fprintf(stderr, "bench_laws: hand-written and generated fl differ (%s): relative %g > %g\n",
                     scalar_name<S>(), worst, tolerance);
        return false;
    }
    return true;
}

}  // namespace

int main(int argc, char** argv) {
    ctrlgen_bench::fill(flux3_table<double>);
    ctrlgen_bench::fill(flux3_table<float>);
    ctrlgen_bench::fill(ss4_table<double>);
    ctrlgen_bench::fill(ss4_table<float>);
    // float: the tests' tolerance (test_generated_numeric). The two round in
    // different orders, and v = -(k0 |x3| x3 + a0 x1 + a1 x2) nearly cancels
    // at some states of the table (2e-5 relative there).
    if (!hand_equals_generated<double>(1e-12) || !hand_equals_generated<float>(1e-4)) return EXIT_FAILURE;

    register_all<double, Params::numeric>();
    register_all<float, Params::numeric>();
    register_all<double, Params::runtime>();
    register_all<float, Params::runtime>();

    benchmark::AddCustomContext("compiler", __VERSION__);
    benchmark::AddCustomContext("inputs", "1024 states, bench/inputs.hpp (1 in 8 flux3 states in the band)");
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return EXIT_FAILURE;
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return EXIT_SUCCESS;
}
