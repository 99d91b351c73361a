"""An independent XCP master against `make qemu-serve` (tests/sh/xcp.sh): python-can's slcan
interface carries the frames, scapy's XCP layer (scapy.contrib.automotive.xcp) builds the
requests and dissects the answers, the A2L the calibration compiler wrote gives the addresses
and conversions, and build/host/replay's CSV of the same recording (every sample) is the
reference every measured value must meet within one LSB (plus the CSV's own rounding to nine
significant digits, which at 10 m/s is coarser than vx's LSB).

  xcp_check.py PORT A2L REC REPLAY SERVE_LOG NEW.bin BAD.bin BASE.bin

Checks, in order: CONNECT; GET_ID (the A2L's name) and the EPK at ADDR_EPK against the A2L's;
SHORT_UPLOAD of vx_mps between two GET_DAQ_CLOCKs, equal to the replay at a block's last sample
in between; a DAQ list of five signals on event 0 (the 1 kHz block, prescaler 3: five 32-bit
signals need more than half the bus at 1 kHz, docs/xcp.md "Bus load") for 2 s of DAQ clock,
every DTO within one LSB of the replay at its timestamp, none lost; a download of NEW.bin
(one changed gain), after which every DTO follows build/host/replay --calib-swap from the
block the board reports on (SERVE_LOG); a download of BAD.bin refused (ERR_OUT_OF_RANGE) with
the estimates unchanged (the same reference still holds, no second swap); SET_CAL_PAGE of both
ECU and XCP to page 0 (flash): GET_CAL_PAGE reads 0 for both, UPLOAD at the working page's
address reads BASE.bin's bytes (the reference page: the image's calibration, `calib --out-bin`
of the defaults) where NEW.bin's differ, DOWNLOAD there is ERR_WRITE_PROTECTED, and every DTO
from the block the board names follows build/host/replay --calib-swap of NEW.bin then BASE.bin.
One line per check; exit 1 if any failed, 2 if the setup could not run."""
import logging
import re
import subprocess
import sys
import tempfile
import time

logging.getLogger('scapy').setLevel(logging.ERROR)
import can  # noqa: E402
from scapy.contrib.automotive.xcp import cto_commands_master as m  # noqa: E402
from scapy.contrib.automotive.xcp.xcp import CTORequest, CTOResponse, DTO  # noqa: E402

CMD_ID, RES_ID = 0x7F0, 0x7F1
SIGNALS = ['id_A', 'Tm_Nm', 'wm_radps', 'vx_mps', 'ax_mps2']   # id_A (2 bytes) fits ODT 0
PRESCALER = 3
DECIM = 20
ERR_OUT_OF_RANGE, ERR_CMD_BUSY, ERR_WRITE_PROTECTED = 0x22, 0x10, 0x23
CAL_ECU, CAL_XCP = 0x01, 0x02

failed = []


def check(what, ok, detail=''):
    print('%s %s%s' % ('ok  ' if ok else 'FAIL', what, (': ' + detail) if detail and not ok else ''))
    if not ok:
        failed.append(what)
    return ok


def parse_a2l(path):
    """MEASUREMENTs (address, type, COMPU_METHOD factor), the EPK and its address."""
    text = open(path).read()
    cm = {}
    for name, coeffs in re.findall(r'/begin COMPU_METHOD (\S+) .*?COEFFS ([^\n]+)', text, re.S):
        a, b, c, d, e, f = (float(x) for x in coeffs.split())
        # RAT_FUNC: internal = (a x^2 + b x + c) / (d x^2 + e x + f); here b and f alone
        if a or c or d or e:
            raise ValueError('COMPU_METHOD %s is not linear through 0' % name)
        cm[name] = f / b
    meas = {}
    for name, body in re.findall(r'/begin MEASUREMENT (\S+) "[^"]*"\s*(.*?)/end MEASUREMENT', text, re.S):
        words = body.split()
        addr = re.search(r'ECU_ADDRESS (0x[0-9A-Fa-f]+)', body)
        if addr and words[1] in cm:
            meas[name] = (int(addr.group(1), 16), words[0], cm[words[1]])
    epk = re.search(r'EPK "([^"]*)"', text).group(1)
    epk_addr = int(re.search(r'ADDR_EPK (0x[0-9A-Fa-f]+)', text).group(1), 16)
    seg = re.search(r'DATA RAM INTERN (0x[0-9A-Fa-f]+) (0x[0-9A-Fa-f]+)', text)
    return meas, epk, epk_addr, int(seg.group(1), 16), int(seg.group(2), 16)


