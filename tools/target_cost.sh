#!/usr/bin/env bash
# Cost of every generated law on the firmware's processor, a Cortex-M4F,
# measured under QEMU (mps2-an386): instructions per call counted from an
# execution trace (exact), cycles estimated with the model of
# tools/target/trace_cost.cpp, code size, and the share of a 20 kHz period
# at 168 MHz (8,400 cycles).
#
#   tools/target_cost.sh [--check BUDGETS [--slack PERCENT]] [--keep DIR] [--language c99 --build BUILD] [LAW...]
#
# A LAW is SPEC/CONTROLLER (float) or SPEC/CONTROLLER:double; default: every
# controller in generated/ in float, and amb_flux3/fl in double. A law whose
# spec names an estimator is also SPEC/CONTROLLER+OBSERVER (amb_flux3/fl+ekf):
# its loop step(p, c, oc, y, loop, dt), the observer's update() and the law in
# one call, on the measurements the observer reads (in the default list of C++
# laws; with -DCTRLGEN_COEFFICIENTS, step(k, ok, p, c, oc, y, loop, dt)). Prints a
# Markdown table. Each law is built by arm-none-eabi-g++ 12 (-O2 -mcpu=cortex-m4
# -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb, newlib's libm) into its own
# program (tools/target/harness.cpp: one call of step() per measurement of the
# table tools/target/worst_inputs.cpp finds for the law on the host, at least 64
# calls, every mode of the law at least 8 times: bands, handovers, saturated
# modes, fault; memory carried over, parameters and gains in RAM), run under
# qemu-system-arm -singlestep -d exec,nochain; a call is every instruction from
# the entry of the function that calls step() to its return. The harness checks
# that each call runs in the mode the host found (else this script stops). The
# counting is first checked on a routine of known count (24 instructions).
# Each law's row has the mean over its calls and the worst case: the most
# estimated cycles of one call, and that call's mode.
#
# CTRLGEN_TARGET_FLAGS adds compiler flags (-fno-math-errno, say; -DCTRLGEN_COEFFICIENTS
# calls step() with the coefficients computed ahead, law::coefficients(params, gains);
# -DCTRLGEN_CONSTANT_PARAMETERS makes the parameters and gains const, folded into
# the code, where by default they are in RAM). TRACE_COST_MNEMONICS=1 prints, to
# standard error, each mnemonic's count and cycles per call.
#
# --check BUDGETS: exit 1 unless every law's worst-case estimated cycles are at
# most its budget in the file (lines "SPEC/CONTROLLER[:double] CYCLES
# [over=WORST]", # comments). over=WORST records a law whose worst case is
# known to exceed its budget (reported, with its worst input, in
# docs/performance.md): it is then held to WORST, which keeps it from getting
# worse, and listed on standard error as over budget, not failed.
# --modes adds a column: the worst case in each mode.
# --slack PERCENT allows that much over each budget (the C99 laws are held to
# the C++ laws' budgets plus 5 %).
# --language c99 measures the C99 law instead (`ctrlgen generate --language c99`
# with BUILD/generator/ctrlgen, compiled by arm-none-eabi-gcc -std=c99 with the
# same flags and -ffp-contract=fast, the C++ default, so that both fuse the
# same multiply-adds; measured() is then the C glue of BUILD/tests/c99_compare_source
# --harness, calling the C step() on the measurement the harness writes).
# CTRLGEN_GENERATED measures the headers of another folder than generated/
# (tools/pass_cost.sh: the same laws lowered with a decision turned off).
# Exits 77 (a skipped test) when qemu-system-arm or the ARM toolchain is missing.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
generated=${CTRLGEN_GENERATED:-$root/generated}
budgets= keep= laws=() language=cpp build= slack=0 by_mode=
while [[ $# -gt 0 ]]; do
    case $1 in
        --check) budgets=$2; shift 2 ;;
        --keep) keep=$2; shift 2 ;;
        --language) language=$2; shift 2 ;;
        --build) build=$2; shift 2 ;;
        --slack) slack=$2; shift 2 ;;
        --modes) by_mode=1; shift ;;
        -h|--help) sed -n '2,51p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) laws+=("$1"); shift ;;
    esac
