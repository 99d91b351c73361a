# replay from the command line: output format, --every, stdin/stdout, and for each kind of bad
# input exit status 2, a FILE:LINE (or FILE: record N) message, and no output that looks complete.
. tests/sh/lib.sh

R=$H/replay
HDR='t_s,id_A,iq_A,Tm_Nm,wm_radps,ww_radps,dwm_radps2,Tw_Nm,Tas_Nm,Fx_N,Fzf_N,Fzr_N,ax_mps2,vx_mps,flags,mass_kg,grade_rad,Fbrake_N,flux_Wb,magnet_C'

# A physical recording of n samples at 20 kHz: 100 A of iq-like current on a slowly turning rotor.
make_rec() {
    awk -v n="$1" 'BEGIN {
        print "# made by cli_replay.sh"
        print "t_s,ia_A,ib_A,theta_m_rad,vx_mps"
        for (k = 0; k < n; k++) {
            t = k / 20000; th = 2 * t; e = 4 * th
            printf "%.9f,%.6f,%.6f,%.9f,%.3f\n", t, -100 * sin(e), -100 * sin(e - 2.0943951), th, 0
        }
    }'
}

if [ ! -x "$R" ]; then
    skip "replay" "build/host/replay not built (make all)"
    finish
    exit
fi

make_rec 200 >"$T/good.csv"

good_run() {
    "$R" --in "$T/good.csv" --out "$T/est.csv" || return 1
    [ "$(head -n 1 "$T/est.csv")" = "$HDR" ] || { echo "header: $(head -n 1 "$T/est.csv")"; return 1; }
    [ "$(wc -l <"$T/est.csv")" -eq 201 ] || { echo "rows: $(wc -l <"$T/est.csv")"; return 1; }
    # 18 fields per row, flags as 0x%08x (15th), then mass, grade, brake force
    awk -F, 'NR > 1 && (NF != 20 || length($15) != 10 || $15 !~ /^0x[0-9a-f]+$/) { print "row " NR ": " $0; bad = 1 }
             END { exit bad }' "$T/est.csv"
}
ok "replay writes the estimates CSV: exact header, one row per sample" good_run

every_run() {
    "$R" --in "$T/good.csv" --out "$T/every.csv" --every 10 || return 1
    [ "$(wc -l <"$T/every.csv")" -eq 21 ] || { echo "rows: $(wc -l <"$T/every.csv")"; return 1; }
    # the rows kept are samples 0, 10, 20, ... of the full output
    awk 'NR == 1 || (NR - 2) % 10 == 0' "$T/est.csv" | cmp - "$T/every.csv"
}
ok "--every 10 writes samples 0, 10, 20, ..." every_run

pipe_run() {
    "$R" --in - --out - <"$T/good.csv" >"$T/pipe.csv" || return 1
    cmp "$T/pipe.csv" "$T/est.csv"
}
ok "--in - --out -: stdin to stdout, same output" pipe_run

compare_run() {
    "$R" --in "$T/good.csv" --out "$T/cmp.csv" --compare >"$T/report" || return 1
    for s in id_A iq_A Tm_Nm wm_radps Fx_N Fzf_N ax_mps2 vx_mps; do
        grep -q "^  $s " "$T/report" || { echo "no row for $s"; cat "$T/report"; return 1; }
    done
    grep -q '^vx at end' "$T/report" && grep -q 'recording truth' "$T/report"
}
ok "--compare reports every signal, vx at the end and the truth distance" compare_run

# The double reference is the paper's open closed forms: with the estimators on (the default)
# the signals they re-base have no number against it; with enable = 0 every signal has one.
compare_rebased() {
    grep -q '^  Fx_N .* -   (estimator' "$T/report" || { echo "Fx_N compared with the paper"; return 1; }
    grep -q '^  Tm_Nm .*e-' "$T/report" || { echo "Tm_Nm not compared"; return 1; }
    printf '[estimator]\nenable = 0\n' >"$T/paper.params"
    "$R" --params "$T/paper.params" --in "$T/good.csv" --out "$T/cmp0.csv" --compare >"$T/report0" || return 1
    ! grep -q 'estimator' "$T/report0" || { echo "enable = 0 still marks rows"; return 1; }
    for s in Fx_N Fzf_N Fzr_N ax_mps2 vx_mps; do
        grep -q "^  $s .*[0-9]e[-+]" "$T/report0" || { echo "no number for $s"; cat "$T/report0"; return 1; }
    done
}
ok "--compare: re-based signals against the truth only, all against the reference with enable = 0" compare_rebased

# expect_bad NAME INPUT_FILE WANT: exit 2, stderr has WANT, no est file, no temp file left.
expect_bad() {
    rm -f "$T/bad_out.csv"
    "$R" --in "$2" --out "$T/bad_out.csv" 2>"$T/err"
    rc=$?
    [ "$rc" -eq 2 ] || { echo "exit $rc, want 2"; cat "$T/err"; return 1; }
    grep -qF -- "$3" "$T/err" || { echo "stderr: $(cat "$T/err")"; echo "want: $3"; return 1; }
    [ ! -e "$T/bad_out.csv" ] || { echo "output file left behind"; return 1; }
    ! ls "$T"/bad_out.csv.tmp.* >/dev/null 2>&1 || { echo "temp file left behind"; return 1; }
}

