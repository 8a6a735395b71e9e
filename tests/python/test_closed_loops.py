"""ctrlgen.simulate against the C++ closed loops of the project's tests (issue 26, item 3).

    python3 tests/python/test_closed_loops.py      (CTest: python_closed_loops)

CTRLGEN_CLOSED_LOOPS names the folder tests/python/closed_loops.cpp wrote: the loops of
tests/test_closed_loop.cpp and tests/test_examples.cpp (amb_flux3 `fl` from the paper's initial
condition, the levitated ball's lift from its support, the two-link arm's tracking), each
sampled (step() per period, the input held) and, for fl and the arm, continuous (the law in the
rate), integrated by C++ finely enough for the comparison. Here the same loops run through the
Python modules and solve_ivp; every state agrees to 1e-9 of its largest magnitude on the run.
"""

import os
import sys
import unittest
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "python"))
import ctrlgen  # noqa: E402
from ctrlgen import simulate  # noqa: E402

LOOPS = Path(os.environ.get("CTRLGEN_CLOSED_LOOPS", "."))
SPECS = Path(os.environ.get("CTRLGEN_SPECS", Path(__file__).resolve().parents[2] / "specs"))
TOLERANCE = 1e-9


def cpp_rows(name, n, m):
    data = np.fromfile(LOOPS / f"{name}.bin", dtype=np.float64).reshape(-1, 1 + n + m)
    return data[:, 0], data[:, 1:1 + n], data[:, 1 + n:]


# The references and the support of tests/closed_loop_setups.hpp.
def arm_reference(law, t):
    r = law.Reference()
    r.y1 = [0.8 * np.sin(2 * t), 0.8 * 2 * np.cos(2 * t), -0.8 * 4 * np.sin(2 * t)]
    r.y2 = [0.5 * np.sin(3 * t), 0.5 * 3 * np.cos(3 * t), -0.5 * 9 * np.sin(3 * t)]
    return r


REST, SET_POINT, LIFT_TIME = 0.08, 0.05, 0.5


def lift_reference(law, t):
    tau, T, d = min(max(t / LIFT_TIME, 0.0), 1.0), LIFT_TIME, SET_POINT - REST
    s = tau ** 4 * (35 - 84 * tau + 70 * tau ** 2 - 20 * tau ** 3)
    s1 = 140 * (tau * (1 - tau)) ** 3 / T
    s2 = 420 * tau ** 2 * (1 - tau) ** 2 * (1 - 2 * tau) / T ** 2
    s3 = 840 * tau * (1 - tau) * (5 * tau ** 2 - 5 * tau + 1) / T ** 3
    r = law.Reference()
    r.y = [REST + d * s, d * s1, d * s2, d * s3]
    return r


def ball_plant(m, p):
    def rate(t, x, u):
        support = np.zeros(1)
        dx = m.rate(p, x, u, support)
        if x[0] >= REST and dx[1] > 0:  # on the support, pulled less than its weight: held
            support[0] = p.m * dx[1]
            dx = m.rate(p, x, u, support)
            dx[0] = min(dx[0], 0.0)
        return dx
    return rate


def stop_at_support(x):
    if x[0] > REST:
        x = x.copy()
        x[0], x[1] = REST, min(x[1], 0.0)
    return x


class ClosedLoops(unittest.TestCase):
    def agree(self, result, name, n, m):
        t, x, u = cpp_rows(name, n, m)
        k = len(t)
        self.assertGreaterEqual(len(result.t), k, name)  # sampled() adds the state at t_end
        np.testing.assert_allclose(result.t[:k], t[:k], rtol=0, atol=1e-12)
        scale = np.max(np.abs(x), axis=0)
        worst = np.max(np.abs(result.x[:k] - x[:k]) / scale)
        print(f"{name}: {k} samples, largest difference {worst:.3g} of each state's largest magnitude")
        self.assertLess(worst, TOLERANCE, name)
        u_scale = np.max(np.abs(u), axis=0)
        self.assertLess(np.max(np.abs(result.u[:k] - u[:k]) / u_scale), 1e3 * TOLERANCE, name + ": inputs")

    def test_flux3_fl(self):
        m = ctrlgen.build(SPECS / "amb_flux3.toml")
        x0 = [250e-6, 0.0, 1e-6]
        sampled = simulate.sampled(m, m.fl, x0, 5e-5, 0.02)
        self.assertEqual(sampled.status, "")
        self.agree(sampled, "flux3_sampled", 3, 1)
        continuous = simulate.continuous(m, m.fl, x0, (0, 0.02), t_eval=np.arange(201) * 1e-4)
        self.assertEqual(continuous.status, "")
        self.agree(continuous, "flux3_continuous", 3, 1)

    def test_two_link_arm(self):
        m = ctrlgen.build(SPECS / "two_link_arm.toml")
        law = m.computed_torque
        x0 = [0.3, -0.4, 0.0, 0.0]
        reference = lambda t: arm_reference(law, t)  # noqa: E731
        continuous = simulate.continuous(m, law, x0, (0, 1.0), reference=reference, t_eval=np.arange(101) * 1e-2)
        self.agree(continuous, "arm_continuous", 4, 2)
        sampled = simulate.sampled(m, law, x0, 1e-3, 0.5, reference=reference)
        self.agree(sampled, "arm_sampled", 4, 2)

    def test_levitated_ball_lift(self):
        m = ctrlgen.build(SPECS / "levitated_ball.toml")
        law, p = m.lift, m.Params()
        sampled = simulate.sampled(m, law, [REST, 0.0, 0.0], 1e-4, 0.2, params=p,
                                   reference=lambda t: lift_reference(law, t), plant=ball_plant(m, p),
                                   after_period=stop_at_support)
        self.assertEqual(sampled.status, "")
        self.assertEqual(sampled.modes[0], law.Mode.band_saturated)  # as tests/test_examples.cpp finds
        self.agree(sampled, "ball_sampled", 3, 1)


if __name__ == "__main__":
    unittest.main()
