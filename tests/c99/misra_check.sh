#!/bin/sh
# c99_misra: cppcheck's MISRA C:2012 addon over every generated C file under
# DIR (DIR/SPEC/NAME/*.c, with the runtime's runtime.h they include). Passes
# when every rule it reports is one of the documented deviations (DEVIATIONS:
# lines "RULE reason", docs/c99-backend.md says why each), and prints the
# count per rule. Exits 77 (skipped) without cppcheck or its MISRA addon.
# The addon runs offline; without the rule texts (which MISRA sells) it names
# the rules by number only.
#
#   misra_check.sh DIR RUNTIME_INCLUDE DEVIATIONS
set -u
dir=$1 runtime=$2 deviations=$3
if ! command -v cppcheck > /dev/null 2>&1; then
    echo "misra: cppcheck not found; skipping"
    exit 77
fi
report=$(mktemp)
trap 'rm -f "$report"' EXIT
count=0
for source in "$dir"/*/*/*.c; do
    [ -e "$source" ] || continue
    # The addon's own failure (no misra.py) is not a pass. -D__GNUC__: the one configuration the
    # compilers of the build (gcc, arm-none-eabi-gcc) see; without it cppcheck and the addon check
    # runtime.h's other one too (CTRLGEN_C_INLINE without the attribute), which reports the same
    # findings, line for line, at a quarter more CPU time.
    if ! cppcheck --addon=misra --std=c99 -D__GNUC__ --quiet --template='{file}:{line}: {id}' \
            -I"$runtime" -I"$(dirname "$source")" "$source" 2>> "$report"; then
        echo "misra: cppcheck failed on $source"
        exit 1
    fi
    count=$((count + 1))
done
if [ "$count" -eq 0 ]; then
    echo "misra: no .c files under $dir: nothing was checked"
    exit 1
fi
if grep -q "Bailing out\|addon.*not found\|Failed to execute" "$report"; then
    echo "misra: the addon did not run:"
    grep "Bailing out\|addon.*not found\|Failed to execute" "$report" | head -5
    exit 77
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
