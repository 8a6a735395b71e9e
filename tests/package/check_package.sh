#!/usr/bin/env bash
# tests/package/check_package.sh BUILD_DIR SOURCE_DIR: installs the ctrlgen
# build into a scratch prefix, then configures, builds and runs
# tests/package/ against that prefix (and nothing of the build tree).
set -euo pipefail
build=$1
source=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" > "$work/install.log"
for f in bin/ctrlgen include/ctrlgen/runtime.hpp lib/cmake/ctrlgen/ctrlgenConfig.cmake \
         lib/cmake/ctrlgen/ctrlgenConfigVersion.cmake lib/cmake/ctrlgen/CtrlgenAddController.cmake \
         share/doc/ctrlgen/LICENSE share/doc/ctrlgen/LICENSE.runtime; do
  [[ -e $work/prefix/$f ]] || { echo "check_package: $f was not installed" >&2; exit 1; }
done
"$work/prefix/bin/ctrlgen" --version
cmake -S "$source/tests/package" -B "$work/consumer" -DCMAKE_PREFIX_PATH="$work/prefix" \
      -DCTRLGEN_SPEC="$source/specs/amb_flux3.toml" -DCTRLGEN_EXAMPLE="$source/examples/use_controller.cpp" \
      > "$work/configure.log"
grep -q "ctrlgen generator: $work/prefix/bin/ctrlgen" "$work/configure.log" ||
  { echo "check_package: the consumer did not find the installed generator:" >&2; cat "$work/configure.log" >&2; exit 1; }
cmake --build "$work/consumer" > "$work/build.log" || { cat "$work/build.log" >&2; exit 1; }
"$work/consumer/use_controller"
echo "check_package: installed, found, generated, built and ran"
