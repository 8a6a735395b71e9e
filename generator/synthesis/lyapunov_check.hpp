// The post-condition synthesise() applies to every law that supplies a
// Lyapunov function (Law::lyapunov, Law::lyapunov_rate): per mode, the rate
// the method wrote down in closed form is dV/dt along the closed loop by the
// chain rule. A method's own derivation can be wrong in ways its own checks
// share; this one reads only the Law and the Model.
#pragma once

#include "spec/model.hpp"
#include "synthesis/law.hpp"

#include <optional>
#include <string>

namespace ctrlgen {

// Empty when, for every mode k, lyapunov_rate[k] equals
//   sum_i dV/dx_i * rate_i(x, u = mode k's outputs, no disturbance)
//   + sum_j dV/dz_j * dz_j/dt (the law's states, with the same u)
//   + sum over the references of dV/dy_d^(k) * y_d^(k+1) (the reference moves)
// with V = lyapunov[k], the law's signals written out and, for output
// feedback, each measured output as h(x); the model parameters the method
// designed with (Law::design_time) at their design values. An exact V
// (Law::lyapunov_rate_tolerance = 0) must hold for every value of the other
// parameters, the states, gains and references (all free; the zero test);
// one computed in double, at the parameters' values, to that tolerance
// (vanishes_within(), symbolic/zero_test.hpp). A guard's decisions and
// previous_mode are not written out (no such law has a V yet). Else what
// does not hold, for the message.
std::optional<std::string> lyapunov_rate_mismatch(const Model& model, const Law& law);

// The same as a refusal: a SpecError at the [[controller]] line that says the
// method has a bug (the law is not emitted). Called by synthesise().
void check_lyapunov_rates(const Model& model, const ControllerRequest& request, const Law& law);

}  // namespace ctrlgen
