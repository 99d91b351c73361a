"""A master's script for replay --can-rx (tests/sh/xcp_replay.sh), and the checks of what it did.

  xcp_rx.py script OUT.log NM_FILE|- BASE.bin NEW.bin T_DOWNLOAD T_PAGE0
      a candump -l log of XCP commands (bytes per ASAM MCD-1 XCP 1.x, docs/xcp.md, built here
      by hand): CONNECT; SET_MTA and DOWNLOAD of every run of bytes in which NEW.bin differs
      from BASE.bin, the last one to the working page's end (so its CRC, and the commit), the
      last DOWNLOAD at T_DOWNLOAD s; SET_CAL_PAGE ECU+XCP to page 0 at T_PAGE0 s; foreign frames
      between them. The working page's address is xcp_cal_work's in NM_FILE, or the host's
      default map's ("-": XCP_HOST_BASE + 1 x XCP_HOST_STRIDE, host_sim/hal/xcp_host.h).
      Prints the blocks a board runs the two pages from, by the rule of docs/xcp.md (a frame
      stamped t reaches the slave after the first sample at t or later; the PWM task takes a
      calibration at the close of the block it is in then): "B1 B2".
  xcp_rx.py flood OUT.log SECONDS
      received frames back to back at the bus's full rate (each frame as long as its most
      bits at 500 kbit/s, 47 + 8 n + (33 + 8 n) / 4, docs/xcp.md "Bus load") for SECONDS from
      0.1 s: foreign identifiers and XCP commands (CONNECT, GET_STATUS, SET_MTA to the host
      map's working page, BUILD_CHECKSUM over it, SYNCH, an unknown one); prints their count.
  xcp_rx.py budget LOG PER_BLOCK
      at most PER_BLOCK responses on 0x7F1 in any block of LOG (a response's stamp is the
      samples run when it was sent, so the blocks closed by then are stamp x 20 kHz / 20: the
      count the budget goes by), and some.
  xcp_rx.py check RUN.csv BASE.csv NEW.csv B1 B2 LOG N_CMDS
      RUN.csv (the replay with the script) equals BASE.csv (the default params) in every
      column before block B1; from B1 to B2 its torques (Tm, Tw, Tas: no state between them and
      the changed field) equal NEW.csv's (the changed params from the start) and differ from
      BASE.csv's; from B2 on they are BASE.csv's again. LOG has one positive response (0xFF)
      on 0x7F1 per command, N_CMDS of them, each after its command.
"""
import sys

CMD_ID, RES_ID = 0x7F0, 0x7F1
PWM_HZ, DECIM = 20000, 20
HOST_CAL_ADDR = 0x20000000 + 1 * 0x00010000
TORQUES = ['Tm_Nm', 'Tw_Nm', 'Tas_Nm']


def le32(v):
    return bytes([(v >> (8 * i)) & 0xFF for i in range(4)])


