# One drive of make run, run-slip, run-cycles and run-scenario (mk/run.mk): a recording made by
# PRODUCER (build/host/plant or scenario), replayed into DIR/estimates.csv (replay --compare)
# and, given a TITLE, reported into DIR/report.html, where DIR is the recording's folder.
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
# or error, stderr), replay.txt and report.txt (the tables, stdout); unless QUIET=1 each is
# shown when its step ends, on the stream it was written to, so that the output does not
# interleave. The readers' errors go to stderr directly. A failing producer or reader fails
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

# read_rec LOG READER...: the reader (its recording option given as $src) with its stdout in
# LOG, on the file (KEEP=1) or on a fresh producer run through a pipe. POSIX sh has no
# pipefail: the producer's status (ps) comes back through fd 3 of the command substitution.
ps=0
read_rec() {
    log=$1
    shift
    if [ "$keep" = 1 ]; then
        "$@" >"$log"
        return
    fi
    ps=$( { { produce -.bin; echo $? >&3; } | "$@" >"$log" 3>&-; } 3>&1 )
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
read_rec "$dir/replay.txt" "$host/replay" $popt --in "$src" --out "$dir/estimates.csv" \
    --every "${EVERY:-100}" --compare
st=$?
show "$plog" >&2
show "$dir/replay.txt"
[ "$st" = 0 ] || exit "$st"
if [ -n "$title" ]; then
    read_rec "$dir/report.txt" "$host/report" $popt --rec "$src" --est "$dir/estimates.csv" \
        --title "$title" --out "$dir/report.html"
    st=$?
    [ "$ps" = 0 ] || show "$plog" >&2
    show "$dir/report.txt"
    [ "$st" = 0 ] || exit "$st"
fi
exit 0
