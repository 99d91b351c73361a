"""An independent check of an A2L file that calib --a2l wrote (tests/sh/a2l.sh).

    a2l_check.py A2L NM_FILE DWARF_DUMP COLUMNS EXPECT

NM_FILE is `arm-none-eabi-nm -S` of the image, DWARF_DUMP `arm-none-eabi-readelf
--debug-dump=info` of it (the target compiler's layout of every struct), COLUMNS the estimates
CSV's header line, EXPECT key=value lines: epk, cmd_id, res_id, fs_vx (the full scale of vx in
m/s). Nothing here comes from the generator's tables: the A2L is tokenised and its blocks
matched, each object's address is checked against nm's symbol plus the offset DWARF gives for
the C member its long identifier names ("type.member: ..."), its datatype against that
member's DWARF base type, and every member of obs_output_t and every scalar of obs_calib_t
must have its object. Prints one line per problem; exit 1 if any."""
import re
import sys

problems = []


def bad(msg):
    problems.append(msg)


def tokens(text):
    """A2L tokens: strings (with \\" and "" escapes), /* */ and // comments dropped."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c.isspace():
            i += 1
        elif text.startswith('/*', i):
            j = text.find('*/', i + 2)
            if j < 0:
                bad('unterminated comment')
                return out
            i = j + 2
        elif text.startswith('//', i):
            j = text.find('\n', i)
            i = n if j < 0 else j
        elif c == '"':
            j, s = i + 1, []
            while j < n and text[j] != '"' or (j + 1 < n and text[j:j + 2] == '""'):
                if text[j] == '\\' and j + 1 < n:
                    s.append(text[j + 1])
                    j += 2
                elif text[j:j + 2] == '""':
                    s.append('"')
                    j += 2
                else:
                    s.append(text[j])
                    j += 1
            if j >= n:
                bad('unterminated string')
                return out
            out.append(('s', ''.join(s)))
            i = j + 1
        else:
            j = i
            while j < n and not text[j].isspace() and text[j] != '"':
                j += 1
            out.append(('w', text[i:j]))
            i = j
    return out


class Block:
    def __init__(self, kind, parent):
        self.kind, self.parent, self.items, self.children = kind, parent, [], []


def parse(toks):
    """The /begin ... /end tree; every /end must name its /begin."""
    root = Block('ROOT', None)
    cur = root
    i = 0
    while i < len(toks):
        t, v = toks[i]
        if t == 'w' and v == '/begin':
            b = Block(toks[i + 1][1], cur)
            cur.children.append(b)
            cur.items.append(b)
            cur = b
            i += 2
        elif t == 'w' and v == '/end':
            name = toks[i + 1][1] if i + 1 < len(toks) else None
            if cur is root or name != cur.kind:
                bad('/end %s does not close /begin %s' % (name, cur.kind))
                return root
            cur = cur.parent
            i += 2
        else:
            if t == 'w' and (v.startswith('TYPEDEF_') or v == '/include'):
                bad('forbidden: %s' % v)
            cur.items.append(v)
            i += 1
    if cur is not root:
        bad('/begin %s never closed' % cur.kind)
    return root


def find(b, kind):
    out = []
    for c in b.children:
        if c.kind == kind:
            out.append(c)
        out.extend(find(c, kind))
    return out


def words(b):
    return [x for x in b.items if isinstance(x, str)]


def after(b, key, n=1):
    w = words(b)
    for i, x in enumerate(w):
        if x == key:
            return w[i + 1:i + 1 + n] if n > 1 else w[i + 1]
    return None


def num(s):
    return int(s, 0) if re.match(r'^-?(0x[0-9a-fA-F]+|\d+)$', s) else float(s)


# --- DWARF: struct layouts of the target ---------------------------------------------------
def dwarf(path):
    dies, stack = {}, []
    cur = None
    for line in open(path, encoding='utf-8', errors='replace'):
        m = re.match(r'^\s*<(\d+)><([0-9a-f]+)>: Abbrev Number: (\d+)(?: \((DW_TAG_\w+)\))?', line)
        if m:
            depth, off, tag = int(m.group(1)), int(m.group(2), 16), m.group(4)
            if tag is None:          # the end of a sibling list
                del stack[depth:]
                cur = None
                continue
            cur = {'tag': tag, 'kids': [], 'off': off}
            dies[off] = cur
            del stack[depth:]
            if stack:
                stack[-1]['kids'].append(cur)
            stack.append(cur)
            continue
        m = re.match(r'^\s*<[0-9a-f]+>\s+(DW_AT_\w+)\s*:\s*(.*)$', line)
        if m and cur is not None:
            at, val = m.group(1), m.group(2).strip()
            if at == 'DW_AT_name':
                val = val.rsplit(': ', 1)[-1] if val.startswith('(') else val
            cur[at] = val
    return dies


def ref(dies, d):
    return dies[int(d['DW_AT_type'].strip('<>'), 16)]


def strip(dies, d):
    while d['tag'] in ('DW_TAG_typedef', 'DW_TAG_const_type', 'DW_TAG_volatile_type'):
        d = ref(dies, d)
    return d


def typedef(dies, name):
    for d in dies.values():
        if d['tag'] == 'DW_TAG_typedef' and d.get('DW_AT_name') == name:
            return strip(dies, d)
    raise KeyError(name)


def size_of(dies, d):
    d = strip(dies, d)
    if d['tag'] == 'DW_TAG_array_type':
        n = 1
        for s in d['kids']:
            if s['tag'] == 'DW_TAG_subrange_type':
                n *= int(s['DW_AT_upper_bound'], 0) + 1
        return n * size_of(dies, ref(dies, d))
    return int(d['DW_AT_byte_size'], 0)


def member(dies, t, path):
    """(offset, base type DIE) of member path "a.b[2].c" in struct DIE t."""
    off = 0
    for part in path.split('.'):
        m = re.match(r'^(\w+)((?:\[\d+\])*)$', part)
        name, idx = m.group(1), re.findall(r'\[(\d+)\]', m.group(2))
        mem = [k for k in t['kids'] if k['tag'] == 'DW_TAG_member' and k.get('DW_AT_name') == name]
        if not mem:
            raise KeyError(path)
        off += int(mem[0]['DW_AT_data_member_location'], 0)
        t = strip(dies, ref(dies, mem[0]))
        for i in idx:
            el = strip(dies, ref(dies, t))
            off += int(i) * size_of(dies, el)
            t = el
    return off, t


def leaves(dies, t, prefix=''):
    """Every scalar member path of struct t."""
    out = []
    for k in t['kids']:
        if k['tag'] != 'DW_TAG_member':
            continue
        name = prefix + k['DW_AT_name']
        kt = strip(dies, ref(dies, k))
        if kt['tag'] == 'DW_TAG_structure_type':
            out += leaves(dies, kt, name + '.')
        elif kt['tag'] == 'DW_TAG_array_type':
            el = strip(dies, ref(dies, kt))
            n = size_of(dies, kt) // size_of(dies, el)
            for i in range(n):
                if el['tag'] == 'DW_TAG_structure_type':
                    out += leaves(dies, el, '%s[%d].' % (name, i))
                else:
                    out.append('%s[%d]' % (name, i))
        else:
            out.append(name)
    return out


A2L_TYPES = {'UBYTE': (1, False), 'SBYTE': (1, True), 'UWORD': (2, False), 'SWORD': (2, True),
             'ULONG': (4, False), 'SLONG': (4, True), 'A_UINT64': (8, False),
             'A_INT64': (8, True)}


def main():
    a2l, nm_path, dump, columns_path, expect_path = sys.argv[1:6]
    root = parse(tokens(open(a2l, encoding='latin-1').read()))
    expect = dict(l.strip().split('=', 1) for l in open(expect_path) if '=' in l)
    columns = open(columns_path).read().strip().split(',')
    syms = {}
    for line in open(nm_path):
        f = line.split()
        if len(f) == 4:
            syms[f[3]] = int(f[0], 16)
    dies = dwarf(dump)
    if problems:
        return

    for kind in ('PROJECT', 'MODULE', 'MOD_PAR', 'MOD_COMMON', 'MEMORY_SEGMENT'):
        if len(find(root, kind)) != 1:
            bad('%d %s blocks, want 1' % (len(find(root, kind)), kind))
    if problems:
        return
    mp = find(root, 'MOD_PAR')[0]
    mc = find(root, 'MOD_COMMON')[0]
    if after(mc, 'BYTE_ORDER') != 'MSB_LAST':
        bad('MOD_COMMON BYTE_ORDER %s, want MSB_LAST' % after(mc, 'BYTE_ORDER'))
    if after(mp, 'EPK') != expect['epk']:
        bad('EPK %r, the image has %r' % (after(mp, 'EPK'), expect['epk']))
    if num(after(mp, 'ADDR_EPK')) != syms['xcp_epk']:
        bad('ADDR_EPK %s, nm: xcp_epk at 0x%08X' % (after(mp, 'ADDR_EPK'), syms['xcp_epk']))
    seg = find(root, 'MEMORY_SEGMENT')[0]
    sw = words(seg)
    if num(sw[5]) != syms['xcp_cal_work'] or num(sw[6]) != size_of(dies, typedef(dies, 'obs_calib_t')):
        bad('MEMORY_SEGMENT at %s size %s, nm: xcp_cal_work at 0x%08X' % (sw[5], sw[6],
                                                                        syms['xcp_cal_work']))
    if ('0x%08X' % syms['obs_calib']) not in sw[1]:
        bad('MEMORY_SEGMENT: the reference page obs_calib 0x%08X not named' % syms['obs_calib'])
    pages = find(seg, 'PAGE')
    if [words(p)[0] for p in pages] != ['0', '1'] or 'XCP_WRITE_ACCESS_NOT_ALLOWED' not in words(pages[0]):
        bad('MEMORY_SEGMENT: want page 0 (reference, not writable) and page 1')
    pl = find(root, 'PROTOCOL_LAYER')
    if len(pl) != 1 or words(pl[0])[8:10] != ['8', '8']:
        bad('PROTOCOL_LAYER: want MAX_CTO 8, MAX_DTO 8')
    daq = find(root, 'DAQ')
    if len(daq) != 1 or words(daq[0])[0] != 'DYNAMIC':
        bad('want one DAQ DYNAMIC block')
    ev = [words(e)[:3] for e in find(root, 'EVENT')]
    if [e[0] for e in ev] != ['block', 'can'] or [num(e[2]) for e in ev] != [0, 1]:
        bad('EVENTs %s, want block (0) and can (1)' % ev)
    can = find(root, 'XCP_ON_CAN')
    if len(can) != 1 or num(after(can[0], 'CAN_ID_MASTER')) != int(expect['cmd_id'], 0) or \
            num(after(can[0], 'CAN_ID_SLAVE')) != int(expect['res_id'], 0) or \
            num(after(can[0], 'BAUDRATE')) != 500000:
        bad('XCP_ON_CAN: want the master 0x%X, the slave 0x%X, 500000 bit/s'
            % (int(expect['cmd_id'], 0), int(expect['res_id'], 0)))

    # conversions: phys of raw by the inverse of RAT_FUNC's int = (b p) / f (a = c = d = e = 0)
    cms = {words(c)[0]: c for c in find(root, 'COMPU_METHOD')}
    def phys(cm, raw):
        co = [float(x) for x in after(cms[cm], 'COEFFS', 6)]
        if words(cms[cm])[2] != 'RAT_FUNC' or co[0] or co[2] or co[3] or co[4]:
            raise ValueError('%s: not a linear RAT_FUNC' % cm)
        return raw * co[5] / co[1]

    names = set()
    objs = [(m, 'MEASUREMENT') for m in find(root, 'MEASUREMENT')] + \
           [(c, 'CHARACTERISTIC') for c in find(root, 'CHARACTERISTIC')]
    covered = {'obs_output_t': set(), 'obs_calib_t': set()}
    meas = {}
    for b, kind in objs:
        w = words(b)
        name, long_id = w[0], w[1]
        if name in names:
            bad('%s defined twice' % name)
        names.add(name)
        ctype, _, path = long_id.split(':', 1)[0].partition('.')
        try:
            off, base = member(dies, typedef(dies, ctype), path)
        except KeyError:
            bad('%s %s: long identifier names %r, not a member in the DWARF' % (kind, name, long_id))
            continue
        paths = [path]
        if kind == 'CHARACTERISTIC' and w[2] == 'VAL_BLK':
            # an array of scalars: its elements, row by row, MATRIX_DIM of them
            n = int(after(b, 'MATRIX_DIM') or 0)
            if base['tag'] != 'DW_TAG_array_type' or n * size_of(dies, ref(dies, base)) != size_of(dies, base):
                bad('%s %s: VAL_BLK of %d, the member is not an array of that many' % (kind, name, n))
                continue
            base = strip(dies, ref(dies, base))
            paths = ['%s[%d]' % (path, i) for i in range(n)]
        if kind == 'MEASUREMENT':
            dtype, conv, addr = w[2], w[3], num(after(b, 'ECU_ADDRESS'))
            meas[name] = b
        else:
            addr, conv = num(w[3]), w[6]
            rl = [r for r in find(root, 'RECORD_LAYOUT') if words(r)[0] == w[4]]
            dtype = after(rl[0], 'FNC_VALUES', 2)[1] if rl else None
        link = after(b, 'SYMBOL_LINK', 2)
        sym = link[0] if link else None
        if sym not in syms:
            bad('%s %s: SYMBOL_LINK %s not in nm' % (kind, name, sym))
            continue
        if addr != syms[sym] + off or num(link[1]) != off:
            bad('%s %s: address 0x%08X, nm %s 0x%08X + DWARF offset %d of %s = 0x%08X'
                % (kind, name, addr, sym, syms[sym], off, path, syms[sym] + off))
        bsize, signed = int(base['DW_AT_byte_size'], 0), 'unsigned' not in base.get('DW_AT_encoding', '')
        if A2L_TYPES.get(dtype) != (bsize, signed):
            bad('%s %s: datatype %s, the member is %d bytes %s' % (kind, name, dtype, bsize,
                                                                   'signed' if signed else 'unsigned'))
        if conv not in cms:
            bad('%s %s: COMPU_METHOD %s not defined' % (kind, name, conv))
        if ctype in covered:
            covered[ctype].update(re.sub(r'\s', '', p) for p in paths)
    for ctype in covered:
        missing = [p for p in leaves(dies, typedef(dies, ctype)) if p not in covered[ctype]]
        if missing:
            bad('%s members without an A2L object: %s' % (ctype, ' '.join(missing[:8])))
    for col in columns:
        if col != 't_s' and col not in meas:
            bad('estimates CSV column %s has no MEASUREMENT' % col)
    if 'vx_mps' in meas:
        cm = words(meas['vx_mps'])[3]
        fs = float(expect['fs_vx'])
        for raw, want in ((1 << 30, fs / 2), (-(1 << 31), -fs), (1, fs / 2 ** 31)):
            got = phys(cm, raw)
            if abs(got - want) > 1e-12 * fs:
                bad('vx_mps: raw %d is %.12g m/s by %s, the full scale says %.12g' % (raw, got, cm,
                                                                                   want))


main()
for p in problems:
    print(p)
if not problems:
    print('a2l_check: ok')
sys.exit(1 if problems else 0)
