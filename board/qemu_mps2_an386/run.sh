#!/bin/sh
# Run a recording through the QEMU board's firmware image (board/README.md, "Replay on QEMU").
#
#   run.sh replay REC DIR   the image against the host replay, bit for bit: outputs record by
#                           record, the telemetry frames on UART0, the CSV of
#                           build/host/replay, the CAN frames (SLCAN on UART1, written as the
#                           candump log DIR/can.log) against build/host/replay --can-log;
#                           exit 0 only if all agree
#   run.sh bench REC DIR    instructions per observer step (shift 7), printed as a report
#   run.sh serve REC DIR    the image replaying REC, then holding its last sample, with UART1
#                           (the SLCAN adapter, board/README.md) on TCP 127.0.0.1:$PORT, until
#                           stopped: what an XCP master connects to (make qemu-serve); -icount
#                           with sleep=on, so that the guest's time keeps up with the wall clock
#                           no faster than it, and the DAQ clock counts the recording's samples
#   run.sh flood REC DIR    replay's CAN checks (the frames decode cleanly, are build/host/replay
#                           --can-log's byte for byte, no cycle and no background block lost)
#                           with UART1 on TCP 127.0.0.1:$PORT, where the command $FLOOD (given
#                           PORT, the capture's path, the working page's address and the ms to
#                           stop at, 200 before the last cycle) floods the SLCAN adapter with
#                           received frames and captures what the board sends;
#                           STARVED_MAX: the starved_run periods allowed (the run's without one)
#   run.sh rx REC DIR       the image given the received frames of the candump log $RX (rx=,
#                           sync) against build/host/replay --can-rx with the image's symbols:
#                           estimates, estimate frames, XCP answers and swap blocks, all equal
#   run.sh count REC DIR    instructions per call of observer_step, pwm_task_run and
#                           bg_task_run, and of the two other large parts of the task,
#                           diag_step and the board's hook (on_published), counted by the
#                           m4count plugin of $SHARED/qemu (built here with gcc; without it
#                           this prints one line and exits 0); COUNT_FNS="f g" for others
#
# Environment: BUILD (build), SHARED (../shared), PARAMS (params file or empty: the one the image was built with),
# QEMU (qemu-system-arm), QEMU_TIMEOUT (seconds, 3600, serve too), PORT (serve), SHIFT (icount shift for replay: 4,
# which leaves the background loop time for telemetry; bench always counts at shift 7).
set -u
mode=$1 rec=$2 dir=$3
BUILD=${BUILD:-build}
QEMU=${QEMU:-qemu-system-arm}
QEMU_TIMEOUT=${QEMU_TIMEOUT:-3600}
H=$BUILD/host
ELF=$BUILD/qemu_mps2_an386/qemu_mps2_an386.elf
P=""
[ -n "${PARAMS:-}" ] && P="--params $PARAMS"
mkdir -p "$dir"

die() { echo "$mode: $*" >&2; exit 1; }

# qemu SHIFT ARG...: one run of the image; its statistics line goes to $dir/stats (then to
# $dir/$STATS_AS if set). UART1 is the file $dir/can.slcan, or the chardev $UART1.
qemu() {
    shift_n=$1; shift
    args=""
    for a in "$@" "shift=$shift_n"; do args="$args,arg=$a"; done
    timeout "$QEMU_TIMEOUT" "$QEMU" -M mps2-an386 -nographic -monitor none \
        -serial "file:$dir/uart.bin" -serial "${UART1:-file:$dir/can.slcan}" -icount "shift=$shift_n,align=off,sleep=off" \
        -semihosting-config "enable=on,target=native$args" -kernel "$ELF" 2>"$dir/stats"
    rc=$?
    cat "$dir/stats"
    [ "$rc" -eq 0 ] || die "qemu exited $rc"
    grep -q '^qemu_mps2_an386: samples=' "$dir/stats" || die "no statistics line from the image"
    [ -z "${STATS_AS:-}" ] || cp "$dir/stats" "$dir/$STATS_AS"
}

stat() { sed -n "s/.* $1=\([0-9]*\).*/\1/p" "$dir/stats" | head -n 1; }

