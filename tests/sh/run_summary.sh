# make run's screen (mk/drive.sh, build/run/summary.txt) on a real drive (real_drive.params) of
# the first DUR s of the FTP-75: at most 32 lines, and every figure in it is what the full
# tables (report.txt) and the tools say on the same files: estscore's lines from
# build/host/estscore run on the same plant stream and estimates, the fixed point vs double line
# the worst number of replay's compare table, the car's mass the params file's.
. tests/sh/lib.sh

P=$H/plant
FTP=$SHARED/cycles/ftp75_coldstart_0_505_mps.csv
DRV=host_sim/sim/real_drive.params

for t in plant replay report estscore; do
    if [ ! -x "$H/$t" ]; then
        skip "run summary" "build/host/$t not built (make all)"
        finish
        exit
    fi
done
if [ ! -f "$FTP" ]; then
    skip "run summary" "$FTP missing (SHARED=$SHARED)"
    finish
    exit
fi
DUR=125   # past 120 s, so that the mass and grade metrics have rows
D=$T/run
KEEP=0 EVERY=100 BUILD=$BUILD sh mk/drive.sh "$D/plant.bin" "a title" "--params $DRV" \
    plant --cycle "$FTP" --duration $DUR >"$T/screen" 2>"$T/err"
st=$?

shown() {
    [ "$st" = 0 ] || { cat "$T/err"; return 1; }
    n=$(wc -l <"$T/screen")
    [ "$n" -le 32 ] || { echo "$n lines"; return 1; }
    cmp "$T/screen" "$D/summary.txt" && [ ! -s "$T/err" ] || return 1
    head -n 1 "$T/screen" | grep -qx 'a title' || return 1
    for f in estimates.csv report.html report.txt; do
        [ -s "$D/$f" ] && grep -q "$D/$f" "$T/screen" || { echo "$f"; return 1; }
    done
}
ok "the screen: at most 32 lines, the title, where the files are, nothing on stderr" shown

# block FILE: its estscore lines, from "  estscore: N rows" to "  estscore: N pass, N fail"
block() {
    sed -n '/^  estscore: [0-9]* rows/,/^  estscore: [0-9]* pass/p' "$1"
}
same_score() {
    "$P" --params "$DRV" --cycle "$FTP" --duration $DUR --out -.bin 2>/dev/null |
        "$H/estscore" --params "$DRV" --rec - --est "$D/estimates.csv" | sed 's/^/  /' >"$T/want"
    # every metric has its rows but the magnet's (no magnet_C estimate yet)
    [ "$(wc -l <"$T/want")" -eq 18 ] && ! grep -v '^  magnet_rms' "$T/want" | grep -q 'n/a' ||
        { cat "$T/want"; return 1; }
    block "$T/screen" | cmp - "$T/want" || return 1
    block "$D/report.txt" | cmp - "$T/want"
}
ok "its metrics are estscore's on the same recording and estimates, as in report.txt" same_score

# the worst "max err %FS" of replay's compare table, with its signal and verdict
same_compare() {
    awk '/^compare: /{ on = 1; next } on && /^  status bits/{ exit }
         on && $NF ~ /^[0-9.]+$/ && $(NF - 2) ~ /e[-+]/ {
             if ($(NF - 2) + 0 > w) { w = $(NF - 2) + 0; s = $1; t = $NF }
         }
         END { printf "max %.3e %%FS (%s at t = %.3f s), target 0.01 %%FS  %s\n", w, s, t,
               w <= 0.01 ? "PASS" : "FAIL" }' "$D/report.txt" >"$T/want"
    grep '^fixed point vs double reference: ' "$T/screen" | sed 's/^[^:]*: //' | cmp - "$T/want"
}
ok "its fixed point vs double line is the worst of replay's compare table in report.txt" same_compare

same_car() {
    m0=$(sed -n 's/^P(vehicle, mass_kg, *\([0-9.]*\),.*/\1/p' host_sim/model/params_keys.def)
    m=$(awk -F= -v m0="$m0" '$1 ~ /^payload_kg/ { printf "%.1f", m0 + $2 }' "$DRV")
    [ -n "$m0" ] && [ -n "$m" ] || { echo "no mass in the params"; return 1; }
    grep -q "^car: *$m kg" "$T/screen" &&
        grep -q 'load.payload_kg = 217.5 kg' "$T/screen" &&
        grep -q '^plant: .* samples' "$D/report.txt"
}
ok "its car is the params file's, its params lines name what the file sets" same_car
finish
