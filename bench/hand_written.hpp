// The hand-written baseline: the third-order flux law of amb_flux3 `fl`
// (input-output linearization with the spec's poles, regularised band
// |x3| <= eps), written plainly, the way a person would type it from the
// paper. Not generated. bench_laws.cpp and tools/count_instructions.sh both
// call it, so its time and its instruction count come from the same code as
// the generated law's.
//
//   kappa = m mu0 Ag
//   v     = -(a0 x1 + a1 x2 + a2 x3 |x3| / kappa)
//   u     = N kappa v / (2 |x3|)      if |x3| >  eps
//   u     = N kappa v / (2 eps)       if |x3| <= eps
#pragma once

#include <cmath>

#include "amb_flux3/fl.hpp"
#include "amb_flux3/model.hpp"

namespace hand {

// The numbers: the spec's values (specs/amb_flux3.toml), taken from the
// defaults of the generated Params and fl::Gains so that the baseline follows
// the spec when its poles change. Only the numbers come from there; the
// arithmetic below is hand-written.
template <typename S>
struct Flux3Constants {
    S m = amb_flux3::Params<S>{}.m;
    S mu0 = amb_flux3::Params<S>{}.mu0;
    S Ag = amb_flux3::Params<S>{}.Ag;
    S N = amb_flux3::Params<S>{}.N;
    S a0 = amb_flux3::fl::Gains<S>{}.alpha_y_0;
    S a1 = amb_flux3::fl::Gains<S>{}.alpha_y_1;
    S a2 = amb_flux3::fl::Gains<S>{}.alpha_y_2;
    S eps = amb_flux3::fl::Gains<S>{}.epsilon;
};

template <typename S>
inline S flux3_fl(const Flux3Constants<S>& k, S x1, S x2, S x3) noexcept {
    const S kappa = k.m * k.mu0 * k.Ag;
    const S ax3 = std::abs(x3);
    const S v = -(k.a0 * x1 + k.a1 * x2 + k.a2 * x3 * ax3 / kappa);
    if (ax3 <= k.eps) return k.N * kappa * v / (S(2) * k.eps);
    return k.N * kappa * v / (S(2) * ax3);
}

}  // namespace hand
