# replay --can-rx: the XCP slave of the boards (firmware/comm/xcp_port.c) on the host, fed a
# candump log of a master's commands during a replay (docs/xcp.md, "On the host"). The script
# (tests/xcp_rx.py, the commands' bytes built by hand from the standard) downloads the one field
# in which a changed params file's image differs (the magnet flux: the torque's factor) and its
# CRC, and later selects page 0 (flash) again. References: the replay with the changed params
# from the start (the torques, which keep no state, equal from the block the rule of docs/xcp.md
# predicts), the plain replay (before it and after page 0), and replay --calib-swap at those
# blocks (every column, every sample, and every estimate frame).
. tests/sh/lib.sh
need have_py "xcp on the host" "" "python3"

ok "replay, calib, scenario and decode build" make -s BUILD="$BUILD" "$H/replay" "$H/calib" "$H/scenario" "$H/decode"

printf 'time_s,speed_mps\n0,0\n1,6\n2,9\n3,4\n4,8\n' >"$T/cycle.csv"
"$H/scenario" --cycle "$T/cycle.csv" --out "$T/rec.bin" --three-phase --noise-a 2 >/dev/null 2>&1
printf '[motor]\nflux_wb = 0.07\n' >"$T/flux.params"
"$H/calib" --out-bin "$T/base.bin" >/dev/null
"$H/calib" --params "$T/flux.params" --out-bin "$T/new.bin" >/dev/null
"$H/replay" --in "$T/rec.bin" --out "$T/base.csv" --can-log "$T/base.log"
"$H/replay" --params "$T/flux.params" --in "$T/rec.bin" --out "$T/new.csv"

# the download's last DOWNLOAD at 1.00095 s (sample 20019, the last of block 1000, closed by
# then: first block 1002), page 0 at 2.4999 s (sample 49998, block 2499: first block 2500); a
# frame given to the slave one sample early moves the first, one sample late the second
T_DL=1.00095 T_PAGE=2.4999
one_run() {   # one_run NAME NM_FILE|- [replay options...]
    rn=$1 nm=$2
    shift 2
    b=$("$PY" tests/xcp_rx.py script "$T/$rn.rx" "$nm" "$T/base.bin" "$T/new.bin" $T_DL $T_PAGE) || return 1
    set -- "$@" --in "$T/rec.bin" --out "$T/$rn.csv" --can-log "$T/$rn.log" --can-rx "$T/$rn.rx"
    "$H/replay" "$@" 2>"$T/$rn.err" || { cat "$T/$rn.err"; return 1; }
    # shellcheck disable=SC2086
    set -- $b
    told=$(sed -n 's/^replay: calibration crc32=[0-9]* from block \([0-9]*\)$/\1/p' "$T/$rn.err" | tr '\n' ' ')
    [ "$told" = "$1 $2 " ] || { echo "the replay swapped at blocks '$told', the rule predicts $1 and $2"; return 1; }
    "$PY" tests/xcp_rx.py check "$T/$rn.csv" "$T/base.csv" "$T/new.csv" "$1" "$2" "$T/$rn.log" \
        "$(grep -c ' 7F0#' "$T/$rn.rx")" || return 1
    "$H/replay" --in "$T/rec.bin" --out "$T/$rn.swap.csv" --can-log "$T/$rn.swap.log" \
        --calib-swap "$1:$T/new.bin" --calib-swap "$2:$T/base.bin" || return 1
    cmp "$T/$rn.csv" "$T/$rn.swap.csv" || { echo "the CSV is not replay --calib-swap's"; return 1; }
    grep -v ' 7F1#' "$T/$rn.log" | cmp - "$T/$rn.swap.log" ||
        { echo "the estimate frames are not replay --calib-swap's"; return 1; }
    "$H/decode" --in "$T/$rn.log" --out "$T/$rn.dec.csv" --strict
}
ok "a download and SET_CAL_PAGE 0 during a replay take effect at the blocks a board would (host map)" \
    one_run host -
