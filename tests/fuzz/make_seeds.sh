#!/bin/sh
# Regenerates the committed seed corpora in tests/fuzz/corpus/ (run from the repo root after
# `make`; the seeds are small, valid-ish inputs that get each fuzzer past the first checks).
set -e
B=${BUILD:-build}/host
C=tests/fuzz/corpus
mkdir -p $C/params $C/rec_csv $C/rec_bin $C/frame $C/observer $C/can_log $C/xcp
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
# XCP: sessions of commands (op 0, length - 1, bytes), events (op 2) and drains (op 3 + 4 k)
# as tests/fuzz/fuzz_xcp.c reads them: information, a DAQ list sampled, a page downloaded
python3 - "$C/xcp" <<'PY'
import struct, sys
def cmd(*b): return bytes([0, len(b) - 1]) + bytes(b)
def ev(e, s): return bytes([2, e]) + struct.pack('<I', s)
def drain(k): return bytes([3 + 4 * k])
connect = cmd(0xFF, 0)
info = connect + cmd(0xFD) + cmd(0xFB) + cmd(0xFA, 1) + cmd(0xF5, 4) + cmd(0xDA) + cmd(0xD9) + \
    cmd(0xD7, 0, 1, 0) + cmd(0xF5, 3) + cmd(0xEA, 1, 0) + cmd(0xDC) + cmd(0xFC)
daq = connect + cmd(0xD6) + cmd(0xD5, 0, 2, 0) + cmd(0xD4, 0, 0, 0, 2) + cmd(0xD4, 0, 1, 0, 1) + \
    cmd(0xD3, 0, 0, 0, 0, 2) + cmd(0xD3, 0, 0, 0, 1, 2) + cmd(0xD3, 0, 1, 0, 0, 1) + \
    cmd(0xE2, 0, 0, 0, 0, 0) + cmd(0xE1, 0xFF, 2, 0, 0, 0, 0, 0x20) + \
    cmd(0xE1, 0xFF, 1, 0, 0x0F, 0, 0, 0x20) + cmd(0xE2, 0, 0, 0, 1, 0) + \
    cmd(0xE1, 0xFF, 4, 0, 4, 0, 0, 0x20) + cmd(0xE1, 0xFF, 2, 0, 0, 1, 0, 0x20) + \
    cmd(0xE2, 0, 1, 0, 0, 0) + cmd(0xE1, 0xFF, 1, 0, 0, 2, 0, 0x20) + \
    cmd(0xE0, 0x10, 0, 0, 0, 0, 1, 0) + cmd(0xE0, 0x10, 1, 0, 1, 0, 2, 0) + \
    cmd(0xDE, 1, 0, 0) + cmd(0xDE, 2, 1, 0) + cmd(0xDD, 1) + \
    b''.join(ev(i % 2, 20 * i + (i & 1)) for i in range(24)) + drain(40) + drain(10)
page = connect + cmd(0xF6, 0, 0, 0, 0, 1, 0, 0x20) + \
    b''.join(cmd(0xF0, 6, *([i * 6 % 3] + [i] * 5)) for i in range(4)) + \
    cmd(0xF6, 0, 0, 0, 0x12, 1, 0, 0x20) + cmd(0xF0, 6, 1, 1, 1, 1, 1, 1) + \
    cmd(0xF0, 6, 1, 1, 1, 1, 1, 1) + cmd(0xEB, 0x83, 0, 1) + cmd(0xF4, 4, 0, 0, 0, 1, 0, 0x20) + \
    cmd(0xF6, 0, 0, 0, 0, 2, 0, 0x20) + cmd(0xF0, 4, 1, 2, 3, 4) + \
    cmd(0xF3, 0, 0, 0, 8, 0, 0, 0) + cmd(0xFA, 5) + cmd(0xF5, 3) + cmd(0xFE)
for n, b in (('info', info), ('daq', daq), ('page', page)):
    open('%s/%s' % (sys.argv[1], n), 'wb').write(b)
PY

ls -l $C/*
