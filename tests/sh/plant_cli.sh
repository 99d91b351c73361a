# plant, report and sweep from the command line: a short plant run gives a recording that
# replay and report read (truth columns paired with the estimates), the plant tracks the
# cycle, and each kind of bad input exits 2 with a FILE:LINE message and leaves no output.
. tests/sh/lib.sh

P=$H/plant
FTP=$SHARED/cycles/ftp75_coldstart_0_505_mps.csv

if [ ! -x "$P" ] || [ ! -x "$H/report" ] || [ ! -x "$H/sweep" ] || [ ! -x "$H/replay" ]; then
    skip "plant" "build/host/plant, report, sweep or replay not built (make all)"
    finish
    exit
fi
if [ ! -f "$FTP" ]; then
    skip "plant" "$FTP missing (SHARED=$SHARED)"
    finish
    exit
fi

# the first 30 s of the cold start: a stop, the first hill (to 9.9 m/s) and back
short_run() {
    "$P" --cycle "$FTP" --duration 30 --out "$T/short.bin" 2>"$T/plant.err" || { cat "$T/plant.err"; return 1; }
    [ -s "$T/short.bin" ] || return 1
    # within 2 mph of the cycle, and the energy balance closes
    awk '/tracking max/ { for (i = 1; i <= NF; i++) if ($i == "m/s") { v = $(i - 1) } }
         END { if (!(v + 0 < 0.894)) { print "tracking " v; exit 1 } }' "$T/plant.err" || return 1
    grep -q 'balance residual' "$T/plant.err"
}
ok "plant: 30 s of FTP-75 -> binary recording, tracks within 2 mph" short_run

replay_run() {
    "$H/replay" --in "$T/short.bin" --out "$T/est.csv" --every 100 --compare >"$T/cmp" || return 1
    for s in Tas_Nm Fx_N Fzf_N Fzr_N ax_mps2 vx_mps; do
        grep -q "^  $s " "$T/cmp" || { echo "no $s"; cat "$T/cmp"; return 1; }
    done
    grep -q "against the recording's truth" "$T/cmp"
}
ok "replay --compare pairs the plant's truth columns" replay_run

report_run() {
    "$H/report" --rec "$T/short.bin" --out "$T/r.html" >"$T/table" || return 1
    for s in Tas_Nm Fx_N Fzf_N Fzr_N vx_mps ax_mps2; do
        grep -q "^  $s " "$T/table" || { echo "no $s"; cat "$T/table"; return 1; }
    done
    # Figs. 9, 10 (4 panels), 11 (6 panels + 6 error strips)
    [ "$(grep -c '<svg' "$T/r.html")" -eq 17 ] || { echo "svg count $(grep -c '<svg' "$T/r.html")"; return 1; }
    grep -q '</html>' "$T/r.html"
}
ok "report: error table for the six signals and an HTML page with 17 plots" report_run

# --est: the estimators' columns (here made up: constant 1500 kg, 0.01 rad, 0 N) against the
# truth, by name; an estimates CSV without them skips their plots.
est_run() {
    # the replay's last five columns are mass_kg, grade_rad, Fbrake_N, flux_Wb, magnet_C: the
    # first three made up here
    awk -F, -v OFS=, '/^#/ || !h { print; h = 1; next } { $(NF - 4) = 1500; $(NF - 3) = 0.01; $(NF - 2) = 0; print }' \
        "$T/est.csv" >"$T/est3.csv"
    "$H/report" --rec "$T/short.bin" --est "$T/est3.csv" --out "$T/r3.html" >"$T/t3" || return 1
    # the paper's car is 1450 kg and the road flat: errors +50 kg and 0.573 deg at every row
    grep -q '^  mass_kg    kg   *50 ' "$T/t3" || { cat "$T/t3"; return 1; }
    grep -q '^  grade_rad  deg  *0.573 ' "$T/t3" || { cat "$T/t3"; return 1; }
    [ "$(grep -c '<svg' "$T/r3.html")" -eq 23 ] || { echo "svg count $(grep -c '<svg' "$T/r3.html")"; return 1; }
    cut -d, -f1-15 "$T/est.csv" >"$T/est0.csv"   # t_s, the 13 observer signals, flags
    "$H/report" --rec "$T/short.bin" --est "$T/est0.csv" --out "$T/r4.html" >"$T/t4" || return 1
    grep -q 'mass_kg    skipped: no column mass_kg in the estimates' "$T/t4" || { cat "$T/t4"; return 1; }
    [ "$(grep -c '<svg' "$T/r4.html")" -eq 17 ]
}
ok "report --est: mass, grade, brake force against the truth by name; absent columns skipped" est_run