def replay_rows(replay, rec, swaps=()):
    """Each block's last sample of build/host/replay's CSV: {sample: {column: value}}, with the
    calibration swaps (block, image) in order."""
    with tempfile.NamedTemporaryFile(suffix='.csv') as csv:
        cmd = [replay, '--in', rec, '--out', csv.name]
        for swap in swaps:
            cmd += ['--calib-swap', '%d:%s' % swap]
        subprocess.run(cmd, check=True)
        rows = {}
        with open(csv.name) as f:
            cols = f.readline().rstrip('\n').split(',')
            want = [cols.index(s) for s in SIGNALS]
            for k, line in enumerate(f):
                if k % DECIM == DECIM - 1:
                    v = line.split(',')
                    rows[k] = [float(v[i]) for i in want]
    return rows


class Master:
    def __init__(self, port):
        self.bus = can.interface.Bus(interface='slcan', channel='socket://127.0.0.1:%d' % port,
                                     bitrate=500000, sleep_after_open=0.2)
        self.dtos = []   # (arrival order) raw DTO packets

    def frame(self, timeout):
        msg = self.bus.recv(timeout)
        if msg is None or msg.arbitration_id != RES_ID:
            return None
        data = bytes(msg.data)
        if data and data[0] < 0xFC:
            self.dtos.append(data)
            return None
        return data

    def send(self, req, timeout=5.0):
        """One command; its response packet (positive or error) as scapy dissects it."""
        raw = bytes(CTORequest() / req)
        self.bus.send(can.Message(arbitration_id=CMD_ID, data=raw, is_extended_id=False))
        end = time.time() + timeout
        while time.time() < end:
            data = self.frame(0.2)
            if data is not None and data[0] in (0xFF, 0xFE):
                res = CTOResponse(data)
                res.answers(CTORequest(raw))
                return res
        raise TimeoutError('no answer to %s' % req.name)

    def ok(self, req):
        res = self.send(req)
        if res.packet_code != 0xFF:
            raise RuntimeError('%s: error packet %s' % (req.name, bytes(res).hex()))
        return res.payload

    def upload_text(self, n):
        out = b''
        while len(out) < n:
            k = min(7, n - len(out))
            out += bytes(self.ok(m.Upload(nr_of_data_elements=k)).element)
        return out

    def clock(self):
        return int(self.ok(m.GetDaqClock()).receive_timestamp)

    def collect(self, seconds_of_samples, pwm_hz=20000):
        """Read DTOs until the DAQ clock has advanced by the given span."""
        start = self.clock()
        while (self.clock() - start) & 0xFFFFFFFF < seconds_of_samples * pwm_hz:
            end = time.time() + 0.5
            while time.time() < end:
                self.frame(0.05)
        return start

    def download(self, addr, image):
        """The whole image, 6 bytes a DOWNLOAD (ERR_CMD_BUSY: the same one again); the last
        DOWNLOAD's response packet."""
        self.ok(m.SetMta(address=addr))
        res = None
        for at in range(0, len(image), 6):
            chunk = image[at:at + 6]
            for _ in range(100):
                res = self.send(m.Download(nr_of_data_elements=len(chunk), data_elements=chunk))
                if res.packet_code == 0xFF or bytes(res)[1] != ERR_CMD_BUSY:
                    break
                time.sleep(0.02)
            if res.packet_code != 0xFF:
                break
        return res