# bad_csv NAME LINE_NUMBER SED_EXPR WANT: damage good.csv with sed and expect the message.
bad_csv() {
    sed "$2" "$T/good.csv" >"$T/bad.csv"
    expect_bad "$1" "$T/bad.csv" "$T/bad.csv:$3"
}
ok "wrong column count"     bad_csv count   '150s/,0.000$//'          '150: row: 4 fields, the header has 5'
ok "non-numeric field"      bad_csv num     '100s/^\([^,]*\),[^,]*/\1,abc/' "100: ia_A: 'abc' is not a number"
ok "missing required column" bad_csv miss   '2s/theta_m_rad/theta/'   '2: theta_m_rad: required column missing'
ok "time not increasing"    bad_csv time    '50s/^[^,]*/0.001/'       '50: t_s:'
ok "sample period off > 1 %" bad_csv period '80,$s/^0\.00/0.10/'      '80: t_s: step'
ok "producer's # ERROR line" bad_csv error  '120a\
# ERROR: disk full'  '121: input: its producer failed'

# The brake-light switch column: 0 or 1 replays, anything else is an error at its line.
awk -F, -v OFS=, 'NR == 2 { print $0, "brake"; next } NR > 2 { print $0, (NR % 7 == 0) } NR == 1' \
    "$T/good.csv" >"$T/brake.csv"
brake_ok() {
    printf '[estimator]\nenable = 0\n' >"$T/est_off.ini"
    "$R" --params "$T/est_off.ini" --in "$T/brake.csv" --out "$T/brake_est.csv" &&
        "$R" --params "$T/est_off.ini" --in "$T/good.csv" --out "$T/good_off.csv" &&
        cmp "$T/brake_est.csv" "$T/good_off.csv"
}
ok "a brake column (0/1) replays; with [estimator] enable = 0 the estimates do not depend on it" brake_ok
bad_brake() {
    sed "$1" "$T/brake.csv" >"$T/badb.csv"
    expect_bad brake "$T/badb.csv" "$T/badb.csv:$2"
}
ok "brake value 2 is an error"   bad_brake '60s/,[01]$/,2/'   '60: brake: 2 is not 0 (released) or 1 (pressed)'
ok "brake value 0.5 is an error" bad_brake '61s/,[01]$/,0.5/' '61: brake: 0.5 is not 0 (released) or 1 (pressed)'
ok "brake value 'on' is an error" bad_brake '62s/,[01]$/,on/' "62: brake: 'on' is not a number"

# A failure on stdout: the output so far, then "# ERROR: ...", exit 2.
stdout_fail() {
    sed '150s/,0.000$//' "$T/good.csv" | "$R" --in - --out - >"$T/so.csv" 2>"$T/err"
    rc=$?
    [ "$rc" -eq 2 ] || { echo "exit $rc"; return 1; }
    tail -n 1 "$T/so.csv" | grep -q '^# ERROR: <stdin>:150: row:' || { tail -n 2 "$T/so.csv"; return 1; }
}
ok "failure on stdout ends with # ERROR and exits 2" stdout_fail

usage_bad() {
    "$R" "$@" >"$T/out2" 2>&1
    [ $? -eq 2 ]
}
ok "--every 0 is an error"           usage_bad --in "$T/good.csv" --out "$T/x.csv" --every 0
ok "unknown option is an error"      usage_bad --frobnicate
ok "missing input file is an error"  usage_bad --in "$T/nonexistent.csv" --out "$T/x.csv"
bad_params() {
    printf '[sensing]\nadc_bits = 40\n' >"$T/bad.params"
    "$R" --params "$T/bad.params" --in "$T/good.csv" --out "$T/x.csv" 2>"$T/err"
    [ $? -eq 2 ] && grep -q "bad.params:2:" "$T/err"
}
ok "bad params: exit 2 with FILE:LINE" bad_params

# Binary cases need a binary recording: scenario writes one from a 0.01 s cycle (200 frames).
if [ -x "$H/scenario" ]; then
    printf 'time_s,speed_mps\n0,0\n0.01,0.1\n' >"$T/cyc.csv"
    "$H/scenario" --cycle "$T/cyc.csv" --out "$T/good.bin" 2>"$T/scen_err"
    bin_ok() { "$R" --in "$T/good.bin" --out "$T/bin.csv" && [ "$(wc -l <"$T/bin.csv")" -gt 100 ]; }
    ok "binary recording replays" bin_ok
    # header: 40 + 56 * (3 count channels + 6 truth channels) = 544 bytes; frames of 18 bytes
    bad_bin() {
        cp "$T/good.bin" "$T/bad.bin"
        case $1 in
        trunc)   head -c $((544 + 18 * 50 + 7)) "$T/good.bin" >"$T/bad.bin" ;;
        magic)   printf 'X' | dd of="$T/bad.bin" bs=1 seek=0 conv=notrunc 2>/dev/null ;;
        version) printf '\011' | dd of="$T/bad.bin" bs=1 seek=8 conv=notrunc 2>/dev/null ;;
        esac
        expect_bad "$1" "$T/bad.bin" "$T/bad.bin: $2"
    }
    ok "truncated binary"  bad_bin trunc   'record 51: truncated frame (7 of 18 bytes)'
    ok "bad magic"         bad_bin magic   'header: magic: not an EV recording'
    ok "bad version"       bad_bin version 'header: version: 9 is not supported'
    bench_ok() { "$R" --in "$T/good.bin" --bench >"$T/bench" && grep -q 'observer_step / reference = .*, PWM task / observer_step = ' "$T/bench"; }
    ok "--bench runs on a binary recording" bench_ok
    ok "--bench refuses CSV" usage_bad --in "$T/good.csv" --bench
else
    skip "binary input cases" "build/host/scenario not built"
fi

finish
