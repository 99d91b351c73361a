# The QEMU board (board/README.md): the bring-up image (UART, semihosting exit status), the
# replay image against the host replay bit for bit with its telemetry decoded, the instruction
# count against a known sequence, and that each comparator notices a one-byte change. Without
# qemu-system-arm or the cross compiler it skips with one line naming the Debian package
# (a failure under REQUIRE_ALL=1).
. tests/sh/lib.sh

need_qemu target_qemu

IMAGES="$Q/hello.elf $Q/qemu_mps2_an386.elf $H/target $H/decode $H/replay $H/scenario $H/plant"
build() {   # build [make variables]: the images and the host tools the checks use
    # shellcheck disable=SC2086
    make -s BUILD="$BUILD" "$@" $IMAGES
}
# The interrupt's per-frame stack limit is part of the build (-Wstack-usage, board/README.md).
# If it is what fails, the functional checks still run on a build without it, so that one
# over-budget frame does not hide whether the replay is bit-exact.
if ! build >"$T/build" 2>&1; then
    if grep -q 'error: stack usage' "$T/build"; then
        _f=$((_f + 1))
        echo "FAIL interrupt-path frames within the per-frame stack budget (-Wstack-usage)"
        grep 'error: stack usage' "$T/build" | sed 's/^/  | /'
    fi
    ok "the QEMU images and host tools build (per-frame stack limit relaxed)" build ISR_FRAME_MAX=1000000
    if ! build ISR_FRAME_MAX=1000000 >/dev/null 2>&1; then
        echo "  the later checks need the images: not run"
        finish
        exit $?
    fi
else
    ok "the QEMU images and host tools build" true
fi

hello() {
    timeout 30 "$QEMU" -M mps2-an386 -nographic -monitor none -serial stdio \
        -semihosting-config enable=on,target=native,arg=7 -kernel "$Q/hello.elf" \
        >"$T/hello.out" 2>"$T/hello.err"
    rc=$?
    [ "$rc" -eq 7 ] || { echo "exit status $rc, expected the 7 passed as argument"; return 1; }
    grep -qx "hello from qemu_mps2_an386" "$T/hello.out" || { echo "UART: $(cat "$T/hello.out")"; return 1; }
    grep -q "hello: semihosting ok" "$T/hello.err"
}
ok "bring-up: UART0 line, semihosting console, exit status 7" hello

# One second at 20 kHz, three phase currents with noise, speeding up from rest.
printf 'time_s,speed_mps\n0,0\n1,2\n' >"$T/cycle.csv"
"$H/scenario" --cycle "$T/cycle.csv" --out "$T/full.bin" --three-phase --noise-a 2 >/dev/null 2>&1
"$H/target" pack --in "$T/full.bin" --out "$T/all.samples" >/dev/null 2>&1

replay() {
    QEMU_TIMEOUT=300 sh board/qemu_mps2_an386/run.sh replay "$T/full.bin" "$T/r"
}
ok "qemu-replay: image outputs, telemetry frames and CAN frames bit-identical to the host replay" replay

# The image's CAN capture (SLCAN text on UART1) read by python-can's slcan interface and the
# candump log made of it by can.io, both decoded with the DBC by canmatrix: every signal within
# one DBC step of build/host/replay's estimate of the same sample.
if have_py "the QEMU image's CAN capture decoded by python-can + canmatrix" "can canmatrix" "python3-can python3-canmatrix"; then
    for cap in can.slcan can.log; do
        ok "python-can reads the image's $cap, canmatrix decodes it: within one DBC step of the host replay" \
            "$PY" tests/can_check.py compare firmware/comm/ev_observer.dbc "$T/r/$cap" "$T/r/replay.csv" 20000 100
        [ -f "$T/out" ] && sed -n "s/^  \(id_A .*\)/  can steps (QEMU $cap): \1/p" "$T/out"
    done
fi

slcan_damage() {
    [ -f "$T/r/can.slcan" ] || return 1
    # The 9th frame (EVO_Speed of cycle 1), byte 5 of its text: one data nibble.
    tr '\r' '\n' <"$T/r/can.slcan" | awk 'NR == 9 { $0 = substr($0, 1, 8) (substr($0, 9, 1) == "0" ? "1" : "0") substr($0, 10) } { printf "%s\r", $0 }' >"$T/bad.slcan"
    "$H/decode" --in "$T/bad.slcan" --out "$T/bad.csv" --strict 2>"$T/dec" && { echo "--strict passed a damaged frame"; return 1; }
    grep -q "bad.slcan:9: crc: EVO_Speed (0x3A1)" "$T/dec" || { cat "$T/dec"; return 1; }
}
ok "decode: a damaged SLCAN frame is named by line and fails --strict" slcan_damage

