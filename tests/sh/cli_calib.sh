# The calibration compiler's command line: tables, bad input (exit 2, FILE:LINE: key: why),
# and the generated C source (compiles; never left half-written).
. tests/sh/lib.sh
C=$H/calib

# bad NAME TEXT WANT: a params file with TEXT makes calib exit 2 with stderr starting
# "FILE:WANT" (WANT = "LINE: key:"), and --out-c leaves no file behind.
bad() {
    printf "$2" >"$T/$1.ini"
    rm -f "$T/$1.c" "$T/$1.c.tmp"
    "$C" --params "$T/$1.ini" --out-c "$T/$1.c" >"$T/$1.out" 2>"$T/$1.err"
    rc=$?
    [ "$rc" -eq 2 ] || { echo "exit $rc, want 2"; cat "$T/$1.err"; return 1; }
    head -n 1 "$T/$1.err" | grep -qF "$T/$1.ini:$3" || { echo "want $T/$1.ini:$3"; cat "$T/$1.err"; return 1; }
    [ ! -e "$T/$1.c" ] && [ ! -e "$T/$1.c.tmp" ] || { echo "output left behind"; return 1; }
}

summary_has_hand_numbers() {
    "$C" >"$T/sum.txt" || return 1
    grep -q '^  delta-m  = *246\.50 kg ' "$T/sum.txt" && grep -q '^  kair     = *0\.47329 kg/m ' "$T/sum.txt"
}

# One table row per key of the params table, one per signal.
keys_table() {
    "$C" --keys >"$T/keys.md" || return 1
    grep -q '^| motor | poles | - | 8 | \[2, 64\], even |' "$T/keys.md" || return 1
    [ "$(grep -c '^| vehicle |' "$T/keys.md")" -eq 16 ]
}
signals_table() {
    "$C" --signals >"$T/sig.md" || return 1
    grep -q '^| Tm | Tm_Nm | N m | Q31 |' "$T/sig.md" && grep -q '^| id | id_A | A | Q15 |' "$T/sig.md" || return 1
    [ "$(grep -c '^| ' "$T/sig.md")" -eq 19 ]   # header + 13 signals + mass, grade, brake, flux, magnet
}

stdin_error() {
    printf '[vehicle]\nmass_kg = 1.5kg\n' | "$C" --params - 2>"$T/stdin.err"
    [ $? -eq 2 ] && grep -q '^<stdin>:2: mass_kg: ' "$T/stdin.err"
}

unknown_option() {
    "$C" --bogus 2>"$T/opt.err"
    [ $? -eq 2 ]
}

out_c_written() {
    printf '[vehicle]\nmass_kg = 1600\n' >"$T/good.ini"
    "$C" --params "$T/good.ini" --out-c "$T/calib_out.c" >/dev/null || return 1
    [ -s "$T/calib_out.c" ] && grep -q 'obs_calib' "$T/calib_out.c" || return 1
    for f in "$T"/calib_out.c.tmp*; do [ ! -e "$f" ] || { echo "left behind: $f"; return 1; }; done
}

# "-" is stdout, as for every other tool: the same bytes as the file, no summary after them, and
# no file named "-" (run in $T, where it would appear).
out_c_stdout() {
    out_c_written || return 1
    (cd "$T" && "$OLDPWD/$C" --params good.ini --out-c - >stdout.c) || return 1
    [ ! -e "$T/-" ] || { echo "a file named - was written"; return 1; }
    cmp "$T/stdout.c" "$T/calib_out.c"
}

host_compiles() {
    gcc -std=c99 -Wall -Wextra -Werror -Ifirmware -Ifirmware/comm -c "$T/calib_out.c" -o "$T/calib_host.o"
}
arm_compiles() {
    arm-none-eabi-gcc -std=c99 -mcpu=cortex-m4 -mthumb -Wall -Wextra -Werror -Ifirmware -Ifirmware/comm \
        -c "$T/calib_out.c" -o "$T/calib_arm.o"
}

ok "calib summary: delta-m and kair of the defaults" summary_has_hand_numbers
ok "calib --keys: the params key table" keys_table
ok "calib --signals: the signal table" signals_table
ok "calib: unknown key" bad unknown_key '[vehicle]\nmass = 1\n' '2: mass: '
ok "calib: unknown section" bad unknown_section '\n[gearbox]\n' '2: [gearbox]: '
ok "calib: trailing garbage" bad garbage '[vehicle]\n\n\nmass_kg = 1.5kg\n' '4: mass_kg: '
ok "calib: odd poles" bad odd_poles '[motor]\npoles = 7  # odd\n' '2: poles: '
ok "calib: efficiency > 1" bad eta '[vehicle]\nefficiency = 1.2\n' '2: efficiency: '
ok "calib: wheelbase 0, at the key set last" bad wheelbase \
    '[vehicle]\ncg_to_rear_axle_m = 0\n# x\ncg_to_front_axle_m = 0\n' '4: cg_to_front_axle_m: '
ok "calib: duplicate key" bad dup '[sensing]\npwm_hz = 20000\npwm_hz = 10000\n' '3: pwm_hz: '
# an error found by calibgen_build, reported at the line that set the key
ok "calib: calibration error at its params line" bad pll_fast \
    '[observer]\n\nspeed_bandwidth_hz = 1000\n' '3: observer.speed_bandwidth_hz: '
ok "calib: an XCP identifier among the messages'" bad xcp_in_msgs '[can]\nbase_id = 928\nxcp_cmd_id = 930\n' '3: can.xcp_cmd_id: '
ok "calib: the XCP identifiers equal" bad xcp_same '[can]\nxcp_res_id = 2032\n' '2: can.xcp_res_id: '
ok "calib: missing file" sh -c "\"$C\" --params \"$T/none.ini\" 2>\"$T/none.err\"; [ \$? -eq 2 ] && grep -q '^$T/none.ini:0: ' \"$T/none.err\""
ok "calib: error on stdin" stdin_error
ok "calib: unknown option exits 2" unknown_option
ok "calib --out-c writes the file, no temp left" out_c_written
ok "calib --out-c - writes the same C to stdout, and no file named -" out_c_stdout
ok "calib --out-c output compiles (host gcc)" host_compiles
if command -v arm-none-eabi-gcc >/dev/null 2>&1; then
    ok "calib --out-c output compiles (arm-none-eabi-gcc)" arm_compiles
else
    skip "calib --out-c output compiles (arm-none-eabi-gcc)" "apt-get install gcc-arm-none-eabi"
fi
finish
