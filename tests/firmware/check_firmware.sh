#!/bin/sh
# The `firmware` test: compiles the generated code for a Cortex-M4F and checks
# the object needs neither a heap nor exception support, then prints its code
# size (for the docs).
#
#   check_firmware.sh CXX NM SIZE OBJECT COMPILER_ARGS...
#
# Exits 77 (the test's SKIP_RETURN_CODE) when the ARM toolchain was not found
# at configure time, so the test shows as skipped rather than passed.
set -u

cxx=$1 nm=$2 size=$3 object=$4
shift 4

for tool in "$cxx" "$nm" "$size"; do
    if [ ! -x "$tool" ]; then
        echo "firmware: arm-none-eabi toolchain not found ($tool); skipping"
        exit 77
    fi
done

"$cxx" "$@" -o "$object" || exit 1

# Defined or undefined, any of these means heap or exception machinery:
# the C allocator (and newlib's reentrant _r variants), every operator new and
# delete (_Znw*, _Zna*, _Zdl*, _Zda*), and throwing.
forbidden='^(malloc|free|calloc|realloc|_malloc_r|_free_r|_calloc_r|_realloc_r|_Znw.*|_Zna.*|_Zdl.*|_Zda.*|__cxa_throw|__cxa_allocate_exception)$'
symbols=$("$nm" "$object") || exit 1
found=$(printf '%s\n' "$symbols" | awk '{ print $NF }' | grep -E "$forbidden")
if [ -n "$found" ]; then
    echo "firmware: forbidden symbols in $object:"
    printf '  %s\n' $found
    exit 1
fi
if ! printf '%s\n' "$symbols" | grep -q ' T '; then
    echo "firmware: $object defines no functions: nothing was checked"
    exit 1
fi

echo "firmware: no heap or exception symbols in $object"
echo "undefined symbols (what the firmware must link):"
printf '%s\n' "$symbols" | awk '$1 == "U" { print "  " $2; n++ } END { if (!n) print "  (none)" }'
echo "functions, largest first (bytes):"
"$nm" -C -S -t d --size-sort -r "$object" | awk '$3 ~ /^[Tt]$/ { printf "  %6d  ", $2 + 0; for (i = 4; i <= NF; ++i) printf "%s%s", $i, (i < NF ? " " : "\n") }'
# Inline functions the compiler did not inline live in .text.<name> sections.
"$size" -A "$object" | awk '$1 ~ /^\.text/ { text += $2 } END { printf "firmware: .text = %d bytes (all .text* sections)\n", text }'