# The brake-light switch through the samples file to the image's hal_brake_read(): 4000
# samples, pressed in 1600 of them (k mod 5 >= 3); the replay stays bit-identical.
awk 'BEGIN {
    print "t_s,ia_A,ib_A,theta_m_rad,brake"
    for (k = 0; k < 4000; k++) {
        t = k / 20000; e = 40 * t
        printf "%.9f,%.6f,%.6f,%.9f,%d\n", t, -50 * sin(e), -50 * sin(e - 2.0943951), 10 * t, (k % 5 >= 3)
    }
}' >"$T/brake.csv"
brake_replay() {
    QEMU_TIMEOUT=120 sh board/qemu_mps2_an386/run.sh replay "$T/brake.csv" "$T/rb" >"$T/rb.log" 2>&1 ||
        { tail -n 5 "$T/rb.log"; return 1; }
    [ "$(od -An -tu2 -j $((24 * 3 + 22)) -N2 "$T/rb/samples" | tr -d ' ')" = 1 ] ||
        { echo "record 4's brake word is not 1"; return 1; }
    grep -q ' brake_pressed=1600 ' "$T/rb/stats" || { cat "$T/rb/stats"; echo "want brake_pressed=1600"; return 1; }
}
ok "brake switch: packed as the 12th word, read by the image's HAL (1600 of 4000 pressed)" brake_replay

# The voltages and the winding temperature through the samples file to the image's
# hal_voltages_read(): what it gave, summed, against the sum of the recording's counts (awk's).
awk 'BEGIN {
    print "t_s,ia_A,ib_A,theta_m_rad,va_cnt,vb_cnt,vc_cnt,vdc_cnt,winding_C"
    for (k = 0; k < 4000; k++) {
        t = k / 20000; e = 40 * t; va = (k * 7) % 4251; vb = (k * 11) % 4251; vc = (k * 13) % 4251
        vdc = 2000 + k % 100; w = -40 + (k % 200) / 16
        printf "%.9f,%.6f,%.6f,%.9f,%d,%d,%d,%d,%.4f\n", t, -50 * sin(e), -50 * sin(e - 2.0943951), 10 * t, va, vb, vc, vdc, w
        sum += va + vb + vc + vdc + w * 16
    }
    printf "%.0f\n", sum % 4294967296 >"/dev/stderr"
}' >"$T/volts.csv" 2>"$T/volts.sum"
volts_replay() {
    QEMU_TIMEOUT=120 sh board/qemu_mps2_an386/run.sh replay "$T/volts.csv" "$T/rv" >"$T/rv.log" 2>&1 ||
        { tail -n 5 "$T/rv.log"; return 1; }
    grep -q " volts_sum=$(cat "$T/volts.sum") " "$T/rv/stats" ||
        { cat "$T/rv/stats"; echo "want volts_sum=$(cat "$T/volts.sum")"; return 1; }
}
ok "voltages: packed in the samples file, read by the image's hal_voltages_read (their sum)" volts_replay

# The switch stuck pressed from 2 s of a launch at 1.27 m/s^2 (build/host/plant --brake-stuck):
# the image bit for bit as the host, and OBS_ST_FAULT_BRAKE_SWITCH (bit 29, the top hex digit's
# 2) first after switch_pressed_s (2 s) of the acceleration pressed: at 4.0 s plus the two blocks
# of the results' latency, never before 2 s, and standing from then on.
printf 'time_s,speed_mps\n0,0\n0.5,0\n6,7\n' >"$T/launch.csv"
stuck_replay() {
    "$H/plant" --cycle "$T/launch.csv" --duration 5 --brake-stuck 1@2 --out "$T/stuck.bin" 2>"$T/stuck.log" ||
        { tail -n 3 "$T/stuck.log"; return 1; }
    QEMU_TIMEOUT=300 sh board/qemu_mps2_an386/run.sh replay "$T/stuck.bin" "$T/rs" >"$T/rs.log" 2>&1 ||
        { tail -n 5 "$T/rs.log"; return 1; }
    awk -F, 'function hx(d) { return index("0123456789abcdef", tolower(d)) - 1 }
        NR == 1 { for (i = 1; i <= NF; i++) if ($i == "flags") c = i; next }
        { on = int(hx(substr($c, 3, 1)) / 2) % 2 }
        on && first == "" { first = $1 }
        !on && first != "" { back++ }
        END { if (first == "" || first < 4.0 || first > 4.1 || back > 0) { print "bit 29 first at " first ", cleared on " back + 0 " rows after"; exit 1 }
              print "  stuck pressed: FAULT_BRAKE_SWITCH from " first " s (QEMU image)" }' "$T/rs/target.csv"
}
ok "brake switch stuck pressed at 2 s: QEMU bit-identical, FAULT_BRAKE_SWITCH from 4.0-4.1 s on" stuck_replay

