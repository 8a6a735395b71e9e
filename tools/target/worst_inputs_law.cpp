// The law's part of the search of tools/target/worst_inputs.cpp (search.hpp):
// compiled for one law with the harness's macros (law.hpp), linked with the
// search. Candidates are drawn from the spec's operating region (law.hpp's
// region()), scaled towards a band and out to saturation, and called on a copy
// of the memory; a memory of Scalar words alone (integrators), or a loop's
// observer memory, can be seeded.
#include <array>
#include <cstring>
#include <limits>

#include "law.hpp"
#include "search.hpp"

namespace target {
namespace {

// A loop's memory is copied in before every call: an observer amplifies the last bits in which the
// target's arithmetic differs from the host's, call after call, until the estimate (and with it the
// law's mode) is not the host's; each call then starts from the memory the host's sequence reached.
#ifdef CTRLGEN_OBSERVER
constexpr bool kSynchronised = true;
#else
constexpr bool kSynchronised = false;
#endif
// The part of the memory the search may seed: the law's (a loop's: the observer's, its estimate),
// if it is of Scalar words alone (the integrators of PIDs, adaptive laws and extensions).
auto& seeded_part(Memory& memory) {
#ifdef CTRLGEN_OBSERVER
    return memory.estimator;
#else
    return memory;
#endif
}
using SeededPart = std::remove_reference_t<decltype(seeded_part(std::declval<Memory&>()))>;
constexpr bool kSeedable = std::is_trivially_copyable_v<SeededPart> && sizeof(SeededPart) % sizeof(Scalar) == 0 &&
                           alignof(SeededPart) == alignof(Scalar);

// Whether the law's memory holds its mode (memory.mode), not a loop's: its handovers are searched.
template <class M, class = void>
struct HoldsMode : std::false_type {};
template <class M>
struct HoldsMode<M, std::void_t<decltype(std::declval<M&>().mode)>> : std::true_type {};
constexpr bool kRemembersMode = HoldsMode<Memory>::value && !kSynchronised;

// Each Scalar word w of the seedable part of memory replaced by change(w). A template, so that a
// memory not seedable (a mode byte) leaves the copies uncompiled.
template <class M, class Change>
void change_words(M& memory, Change change) {
    if constexpr (kSeedable) {
        SeededPart& part = seeded_part(memory);
        std::array<Scalar, sizeof(SeededPart) / sizeof(Scalar)> words;
        std::memcpy(words.data(), static_cast<const void*>(&part), sizeof part);
        for (Scalar& w : words) w = change(w);
        std::memcpy(static_cast<void*>(&part), words.data(), sizeof part);
    }
}

// The law's parameters and gains, their defaults (as the harness has them), and the coefficients.
struct Law {
    spec::Params<Scalar> params{};
    law::Gains<Scalar> gains{};
    Coefficients coefficients{};
    ObserverGains observer_gains{};
    Law() {
#ifdef CTRLGEN_COEFFICIENTS
        coefficients = coefficients_of(params, gains, observer_gains);
#endif
    }
};
const Law the_law;

int mode(const Measurement& y, Memory memory) {
    const Law& l = the_law;
    return static_cast<int>(step_once(l.coefficients, l.params, l.gains, l.observer_gains, y, memory).mode);
}

// One of kScales, drawn: towards a singular band (down to 0) or, with `outwards`, also out to an
// input's range (up by 20).
double scale(Sequence& s, bool outwards) {
    static constexpr double kScales[] = {0, 1e-9, 1e-8, 3e-8, 1e-7, 3e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 0.1, 0.5, 2, 5, 20};
    constexpr int kInwards = 13, kScaleCount = static_cast<int>(sizeof kScales / sizeof kScales[0]);
    return kScales[static_cast<int>(s.uniform(0, outwards ? kScaleCount : kInwards))];
}

template <class T>
T from_bytes(const unsigned char* bytes) {
    T value;
    std::memcpy(static_cast<void*>(&value), bytes, sizeof value);
    return value;
}

template <class T>
void to_bytes(const T& value, unsigned char* bytes) {
    std::memcpy(bytes, static_cast<const void*>(&value), sizeof value);
}

}  // namespace

namespace search {

Shape shape() {
    return {Measurement::size(), static_cast<int>(sizeof(Scalar)), static_cast<int>(sizeof(Memory)), kSeedable, kSynchronised,
            kRemembersMode};
}

void initial_memory(unsigned char* memory) {
    Memory initial{};
    prepare_memory(initial);
    to_bytes(initial, memory);
}

// The first 16 draws as they are: the region is where the law runs, and a mode it reaches there is
// measured there.
void candidate(Sequence& s, int draw, unsigned char* bytes) {
    auto x = region<spec::Params<double>>(s);
    if (draw >= 16)
        for (int i = 0; i < x.size(); ++i)
            if (s.uniform(0, 1) < 0.5) x[i] = static_cast<Scalar>(x[i] * scale(s, draw >= kCandidates / 2));
    Measurement y = measure(the_law.params, x);
    if (s.uniform(0, 1) < 0.125) {
        const int k = static_cast<int>(s.uniform(0, y.size()));
        y[k] = s.uniform(0, 1) < 0.5 ? std::numeric_limits<Scalar>::quiet_NaN() : std::numeric_limits<Scalar>::infinity();
    }
    to_bytes(y, bytes);
}

int robust_mode(const unsigned char* y_bytes, const unsigned char* memory_bytes) {
    const auto y = from_bytes<Measurement>(y_bytes);
    const auto memory = from_bytes<Memory>(memory_bytes);
    const int m = mode(y, memory);
    for (const double factor : {1 + 1e-4, 1 - 1e-4}) {
        Measurement near = y;
        for (int k = 0; k < near.size(); ++k) near[k] = static_cast<Scalar>(near[k] * factor);
        if (mode(near, memory) != m) return -1;
    }
    if constexpr (kSynchronised)
        for (const double factor : {1 + 1e-5, 1 - 1e-5}) {
            Memory near = memory;
            change_words(near, [&](Scalar w) { return static_cast<Scalar>(w * factor); });
            if (mode(y, near) != m) return -1;
        }
    return m;
}

// Prepared again: the harness prepares once, before its calls, and the scaling may have changed a
// discretisation the memory keeps.
void seed(const unsigned char* initial, Sequence& s, unsigned char* seeded_bytes) {
    auto seeded = from_bytes<Memory>(initial);
    change_words(seeded, [&](Scalar w) { return s.uniform(0, 1) < 0.5 ? static_cast<Scalar>(w * scale(s, true)) : w; });
    prepare_memory(seeded);
    to_bytes(seeded, seeded_bytes);
}

void step(const unsigned char* y_bytes, unsigned char* memory_bytes) {
    const Law& l = the_law;
    auto memory = from_bytes<Memory>(memory_bytes);
    step_once(l.coefficients, l.params, l.gains, l.observer_gains, from_bytes<Measurement>(y_bytes), memory);
    to_bytes(memory, memory_bytes);
}

}  // namespace search
}  // namespace target
