# drivegen (make score's random drives): a seed gives the same bytes every time and another seed
# other bytes; the params it writes load (calib accepts them, within the ranges: eta
# 0.92-0.96, hills every 600-1 500 m, brake_blending = 1), the plant drives the cycle, and the
# cycle brakes (speed falling) at least 40 % of its time; bad input exits 2.
. tests/sh/lib.sh

G=$H/drivegen
if [ ! -x "$G" ] || [ ! -x "$H/calib" ]; then
    skip "drivegen" "build/host/drivegen not built (make all)"
    finish
    exit
fi
for s in 1 2 7; do
    "$G" --seed $s --params "$T/a$s.params" --cycle "$T/a$s.csv" 2>/dev/null
    "$G" --seed $s --params "$T/b$s.params" --cycle "$T/b$s.csv" 2>/dev/null
done
ok "the same seed, the same drive" sh -c "cmp '$T/a7.params' '$T/b7.params' && cmp '$T/a7.csv' '$T/b7.csv'"
ok "another seed, another drive" sh -c "! cmp -s '$T/a1.csv' '$T/a2.csv' && ! cmp -s '$T/a1.params' '$T/a2.params'"
for k in city paper suv van; do
    "$G" --seed 3 --class $k --params "$T/$k.params" --cycle "$T/$k.csv" 2>/dev/null
    ok "$k: calib accepts its params" "$H/calib" --params "$T/$k.params"
    ok "$k: eta in 0.92-0.96, hills every 600-1500 m, blending on" awk -F' = ' '
        $1 == "efficiency" { e = $2 } $1 == "grade_period_m" { g = $2 } $1 == "brake_blending" { b = $2 }
        END { exit !(e >= 0.92 && e <= 0.96 && g >= 600 && g <= 1500 && b == 1) }' "$T/$k.params"
    ok "$k: the speed falls at least 40 % of the cycle's time" awk -F, '
        NR > 2 { n++; if ($2 < v) d++ } NR > 1 { v = $2 } END { exit !(d >= 0.4 * n) }' "$T/$k.csv"
done
ok "the plant drives a generated cycle" "$H/plant" --params "$T/van.params" --cycle "$T/van.csv" --duration 20 --bench
"$G" --seed x --params "$T/x.params" --cycle "$T/x.csv" 2>"$T/err"
ok "a bad seed exits 2" test $? = 2
ok "... saying why" grep -q 'drivegen: --seed: x: not a whole number' "$T/err"
"$G" --seed 1 --class truck --params "$T/x.params" --cycle "$T/x.csv" 2>"$T/err"
ok "an unknown class exits 2" test $? = 2
finish
