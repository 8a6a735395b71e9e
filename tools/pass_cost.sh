#!/usr/bin/env bash
# What each of the lowering's decisions that save operations saves on the
# firmware's processor: the laws lowered with all of them on (`none` off),
# then with each turned off in turn (lower/program.hpp, LoweringOptions),
# each measured by tools/target_cost.sh (estimated Cortex-M4F cycles per
# step() call, float, parameters in RAM). A decision that does not pay on
# some law shows as a row where turning it off costs less.
#
#   tools/pass_cost.sh [LAW...]     (default: five laws that exercise every decision)
#
# Builds the build tree's ctrlgen_lowering_variant (BUILD, default build/).
# Exits 77 when qemu-system-arm or the ARM toolchain is missing.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${BUILD:-$root/build}
laws=("$@")
[[ ${#laws[@]} -gt 0 ]] || laws=(amb_voltage4/backstepping levitated_ball/lift amb_flux3/fl amb_flywheel/adaptive_xl two_link_arm/computed_torque)
cmake --build "$build" --target ctrlgen_lowering_variant > /dev/null
specs=()
for law in "${laws[@]}"; do
    spec="$root/specs/${law%%/*}.toml"
    [[ " ${specs[*]} " == *" $spec "* ]] || specs+=("$spec")
done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "| decision turned off | law | estimated cycles | instructions | VDIV + VSQRT |"
echo "|---|---|---:|---:|---:|"
for decision in none cost_driven_rewrites parameter_grouping shared_temporaries shared_reciprocals paired_reciprocals grouped_inputs shared_selection; do
    "$build/generator/ctrlgen_lowering_variant" "$decision" "$work/$decision" "${specs[@]}"
    set +e
    CTRLGEN_GENERATED="$work/$decision" "$root/tools/target_cost.sh" "${laws[@]}" > "$work/$decision.md"
    status=$?
    set -e
    [[ $status == 77 ]] && exit 77
    [[ $status == 0 ]] || { echo "pass_cost: target_cost.sh failed for $decision" >&2; exit 1; }
    # | law | scalar | instructions | cycles | share | FP | VDIV+VSQRT | mac | memory | bytes |
    tail -n +3 "$work/$decision.md" | awk -F'|' -v d="$decision" '{ printf "| %s | %s | %s | %s | %s |\n", d, $2, $5, $4, $8 }' |
        sed 's/  */ /g'
done