def line(t_s, can_id, data):
    us = int(round(t_s * 1e6))
    return '(%010d.%06d) can0 %03X#%s\n' % (us // 1000000, us % 1000000, can_id, data.hex().upper())


def first_block(t_s):
    """The first block run with a calibration whose command is stamped t_s."""
    k = -(-int(round(t_s * 1e6)) * PWM_HZ // 1000000)   # first sample at t or later
    b = k // DECIM
    return b + 2 if k % DECIM == DECIM - 1 else b + 1


def runs(a, b):
    """[start, end) of every run of differing bytes."""
    out, i = [], 0
    while i < len(a):
        if a[i] != b[i]:
            j = i
            while j < len(a) and a[j] != b[j]:
                j += 1
            out.append([i, j])
            i = j
        else:
            i += 1
    return out


def script(out, nm, base_bin, new_bin, t_dl, t_page):
    cal = HOST_CAL_ADDR
    if nm != '-':
        for ln in open(nm):
            w = ln.split()
            if w and w[-1] == 'xcp_cal_work':
                cal = int(w[0], 16)
    base, new = open(base_bin, 'rb').read(), open(new_bin, 'rb').read()
    r = runs(base, new)
    r[-1][1] = len(new)   # the commit: the download that writes the page's last byte
    cmds = [bytes([0xFF, 0x00])]   # CONNECT normal
    for a, b in r:
        cmds.append(bytes([0xF6, 0, 0, 0]) + le32(cal + a))   # SET_MTA
        for at in range(a, b, 6):
            chunk = new[at:min(b, at + 6)]
            cmds.append(bytes([0xF0, len(chunk)]) + chunk)   # DOWNLOAD
    t0 = t_dl - 0.001 * (len(cmds) - 1)
    with open(out, 'w') as f:
        for i, c in enumerate(cmds):
            f.write(line(t0 + 0.001 * i, CMD_ID, c))
            f.write(line(t0 + 0.001 * i + 0.0002, 0x123, bytes([i, 1, 2, 3])))   # not the slave's
        f.write(line(t_page, CMD_ID, bytes([0xEB, 0x03, 0x00, 0x00])))   # SET_CAL_PAGE ECU|XCP, 0, 0
    print(first_block(t_dl), first_block(t_page))
    return 0


def frame_s(n):
    return (47 + 8 * n + (33 + 8 * n) // 4) / 500000.0


def flood(out, seconds):
    a = le32(HOST_CAL_ADDR)
    mix = [(0x123, bytes(range(8))), (CMD_ID, bytes([0xFF, 0x00])), (0x3A0, bytes(8)),
           (CMD_ID, bytes([0xFD])), (CMD_ID, bytes([0xF6, 0, 0, 0]) + a),
           (CMD_ID, bytes([0xF3, 0, 0, 0, 0x40, 0x02, 0, 0])), (0x7FF, bytes([0xAA] * 8)),
           (CMD_ID, bytes([0xFC])), (CMD_ID, bytes([0xC0]))]
    t, n = 0.1, 0
    with open(out, 'w') as f:
        while t < 0.1 + seconds:
            can_id, data = mix[n % len(mix)]
            f.write(line(t, can_id, data))
            t += frame_s(len(data))
            n += 1
    print(n)
    return 0


def budget(log, per_block):
    count = {}
    for ln in open(log):
        if ' %03X#' % RES_ID in ln:
            us = int(ln[1:11]) * 1000000 + int(ln[12:18])
            b = (us * PWM_HZ // 1000000) // DECIM   # the blocks closed by then
            count[b] = count.get(b, 0) + 1
    worst = max(count.values()) if count else 0
    print('%d responses in %d blocks, at most %d in one' % (sum(count.values()), len(count), worst))
    return 0 if count and worst <= int(per_block) else 1


def read_csv(path):
    with open(path) as f:
        cols = f.readline().rstrip('\n').split(',')
        return cols, [ln.rstrip('\n').split(',') for ln in f]


def check(run_csv, base_csv, new_csv, b1, b2, log, n_cmds):
    cols, run = read_csv(run_csv)
    _, base = read_csv(base_csv)
    _, new = read_csv(new_csv)
    k1, k2 = int(b1) * DECIM, int(b2) * DECIM
    tq = [cols.index(c) for c in TORQUES]
    bad = []
    if not (len(run) == len(base) == len(new) and k1 < k2 < len(run)):
        bad.append('rows: %d, %d, %d; switch samples %d, %d' % (len(run), len(base), len(new), k1, k2))
    else:
        first = next((k for k in range(k1) if run[k] != base[k]), None)
        if first is not None:
            bad.append('sample %d before block %s differs from the base replay' % (first, b1))
        for k in range(k1, k2):
            if any(run[k][i] != new[k][i] for i in tq):
                bad.append('sample %d: %s, the changed params from the start %s' %
                           (k, [run[k][i] for i in tq], [new[k][i] for i in tq]))
                break
        if all(run[k][tq[0]] == base[k][tq[0]] for k in range(k1, k2)):
            bad.append('Tm from block %s to %s is the base replay\'s: the download did not show' % (b1, b2))
        for k in range(k2, len(run)):
            if any(run[k][i] != base[k][i] for i in tq):
                bad.append('sample %d after page 0 (block %s): %s, the base %s' %
                           (k, b2, [run[k][i] for i in tq], [base[k][i] for i in tq]))
                break
    res = [ln for ln in open(log) if ' %03X#' % RES_ID in ln]
    if len(res) != int(n_cmds) or any(not ln.rstrip().split('#')[1].startswith('FF') for ln in res):
        bad.append('responses on 0x%03X: %d, want %d positive: %s' % (RES_ID, len(res), int(n_cmds),
                                                                     [ln.split()[-1] for ln in res][:4]))
    for b in bad:
        print(b)
    if not bad:
        print('%d samples: the base replay before block %s, the changed torques to block %s, the base'
              ' torques after; %d positive responses' % (len(run), b1, b2, len(res)))
    return 1 if bad else 0


if __name__ == '__main__':
    if len(sys.argv) == 8 and sys.argv[1] == 'script':
        sys.exit(script(sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5], float(sys.argv[6]),
                        float(sys.argv[7])))
    if len(sys.argv) == 4 and sys.argv[1] == 'flood':
        sys.exit(flood(sys.argv[2], float(sys.argv[3])))
    if len(sys.argv) == 4 and sys.argv[1] == 'budget':
        sys.exit(budget(sys.argv[2], sys.argv[3]))
    if len(sys.argv) == 9 and sys.argv[1] == 'check':
        sys.exit(check(*sys.argv[2:9]))
    print(__doc__)
    sys.exit(2)
