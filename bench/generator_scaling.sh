#!/usr/bin/env bash
# CPU time of `ctrlgen generate` on families of models that grow: the chain of
# N levitated masses (bench/models/mass_chain.sh), one run per N. Prints a
# Markdown table (N, states, CPU seconds) and the growth exponent p of
# time ~ N^p fitted over the largest half of the N (least squares on log-log).
#
#   bench/generator_scaling.sh [--ctrlgen EXE] [N...]      (default N: 1..8 10 12 16)
#
# EXE defaults to $CTRLGEN, else build/generator/ctrlgen.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
exe=${CTRLGEN:-$root/build/generator/ctrlgen}
sizes=()
while [[ $# -gt 0 ]]; do
    case $1 in
        --ctrlgen) exe=$2; shift 2 ;;
        -h|--help) sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) sizes+=("$1"); shift ;;
    esac
done
[[ ${#sizes[@]} -gt 0 ]] || sizes=(1 2 3 4 5 6 7 8 10 12 16)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

echo "| N | states | CPU [s] |"
echo "|---:|---:|---:|"
: > "$work/times"
for n in "${sizes[@]}"; do
    bash "$root/bench/models/mass_chain.sh" "$n" > "$work/chain.toml"
    TIMEFORMAT='%U %S'
    cpu=$( { time "$exe" generate "$work/chain.toml" -o "$work/out" > /dev/null; } 2>&1 | awk '{print $1 + $2}')
    printf '| %d | %d | %.2f |\n' "$n" $((3 * n)) "$cpu"
    echo "$n $cpu" >> "$work/times"
done
awk '{ n[NR] = $1; t[NR] = ($2 > 0.005 ? $2 : 0.005) }
     END {
       if (NR < 2) exit
       first = int(NR / 2) + 1; if (first > NR - 1) first = NR - 1   # at least two points
       k = 0; sx = sy = sxx = sxy = 0
       for (i = first; i <= NR; ++i) { x = log(n[i]); y = log(t[i]); sx += x; sy += y; sxx += x * x; sxy += x * y; ++k }
       p = (k * sxy - sx * sy) / (k * sxx - sx * sx)
       printf "\ngrowth exponent (time ~ N^p, N = %d..%d): p = %.2f\n", n[first], n[NR], p
     }' "$work/times"
