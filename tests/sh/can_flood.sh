# A flood of received frames on the QEMU board's CAN (issue 20 item 6): its SLCAN UART on a TCP
# port, tests/slcan_flood.py writing frames as fast as the UART takes them (foreign identifiers
# standard, extended and remote, and XCP commands, BUILD_CHECKSUM over the working page among
# them) until 200 ms before the end, and run.sh flood checking that it cost nothing: every estimate frame
# of the run there, decoded with continuous counters and byte for byte build/host/replay
# --can-log's, no background overrun, no lost CAN cycle, every block run, and no more starved
# PWM periods than the same image without the flood (board/README.md, "Receive load").
# Skips with one line naming the Debian package without qemu-system-arm, the cross compiler or
# python3 (a failure under REQUIRE_ALL=1).
. tests/sh/lib.sh

need_qemu "can flood"
need have_py "can flood" "socket threading" "python3"

ok "the QEMU image and the host tools build" \
    make -s BUILD="$BUILD" "$Q/qemu_mps2_an386.elf" "$H/replay" "$H/scenario" "$H/target" "$H/decode"

printf 'time_s,speed_mps\n0,0\n1,6\n2,9\n' >"$T/cycle.csv"
"$H/scenario" --cycle "$T/cycle.csv" --out "$T/rec.bin" --three-phase --noise-a 2 >/dev/null 2>&1

ok "the same recording without the flood (the baseline)" \
    env BUILD="$BUILD" QEMU="$QEMU" sh board/qemu_mps2_an386/run.sh replay "$T/rec.bin" "$T/base"
starved=$(sed -n 's/.* starved_run=\([0-9]*\).*/\1/p' "$T/base/stats" 2>/dev/null)

port=$(free_port)
flood() {
    [ -n "$starved" ] || { echo "no baseline"; return 1; }
    env BUILD="$BUILD" QEMU="$QEMU" PORT="$port" FLOOD="$PY tests/slcan_flood.py" STARVED_MAX="$starved" \
        sh board/qemu_mps2_an386/run.sh flood "$T/rec.bin" "$T/flood" || return 1
    # the flood reached the slave: lines taken, XCP commands answered and dropped by the budget
    lines=$(sed -n 's/.* rx_lines=\([0-9]*\).*/\1/p' "$T/flood/stats")
    cmds=$(sed -n 's/.* xcp_cmds=\([0-9]*\).*/\1/p' "$T/flood/stats")
    [ "${lines:-0}" -gt 1000 ] && [ "${cmds:-0}" -gt 100 ] ||
        { echo "the flood did not reach the board: rx_lines=$lines xcp_cmds=$cmds"; return 1; }
}
ok "a flood of received frames over SLCAN costs no estimate frame, no block, no PWM period" flood
sed -n 's/^\(flood: .*\)/  \1/p; s/^qemu_mps2_an386: \(samples=.*\) | .*/  \1/p' "$T/out"
finish
