# The A2L from the calibration compiler (calib --a2l, make a2l; docs/formats.md, "A2L"),
# checked by tests/a2l_check.py, which knows nothing of the generator's tables: it tokenises the
# file, balances its blocks, refuses TYPEDEF_ and /include, and checks every MEASUREMENT's and
# CHARACTERISTIC's address against arm-none-eabi-nm's symbol plus the offset that the target
# compiler's DWARF (arm-none-eabi-readelf) gives its member, its datatype against the member's,
# that every member of the outputs and every scalar of the calibration has its object, and
# vx_mps's COMPU_METHOD against the full scale calib prints. On a probe image (the four objects
# linked with the QEMU board's calibration), on each board's image once it has the XCP slave,
# and on a symbols file written by hand with its addresses derived by hand.
. tests/sh/lib.sh

have "the A2L" arm-none-eabi-gcc gcc-arm-none-eabi || { finish; exit; }
have "the A2L" python3 python3 || { finish; exit; }
CHECK=tests/a2l_check.py
TGT_FLAGS="-std=c99 -O2 -g -Wall -Wextra -Werror -Ifirmware -Ifirmware/task -Ifirmware/comm -Ihal
           -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16"

# make a2l (its check file compiled by the target compiler first); builds the images too.
ok "make a2l runs for every board" make -s BUILD="$BUILD" a2l
QCAL=$BUILD/qemu_mps2_an386/obj/gen/calib.o

# The expected values from elsewhere: the estimates CSV's header (replay), vx's full scale
# (calib's summary), the XCP identifiers (the params' defaults, params_keys.def).
printf 'time_s,speed_mps\n0,0\n0.01,0\n' >"$T/c.csv"
"$H/scenario" --cycle "$T/c.csv" --out "$T/r.bin" >/dev/null 2>&1
"$H/replay" --in "$T/r.bin" --out "$T/e.csv" >/dev/null 2>&1
head -n 1 "$T/e.csv" >"$T/cols"
fs_vx=$("$H/calib" | awk '$1 == "vx_mps" { print $2 }')
expect() {   # expect EPK: the key=value file of a2l_check.py
    printf 'epk=%s\ncmd_id=0x7F0\nres_id=0x7F1\nfs_vx=%s\n' "$1" "$fs_vx" >"$T/expect"
}

epk_of() {   # epk_of ELF NM: the string at xcp_epk in ELF, from objdump's dump of its bytes
    set -- "$1" $(awk '$4 == "xcp_epk" { print $1, $2 }' "$2")
    arm-none-eabi-objdump -s --start-address=$((0x$2)) --stop-address=$((0x$2 + 0x$3)) "$1" |
        python3 -c '
import sys
b = b""
for l in sys.stdin:
    if l.startswith(" ") and "  " in l[1:]:
        b += bytes.fromhex("".join(l[1:].split("  ")[0].split()[1:]))
print(b.split(b"\0")[0].decode())'
}

# The probe: the objects the A2L points at, laid out by the target compiler and linker.
cat >"$T/probe.c" <<'EOF'
#include "observer.h"
#include "estimator.h"
obs_output_t xcp_view;
obs_calib_t xcp_cal_work;
const char xcp_epk[] = "EVO a2l probe";
static est_state_t est;   /* a local symbol, as est_task.c's */
void *const keep[] = { &xcp_view, &xcp_cal_work, (void *)xcp_epk, &est, (void *)&obs_calib };
void _start(void);
void _start(void) {}
EOF
probe() {
    # shellcheck disable=SC2086
    arm-none-eabi-gcc $TGT_FLAGS -nostdlib -nostartfiles -Wl,-e,_start "$T/probe.c" "$QCAL" \
        -o "$T/probe.elf" || return 1
    arm-none-eabi-nm -S "$T/probe.elf" >"$T/probe.nm"
    arm-none-eabi-readelf --debug-dump=info "$T/probe.elf" >"$T/probe.dwarf"
    "$H/calib" --a2l "$T/probe.a2l" --symbols "$T/probe.nm" --elf "$T/probe.elf" >/dev/null || return 1
    [ "$(epk_of "$T/probe.elf" "$T/probe.nm")" = "EVO a2l probe" ] || { echo "objdump: no EPK"; return 1; }
    expect "EVO a2l probe"
    python3 $CHECK "$T/probe.a2l" "$T/probe.nm" "$T/probe.dwarf" "$T/cols" "$T/expect"
}
ok "the probe image's A2L: addresses = nm + the target's DWARF offsets, types, coverage" probe

