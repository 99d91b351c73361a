#!/bin/sh
# Runs every part of the test suite and ends with one line "N passed, N failed, N skipped".
# A part is a command whose last line is "N passed, N failed" (", N skipped" optional):
#   the unit-test runner (plain and under ASan/UBSan), then tests/sh/*.sh in name order.
# REQUIRE_ALL=1 (set by CI) turns every skip into a failure.
BUILD=${BUILD:-build}
SHARED=${SHARED:-../shared}
export BUILD SHARED
total_p=0 total_f=0 total_s=0
log=$(mktemp)
trap 'rm -f "$log"' EXIT

part() {
    name=$1; shift
    echo "== $name"
    "$@" >"$log" 2>&1
    rc=$?
    # Show failures and skips in full, the rest as its summary line.
    grep -E '^(FAIL|SKIP|  )|skip' "$log"
    last=$(grep -E '^[a-z: ]*[0-9]+ passed, [0-9]+ failed' "$log" | tail -n 1)
    p=$(echo "$last" | sed -n 's/^[^0-9]*\([0-9][0-9]*\) passed.*/\1/p')
    f=$(echo "$last" | sed -n 's/.* \([0-9][0-9]*\) failed.*/\1/p')
    s=$(echo "$last" | sed -n 's/.* \([0-9][0-9]*\) skipped.*/\1/p')
    [ -n "$p" ] || p=0
    [ -n "$f" ] || f=0
    [ -n "$s" ] || s=0
    if [ -z "$last" ] || { [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; }; then
        tail -n 20 "$log"
        echo "   $name: exited $rc without a clean summary"
        f=$((f + 1))
    fi
    echo "   $name: $p passed, $f failed, $s skipped"
    total_p=$((total_p + p)); total_f=$((total_f + f)); total_s=$((total_s + s))
}

part unit "$BUILD/host/unit_tests"
part unit-asan-ubsan "$BUILD/san/unit_tests"
for t in tests/sh/*.sh; do
    [ "$(basename "$t")" = lib.sh ] && continue
    [ -f "$t" ] || continue
    part "$(basename "$t" .sh)" sh "$t"
done

if [ "${REQUIRE_ALL:-0}" = 1 ] && [ "$total_s" -gt 0 ]; then
    echo "REQUIRE_ALL=1: $total_s skipped test(s) count as failed"
    total_f=$((total_f + total_s))
fi
echo "$total_p passed, $total_f failed, $total_s skipped"
[ "$total_f" -eq 0 ]