# The comparators must see a change: one byte of record 101's vx, one byte inside a frame.
flip() {   # flip FILE OFFSET: change one byte
    b=$(od -An -tu1 -j "$2" -N1 "$1" | tr -d ' ')
    printf "\\$(printf %03o $(((b + 1) % 256)))" | dd of="$1" bs=1 seek="$2" conv=notrunc 2>/dev/null
}
compare_sees_change() {
    [ -f "$T/r/target.out" ] || return 1
    cp "$T/r/target.out" "$T/bad.out"
    flip "$T/bad.out" $((100 * 72 + 44))
    "$H/target" compare "$T/r/host.out" "$T/bad.out" >"$T/cmp" && { echo "compare passed a changed file"; return 1; }
    grep -q "record 101 (sample 100), field vx_q31" "$T/cmp" || { cat "$T/cmp"; return 1; }
}
ok "target compare names the first differing record and field" compare_sees_change

decode_sees_damage() {
    [ -f "$T/r/uart.bin" ] && [ -f "$T/r/telemetry.csv" ] || return 1
    cp "$T/r/uart.bin" "$T/bad.uart"
    flip "$T/bad.uart" $((2 * 86 + 20))
    "$H/decode" --in "$T/bad.uart" --out "$T/bad.csv" --strict 2>"$T/dec" && { echo "--strict passed a damaged frame"; return 1; }
    grep -q "bad CRC" "$T/dec" || { cat "$T/dec"; return 1; }
    # Without --strict it resynchronises: every frame but the damaged one, and says so.
    "$H/decode" --in "$T/bad.uart" --out "$T/bad.csv" 2>"$T/dec" || return 1
    good=$(($(wc -l <"$T/r/telemetry.csv") - 2))
    grep -q "^decode: $good frames, 1 lost, 1 damaged" "$T/dec" || { cat "$T/dec"; echo "expected $good frames"; return 1; }
}
ok "decode: a damaged frame fails --strict, otherwise it is dropped and counted" decode_sees_damage

bench() {
    QEMU_TIMEOUT=300 sh board/qemu_mps2_an386/run.sh bench "$T/full.bin" "$T/b" >"$T/bench" || return 1
    cat "$T/bench"
    s=$T/b/stats.step
    pair=$(sed -n 's/.* pair=\([0-9]*\).*/\1/p' "$s")
    nops=$(sed -n 's/.* nops64=\([0-9]*\).*/\1/p' "$s")
    [ "$nops" -eq $((pair + 64)) ] || { echo "64 NOPs counted as $nops - $pair"; return 1; }
    sed -n 's/.*step_insns min=\([0-9]*\) median=\([0-9]*\) max=\([0-9]*\).*/\1 \2 \3/p' "$s" |
        awk '{ exit !($1 > 0 && $1 <= $2 && $2 <= $3) }'
}
ok "bench: 64 NOPs count as 64 instructions; step min <= median <= max" bench
# Per-call counts by the m4count plugin (run.sh count, the image in sync mode) against the
# image's own timer count of the same recording: observer_step's largest call, plus the 7
# instructions of the call itself, is the timer's largest step.
count() {
    QEMU_TIMEOUT=300 sh board/qemu_mps2_an386/run.sh count "$T/full.bin" "$T/c" >"$T/count" || { cat "$T/count"; return 1; }
    if grep -q '^count: skipped' "$T/count"; then cat "$T/count"; return 0; fi
    cat "$T/c/counts"
    [ "$(awk '$1 == "observer_step" || $1 == "pwm_task_run" || $1 == "bg_task_run"' "$T/c/counts" | wc -l)" -eq 3 ] || return 1
    awk '{ if (!($3 > 0 && $3 <= $4 && $4 <= $5)) exit 1 }' "$T/c/counts" || return 1
    hi=$(sed -n 's/.*step_insns min=[0-9]* median=[0-9]* max=\([0-9]*\).*/\1/p' "$T/b/stats.step")
    pair=$(sed -n 's/.* pair=\([0-9]*\).*/\1/p' "$T/b/stats.step")
    pmax=$(awk '$1 == "observer_step" { print $5 }' "$T/c/counts")
    [ "$((pmax + 7))" -eq "$((hi - pair))" ] || { echo "plugin max $pmax + 7 vs timer max $hi - $pair"; return 1; }
}
ok "count: per-call counts (plugin) min <= median <= max; observer_step max + 7 = the timer's max" count

# The bench numbers, indented so that tests/run.sh shows them.
[ -f "$T/bench" ] && sed -n 's/^  observer_step: /  qemu observer_step: /p' "$T/bench"
finish
