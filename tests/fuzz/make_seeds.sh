#!/bin/sh
# Regenerates the committed seed corpora in tests/fuzz/corpus/ (run from the repo root after
# `make`; the seeds are small, valid-ish inputs that get each fuzzer past the first checks).
set -e
B=${BUILD:-build}/host
C=tests/fuzz/corpus
mkdir -p $C/params $C/rec_csv $C/rec_bin $C/frame $C/observer $C/can_log
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# params: empty, a few keys per section, and the kinds of mistakes people make
: > $C/params/empty
printf '[vehicle]\nmass_kg = 1450\nwheel_radius_m = 0.43 # m\n\n[motor]\npoles = 8\n' > $C/params/some_keys
printf '[sensing]\npwm_hz = 20000\nadc_bits = 12\nangle_bits = 12\ncurrent_full_scale_a = 1000\n[observer]\nspeed_bandwidth_hz = 50\n' > $C/params/sensing
printf '[motor]\npoles = 7\nld_h = -1\n[nosuch]\nx = 1\n' > $C/params/bad_values
printf 'mass_kg 1450\n[vehicle\n=\n' > $C/params/bad_syntax

# recordings from a 2 ms cycle: physical CSV, counts CSV (three currents), binary
printf 'time_s,speed_mps\n0,5\n0.002,5.0004\n' > "$tmp/tiny.csv"
$B/scenario --cycle "$tmp/tiny.csv" --noise-a 2 --out $C/rec_csv/physical.csv
$B/scenario --cycle "$tmp/tiny.csv" --three-phase --raw --out $C/rec_csv/counts3.csv
$B/scenario --cycle "$tmp/tiny.csv" --out $C/rec_bin/two.bin
$B/scenario --cycle "$tmp/tiny.csv" --three-phase --out $C/rec_bin/three.bin

# telemetry: two frames with junk between, as a UART capture would have
python3 - "$C/frame" <<'PY'
import struct, sys, zlib, random
def frame(seq, sample, vals, status):
    body = struct.pack('<BBH', 1, 56, seq) + struct.pack('<Ihh11iI', sample, vals[0], vals[1], *vals[2:13], status)
    return b'\xa5\x5a' + body + struct.pack('<I', zlib.crc32(body) & 0xffffffff)
f1 = frame(7, 1000, [100, -200] + list(range(11)), 0x80000010)
f2 = frame(8, 1001, [-32768, 32767] + [2**31 - 1, -2**31] + [0] * 9, 0)
open(sys.argv[1] + '/two_frames', 'wb').write(b'\x00\xa5' + f1 + b'\x5a\x13' + f2)
PY

# CAN captures: two cycles as a candump log and as SLCAN text (replay --can-log, decode)
$B/scenario --cycle "$tmp/tiny.csv" --out "$tmp/tiny.bin"
printf '[can]\nrate_hz = 500\n' > "$tmp/can.ini"
$B/replay --params "$tmp/can.ini" --in "$tmp/tiny.bin" --out /dev/null --can-log "$tmp/can.log"
head -n 12 "$tmp/can.log" > $C/can_log/candump
awk '{ split($3, a, "#"); printf "t%s8%s%04X\r", a[1], a[2], int(substr($1, 13, 3)) }' "$tmp/can.log" | head -c 312 > $C/can_log/slcan

# observer: sensing choice, state bytes, samples (random, with a fixed seed)
python3 - "$C/observer" <<'PY'
import random, sys
r = random.Random(1)
for n, k in (('short', 64), ('long', 2048)):
    open('%s/%s' % (sys.argv[1], n), 'wb').write(bytes([4, 4, 3, 4, 18, 4]) + bytes(r.randrange(256) for _ in range(k)))
PY
ls -l $C/*