def dto_samples(dtos, sizes):
    """Whole list samples from the DTO stream (PID 0 with the timestamp, then PIDs 1..):
    [(timestamp, [raw values])]."""
    out, cur = [], None
    for d in dtos:
        pid = d[0]
        if pid == 0:
            first = DTO(d[1:])   # scapy: the timestamp (4 bytes, Intel) and the data
            cur = (int.from_bytes(bytes(first.timestamp), 'little'), [bytes(first.data)])
        elif cur is not None and pid == len(cur[1]):
            cur[1].append(d[1:])
        else:
            cur = None
            continue
        if cur is not None and len(cur[1]) == len(sizes):
            vals = [int.from_bytes(b[:n], 'little', signed=True) for b, n in zip(cur[1], sizes)]
            out.append((cur[0], vals))
            cur = None
    return out


def compare(what, samples, rows, factors, first=None, last=None):
    bad, n = [], 0
    for ts, vals in samples:
        if (first is not None and ts < first) or (last is not None and ts > last):
            continue
        ref = rows.get(ts)
        if ref is None:
            bad.append('t=%d: no replay row (beyond the recording?)' % ts)
            continue
        n += 1
        for s, v, r, f in zip(SIGNALS, vals, ref, factors):
            # one LSB, and the CSV's own rounding (%.9g: half a unit of its 9th digit)
            if abs(v * f - r) > f * 1.0000001 + 5e-9 * abs(r):
                bad.append('t=%d %s: %.9g, replay %.9g (LSB %.3g)' % (ts, s, v * f, r, f))
    check('%s: %d list samples, every value within one LSB of the replay' % (what, n),
          n > 0 and not bad, '; '.join(bad[:3]))
    return n


