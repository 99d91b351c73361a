# The portable core (firmware/*.c) on other cores than the boards' Cortex-M4: it compiles with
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
fi
finish