# The checker fails where it should: each damage is reported.
damaged() {   # damaged WHAT MESSAGE: the checker refuses $T/bad.a2l saying MESSAGE
    python3 $CHECK "$T/bad.a2l" "$T/probe.nm" "$T/probe.dwarf" "$T/cols" "$T/expect" >"$T/why" &&
        { echo "the checker accepted: $1"; return 1; }
    grep -q "$2" "$T/why" || { cat "$T/why"; return 1; }
}
checker_can_fail() {
    sed '/MEASUREMENT vx_mps/,/end MEASUREMENT/s/ECU_ADDRESS 0x\([0-9A-F]*\)/ECU_ADDRESS 0x1\1/' \
        "$T/probe.a2l" >"$T/bad.a2l" && damaged "a wrong address" "MEASUREMENT vx_mps: address" || return 1
    awk '/CHARACTERISTIC est.o_vx.sh/ { s = 1 } s && /end CHARACTERISTIC/ { s = 0; next } !s' \
        "$T/probe.a2l" >"$T/bad.a2l" && damaged "a missing field" "without an A2L object: est.o_vx.sh" || return 1
    sed '0,/RL_SLONG 0 CM_RAW/s//RL_ULONG 0 CM_RAW/' "$T/probe.a2l" >"$T/bad.a2l" &&
        damaged "a wrong type" "lin.ax.k1: datatype ULONG" || return 1
    sed '0,/\/end MEASUREMENT/s///' "$T/probe.a2l" >"$T/bad.a2l" && damaged "unbalanced" "does not close" || return 1
    sed 's/^  \/end MODULE/  \/include "XCP.aml"\n&/' "$T/probe.a2l" >"$T/bad.a2l" &&
        damaged "an include" "forbidden: /include" || return 1
    sed 's/COEFFS 0 1 0 0 0 2.3283064365386963e-08/COEFFS 0 1 0 0 0 2.3e-08/' "$T/probe.a2l" >"$T/bad.a2l" &&
        damaged "vx's conversion" "vx_mps: raw" || return 1
}
ok "a2l_check.py reports a wrong address, a missing field, a wrong type, unbalanced blocks, an /include, a wrong conversion" checker_can_fail

# The offsets in the A2L are the host's; the file calib --a2l-check writes compiles with the
# target compiler only if they are its own, and names a field that is not.
offsets_checked() {
    "$H/calib" --a2l-check "$T/chk.c" >/dev/null || return 1
    # shellcheck disable=SC2086
    arm-none-eabi-gcc $TGT_FLAGS -c "$T/chk.c" -o "$T/chk.o" || return 1
    sed 's/(offsetof(obs_calib_t, est.m0) == \([0-9]*\)u/(offsetof(obs_calib_t, est.m0) == 4\1u/' \
        "$T/chk.c" >"$T/chk_bad.c"
    cmp -s "$T/chk.c" "$T/chk_bad.c" && { echo "no est.m0 line"; return 1; }
    # shellcheck disable=SC2086
    arm-none-eabi-gcc $TGT_FLAGS -c "$T/chk_bad.c" -o "$T/chk_bad.o" 2>"$T/err" &&
        { echo "a wrong offset compiled"; return 1; }
    grep -q "a2l_off_calib_est_m0" "$T/err" || { cat "$T/err"; return 1; }
}
ok "calib --a2l-check: the target compiler accepts the A2L's offsets, refuses a wrong one by name" offsets_checked

# A symbols file by hand. obs_output_t: id_q15, iq_q15 at 0 and 2, then 4-byte fields from 4:
# tm 4, wm 8, ww 12, dwm 16, tw 20, tas 24, fx 28, fzf 32, fzr 36, ax 40, vx 44, status 48.
# obs_calib_t: version 0, size 4, acf_k0 8, fzf_k0 16, lin[0].k1 24. Sizes: obs_output_t 18 x 4 =
# 72 (0x48), obs_calib_t and est_state_t as the target's size probe (the check file) has them.
calib_size=$(sed -n 's/.*sizeof(obs_calib_t) == \([0-9]*\)u.*/\1/p' "$T/chk.c")
est_size=$(sed -n 's/.*sizeof(est_state_t) == \([0-9]*\)u.*/\1/p' "$T/chk.c")
printf '00001000 %08x R obs_calib\n20000100 00000048 B xcp_view\n20000400 %08x B xcp_cal_work\n' \
    "$calib_size" "$calib_size" >"$T/hand.nm"
