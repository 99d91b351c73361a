# XCP on CAN end to end, checked by tools nobody here wrote: `make qemu-serve` runs the QEMU
# image on a recording, and tests/xcp_check.py, an XCP master made of python-can's slcan
# interface and scapy's XCP layer, connects to its UART over TCP, reads the A2L `make a2l`
# wrote, uploads, runs DAQ, downloads a calibration with one changed gain and a corrupted one,
# selects page 0 (flash) again with SET_CAL_PAGE,
# every value against build/host/replay on the same recording (board/README.md, "XCP").
# Skips with one line naming the Debian package without qemu-system-arm, the cross compiler,
# python3-can or python3-scapy (a failure under REQUIRE_ALL=1).
. tests/sh/lib.sh

need_qemu "xcp end to end"
need have_py "xcp end to end" "can scapy serial" "python3-can python3-scapy python3-serial"

ok "the QEMU image, its A2L and the host tools build" \
    make -s BUILD="$BUILD" "$Q/qemu_mps2_an386.elf" "$H/replay" "$H/scenario" "$H/calib" "$H/target" a2l

# 120 s of driving: speeding up, slowing down, again (the master's session takes 6 to 10 s of it,
# more on a loaded machine: its two downloads of the 2 968-byte calibration took it past 30 s,
# and with make score beside it on 2 cores past the 60 s this drive had before).
printf 'time_s,speed_mps\n0,0\n4,8\n8,4\n12,10\n16,6\n22,12\n30,5\n40,10\n50,6\n60,5\n70,9\n80,4\n90,11\n100,6\n110,8\n120,5\n' >"$T/cycle.csv"
"$H/scenario" --cycle "$T/cycle.csv" --out "$T/rec.bin" --three-phase --noise-a 2 >/dev/null 2>&1

# One changed gain: the angle-tracking PLL's bandwidth (defaults: 50 Hz), and a corrupted image
# of it (one byte of its gains changed, the CRC not).
printf '[observer]\nspeed_bandwidth_hz = 40\n' >"$T/gain.params"
"$H/calib" --params "$T/gain.params" --out-bin "$T/new.bin" >/dev/null
"$H/calib" --out-bin "$T/base.bin" >/dev/null   # the image's own calibration: the flash page
"$PY" -c 'import sys; b = bytearray(open(sys.argv[1], "rb").read()); b[100] ^= 0x40; open(sys.argv[2], "wb").write(b)' \
    "$T/new.bin" "$T/bad.bin"
sizes() {   # the image is obs_calib_t as the target compiler lays it out (make size's probe)
    want=$(make -s BUILD="$BUILD" size 2>/dev/null | sed -n 's/.*calibration *\([0-9]*\) B flash.*/\1/p' |
        head -n 1)
    [ -n "$want" ] && [ "$(wc -c <"$T/new.bin")" -eq "$want" ] ||
        { echo "calib --out-bin: $(wc -c <"$T/new.bin") B, target sizeof(obs_calib_t) $want B"; return 1; }
}
ok "calib --out-bin writes sizeof(obs_calib_t) of the target" sizes

port=$(free_port)

serve_and_check() {
    # its own process group, so that the end stops qemu and everything make started for it
    setsid make -s BUILD="$BUILD" qemu-serve REC="$T/rec.bin" PORT="$port" >"$T/serve.log" 2>&1 &
    pid=$!
    up=0
    for _ in $(seq 1 100); do
        if "$PY" -c 'import socket, sys; socket.create_connection(("127.0.0.1", int(sys.argv[1])), 1).close()' "$port" 2>/dev/null; then
            up=1
            break
        fi
        sleep 0.2
    done
    rc=2
    if [ "$up" = 1 ]; then
        timeout 300 "$PY" tests/xcp_check.py "$port" "$Q/ev_observer.a2l" "$T/rec.bin" "$H/replay" \
            "$T/serve.log" "$T/new.bin" "$T/bad.bin" "$T/base.bin"
        rc=$?
    else
        echo "qemu-serve did not listen on 127.0.0.1:$port"
    fi
    kill -TERM "-$pid" 2>/dev/null
    for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "-$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
    [ "$rc" -eq 0 ] || sed 's/^/serve: /' "$T/serve.log" | tail -n 5
    if "$PY" -c 'import socket, sys; socket.create_connection(("127.0.0.1", int(sys.argv[1])), 1).close()' "$port" 2>/dev/null; then
        echo "FAIL qemu-serve still listens on 127.0.0.1:$port after its process group was stopped"
        rc=1
    fi
    return "$rc"
}
ok "an independent master (python-can slcan + scapy XCP) against make qemu-serve" serve_and_check
grep -E '^(ok|FAIL)' "$T/out" | sed 's/^/  /'
finish
