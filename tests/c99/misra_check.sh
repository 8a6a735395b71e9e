#!/bin/sh
# c99_misra: cppcheck's MISRA C:2012 addon over every generated C file under
# DIR (DIR/SPEC/NAME/*.c, with the runtime's runtime.h they include). Passes
# when every rule it reports is one of the documented deviations (DEVIATIONS:
# lines "RULE reason", docs/c99-backend.md says why each), and prints the
# count per rule. Exits 77 (skipped) without cppcheck or its MISRA addon.
# The addon runs offline; without the rule texts (which MISRA sells) it names
# the rules by number only.
#
# What `cppcheck --addon=misra FILE` does, done a spec at a time: cppcheck
# dumps each file's tokens (--dump), then one run of the addon reads every
# dump of the spec, and a second its cross-file summaries (the rules on
# unused declarations and on linkage, 2.x and 8.7), which it judges over the
# spec's files together, as the firmware links them. cppcheck run per file
# starts the addon's Python once a file, which was nine tenths of the time.
#
#   misra_check.sh DIR RUNTIME_INCLUDE DEVIATIONS
set -u
dir=$1 runtime=$2 deviations=$3
if ! command -v cppcheck > /dev/null 2>&1; then
    echo "misra: cppcheck not found; skipping"
    exit 77
fi
# The addon is installed beside cppcheck's other files (Debian: /usr/lib/<triplet>/cppcheck/addons).
addon=""
for candidate in /usr/lib/*/cppcheck/addons/misra.py /usr/lib/cppcheck/addons/misra.py \
                 /usr/share/cppcheck/addons/misra.py /usr/local/share/cppcheck/addons/misra.py \
                 "$(dirname "$(command -v cppcheck)")/../share/cppcheck/addons/misra.py"; do
    if [ -f "$candidate" ]; then
        addon=$candidate
        break
    fi
done
if [ -z "$addon" ] || ! command -v python3 > /dev/null 2>&1; then
    echo "misra: cppcheck's MISRA addon (misra.py) or python3 not found; skipping"
    exit 77
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
report=$work/report
: > "$report"
count=0
for spec in "$dir"/*/*/; do
    dumps=""
    for source in "$spec"*.c; do
        [ -e "$source" ] || continue
        # -D__GNUC__: the one configuration the compilers of the build (gcc, arm-none-eabi-gcc) see;
        # without it cppcheck and the addon check runtime.h's other one too (CTRLGEN_C_INLINE without
        # the attribute), which reports the same findings, line for line, at a quarter more CPU time.
        copy=$work/$(basename "$(dirname "$spec")")_$(basename "$source")
        if ! cppcheck --dump --std=c99 -D__GNUC__ --quiet -I"$runtime" -I"$spec" "$source" > "$work/cppcheck.log" 2>&1; then
            echo "misra: cppcheck failed on $source:"
            head -5 "$work/cppcheck.log"
            exit 1
        fi
        mv "$source.dump" "$copy.dump"
        dumps="$dumps $copy.dump"
        count=$((count + 1))
    done
    [ -n "$dumps" ] || continue
    # --cli: findings as JSON lines and the summaries into NAME.ctu-info. The addon exits 1 when it
    # reports a finding; a Python error (a traceback) is its own failure, not a pass.
    # shellcheck disable=SC2086
    python3 "$addon" --cli $dumps > "$work/findings" 2> "$work/addon.log"
    # shellcheck disable=SC2086
    python3 "$addon" --cli $(echo "$dumps" | sed 's/\.dump/.ctu-info/g') >> "$work/findings" 2>> "$work/addon.log"
    if grep -q "Traceback\|Error" "$work/addon.log"; then
        echo "misra: the addon failed on $spec:"
        head -10 "$work/addon.log"
        exit 1
    fi
    sed -n 's/^{"file": "\([^"]*\)", "linenr": \([0-9]*\),.*"errorId": "\([^"]*\)".*/\1:\2: misra-\3/p' \
        "$work/findings" >> "$report"
    rm -f "$work"/*.dump "$work"/*.ctu-info
done
if [ "$count" -eq 0 ]; then
    echo "misra: no .c files under $dir: nothing was checked"
    exit 1
fi
echo "misra: $count files; findings per rule (deviation: documented in docs/c99-backend.md):"
status=0
for rule in $(grep -o 'misra-c2012-[0-9]*\.[0-9]*' "$report" | sed 's/misra-c2012-//' | sort -t. -k1,1n -k2,2n -u); do
    n=$(grep -c "misra-c2012-$rule\$" "$report")
    if grep -q "^$rule " "$deviations"; then
        echo "  $rule: $n (deviation)"
    else
        echo "  $rule: $n NOT A DOCUMENTED DEVIATION, e.g.:"
        grep "misra-c2012-$rule\$" "$report" | head -3 | sed 's/^/    /'
        status=1
    fi
done
exit $status
