#!/usr/bin/env python3
"""Static bound of the instructions one call of a function executes, from its disassembly.

    wcet.py OBJDUMP_LISTING FUNC      (the output of arm-none-eabi-objdump -d --no-show-raw-insn)

Method (README of board/, "Worst case"): the function's listing is cut into instructions
(literal-pool words skipped); each instruction's successors are the next one (unless it is an
unconditional branch or a return) and its branch target (b, b<cc>, cbz, cbnz). A call (bl, or a
branch out of the function: a tail call) adds the bound of the callee, computed the same way.
The bound is the longest path from the entry to a return, counting every instruction on it
once, including those an IT block skips (QEMU counts them as executed too): an upper bound of
every path. The function must be free of loops (a back edge, or a call into a function with
one, is an error: no static bound), of indirect branches and of tables (tbb/tbh).
Prints "FUNC: N instructions on the longest path" and the path's branch decisions."""
import re
import sys


def parse(lines):
    funcs, cur = {}, None
    for line in lines:
        m = re.match(r'^([0-9a-f]+) <([^>]+)>:$', line)
        if m:
            cur = m.group(2)
            funcs[cur] = []
            continue
        m = re.match(r'^ +([0-9a-f]+):\t(\S+)\s*(.*)$', line)
        if m and cur is not None:
            mn = m.group(2)
            if mn.startswith('.'):
                continue   # literal pool
            funcs[cur].append((int(m.group(1), 16), mn, m.group(3)))
    return funcs


def bound(funcs, name, memo, stack):
    if name in memo:
        return memo[name]
    if name in stack:
        sys.exit('wcet: %s: recursion through %s: no static bound' % (stack[0], name))
    if name not in funcs or not funcs[name]:
        sys.exit('wcet: %s: not in the listing' % name)
    ins = funcs[name]
    at = {a: i for i, (a, _, _) in enumerate(ins)}
    start, end = ins[0][0], ins[-1][0]
    stack = stack + [name]
    best = {}
    state = {}

    def target(ops):
        m = re.match(r'([0-9a-f]+) <([^>+]+)(\+0x[0-9a-f]+)?>', ops)
        if not m:
            sys.exit('wcet: %s: indirect or unknown branch target "%s"' % (name, ops))
        return int(m.group(1), 16), m.group(2)

    def longest(i):
        if i in best:
            return best[i]
        if state.get(i) == 1:
            sys.exit('wcet: %s: loop at %x: no static bound' % (name, ins[i][0]))
        state[i] = 1
        a, mn, ops = ins[i]
        base = re.sub(r'\.(n|w)$', '', mn)
        cost, succ, ret = 1, [], False
        if base in ('tbb', 'tbh') or (base in ('bx', 'blx', 'mov') and 'pc' in ops.split(',')[0] and base != 'bx'):
            sys.exit('wcet: %s: table or indirect jump at %x' % (name, a))
        if base == 'bx':
            if not ops.startswith('lr'):
                sys.exit('wcet: %s: indirect branch at %x' % (name, a))
            ret = True
        elif base in ('pop', 'ldmia', 'ldm') and 'pc' in ops:
            ret = True
        elif base.startswith('ldr') and ops.startswith('pc'):
            ret = True
        elif base == 'blx':
            sys.exit('wcet: %s: indirect call at %x' % (name, a))
        elif base == 'bl':
            t, callee = target(ops)
            cost += bound(funcs, callee, memo, stack)
            succ = [i + 1]
        elif base in ('cbz', 'cbnz'):
            t, _ = target(ops.split(',', 1)[1].strip())
            succ = [i + 1, at[t]]
        elif re.match(r'^b(eq|ne|cs|hs|cc|lo|mi|pl|vs|vc|hi|ls|ge|lt|gt|le|al)?$', base):
            t, callee = target(ops)
            inside = start <= t <= end and t in at
            if not inside:   # a tail call: the callee's bound, then its return
                cost += bound(funcs, callee, memo, stack)
                ret = base == 'b'
                succ = [] if ret else [i + 1]
            else:
                succ = [at[t]] if base in ('b', 'bal') else [i + 1, at[t]]
        else:
            succ = [i + 1]
        n = 0
        if not ret:
            for s in succ:
                if s >= len(ins):
                    sys.exit('wcet: %s: runs off its end at %x' % (name, a))
                n = max(n, longest(s))
        state[i] = 2
        best[i] = cost + n
        return best[i]

    sys.setrecursionlimit(100000)
    memo[name] = longest(0)
    return memo[name]


def main():
    if len(sys.argv) != 3:
        sys.exit('usage: wcet.py LISTING FUNC')
    with open(sys.argv[1]) as f:
        funcs = parse(f.read().splitlines())
    n = bound(funcs, sys.argv[2], {}, [])
    print('%s: %d instructions on the longest path (static bound, entry to return)' % (sys.argv[2], n))


main()
