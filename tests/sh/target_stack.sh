# board/common/stack.awk, the interrupt-stack bound of make size, on hand-made inputs whose
# answers are worked out by hand: the deepest chain, tail calls, named indirect calls, an
# assembly function's frame from its listing, and the failures it must report (an unnamed
# indirect call, recursion, a budget exceeded). No cross compiler needed.
. tests/sh/lib.sh

A=board/common/stack.awk
# isr (8) calls a (16) and, through a pointer, task (24); task calls b (40) and tail-calls c
# (4); c calls the assembly routine asm_fn (push 3 registers + sub sp #8 = 20 bytes).
# Deepest: isr 8 + task 24 + b 40 = 72; via c: 8 + 24 + 4 + 20 = 56; via a: 24.
cat >"$T/in" <<'X'
x.c:1:1:isr	8	static
x.c:2:1:a	16	static
x.c:3:1:task	24	static
x.c:4:1:b	40	static
x.c:5:1:c	4	static
--
00000100 <isr>:
 100:	f000 f800 	bl	200 <a>
 104:	4798      	blx	r3
 106:	4770      	bx	lr
00000200 <a>:
 200:	4770      	bx	lr
00000300 <task>:
 300:	f000 f800 	bl	400 <b>
 304:	f000 b800 	b.w	500 <c>
00000400 <b>:
 400:	4770      	bx	lr
00000500 <c>:
 500:	f000 f800 	bl	600 <asm_fn>
00000600 <asm_fn>:
 600:	b570      	push	{r4, r5, lr}
 602:	b082      	sub	sp, #8
 604:	f1ad 0c08 	sub.w	ip, sp, #8
 608:	bd70      	pop	{r4, r5, pc}
X

chain() {
    out=$(awk -v root=isr -v edges="isr>task" -v max=128 -f "$A" "$T/in") || { echo "$out"; return 1; }
    echo "$out"
    [ "$out" = "isr: 72 bytes (isr(8) > task(24) > b(40))" ]
}
ok "deepest chain through a named indirect call: 72 bytes, isr > task > b" chain

asm_frame() {
    sed 's/^x.c:4:1:b\t40/x.c:4:1:b\t1/' "$T/in" >"$T/in2"
    out=$(awk -v root=isr -v edges="isr>task" -f "$A" "$T/in2")
    echo "$out"
    [ "$out" = "isr: 56 bytes (isr(8) > task(24) > c(4) > asm_fn(20 asm))" ]
}
ok "a tail call and an assembly function's frame from its listing (20 bytes)" asm_frame

over_budget() {
    awk -v root=isr -v edges="isr>task" -v max=71 -f "$A" "$T/in" >"$T/o" && return 1
    grep -q "needs 72 bytes, budget 71" "$T/o"
}
ok "a chain over the budget fails" over_budget

unnamed_indirect() {
    awk -v root=isr -v edges="" -f "$A" "$T/in" >"$T/o" && return 1
    grep -q "isr makes an indirect call not listed" "$T/o"
}
ok "an indirect call not named in edges fails" unnamed_indirect

recursion() {
    printf '00000400 <b>:\n 400:\tf000 f800 \tbl\t100 <isr>\n' >"$T/rec"
    { sed '/^00000400 <b>:/,/^ 400:/d' "$T/in"; cat "$T/rec"; } >"$T/in3"
    awk -v root=isr -v edges="isr>task" -f "$A" "$T/in3" >"$T/o"
    [ $? -eq 2 ] && grep -q "recursion" "$T/o"
}
ok "recursion has no bound: exit 2" recursion
finish
