// The measurements tools/target/harness.cpp feeds one law on the target: a
// sequence that reaches every mode of the law (its Mode enum: bands,
// alternatives, saturated modes, fault) at least kPerMode times, found from the
// law itself, compiled here on the host with the harness's macros (law.hpp).
//
//   worst_inputs HEADER INPUTS MODES
//
// HEADER is the law's generated header (its Mode enum is read from the text, for
// the names); INPUTS the C++ table written for the harness (the measurements as
// bit patterns, so that a NaN and every last bit arrive as chosen, and the mode
// each call must run in); MODES one mode name per call, for tools/target_cost.sh.
// Exits 1, naming the mode, when a mode is reached fewer than kPerMode times.
//
// The search: each call is chosen among candidates, drawn from the spec's
// operating region (law.hpp's region()) with coordinates scaled towards a
// band (down to 0) or out to saturation (up by 20), and a measurement made
// non-finite for the fault, by calling the law on a copy of the memory the
// sequence has reached; the call taken is one in the mode reached fewest times
// so far. A law with memory (hysteresis, integrators) is thus driven through
// its switches, and the memory carried on the target is the one searched.
// Where no candidate reaches a mode from the memory the sequence has reached
// (an integrator of a dynamic extension that would take thousands of calls to
// wind up to its input's range), the search seeds the memory as firmware sets
// it before a first call, to "the actuator's present value": the law's
// initial memory with its Scalar words scaled as the measurements are, then
// prepared for the period again (only a memory of Scalar words alone, as the
// integrators' are, or a loop's observer memory; a law that switches keeps its
// mode byte and is never seeded). The harness copies a seed into the memory
// before the call, outside measured(); the call's cost is then that of the
// law's own memory.
// A candidate counts only if its mode is the same with the measurement 1e-4
// larger and smaller: the target's arithmetic (fused multiply-adds, newlib's
// libm) differs from the host's in the last bits, and the harness checks on
// the target that each call runs in the mode written here.
#include <algorithm>
#include <array>
#include <bit>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "law.hpp"