# shellcheck disable=SC2086
"$H/target" pack $P --in "$rec" --out "$dir/samples" || die "target pack failed"
# the sizes as the C has them: a packed sample (host_sim/io/target_io.h), messages a CAN cycle
sample_bytes=$(sed -n 's/^#define TARGET_SAMPLE_BYTES \([0-9]*\)u.*/\1/p' host_sim/io/target_io.h)
can_msgs=$(sed -n 's/^#define CAN_N_MSGS \([0-9]*\)u.*/\1/p' firmware/comm/can_msg.h)
n=$(($(wc -c <"$dir/samples") / sample_bytes))

case $mode in
replay)
    # shellcheck disable=SC2086
    "$H/target" host $P --in "$rec" --out "$dir/host.out" || die "host replay failed"
    qemu "${SHIFT:-4}" "in=$dir/samples" "out=$dir/target.out" tel can
    # shellcheck disable=SC2086
    crc=$("$H/target" crc $P)
    [ "$(stat calib_crc)" = "$crc" ] || die "the image's calibration (CRC $(stat calib_crc)) is not the host's ($crc): rebuild with the same PARAMS"
    "$H/target" compare "$dir/host.out" "$dir/target.out" || die "outputs differ (host replay vs QEMU image)"
    # Telemetry: every frame on the UART is the host's output of the sample it names, field by
    # field, and the capture decodes cleanly into the estimates CSV.
    "$H/target" frames-check "$dir/host.out" "$dir/uart.bin" >"$dir/frames" || { cat "$dir/frames"; die "telemetry frames differ from the host outputs"; }
    frames=$(sed -n 's/^frames: \([0-9]*\),.*/\1/p' "$dir/frames")
    # shellcheck disable=SC2086
    "$H/decode" $P --in "$dir/uart.bin" --out "$dir/telemetry.csv" --strict || die "telemetry capture does not decode cleanly"
    # The same outputs as CSV against build/host/replay's own CSV (signal columns; t_s is the
    # recording's own time there, k / pwm_hz here).
    # shellcheck disable=SC2086
    "$H/target" csv $P --in "$dir/target.out" --out "$dir/target.csv" || die "target csv failed"
    # shellcheck disable=SC2086
    "$H/replay" $P --in "$rec" --out "$dir/replay.csv" --can-log "$dir/host_can.log" || die "build/host/replay failed"
    cut -d, -f2- "$dir/replay.csv" >"$dir/replay.cols"
    cut -d, -f2- "$dir/target.csv" | cmp -s - "$dir/replay.cols" ||
        die "the image's estimates CSV differs from build/host/replay's"
    # CAN: the SLCAN text on UART1 decodes cleanly (E2E CRC and counters), becomes a candump log
    # with the samples' times, and that log is the host replay's, byte for byte.
    # shellcheck disable=SC2086
    "$H/decode" $P --in "$dir/can.slcan" --out "$dir/can.csv" --can-log "$dir/can.log" --strict ||
        die "the CAN capture (SLCAN on UART1) does not decode cleanly"
    cmp "$dir/can.log" "$dir/host_can.log" || die "the image's CAN frames ($dir/can.log) differ from build/host/replay --can-log's"
    [ "$(stat can_overrun)" = 0 ] || die "the image lost $(stat can_overrun) CAN cycles (background loop late)"
    # a background run after its results were due would have used unwritten results
    # (firmware/task/bg_task.h): the replay must have none (the timing runs of bench, at QEMU's slow
    # virtual clock, may)
    [ "$(stat bg_overruns)" = 0 ] || die "the background task overran $(stat bg_overruns) times"
    echo "qemu-replay: $n samples bit-identical (host replay vs QEMU image), $frames telemetry frames equal to the host's outputs, estimates CSV equal to build/host/replay's, $(stat can_cycles) CAN cycles ($(wc -l <"$dir/can.log") frames) equal to build/host/replay --can-log's"
    ;;
