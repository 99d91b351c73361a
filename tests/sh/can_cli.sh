# The CAN output on the host (board/README.md, "CAN"): the checked-in DBC is what calib --dbc
# writes; build/host/replay --can-log and build/host/decode agree with each other and with the
# replay's own estimates; damage, lost frames and bad lines are reported as FILE:LINE: why;
# then the field's tools: can-utils reads the log, python-can and canmatrix decode it with the
# DBC (each skips with one line naming its Debian package when missing).
. tests/sh/lib.sh

DBC=firmware/comm/ev_observer.dbc

dbc_in_sync() {
    "$H/calib" --dbc "$T/gen.dbc" >/dev/null || return 1
    cmp "$T/gen.dbc" "$DBC" || { echo "$DBC is not what build/host/calib --dbc writes: run it"; diff "$T/gen.dbc" "$DBC" | head; return 1; }
}
ok "firmware/comm/ev_observer.dbc is build/host/calib --dbc's output" dbc_in_sync

base_id_follows_params() {
    printf '[can]\nbase_id = 256\nrate_hz = 50\n' >"$T/b.ini"
    "$H/calib" --params "$T/b.ini" --dbc "$T/b.dbc" >/dev/null || return 1
    grep -q '^BO_ 256 EVO_Motor: 8 EVO$' "$T/b.dbc" && grep -q '^BO_ 261 EVO_Status: 8 EVO$' "$T/b.dbc" &&
        grep -q '^BA_ "GenMsgCycleTime" BO_ 256 20;$' "$T/b.dbc"
}
ok "calib --dbc: identifiers from can.base_id, cycle time from can.rate_hz" base_id_follows_params

refuses_rate() {
    printf '[sensing]\npwm_hz = 1000\n[can]\nrate_hz = 600\n' >"$T/r.ini"
    "$H/calib" --params "$T/r.ini" >/dev/null 2>"$T/err" && { echo "accepted 600 Hz"; return 1; }
    [ $? -eq 2 ] && grep -q "r.ini:4: rate_hz: " "$T/err" || { cat "$T/err"; return 1; }
}
ok "calib refuses a CAN rate above its range (FILE:LINE: key: why, exit 2)" refuses_rate

# The bus's scaling is fixed: params whose full scales go beyond it are warned of, by signal
# (24 poles and a 16-bit ADC: kT 18, 3x the default's, Tm's full scale 18 (1.1 x 71 + 120) = 3565.8
# -> 3600 N m against 32767 x 0.1).
warns_saturation() {
    "$H/calib" 2>"$T/err" >/dev/null && [ ! -s "$T/err" ] || { echo "defaults:"; cat "$T/err"; return 1; }
    printf '[sensing]\nadc_bits = 16\n[motor]\npoles = 24\n' >"$T/p24.ini"
    "$H/calib" --params "$T/p24.ini" 2>"$T/err" >/dev/null || return 1
    grep -q "p24.ini: warning: CAN: Tm_Nm (full scale 3600 N m) saturates at 3276.7 N m;" "$T/err" || { cat "$T/err"; return 1; }
}
ok "calib warns of full scales beyond the CAN ranges (none at the defaults)" warns_saturation

# Two seconds from rest, 20 kHz, every sample in the CSV.
printf 'time_s,speed_mps\n0,0\n2,5\n' >"$T/cycle.csv"
"$H/scenario" --cycle "$T/cycle.csv" --out "$T/rec.bin" >/dev/null 2>&1
"$H/replay" --in "$T/rec.bin" --out "$T/replay.csv" --can-log "$T/can.log" >/dev/null 2>&1

replay_log() {
    [ "$(wc -l <"$T/can.log")" -eq $((201 * 7)) ] || { echo "$(wc -l <"$T/can.log") frames, want 201 cycles x 7"; return 1; }
    # Cycle n is sample 200 n: 10 ms apart, from 0.
    sed -n '8p;1407p' "$T/can.log" | cut -d'#' -f1 >"$T/times"
    printf '(0000000000.010000) can0 3A0\n(0000000002.000000) can0 3A6\n' | cmp - "$T/times"
}
ok "replay --can-log: 201 cycles of 7 frames in 2 s at 100 Hz, time stamp = the sample's time" replay_log

