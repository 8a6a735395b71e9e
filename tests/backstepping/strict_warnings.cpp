// step() of every backstepping test law (tests/backstepping/*.toml, generated into the build tree;
// it calls control() and, for the adaptive laws, controller_rates()) and one call with coefficients,
// float and double, compiled under the strict flags generated code promises (the test
// `backstepping_warnings`; the `warnings` test covers the laws in generated/).
#include "bs_book2/regulate.hpp"
#include "bs_book2/track.hpp"
#include "bs_chain3/track.hpp"
#include "bs_chain3/adaptive.hpp"
#include "bs_adaptive2/adaptive.hpp"
template <typename S> S run() {
    S sum = 0;
    { bs_book2::regulate::Memory m; auto c = bs_book2::regulate::step(bs_book2::Params<S>{}, bs_book2::regulate::Gains<S>{}, bs_book2::StateVector<S>{}, m, S(1e-3)); sum += c.u[0]; }
    { bs_book2::track::Memory m; auto c = bs_book2::track::step(bs_book2::Params<S>{}, bs_book2::track::Gains<S>{}, bs_book2::StateVector<S>{}, bs_book2::track::Reference<S>{}, m, S(1e-3)); sum += c.u[0]; }
    { bs_chain3::track::Memory m; auto c = bs_chain3::track::step(bs_chain3::Params<S>{}, bs_chain3::track::Gains<S>{}, bs_chain3::StateVector<S>{}, bs_chain3::track::Reference<S>{}, m, S(1e-3)); sum += c.u[0]; }
    { bs_chain3::adaptive::Memory<S> m; auto c = bs_chain3::adaptive::step(bs_chain3::Params<S>{}, bs_chain3::adaptive::Gains<S>{}, bs_chain3::StateVector<S>{}, bs_chain3::adaptive::Reference<S>{}, m, S(1e-3)); sum += c.u[0] + m.a_hat;
      auto k = bs_chain3::adaptive::coefficients(bs_chain3::Params<S>{}, bs_chain3::adaptive::Gains<S>{}); auto o = bs_chain3::adaptive::evaluate(k, bs_chain3::Params<S>{}, bs_chain3::adaptive::Gains<S>{}, bs_chain3::StateVector<S>{}, bs_chain3::adaptive::Reference<S>{}, m); sum += o.u[0]; }
    { bs_adaptive2::adaptive::Memory<S> m; auto c = bs_adaptive2::adaptive::step(bs_adaptive2::Params<S>{}, bs_adaptive2::adaptive::Gains<S>{}, bs_adaptive2::StateVector<S>{}, bs_adaptive2::adaptive::Reference<S>{}, m, S(1e-3)); sum += c.u[0] + m.theta_hat; }
    return sum;
}
int main() { return static_cast<int>(run<float>() + static_cast<float>(run<double>())); }
