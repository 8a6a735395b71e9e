#!/usr/bin/env bash
# Bode plots of the sensitivity function |S(e^{jwT})| of the loop the firmware
# runs, checked at the operating point (generator/check/loop.hpp; docs/cli.md,
# "The loop at the operating point"): for a few laws of specs/, the largest
# singular value of S at the plant input and at the sensors against
# frequency, with the ISO 14839-3 zone limits (3, 4, 5), from
# `ctrlgen analyze SPEC --json` (controllers[].loop.sensitivity), drawn by
# gnuplot into docs/figures/sensitivity_<model>_<law>.png. Not part of the
# tests. Needs gnuplot and python3 (tools/install-deps.sh).
#
#   bash tools/sensitivity.sh                 the laws below
#   bash tools/sensitivity.sh SPEC LAW ...    others (pairs)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${BUILD_DIR:-build}
ctrlgen=$build/generator/ctrlgen
[ -x "$ctrlgen" ] || cmake --build "$build" --target ctrlgen > /dev/null
out=docs/figures
mkdir -p "$out"
pairs=("$@")
[ ${#pairs[@]} -gt 0 ] || pairs=(specs/flexible_joint.toml track specs/cart_pole_lqr.toml lqr_sampled
                                specs/levitated_ball.toml lift specs/amb_flywheel.toml pid_xu
                                specs/pvtol.toml tracking)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for ((i = 0; i < ${#pairs[@]}; i += 2)); do
  spec=${pairs[i]} law=${pairs[i+1]}
  model=$(basename "$spec" .toml)
  "$ctrlgen" analyze "$spec" --json > "$tmp/analysis.json"
  # One line per frequency: Hz, |S| at the input, at the sensors; the title from the check.
  title=$(python3 - "$tmp/analysis.json" "$law" "$tmp/curve.dat" <<'PY'
import json, sys
view = json.load(open(sys.argv[1]))
law = next(c for c in view["controllers"] if c["name"] == sys.argv[2])
loop = law.get("loop", {})
if not loop.get("checked"):
    sys.exit("not checked: " + loop.get("why_not", "refused"))
with open(sys.argv[3], "w") as f:
    for hz, s_in, s_out in loop["sensitivity"]:
        f.write(f"{hz} {s_in} {s_out}\n")
peak = loop["input_peak"]
print(f"{view.get('model', '')} {sys.argv[2]}: period {loop['period']:g} s, max|S| at the input "
      f"{peak['value']:.3g} at {peak['hz']:.3g} Hz (zone {loop['zone']})")
PY
)
  gnuplot <<GP
set terminal pngcairo size 1100,650 font 'sans,12' noenhanced
set output '$out/sensitivity_${model}_${law}.png'
set title "$title"
set logscale x
set xlabel 'frequency [Hz]'
set ylabel '|S| [dB]'
set grid
set key bottom right
plot '$tmp/curve.dat' using 1:(20*log10(\$2)) with lines lw 2 title 'S at the plant input (max singular value)', \
     '' using 1:(20*log10(\$3)) with lines lw 1 dt 2 title 'S at the sensors', \
     20*log10(3) with lines lc rgb '#2e8b57' dt 3 title 'ISO 14839-3 A/B (3)', \
     20*log10(4) with lines lc rgb '#daa520' dt 3 title 'B/C (4)', \
     20*log10(5) with lines lc rgb '#b22222' dt 3 title 'C/D (5)'
GP
  echo "$out/sensitivity_${model}_${law}.png"
done
