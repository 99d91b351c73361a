# One drive of make run, run-slip, run-cycles and run-scenario (mk/run.mk): a recording made by
# PRODUCER (build/host/plant or scenario), replayed into DIR/estimates.csv (replay --compare)
# and, given a TITLE, reported into DIR/report.html and summed up on one screen in
# DIR/summary.txt, where DIR is the recording's folder.
#
#   BUILD=build EVERY=100 KEEP=0 QUIET=0 sh mk/drive.sh REC TITLE PARAMS_OPTION PRODUCER [OPTION...]
#
# The recording (REC, e.g. build/run/plant.bin; 310 MB for the 299 s built-in profile) is written
# only with KEEP=1; then replay and report read it. Otherwise it never reaches the disk: the
# producer writes the binary format to a pipe (--out -.bin, its frame count in the header) and
# runs once for each reader: replay, then report. One run feeding both at once cannot work:
# report reads the estimates CSV in step with the recording, so it would have to wait for
# replay's output while replay waits for the same stream. The producers are deterministic, so
# both runs give the same bytes (tests/sh/run_stream.sh checks a pipe against a file).
#
# Each step's output goes to a log in DIR: PRODUCER.txt (plant.txt or scenario.txt: its summary
# or error, stderr) and replay.txt (the compare tables). Given a TITLE, report.txt has all the
# tables: the producer's and replay's logs, then report's (the paper's table, the real-drive
# estimates, estscore's metrics); summary.txt has report --summary's screen (the car, the
# drive, the params, estscore's metrics), replay's fixed point vs double line and where the
# files are, and is all that is shown (unless QUIET=1). Without a TITLE (run-scenario) the
# producer's log and replay's tables are shown, on the streams they were written to, as on any
# failure, so that the output does not interleave. The readers' errors go to stderr directly.
# A failing producer or reader fails
# the drive with its status: the reader's first, as a producer that fails makes its reader fail
# too (a stream short of its frame count), and a reader that fails stops the producer (SIGPIPE).
# $popt and $pargs are split into words on purpose (options, and paths without spaces):
# shellcheck disable=SC2086
set -u
rec=$1 title=$2 popt=$3 prod=$4
shift 4
pargs=$*
host=${BUILD:-build}/host
dir=$(dirname "$rec")
keep=${KEEP:-0}
quiet=${QUIET:-0}
plog=$dir/$prod.txt
mkdir -p "$dir" || exit 1

# show LOG: a step's log, unless QUIET=1.
show() { [ "$quiet" = 1 ] || cat "$1"; }

# produce OUT: the producer writes the recording to OUT; its summary to $plog.
produce() {
    "$host/$prod" $popt $pargs --out "$1" 2>"$plog" 3>&-
}

# read_rec LOG READER...: the reader (its recording option given as $src) with its stdout
# appended to LOG, on the file (KEEP=1) or on a fresh producer run through a pipe. POSIX sh has no
# pipefail: the producer's status (ps) comes back through fd 3 of the command substitution.
ps=0
read_rec() {
    log=$1
    shift
    if [ "$keep" = 1 ]; then
        "$@" >>"$log"
        return
    fi
    ps=$( { { produce -.bin; echo $? >&3; } | "$@" >>"$log" 3>&-; } 3>&1 )
    rs=$?
    [ "$rs" = 0 ] || return "$rs"
    [ "$ps" = 0 ] || echo "$prod: exit status $ps (see $plog)" >&2
    return "$ps"
}

if [ "$keep" = 1 ]; then
    src=$rec
    produce "$rec" || { st=$?; show "$plog" >&2; exit "$st"; }
else
    src=-
    rm -f "$rec"
fi
rm -f "$dir/summary.txt"
: >"$dir/replay.txt"
read_rec "$dir/replay.txt" "$host/replay" $popt --in "$src" --out "$dir/estimates.csv" \
    --every "${EVERY:-100}" --compare
st=$?
if [ "$st" != 0 ] || [ -z "$title" ]; then
    show "$plog" >&2
    show "$dir/replay.txt"
    exit "$st"
fi
cat "$plog" "$dir/replay.txt" >"$dir/report.txt" || exit 1
read_rec "$dir/report.txt" "$host/report" $popt --rec "$src" --est "$dir/estimates.csv" \
    --title "$title" --out "$dir/report.html" --summary "$dir/summary.txt"
st=$?
if [ "$st" != 0 ]; then
    [ "$ps" = 0 ] || show "$plog" >&2
    show "$dir/report.txt"
    exit "$st"
fi
{
    grep '^fixed point vs double reference:' "$dir/replay.txt"
    echo "files:      $dir/estimates.csv (every ${EVERY:-100} samples), $dir/report.html (plots),"
    echo "            $dir/report.txt (every table)"
} >>"$dir/summary.txt" || exit 1
show "$dir/summary.txt"
exit 0