done
for tool in arm-none-eabi-g++ arm-none-eabi-objdump arm-none-eabi-nm arm-none-eabi-size qemu-system-arm; do
    if ! command -v "$tool" > /dev/null; then
        echo "target_cost: $tool not found (install gcc-arm-none-eabi, libnewlib-arm-none-eabi, libstdc++-arm-none-eabi-newlib, qemu-system-arm); skipping"
        exit 77
    fi
done
if [[ ${#laws[@]} -eq 0 ]]; then
    for header in "$generated"/*/*.hpp; do
        name=$(basename "$header" .hpp)
        [[ $name == model ]] && continue
        grep -q 'using ControllerMemory' "$header" || continue  # an observer's header: measured with its law
        laws+=("$(basename "$(dirname "$header")")/$name")
        # The loop with its estimator, whose C99 form is not measured here.
        observer=$(sed -n 's/^ *\([A-Za-z_0-9]*\)::Memory<Scalar> estimator{}.*/\1/p' "$header")
        if [[ -n $observer && $language == cpp ]]; then
            laws+=("$(basename "$(dirname "$header")")/$name+$observer")
        fi
    done
    laws+=("amb_flux3/fl:double")
fi
work=${keep:-$(mktemp -d)}
mkdir -p "$work"
[[ -n $keep ]] || trap 'rm -rf "$work"' EXIT

c++ -std=c++17 -O2 "$root/tools/target/trace_cost.cpp" -o "$work/trace_cost"
flags=(${CTRLGEN_TARGET_FLAGS:-} -std=c++20 -O2 -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb -fno-exceptions -fno-rtti
       -nostartfiles -T "$root/tools/target/cortex_m4.ld" --specs=nosys.specs
       -I"$root/runtime" -I"$generated" -I"$root/tools/target")
# The host's search for the measurements is built with the same macros (of
# CTRLGEN_TARGET_FLAGS, its -D options: the others are the target compiler's).
host_flags=(-std=c++20 -O1 -I"$root/runtime" -I"$generated" -I"$root/tools/target")
for flag in ${CTRLGEN_TARGET_FLAGS:-}; do
    [[ $flag == -D* ]] && host_flags+=("$flag")
done

if [[ $language != cpp && $language != c99 ]]; then
    echo "target_cost: --language $language: cpp or c99" >&2
    exit 2
fi
if [[ $language == c99 && ( -z $build || ! -x $build/generator/ctrlgen || ! -x $build/tests/c99_compare_source ) ]]; then
    echo "target_cost: --language c99 needs --build BUILD with generator/ctrlgen and tests/c99_compare_source built" >&2
    exit 2
fi
c_flags=(${CTRLGEN_TARGET_FLAGS:-} -std=c99 -ffp-contract=fast -O2 -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb -I"$root/runtime")

# The C glue of one law (SPEC CONTROLLER SCALAR OUT), compiled to OUT.o with
# the law's C files; prints the object's path.
c_glue() {
    local spec=$1 controller=$2 scalar=$3 out=$4
    # A spec's C is generated once, for all of its laws.
    if [[ ! -d $work/c99/$spec ]]; then
        "$build/generator/ctrlgen" generate "$root/specs/$spec.toml" -o "$work/c99" --language c99 > /dev/null 2> "$out.log" ||
            { cat "$out.log" >&2; return 1; }
    fi
    "$build/tests/c99_compare_source" --harness "$out.c" "$root/specs/$spec.toml" "$controller" "$scalar" 2>> "$out.log" || { cat "$out.log" >&2; return 1; }
    arm-none-eabi-gcc "${c_flags[@]}" -I"$work/c99" -c "$out.c" -o "$out.o"
    echo "$out.o"
}

# The measurements of one law (HEADER OUT, then the law's -D options): OUT.inputs.hpp for
# the harness and OUT.modes, a mode name per call, from tools/target/worst_inputs.cpp (compiled
# once, below) linked with the law's part, worst_inputs_law.cpp.
search_inputs() {
    local header=$1 out=$2; shift 2
    c++ "${host_flags[@]}" "$@" "$root/tools/target/worst_inputs_law.cpp" "$work/worst_inputs.o" -o "$out.search" &&
        "$out.search" "$header" "$out.inputs.hpp" "$out.modes"
}
c++ "${host_flags[@]}" -c "$root/tools/target/worst_inputs.cpp" -o "$work/worst_inputs.o"

# Builds, runs and measures one program; prints "calls instructions cycles vdiv vsqrt mac memory taken bytes
# arithmetic worst worst_call worst_instructions" (trace_cost's line) and writes each call's cost to OUT.calls.
# MEASURED is the symbol of the measured function (measured() in C++, measured in C).
measured_symbol='measured[(][)]$'
measure() {
    local out=$1; shift
    arm-none-eabi-g++ "${flags[@]}" "$@" "$root/tools/target/harness.cpp" -o "$out.elf" -lm
    local code=0
    timeout 600 qemu-system-arm -M mps2-an386 -nographic -monitor none -serial none \
        -semihosting-config enable=on,target=native -kernel "$out.elf" \
        -singlestep -d exec,nochain -D "$out.trace" > "$out.console" 2>&1 || code=$?
    if [[ $code != 0 ]]; then
        cat "$out.console" >&2
        echo "target_cost: $out.elf exited $code on the target (4: a call ran in another mode than the host found)" >&2
        return 1
    fi
    arm-none-eabi-objdump -d "$out.elf" > "$out.dis"
    local entry returns text
    entry=$(arm-none-eabi-nm -C "$out.elf" | awk -v pattern="$measured_symbol" '$0 ~ pattern { print $1; exit }')
    [[ -n $entry ]] || { echo "target_cost: no measured() in $out.elf" >&2; return 1; }
    entry=$(printf '%x' $((16#$entry & ~1)))
    # The instruction after each call of measured().
    returns=
    for call in $(awk -v e="$entry" '$0 ~ ("bl\t" e " <") { split($1, a, ":"); print a[1] }' "$out.dis"); do
        returns+="$(printf '%x' $((16#$call + 4))) "
    done
    [[ -n $returns ]] || { echo "target_cost: no call of measured() in $out.elf" >&2; return 1; }
    # shellcheck disable=SC2086
    TRACE_COST_CALLS="$out.calls" "$work/trace_cost" "$out.dis" "$out.trace" "$entry" $returns
    rm -f "$out.trace"
}

# The counting, validated: 24 instructions per call by construction.
read -r calls known _ <<< "$(measure "$work/known" -DCTRLGEN_KNOWN_COUNT)"
if [[ $calls != 64 || $known != 24.00 ]]; then
    echo "target_cost: the counting is off: $calls calls of $known instructions, expected 64 of 24.00" >&2
    exit 1
fi

# The worst case in each mode of a measured law (OUT): "mode cycles, ..." in the order of the modes' first calls.
worst_by_mode() {
    paste -d' ' "$1.modes" "$1.calls" | awk '!($1 in worst) { order[++n] = $1; worst[$1] = 0 } $3 > worst[$1] { worst[$1] = $3 }
        END { for (i = 1; i <= n; ++i) printf "%s%s %.0f", (i > 1 ? ", " : ""), order[i], worst[order[i]] }'
}

header="| law | scalar | instructions per call | estimated cycles | of 8,400 | FP arithmetic cycles | VDIV + VSQRT | multiply-adds | loads + stores | code run [bytes] | worst-case cycles | worst call's mode | calls |"
rule="|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|"
[[ -n $by_mode ]] && header+=" worst case per mode |" rule+="---|"
echo "$header"
echo "$rule"
status=0
for entry in "${laws[@]}"; do
    law=${entry%%:*} scalar=float
    [[ $entry == *:double ]] && scalar=double
    spec=${law%%/*} controller=${law##*/} observer=
    extra=()
    if [[ $controller == *+* ]]; then
        observer=${controller#*+} controller=${controller%%+*}
        [[ $language == cpp ]] || { echo "target_cost: $entry: a law with its estimator is measured in C++ only" >&2; exit 1; }
        # The model's outputs the observer reads, in its order (its `measurement` enum).
        measured=$(awk '/^namespace measurement \{/ { inside = 1; next } inside { text = text $0; if ($0 ~ /\}/) exit }
            END { gsub(/.*\{|\}.*/, "", text); n = split(text, items, ","); for (i = 1; i <= n; ++i) { split(items[i], name, "=");
                  gsub(/ /, "", name[1]); printf "%sspec::output::%s", (i > 1 ? "," : ""), name[1] } }' "$generated/$spec/$observer.hpp")
        [[ -n $measured ]] || { echo "target_cost: $entry: no measurements in $generated/$spec/$observer.hpp" >&2; exit 1; }
        extra=(-DCTRLGEN_OBSERVER="$observer" -DCTRLGEN_MEASURED="$measured")
    fi
    if [[ $language == c99 ]]; then
        if ! glue=$(c_glue "$spec" "$controller" "$scalar" "$work/$spec-$controller-$scalar-glue"); then
            # The C99 backend does not print observers yet: a spec with one is left out, said so, until it does.
            if grep -q '^\[\[observer\]\]' "$root/specs/$spec.toml" && grep -q 'c printer' "$work/$spec-$controller-$scalar-glue.log"; then
                echo "target_cost: $entry: not measured in C99: the C99 backend does not print the observers of specs/$spec.toml" >&2
                continue
            fi
            echo "target_cost: $entry: no C glue" >&2
            exit 1
        fi
        extra=(-DCTRLGEN_C99 "$glue")
        measured_symbol=' measured$'
    fi
    out="$work/$spec-$controller${observer:++$observer}-$scalar"
    law_flags=(-DCTRLGEN_SPEC="$spec" -DCTRLGEN_CONTROLLER="$controller" -DCTRLGEN_HEADER="\"$spec/$controller.hpp\""
               -DCTRLGEN_SCALAR="$scalar")
    [[ -n $observer ]] && law_flags+=("${extra[@]}") extra=()
    search_inputs "$generated/$spec/$controller.hpp" "$out" "${law_flags[@]}" ||
        { echo "target_cost: $entry: no measurements reach every mode (see above)" >&2; exit 1; }
    read -r calls instructions cycles vdiv vsqrt mac memory taken bytes arithmetic worst worst_call _ <<< "$(measure "$out" \
        "${law_flags[@]}" -DCTRLGEN_INPUTS="\"$out.inputs.hpp\"" "${extra[@]}")"
    if [[ ${calls:-0} != "$(wc -l < "$out.modes")" ]]; then
        echo "target_cost: $entry did not build or run (see above)" >&2
        exit 1
    fi
    share=$(awk -v c="$cycles" 'BEGIN { printf "%.1f %%", 100 * c / 8400 }')
    divisions=$(awk -v a="$vdiv" -v b="$vsqrt" 'BEGIN { printf "%.0f", a + b }')
    worst_mode=$(sed -n "$((worst_call + 1))p" "$out.modes")
    printf '| %s::%s | %s | %.0f | %.0f | %s | %.0f | %s | %.0f | %.0f | %d | %.0f | %s | %d |' "$spec" "$controller${observer:++$observer}" "$scalar" "$instructions" "$cycles" \
        "$share" "$arithmetic" "$divisions" "$mac" "$memory" "$bytes" "$worst" "$worst_mode" "$calls"
    [[ -n $by_mode ]] && printf ' %s |' "$(worst_by_mode "$out")"
    echo
    if [[ -n $budgets ]]; then
        read -r budget over <<< "$(awk -v l="$entry" -v s="$slack" '$1 == l && $1 !~ /^#/ {
            over = $3 ~ /^over=[0-9]+$/ ? substr($3, 6) * (1 + s / 100) : ""; print $2 * (1 + s / 100), over }' "$budgets")"
        if [[ -z $budget ]]; then
            echo "target_cost: $entry has no budget in $budgets" >&2
            status=1
        elif [[ -n $over ]] && awk -v c="$worst" -v b="$budget" -v o="$over" 'BEGIN { exit !(c > b && c <= o) }'; then
            echo "target_cost: $entry: over budget as recorded: $worst estimated cycles in its worst call (mode $worst_mode), budget $budget, recorded $over" >&2
        elif awk -v c="$worst" -v b="$budget" 'BEGIN { exit !(c > b) }'; then
            echo "target_cost: $entry needs $worst estimated cycles in its worst call (mode $worst_mode; $cycles on average), over its budget of $budget" >&2
            status=1
        fi
    fi
done
exit $status
