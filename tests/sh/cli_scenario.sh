#!/bin/sh
# build/host/scenario from the command line: bad input and bad options exit 2 with a message
# that names the file and line (or the option), leave no output file, and the good paths
# (--builtin, an EPA cycle, CSV physical / raw, binary) produce complete recordings.
. tests/sh/lib.sh
S=$H/scenario

# fails2 MESSAGE-REGEX ARGS...: exit status 2, stderr matches, and no $T/out.* left behind
fails2() {
    want=$1; shift
    rm -f "$T"/out.*
    "$S" "$@" 2>"$T/err" >/dev/null
    rc=$?
    if [ "$rc" -ne 2 ]; then echo "exit $rc, want 2"; cat "$T/err"; return 1; fi
    if ! grep -Eq -e "$want" "$T/err"; then echo "message does not match '$want':"; cat "$T/err"; return 1; fi
    if ls "$T"/out.* >/dev/null 2>&1; then echo "left an output file:"; ls "$T"; return 1; fi
}

if [ ! -x "$S" ]; then
    skip "cli_scenario" "$S not built (make)"
    finish
    exit
fi

# a 1 kHz params file keeps the files small (the sampling rate is the only change)
printf '[sensing]\npwm_hz = 1000\n' >"$T/p1k.ini"

# --- bad cycle files ---------------------------------------------------------------------------
printf 'time_s,speed_mps\n0,0\n1,fast\n' >"$T/bad.csv"
ok "bad cycle: FILE:LINE: field" fails2 "bad\.csv:3: speed_mps: not a number" --cycle "$T/bad.csv" --out "$T/out.csv"
printf 'time_s,speed_mps\n0,0\n1,1\n1,2\n' >"$T/back.csv"
ok "time not increasing" fails2 "back\.csv:4: time_s: time not increasing" --cycle "$T/back.csv" --out "$T/out.csv"
printf 'time_s,speed_mps\n0,0\n1,-1\n' >"$T/neg.csv"
ok "negative speed" fails2 "neg\.csv:3: speed_mps: negative" --cycle "$T/neg.csv" --out "$T/out.bin"
: >"$T/empty.txt"
ok "empty cycle file" fails2 "empty\.txt:0: .*empty" --cycle "$T/empty.txt" --out "$T/out.csv"
ok "missing cycle file" fails2 "nosuch\.csv:0: cannot open" --cycle "$T/nosuch.csv" --out "$T/out.csv"
printf '[motor]\nld_h = 0.2e-3\nlq_h = 0.1e-3\n' >"$T/inv.ini"
ok "--mtpa with Lq < Ld names the params line" fails2 "inv\.ini:3: motor\.lq_h: " --params "$T/inv.ini" --builtin --mtpa --out "$T/out.csv"
printf '[sensing]\npwm_hz = fast\n' >"$T/badp.ini"
ok "bad params file" fails2 "badp\.ini:2: " --params "$T/badp.ini" --builtin --out "$T/out.csv"

# --- bad options -------------------------------------------------------------------------------
ok "unknown option" fails2 "unknown option '--fast'" --builtin --out "$T/out.csv" --fast
ok "--noise-a not a number" fails2 "--noise-a: 'abc'" --builtin --out "$T/out.csv" --noise-a abc
ok "--noise-a negative" fails2 "--noise-a: '-1'" --builtin --out "$T/out.csv" --noise-a -1
ok "--seed not a whole number" fails2 "--seed: '1.5'" --builtin --out "$T/out.csv" --seed 1.5
ok "--seed negative" fails2 "--seed: '-3'" --builtin --out "$T/out.csv" --seed -3
ok "value missing" fails2 "--out needs a value" --builtin --out
ok "flag with a value" fails2 "--mtpa takes no value" --builtin --out "$T/out.csv" --mtpa=1
ok "both --cycle and --builtin" fails2 "exactly one of" --builtin --cycle "$T/bad.csv" --out "$T/out.csv"
ok "neither --cycle nor --builtin" fails2 "exactly one of" --out "$T/out.csv"
ok "no --out" fails2 "--out REC is required" --builtin
ok "output name" fails2 "out\.txt: recording name must end in \.csv or \.bin" --builtin --out "$T/out.txt"
ok "--help exits 0" "$S" --help

