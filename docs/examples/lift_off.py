"""The levitated ball's lift-off in Python (docs/python.md).

    python3 docs/examples/lift_off.py [OUT_DIR]      (default docs/figures)

specs/levitated_ball.toml's law `lift` tracks y_d(t), a smooth step from the support (8 cm below
the magnet) to 5 cm in 0.5 s, through a 0..24 V amplifier. The loop runs as firmware runs it:
step() every 0.1 ms, the voltage held (ctrlgen.simulate.sampled), the ball on its support until
the magnet outweighs it. Writes OUT_DIR/lift_off.png: the position against y_d, the current and
the voltage with the periods the amplifier saturates.
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python"))
import ctrlgen  # noqa: E402
from ctrlgen import simulate  # noqa: E402

REST, SET_POINT, LIFT_TIME = 0.08, 0.05, 0.5


def lift_trajectory(t):
    """y_d and its first three derivatives (a 7th-order smooth step: y_d''' continuous)."""
    tau, T, d = min(max(t / LIFT_TIME, 0.0), 1.0), LIFT_TIME, SET_POINT - REST
    s = tau ** 4 * (35 - 84 * tau + 70 * tau ** 2 - 20 * tau ** 3)
    s1 = 140 * (tau * (1 - tau)) ** 3 / T
    s2 = 420 * tau ** 2 * (1 - tau) ** 2 * (1 - 2 * tau) / T ** 2
    s3 = 840 * tau * (1 - tau) * (5 * tau ** 2 - 5 * tau + 1) / T ** 3
    return [REST + d * s, d * s1, d * s2, d * s3]


def main(out):
    m = ctrlgen.build(ROOT / "specs" / "levitated_ball.toml", laws=["lift"], double_only=True)
    law, p = m.lift, m.Params()

    def reference(t):
        r = law.Reference()
        r.y = lift_trajectory(t)
        return r

    def plant(t, x, u):  # the support holds the ball while the magnet pulls less than its weight
        support = np.zeros(1)
        dx = m.rate(p, x, u, support)
        if x[0] >= REST and dx[1] > 0:
            support[0] = p.m * dx[1]
            dx = m.rate(p, x, u, support)
            dx[0] = min(dx[0], 0.0)
        return dx

    def on_support(x):
        return np.array([REST, min(x[1], 0.0), x[2]]) if x[0] > REST else x

    run = simulate.sampled(m, law, [REST, 0.0, 0.0], 1e-4, 1.0, params=p, reference=reference, plant=plant,
                           after_period=on_support, rtol=1e-8, atol=1e-12)
    saturated = np.array([mode in (law.Mode.band_saturated, law.Mode.regular_saturated) for mode in run.modes])
    y_d = np.array([lift_trajectory(t)[0] for t in run.t])
    fig, (ax_y, ax_i, ax_u) = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    ax_y.plot(run.t, run.x[:, 0] * 100, label="ball")
    ax_y.plot(run.t, y_d * 100, "--", label="y_d")
    ax_y.invert_yaxis()
    ax_y.set_ylabel("distance below the magnet [cm]")
    ax_y.legend()
    ax_i.plot(run.t, run.x[:, 2])
    ax_i.set_ylabel("current [A]")
    ax_u.plot(run.t, run.u[:, 0])
    ax_u.plot(run.t[saturated], run.u[saturated, 0], "r.", markersize=3, label="at the amplifier's limit")
    ax_u.set_ylabel("voltage [V]")
    ax_u.set_xlabel("t [s]")
    ax_u.legend()
    ax_y.set_title("levitated_ball lift: sampled at 10 kHz, the voltage held")
    fig.tight_layout()
    fig.savefig(out / "lift_off.png", dpi=100)
    lift_off = run.t[np.argmax(run.x[:, 0] < REST - 1e-6)]
    return run, lift_off, y_d


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "figures"
    out.mkdir(parents=True, exist_ok=True)
    run, lift_off, y_d = main(out)
    error = np.max(np.abs(run.x[run.t > LIFT_TIME + 0.3, 0] - SET_POINT))
    print(f"lift-off at {lift_off:.4f} s; |y - 0.05 m| <= {error:.3g} m from 0.8 s on; "
          f"voltage within [{run.u[:, 0].min():.3g}, {run.u[:, 0].max():.3g}] V")
    # tests/test_examples.cpp's bounds for the same loop: lift-off between 0.03 and 0.08 s, settled, 0..24 V.
    assert 0.03 < lift_off < 0.08, lift_off
    assert np.max(np.abs(run.x[-100:, 0] - SET_POINT)) < 1e-6
    assert run.u[:, 0].min() >= 0 and run.u[:, 0].max() <= 24
