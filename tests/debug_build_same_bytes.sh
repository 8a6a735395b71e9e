#!/usr/bin/env bash
# tests/debug_build_same_bytes.sh SOURCE_DIR WORK_DIR: builds the generator
# in Debug (no optimisation: another binary, other addresses, other term
# orders in GiNaC) and checks that it writes generated/ byte for byte, as the
# Release build does (issue 13.6). Runs with address randomisation as the
# machine has it.
set -euo pipefail
source=$1
work=$2
mkdir -p "$work"
# -O0 without -g: the optimisation and the assertions of a Debug build, whose bytes are the question, without
# its debug information, which cannot change what the generator writes and costs a quarter of the compile.
cmake -S "$source" -B "$work/build" -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG=-O0 \
      -DCTRLGEN_BUILD_TESTS=OFF -DCTRLGEN_BUILD_BENCH=OFF \
      > "$work/configure.log"
cmake --build "$work/build" --target ctrlgen -j2 > "$work/build.log" || { tail -30 "$work/build.log" >&2; exit 1; }
rm -rf "$work/out"
"$work/build/generator/ctrlgen" generate "$source"/specs/*.toml -o "$work/out" > /dev/null
if ! diff -r "$work/out" "$source/generated" > "$work/diff.txt"; then
  echo "debug_build_same_bytes: a Debug build writes other bytes than generated/:" >&2
  head -40 "$work/diff.txt" >&2
  echo "(when Determinism.CheckedInGeneratedCodeIsUpToDate fails too, generated/ is stale instead:" \
       "cmake --build build --target regenerate, then commit generated/)" >&2
  exit 1
fi
echo "debug_build_same_bytes: the Debug generator writes generated/ byte for byte"
