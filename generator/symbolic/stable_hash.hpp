// A hash of a text that is the same in every run and build (FNV-1a, then
// splitmix64's finaliser, so that neighbouring texts give unrelated bits):
// what pseudo-random points and starts are drawn from, by name, never from
// GiNaC's hash order.
#pragma once

#include <cstdint>
#include <string>

namespace ctrlgen {

inline std::uint64_t stable_hash(const std::string& text) {
    std::uint64_t h = 1469598103934665603ull;
    for (char c : text) {
        h ^= static_cast<unsigned char>(c);
        h *= 1099511628211ull;
    }
    h ^= h >> 30;
    h *= 0xbf58476d1ce4e5b9ull;
    h ^= h >> 27;
    h *= 0x94d049bb133111ebull;
    return h ^ (h >> 31);
}

}  // namespace ctrlgen
