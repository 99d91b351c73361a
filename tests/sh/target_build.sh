# The portable firmware (all of firmware/) on other cores than the boards' Cortex-M4: it compiles with
# the project's warnings as errors for Cortex-M0+, Cortex-M7 and RV32IMAC, and its size on each
# is printed. A missing cross compiler skips that core with one line naming the Debian package
# (a failure under REQUIRE_ALL=1).
. tests/sh/lib.sh

for arch in cortex-m0plus cortex-m7 rv32imac; do
    case $arch in
    rv32imac) cc=riscv64-unknown-elf-gcc pkg=gcc-riscv64-unknown-elf ;;
    *) cc=arm-none-eabi-gcc pkg=gcc-arm-none-eabi ;;
    esac
    have "core on $arch" "$cc" "$pkg" || continue
    ok "the core compiles warning-free for $arch" make -s BUILD="$BUILD" "core-size-$arch"
    # Sizes, indented so that tests/run.sh shows them: the observer core (observer, sin/cos
    # table, CRC) and all of firmware/.
    awk -v a="$arch" '$NF ~ /\/(observer|trig_table|crc32)\.o$/ { core += $1 + $2 }
        $NF == "(TOTALS)" { all = $1 + $2 }
        END { if (all > 0) printf "  core on %s: observer core %d B, firmware/ %d B (text + data)\n", a, core, all }' "$T/out"
done

# The NUCLEO-G474RE image (no board needed to build it): FDCAN1 brought up, and the CAN
# latch inlined into the interrupt's hook, which stays in CCM SRAM (no call back to flash).
if have "the NUCLEO-G474RE image" arm-none-eabi-gcc gcc-arm-none-eabi; then
    g474() {
        make -s BUILD="$BUILD" BOARD=nucleo_g474re firmware || return 1
        elf=$BUILD/nucleo_g474re/nucleo_g474re.elf
        arm-none-eabi-nm "$elf" | grep -q ' T fdcan_init$' || { echo "no fdcan_init"; return 1; }
        arm-none-eabi-objdump -d "$elf" | awk '/<publish>:/,/^$/' >"$T/publish.s"
        grep -q '^10' "$T/publish.s" || { echo "publish is not in CCM SRAM"; return 1; }
        ! grep -E 'bl.*<(can_|memcpy|__.*veneer)' "$T/publish.s"
    }
    ok "the NUCLEO-G474RE image builds with FDCAN1; the CAN latch runs inline in CCM SRAM" g474
    # ES0430 workaround: before its branch to the C part, the reset handler only loads (no
    # push, no store), and it loads one word of each SRAM block (RM0440 memory map: SRAM1
    # 0x20000000, SRAM2 0x20014000, CCM SRAM 0x10000000), from the table the linker placed.
    sram_touch() {
        elf=$BUILD/nucleo_g474re/nucleo_g474re.elf
        arm-none-eabi-objdump -d "$elf" | awk '/<Reset_Handler>:/,/<startup_c>/' >"$T/reset.s"
        grep -q 'b.w*[[:space:]].*<startup_c>' "$T/reset.s" || { echo "no branch to startup_c"; return 1; }
        if grep -E '[[:space:]](push|str|stm)' "$T/reset.s"; then echo "a store before the dummy reads"; return 1; fi
        start=$(arm-none-eabi-nm "$elf" | awk '$3 == "__sram_touch_start" { print $1 }')
        end=$(arm-none-eabi-nm "$elf" | awk '$3 == "__sram_touch_end" { print $1 }')
        [ $((0x$end - 0x$start)) -eq 12 ] || { echo "the table is not 3 addresses"; return 1; }
        words=$(arm-none-eabi-objdump -s --start-address=0x$start --stop-address=0x$end "$elf" |
                awk '/^ [0-9a-f]+ / { print $2, $3, $4 }')
        [ "$words" = "00000020 00400120 00000010" ] || { echo "table: $words"; return 1; }
    }
    ok "the G474 reset handler reads each SRAM block before any write (ES0430 workaround)" sram_touch
    # make size: every board within its budgets (issue 4: the G474 image <= 24 KB, 32 KB since the XCP slave), and the
    # check can fail: the same image against a 1-byte image budget must exit 1.
    ok "make size: every board's image, core, state and interrupt stack within budget" make -s BUILD="$BUILD" size
    over_budget() {
        CC=arm-none-eabi-gcc CFLAGS="-Ifirmware -mcpu=cortex-m4 -mthumb -mfloat-abi=hard" \
            sh board/common/size.sh nucleo_g474re "$BUILD/nucleo_g474re/nucleo_g474re.elf" \
            0x08000000 524288 1 ADC1_2_IRQHandler 'ADC1_2_IRQHandler>pwm_task_run,pwm_task_run>publish' \
            >"$T/over" 2>&1 && { cat "$T/over"; echo "size.sh passed a 1-byte budget"; return 1; }
        grep -q 'budget 1 B: OVER' "$T/over" || { cat "$T/over"; return 1; }
    }
    ok "make size fails (exit 1) on an image over its budget" over_budget
fi
finish
