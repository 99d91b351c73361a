# Recordings through a pipe, as make run uses them (mk/drive.sh): plant's binary stream
# (--out -.bin) is the file version byte for byte (so frame for frame, with the frame count in
# the header), replay and report read it from stdin with the same results as from the file, a
# stream cut short gives the file's error, and a drive (streamed, or KEEP=1 through the file)
# gives the same estimates, report and summary, fails with a failing plant's or replay's message and
# status, and leaves no recording unless KEEP=1.
. tests/sh/lib.sh

P=$H/plant
FTP=$SHARED/cycles/ftp75_coldstart_0_505_mps.csv

if [ ! -x "$P" ] || [ ! -x "$H/report" ] || [ ! -x "$H/replay" ]; then
    skip "stream" "build/host/plant, report or replay not built (make all)"
    finish
    exit
fi
if [ ! -f "$FTP" ]; then
    skip "stream" "$FTP missing (SHARED=$SHARED)"
    finish
    exit
fi
DUR=12   # the first stop and part of the first hill: 240001 frames
"$P" --cycle "$FTP" --duration $DUR --out "$T/file.bin" 2>/dev/null

pipe_equals_file() {
    "$P" --cycle "$FTP" --duration $DUR --out -.bin 2>/dev/null | cat >"$T/pipe.bin" || return 1
    [ -s "$T/file.bin" ] || return 1
    cmp "$T/file.bin" "$T/pipe.bin" || return 1
    # the frame count (u64 at offset 32) is the number of samples, written up front
    n=$(od -A n -t u8 -j 32 -N 8 "$T/pipe.bin" | tr -d ' ')
    [ "$n" = $((DUR * 20000 + 1)) ] || { echo "frame count $n"; return 1; }
}
ok "plant --out -.bin through a pipe: the file's bytes, frame count in the header" pipe_equals_file

readers_on_stdin() {   # cat: through a pipe, which cannot be seeked
    "$H/replay" --in "$T/file.bin" --out "$T/e_file.csv" --every 10 --compare >"$T/c_file" || return 1
    cat "$T/file.bin" | "$H/replay" --in - --out "$T/e_pipe.csv" --every 10 --compare >"$T/c_pipe" || return 1
    cmp "$T/e_file.csv" "$T/e_pipe.csv" && cmp "$T/c_file" "$T/c_pipe" || return 1
    "$H/report" --rec "$T/file.bin" --est "$T/e_file.csv" --out "$T/r_file.html" >"$T/t_file" || return 1
    cat "$T/file.bin" | "$H/report" --rec - --est "$T/e_file.csv" --out "$T/r_pipe.html" >"$T/t_pipe" || return 1
    cmp "$T/t_file" "$T/t_pipe" || return 1
    # the page names its source; everything else (plot buckets from the frame count) is equal
    sed "s|$T/file.bin|\&lt;stdin\&gt;|" "$T/r_file.html" | cmp - "$T/r_pipe.html"
}
ok "replay and report read a pipe (--in -, --rec -) with the file's results" readers_on_stdin

truncated_stream() {
    head -c 100000 "$T/file.bin" >"$T/cut.bin"
    "$H/replay" --in "$T/cut.bin" --out "$T/e_cut.csv" 2>"$T/err_file" && return 1
    head -c 100000 "$T/file.bin" | "$H/replay" --in - --out "$T/e_cut.csv" 2>"$T/err_pipe"
    [ $? -eq 2 ] || return 1
    grep -q 'truncated' "$T/err_pipe" || { cat "$T/err_pipe"; return 1; }
    sed "s|^$T/cut.bin:|<stdin>:|" "$T/err_file" | cmp - "$T/err_pipe" || return 1
    # cut at a frame boundary: the announced count tells the short stream from a whole one
    hs=$(od -A n -t u2 -j 10 -N 2 "$T/file.bin" | tr -d ' ')
    fb=$(( 2 * $(od -A n -t u2 -j 12 -N 2 "$T/file.bin" | tr -d ' ') ))
    head -c $((hs + 1000 * fb)) "$T/file.bin" | "$H/replay" --in - --out "$T/e_cut.csv" 2>"$T/err_b"
    [ $? -eq 2 ] && grep -q '<stdin>: record 1001: truncated: the header says 240001 frames' "$T/err_b" \
        || { cat "$T/err_b"; return 1; }
}
ok "a stream cut short: the truncated file's error, exit 2" truncated_stream

drive() {   # drive KEEP DIR [PARAMS_OPTION] -> one make run drive of the first DUR s
    KEEP=$1 EVERY=10 BUILD=$BUILD sh mk/drive.sh "$2/plant.bin" "a title" "${3:-}" \
        plant --cycle "$FTP" --duration $DUR
}
drives_agree() {
    drive 0 "$T/s" >"$T/s.out" 2>"$T/s.err" || { cat "$T/s.err"; return 1; }
    drive 1 "$T/k" >"$T/k.out" 2>"$T/k.err" || { cat "$T/k.err"; return 1; }
    [ ! -e "$T/s/plant.bin" ] && cmp "$T/k/plant.bin" "$T/file.bin" || return 1
    cmp "$T/s/estimates.csv" "$T/k/estimates.csv" || return 1
    sed "s|$T/k/|$T/s/|g" "$T/k.out" | cmp - "$T/s.out" || return 1
    cmp "$T/s/estimates.csv" "$T/e_file.csv" || return 1
    sed "s|$T/k/plant.bin|\&lt;stdin\&gt;|; s|$T/k/|$T/s/|" "$T/k/report.html" | cmp - "$T/s/report.html" || return 1
    # what it printed: the summary; report.txt: the plant's log, the replay and report tables
    cmp "$T/s/summary.txt" "$T/s.out" && [ ! -s "$T/s.err" ] || return 1
    { grep '^plant: ' "$T/s/report.txt"; cat "$T/c_file"; sed "s|$T/e_file.csv|$T/s/estimates.csv|" "$T/t_file"; } |
        cmp - "$T/s/report.txt" || return 1
    grep -q '^plant: 240001 samples' "$T/s/report.txt"
}
ok "mk/drive.sh: streamed and KEEP=1 drives, same estimates, report and output; no recording" \
    drives_agree

drive_fails() {
    printf '[vehicle]\nmass_kg = -5\n' >"$T/bad.params"
    drive 0 "$T/f" "--params $T/bad.params" >"$T/f.out" 2>"$T/f.err"
    st=$?
    [ "$st" -eq 2 ] || { echo "status $st"; return 1; }
    grep -q "bad.params:2: mass_kg" "$T/f.err" || { cat "$T/f.err"; return 1; }
    [ ! -e "$T/f/estimates.csv" ] || return 1
    # a failing replay (here a bad option) fails the drive with its message, not the plant's
    EVERY=0 KEEP=0 BUILD=$BUILD sh mk/drive.sh "$T/g/plant.bin" "" "" plant --cycle "$FTP" \
        >"$T/g.out" 2>"$T/g.err"
    st=$?
    [ "$st" -eq 2 ] || { echo "status $st"; return 1; }
    grep -q "^replay: --every" "$T/g.err" || { cat "$T/g.err"; return 1; }
}
ok "mk/drive.sh: a failing plant or replay fails the drive with its message and status" drive_fails
finish