bench)
    # Two runs over the same samples: the measuring task (the step alone), then the real PWM
    # task (pwm_task_run: converter reads, step, diagnosis, publish, hook).
    # nowdog: at shift 7 the emulated core runs 7.8 M instructions per second of its time, the
    # 20 kHz task takes most of them and the background starves, which the watchdog would
    # rightly end in a reset (selftest.h)
    STATS_AS=stats.step qemu 7 "in=$dir/samples" bench
    STATS_AS=stats.task qemu 7 "in=$dir/samples" nowdog
    pair=$(stat pair)
    lo=$(sed -n 's/.*step_insns min=\([0-9]*\).*/\1/p' "$dir/stats.step")
    med=$(sed -n 's/.*step_insns min=[0-9]* median=\([0-9]*\).*/\1/p' "$dir/stats.step")
    hi=$(sed -n 's/.*step_insns min=[0-9]* median=[0-9]* max=\([0-9]*\).*/\1/p' "$dir/stats.step")
    tlo=$(sed -n 's/.*task_insns min=\([0-9]*\).*/\1/p' "$dir/stats.task")
    tmed=$(sed -n 's/.*task_insns min=[0-9]* median=\([0-9]*\).*/\1/p' "$dir/stats.task")
    thi=$(sed -n 's/.*task_insns min=[0-9]* median=[0-9]* max=\([0-9]*\).*/\1/p' "$dir/stats.task")
    [ -n "$lo" ] && [ -n "$pair" ] || die "no step statistics"
    est=$(${OBJDUMP:-arm-none-eabi-objdump} -d "$ELF" | awk -v fn=observer_step -f board/common/m4est.awk)
    cpi=$(echo "$est" | sed -n 's/.*CPI \([0-9.]*\).*/\1/p')
    awk -v n="$n" -v pair="$pair" -v lo="$lo" -v med="$med" -v hi="$hi" -v tlo="$tlo" -v tmed="$tmed" -v thi="$thi" \
        -v cpi="$cpi" -v est="$est" 'BEGIN {
        lo -= pair; med -= pair; hi -= pair; tlo -= pair; tmed -= pair; thi -= pair
        period = 170e6 / 20000
        printf "bench-target: %d samples, qemu -icount shift=7 (1 instruction = 3.2 TIMER1 ticks)\n", n
        printf "  observer_step: min %d, median %d, max %d instructions (empty timer-read pair, %d, subtracted)\n", lo, med, hi, pair
        printf "                 (the count includes the call itself: argument set-up and bl)\n"
        printf "  PWM task (pwm_task_run: reads, step, diagnosis, publish, hook): min %d, median %d, max %d instructions\n", tlo, tmed, thi
        printf "  target: <= 162 instructions for the whole step: %s\n", (hi <= 162 ? "met" : "NOT met")
        printf "  static model (board/common/m4est.awk): %s\n", est
        printf "  cycles ~ instructions x CPI %.2f: median %d, max %d; + 22 for exception entry/exit\n", cpi, med * cpi, hi * cpi
        printf "  share of a 20 kHz period at 170 MHz (%d cycles): median %.1f %%, max %.1f %% (step only)\n", period, 100 * med * cpi / period, 100 * hi * cpi / period
        printf "  PWM task with entry/exit: median ~%d cycles (%.1f %% of the period), max ~%d (%.1f %%)\n", tmed * cpi + 22, 100 * (tmed * cpi + 22) / period, thi * cpi + 22, 100 * (thi * cpi + 22) / period
    }'
    rm -f "$dir/samples"   # 24 bytes a sample: 240 MB for the FTP-75 cold start
    ;;
serve)
    case ${PORT:-} in
    '' | *[!0-9]*) die "PORT=N: the TCP port for UART1 (127.0.0.1 only)" ;;
    esac
    echo "serve: $n samples of $rec, then its last held; SLCAN on tcp 127.0.0.1:$PORT (stop with Ctrl-C)" >&2
    # (--foreground: in the caller's process group, so that stopping that stops qemu)
    exec timeout --foreground "$QEMU_TIMEOUT" "$QEMU" -M mps2-an386 -nographic -monitor none \
        -serial null -serial "tcp:127.0.0.1:$PORT,server=on,wait=off" \
        -icount "shift=4,align=off,sleep=on" \
        -semihosting-config "enable=on,target=native,arg=in=$dir/samples,arg=serve,arg=shift=4" \
        -kernel "$ELF"
    ;;
