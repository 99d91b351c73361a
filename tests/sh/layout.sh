#!/bin/sh
# The house's rules (README, "Layout"), checked on the tree: each folder one role.
. tests/sh/lib.sh

# hal/ is the contract and nothing else: no code lives there.
hal_is_the_contract() {
    extra=$(find hal -type f ! -path hal/hal.h)
    [ -z "$extra" ] || { echo "in hal/ besides hal.h: $extra"; return 1; }
}

# No board/ code in a host tool: no member of the host libraries is named as a board/ source.
no_board_in_host() {
    for lib in "$H/libev.a" "$BUILD/san/libev.a"; do
        [ -f "$lib" ] || { echo "$lib: not built"; return 1; }
        ar t "$lib" | sort -u >"$T/members"
        find board -name '*.c' | sed 's#.*/##; s#\.c$#.o#' | sort -u >"$T/board_objs"
        both=$(comm -12 "$T/members" "$T/board_objs")
        [ -z "$both" ] || { echo "$lib holds board objects: $both"; return 1; }
    done
}

# No folder a target builds reaches into host_sim/ (the targets' include path has none of it;
# a relative include could still climb there).
no_host_in_target() {
    ! grep -rn -E '#include +"[^"]*host_sim' firmware hal board
}

# No function in firmware/ over FN_MAX lines (ctags' line and end fields).
FN_MAX=140
functions_fit() {
    ctags --fields=+ne --c-kinds=f -o - $(find firmware -name '*.c' | sort) >"$T/tags" || return 1
    [ -s "$T/tags" ] || { echo "ctags found no function"; return 1; }
    awk -F'\t' -v max=$FN_MAX '{
            l = ""; e = ""
            for (i = 4; i <= NF; i++) {
                if ($i ~ /^line:/) l = substr($i, 6)
                if ($i ~ /^end:/) e = substr($i, 5)
            }
            if (e == "") { print $2 ": " $1 ": no end"; bad = 1 }
            else if (e - l + 1 > max) { print $2 ":" l ": " $1 ": " e - l + 1 " lines"; bad = 1 }
        } END { exit bad }' "$T/tags"
}

# The README is a first screen and a map: the two commands in its first 40 lines, at most
# README_MAX lines in all (the rest is in docs/).
README_MAX=250
readme_fits() {
    n=$(wc -l <README.md)
    [ "$n" -le $README_MAX ] || { echo "README.md: $n lines"; return 1; }
    head -n 40 README.md | grep -q 'make run' || { echo "no make run in the first 40 lines"; return 1; }
    head -n 40 README.md | grep -q 'make test' || { echo "no make test in the first 40 lines"; return 1; }
}

ok "hal/ holds hal.h alone" hal_is_the_contract
ok "no board/ object in the host libraries" no_board_in_host
ok "no firmware/, hal/ or board/ file includes from host_sim/" no_host_in_target
if have "firmware/ functions" ctags universal-ctags; then
    ok "no function in firmware/ over $FN_MAX lines (ctags)" functions_fit
fi
ok "README.md: at most $README_MAX lines, make run and make test on its first screen" readme_fits
finish