# decode's CSV against the replay's rows of the same samples: within one DBC step (half a step
# plus nothing, with rounding), the status word equal.
decode_matches_replay() {
    "$H/decode" --in "$T/can.log" --out "$T/can.csv" --strict --can-log "$T/again.log" 2>"$T/err" || { cat "$T/err"; return 1; }
    cmp "$T/again.log" "$T/can.log" || return 1
    # the DBC's steps of id_A .. vx_mps (can_msg.h: the axle loads 10 N since the loads of a
    # 40 t truck, 210 kN, came in)
    awk -F, -v steps="0.05 0.05 0.1 0.05 0.01 0.02 0.5 0.5 1 10 10 0.001 0.01" '
        BEGIN { n = split(steps, st, " ") }
        NR == FNR { if (FNR > 1) row[FNR - 2] = $0; next }
        FNR == 1 { next }
        {
            k = int($1 * 20000 + 0.5); split(row[k], r, ",")
            for (i = 2; i <= n + 1; i++) {
                e = ($i - r[i]) / st[i - 1]; if (e < 0) e = -e
                if (e > worst[i]) worst[i] = e
                if (e > 1) { print "row " FNR ": column " i " is " e " steps from the replay"; bad = 1 }
            }
            if ($(n + 2) != r[n + 2]) { print "row " FNR ": flags " $(n + 2) " vs " r[n + 2]; bad = 1 }
            rows++
        }
        END { if (rows != 201) { print rows " rows"; bad = 1 }
              m = 0; for (i in worst) if (worst[i] > m) m = worst[i]
              printf "largest error %.3f DBC steps\n", m; exit bad }' "$T/replay.csv" "$T/can.csv"
}
ok "decode of the log: 201 rows, each signal within one DBC step of the replay, flags equal" decode_matches_replay

# Damage: one data byte changed (CRC), one frame dropped (incomplete cycle), a cycle dropped
# (counter jump), a line that is no frame.
flip_data() {   # change data byte 3 of line $1 (after "IDD#": 2 hex digits a byte)
    awk -v l="$1" 'NR == l { d = substr($3, 11, 2); x = (d == "00") ? "01" : "00"; $3 = substr($3, 1, 10) x substr($3, 13) } { print }' "$T/can.log"
}
decode_reports() {
    flip_data 23 >"$T/bad.log"
    "$H/decode" --in "$T/bad.log" --out "$T/x.csv" --strict 2>"$T/err" && { echo "--strict passed a bad CRC"; return 1; }
    grep -q "bad.log:23: crc: EVO_Speed (0x3A1)" "$T/err" || { cat "$T/err"; return 1; }
    "$H/decode" --in "$T/bad.log" --out "$T/x.csv" 2>"$T/err" || { cat "$T/err"; return 1; }
    # The damaged frame's cycle is incomplete, so the next whole one shows a cycle lost.
    grep -q "200 cycles (candump), 1407 frames, 1 cycles lost, 1 bad CRC or counter, 1 incomplete" "$T/err" || { cat "$T/err"; return 1; }
    sed '36,42d' "$T/can.log" >"$T/gap.log"   # cycle 5 gone
    "$H/decode" --in "$T/gap.log" --out "$T/x.csv" 2>"$T/err" || { cat "$T/err"; return 1; }
    grep -q "gap.log:42: counter: 6 after 4: 1 cycles lost" "$T/err" || { cat "$T/err"; return 1; }
    sed '40d' "$T/can.log" >"$T/cut.log"
    "$H/decode" --in "$T/cut.log" --out "$T/x.csv" --strict 2>"$T/err" && return 1
    grep -q "cut.log:42: cycle: a new cycle starts before the last one was whole" "$T/err" || { cat "$T/err"; return 1; }
    { head -3 "$T/can.log"; echo "(0.5) can0 3A0#00"; } >"$T/syntax.log"
    "$H/decode" --in "$T/syntax.log" --out "$T/x.csv" 2>"$T/err"
    [ $? -eq 2 ] && grep -q "syntax.log:4: candump: the time stamp wants 6 digits" "$T/err" || { cat "$T/err"; return 1; }
}
ok "decode: bad CRC, lost cycle, incomplete cycle, bad line: FILE:LINE: why (exit 2 where fatal)" decode_reports