namespace {

using namespace target;
using Bits = std::conditional_t<sizeof(Scalar) == 4, std::uint32_t, std::uint64_t>;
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

constexpr int kPerMode = 8;      // calls in each mode, at least
constexpr int kLeast = 64;       // calls in all, at least (as many as the mean was taken over before)
constexpr int kCandidates = 4000;  // candidates drawn per call, at most

// The names of the Mode enum in the header's text, by value: "enum class Mode : std::uint8_t { band = 0, ... };".
std::vector<std::string> mode_names(const char* header) {
    std::ifstream in(header);
    std::stringstream buffer;
    buffer << in.rdbuf();
    const std::string text = buffer.str();
    const auto start = text.find("enum class Mode");
    const auto open = text.find('{', start), close = text.find('}', start);
    if (start == std::string::npos || open == std::string::npos || close == std::string::npos) return {};
    std::vector<std::string> names;
    std::stringstream items(text.substr(open + 1, close - open - 1));
    std::string item;
    while (std::getline(items, item, ',')) {
        std::stringstream words(item);
        std::string name, equals;
        int value = -1;
        if (!(words >> name >> equals >> value) || equals != "=" || value != static_cast<int>(names.size())) return {};
        names.push_back(name);
    }
    return names;
}

struct Law {
    spec::Params<Scalar> params{};
    law::Gains<Scalar> gains{};
    Coefficients coefficients{};
    ObserverGains observer_gains{};
    Law() {
#ifdef CTRLGEN_COEFFICIENTS
        coefficients = law::coefficients(params, gains);
#endif
    }
    int mode(const Measurement& y, Memory memory) const { return static_cast<int>(step_once(coefficients, params, gains, observer_gains, y, memory).mode); }
    // The mode at y, or -1 where y's neighbours 1e-4 away (every entry scaled alike) run in another,
    // or, for a loop, the memory's neighbours 1e-5 away (its observer's estimate and covariance).
    int robust_mode(const Measurement& y, const Memory& memory) const {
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
};

// One of kScales, drawn: towards a singular band (down to 0) or, with `outwards`, also out to an
// input's range (up by 20).
double scale(Sequence& s, bool outwards) {
    static constexpr double kScales[] = {0, 1e-9, 1e-8, 3e-8, 1e-7, 3e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 0.1, 0.5, 2, 5, 20};
    constexpr int kInwards = 13, kScaleCount = static_cast<int>(sizeof kScales / sizeof kScales[0]);
    return kScales[static_cast<int>(s.uniform(0, outwards ? kScaleCount : kInwards))];
}

// A candidate measurement: a state of the region, the first 16 draws as they are (the region is where
// the law runs: a mode it reaches there is measured there), later ones with each coordinate scaled by
// scale() with probability 1/2, inwards only for the first half of the draws; one in eight with one
// measurement not finite.
Measurement candidate(const Law& l, Sequence& s, int draw) {
    auto x = region<spec::Params<double>>(s);
    if (draw >= 16)
        for (int i = 0; i < x.size(); ++i)
            if (s.uniform(0, 1) < 0.5) x[i] = static_cast<Scalar>(x[i] * scale(s, draw >= kCandidates / 2));
    Measurement y = measure(l.params, x);
    if (s.uniform(0, 1) < 0.125) {
        const int k = static_cast<int>(s.uniform(0, y.size()));
        y[k] = s.uniform(0, 1) < 0.5 ? std::numeric_limits<Scalar>::quiet_NaN() : std::numeric_limits<Scalar>::infinity();
    }
    return y;
}

// A seed: the law's initial memory with each Scalar word scaled by scale() with probability 1/2,
// then prepared for the period again (which restores a discretisation the scaling changed: the
// harness prepares once, before its calls).
Memory seed(const Memory& initial, Sequence& s) {
    Memory seeded = initial;
    change_words(seeded, [&](Scalar w) { return s.uniform(0, 1) < 0.5 ? static_cast<Scalar>(w * scale(s, true)) : w; });
    prepare_memory(seeded);
    return seeded;
}

struct Call {
    Measurement y;
    int mode = -1;
    bool seeded = false;  // the memory set to `memory` before the call
    Memory memory{};
};

// The next call: the first robust candidate in the mode reached fewest times (of those that
// any candidate reaches from this memory, or else from a seeded one); none when no candidate
// is robust.
bool next_call(const Law& l, Sequence& s, const Memory& memory, const Memory& initial, const std::vector<int>& counts,
               Call& chosen) {
    std::vector<int> wanted(counts.size());
    for (size_t m = 0; m < counts.size(); ++m) wanted[m] = static_cast<int>(m);
    std::stable_sort(wanted.begin(), wanted.end(), [&](int a, int b) { return counts[a] < counts[b]; });
    std::vector<Call> found(counts.size());
    for (const bool seeding : {false, true}) {
        if (seeding && (!kSeedable || found[wanted.front()].mode >= 0 || counts[wanted.front()] >= kPerMode)) break;
        for (int draw = 0; draw < kCandidates; ++draw) {
            const Memory from = seeding ? seed(initial, s) : memory;
            const Measurement y = candidate(l, s, draw);
            const int m = l.robust_mode(y, from);
            if (m >= static_cast<int>(counts.size())) {  // the enum read from the header is not the law's
                std::cerr << "worst_inputs: the law returned mode " << m << ", which its header's Mode enum does not name\n";
                std::exit(1);
            }
            if (m < 0 || found[m].mode >= 0) continue;
            found[m] = Call{y, m, seeding, from};
            if (m == wanted.front()) break;
        }
    }
    for (const int m : wanted)
        if (found[m].mode >= 0) {
            chosen = found[m];
            return true;
        }
    return false;
}

// The bytes of a value, as a C++ initializer.
template <class T>
void write_bytes(std::ostream& out, const T& value) {
    unsigned char bytes[sizeof(T)];
    std::memcpy(bytes, &value, sizeof bytes);
    out << "{";
    for (size_t i = 0; i < sizeof bytes; ++i) out << (i ? ", " : "") << static_cast<int>(bytes[i]);
    out << "}";
}

template <class T>
void write_bits(std::ostream& out, T value) {
    char text[24];
    std::snprintf(text, sizeof text, sizeof(T) == 4 ? "0x%08llxu" : "0x%016llxull",
                  static_cast<unsigned long long>(std::bit_cast<Bits>(value)));
    out << text;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 4) {
        std::cerr << "usage: worst_inputs HEADER INPUTS MODES\n";
        return 2;
    }
    const std::string name = std::string(argv[1]);
    const std::vector<std::string> names = mode_names(argv[1]);
    if (names.empty()) {
        std::cerr << "worst_inputs: " << name << ": no enum class Mode { name = 0, ... } found\n";
        return 1;
    }
    const Law l;
    Memory initial{};
    prepare_memory(initial);
    Memory memory = initial;
    Sequence s;
    std::vector<int> counts(names.size(), 0);
    std::vector<Call> calls;
    const int most = std::max(kLeast, 4 * kPerMode * static_cast<int>(names.size()));
    auto done = [&] { return static_cast<int>(calls.size()) >= kLeast && *std::min_element(counts.begin(), counts.end()) >= kPerMode; };
    while (!done() && static_cast<int>(calls.size()) < most) {
        Call call;
        if (!next_call(l, s, memory, initial, counts, call)) break;
        if (call.seeded) memory = call.memory;
        if (kSynchronised && !call.seeded) call.seeded = true, call.memory = memory;
        step_once(l.coefficients, l.params, l.gains, l.observer_gains, call.y, memory);
        ++counts[call.mode];
        calls.push_back(call);
    }
    int switches = 0;
    for (size_t i = 1; i < calls.size(); ++i) switches += calls[i].mode != calls[i - 1].mode;
    int status = 0;
    for (size_t m = 0; m < names.size(); ++m)
        if (counts[m] < kPerMode) {
            std::cerr << "worst_inputs: " << name << ": mode `" << names[m] << "` reached " << counts[m] << " times in "
                      << calls.size() << " calls, fewer than " << kPerMode << " (no input of the search reaches it)\n";
            status = 1;
        }
    if (status) return status;