flood)
    case ${PORT:-} in
    '' | *[!0-9]*) die "PORT=N: the TCP port for UART1 (127.0.0.1 only)" ;;
    esac
    [ -n "${FLOOD:-}" ] || die "FLOOD=COMMAND: the client that floods UART1"
    # shellcheck disable=SC2086
    "$H/replay" $P --in "$rec" --out /dev/null --can-log "$dir/host_can.log" || die "build/host/replay failed"
    cal=$(${NM:-arm-none-eabi-nm} "$ELF" | awk '$3 == "xcp_cal_work" { print "0x" $1 }')
    [ -n "$cal" ] || die "xcp_cal_work: not in $ELF"
    # qemu waits for the client before it runs the image (wait=on): nothing sent is lost
    UART1="tcp:127.0.0.1:$PORT,server=on,wait=on" qemu "${SHIFT:-4}" "in=$dir/samples" can >"$dir/qemu.out" &
    qpid=$!
    # shellcheck disable=SC2086
    # the flood stops 200 ms before the last cycle (see tests/slcan_flood.py)
    stop_ms=$(awk -F'[().]' 'END { print $2 * 1000 + int($3 / 1000) - 200 }' "$dir/host_can.log")
    $FLOOD "$PORT" "$dir/can.slcan" "$cal" "$stop_ms" >"$dir/flood" || { kill "$qpid" 2>/dev/null; die "the client failed: $(cat "$dir/flood")"; }
    wait "$qpid" || die "qemu failed: $(cat "$dir/qemu.out")"
    cat "$dir/qemu.out" "$dir/flood"
    # shellcheck disable=SC2086
    "$H/decode" $P --in "$dir/can.slcan" --out "$dir/can.csv" --can-log "$dir/can.log" --strict ||
        die "the CAN capture under the flood does not decode cleanly (a cycle lost or damaged)"
    cmp "$dir/can.log" "$dir/host_can.log" || die "the image's CAN frames under the flood differ from build/host/replay --can-log's"
    cycles=$(( (n + $(stat can_period) - 1) / $(stat can_period) ))
    [ "$(wc -l <"$dir/can.log")" -eq $((cycles * can_msgs)) ] || die "$(wc -l <"$dir/can.log") frames, want $cycles cycles of $can_msgs"
    for s in can_overrun bg_overruns; do
        [ "$(stat $s)" = 0 ] || die "$s=$(stat $s) under the flood"
    done
    # starved_run: PWM periods whose sample the background had not read in yet, while the
    # file still had samples (after that, the periods past the last sample count, as many as the
    # loop takes to stop the timer): STARVED_MAX, the same run's without the flood
    [ "$(stat starved_run)" -le "${STARVED_MAX:-0}" ] || die "starved_run=$(stat starved_run) under the flood, ${STARVED_MAX:-0} without"
    [ "$(stat bg_blocks)" -eq $((n / 20)) ] || die "bg_blocks=$(stat bg_blocks), want $((n / 20))"
    echo "flood: $n samples, $cycles CAN cycles ($((cycles * can_msgs)) frames) equal to build/host/replay --can-log's, bg_blocks=$(stat bg_blocks) bg_overruns=0 can_overrun=0 starved_run=$(stat starved_run) (without the flood ${STARVED_MAX:-0})"
    ;;
