# Cortex-M4 cycle estimate of one function from its disassembly (arm-none-eabi-objdump -d):
# a straight-line walk over the listing, every instruction once, with the timings of the
# Cortex-M4 Technical Reference Manual (Arm DDI 0439B, section 3.3.1, table 3-1 "Cortex-M4
# instruction set summary"): data processing and multiplies (including the 64-bit MACs) 1,
# LDR 2 but 1 when pipelined behind another load, STR 1, LDM/STM/PUSH/POP 1 + registers,
# LDRD/STRD 3, a taken branch 1 + pipeline refill (taken as 1 cycle: zero-wait memory, as CCM
# SRAM and the flash accelerator's hits are), conditional branches not taken, IT 1, SDIV/UDIV 7
# (the middle of 2..12). No wait states, no bus contention.
#
#   arm-none-eabi-objdump -d image.elf | awk -v fn=observer_step -f m4est.awk
# prints "fn: N instructions, C cycles, CPI x" for the listing; the caller scales the CPI by
# the measured instruction count of the executed path.
/^[0-9a-f]+ <[^>]+>:$/ {
    name = $2; gsub(/[<>:]/, "", name)
    on = (name == fn)
    next
}
on && /^ +[0-9a-f]+:\t/ {
    split($0, col, "\t")
    if (col[3] == "" || col[3] ~ /^\./) { next }   # literal pool words
    split(col[3], w, /[ .]/)
    m = w[1]
    ops = col[4]
    n++
    c = 1
    if (m ~ /^ldr(b|h|sb|sh)?(eq|ne|cs|cc|mi|pl|hi|ls|ge|lt|gt|le)?$/) {
        c = (prev_load ? 1 : 2); load = 1
    } else if (m ~ /^ldrd/ || m ~ /^strd/) {
        c = 3; load = 0
    } else if (m ~ /^(ldm|stm|push|pop|vpush|vpop)/) {
        regs = ops; gsub(/[^,]/, "", regs)
        c = 1 + length(regs) + 1 + (ops ~ /pc/ ? 1 : 0); load = 0
    } else if (m ~ /^(b|bl|bx|blx)$/) {
        c = 2; load = 0
    } else if (m ~ /^(sdiv|udiv)/) {
        c = 7; load = 0
    } else {
        load = 0
    }
    prev_load = load
    cyc += c
}
END {
    if (n == 0) { printf "%s: not found\n", fn; exit 1 }
    printf "%s: %d instructions, %d cycles, CPI %.2f\n", fn, n, cyc, cyc / n
}