printf '00002000 00000004 R xcp_epk\n20001000 %08x b est\n         U hal_init\n' "$est_size" >>"$T/hand.nm"
by_hand() {
    "$H/calib" --a2l "$T/hand.a2l" --symbols "$T/hand.nm" --epk "EVO" >/dev/null || return 1
    for want in "vx_mps 2000012C" "Tm_Nm 20000104" "iq_A 20000102" "flags 20000130"; do
        set -- $want
        awk -v n="$1" '$2 == "MEASUREMENT" && $3 == n { on = 1 } on && $1 == "ECU_ADDRESS" { print $2; exit }' \
            "$T/hand.a2l" | grep -qx "0x$2" || { echo "MEASUREMENT $1 not at 0x$2"; return 1; }
    done
    for want in "version 20000400" "acf_k0 20000408" "lin.ax.k1 20000418"; do
        set -- $want
        awk -v n="$1" '$2 == "CHARACTERISTIC" && $3 == n { getline; print $2; exit }' "$T/hand.a2l" |
            grep -qx "0x$2" || { echo "CHARACTERISTIC $1 not at 0x$2"; return 1; }
    done
    grep -q '^      EPK "EVO"$' "$T/hand.a2l" && grep -q '^      ADDR_EPK 0x00002000$' "$T/hand.a2l" &&
        grep -q 'page 0 reference at obs_calib 0x00001000' "$T/hand.a2l" &&
        grep -q '^        DATA RAM INTERN 0x20000400 ' "$T/hand.a2l"
}
ok "a symbols file by hand: the addresses derived by hand" by_hand

refuses() {   # refuses WHAT_STDERR_SAYS: calib --a2l on $T/bad.nm exits 2 saying it
    "$H/calib" --a2l "$T/x.a2l" --symbols "$T/bad.nm" --epk E >/dev/null 2>"$T/err" &&
        { echo "accepted"; return 1; }
    [ $? -eq 2 ] && grep -q "$1" "$T/err" || { cat "$T/err"; return 1; }
    [ ! -e "$T/x.a2l" ] || { echo "wrote an A2L"; return 1; }
}
bad_symbols() {
    grep -v ' xcp_cal_work$' "$T/hand.nm" >"$T/bad.nm"
    refuses "bad.nm: symbol xcp_cal_work (the working page, an obs_calib_t) missing" || return 1
    sed 's/^20000100 00000048 B xcp_view/20000100 00000044 B xcp_view/' "$T/hand.nm" >"$T/bad.nm"
    refuses "bad.nm:2: xcp_view: 68 bytes, the outputs' view, an obs_output_t has 72" || return 1
    { cat "$T/hand.nm"; echo "20002000 00000358 b est"; } >"$T/bad.nm"
    refuses "bad.nm:7: est: defined twice" || return 1
}
ok "calib --a2l refuses a missing symbol, a wrong size, an ambiguous one (FILE:LINE: symbol: why, exit 2)" bad_symbols

# Each board's image: checked as the probe once it has the XCP slave, else make a2l says so.
for b in qemu_mps2_an386 nucleo_g474re; do
    board() {
        elf=$BUILD/$b/$b.elf
        arm-none-eabi-nm -S "$elf" >"$T/$b.nm"
        if ! grep -q ' xcp_view$' "$T/$b.nm"; then
            make -s BUILD="$BUILD" "a2l-$b" >"$T/say" || return 1
            grep -q "a2l: $b: the image has no XCP slave (no symbol xcp_view): no A2L written" "$T/say" &&
                [ ! -e "$BUILD/$b/ev_observer.a2l" ] || { cat "$T/say"; return 1; }
            return 0
        fi
        arm-none-eabi-readelf --debug-dump=info "$elf" >"$T/$b.dwarf"
        expect "$(epk_of "$elf" "$T/$b.nm")"
        python3 $CHECK "$BUILD/$b/ev_observer.a2l" "$T/$b.nm" "$T/$b.dwarf" "$T/cols" "$T/expect"
    }
    ok "$b: the image's A2L passes (or make a2l says the image has no XCP slave yet)" board
    grep -q ' xcp_view$' "$T/$b.nm" || echo "  $b: no XCP slave in the image yet: no A2L"
done

finish
