// The measurements tools/target/harness.cpp feeds one law on the target: a
// sequence that reaches every mode of the law (its Mode enum: bands,
// alternatives, saturated modes, fault) at least kPerMode times, found from the
// law itself, on the host: this file, which knows no law, linked with
// worst_inputs_law.cpp compiled with the harness's macros (law.hpp, search.hpp).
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
// A law whose memory holds its mode (a switched law: hysteresis, a band's
// handover) takes a path through its selection that depends on the previous
// call's mode too: for it the search goes on, once every mode is reached, to
// take each handover (previous mode, mode) that a candidate reaches at least
// kPerHandover times, trying every candidate once from each mode to see the
// handovers there and moving to modes with handovers left (greedily; it
// stops when none is left that it can reach, or after a bound of calls).
// A candidate counts only if its mode is the same with the measurement 1e-4
// larger and smaller: the target's arithmetic (fused multiply-adds, newlib's
// libm) differs from the host's in the last bits, and the harness checks on
// the target that each call runs in the mode written here.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "search.hpp"

namespace {

using namespace target;
using namespace target::search;
using Bytes = std::vector<unsigned char>;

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

struct Call {
    Bytes y;
    int mode = -1;
    bool seeded = false;  // the memory set to `memory` before the call
    Bytes memory;
};

// What the search has taken and seen of the handovers (previous mode, mode) of a law that
// remembers its mode, whose path through the selection depends on both (the band handovers of a
// switched law): taken[c][m], the calls from c into m; seen[c][m], a candidate from c reached m;
// looked[c], the candidates were all tried from c once.
struct Handovers {
    std::vector<std::vector<int>> taken, seen;
    std::vector<bool> looked;
    explicit Handovers(size_t modes) : taken(modes, std::vector<int>(modes)), seen(taken), looked(modes) {}
    // Whether from m there is a handover left to take, or to look for.
    bool open_from(int m) const {
        if (!looked[m]) return true;
        for (size_t n = 0; n < taken.size(); ++n)
            if (seen[m][n] && taken[m][n] < kPerHandover) return true;
        return false;
    }
};

// How much the search wants a call into mode m after one in `previous` (-1: none), lowest first: a
// mode reached fewer than kPerMode times (0), a handover not taken kPerHandover times (1), a mode with
// handovers left from it (2), else 3.
int want(const Shape& law, const std::vector<int>& counts, const Handovers& h, int previous, int m) {
    if (counts[m] < kPerMode) return 0;
    if (!law.remembers_mode || previous < 0) return 3;
    if (h.taken[previous][m] < kPerHandover) return 1;
    return h.open_from(m) ? 2 : 3;
}

// The next call: the first robust candidate in the mode wanted most (want(), then reached fewest
// times; of those that any candidate reaches from this memory, or else from a seeded one); none when
// no candidate is robust, or when `enough` and only modes of want() 3 are left. A law that remembers
// its mode tries every candidate from it, to see every handover it can take.
bool next_call(const Shape& law, Sequence& s, const Bytes& memory, const Bytes& initial, const std::vector<int>& counts,
               Handovers& h, int previous, bool enough, Call& chosen) {
    std::vector<Call> found(counts.size());
    Bytes y(static_cast<size_t>(law.entries * law.scalar_bytes)), from = memory;
    const bool look = law.remembers_mode && previous >= 0 && !h.looked[previous];
    auto rank = [&](int m) { return std::make_pair(want(law, counts, h, previous, m), counts[m]); };
    auto by_rank = [&](int a, int b) { return rank(a) < rank(b); };
    std::vector<int> wanted(counts.size());
    for (size_t m = 0; m < counts.size(); ++m) wanted[m] = static_cast<int>(m);
    std::stable_sort(wanted.begin(), wanted.end(), by_rank);
    for (const bool seeding : {false, true}) {
        if (seeding && (!law.seedable || found[wanted.front()].mode >= 0 || counts[wanted.front()] >= kPerMode)) break;
        for (int draw = 0; draw < kCandidates; ++draw) {
            if (seeding) seed(initial.data(), s, from.data());
            candidate(s, draw, y.data());
            const int m = robust_mode(y.data(), from.data());
            if (m >= static_cast<int>(counts.size())) {  // the enum read from the header is not the law's
                std::cerr << "worst_inputs: the law returned mode " << m << ", which its header's Mode enum does not name\n";
                std::exit(1);
            }
            if (m < 0 || found[m].mode >= 0) continue;
            found[m] = Call{y, m, seeding, from};
            if (!seeding && law.remembers_mode && previous >= 0) h.seen[previous][m] = 1;
            if (m == wanted.front() && !look) break;
        }
    }
    if (look) h.looked[previous] = true;
    std::stable_sort(wanted.begin(), wanted.end(), by_rank);  // what was seen from here changes want()
    for (const int m : wanted)
        if (found[m].mode >= 0) {
            if (enough && want(law, counts, h, previous, m) == 3) return false;
            chosen = found[m];
            return true;
        }
    return false;
}

// Entry k of a measurement as the harness's bit pattern ("0x3f800000u").
std::string bits(const Shape& law, const Bytes& y, int k) {
    char text[24];
    if (law.scalar_bytes == 4) {
        std::uint32_t word;
        std::memcpy(&word, y.data() + 4 * k, 4);
        std::snprintf(text, sizeof text, "0x%08lxu", static_cast<unsigned long>(word));
    } else {
        std::uint64_t word;
        std::memcpy(&word, y.data() + 8 * k, 8);
        std::snprintf(text, sizeof text, "0x%016llxull", static_cast<unsigned long long>(word));
    }
    return text;
}

// The bytes of a memory, as a C++ initializer.
void write_bytes(std::ostream& out, const Bytes& bytes) {
    out << "{";
    for (size_t i = 0; i < bytes.size(); ++i) out << (i ? ", " : "") << static_cast<int>(bytes[i]);
    out << "}";
}

// The table for the harness (namespace inputs).
void write_table(std::ostream& inputs, const std::string& name, const Shape& law, const std::vector<Call>& calls) {
    int switches = 0;
    std::set<std::pair<int, int>> handovers;
    for (size_t i = 1; i < calls.size(); ++i) {
        switches += calls[i].mode != calls[i - 1].mode;
        handovers.emplace(calls[i - 1].mode, calls[i].mode);
    }
    inputs << "// Written by tools/target/worst_inputs.cpp for " << name << ": do not edit.\n"
           << "// " << calls.size() << " calls, every mode at least " << kPerMode << " times, " << switches << " switches of mode, "
           << (law.remembers_mode ? std::to_string(handovers.size()) + " handovers (previous mode, mode) of a remembered mode, " : "")
           << std::count_if(calls.begin(), calls.end(), [](const Call& c) { return c.seeded; }) << " seeded memories.\n"
           << "namespace inputs {\n"
           << "constexpr int kCalls = " << calls.size() << ";\n"
           << "constexpr int kEntries = " << law.entries << ";\n"
           << "const std::" << (law.scalar_bytes == 4 ? "uint32_t" : "uint64_t") << " kMeasurements[kCalls][kEntries] = {\n";
    for (const Call& call : calls) {
        inputs << "    {";
        for (int k = 0; k < law.entries; ++k) inputs << (k ? ", " : "") << bits(law, call.y, k);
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
    inputs << "};\nconstexpr int kMemoryBytes = " << law.memory_bytes << ";\n"
           << "const unsigned char kSeedMemory[" << std::max<size_t>(1, seeded.size()) << "][kMemoryBytes] = {";
    for (size_t i = 0; i < seeded.size(); ++i) inputs << (i ? ",\n    " : "\n    "), write_bytes(inputs, seeded[i]->memory);
    if (seeded.empty()) inputs << "{}";
    inputs << "};\n}  // namespace inputs\n";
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
    const Shape law = shape();
    Bytes initial(static_cast<size_t>(law.memory_bytes));
    initial_memory(initial.data());
    Bytes memory = initial;
    Sequence s;
    std::vector<int> counts(names.size(), 0);
    std::vector<Call> calls;
    const int mode_count = static_cast<int>(names.size());
    const int most = std::max(kLeast, 4 * kPerMode * mode_count + (law.remembers_mode ? 2 * kPerHandover * mode_count * mode_count : 0));
    Handovers handovers(names.size());
    auto enough = [&] { return static_cast<int>(calls.size()) >= kLeast && *std::min_element(counts.begin(), counts.end()) >= kPerMode; };
    while (static_cast<int>(calls.size()) < most && (law.remembers_mode || !enough())) {
        Call call;
        const int previous = calls.empty() ? -1 : calls.back().mode;
        if (!next_call(law, s, memory, initial, counts, handovers, previous, enough(), call)) break;
        if (call.seeded) memory = call.memory;
        if (law.synchronised && !call.seeded) call.seeded = true, call.memory = memory;
        step(call.y.data(), memory.data());
        ++counts[call.mode];
        if (previous >= 0) ++handovers.taken[previous][call.mode];
        calls.push_back(call);
    }
    int status = 0;
    for (size_t m = 0; m < names.size(); ++m)
        if (counts[m] < kPerMode) {
            std::cerr << "worst_inputs: " << name << ": mode `" << names[m] << "` reached " << counts[m] << " times in "
                      << calls.size() << " calls, fewer than " << kPerMode << " (no input of the search reaches it)\n";
            status = 1;
        }
    if (status) return status;
    std::ofstream inputs(argv[2]), modes(argv[3]);
    write_table(inputs, name, law, calls);
    for (const Call& call : calls) modes << names[call.mode] << "\n";
    return inputs && modes ? 0 : 1;
}
