// Using a generated controller in your own code: include the header, fill the
// state, call evaluate. Compiled and run by the tests, so it cannot rot.
#include "amb_flux3/fl.hpp"

#include <cstdio>

int main() {
    amb_flux3::Params<float> params;              // the spec's values; change any field at run time
    amb_flux3::fl::Gains<float> gains;            // the spec's gains
    gains.epsilon = 2e-6f;                        // e.g. widen the singular band

    amb_flux3::StateVector<float> x;              // measured state
    x[amb_flux3::state::x1] = 250e-6f;            // position [m]
    x[amb_flux3::state::x2] = 0.0f;               // velocity [m/s]
    x[amb_flux3::state::x3] = 1e-5f;              // flux [Wb]

    const auto out = amb_flux3::fl::evaluate(params, gains, x);
    const float u = out.u[amb_flux3::input::u];   // the voltage to apply
    std::printf("u = %g V (mode %s, v = %g)\n", static_cast<double>(u),
                out.mode == amb_flux3::fl::Mode::band ? "band" : "regular", static_cast<double>(out.v_y));
    return u < 0.0f ? 0 : 1;  // pulling the rotor back towards x1 = 0 needs u < 0 here
}