    std::ofstream inputs(argv[2]), modes(argv[3]);
    inputs << "// Written by tools/target/worst_inputs.cpp for " << name << ": do not edit.\n"
           << "// " << calls.size() << " calls, every mode at least " << kPerMode << " times, " << switches << " switches of mode, "
           << std::count_if(calls.begin(), calls.end(), [](const Call& c) { return c.seeded; }) << " seeded memories.\n"
           << "namespace inputs {\n"
           << "constexpr int kCalls = " << calls.size() << ";\n"
           << "constexpr int kEntries = " << Measurement{}.size() << ";\n"
           << "const std::" << (sizeof(Scalar) == 4 ? "uint32_t" : "uint64_t") << " kMeasurements[kCalls][kEntries] = {\n";
    for (const Call& call : calls) {
        inputs << "    {";
        for (int k = 0; k < call.y.size(); ++k) {
            if (k) inputs << ", ";
            write_bits(inputs, call.y[k]);
        }
        inputs << "},\n";
    }
    inputs << "};\nconst std::uint8_t kModes[kCalls] = {";
    for (size_t i = 0; i < calls.size(); ++i) inputs << (i ? ", " : "") << calls[i].mode;
    // The seeds: the memory's bytes, set before the calls of kSeeds (-1: none).
    std::vector<const Call*> seeded;
    inputs << "};\nconst std::int16_t kSeeds[kCalls] = {";
    for (size_t i = 0; i < calls.size(); ++i) {
        inputs << (i ? ", " : "") << (calls[i].seeded ? static_cast<int>(seeded.size()) : -1);
        if (calls[i].seeded) seeded.push_back(&calls[i]);
    }
    inputs << "};\nconstexpr int kMemoryBytes = " << sizeof(Memory) << ";\n"
           << "const unsigned char kSeedMemory[" << std::max<size_t>(1, seeded.size()) << "][kMemoryBytes] = {";
    for (size_t i = 0; i < seeded.size(); ++i) inputs << (i ? ",\n    " : "\n    "), write_bytes(inputs, seeded[i]->memory);
    if (seeded.empty()) inputs << "{}";
    inputs << "};\n}  // namespace inputs\n";
    for (const Call& call : calls) modes << names[call.mode] << "\n";
    return inputs && modes ? 0 : 1;
}
