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
