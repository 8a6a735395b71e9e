// The search for the inputs of tools/target/harness.cpp in two parts: the
// sequence, the modes and the table (worst_inputs.cpp, which knows no law and
// is compiled once per run of tools/target_cost.sh) and the law
// (worst_inputs_law.cpp, compiled for each law with the harness's macros: a
// small translation unit, the law's header and law.hpp alone). What crosses
// between them: measurements and memories as bytes, in the law's layout, which
// the table carries to the target as they are.
#pragma once

#include "sequence.hpp"

namespace target::search {

constexpr int kPerMode = 8;        // calls in each mode, at least
constexpr int kLeast = 64;         // calls in all, at least (as many as the mean was taken over before)
constexpr int kCandidates = 4000;  // candidates drawn per call, at most
constexpr int kPerHandover = 2;    // calls of each handover (previous mode, mode) a candidate reaches, where the mode is remembered

// What the law is: a measurement of `entries` Scalars of `scalar_bytes` each, a
// memory of `memory_bytes`; `seedable` when the search may seed the memory (the
// law's Scalar words alone, or a loop's observer memory); `synchronised` for a
// loop, whose memory is copied in before every call; `remembers_mode` for a law whose memory holds
// its mode (a switched law's hysteresis and band handovers: its path depends on the previous mode).
struct Shape {
    int entries = 0, scalar_bytes = 0, memory_bytes = 0;
    bool seedable = false, synchronised = false, remembers_mode = false;
};

// Defined by worst_inputs_law.cpp, for the law it is compiled with.
Shape shape();
void initial_memory(unsigned char* memory);  // the default memory, prepared for the period
// Candidate `draw` (of kCandidates) into y: a state of the region, scaled from draw 16 on
// (outwards too in the second half), one in eight with a measurement not finite.
void candidate(Sequence& s, int draw, unsigned char* y);
// The mode at y from memory, or -1 where the neighbours of y (1e-4 away), or of a loop's
// observer memory (1e-5 away), run in another.
int robust_mode(const unsigned char* y, const unsigned char* memory);
// A seed: initial with its seedable Scalar words scaled, prepared for the period again.
void seed(const unsigned char* initial, Sequence& s, unsigned char* seeded);
void step(const unsigned char* y, unsigned char* memory);  // one call: memory advanced

}  // namespace target::search
