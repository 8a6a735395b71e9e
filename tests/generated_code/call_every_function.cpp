// Calls every function of every generated header, compiled (never linked) by two
// tests with -Werror and strict warnings:
//   warnings: the host compiler, for float and double;
//   firmware: arm-none-eabi-g++ for a Cortex-M4F, float only (CTRLGEN_FLOAT_ONLY),
//             then nm must find no heap or exception symbols in the object.
//
// Each generated function gets a wrapper with external linkage, so the compiler
// must instantiate and emit it (and nm can report its size). The wrappers read
// Params and Gains from mutable globals, as firmware with tunable parameters
// would: the spec's values are not constant-folded into the code, and the
// default member initialisers of Params and Gains are instantiated (and
// warning-checked) too, which merely taking a function's address would not do.
#include "generated_headers.hpp"

#define CALL_MODEL(spec)                                                                     \
    namespace spec {                                                                         \
    ::spec::Params<Scalar> params{};                                                         \
    auto drift(const ::spec::StateVector<Scalar>& x) noexcept {                              \
        return ::spec::drift(params, x);                                                     \
    }                                                                                        \
    auto input_matrix(const ::spec::StateVector<Scalar>& x) noexcept {                       \
        return ::spec::input_matrix(params, x);                                              \
    }                                                                                        \
    auto rate(const ::spec::StateVector<Scalar>& x, const ::spec::InputVector<Scalar>& u,    \
              const ::spec::DisturbanceVector<Scalar>& d) noexcept {                         \
        return ::spec::rate(params, x, u, d);                                                \
    }                                                                                        \
    auto outputs(const ::spec::StateVector<Scalar>& x) noexcept {                            \
        return ::spec::outputs(params, x);                                                   \
    }                                                                                        \
    }

// Expanded after every CALL_MODEL, so `params` is the model's.
#define CALL_CONTROLLER(spec, controller)                                                    \
    namespace spec {                                                                         \
    namespace controller {                                                                   \
    ::spec::controller::Gains<Scalar> gains{};                                               \
    ::spec::controller::ControllerMemory<Scalar> memory{};                                   \
    auto evaluate(const ::spec::controller::Measurements<Scalar>& x) noexcept {              \
        return ::spec::controller::evaluate(params, gains, x, memory);                       \
    }                                                                                        \
    auto step(const ::spec::controller::Measurements<Scalar>& x, Scalar dt) noexcept {       \
        return ::spec::controller::step(params, gains, x, memory, dt);                       \
    }                                                                                        \
    ::spec::controller::Coefficients<Scalar> coefficient_values{};                           \
    void prepare_coefficients() noexcept {                                                   \
        coefficient_values = ::spec::controller::coefficients(params, gains);                \
    }                                                                                        \
    auto evaluate_k(const ::spec::controller::Measurements<Scalar>& x) noexcept {            \
        return ::spec::controller::evaluate(coefficient_values, params, gains, x, memory);   \
    }                                                                                        \
    auto control_k(const ::spec::controller::Measurements<Scalar>& x) noexcept {             \
        return ::spec::controller::control(coefficient_values, params, gains, x, memory);    \
    }                                                                                        \
    auto step_k(const ::spec::controller::Measurements<Scalar>& x, Scalar dt) noexcept {     \
        return ::spec::controller::step(coefficient_values, params, gains, x, memory, dt);   \
    }                                                                                        \
    }                                                                                        \
    }

// An observer's update() and prepare(); expanded after every CALL_MODEL.
#define CALL_OBSERVER(spec, observer)                                                        \
    namespace spec {                                                                         \
    namespace observer {                                                                     \
    ::spec::observer::Gains<Scalar> gains{};                                                 \
    ::spec::observer::Memory<Scalar> memory{};                                               \
    auto update(const ::spec::observer::MeasurementVector<Scalar>& y,                        \
                const ::spec::InputVector<Scalar>& u, Scalar dt) noexcept {                  \
        return ::spec::observer::update(params, gains, y, u, memory, dt);                    \
    }                                                                                        \
    void prepare(Scalar dt) noexcept { ::spec::observer::prepare(memory, dt); }              \
    }                                                                                        \
    }

// The loop step() of a controller with an estimator; after CALL_CONTROLLER and CALL_OBSERVER.
#define CALL_LOOP(spec, controller, observer)                                                \
    namespace spec {                                                                         \
    namespace controller {                                                                   \
    ::spec::controller::Loop<Scalar> loop{};                                                 \
    auto loop_step(const ::spec::observer::MeasurementVector<Scalar>& y, Scalar dt) noexcept { \
        return ::spec::controller::step(params, gains, observer::gains, y, loop, dt);          \
    }                                                                                        \
    }                                                                                        \
    }

namespace calls_float {
using Scalar = float;
CTRLGEN_FOR_EACH_MODEL(CALL_MODEL)
CTRLGEN_FOR_EACH_CONTROLLER(CALL_CONTROLLER)
CTRLGEN_FOR_EACH_OBSERVER(CALL_OBSERVER)
CTRLGEN_FOR_EACH_LOOP(CALL_LOOP)
}  // namespace calls_float

// A Cortex-M4F has no double-precision FPU: double code there would be soft-float
// and would only blur the firmware size, so the firmware test leaves it out.
#ifndef CTRLGEN_FLOAT_ONLY
namespace calls_double {
using Scalar = double;
CTRLGEN_FOR_EACH_MODEL(CALL_MODEL)
CTRLGEN_FOR_EACH_CONTROLLER(CALL_CONTROLLER)
CTRLGEN_FOR_EACH_OBSERVER(CALL_OBSERVER)
CTRLGEN_FOR_EACH_LOOP(CALL_LOOP)
}  // namespace calls_double
#endif