rx)
    # The image given the frames of the candump log $RX (a master's script for this image's
    # addresses) in sync mode, against build/host/replay --can-rx of the same log with the
    # image's symbols: estimates, estimate frames, the slave's answers and the swaps' blocks.
    [ -n "${RX:-}" ] || die "RX=FILE: a candump log of received frames"
    # shellcheck disable=SC2086
    "$H/target" pack-rx $P --in "$RX" --out "$dir/rx.bin" || die "target pack-rx failed"
    ${NM:-arm-none-eabi-nm} -S "$ELF" >"$dir/image.nm" || die "nm failed"
    # shellcheck disable=SC2086
    "$H/replay" $P --in "$rec" --out "$dir/replay.csv" --can-log "$dir/host_can.log" --can-rx "$RX" \
        --xcp-syms "$dir/image.nm" 2>"$dir/host.err" || die "build/host/replay --can-rx failed: $(cat "$dir/host.err")"
    qemu "${SHIFT:-4}" "in=$dir/samples" "out=$dir/target.out" "rx=$dir/rx.bin" sync
    # shellcheck disable=SC2086
    "$H/target" csv $P --in "$dir/target.out" --out "$dir/target.csv" || die "target csv failed"
    cut -d, -f2- "$dir/replay.csv" >"$dir/replay.cols"
    cut -d, -f2- "$dir/target.csv" | cmp -s - "$dir/replay.cols" ||
        die "the image's estimates differ from build/host/replay --can-rx's"
    # shellcheck disable=SC2086
    "$H/decode" $P --in "$dir/can.slcan" --out "$dir/can.csv" --can-log "$dir/can.log" --strict ||
        die "the CAN capture does not decode cleanly"
    grep -v ' 7F1#' "$dir/host_can.log" | cmp -s - "$dir/can.log" || die "the image's estimate frames differ from the host's"
    # the answers, as "ms DATA": SLCAN tIIILDD..MMMM against candump (S.UUUUUU) ... 7F1#DD..
    tr '\r' '\n' <"$dir/can.slcan" | sed -n 's/^t7F1\([0-9]\)\(.*\)\(....\)$/\3 \2/p' |
        while read -r ms d; do echo "$((0x$ms)) $d"; done >"$dir/answers.image"
    sed -n 's/^(\([0-9]*\)\.\([0-9]\{3\}\).*) can0 7F1#\(.*\)$/\1 \2 \3/p' "$dir/host_can.log" |
        awk '{ print ($1 * 1000 + $2) % 60000, $3 }' >"$dir/answers.host"
    cmp -s "$dir/answers.image" "$dir/answers.host" || die "the image's XCP answers differ from the host's"
    grep -o 'calibration crc32=[0-9]* from block [0-9]*' "$dir/stats" >"$dir/swaps.image"
    grep -o 'calibration crc32=[0-9]* from block [0-9]*' "$dir/host.err" >"$dir/swaps.host"
    cmp -s "$dir/swaps.image" "$dir/swaps.host" || die "the image swapped at other blocks than the host"
    echo "rx: $n samples, $(wc -l <"$dir/answers.host") XCP answers, swaps $(sed 's/.* block //' "$dir/swaps.host" | tr '\n' ' ')the same on the QEMU image as on the host; estimates and frames equal"
    ;;
count)
    # The image in sync mode (no interrupt: the main loop calls the period's handler, then
    # bg_task_poll, so no call is ever preempted) under the plugin, once per function; every
    # call's count ("window") is printed and summed up here: min, median, max.
    : >"$dir/counts"
    so=$BUILD/qemu_mps2_an386/m4count.so
    src=${SHARED:-../shared}/qemu/m4count.c
    if [ ! -f "$so" ] || [ "$src" -nt "$so" ]; then
        if ! ${HOST_CC:-gcc} -O2 -shared -fPIC -o "$so" "$src" 2>"$dir/plugin.err"; then
            echo "count: skipped: the m4count plugin ($src) does not build with ${HOST_CC:-gcc}: $(head -n 1 "$dir/plugin.err")"
            exit 0
        fi
    fi
    for fn in ${COUNT_FNS:-observer_step pwm_task_run bg_task_run diag_step on_published}; do
        addr=$(${NM:-arm-none-eabi-nm} "$ELF" | awk -v f="$fn" '$3 == f { print "0x" $1 }')
        [ -n "$addr" ] || die "$fn: not in $ELF"
        timeout "$QEMU_TIMEOUT" "$QEMU" -M mps2-an386 -nographic -monitor none -serial null \
            -icount "shift=4,align=off,sleep=off" \
            -semihosting-config "enable=on,target=native,arg=in=$dir/samples,arg=sync,arg=shift=4" \
            -kernel "$ELF" -d plugin -plugin "$so,fn=$addr,show=2000000000" 2>"$dir/count.$fn" ||
            die "qemu exited $? ($fn)"
        grep -q '^qemu_mps2_an386: samples=' "$dir/count.$fn" || die "$fn: no statistics line from the image"
        grep -q 'bg_overruns=0 ' "$dir/count.$fn" || die "$fn: background overruns in sync mode"
        sed -n 's/^m4count: window [0-9]*: \([0-9]*\) insns$/\1/p' "$dir/count.$fn" | sort -n |
            awk -v fn="$fn" '{ v[NR] = $1 } END {
                if (NR == 0) { print fn ": no calls counted"; exit 1 }
                printf "%s %d %d %d %d\n", fn, NR, v[1], v[int((NR + 1) / 2)], v[NR] }' >>"$dir/counts" ||
            die "$fn: no calls counted"
        grep -q 'preempted=0' "$dir/count.$fn" || die "$fn: a call was preempted in sync mode"
        rm -f "$dir/count.$fn"
    done
    rm -f "$dir/samples"
    ;;
*)
    die "usage: run.sh replay|bench|serve|flood|rx|count REC DIR"
    ;;
esac
