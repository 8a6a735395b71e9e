"""The cost of a generated law's step() called from Python (issue 26: within 1 us of the C++ call).

    python3 bench/python_step.py [BENCH_LAWS]

Builds amb_flux3 (law fl) and levitated_ball (law lift) with ctrlgen.build(), then times step()
called from Python on a fixed state with its Memory changed in place (the hot path of a
simulation): the fastest of 7 runs of 100,000 calls each, per call. With the path of
bench_laws (Google Benchmark, build/bench/bench_laws), it runs the C++ fl in the same run, so
that the Python call's cost stands beside the C++ call's (docs/performance.md, "Python").
Benchmarks, not a timed test: run on a quiet machine, `taskset -c 1` in front.
"""

import subprocess
import sys
import timeit
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))
import ctrlgen  # noqa: E402


def per_call(f, calls=100000, repeats=7):
    return min(timeit.repeat(f, number=calls, repeat=repeats)) / calls


def main():
    flux3 = ctrlgen.build(ROOT / "specs" / "amb_flux3.toml", laws=["fl"], double_only=True)
    ball = ctrlgen.build(ROOT / "specs" / "levitated_ball.toml", laws=["lift"], double_only=True)
    p, c, memory = flux3.Params(), flux3.fl.Gains(), flux3.fl.Memory()
    x = np.array([250e-6, 0.0, 1e-6])
    bp, bc, bmemory, r = ball.Params(), ball.lift.Gains(), ball.lift.Memory(), ball.lift.Reference()
    bx = np.array([0.06, 0.0, 7.0])
    rows = [("amb_flux3 fl: step(p, c, x, memory, dt)", per_call(lambda: flux3.fl.step(p, c, x, memory, 5e-5))),
            ("amb_flux3 fl: step(...).u", per_call(lambda: flux3.fl.step(p, c, x, memory, 5e-5).u)),
            ("levitated_ball lift: step(p, c, x, r, memory, dt)", per_call(lambda: ball.lift.step(bp, bc, bx, r, bmemory, 1e-4))),
            ("a Python call doing nothing (baseline)", per_call(lambda: None))]
    print("| call from Python | ns per call |\n|---|---:|")
    for name, seconds in rows:
        print(f"| {name} | {seconds * 1e9:.0f} |")
    if len(sys.argv) > 1:
        done = subprocess.run([sys.argv[1], "--benchmark_filter=^amb_flux3/fl/", "--benchmark_min_time=0.2"],
                              capture_output=True, text=True)
        print("\nC++ in the same run (bench_laws):\n" + done.stdout)


if __name__ == "__main__":
    main()
