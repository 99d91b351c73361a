# The docs' generated tables must be what the tools print now (`make docs` refreshes them), and
# every link between the docs must name a file that exists.
. tests/sh/lib.sh
# Each generated section and the file it lives in.
file_of() {
    case $1 in
        signals) echo docs/signals.md ;;
        keys) echo docs/params.md ;;
    esac
}
section() {   # section NAME FILE -> the lines between its BEGIN and END markers
    awk -v b="<!-- BEGIN $1 -->" -v e="<!-- END $1 -->" '$0 == e {p = 0} p {print} $0 == b {p = 1}' "$2"
}
replace() {   # replace NAME FILE NEW -> FILE with that section's lines replaced by NEW
    awk -v b="<!-- BEGIN $1 -->" -v e="<!-- END $1 -->" -v f="$3" '
        $0 == e {while ((getline l < f) > 0) print l; p = 0}
        !p {print}
        $0 == b {p = 1}' "$2" > "$T/doc" && cat "$T/doc" > "$2"
}
for what in signals keys; do
    doc=$(file_of $what)
    "$H/calib" --$what > "$T/$what.md"
    if [ "${1:-}" = --update ]; then
        replace "calib --$what" "$doc" "$T/$what.md"
    fi
    section "calib --$what" "$doc" > "$T/doc_$what.md"
    ok "$doc table 'calib --$what' is current (make docs refreshes it)" cmp "$T/$what.md" "$T/doc_$what.md"
done

# links: every markdown link `](path)` (relative to its file; no URL, no #anchor alone) and
# every `docs/NAME.md` mention (relative to the top) must name an existing file.
links() {
    for f in README.md board/README.md docs/*.md; do
        d=$(dirname "$f")
        grep -o '](\([^)]*\))' "$f" | sed 's/^](//; s/)$//; s/#.*//' | while read -r l; do
            case $l in ''|http:*|https:*|mailto:*) continue ;; esac
            [ -e "$d/$l" ] || echo "$f: link ($l) names no file"
        done
        grep -o 'docs/[A-Za-z0-9_-]*\.md' "$f" | sort -u | while read -r m; do
            [ -e "$m" ] || echo "$f: $m names no file"
        done
    done
}
links > "$T/links"
ok "every link in README.md, board/README.md and docs/*.md names an existing file" \
    sh -c "cat '$T/links'; test ! -s '$T/links'"
finish
