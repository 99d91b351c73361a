# make score's drives (mk/score.mk), each recorded once by the plant and replayed twice: with
# the params as they are (the blending known: `[estimator] brake_blending = 1` and the car's
# true regeneration limits) and with brake_blending = 0 (unknown: the defaults), each scored by
# estscore into DIR/NAME/{known,unknown}.txt and shown prefixed "NAME known: ". A last table
# has each drive's verdicts; the status is 1 if a drive could not run (a target missed is a
# FAIL line, not an error).
#
#   BUILD=build EVERY=20 KEEP=0 sh mk/score.sh DIR NAME PARAMS PLANT_ARGS [NAME PARAMS ARGS]...
#
# PLANT_ARGS is one word of plant options: --builtin or --cycle=FILE (split at its first =).
# shellcheck disable=SC2086
set -u
host=${BUILD:-build}/host
out=$1
shift
mkdir -p "$out" || exit 1
: >"$out/table.txt"

# one NAME PARAMS ARGS: record, replay known and unknown, score both.
one() {
    n=$1 p=$2 a=$3 d=$out/$1
    mkdir -p "$d" || return 1
    echo "  SCORE   $n -> $d"
    grep -q '^brake_blending *= *1' "$p" || { echo "score: $p: brake_blending = 1 missing" >&2; return 1; }
    # the copy lives in $d: a file it names (flux_map) by its path from the original's folder
    pd=$(cd "$(dirname "$p")" && pwd) || return 1
    sed -e 's/^brake_blending *= *1/brake_blending = 0/' \
        -e "s|^flux_map *= *\([^/ ][^ ]*\)|flux_map = $pd/\1|" "$p" >"$d/unknown.params" || return 1
    "$host/plant" --params "$p" $(echo "$a" | sed 's/=/ /') --out "$d/plant.bin" 2>"$d/plant.txt" ||
        { echo "score: $n: plant failed (see $d/plant.txt)"; return 1; }
    for b in known unknown; do
        bp=$p
        [ "$b" = known ] || bp=$d/unknown.params
        "$host/replay" --params "$bp" --in "$d/plant.bin" --out "$d/$b.csv" --every "${EVERY:-20}" &&
            "$host/estscore" --params "$bp" --rec "$d/plant.bin" --est "$d/$b.csv" >"$d/$b.txt" ||
            { echo "score: $n $b failed (see $d)"; return 1; }
        sed "s|^|$n $b: |" "$d/$b.txt"
        printf '%-26s %-8s %s\n' "$n" "$b" \
            "$(awk '/ FAIL( |$)/ { f = f " " $1 } END { print (f == "" ? "all PASS" : "FAIL:" f) }' "$d/$b.txt")" \
            >>"$out/table.txt"
    done
    [ "${KEEP:-0}" = 1 ] || rm -f "$d/plant.bin"
}

while [ $# -ge 3 ]; do
    one "$1" "$2" "$3" || exit 1
    shift 3
done
echo "score: the targets per drive and blending ($out/table.txt)"
cat "$out/table.txt"
