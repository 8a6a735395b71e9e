#!/usr/bin/env python3
"""Summarise a bench_laws JSON report: ns per call and ratio to the hand-written law.

    BUILD/bench/bench_laws --benchmark_repetitions=10 --benchmark_enable_random_interleaving=true \
        --benchmark_out=bench.json --benchmark_out_format=json
    tools/bench_summary.py bench.json

For every benchmark: the median and the fastest (min) repetition, in ns per call,
and, for the amb_flux3 laws, each divided by the hand-written law's (same scalar
type and parameter mode, same run). Needs --benchmark_repetitions (>= 2), which produce the aggregates.
"""
import json
import sys


def main(path):
    with open(path) as f:
        report = json.load(f)
    stats = {}
    order = []
    for b in report["benchmarks"]:
        if b.get("run_type") != "aggregate":
            continue
        name, agg = b["run_name"], b["aggregate_name"]
        if name not in stats:
            stats[name] = {}
            order.append(name)
        scale = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}[b.get("time_unit", "ns")]
        stats[name][agg] = b["real_time"] * scale
    if not stats:
        sys.exit("bench_summary.py: no aggregates in %s (run with --benchmark_repetitions)" % path)

    ctx = report.get("context", {})
    print("%s, %s CPUs at %s MHz (nominal), %s"
          % (ctx.get("host_name", "?"), ctx.get("num_cpus", "?"), ctx.get("mhz_per_cpu", "?"), ctx.get("date", "")))
    print("%-44s %9s %9s %9s %9s" % ("benchmark", "median ns", "min ns", "/hand med", "/hand min"))
    rank = {"hand_written": 0, "fl": 1, "fl_paper": 2, "fl_sign_band": 3, "currents": 4, "rate": 5}

    def key(name):
        model, fn, scalar, mode = name.split("/")
        return (mode != "numeric", scalar != "double", model != "amb_flux3", rank.get(fn, 9), name)

    for name in sorted(order, key=key):
        model, fn, scalar, mode = name.split("/")
        hand = stats.get("/".join(["amb_flux3", "hand_written", scalar, mode]), {})
        s = stats[name]
        med, lo = s.get("median"), s.get("min")

        def ratio(a, b):
            return "%9.2f" % (a / b) if a and b and model == "amb_flux3" and fn != "rate" else "%9s" % "-"

        print("%-44s %9.2f %9s %s %s" % (name, med, "%.2f" % lo if lo else "-",
                                         ratio(med, hand.get("median")), ratio(lo, hand.get("min"))))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