# a board's symbols (nm without sizes), at addresses of the test's choosing: the script for them
printf '20004000 B xcp_view\n20004400 B xcp_cal_work\n08001000 R obs_calib\n08002000 R xcp_epk\n20005000 b est\n' >"$T/board.nm"
ok "the same with the addresses of a board image's symbols (--xcp-syms)" one_run board "$T/board.nm" --xcp-syms "$T/board.nm"
# the host map's script against the board map: the download misses the working page
wrong() {
    "$PY" tests/xcp_rx.py script "$T/wrong.rx" - "$T/base.bin" "$T/new.bin" $T_DL $T_PAGE >/dev/null &&
        "$H/replay" --in "$T/rec.bin" --out "$T/wrong.csv" --can-log "$T/wrong.log" --can-rx "$T/wrong.rx" \
            --xcp-syms "$T/board.nm" 2>"$T/wrong.err" &&
        grep -q ' 7F1#FE24' "$T/wrong.log" && ! grep -q 'calibration crc32=.* from block 1001' "$T/wrong.err"
}
ok "a script for other addresses: ERR_ACCESS_DENIED (FE 24), no swap" wrong
# a flood at the bus's full rate (3.5 s of it, some 4 500 frames a second): the slave takes at
# most XCP_PORT_CMDS_PER_BLOCK (2) commands a block, and the estimates are the plain replay's
flood() {
    n=$("$PY" tests/xcp_rx.py flood "$T/flood.rx" 3.5) || return 1
    "$H/replay" --in "$T/rec.bin" --out "$T/flood.csv" --can-log "$T/flood.log" --can-rx "$T/flood.rx" || return 1
    "$PY" tests/xcp_rx.py budget "$T/flood.log" 2 || return 1
    cmp "$T/flood.csv" "$T/base.csv" || { echo "the estimates under the flood are not the plain replay's"; return 1; }
    grep -v ' 7F1#' "$T/flood.log" | cmp - "$T/base.log" || { echo "the estimate frames under the flood are not the plain replay's"; return 1; }
    echo "$n frames received"
}
ok "a flood at the bus's full rate: at most 2 commands a block answered, the estimates and their frames unchanged" flood
sed -n 's/^\([0-9]* responses .*\)/  \1/p; s/^\([0-9]* frames received\)/  \1/p' "$T/out"
# The same script for the QEMU image's addresses, on the image (run.sh rx: the frames by
# semihosting, in sync mode, through the board's own loop): everything equal to the host's.
if have "xcp on the host against the QEMU image" qemu-system-arm qemu-system-arm &&
    have "xcp on the host against the QEMU image" arm-none-eabi-gcc gcc-arm-none-eabi; then
    on_qemu() {
        make -s BUILD="$BUILD" "$BUILD/qemu_mps2_an386/qemu_mps2_an386.elf" "$H/target" || return 1
        arm-none-eabi-nm -S "$BUILD/qemu_mps2_an386/qemu_mps2_an386.elf" >"$T/image.nm"
        "$PY" tests/xcp_rx.py script "$T/qemu.rx" "$T/image.nm" "$T/base.bin" "$T/new.bin" $T_DL $T_PAGE >/dev/null &&
            env BUILD="$BUILD" RX="$T/qemu.rx" sh board/qemu_mps2_an386/run.sh rx "$T/rec.bin" "$T/qemu"
    }
    ok "the image's script on the QEMU image: estimates, frames, answers and swap blocks the host's" on_qemu
    sed -n 's/^\(rx: .*\)/  \1/p' "$T/out"
fi
bad_line() {
    printf '(0000000000.100000) can0 7F0#FF00\n(0000000000.200000) can0 7F0#FF0\n' >"$T/bad.rx"
    "$H/replay" --in "$T/rec.bin" --out "$T/bad.csv" --can-rx "$T/bad.rx" 2>"$T/bad.err"
    [ $? -eq 2 ] && grep -q "bad.rx:2: candump: data is not" "$T/bad.err"
}
ok "a bad line of --can-rx: exit 2, FILE:LINE: why" bad_line
back_in_time() {
    printf '(0000000000.200000) can0 7F0#FF00\n(0000000000.100000) can0 7F0#FF00\n' >"$T/back.rx"
    "$H/replay" --in "$T/rec.bin" --out "$T/back.csv" --can-rx "$T/back.rx" 2>"$T/back.err"
    [ $? -eq 2 ] && grep -q "back.rx:2: candump: time stamp before" "$T/back.err"
}
ok "a --can-rx line earlier than the one before: exit 2" back_in_time
syms_alone() {
    "$H/replay" --in "$T/rec.bin" --out "$T/x.csv" --xcp-syms "$T/board.nm" 2>"$T/x.err"
    [ $? -eq 2 ] && grep -q -- "--xcp-syms needs --can-rx" "$T/x.err"
}
ok "--xcp-syms without --can-rx: usage error" syms_alone
finish
