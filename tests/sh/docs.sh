# README.md's generated tables must be what the tools print now (`make docs` refreshes them).
. tests/sh/lib.sh
section() {   # section NAME -> the lines between its BEGIN and END markers
    awk -v b="<!-- BEGIN $1 -->" -v e="<!-- END $1 -->" '$0 == e {p = 0} p {print} $0 == b {p = 1}' README.md
}
replace() {   # replace NAME FILE -> README.md with that section's lines replaced by FILE
    awk -v b="<!-- BEGIN $1 -->" -v e="<!-- END $1 -->" -v f="$2" '
        $0 == e {while ((getline l < f) > 0) print l; p = 0}
        !p {print}
        $0 == b {p = 1}' README.md > "$T/readme" && cat "$T/readme" > README.md
}
for what in signals keys; do
    "$H/calib" --$what > "$T/$what.md"
    if [ "${1:-}" = --update ]; then
        replace "calib --$what" "$T/$what.md"
    fi
    section "calib --$what" > "$T/readme_$what.md"
    ok "README table 'calib --$what' is current (make docs refreshes it)" cmp "$T/$what.md" "$T/readme_$what.md"
done
finish
