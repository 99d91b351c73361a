# estscore (issue 9's target metrics) on a tiny synthetic pair whose every metric is worked out
# by hand: a 1 kHz recording of 130 s at a steady 10 m/s (1000 kg, flat, 100 N of friction brake
# for the first 10 s) and an estimates row every second with known errors; and bad input exits 2.
. tests/sh/lib.sh

S=$H/estscore
if [ ! -x "$S" ]; then
    skip "estscore" "build/host/estscore not built (make all)"
    finish
    exit
fi
printf '[sensing]\npwm_hz = 1000\n' >"$T/p.params"
awk 'BEGIN {
    print "t_s,ia_A,ib_A,theta_m_rad,vx_mps,Fx_N,Fzf_N,Fzr_N,ax_mps2,mass_kg,grade_rad,Fbrake_N,slip"
    for (k = 0; k <= 130000; k++)
        printf "%.3f,0,0,0,10,0,4905,4905,0,1000,0,%d,0\n", k / 1000, k < 10000 ? 100 : 0
}' >"$T/rec.csv"
# vx +0.1 (distance +1 %), mass +2 % (within 3 % after 120 s, not 1.5 % at the end), grade
# +0.01 rad (0.573 deg), Fzf +1 % of m g = +98.1 N at every row (max 1 % passes, RMS 1 % fails),
# Fzr -0.4 % of m g = -39.24 N, brake 90 N for 100 N (RMS 10 % of the 100 N peak), ax +0.02
awk 'BEGIN {
    print "t_s,vx_mps,Fx_N,Fzf_N,Fzr_N,ax_mps2,flags,mass_kg,grade_rad,Fbrake_N"
    for (s = 0; s <= 130; s++)
        printf "%d,10.1,0,5003.1,4865.76,0.02,0x00000000,1020,0.01,%d\n", s, s < 10 ? 90 : 0
}' >"$T/est.csv"

# metric NAME VALUE VERDICT: the line of NAME has VALUE (to 4 decimals) and VERDICT
metric() {
    awk -v n="$1" -v v="$2" -v r="$3" '$1 == n { f = 1; if ($2 + 0 != v + 0 || !index($0, ")  " r)) bad = 1 }
        END { if (!f || bad) { print "want " n " " v " " r; exit 1 } }' "$T/out.txt"
}
hand_run() {
    "$S" --params "$T/p.params" --rec "$T/rec.csv" --est "$T/est.csv" >"$T/out.txt" || return 1
    cat "$T/out.txt"
    metric vx_max_err 0.1000 PASS && metric distance_err 1.0000 FAIL &&
    metric mass_max_err_after_120s 2.0000 PASS && metric mass_err_end 2.0000 FAIL &&
    metric grade_rms_after_120s 0.5730 FAIL && metric fbrake_rms_of_peak 10.0000 FAIL &&
    metric fzf_max_err 1.0000 PASS && metric fzf_rms_err 1.0000 FAIL &&
    metric fzr_max_err 0.4000 PASS && metric fzr_rms_err 0.4000 PASS &&
    metric fx_rms_err 0.0000 PASS && metric ax_rms_err 0.0200 PASS &&
    metric invalid_rows 0.0000 PASS && grep -q '^estscore: 8 pass, 5 fail$' "$T/out.txt"
}
ok "estscore: every metric of a hand-worked pair" hand_run

# The estimates say they are invalid (OBS_ST_INVALID, a fault latched) from 100 s on: 31 of the
# 131 rows, 23.6641 %, a FAIL at the first of them (the plant injects no fault).
invalid_run() {
    awk -F, 'NR > 1 && $1 >= 100 { $7 = "0x80000800" } { print }' OFS=, "$T/est.csv" >"$T/inv.csv"
    "$S" --params "$T/p.params" --rec "$T/rec.csv" --est "$T/inv.csv" >"$T/out.txt" || return 1
    metric invalid_rows 23.6641 FAIL && grep -q '^invalid_rows .*FAIL  at 100.00 s$' "$T/out.txt"
}
ok "estscore: the rows flagged invalid, and the first of them" invalid_run

# Tm and the magnet (issue 22) on the same drive, with those columns: Tm 200 N m for the first
# 65 rows (est +1.5 %: the median above 30 % of the maximum torque), 50 N m after (below it,
# exact); the magnet 100 degC, est +5 K (RMS 5 K after 60 s, above 30 % of the top speed). The
# maximum torque is the MTPA torque at 600 A of the default motor, worked out here.
printf '[sensing]\npwm_hz = 1000\n[plant]\ncurrent_bw_hz = 100\n[driver]\nrate_hz = 1000\n' >"$T/pm.params"
awk -F, 'NR == 1 { print $0 ",Tm_Nm,magnet_C"; next } { printf "%s,%d,100\n", $0, $1 < 65 ? 200 : 50 }' \
    "$T/rec.csv" >"$T/recm.csv"
awk -F, 'NR == 1 { print $0 ",Tm_Nm,magnet_C"; next } { printf "%s,%g,105\n", $0, $1 < 65 ? 203 : 50 }' \
    "$T/est.csv" >"$T/estm.csv"
tm_run() {
    "$S" --params "$T/pm.params" --rec "$T/recm.csv" --est "$T/estm.csv" >"$T/out.txt" || return 1
    rms=$(awk 'BEGIN { l = 0.071; dl = 0.29e-3 - 0.17e-3; i = 600
        id = (l - sqrt(l * l + 8 * dl * dl * i * i)) / (4 * dl); iq = sqrt(i * i - id * id)
        t = 6 * iq * (l - dl * id); printf "%.4f", 100 * 3 / t * sqrt(65 / 131) }')
    metric tm_median_err_above_30pct 1.5000 FAIL && metric tm_rms_err_of_max "$rms" PASS &&
    metric magnet_rms_after_60s 5.0000 PASS && metric vx_max_err 0.1000 PASS
}
ok "estscore: Tm and the magnet's temperature of a hand-worked pair" tm_run
nomotor_run() {   # without the columns (above): n/a, neither pass nor fail
    "$S" --params "$T/p.params" --rec "$T/rec.csv" --est "$T/est.csv" >"$T/out.txt" &&
        metric tm_median_err_above_30pct 0 n/a && metric magnet_rms_after_60s 0 n/a
}
ok "estscore: Tm and the magnet n/a without their columns" nomotor_run

bad_run() {
    { cat "$T/est.csv"; echo "4,10.1,0,5003.1,4865.76,0.02,0x00000000,1020,0.01,0"; } >"$T/bad.csv"
    "$S" --params "$T/p.params" --rec "$T/rec.csv" --est "$T/bad.csv" >"$T/o" 2>"$T/e"
    [ $? -eq 2 ] && grep -q 'bad.csv:133: t_s: 4 has no sample' "$T/e" && [ ! -s "$T/o" ]
}
ok "estscore: an estimates row back in time: FILE:LINE, exit 2" bad_run

nocol_run() {
    cut -d, -f1-9 "$T/est.csv" >"$T/nofb.csv"
    "$S" --params "$T/p.params" --rec "$T/rec.csv" --est "$T/nofb.csv" >"$T/o" 2>"$T/e"
    [ $? -eq 2 ] && grep -q 'nofb.csv: no column Fbrake_N' "$T/e"
}
ok "estscore: estimates without Fbrake_N: exit 2" nocol_run
finish