def none_lost(what, samples, first=None, last=None, late=0):
    """Every DTO PRESCALER blocks after the one before; up to `late` of them one block later
    (under QEMU's real-time clock a background block that runs long, around a calibration's
    download or swap, can overrun, and its event then comes a block late: 3 of 9 runs on 2
    cores, once at a swap's block and once 31 blocks after one), each named in the line."""
    ts = [t for t, _ in samples if (first is None or t >= first) and (last is None or t <= last)]
    step = PRESCALER * DECIM
    slips = [(a, b) for a, b in zip(ts, ts[1:]) if b - a == step + DECIM]
    gaps = [(a, b) for a, b in zip(ts, ts[1:]) if b - a != step and b - a != step + DECIM]
    note = ''
    if slips:
        note = '; one block late at %s' % ', '.join('block %d' % (b // DECIM) for _, b in slips)
    check('%s: none lost (timestamps %d samples apart%s)' % (what, step, note),
          len(ts) > 1 and not gaps and len(slips) <= late, 'gaps %s, late %s' % (gaps[:3], slips[:3]))


def swap_block(log, after, wait=10.0):
    end = time.time() + wait
    while time.time() < end:
        found = re.findall(r'calibration crc32=(\d+) from block (\d+)', open(log).read())
        if len(found) > after:
            return int(found[after][1]), len(found)
        time.sleep(0.1)
    return None, 0


def cal_page(x, mode):
    return int(x.ok(m.GetCalPage(access_mode=mode, data_segment_num=0)).logical_data_page_number)


def back_to_flash(x, log, ref, images, daq):
    """SET_CAL_PAGE ECU and XCP to page 0 after the accepted download: the reference page runs
    again, the master reads it and cannot write it."""
    rec, replay, swapped = ref
    cal_addr, new_bin, base_bin = images
    block, factors, sizes = daq
    new, base = open(new_bin, 'rb').read(), open(base_bin, 'rb').read()
    check('GET_CAL_PAGE after the download: ECU and XCP on page 1 (working)',
          (cal_page(x, CAL_ECU), cal_page(x, CAL_XCP)) == (1, 1))
    x.ok(m.SetCalPage(mode=CAL_ECU | CAL_XCP, data_segment_num=0, data_page_num=0))
    block2, _ = swap_block(log, 1)
    check('SET_CAL_PAGE 0: the board swapped the flash page in (its console names the block)',
          block2 is not None)
    if block2 is None:
        return
    check('GET_CAL_PAGE: ECU and XCP on page 0', (cal_page(x, CAL_ECU), cal_page(x, CAL_XCP)) == (0, 0))
    at = next(i for i in range(len(new)) if new[i] != base[i])
    n = min(7, len(new) - at)
    got = bytes(x.ok(m.ShortUpload(nr_of_data_elements=n, address=cal_addr + at)).element)
    check('UPLOAD at the working page\'s address on page 0 reads the flash page (byte %d on)' % at,
          got == base[at:at + n] and got != new[at:at + n], got.hex())
    x.ok(m.SetMta(address=cal_addr + at))
    res = x.send(m.Download(nr_of_data_elements=1, data_elements=new[at:at + 1]))
    check('DOWNLOAD on page 0: ERR_WRITE_PROTECTED',
          res.packet_code == 0xFE and bytes(res)[1] == ERR_WRITE_PROTECTED, bytes(res).hex())
    x.collect(0.5)
    back = replay_rows(replay, rec, [(block, new_bin), (block2, base_bin)])
    samples = dto_samples(x.dtos, sizes)
    k2 = block2 * DECIM
    n = compare('DAQ from block %d on: build/host/replay --calib-swap %d:NEW --calib-swap %d:BASE' %
                (block2, block, block2), samples, back, factors, first=k2)
    differs = any(abs(back[t][i] - swapped[t][i]) > factors[i] for t, _ in samples
                  if t >= k2 and t in back for i in range(len(SIGNALS)))
    check('page 0 shows: the values leave the download\'s replay after the switch', n > 0 and differs)
    none_lost('DAQ over the whole run (swaps at blocks %d, %d)' % (block, block2), samples,
              late=3)   # two downloads and a swap to page 0


def main():
    port, a2l, rec, replay, log, new_bin, bad_bin, base_bin = sys.argv[1:9]
    meas, epk, epk_addr, cal_addr, cal_size = parse_a2l(a2l)
    factors = [meas[s][2] for s in SIGNALS]
    sizes = [2 if meas[s][1] in ('SWORD', 'UWORD') else 4 for s in SIGNALS]
    base = replay_rows(replay, rec)
    x = Master(int(port))

    r = x.ok(m.Connect(connection_mode=0))
    check('CONNECT: CAL/PAG and DAQ', (r.resource.cal_pag, r.resource.daq) == (1, 1))
    r = x.ok(m.GetId(identification_type=1))
    check('GET_ID: the A2L\'s name', x.upload_text(int(r.length)) == b'ev_observer')
    x.ok(m.SetMta(address=epk_addr))
    check('EPK at the A2L\'s ADDR_EPK is the A2L\'s', x.upload_text(len(epk)) == epk.encode())

    addr, _, f = meas['vx_mps']
    c0 = x.clock()
    r = x.ok(m.ShortUpload(nr_of_data_elements=4, address=addr))
    c1 = x.clock()
    v = int.from_bytes(bytes(r.element), 'little', signed=True) * f
    near = [k for k in range(c0 - DECIM, c1 + 1) if k in base and abs(base[k][3] - v) <= f + 5e-9 * abs(v)]
    check('SHORT_UPLOAD vx_mps at the A2L\'s address %#x: %.6g m/s, the replay\'s at a block end in '
          'samples %d..%d' % (addr, v, c0 - DECIM, c1), bool(near))

    # what scapy's DTO dissection needs to know: the identification field, the timestamp size
    x.ok(m.GetDaqProcessorInfo())
    r = x.ok(m.GetDaqResolutionInfo())
    check('DAQ clock: a tick is one PWM period (50 x 1 us)',
          (int(r.timestamp_ticks), int(r.timestamp_mode) >> 4) == (50, 3))
    x.ok(m.FreeDaq())
    x.ok(m.AllocDaq(daq_count=1))
    x.ok(m.AllocOdt(daq_list_num=0, odt_count=len(SIGNALS)))
    for i in range(len(SIGNALS)):
        x.ok(m.AllocOdtEntry(daq_list_num=0, odt_num=i, odt_entries_count=1))
    for i, s in enumerate(SIGNALS):
        x.ok(m.SetDaqPtr(daq_list_num=0, odt_num=i, odt_entry_num=0))
        x.ok(m.WriteDaq(bit_offset=0xFF, size_of_daq_element=sizes[i], address=meas[s][0]))
    x.ok(m.SetDaqListMode(mode=0x10, daq_list_num=0, event_channel_num=0,
                          transmission_rate_prescaler=PRESCALER, daq_list_prio=0))
    x.ok(m.StartStopDaqList(mode=2, daq_list_number=0))
    x.ok(m.StartStopSynch(mode=1))
    t_daq = x.collect(2.0)
    samples = dto_samples(x.dtos, sizes)
    t_end = samples[-1][0] if samples else 0
    check('DAQ: 2 s of the 1 kHz event (prescaler %d) measured' % PRESCALER,
          t_end - samples[0][0] >= 2 * 20000 - PRESCALER * DECIM if samples else False)
    compare('DAQ before the download', samples, base, factors)
    none_lost('DAQ before the download', samples)

    image = open(new_bin, 'rb').read()
    check('the working page is the image\'s size (A2L MEMORY_SEGMENT)', len(image) == cal_size)
    res = x.download(cal_addr, image)
    check('DOWNLOAD of the changed calibration accepted', res.packet_code == 0xFF)
    block, swaps = swap_block(log, 0)
    check('the board swapped it in (its console names the block)', block is not None)
    if block is None:
        return
    x.collect(0.5)
    swapped = replay_rows(replay, rec, [(block, new_bin)])
    samples = dto_samples(x.dtos, sizes)
    k0 = block * DECIM
    compare('DAQ before the swap\'s block', samples, base, factors, last=k0 - 1)
    n = compare('DAQ from block %d on: build/host/replay --calib-swap %d' % (block, block),
                samples, swapped, factors, first=k0)
    differs = any(abs(base[t][i] - swapped[t][i]) > factors[i] for t, _ in samples if t >= k0
                  and t in base for i in range(len(SIGNALS)))
    check('the changed gain shows: the swapped replay differs from the first after the swap',
          n > 0 and differs)

    bad = open(bad_bin, 'rb').read()
    t_bad = x.clock()
    res = x.download(cal_addr, bad)
    check('DOWNLOAD of a corrupted image refused: ERR_OUT_OF_RANGE',
          res.packet_code == 0xFE and bytes(res)[1] == ERR_OUT_OF_RANGE, bytes(res).hex())
    x.collect(0.3)
    samples = dto_samples(x.dtos, sizes)
    compare('DAQ after the refusal: the estimates unchanged', samples, swapped, factors,
            first=t_bad)
    check('no second swap', swap_block(log, 1, wait=0.5)[0] is None)
    back_to_flash(x, log, (rec, replay, swapped), (cal_addr, new_bin, base_bin),
                  (block, factors, sizes))
    x.ok(m.StartStopSynch(mode=0))
    x.ok(m.Disconnect())
    x.bus.shutdown()


if __name__ == '__main__':
    try:
        main()
    except (OSError, RuntimeError, TimeoutError, ValueError, IndexError, AttributeError) as e:
        print('FAIL the master could not go on: %s: %s' % (type(e).__name__, e))
        sys.exit(2)
    sys.exit(1 if failed else 0)
