# The QEMU image's own faults (board/README.md "Fault records", docs/faults.md): a stack
# overflow into the MPU guard and a jump to where nothing executes each fault, reset, and
# report a record whose PC, LR and CFSR are checked against the image's symbols (nm -S) and
# the ARMv7-M CFSR bits; a stalled background ends in the CMSDK watchdog's reset and a record
# that says so; a bit flipped in the running calibration is refused within 1 s, the outputs
# invalid and the CAN signals "not available" from then on. Skips with one line naming
# qemu-system-arm or gcc-arm-none-eabi (a failure under REQUIRE_ALL=1).
. tests/sh/lib.sh

Q=$BUILD/qemu_mps2_an386
ELF=$Q/qemu_mps2_an386.elf
QEMU=${QEMU:-qemu-system-arm}
NM=${NM:-arm-none-eabi-nm}

need() {
    have target_fault "$1" "$2" && return 0
    finish
    exit $?
}
need "$QEMU" qemu-system-arm
need arm-none-eabi-gcc gcc-arm-none-eabi

ok "the QEMU image and host tools build" make -s BUILD="$BUILD" "$ELF" "$H/target" "$H/scenario" "$H/decode"

# One second at 20 kHz, speeding up from rest.
printf 'time_s,speed_mps\n0,0\n1,2\n' >"$T/cycle.csv"
"$H/scenario" --cycle "$T/cycle.csv" --out "$T/rec.bin" --three-phase >/dev/null 2>&1
"$H/target" pack --in "$T/rec.bin" --out "$T/samples" >/dev/null 2>&1

# run NAME ARG...: the image on the samples with the arguments; console in $T/NAME.err, UART0
# in .uart0, UART1 (SLCAN) in .uart1, exit status in .rc.
run() {
    r_=$1; shift
    args=""
    for a in "in=$T/samples" "$@"; do args="$args,arg=$a"; done
    timeout 120 "$QEMU" -M mps2-an386 -nographic -monitor none \
        -serial "file:$T/$r_.uart0" -serial "file:$T/$r_.uart1" \
        -icount shift=4,align=off,sleep=off -semihosting-config "enable=on,target=native$args" \
        -kernel "$ELF" 2>"$T/$r_.err"
    echo $? >"$T/$r_.rc"
}

