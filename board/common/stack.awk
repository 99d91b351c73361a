# Worst-case stack of one entry point (an interrupt handler), from gcc's -fstack-usage files and
# the call graph of the linked image.
#
#   { cat *.su; echo --; arm-none-eabi-objdump -d image.elf; } |
#       awk -v root=HANDLER -v edges="caller>callee,..." -v max=BYTES -f stack.awk
#
# Input before the "--" line: .su lines "file:line:col:function<TAB>bytes<TAB>qualifiers".
# After it: the disassembly. A function with no .su entry (libgcc's, written in assembly or built
# without -fstack-usage) gets the sum of every stack allocation in its listing (push, stmdb sp!,
# strd ..., [sp, #-n]!, sub sp, #n): an upper bound, marked "asm" in the report.
# Direct calls are "bl"/"b" to another function's symbol (a "b" is a
# tail call); an indirect call ("blx rN", or "bx rN" as a tail call) must be named in `edges` (the function pointers the
# code registers), or the script fails: an unknown callee could use any amount of stack.
# The result is the deepest chain of software frames; the exception entry adds its hardware
# frame on top (8 words, 26 with an active FP context), which the caller reports separately.
# Exit status: 0 within `max`, 1 over it or unresolved, 2 for a recursion (no bound).
BEGIN {
    phase = 1
    n = split(edges, e, ",")
    for (i = 1; i <= n; i++) {
        if (split(e[i], pair, ">") == 2) {
            call[pair[1], pair[2]] = 1
            annotated[pair[1]] = 1
        }
    }
}
phase == 1 && $0 == "--" { phase = 2; next }
phase == 1 {
    split($0, f, "\t")
    k = split(f[1], loc, ":")
    fn = loc[k]
    if (!(fn in known) || f[2] + 0 > frame[fn]) {
        frame[fn] = f[2] + 0
    }
    known[fn] = 1
    su_seen[fn] = 1
    if (f[3] !~ /^static/) {
        unbounded[fn] = f[3]
    }
    next
}
/^[0-9a-f]+ <[^>]+>:$/ {
    cur = $2
    gsub(/[<>:]/, "", cur)
    defined[cur] = 1
    # A linker veneer (a long branch to code in another memory) has no frame of its own.
    if (cur ~ /^__.+_veneer$/) {
        t = cur
        sub(/^__/, "", t)
        sub(/_veneer$/, "", t)
        frame[cur] = 0
        known[cur] = 1
        call[cur, t] = 1
    }
    next
}
# Stack allocations of a function without a .su entry.
cur != "" && !(cur in su_seen) && /^ +[0-9a-f]+:\t/ {
    line = $0
    if (line ~ /\t(push|stmdb)(\.w)?[ \t]+(sp!, )?\{/) {
        regs = line; sub(/.*\{/, "", regs); sub(/\}.*/, "", regs)
        asm_frame[cur] += 4 * (gsub(/,/, ",", regs) + 1)
    } else if (line ~ /\tstrd[ \t].*\[sp, #-[0-9]+\]!/) {
        n = line; sub(/.*\[sp, #-/, "", n); sub(/\].*/, "", n)
        asm_frame[cur] += n + 0
    } else if (line ~ /\tsub(\.w)?[ \t]+sp, (sp, )?#[0-9]+/) {
        n = line; sub(/.*sp, #/, "", n); sub(/[^0-9].*/, "", n)
        asm_frame[cur] += n + 0
    }
}
cur != "" && /\t(bl|b|b\.w|b\.n)[ \t]+[0-9a-f]+ <[^>+]+>/ {
    t = $0
    sub(/.*</, "", t)
    sub(/>.*/, "", t)
    if (t != cur) {
        call[cur, t] = 1
    }
    next
}
cur != "" && /\t(blx|bx)[ \t]+r[0-9]+/ {
    indirect[cur] = 1
}
END {
    bad = 0
    for (fn in indirect) {
        if (!(fn in annotated)) {
            printf "stack: %s makes an indirect call not listed in edges\n", fn
            bad = 1
        }
    }
    # Longest path by relaxation: depth(f) = frame(f) + max over callees. A graph without cycles
    # settles within (number of functions) rounds; still changing after that means recursion.
    for (fn in defined) {
        if (!(fn in known)) {
            frame[fn] = asm_frame[fn] + 0
            known[fn] = 1
            from_asm[fn] = 1
        }
    }
    nf = 0
    for (fn in defined) { nf++ }
    for (fn in frame) { depth[fn] = frame[fn] }
    for (round = 0; round <= nf + 1; round++) {
        changed = 0
        for (key in call) {
            split(key, ab, SUBSEP)
            d = frame[ab[1]] + depth[ab[2]]
            if (d > depth[ab[1]]) {
                depth[ab[1]] = d
                next_of[ab[1]] = ab[2]
                changed = 1
            }
        }
        if (!changed) { break }
    }
    if (changed) {
        printf "stack: recursion in the call graph of %s: no bound\n", root
        exit 2
    }
    if (!(root in defined)) {
        printf "stack: %s is not in the image\n", root
        exit 1
    }
    path = root
    seen[root] = 1
    for (fn = root; fn in next_of; fn = next_of[fn]) {
        path = path " > " next_of[fn] "(" frame[next_of[fn]] (next_of[fn] in from_asm ? " asm" : "") ")"
    }
    # Every function reachable from root must have a known, bounded frame.
    todo[root] = 1
    ntodo = 1
    while (ntodo > 0) {
        for (fn in todo) { break }
        delete todo[fn]
        ntodo--
        if (!(fn in known)) {
            printf "stack: %s is not in the image (reachable from %s)\n", fn, root
            bad = 1
        } else if (fn in unbounded) {
            printf "stack: %s has a %s frame\n", fn, unbounded[fn]
            bad = 1
        }
        for (key in call) {
            split(key, ab, SUBSEP)
            if (ab[1] == fn && !(ab[2] in seen)) {
                seen[ab[2]] = 1
                todo[ab[2]] = 1
                ntodo++
            }
        }
    }
    printf "%s: %d bytes (%s(%d)%s)\n", root, depth[root], root, frame[root], substr(path, length(root) + 1)
    if (max != "" && depth[root] > max + 0) {
        printf "stack: %s needs %d bytes, budget %d\n", root, depth[root], max
        bad = 1
    }
    exit bad
}
