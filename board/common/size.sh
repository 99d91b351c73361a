#!/bin/sh
# Flash, RAM and stack of one firmware image against the budgets (make size; board/README.md).
#   size.sh BOARD ELF FLASH_ORIGIN FLASH_BYTES IMAGE_BUDGET ISR EDGES
# IMAGE_BUDGET 0 = none. ISR is the PWM interrupt's handler, EDGES its indirect calls
# (caller>callee,...) for board/common/stack.awk. Uses OBJDUMP, NM, CC (the target gcc) and
# CFLAGS from the environment, and the map file beside the ELF. Prints one block; exit 1 if a budget is exceeded.
set -u
board=$1 elf=$2 origin=$3 flash_len=$4 image_budget=$5 isr=$6 edges=$7
map=${elf%.elf}.map
dir=$(dirname "$elf")
OBJDUMP=${OBJDUMP:-arm-none-eabi-objdump} NM=${NM:-arm-none-eabi-nm}
CORE_FLASH_MAX=4096 STATE_MAX=256 ISR_STACK_MAX=${ISR_STACK_MAX:-128}
over=0
# verdict USED BUDGET: v = ok or OVER (and over=1). Not called in $(...): a subshell's over=1
# would be lost, and make size would pass over budget.
verdict() { if [ "$1" -le "$2" ]; then v=ok; else v=OVER; over=1; fi; }

# awk has no portable hex conversion (mawk has no strtonum): this one.
HEX='function hex(h,   i, n) { h = tolower(h); sub(/^0x/, "", h); n = 0
         for (i = 1; i <= length(h); i++) { n = n * 16 + index("0123456789abcdef", substr(h, i, 1)) - 1 }
         return n }'

# Loaded bytes in flash: every section with contents whose load address is in flash.
image=$($OBJDUMP -h "$elf" | awk -v o=$((origin)) -v n=$((flash_len)) "$HEX"'
    $1 ~ /^[0-9]+$/ { size = hex($3); lma = hex($5); getline
                      if ($0 ~ /LOAD/ && lma >= o && lma < o + n) { sum += size } }
    END { print sum + 0 }')

# Per-object bytes from the map (after "Linker script and memory map"): flash = text, rodata
# and initialised data (its load image), ram = data and bss.
objsizes=$(awk "$HEX"'
    /^Linker script and memory map/ { on = 1; next }
    !on { next }
    /^ [.A-Za-z_*]/ && NF == 1 { pending = $1; next }
    {
        name = ""; size = ""; obj = ""
        if ($1 ~ /^\./ && NF >= 4 && $2 ~ /^0x/) { name = $1; size = $3; obj = $4 }
        else if (pending != "" && $1 ~ /^0x/ && NF >= 3) { name = pending; size = $2; obj = $3 }
        pending = ""
        if (obj !~ /\/obj\// ) { next }
        sub(/.*\/obj\//, "", obj)
        n = hex(size)
        if (name ~ /^\.(text|rodata|ccm_text)/) { flash[obj] += n }
        else if (name ~ /^\.data/) { flash[obj] += n; ram[obj] += n }
        else if (name ~ /^\.bss/ || name == "COMMON") { ram[obj] += n }
    }
    END { for (o in flash) print o, flash[o], ram[o] + 0
          for (o in ram) if (!(o in flash)) print o, 0, ram[o] }' "$map")
sum_of() {   # sum_of FIELD PATTERN: total of column FIELD over the objects matching PATTERN
    echo "$objsizes" | awk -v f="$1" -v p="$2" '$1 ~ p { s += $f } END { print s + 0 }'
}
core=$(sum_of 2 '^firmware/(observer|trig_table|crc32)\.o$')
fw_all=$(sum_of 2 '^firmware/')
fw_ram=$(sum_of 3 '^firmware/')
task_ram=$(sum_of 3 '^firmware/task/pwm_task\.o$')

# sizeof(obs_state_t) and sizeof(obs_calib_t), as the target compiler lays them out.
probe=$dir/size_probe
printf '#include "observer.h"\nchar size_state[sizeof(obs_state_t)];\nchar size_calib[sizeof(obs_calib_t)];\n' >"$probe.c"
# shellcheck disable=SC2086
$CC $CFLAGS -c "$probe.c" -o "$probe.o" || exit 2
state=$($NM -S "$probe.o" | awk "$HEX"' $4 == "size_state" { print hex($2) }')
calib=$($NM -S "$probe.o" | awk "$HEX"' $4 == "size_calib" { print hex($2) }')
rm -f "$probe.c" "$probe.o"

# The interrupt's stack: every .su of the image's objects and the call graph of the ELF.
stack_line=$({ find "$dir/obj" -name '*.su' -exec cat {} +; echo --; $OBJDUMP -d "$elf"; } |
    awk -v root="$isr" -v edges="$edges" -f board/common/stack.awk)
stack_rc=$?
stack=$(echo "$stack_line" | awk -F'[ :]+' -v r="$isr" '$1 == r { print $2 }' | tail -n 1)

echo "== $board ($elf)"
if [ "$image_budget" -gt 0 ]; then
    verdict "$image" "$image_budget"
    echo "  image flash       $image B  (budget $image_budget B: $v)"
else
    echo "  image flash       $image B"
fi
verdict "$core" "$CORE_FLASH_MAX"
echo "  observer core     $core B flash: observer.o, trig_table.o, crc32.o, code + tables (budget $CORE_FLASH_MAX B: $v)"
echo "  firmware/ all     $fw_all B flash, $fw_ram B static RAM (every firmware/*.o linked in)"
verdict "$state" "$STATE_MAX"
echo "  observer state    $state B RAM, sizeof(obs_state_t) (budget $STATE_MAX B: $v)"
echo "  calibration       $calib B flash, sizeof(obs_calib_t)"
echo "  PWM task RAM      $task_ram B: firmware/task/pwm_task.o's static data (observer and diagnosis state, last output)"
echo "$stack_line" | sed 's/^/  isr chain         /'
if [ -n "$stack" ]; then
    verdict "$stack" "$ISR_STACK_MAX"
    echo "  isr stack         $stack B software frames + 32 B exception frame (budget $ISR_STACK_MAX B for the frames: $v)"
fi
[ "$stack_rc" -eq 0 ] || over=1
exit $over
