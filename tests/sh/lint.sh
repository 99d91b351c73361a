#!/bin/sh
# Static analysis of the target code, all of firmware/ (every .c and the headers they include,
# hal/hal.h among them): cppcheck 2.10 with its MISRA C:2012 addon, then clang-tidy. Each passes when it
# reports nothing outside the documented deviations (docs/misra-deviations.md, mapped to
# lint/cppcheck-suppressions.txt), and every suppression must be one of those deviations.
# Findings go to $BUILD/lint/*.txt; LINT_VERBOSE=1 (make lint) prints them all.
. tests/sh/lib.sh
L=$BUILD/lint
mkdir -p "$L"
SRCS=$(ls firmware/*.c firmware/task/*.c 2>/dev/null)
SUPP=lint/cppcheck-suppressions.txt
DEV=docs/misra-deviations.md
# As the host build sees them, with the target's type sizes (int and pointers 32 bit).
INCS="-Ifirmware -Ifirmware/task -Ifirmware/comm -Ihal"

findings() {   # file: its findings, or the reason it is missing
    if [ -s "$1" ]; then
        n=$(wc -l < "$1")
        echo "$n finding(s), in $1:"
        if [ "${LINT_VERBOSE:-0}" = 1 ]; then cat "$1"; else head -n 12 "$1"; fi
        return 1
    fi
    return 0
}

run_cppcheck() {
    # --error-exitcode is not used: the report file is the verdict, so a crash of the addon
    # (no report, non-zero exit) is a failure too.
    cppcheck -q --std=c99 --platform=arm32-wchar_t4 --addon=misra \
        --enable=warning,style,performance,portability --inline-suppr \
        --suppress=missingIncludeSystem --suppressions-list="$SUPP" \
        --template='{file}:{line}: {severity}: {id}: {message}' \
        $INCS $SRCS 2>"$L/cppcheck.raw" >"$L/cppcheck.log" || { cat "$L/cppcheck.log"; return 1; }
    # without the rule texts every MISRA message is the same sentence: keep the rule id only
    sed 's/: misra violation (use --rule-texts=<file> to get proper output)$//' \
        "$L/cppcheck.raw" > "$L/cppcheck.txt"
    findings "$L/cppcheck.txt"
}

run_clang_tidy() {
    : > "$L/clang-tidy.txt"
    for f in $SRCS; do
        # clang-tidy prints "N warnings generated" on stderr: only its stdout is findings.
        clang-tidy --quiet --config-file=lint/clang-tidy.yaml "$f" -- \
            -std=c99 -mgeneral-regs-only $INCS \
            -Wall -Wextra -Wconversion -Wsign-conversion -Wshadow -Wundef -Wdouble-promotion \
            -Wstrict-prototypes -Wmissing-prototypes -Wvla \
            >>"$L/clang-tidy.txt" 2>>"$L/clang-tidy.log" || true
    done
    grep -E '^[^ ].*: (warning|error):' "$L/clang-tidy.txt" > "$L/clang-tidy.findings" || true
    findings "$L/clang-tidy.findings"
}

# Every suppressed MISRA rule appears as a "Rule N.M" heading of the deviation list, and every
# suppression names a file (no blanket suppression of a rule everywhere).
suppressions_documented() {
    rc=0
    grep -v -E '^[[:space:]]*(#|$)' "$SUPP" > "$L/supp.txt"
    while IFS= read -r line; do
        id=${line%%:*}
        rule=${id#misra-c2012-}
        case $line in *:*) ;; *) echo "$SUPP: $line: no file pattern"; rc=1 ;; esac
        case $id in
        misra-c2012-*)
            grep -q -E "^#+ .*Rule $rule([^0-9.]|\$)" "$DEV" || { echo "$SUPP: $id: not in $DEV"; rc=1; } ;;
        *)
            grep -q -F "$id" "$DEV" || { echo "$SUPP: $id: not in $DEV"; rc=1; } ;;
        esac
    done < "$L/supp.txt"
    return $rc
}

if [ -z "$SRCS" ]; then
    skip "lint" "no sources in firmware/ or hal/"
else
    ok "every suppression is a documented deviation" suppressions_documented
    if command -v cppcheck >/dev/null 2>&1; then   # Debian's cppcheck ships the MISRA addon
        ok "cppcheck + MISRA C:2012 addon: no findings outside the deviations" run_cppcheck
    else
        skip "cppcheck" "not installed (apt-get install cppcheck)"
    fi
    if command -v clang-tidy >/dev/null 2>&1; then
        ok "clang-tidy: no findings" run_clang_tidy
    else
        skip "clang-tidy" "not installed (apt-get install clang-tidy)"
    fi
fi
[ "${LINT_VERBOSE:-0}" = 1 ] && for f in "$L/cppcheck.txt" "$L/clang-tidy.findings"; do
    [ -s "$f" ] && { echo "== $f"; cat "$f"; }
done
finish