# SLCAN text made from the log (ms stamps as the QEMU board sends them): decode puts it back on
# the transmit grid, so its candump log is the original; read with another rate, it says so.
slcan_roundtrip() {
    awk '{ split($3, a, "#"); ms = substr($1, 2, 10) * 1000 + int(substr($1, 13, 3)); printf "t%s8%s%04X\r", a[1], a[2], ms % 60000 }' "$T/can.log" >"$T/can.slcan"
    "$H/decode" --in "$T/can.slcan" --out "$T/s.csv" --can-log "$T/s.log" --strict 2>"$T/err" || { cat "$T/err"; return 1; }
    cmp "$T/s.log" "$T/can.log" && cmp "$T/s.csv" "$T/can.csv" || return 1
    printf '[can]\nrate_hz = 40\n' >"$T/r40.ini"
    "$H/decode" --params "$T/r40.ini" --in "$T/can.slcan" --out "$T/s.csv" --strict 2>"$T/err" && return 1
    grep -q "can.slcan:14: time: cycle at 0.000000 s, not after the one before" "$T/err" || { cat "$T/err"; return 1; }
}
ok "decode of SLCAN text: the same log and CSV as the candump log; a wrong rate is reported" slcan_roundtrip

# A board's capture with a master on the bus: the adapter's CR acknowledgements (the first byte
# among them) and XCP answers stamped "now", a ms or so after the cycle whose frames follow them:
# the same cycles, no wrap of the ms stamp taken from a frame that is merely earlier.
slcan_with_master() {
    awk 'NR % 6 == 1 { ms = substr($1, 2, 10) * 1000 + int(substr($1, 13, 3)); printf "\r\rt7F11FF%04X\r", (ms + 2) % 60000 }
         { split($3, a, "#"); ms = substr($1, 2, 10) * 1000 + int(substr($1, 13, 3)); printf "t%s8%s%04X\r", a[1], a[2], ms % 60000 }' \
        "$T/can.log" >"$T/master.slcan"
    "$H/decode" --in "$T/master.slcan" --out "$T/m.csv" --can-log "$T/m.log" --strict 2>"$T/err" || { cat "$T/err"; return 1; }
    cmp "$T/m.log" "$T/can.log" && grep -q "frames of other identifiers" "$T/err"
}
ok "decode of SLCAN text with a master's traffic: acknowledgements first, earlier-stamped frames" slcan_with_master

# can-utils reads the log as a candump log.
if have "can-utils log2asc reads replay --can-log" log2asc can-utils; then
    asc() {
        log2asc -I "$T/can.log" can0 >"$T/can.asc" || return 1
        n=$(grep -c ' Rx ' "$T/can.asc")
        [ "$n" -eq 1407 ] || { echo "log2asc: $n frames"; return 1; }
        # (log2asc takes the first time stamp with a non-zero second as its start.)
        grep -q "^ *[0-9.]* 1  3A0 *Rx   d 8 $(head -1 "$T/can.log" | sed 's/.*#//; s/../& /g; s/ $//')\$" "$T/can.asc"
    }
    ok "can-utils log2asc reads replay --can-log: 1407 frames, the first one's bytes" asc
fi