csv_run() {
    "$P" --cycle "$FTP" --duration 0.01 --out "$T/tiny.csv" 2>/dev/null || return 1
    head -n 3 "$T/tiny.csv" | grep -q 'ia_cnt' || return 1
    # one row per sample: 0.01 s at 20 kHz = 201 samples (both ends)
    [ "$(grep -vc '^#' "$T/tiny.csv")" -eq 202 ] || { echo "rows $(grep -vc '^#' "$T/tiny.csv")"; return 1; }
    head -n 5 "$T/tiny.csv" | grep -q 'Fzf_N' && head -n 5 "$T/tiny.csv" | grep -q 'soc'
}
ok "plant: CSV recording with counts and truth columns" csv_run

sweep_run() {
    mkdir -p "$T/sw"
    "$H/sweep" --out-dir "$T/sw" >"$T/sw.out" || return 1
    for f in fig12 fig13a fig13b fig14 fig15a fig15b fig15c fig16a fig16b fig16c; do
        [ -s "$T/sw/$f.svg" ] || { echo "no $f.svg"; return 1; }
    done
    [ "$(wc -l <"$T/sw/sweep.csv")" -eq 152 ] || { echo "csv rows $(wc -l <"$T/sw/sweep.csv")"; return 1; }
    # the core and the double reference agree within 0.5 % of full scale on every figure
    awk 'NR > 1 && $2 + 0 > 0.5 { print; bad = 1 } END { exit bad }' "$T/sw.out"
}
ok "sweep: Figs. 12-16 as SVG and CSV, core within 0.5 % FS of the reference" sweep_run

# --- bad input: exit 2, a located message, no output file ---------------------------------
expect2() {
    # expect2 PATTERN OUTFILE command...: exit status 2, stderr matching PATTERN, OUTFILE absent
    pat=$1 out=$2
    shift 2
    "$@" 2>"$T/err" >/dev/null
    rc=$?
    [ "$rc" -eq 2 ] || { echo "exit $rc"; cat "$T/err"; return 1; }
    grep -q -- "$pat" "$T/err" || { echo "message:"; cat "$T/err"; return 1; }
    [ ! -e "$out" ] || { echo "$out left behind"; return 1; }
    ls "$(dirname "$out")" | grep -q '\.tmp\.' && { echo "temp file left"; return 1; }
    return 0
}

printf '[plant]\ncurrent_max_a = 2000\n' >"$T/imax.ini"
ok "plant: current limit above the ADC range -> FILE:LINE: key" \
    expect2 "imax.ini:2: plant.current_max_a" "$T/o1.bin" "$P" --params "$T/imax.ini" --cycle "$FTP" --out "$T/o1.bin"

printf '[driver]\nrate_hz = 40000\n' >"$T/rate.ini"
ok "plant: speed loop faster than the PWM -> FILE:LINE: key" \
    expect2 "rate.ini:2: driver.rate_hz" "$T/o2.bin" "$P" --params "$T/rate.ini" --cycle "$FTP" --out "$T/o2.bin"

printf '[battery]\nsoc_init = 1.5\n' >"$T/soc.ini"
ok "plant: SOC out of range -> FILE:LINE" \
    expect2 "soc.ini:2" "$T/o3.bin" "$P" --params "$T/soc.ini" --cycle "$FTP" --out "$T/o3.bin"

printf 'time_s,speed_mps\n0,0\n1,-2\n' >"$T/neg.csv"
ok "plant: a bad cycle -> FILE:LINE" \
    expect2 "neg.csv:3" "$T/o4.bin" "$P" --cycle "$T/neg.csv" --out "$T/o4.bin"

ok "plant: no cycle -> usage, exit 2" expect2 "--cycle" "$T/o5.bin" "$P" --out "$T/o5.bin"
ok "report: a missing recording -> exit 2" \
    expect2 "short.bin" "$T/o6.html" "$H/report" --rec "$T/short.bin.missing" --out "$T/o6.html"
sed '5s/,[^,]*$/,x/' "$T/est3.csv" >"$T/est_bad.csv"
ok "report: a bad estimates CSV -> FILE:LINE: column" \
    expect2 "est_bad.csv:5: magnet_C: 'x' is not a finite number" "$T/o7.html" \
    "$H/report" --rec "$T/short.bin" --est "$T/est_bad.csv" --out "$T/o7.html"

