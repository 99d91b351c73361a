# board/common/wcet.py, make wcet's static bound, on hand-made listings whose longest paths are
# counted by hand: branches both ways, an IT block, a call, a tail call, literal-pool words; and
# the failures it must report (a loop, an indirect branch). Needs python3 only.
. tests/sh/lib.sh

have wcet python3 python3 || { finish; exit $?; }
W=board/common/wcet.py

# f: entry 2, then either the 3-instruction arm (beq taken to 10c) or the 4-instruction one
# (falling through to 104..10a, which jumps to 110), then 110..116 (4, including an IT pair)
# with a call of g (3: cmp, cbz, bx; the cbz skip is shorter) and the return.
# Longest: 100, 102 | 104, 106, 108, 10a (4) | 110, 112, 114, 116 (4) + g (3) | 118 = 2 + 4 + 4 + 3 + 1 = 14.
# h tail-calls g: 2 + 3 = 5.
cat >"$T/ok.dis" <<'X'
00000100 <f>:
 100:	cmp	r0, #0
 102:	beq.n	10c <f+0xc>
 104:	adds	r0, #1
 106:	adds	r0, #1
 108:	adds	r0, #1
 10a:	b.n	110 <f+0x10>
 10c:	adds	r0, #2
 10e:	adds	r0, #2
 110:	cmp	r0, #3
 112:	it	hi
 114:	movhi	r0, #3
 116:	bl	200 <g>
 118:	pop	{r4, pc}
 11a:	.word	0x12345678
00000200 <g>:
 200:	cmp	r0, #1
 202:	cbz	r0, 206 <g+0x6>
 204:	bx	lr
 206:	bx	lr
00000300 <h>:
 300:	mov	r1, r0
 302:	b.w	200 <g>
X
bound() {   # bound FUNC EXPECTED
    out=$(python3 "$W" "$T/ok.dis" "$1") || { echo "$out"; return 1; }
    echo "$out" | grep -q "^$1: $2 instructions on the longest path" || { echo "$out (expected $2)"; return 1; }
}
ok "longest path: both arms of a branch, an IT block, a call (14)" bound f 14
ok "a tail call adds its callee's bound (5)" bound h 5
ok "a callee alone: either way of its cbz (3)" bound g 3

cat >"$T/loop.dis" <<'X'
00000100 <l>:
 100:	subs	r0, #1
 102:	bne.n	100 <l>
 104:	bx	lr
00000200 <ind>:
 200:	bx	r3
X
fails() {   # fails FUNC MESSAGE
    out=$(python3 "$W" "$T/loop.dis" "$1" 2>&1) && { echo "no failure: $out"; return 1; }
    echo "$out" | grep -q "$2" || { echo "$out"; return 1; }
}
ok "a loop has no static bound, and says where" fails l "loop at 100"
ok "an indirect branch is refused" fails ind "indirect branch at 200"
finish