if have_py "python-can + canmatrix on the DBC and the log" "can canmatrix" "python3-can python3-canmatrix"; then
    "$H/calib" --signals >"$T/signals.md"
    ok "canmatrix: the DBC parses, nodes, every estimate with its range, not-available value, start value; XCP ids" \
        "$PY" tests/can_check.py dbc "$DBC" "$T/signals.md" 0x7F0 0x7F1
    dbc_damage_caught() {
        grep -v '^VAL_ [0-9]* mass_kg ' "$DBC" >"$T/d.dbc"
        "$PY" tests/can_check.py dbc "$T/d.dbc" "$T/signals.md" 0x7F0 0x7F1 >"$T/py" && return 1
        grep -q 'mass_kg: value table' "$T/py" || { cat "$T/py"; return 1; }
        sed 's/^BU_: EVO VCU$/BU_: EVO/; s/ VCU$/ Vector__XXX/' "$DBC" >"$T/d.dbc"
        "$PY" tests/can_check.py dbc "$T/d.dbc" "$T/signals.md" 0x7F0 0x7F1 >"$T/py" && return 1
        grep -q 'nodes' "$T/py" || { cat "$T/py"; return 1; }
        "$PY" tests/can_check.py dbc "$DBC" "$T/signals.md" 0x3A2 0x7F1 >"$T/py" && return 1
        grep -q "XCP identifier 0x3A2 is a message's" "$T/py" || { cat "$T/py"; return 1; }
    }
    ok "python check: a DBC without the mass's value table, without VCU, an XCP id in range are caught" dbc_damage_caught
    ok "python-can reads replay --can-log, canmatrix decodes it: within one DBC step of the replay" \
        "$PY" tests/can_check.py compare "$DBC" "$T/can.log" "$T/replay.csv" 20000 100
    [ -f "$T/out" ] && sed -n 's/^  \(id_A .*\)/  can steps (host log): \1/p' "$T/out"
    # The comparison can fail: a DBC whose Fx_N step is 2 N decodes every Fx twice too large.
    wrong_dbc() {
        sed 's/^ SG_ Fx_N : 48|16@1- (1,0)/ SG_ Fx_N : 48|16@1- (2,0)/' "$DBC" >"$T/wrong.dbc"
        ! cmp -s "$T/wrong.dbc" "$DBC" || return 1
        "$PY" tests/can_check.py compare "$T/wrong.dbc" "$T/can.log" "$T/replay.csv" 20000 100 >"$T/py" && return 1
        grep -q "more than one DBC step" "$T/py" || { cat "$T/py"; return 1; }
    }
    ok "python check: a DBC with a wrong Fx_N factor is caught" wrong_dbc
    # The mass on a launch with [estimator] converged_s = 0.2: "not available" in every cycle
    # before the replay's flags have EST_CONVERGED, the estimate within one step after.
    mass_converges() {
        printf '[estimator]\nconverged_s = 0.2\n' >"$T/conv.ini"
        printf 'time_s,speed_mps\n0,0\n1,0\n4,12\n6,20\n' >"$T/launch.csv"
        "$H/scenario" --params "$T/conv.ini" --cycle "$T/launch.csv" --out "$T/l.bin" >/dev/null 2>&1 &&
            "$H/replay" --params "$T/conv.ini" --in "$T/l.bin" --out "$T/l.csv" --can-log "$T/l.log" \
                >/dev/null 2>&1 || return 1
        "$PY" tests/can_check.py compare "$DBC" "$T/l.log" "$T/l.csv" 20000 100 >"$T/py" || { cat "$T/py"; return 1; }
        grep -q ' mass_kg 0\.' "$T/py" && grep -q '^  [1-9][0-9]* signals "not available"' "$T/py" ||
            { cat "$T/py"; return 1; }
    }
    ok "the mass: not available on CAN before EST_CONVERGED, within one step of the replay after" mass_converges
    # The check can fail: the same frames against a replay whose flags say converged from the
    # start (the frames' "not available" is then wrong).
    mass_na_caught() {
        "$PY" -c 'import csv, sys
r = list(csv.reader(open(sys.argv[1])))
i = r[0].index("flags")
for row in r[1:]:
    row[i] = "0x%08x" % (int(row[i], 16) | 0x2000)
csv.writer(open(sys.argv[2], "w"), lineterminator="\n").writerows(r)' "$T/l.csv" "$T/lc.csv" || return 1
        "$PY" tests/can_check.py compare "$DBC" "$T/l.log" "$T/lc.csv" 20000 100 >"$T/py" && return 1
        grep -q "frame 4: mass_kg not available, replay flags 0x00002004" "$T/py" || { cat "$T/py"; return 1; }
    }
    ok "python check: a mass \"not available\" after EST_CONVERGED is caught" mass_na_caught
fi
finish
