#!/usr/bin/env bash
# Wall time of the generator itself, per spec.
#
#   tools/time_generator.sh [-r RUNS] [--ctrlgen EXE] [SPEC...]
#
# Times `ctrlgen generate SPEC -o DIR` (DIR a fresh temporary folder) RUNS times
# per spec (default 10, after one untimed warm-up run) and prints the minimum,
# median and maximum wall time, and the peak resident memory of one run
# (/usr/bin/time, when installed); also `ctrlgen --help` (process start-up:
# loading GiNaC and CLN, static initialisation) and all specs in one call. Uses hyperfine when it is installed,
# otherwise a loop around `date +%s.%N`.
#
# EXE defaults to $CTRLGEN, else build-bench/generator/ctrlgen, else
# build/generator/ctrlgen (build it with `cmake --build BUILD --target ctrlgen`).
# SPEC defaults to every specs/*.toml.
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
runs=10
exe=${CTRLGEN:-}
specs=()
while [[ $# -gt 0 ]]; do
    case $1 in
        -r) runs=$2; shift 2 ;;
        --ctrlgen) exe=$2; shift 2 ;;
        -h|--help) sed -n '2,4p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        -*) echo "time_generator.sh: unknown option $1" >&2; exit 2 ;;
        *) specs+=("$1"); shift ;;
    esac
done
if [[ -z $exe ]]; then
    for candidate in "$root/build-bench/generator/ctrlgen" "$root/build/generator/ctrlgen"; do
        [[ -x $candidate ]] && { exe=$candidate; break; }
    done
fi
[[ -n $exe && -x $exe ]] || { echo "time_generator.sh: no ctrlgen executable (--ctrlgen EXE)" >&2; exit 1; }
[[ ${#specs[@]} -gt 0 ]] || specs=("$root"/specs/*.toml)

work=$(mktemp -d "${TMPDIR:-/tmp}/ctrlgen-time.XXXXXX")
trap 'rm -rf "$work"' EXIT

echo "ctrlgen: $exe"
echo "runs per spec: $runs (after 1 warm-up), output to a fresh temporary folder"
echo
if command -v hyperfine >/dev/null; then
    for spec in "${specs[@]}"; do
        hyperfine --warmup 1 --runs "$runs" --prepare "rm -rf $work/out" \
            "$exe generate $spec -o $work/out"
    done
    exit 0
fi

# time_runs LABEL COMMAND...: RUNS timed runs of COMMAND (after a warm-up), one table row.
time_runs() {
    local label=$1 i t0 t1 stats rss=-
    shift
    rm -rf "$work/out"
    "$@" >/dev/null   # warm-up (and a check that it works)
    local times=()
    for ((i = 0; i < runs; i++)); do
        rm -rf "$work/out"
        t0=$(date +%s.%N)
        "$@" >/dev/null
        t1=$(date +%s.%N)
        times+=("$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", (b - a) * 1000 }')")
    done
    stats=$(printf '%s\n' "${times[@]}" | sort -g | awk '{ v[NR] = $1 } END {
        m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2
        printf "%10.1f %10.1f %10.1f", v[1], m, v[NR] }')
    if [[ -x /usr/bin/time ]]; then
        rm -rf "$work/out"
        local kb
        kb=$(/usr/bin/time -f '%M' "$@" 2>&1 >/dev/null | tail -n 1)
        rss="$((kb / 1024)) MiB"
    fi
    printf '%-28s %s %12s\n' "$label" "$stats" "$rss"
}

printf '%-28s %10s %10s %10s %12s\n' "" "min [ms]" "median" "max" "peak RSS"
time_runs "(ctrlgen --help: start-up)" "$exe" --help
for spec in "${specs[@]}"; do
    time_runs "$(basename "$spec")" "$exe" generate "$spec" -o "$work/out"
done
if [[ ${#specs[@]} -gt 1 ]]; then
    time_runs "(all ${#specs[@]} in one call)" "$exe" generate "${specs[@]}" -o "$work/out"
fi
