#!/bin/sh
# c99_compile_host / c99_compile_cortex_m4: compiles every generated C file
# under DIR (DIR/SPEC/NAME/*.c) on its own with CC and the flags given, and fails
# on the first warning (the flags carry -Werror) or when there is nothing to
# compile. Exits 77 (skipped) when CC is not there.
#
#   compile_all.sh CC DIR RUNTIME_INCLUDE FLAGS...
set -u
cc=$1 dir=$2 runtime=$3
shift 3
if ! command -v "$cc" > /dev/null 2>&1; then
    echo "compile_all: $cc not found; skipping"
    exit 77
fi
count=0
for source in "$dir"/*/*/*.c; do
    [ -e "$source" ] || continue
    "$cc" "$@" -I"$runtime" -c "$source" -o /dev/null || { echo "compile_all: $source failed"; exit 1; }
    count=$((count + 1))
done
if [ "$count" -eq 0 ]; then
    echo "compile_all: no .c files under $dir: nothing was checked"
    exit 1
fi
echo "compile_all: $count files compiled cleanly with $cc $*"
