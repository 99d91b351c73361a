#!/bin/sh
# Static analysis of the target code: every .c that an image of board/*/board.mk builds (the
# firmware/ core, its tasks and packing, each board's code, the QEMU board's bring-up image
# too; the lists come from make lint-images, so nothing of host_sim/ or tests/) and the headers
# they include (hal/hal.h among them). cppcheck 2.10 with its MISRA C:2012 addon runs once per
# image, its sources together (the cross-file rules see what links together) with its board's
# include path; then clang-tidy, file by file. Each passes when it reports nothing outside the
# documented deviations (docs/misra-deviations.md, mapped to lint/cppcheck-suppressions.txt),
# and every suppression must be one of those deviations.
# Findings go to $BUILD/lint/*.txt; LINT_VERBOSE=1 (make lint) prints them all.
. tests/sh/lib.sh
L=$BUILD/lint
mkdir -p "$L"
SUPP=lint/cppcheck-suppressions.txt
DEV=docs/misra-deviations.md
# As the target build sees them (board/common/firmware.mk), with the target's type sizes (int
# and pointers 32 bit); each board adds its own folder.
FW_INCS="-Ifirmware -Ifirmware/task -Ifirmware/comm -Ihal"
# "board image source..." per image; MAKEFLAGS cleared: this make is not a part of a parent's
# job server.
IMAGES=$(MAKEFLAGS='' MFLAGS='' make -s --no-print-directory BUILD="$BUILD" lint-images 2>"$L/images.err")
SRCS=$(echo "$IMAGES" | tr ' ' '\n' | grep '\.c$' | sort -u)
incs() { echo "-Iboard/common -Iboard/$1 $FW_INCS"; }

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
    # (no report, non-zero exit) is a failure too. One image at a time: the addon writes its
    # dump files beside the sources.
    : > "$L/cppcheck.raw"
    echo "$IMAGES" | while read -r board image srcs; do
        # shellcheck disable=SC2046,SC2086
        cppcheck -q --std=c99 --platform=arm32-wchar_t4 --addon=misra \
            --enable=warning,style,performance,portability --inline-suppr \
            --suppress=missingIncludeSystem --suppressions-list="$SUPP" \
            --template='{file}:{line}: {severity}: {id}: {message}' \
            $(incs "$board") $srcs 2>>"$L/cppcheck.raw" >"$L/cppcheck.$board.$image.log" ||
            { echo "cppcheck failed on $board/$image:"; cat "$L/cppcheck.$board.$image.log"; return 1; }
    done || return 1
    # without the rule texts every MISRA message is the same sentence: keep the rule id only;
    # a file in several images reports once
    sed 's/: misra violation (use --rule-texts=<file> to get proper output)$//' \
        "$L/cppcheck.raw" | sort -u > "$L/cppcheck.txt"
    findings "$L/cppcheck.txt"
}

run_clang_tidy() {
    : > "$L/clang-tidy.txt"
    : > "$L/clang-tidy.log"
    # each file once, with the include path of the first image that builds it
    echo "$IMAGES" | while read -r board image srcs; do
        for f in $srcs; do
            grep -q -x -F "$f" "$L/clang-tidy.done" 2>/dev/null && continue
            echo "$f" >> "$L/clang-tidy.done"
            # The boards' code for the target itself (its asm names Arm registers), its own
            # headers only (firmware/'s are checked as the host build sees them, from its files)
            # and without performance-no-int-to-ptr: its registers are addresses (the MISRA
            # Rule 11.4 deviation, docs/misra-deviations.md).
            case $f in
            board/*) tgt="--target=arm-none-eabi -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -ffreestanding"
                     opts="--header-filter=^board/ --checks=-performance-no-int-to-ptr" ;;
            *) tgt="-mgeneral-regs-only" opts="" ;;
            esac
            # clang-tidy prints "N warnings generated" on stderr: only its stdout is findings.
            # shellcheck disable=SC2046,SC2086
            clang-tidy --quiet --config-file=lint/clang-tidy.yaml $opts "$f" -- \
                -std=c99 $tgt $(incs "$board") \
                -Wall -Wextra -Wconversion -Wsign-conversion -Wshadow -Wundef -Wdouble-promotion \
                -Wstrict-prototypes -Wmissing-prototypes -Wvla \
                >>"$L/clang-tidy.txt" 2>>"$L/clang-tidy.log" || true
        done
    done
    rm -f "$L/clang-tidy.done"
    grep -E '^[^ ].*: (warning|error):' "$L/clang-tidy.txt" | sort -u > "$L/clang-tidy.findings" || true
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
    echo "make lint-images listed no sources:"; cat "$L/images.err"
    ok "the images' sources (make lint-images)" false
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
