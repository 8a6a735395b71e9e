// Input tables for the benchmarks (bench_laws.cpp) and the instruction counts
// (tools/count_instructions.sh): both measure the laws over exactly these inputs.
//
// 1024 states in the operating region of the two bearings, from a fixed-seed
// generator, so every run and every machine sees the same numbers:
//   x1 (position)  uniform in (-0.5 s0, 0.5 s0), s0 = 0.00058 m
//   x2 (velocity)  uniform in (-1e-3, 1e-3) m/s
//   fluxes         both signs, |phi| uniform in [2e-6, 2.2e-5] Wb (well outside
//                  the singular band |x3| <= 1e-6 of the flux3 laws), except that
//                  in a Mix::mixed table about 1 state in 8 (chosen at random) has
//                  a flux uniform in (-1e-6, 1e-6): inside the band.
//   u              uniform in (-5, 5) V      (inputs of the model `rate`s)
//   fe             uniform in (-1, 1) N      (disturbance of the model `rate`s)
// Mix::regular has no state in the band, Mix::band only states in the band.
#pragma once

#include <cstdint>

#include "amb_flux3/model.hpp"
#include "amb_selfsensing4/model.hpp"

namespace ctrlgen_bench {

constexpr int kTableSize = 1024;  // a power of two: index with i & kTableMask
constexpr int kTableMask = kTableSize - 1;
constexpr double kS0 = 0.00058;   // air gap [m], as in both specs
constexpr double kBand = 1e-6;    // epsilon of the flux3 controllers

enum class Mix { mixed, regular, band };

// splitmix64: small, deterministic, good enough for test inputs.
struct Rng {
    std::uint64_t s;
    explicit Rng(std::uint64_t seed) : s(seed) {}
    std::uint64_t next() {
        std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)
    double symmetric(double a) { return a * (2.0 * uniform() - 1.0); }          // (-a, a)
};

// A flux of either sign, in or out of the band according to mix.
inline double flux(Rng& r, Mix mix) {
    bool in_band = mix == Mix::band || (mix == Mix::mixed && r.uniform() < 0.125);
    if (in_band) return r.symmetric(kBand);
    const double magnitude = 2e-6 + 2e-5 * r.uniform();
    return r.uniform() < 0.5 ? -magnitude : magnitude;
}

template <typename Scalar>
struct Flux3Table {
    amb_flux3::StateVector<Scalar> x[kTableSize];
    amb_flux3::InputVector<Scalar> u[kTableSize];
    amb_flux3::DisturbanceVector<Scalar> d[kTableSize];
};

template <typename Scalar>
struct SelfSensing4Table {
    amb_selfsensing4::StateVector<Scalar> x[kTableSize];
    amb_selfsensing4::InputVector<Scalar> u[kTableSize];
    amb_selfsensing4::DisturbanceVector<Scalar> d[kTableSize];
};

template <typename Scalar>
void fill(Flux3Table<Scalar>& t, Mix mix = Mix::mixed, std::uint64_t seed = 20170801) {
    Rng r(seed);
    for (int i = 0; i < kTableSize; ++i) {
        t.x[i][0] = static_cast<Scalar>(r.symmetric(0.5 * kS0));
        t.x[i][1] = static_cast<Scalar>(r.symmetric(1e-3));
        t.x[i][2] = static_cast<Scalar>(flux(r, mix));
        t.u[i][0] = static_cast<Scalar>(r.symmetric(5.0));
        t.d[i][0] = static_cast<Scalar>(r.symmetric(1.0));
    }
}

template <typename Scalar>
void fill(SelfSensing4Table<Scalar>& t, std::uint64_t seed = 20170816) {
    Rng r(seed);
    for (int i = 0; i < kTableSize; ++i) {
        t.x[i][0] = static_cast<Scalar>(r.symmetric(0.5 * kS0));
        t.x[i][1] = static_cast<Scalar>(r.symmetric(1e-3));
        t.x[i][2] = static_cast<Scalar>(flux(r, Mix::regular));
        t.x[i][3] = static_cast<Scalar>(flux(r, Mix::regular));
        t.u[i][0] = static_cast<Scalar>(r.symmetric(5.0));
        t.u[i][1] = static_cast<Scalar>(r.symmetric(5.0));
        t.d[i][0] = static_cast<Scalar>(r.symmetric(1.0));
    }
}

}  // namespace ctrlgen_bench
