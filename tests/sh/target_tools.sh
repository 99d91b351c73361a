# The host tools of the firmware checks, without a board or qemu: the telemetry decoder
# (build/host/decode) on captures made with the boards' own frame encoder (build/host/target
# frames) - its rows must be the estimates CSV rows of the same outputs (build/host/target csv,
# which reads the outputs directly), and noise, a lost frame, a damaged frame and a cut-off end
# must be found, counted and survived; and the outputs comparator (target compare), which must
# name the first differing record and field.
. tests/sh/lib.sh

if [ ! -x "$H/decode" ] || [ ! -x "$H/target" ]; then
    skip "target_tools" "build/host/decode or build/host/target not built (make all)"
    finish
    exit $?
fi

# 2000 samples at 20 kHz: a current vector turning with the rotor.
awk 'BEGIN { print "t_s,ia_A,ib_A,theta_m_rad"
    for (k = 0; k < 2000; k++) { t = k / 20000; th = 5 * t; e = 4 * th
        printf "%.9f,%.6f,%.6f,%.9f\n", t, -200 * sin(e), -200 * sin(e - 2.0943951), th } }' >"$T/rec.csv"
"$H/target" host --in "$T/rec.csv" --out "$T/all.out" >/dev/null 2>&1
"$H/target" csv --in "$T/all.out" --out "$T/all.csv" >/dev/null 2>&1
"$H/target" frames --in "$T/all.out" --out "$T/cap.bin" --every 3 >/dev/null 2>&1

rows_equal() {
    "$H/decode" --in "$T/cap.bin" --out "$T/dec.csv" --strict 2>"$T/err" || { cat "$T/err"; return 1; }
    grep -q "^decode: 667 frames, 0 lost, 0 damaged, 0 bytes skipped" "$T/err" || { cat "$T/err"; return 1; }
    # header, then samples 0, 3, 6, ... of the direct CSV
    awk 'NR == 1 || (NR - 2) % 3 == 0' "$T/all.csv" | cmp - "$T/dec.csv"
}
ok "every 3rd output as frames decodes to exactly those rows of the estimates CSV" rows_equal

# Noise before the first frame (with a false sync, A5 5A), one frame dropped, one byte damaged,
# the end cut off.
{ printf 'noise\245\132xx'; head -c $((86 * 10)) "$T/cap.bin"; tail -c +$((86 * 11 + 1)) "$T/cap.bin" | head -c $((86 * 600 + 30)); } >"$T/bad.bin"
b=$(od -An -tu1 -j $((9 + 86 * 20 + 30)) -N1 "$T/bad.bin" | tr -d ' ')
printf "\\$(printf %03o $(((b + 1) % 256)))" | dd of="$T/bad.bin" bs=1 seek=$((9 + 86 * 20 + 30)) conv=notrunc 2>/dev/null

survives() {
    "$H/decode" --in "$T/bad.bin" --out "$T/bad.csv" 2>"$T/err" || { cat "$T/err"; return 1; }
    cat "$T/err"
    # 610 frames in the file, one damaged: 609 good; lost = the dropped one and the damaged one;
    # damaged = that one and the false sync
    grep -q "^decode: 609 frames, 2 lost, 2 damaged" "$T/err" || return 1
    # every row still one of the true rows
    [ "$(tail -n +2 "$T/bad.csv" | grep -Fxvc -f "$T/all.csv")" -eq 0 ]
}
ok "noise, a lost frame, a damaged frame, a cut end: counted, the rest decoded exactly" survives

strict_fails() {
    "$H/decode" --in "$T/bad.bin" --out "$T/s.csv" --strict 2>"$T/err" && return 1
    [ ! -e "$T/s.csv" ] || { echo "an output file was left"; return 1; }
    grep -q "^$T/bad.bin:0: frame: no sync" "$T/err" || { cat "$T/err"; return 1; }
}
ok "--strict: the first bad byte is an error FILE:BYTE: frame: why, no output left" strict_fails

no_frames() {
    printf 'just text, no frames at all\n' >"$T/none.bin"
    "$H/decode" --in "$T/none.bin" --out "$T/n.csv" 2>"$T/err"
    [ $? -eq 2 ] && grep -q "no good frame" "$T/err" && [ ! -e "$T/n.csv" ]
}
ok "a capture without a frame: exit 2, no output" no_frames

compare() {
    "$H/target" compare "$T/all.out" "$T/all.out" >"$T/cmp" || { cat "$T/cmp"; return 1; }
    grep -qx "identical: 2000 records" "$T/cmp" || { cat "$T/cmp"; return 1; }
    # one byte of record 1235's status (offset 48 of 72), then a file one record short
    cp "$T/all.out" "$T/x.out"
    off=$((1234 * 72 + 48))
    b=$(od -An -tu1 -j $off -N1 "$T/x.out" | tr -d ' ')
    printf "\\$(printf %03o $(((b + 1) % 256)))" | dd of="$T/x.out" bs=1 seek=$off conv=notrunc 2>/dev/null
    "$H/target" compare "$T/all.out" "$T/x.out" >"$T/cmp" && return 1
    grep -q "^differ: record 1235 (sample 1234), field status: " "$T/cmp" || { cat "$T/cmp"; return 1; }
    head -c $((1999 * 72)) "$T/all.out" >"$T/short.out"
    "$H/target" compare "$T/all.out" "$T/short.out" >"$T/cmp" && return 1
    grep -q "ends after 1999 records" "$T/cmp" || { cat "$T/cmp"; return 1; }
}
ok "target compare: identical files, then the first differing record and field, a short file" compare

frames_check() {
    "$H/target" frames-check "$T/all.out" "$T/cap.bin" >"$T/fc" || { cat "$T/fc"; return 1; }
    grep -qx "frames: 667, each equal to the output of its sample" "$T/fc" || { cat "$T/fc"; return 1; }
    # frames of the changed outputs (record 1235 = sample 1234, a multiple of 1) against the true ones
    [ -f "$T/x.out" ] || return 1
    "$H/target" frames --in "$T/x.out" --out "$T/x.bin" >/dev/null 2>&1 || return 1
    "$H/target" frames-check "$T/all.out" "$T/x.bin" >"$T/fc" && return 1
    grep -q "^differ: record 1235 (sample 1234), field status: " "$T/fc" || { cat "$T/fc"; return 1; }
    # a damaged capture is an error of the capture (exit 2), not a difference
    "$H/target" frames-check "$T/all.out" "$T/bad.bin" >"$T/fc" 2>&1
    [ $? -eq 2 ] || { cat "$T/fc"; return 1; }
}
ok "target frames-check: each frame against its sample's output, first difference named" frames_check
finish