# field NAME KEY: a field of the record's line on the console (hex as it is, 0x...).
field() { sed -n "s/.*fault_record: .* $2=\([0-9a-fx]*\).*/\1/p; s/.*fault_record: $2=\([0-9a-fx]*\).*/\1/p" "$T/$1.err" | head -n 1; }
# sym NAME: "start size" of a symbol, in decimal.
sym() {
    set -- $("$NM" -S "$ELF" | awk -v s="$1" '$NF == s { print $1, $2 }')
    [ $# -eq 2 ] && printf '%d %d\n' "0x$1" "0x$2"
}
# within VALUE SYMBOL: VALUE (0x...) inside the symbol's [start, start + size).
within() {
    set -- "$(printf '%d' "$1")" $(sym "$2")
    [ $# -eq 3 ] && [ "$1" -ge "$2" ] && [ "$1" -lt $(($2 + $3)) ] ||
        { echo "$1 not within $(sym "$2") ($2)"; return 1; }
}

# The record's common part: status 3 after the report, the line the same on UART0, one
# EVO_FaultRecord SLCAN frame (identifier base_id + 7 = 0x3A7) carrying the cause, the count,
# the PC and CFSR's 16 bits, and the count 1 (the record was new: qemu starts with RAM zeroed,
# and the reset kept the .noinit section the fault wrote).
reported() {
    n_=$1 cause=$2 reset=$3
    [ "$(cat "$T/$n_.rc")" = 3 ] || { echo "exit status $(cat "$T/$n_.rc"), want 3"; cat "$T/$n_.err"; return 1; }
    line=$(grep -o 'fault_record: .*' "$T/$n_.err")
    [ -n "$line" ] || { echo "no record on the console"; cat "$T/$n_.err"; return 1; }
    grep -qxF "$line" "$T/$n_.uart0" || { echo "UART0: $(cat "$T/$n_.uart0")"; return 1; }
    [ "$(field "$n_" cause)" = "$cause" ] || { echo "cause $(field "$n_" cause), want $cause"; return 1; }
    [ "$(field "$n_" reset)" = "$reset" ] || { echo "reset $(field "$n_" reset), want $reset"; return 1; }
    [ "$(field "$n_" count)" = 1 ] || { echo "count $(field "$n_" count), want 1"; return 1; }
    pc=$(field "$n_" pc) cfsr=$(field "$n_" cfsr)
    frame=$(tr '\r' '\n' <"$T/$n_.uart1" | grep '^t3A78')
    [ "$(echo "$frame" | wc -l)" = 1 ] && [ -n "$frame" ] || { echo "UART1: $(cat "$T/$n_.uart1")"; return 1; }
    # t, identifier, length, then the data bytes: CRC, cause | count << 4, the PC and CFSR's 16
    # bits (fault_rec.h: its low half if not 0, else the UsageFault half | 0x4000), little-endian
    lo=$((cfsr & 0xFFFF)) hi=$(((cfsr >> 16) & 0x3FF))
    if [ "$lo" -ne 0 ]; then fsr=$((lo & ~0x4000)); elif [ "$hi" -ne 0 ]; then fsr=$((hi | 0x4000)); else fsr=0; fi
    want=$(printf '%02X%02X%02X%02X%02X%02X%02X' $((cause | 16)) $((pc & 255)) $(((pc >> 8) & 255)) \
        $(((pc >> 16) & 255)) $(((pc >> 24) & 255)) $((fsr & 255)) $((fsr >> 8)))
    [ "$(echo "$frame" | cut -c8-21)" = "$want" ] || { echo "frame $frame, want bytes 1..7 $want"; return 1; }
}

# bit VALUE N: bit N of VALUE is set.
bit() { [ $((($1 >> $2) & 1)) -eq 1 ]; }

# A call through a pointer to 0xE00FF001 (the System region, execute-never in the default
# memory map): MemManage (4) with IACCVIOL (CFSR bit 0) alone, the stacked PC the target, the
# stacked LR inside the function that made the call, reset by the handler (3: software).
jump() {
    run jump fault=jump
    reported jump 4 3 || return 1
    target=$(sed -n 's/.*fault=jump to \([0-9]*\)$/\1/p' "$T/jump.err")
    [ "$(printf '%d' "$(field jump pc)")" = "$target" ] || { echo "pc $(field jump pc), want $target"; return 1; }
    [ "$(printf '%d' "$(field jump cfsr)")" = 1 ] || { echo "cfsr $(field jump cfsr), want IACCVIOL only"; return 1; }
    within "$(field jump lr)" jump_invalid
}
ok "fault=jump: MemManage IACCVIOL, PC = the target, LR in jump_invalid, reported on UART0 and CAN" jump

# The stack overflows into its 32-byte guard: MemManage with DACCVIOL (bit 1) and MMARVALID
# (bit 7), no stacking error (MSTKERR, bit 4: the frame went below the guard), MMFAR inside the
# guard (__stack_guard), the stacked PC inside stack_overflow.
stack() {
    run stack fault=stack
    reported stack 4 3 || return 1
    cfsr=$(field stack cfsr)
    bit "$cfsr" 1 && bit "$cfsr" 7 && ! bit "$cfsr" 4 || { echo "cfsr $cfsr: want DACCVIOL, MMARVALID, no MSTKERR"; return 1; }
    [ "$(field stack flags)" = 0 ] || { echo "flags $(field stack flags): the frame was not stacked"; return 1; }
    set -- $(sym __stack_guard)
    mmfar=$(printf '%d' "$(field stack mmfar)")
    [ "$mmfar" -ge "$1" ] && [ "$mmfar" -lt $(($1 + 32)) ] || { echo "mmfar $(field stack mmfar) not in the guard at $1"; return 1; }
    within "$(field stack pc)" stack_overflow
}
ok "fault=stack: MemManage DACCVIOL in the MPU guard, PC in stack_overflow, reported" stack

# The main loop stops polling the background at block 100: the watchdog is no longer fed,
# its warning (the NMI) records where the loop was, its second expiry resets: cause 1
# (watchdog), reset 4 (watchdog), the stacked PC not in the background's work.
stall() {
    run stall stall=100
    reported stall 1 4 || return 1
    ! within "$(field stall pc)" bg_task_run >/dev/null
}
ok "stall=100: the watchdog resets, the record says watchdog (cause 1, reset 4)" stall

# One bit of the running calibration (flash here: writable on this board) flips at block 100:
# refused within 1000 blocks (1 s), every output from that block on zeros with CALIB_INVALID
# (bit 1), CALIB_CRC (bit 17) and INVALID (bit 31), and every CAN signal "not available".
flip() {
    run flip flip=100 "out=$T/flip.out" can
    [ "$(cat "$T/flip.rc")" = 0 ] || { cat "$T/flip.err"; return 1; }
    stat() { sed -n "s/.* $1=\([0-9]*\).*/\1/p" "$T/flip.err" | head -n 1; }
    [ "$(stat calib_refusals)" = 1 ] || { cat "$T/flip.err"; return 1; }
    from=$(stat calib_from) at=$(stat flip_block)
    late=$((from - at))
    echo "flipped in block $at, refused from block $from: $late blocks" >"$T/flip.latency"
    [ "$late" -ge 1 ] && [ "$late" -le 1000 ] || { cat "$T/flip.latency"; return 1; }
    "$H/target" csv --in "$T/flip.out" --out "$T/flip.csv" || return 1
    # the status column, from the first sample of the refused block on
    awk -F, -v first=$((from * 20)) '
        function bit(s, b,  d) { d = index("0123456789abcdef", substr(s, 10 - int(b / 4), 1)) - 1
                                 return int(d / 2 ^ (b % 4)) % 2 }
        NR == 1 { for (i = 1; i <= NF; i++) if ($i == "flags") c = i; next }
        NR - 2 >= first { n++; if (!bit($c, 1) || !bit($c, 17) || !bit($c, 31)) bad++ }
        NR - 2 < first && NR - 2 >= first - 1000 { if (bit($c, 1)) early++ }
        END { if (c == 0 || n == 0 || bad || early) { print "flags column", c, "rows", n, "bad", bad + 0, "early", early + 0; exit 1 } }' "$T/flip.csv" || return 1
    "$H/decode" --in "$T/flip.uart1" --out "$T/flip_can.csv" || return 1
    # every CAN cycle after the refusal: each signal column empty or nan
    awk -F, -v t0=$(((from + 2) / 1000)).$(printf '%03d' $(((from + 2) % 1000))) '
        NR == 1 { for (i = 1; i <= NF; i++) if ($i == "flags") c = i; next }
        $1 + 0 > t0 + 0 { n++; for (i = 2; i <= NF; i++) if (i != c && $i != "" && $i != "nan") { bad++; break } }
        END { if (n == 0 || bad) { print "cycles after the refusal", n, "with a value", bad + 0; exit 1 } }' "$T/flip_can.csv"
}
ok "flip=100: the flipped calibration bit refused within 1000 blocks, outputs invalid, CAN not available" flip
[ -f "$T/flip.latency" ] && sed 's/^/  /' "$T/flip.latency"

finish
