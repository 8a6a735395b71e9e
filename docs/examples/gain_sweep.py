"""A gain sweep of amb_flux3's placed poles in Python (docs/python.md).

    python3 docs/examples/gain_sweep.py [OUT_DIR]      (default docs/figures)

The law `fl` places the closed loop's poles at the roots of s^3 + alpha_y_2 s^2 + alpha_y_1 s +
alpha_y_0 (its Gains, the spec's poles by default). Here the poles are scaled by a factor f
(f = 1: the spec's design; the gains alpha_y_k scale by f^(3 - k)), and each design runs from
the paper's initial condition (x1 = 250 um, x3 = 1 uWb) in continuous time with solve_ivp. Per
design: the settling time (the last entry into |x1| <= 2 % of x1(0)) and the peak voltage |u|.
Writes OUT_DIR/gain_sweep.png and prints the table. The module is built for the one law it needs
(ctrlgen.build(..., laws=["fl"], double_only=True)): from a cold cache the whole run takes a
few seconds.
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


def settling_time(t, x1, band):
    outside = np.nonzero(np.abs(x1) > band)[0]
    if len(outside) == 0:
        return 0.0
    return t[outside[-1] + 1] if outside[-1] + 1 < len(t) else np.inf


def main(out):
    m = ctrlgen.build(ROOT / "specs" / "amb_flux3.toml", laws=["fl"], double_only=True)
    spec_gains = m.fl.Gains()
    poles = np.roots([1, spec_gains.alpha_y_2, spec_gains.alpha_y_1, spec_gains.alpha_y_0])
    x0 = [250e-6, 0.0, 1e-6]
    t = np.linspace(0, 1.0, 4001)
    factors = np.array([0.5, 0.75, 1.0, 1.5, 2.0, 3.0])
    settling, peak = [], []
    fig, (ax_x, ax_u) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    print("| f | poles [1/s] | settling time [s] | peak |u| [V] |\n|---:|---|---:|---:|")
    for f in factors:
        c = m.fl.Gains()
        coefficients = np.real(np.poly(f * poles))  # s^3 + a2 s^2 + a1 s + a0
        c.alpha_y_2, c.alpha_y_1, c.alpha_y_0 = coefficients[1], coefficients[2], coefficients[3]
        run = simulate.continuous(m, m.fl, x0, (0, t[-1]), gains=c, t_eval=t, rtol=1e-9, atol=1e-14)
        settling.append(settling_time(run.t, run.x[:, 0], 0.02 * x0[0]))
        peak.append(np.max(np.abs(run.u[:, 0])))
        ax_x.plot(run.t, run.x[:, 0] * 1e6, label=f"f = {f:g}")
        ax_u.plot(run.t, run.u[:, 0], label=f"f = {f:g}")
        roots = ", ".join(f"{r.real:.3g}" for r in np.sort_complex(f * poles))
        print(f"| {f:g} | {roots} | {settling[-1]:.4f} | {peak[-1]:.3g} |")
    ax_x.set_ylabel("x1 [um]")
    ax_u.set_ylabel("u [V]")
    ax_u.set_xlabel("t [s]")
    ax_x.set_xscale("symlog", linthresh=0.01)
    ax_x.legend(fontsize=8)
    ax_x.set_title("amb_flux3 fl: the spec's poles scaled by f, from x1 = 250 um")
    fig.tight_layout()
    fig.savefig(out / "gain_sweep.png", dpi=100)
    fig2, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(factors, settling, "o-", label="settling time [s]")
    ax.set_xlabel("pole scale f")
    ax.set_ylabel("settling time [s]")
    ax2 = ax.twinx()
    ax2.plot(factors, peak, "s--", color="C1", label="peak |u| [V]")
    ax2.set_ylabel("peak |u| [V]")
    ax.set_title("Faster poles settle sooner and ask more voltage")
    fig2.tight_layout()
    fig2.savefig(out / "gain_sweep_summary.png", dpi=100)
    return np.array(settling), np.array(peak)


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "figures"
    out.mkdir(parents=True, exist_ok=True)
    settling, peak = main(out)
    # Faster poles: sooner settled, more voltage (what the sweep is for; a run that says otherwise is wrong).
    assert np.all(np.diff(settling) < 0), settling
    assert np.all(np.diff(peak) > 0), peak