# --- good runs ---------------------------------------------------------------------------------
# rows: one per 1 ms from the first to the last time, times on the 1 ms grid, at rest at the end
check_csv() {   # FILE HEADER
    [ -f "$1" ] || { echo "no $1"; return 1; }
    [ "$(sed -n 2p "$1")" = "$2" ] || { echo "header: $(sed -n 2p "$1")"; return 1; }
    awk -F, 'NR == 2 { for (i = 1; i <= NF; i++) if ($i == "vx_mps") vc = i }
             NR > 2 { n++; if (n == 1) t0 = $1; t = $1; v = $vc }
             END { if (n < 2 || t0 != 0 || (t - t0) * 1000 + 1 - n > 1e-6 || n - 1 - (t - t0) * 1000 > 1e-6 || v != 0) {
                       printf "rows %d t0 %s t %s last vx %s\n", n, t0, t, v; exit 1 } }' "$1"
}
ok "--builtin, physical CSV" "$S" --params "$T/p1k.ini" --builtin --out "$T/phys.csv"
ok "  header, rows, times" check_csv "$T/phys.csv" "t_s,ia_A,ib_A,theta_m_rad,vx_mps,ax_mps2,id_A,iq_A,Tm_Nm,wm_radps"
ok "--builtin --raw --three-phase" "$S" --params "$T/p1k.ini" --builtin --raw --three-phase --out "$T/raw.csv"
ok "  header, rows, times" check_csv "$T/raw.csv" "t_s,ia_cnt,ib_cnt,ic_cnt,theta_cnt,vx_mps,ax_mps2,id_A,iq_A,Tm_Nm,wm_radps"

# The physical columns, quantised as docs/observer.md says (i = (cnt - 2^11) * 1000 / 2^11,
# round to nearest; theta = 2 pi cnt / 2^12, floor), are exactly the counts of --raw.
same_counts() {
    awk -F, 'NR == FNR { if (FNR > 2) { ia[FNR] = $2; ib[FNR] = $3; th[FNR] = $5 } next }
             FNR > 2 {
                 n++
                 a = int($2 * 2048 / 1000 + 2048 + 0.5); if (a < 0) a = 0; if (a > 4095) a = 4095
                 b = int($3 * 2048 / 1000 + 2048 + 0.5); if (b < 0) b = 0; if (b > 4095) b = 4095
                 c = int($4 * 4096 / 6.283185307179586) % 4096
                 if (a != ia[FNR] || b != ib[FNR] || c != th[FNR]) { bad++; if (bad < 4) print "row " FNR ": " $0 }
             }
             END { printf "%d rows, %d differ\n", n, bad; exit (bad > 0 || n == 0) }' "$T/raw.csv" "$T/phys.csv"
}
ok "physical CSV quantises to the --raw counts" same_counts

ok "EPA cycle, MTPA, noise, binary" "$S" --params "$T/p1k.ini" --cycle "$SHARED/cycles/us06col.txt" --mtpa --noise-a 2 --seed 7 --out "$T/us06.bin"
ok "  binary magic" sh -c "head -c 5 '$T/us06.bin' | grep -q EVREC"
ok "same seed, same file" sh -c "'$S' --params '$T/p1k.ini' --cycle '$SHARED/cycles/us06col.txt' --mtpa --noise-a 2 --seed 7 --out '$T/us06b.bin' && cmp '$T/us06.bin' '$T/us06b.bin'"

# beyond the envelope: a warning with the time, once, and still a complete file
printf '[sensing]\npwm_hz = 1000\ncurrent_full_scale_a = 150\nmax_speed_radps = 400\n' >"$T/small.ini"
warns_once() {
    "$S" --params "$T/small.ini" --builtin --out "$T/small.csv" 2>"$T/warn" || return 1
    cat "$T/warn"
    [ "$(grep -c 'warning: t = [0-9.]* s: the cycle asks for a phase current' "$T/warn")" = 1 ] &&
    [ "$(grep -c 'warning: t = [0-9.]* s: rotor speed' "$T/warn")" = 1 ] && [ -f "$T/small.csv" ]
}
ok "envelope warnings, once each" warns_once

finish
