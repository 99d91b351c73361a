# Sourced by tests/sh/*.sh: tiny assertion helpers; call `finish` last.
# Usage: ok "name" command...   (passes when the command exits 0)
#        skip "name" "why (apt-get install PKG)"
#        have "name" COMMAND PKG   (0 if COMMAND is installed, else skips "name" and returns 1)
BUILD=${BUILD:-build}
SHARED=${SHARED:-../shared}
H=$BUILD/host
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
_p=0 _f=0 _s=0
ok() {
    name=$1; shift
    if "$@" >"$T/out" 2>&1; then _p=$((_p + 1)); echo "ok   $name"
    else _f=$((_f + 1)); echo "FAIL $name"; sed 's/^/  | /' "$T/out" | tail -n 15; fi
}
skip() { _s=$((_s + 1)); echo "SKIP $1: $2"; }
# A missing tool skips with one line naming the Debian package; CI sets REQUIRE_ALL=1, under
# which it is a failure, so that CI cannot pass on a machine that ran nothing.
have() {
    command -v "$2" >/dev/null 2>&1 && return 0
    missing "$1" "$2 not installed (apt-get install $3)"
}
# missing NAME WHY: skip NAME, or fail it under REQUIRE_ALL=1; returns 1.
missing() {
    if [ "${REQUIRE_ALL:-0}" = 1 ]; then
        _f=$((_f + 1))
        echo "FAIL $1: $2, REQUIRE_ALL=1"
    else
        skip "$1" "$2"
    fi
    return 1
}
finish() { echo "$_p passed, $_f failed, $_s skipped"; [ "$_f" -eq 0 ]; }
# need CHECK...: a have or have_py without which nothing of the suite can run: on failure the
# summary, and the suite exits.
need() {
    "$@" && return 0
    finish
    exit $?
}
# need_qemu NAME: qemu-system-arm ($QEMU) and the cross compiler, without which a suite on the
# QEMU board cannot run (need); Q, that board's build folder.
need_qemu() {
    QEMU=${QEMU:-qemu-system-arm}
    Q=$BUILD/qemu_mps2_an386
    need have "$1" "$QEMU" qemu-system-arm
    need have "$1" arm-none-eabi-gcc gcc-arm-none-eabi
}
# free_port: a free TCP port on 127.0.0.1, the kernel's choice for a socket bound to port 0
# (needs PY, from have_py).
free_port() {
    "$PY" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}
# have_py NAME "MODULE..." PKGS: PY = a python3 that imports every MODULE (the PATH's, else the
# distribution's, where Debian's python3-* packages install), else skip (fail under REQUIRE_ALL).
have_py() {
    for PY in python3 /usr/bin/python3; do
        command -v "$PY" >/dev/null 2>&1 || continue
        _ok=1
        for _m in $2; do "$PY" -c "import $_m" >/dev/null 2>&1 || _ok=0; done
        [ "$_ok" = 1 ] && return 0
    done
    missing "$1" "python3 modules $2 missing (apt-get install $3)"
}
