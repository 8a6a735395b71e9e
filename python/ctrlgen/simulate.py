"""Closed loops of a generated law and its plant in SciPy (docs/python.md).

Two ways the loop is closed:

- continuous(): the law evaluated continuously, dx/dt = rate(p, x, u(t, x), d), integrated by
  scipy.integrate.solve_ivp; a law with controller states (a PID's integral) adds them to the
  integrated state, their rates from the law's controller_rates();
- sampled(): what firmware runs, the law's step() once per period on the measurement of the
  sample, its input held over the period (zero-order hold) while solve_ivp integrates the plant.

Both take the model's module (what ctrlgen.build() returns), the law's submodule, and optionally
params, gains, a reference (a Reference, or a function of t returning one), a disturbance (a
function of (t, x, u) returning d; default zero) or a whole plant (a function of (t, x, u)
returning dx/dt, for a plant beyond the model: a support, a contact; default the model's rate).
They return a Result: the times, the states (one row per time), the inputs and the modes (the
law's Mode values).
"""

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp


@dataclass
class Result:
    t: np.ndarray        # (K,) times [s]
    x: np.ndarray        # (K, n) plant states at those times
    u: np.ndarray        # (K, m) the inputs: at t (continuous), held from t on (sampled)
    modes: list          # K Mode values of the law
    status: str = ""     # solve_ivp's message where it stopped early, else ""


def _reference_at(law, reference, t):
    if not bool(law.kTracks):
        return None
    if reference is None:
        return law.Reference()
    return reference(t) if callable(reference) else reference


def _disturbance(model, disturbance, t, x, u):
    if disturbance is None:
        return np.zeros(model.kDisturbances)
    return np.asarray(disturbance(t, x, u), dtype=float)


def _plant(model, p, plant, disturbance):
    if plant is not None:
        return plant
    return lambda t, x, u: model.rate(p, x, u, _disturbance(model, disturbance, t, x, u))


def _law_arguments(model, law, p, c, x, r):
    measured = law.measure(p, x)
    return (p, c, measured) if r is None else (p, c, measured, r)


def _controller_states(law, memory):
    names = getattr(law, "controller_state_names", ())
    return np.array([getattr(memory, n) for n in names], dtype=float)


def _set_controller_states(law, memory, z):
    for name, value in zip(getattr(law, "controller_state_names", ()), z):
        setattr(memory, name, float(value))


def continuous(model, law, x0, t_span, *, params=None, gains=None, reference=None, disturbance=None, plant=None,
               memory=None, t_eval=None, method="DOP853", rtol=1e-12, atol=1e-15, max_step=np.inf):
    """The loop in continuous time (see the module's docstring). The controller states, if any, start
    at memory's (default: the law's initial Memory). Returns a Result at t_eval (default: solve_ivp's
    own steps); Result.u and Result.modes are the law's at those points."""
    p = params if params is not None else model.Params()
    c = gains if gains is not None else law.Gains()
    memory = memory if memory is not None else law.Memory()
    plant = _plant(model, p, plant, disturbance)
    n = int(model.kStates)
    z0 = _controller_states(law, memory)

    def control(t, s):
        _set_controller_states(law, memory, s[n:])
        r = _reference_at(law, reference, t)
        out = law.control(*_law_arguments(model, law, p, c, s[:n], r), memory)
        return out, r

    def rate(t, s):
        out, r = control(t, s)
        dx = plant(t, s[:n], out.u)
        if len(z0) == 0:
            return dx
        dz = law.controller_rates(*_law_arguments(model, law, p, c, s[:n], r), memory)
        return np.concatenate([dx, dz])

    solution = solve_ivp(rate, t_span, np.concatenate([np.asarray(x0, dtype=float), z0]), method=method,
                         t_eval=t_eval, rtol=rtol, atol=atol, max_step=max_step)
    inputs, modes = [], []
    for k in range(len(solution.t)):
        out, _ = control(solution.t[k], solution.y[:, k])
        inputs.append(out.u)
        modes.append(out.mode)
    return Result(solution.t, solution.y[:n].T.copy(), np.array(inputs), modes,
                  "" if solution.success else solution.message)


def sampled(model, law, x0, period, t_end, *, params=None, gains=None, reference=None, disturbance=None, plant=None,
            after_period=None, memory=None, method="DOP853", rtol=1e-12, atol=1e-15):
    """The loop firmware runs (see the module's docstring): prepare(memory, period), then per sample
    step() on the sample's measurement and the plant integrated over the period with that input held;
    after_period(x), if given, returns the state the next sample sees (a support that stops the
    plant). Returns a Result at the sampling instants 0, T, 2T, ... (the last one, t_end, has the input of
    the period before it)."""
    p = params if params is not None else model.Params()
    c = gains if gains is not None else law.Gains()
    memory = memory if memory is not None else law.Memory()
    plant = _plant(model, p, plant, disturbance)
    law.prepare(memory, period)
    steps = int(round(t_end / period))
    x = np.asarray(x0, dtype=float)
    times, states, inputs, modes = [], [], [], []
    status = ""
    for k in range(steps):
        t = k * period
        r = _reference_at(law, reference, t)
        out = law.step(*_law_arguments(model, law, p, c, x, r), memory, period)
        u = out.u
        times.append(t), states.append(x), inputs.append(u), modes.append(out.mode)
        piece = solve_ivp(lambda tau, s: plant(tau, s, u), (t, t + period), x, method=method, rtol=rtol, atol=atol)
        if not piece.success:
            status = f"at t = {t}: {piece.message}"
            break
        x = piece.y[:, -1].copy()
        if after_period is not None:
            x = np.asarray(after_period(x), dtype=float)
    else:
        times.append(steps * period), states.append(x), inputs.append(inputs[-1] if inputs else None)
        modes.append(modes[-1] if modes else None)
    return Result(np.array(times), np.array(states), np.array(inputs), modes, status)
