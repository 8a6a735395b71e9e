#!/usr/bin/env bash
# The search of tools/target/worst_inputs.cpp on the three hand-written laws of
# tools/target/worst_inputs_test.hpp, worst_inputs_handover.hpp and worst_inputs_unreachable.hpp, whose
# modes are known: `handover`, which remembers its mode, must give a table with every handover it can take
# at least twice; `reachable` must
# give a table with every mode at least 8 times (a band it must scale into, a
# limit it must scale out to, a mode it must seed the memory for, the fault),
# its modes as the law computes them on the host again; `unreachable` must fail,
# naming its mode `never`. Runs on the host alone (no ARM toolchain).
#
#   tools/target/worst_inputs_test.sh
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
header="$root/tools/target/worst_inputs_test.hpp"
# The search for law $1 of header $2 (in tools/target).
flags=(-std=c++20 -O1 -Wall -Wextra -Wconversion -Werror -I"$root/runtime" -I"$root/tools/target")
c++ "${flags[@]}" -c "$root/tools/target/worst_inputs.cpp" -o "$work/worst_inputs.o"
build() {
    c++ "${flags[@]}" -DCTRLGEN_SPEC=worst_inputs_test -DCTRLGEN_CONTROLLER="$1" -DCTRLGEN_HEADER="\"$2\"" \
        "$root/tools/target/worst_inputs_law.cpp" "$work/worst_inputs.o" -o "$work/$1"
}
fail() { echo "worst_inputs_test: $*" >&2; exit 1; }

build reachable worst_inputs_test.hpp
"$work/reachable" "$header" "$work/reachable.hpp" "$work/reachable.modes" || fail "reachable: the search failed"
calls=$(wc -l < "$work/reachable.modes")
grep -q "constexpr int kCalls = $calls;" "$work/reachable.hpp" || fail "reachable: the table's kCalls is not the $calls calls of the modes"
for mode in near far limited wound fault; do
    count=$(grep -cx "$mode" "$work/reachable.modes" || true)
    [[ $count -ge 8 ]] || fail "reachable: mode $mode $count times, fewer than 8"
done
grep -Eq ', [1-9][0-9]* seeded memories' "$work/reachable.hpp" || fail "reachable: no seeded memory, though \`wound\` needs one"
# The table replayed on the host: the modes the law computes are the ones written.
cat > "$work/replay.cpp" <<'EOF'
#include <bit>
#include <cstdio>
#include <cstring>
#include "law.hpp"
#include "table.hpp"
int main() {
    using namespace target;
    const spec::Params<Scalar> p{};
    const law::Gains<Scalar> c{};
    Memory memory{};
    prepare_memory(memory);
    for (int i = 0; i < inputs::kCalls; ++i) {
        if (inputs::kSeeds[i] >= 0) std::memcpy(&memory, inputs::kSeedMemory[inputs::kSeeds[i]], sizeof memory);
        Measurement y{};
        for (int k = 0; k < inputs::kEntries; ++k) y[k] = std::bit_cast<Scalar>(inputs::kMeasurements[i][k]);
        const int mode = static_cast<int>(step_once(Coefficients{}, p, c, ObserverGains{}, y, memory).mode);
        if (mode != inputs::kModes[i]) return std::printf("call %d: mode %d, the table says %d\n", i, mode, inputs::kModes[i]), 1;
    }
    return 0;
}
EOF
cp "$work/reachable.hpp" "$work/table.hpp"
c++ -std=c++20 -O1 -I"$root/runtime" -I"$root/tools/target" -I"$work" -DCTRLGEN_SPEC=worst_inputs_test -DCTRLGEN_CONTROLLER=reachable \
    -DCTRLGEN_HEADER='"worst_inputs_test.hpp"' -include cstdint "$work/replay.cpp" -o "$work/replay"
"$work/replay" || fail "reachable: the table replayed gives other modes"

# A law that remembers its mode: every handover (previous mode, mode) it can take, at least twice,
# in the table; none into `jump` but from `high` (the law's own rule, checked as a check of the test).
build handover worst_inputs_handover.hpp
"$work/handover" "$root/tools/target/worst_inputs_handover.hpp" "$work/handover.hpp" "$work/handover.modes" ||
    fail "handover: the search failed"
for from in low high jump fault; do
    for to in low high jump fault; do
        count=$(awk -v a="$from" -v b="$to" 'NR > 1 && previous == a && $0 == b { n++ } { previous = $0 } END { print n + 0 }' \
            "$work/handover.modes")
        if [[ $to == jump && $from != high ]]; then
            [[ $count -eq 0 ]] || fail "handover: $from -> jump $count times, which the law never takes"
        else
            [[ $count -ge 2 ]] || fail "handover: $from -> $to $count times, fewer than 2"
        fi
    done
done
grep -q '13 handovers (previous mode, mode) of a remembered mode' "$work/handover.hpp" ||
    fail "handover: the table does not count the 13 handovers"

build unreachable worst_inputs_unreachable.hpp
if "$work/unreachable" "$root/tools/target/worst_inputs_unreachable.hpp" "$work/unreachable.hpp" "$work/unreachable.modes" 2> "$work/unreachable.err"; then
    fail "unreachable: the search succeeded, though no input reaches \`never\`"
fi
grep -q 'mode `never` reached 0 times' "$work/unreachable.err" || { cat "$work/unreachable.err" >&2; fail "unreachable: the failure does not name \`never\`"; }
echo "worst_inputs_test: reachable ($calls calls, every mode at least 8 times), handover (every handover twice) and unreachable (never: refused) as expected"
