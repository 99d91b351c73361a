#!/bin/sh
# A short run of every libFuzzer target (tests/fuzz/fuzz_*.c, built here by `make fuzz-bins`):
# FUZZ_TIME seconds each (default 3; make fuzz uses 60), from the committed seed corpus.
# Passes when no target finds a crash, a sanitizer report, a broken property or a hang
# (-timeout 10 s per input). New inputs go to a scratch corpus ($BUILD/fuzz/corpus/<target>
# with FUZZ_KEEP=1, else a temp dir), never into tests/fuzz/corpus. Skips, in one line naming
# the Debian package, when clang is missing (REQUIRE_ALL=1 turns that into a failure).
. tests/sh/lib.sh
FUZZ_TIME=${FUZZ_TIME:-3}
names=$(ls tests/fuzz/fuzz_*.c 2>/dev/null | sed 's|tests/fuzz/fuzz_\(.*\)\.c|\1|')

run_target() {   # name: fuzz it, print "NAME: N executions, ..." and the crash report if any
    n=$1
    bin=$BUILD/fuzz/$n
    if [ "${FUZZ_KEEP:-0}" = 1 ]; then work=$BUILD/fuzz/corpus/$n; else work=$T/corpus_$n; fi
    mkdir -p "$work" "$T/art_$n"
    "$bin" -max_total_time="$FUZZ_TIME" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
        -artifact_prefix="$T/art_$n/" "$work" "tests/fuzz/corpus/$n" >"$T/log_$n" 2>&1
    rc=$?
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$T/log_$n")
    echo "$n: ${execs:-?} executions in ${FUZZ_TIME} s, exit $rc" >> "$T/summary"
    if [ $rc -ne 0 ] || ls "$T/art_$n"/* >/dev/null 2>&1; then
        grep -E 'ERROR|property failed|runtime error|SUMMARY|Test unit written' "$T/log_$n" | head -n 12
        ls "$T/art_$n"
        return 1
    fi
    return 0
}

if ! command -v clang >/dev/null 2>&1; then
    skip "fuzz" "clang not installed (apt-get install clang libclang-rt-14-dev)"
elif [ -z "$names" ]; then
    skip "fuzz" "no targets in tests/fuzz"
elif ! MAKEFLAGS= ${MAKE:-make} -s BUILD="$BUILD" fuzz-bins >"$T/build" 2>&1; then
    _f=$((_f + 1)); echo "FAIL fuzz targets build (make fuzz-bins)"
    grep -E 'error|Error' "$T/build" | head -n 12 | sed 's/^/  | /'
else
    : > "$T/summary"
    for n in $names; do
        if [ ! -x "$BUILD/fuzz/$n" ]; then
            _f=$((_f + 1)); echo "FAIL fuzz $n: $BUILD/fuzz/$n not built (make fuzz-bins)"
            continue
        fi
        [ -d "tests/fuzz/corpus/$n" ] || { _f=$((_f + 1)); echo "FAIL fuzz $n: no seed corpus"; continue; }
        ok "fuzz $n (${FUZZ_TIME} s)" run_target "$n"
    done
    sed 's/^/  /' "$T/summary"
fi
finish