# The grade file: a good one drives, a bad one is FILE:LINE: field: why
printf 'distance_m,grade_pct\n0,0\n20,4\n' >"$T/g.csv"
grade_run() {
    "$P" --cycle "$FTP" --duration 30 --grade "$T/g.csv" --out "$T/g.bin" 2>"$T/g.err" || { cat "$T/g.err"; return 1; }
    grep -q 'work (kWh).* grade 0.0[0-9]*[1-9]' "$T/g.err" || { cat "$T/g.err"; return 1; }
}
ok "plant --grade FILE: the car climbs the file's grade" grade_run
printf 'distance_m,grade_pct\n0,0\n20,x\n' >"$T/gbad.csv"
ok "plant: a bad grade file -> FILE:LINE: field" \
    expect2 "gbad.csv:3: grade_pct: 'x' is not a number" "$T/o8.bin" "$P" --cycle "$FTP" --grade "$T/gbad.csv" --out "$T/o8.bin"
printf '[road]\ngrade_amplitude_pct = 5\n' >"$T/hills.ini"
ok "plant: a grade file and the built-in hills -> FILE:LINE: key" \
    expect2 "hills.ini:2: road.grade_amplitude_pct" "$T/o9.bin" "$P" --params "$T/hills.ini" --cycle "$FTP" --grade "$T/g.csv" --out "$T/o9.bin"

# A stuck brake switch: FTP-75 starts at rest, held by the brake (the switch 1); stuck at 0 from
# 1 s, the recording's switch is 1 before and 0 from then on.
stuck_run() {
    "$P" --cycle "$FTP" --duration 2 --brake-stuck 0@1 --out "$T/stuck.csv" 2>"$T/stuck.err" || { cat "$T/stuck.err"; return 1; }
    awk -F, '/^#/ { next } $1 == "t_s" { for (i = 1; i <= NF; i++) if ($i == "brake") c = i; next }
        { if (($1 < 1.0) != ($c == 1)) bad++; n++ }
        END { if (c == "" || n < 40000 || bad) { print "brake column " c ", " n " rows, " bad + 0 " wrong"; exit 1 } }' "$T/stuck.csv"
}
ok "plant --brake-stuck 0@1: the recording's switch 1 before 1 s (the hold), 0 from then" stuck_run
ok "plant: a bad --brake-stuck -> exit 2" \
    expect2 "--brake-stuck" "$T/o10.bin" "$P" --cycle "$FTP" --brake-stuck 2@1 --out "$T/o10.bin"

# The saturating drive's flux map beside its params is what plant --write-flux-map writes
# (tests/test_plant.c checks its rows by hand); a file it cannot write: exit 1, nothing left.
map_current() {
    "$P" --params host_sim/sim/saturating.params --write-flux-map "$T/map.csv" &&
        cmp "$T/map.csv" host_sim/sim/saturating_map.csv
}
ok "plant --write-flux-map: host_sim/sim/saturating_map.csv is current" map_current
map_unwritable() {
    "$P" --write-flux-map "$T/no/such/dir/map.csv" 2>"$T/m.err"
    [ $? -ne 0 ] && [ -s "$T/m.err" ] && [ ! -e "$T/no/such/dir/map.csv" ]
}
ok "plant --write-flux-map: an unwritable file -> a message, exit status not 0" map_unwritable

# The voltages in every recording; the winding sensor with [thermal] model = 1.
volts_recorded() {
    printf '[thermal]\nmodel = 1\n' >"$T/th.ini"
    "$P" --cycle "$FTP" --duration 1 --out "$T/v.csv" 2>/dev/null &&
        "$P" --params "$T/th.ini" --cycle "$FTP" --duration 1 --out "$T/vt.csv" 2>/dev/null || return 1
    grep -q '^t_s,ia_cnt,ib_cnt,theta_cnt,va_cnt,vb_cnt,vc_cnt,vdc_cnt,id_A' "$T/v.csv" &&
        grep -q '^t_s,ia_cnt,ib_cnt,theta_cnt,va_cnt,vb_cnt,vc_cnt,vdc_cnt,winding_C,id_A' "$T/vt.csv" &&
        grep -q ',flux_Wb,magnet_C,stator_C,plant_flags$' "$T/v.csv"
}
ok "plant: the voltages in every recording, winding_C with [thermal] model = 1" volts_recorded

finish
