"""The CAN output checked with the field's own tools: python-can reads the captures (candump -l
logs with can.io, SLCAN text with its slcan interface), canmatrix loads the DBC and decodes
the frames. Nothing here uses the project's C code; the E2E profile 1 CRC is recomputed from
AUTOSAR's definition.

  can_check.py dbc DBC SIGNALS.md XCP_CMD_ID XCP_RES_ID
      the DBC parses; every estimates-CSV signal is in it; each signal's range covers its
      full scale (SIGNALS.md: the table of `calib --signals`; from 0 for an unsigned one);
      classic CAN, 8 bytes, Intel; nodes EVO (every message's transmitter) and VCU (every
      signal's receiver); each estimate's "not available" raw value (-32768 signed, 65535
      unsigned) in its value table and as its GenSigStartValue; the XCP identifiers in the
      network's comment (CM_ "...", read from the text: canmatrix drops it) and no message's
  can_check.py compare DBC CAPTURE REPLAY.csv PWM_HZ RATE_HZ
      every frame of CAPTURE (candump log, or SLCAN text when it starts with 't') has a good
      E2E CRC and counter; decoded with the DBC, every signal is within one DBC step of
      build/host/replay's estimate of the same sample (REPLAY.csv: every sample), the status
      word equal; a signal at its "not available" value only where the controller sends it
      (the mass before the replay's flags have EST_CONVERGED), and the mass always so there.
      Prints the largest error of each signal in DBC steps.
Exit status 0 when all holds, 1 otherwise.
"""
import contextlib
import csv
import io
import sys

with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
    import can                # python3-can
    import canmatrix.formats  # python3-canmatrix (prints the formats it lacks on import)

N_MSGS = 7
EST_CONVERGED = 0x2000   # firmware/observer.h OBS_ST_EST_CONVERGED
NOT_AVAILABLE = "not available"


def na_raw(s):
    """The raw value the signal's value table calls "not available", or None."""
    for raw, text in s.values.items():
        if text == NOT_AVAILABLE:
            return int(raw)
    return None


def load_dbc(path):
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        dbs = canmatrix.formats.loadp(path)
    return dbs[next(iter(dbs))]


def crc8_autosar(data, start, first):
    """AUTOSAR Crc_CalculateCRC8 (SAE J1850, poly 0x1D): init 0xFF or start ^ 0xFF, out ^ 0xFF."""
    reg = 0xFF if first else start ^ 0xFF
    for b in data:
        reg ^= b
        for _ in range(8):
            reg = ((reg << 1) ^ 0x1D) & 0xFF if reg & 0x80 else (reg << 1) & 0xFF
    return reg ^ 0xFF


def e2e_p01_crc(can_id, data):
    """E2E_P01 with data ID mode BOTH, CRC at byte 0: ID low byte, high byte, bytes 1..7."""
    crc = crc8_autosar([can_id & 0xFF], 0xFF, False)
    crc = crc8_autosar([(can_id >> 8) & 0xFF], crc, False)
    crc = crc8_autosar(data[1:], crc, False)
    return crc ^ 0xFF


def fail(msg):
    print("can_check: " + msg)
    sys.exit(1)


def cmd_dbc(dbc_path, signals_md, xcp_cmd, xcp_res):
    db = load_dbc(dbc_path)
    full_scale = {}
    for line in open(signals_md):
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 6 and cells[3] in ("Q15", "Q31"):
            full_scale[cells[1]] = float(cells[4])
    if not full_scale:
        fail("no signal table in " + signals_md)
    found = {}
    for frame in db.frames:
        if frame.size != 8 or frame.arbitration_id.extended or frame.is_fd:
            fail("%s: want a classic 11-bit frame of 8 bytes" % frame.name)
        for s in frame.signals:
            if not s.is_little_endian:
                fail("%s: not Intel byte order" % s.name)
            found[s.name] = s
    problems = []
    nodes = sorted(e.name for e in db.ecus)
    if nodes != ["EVO", "VCU"]:
        problems.append("nodes %s, want EVO and VCU" % nodes)
    for frame in db.frames:
        if frame.transmitters != ["EVO"]:
            problems.append("%s: transmitters %s, want EVO" % (frame.name, frame.transmitters))
        for s in frame.signals:
            if "VCU" not in s.receivers:
                problems.append("%s: receivers %s, want VCU" % (s.name, s.receivers))
    ids = {f.arbitration_id.id for f in db.frames}
    comment = [l for l in open(dbc_path) if l.startswith('CM_ "')]
    for xid in (xcp_cmd, xcp_res):
        if xid in ids:
            problems.append("XCP identifier 0x%X is a message's" % xid)
        if len(comment) != 1 or ("0x%03X" % xid) not in comment[0]:
            problems.append("XCP identifier 0x%03X not in the network comment" % xid)
    for name, fs in sorted(full_scale.items()):
        s = found.get(name)
        if s is None:
            problems.append("%s: not in the DBC" % name)
            continue
        lo, hi = float(s.min), float(s.max)
        if not (lo <= (-fs if s.is_signed else 0.0) and hi >= fs):
            problems.append("%s: range [%g, %g] does not cover the full scale %s%g"
                            % (name, lo, hi, "+-" if s.is_signed else "", fs))
        # The range must be reachable: the raw field holds it, "not available" aside.
        raw_hi = (2 ** (s.size - 1) - 1 if s.is_signed else 2 ** s.size - 2) * float(s.factor)
        if hi > raw_hi + 1e-9:
            problems.append("%s: max %g beyond what %d bits carry" % (name, hi, s.size))
        want_na = -2 ** (s.size - 1) if s.is_signed else 2 ** s.size - 1
        if na_raw(s) != want_na:
            problems.append("%s: value table %s, want %d \"%s\"" % (name, s.values, want_na,
                                                                   NOT_AVAILABLE))
        start = s.attributes.get("GenSigStartValue")
        if start is None or int(float(start)) != want_na:
            problems.append("%s: GenSigStartValue %s, want %d" % (name, start, want_na))
        print("  %-11s range +-%-10g full scale %-9g step %s %s" % (name, hi, fs, s.factor, s.unit))
    if "flags" not in found or len(found["flags"].values) < 8:
        problems.append("flags: no status word with value texts")
    if problems:
        fail("; ".join(problems))
    print("dbc: %d frames, %d signals parse; every signal's range covers its full scale"
          % (len(db.frames), len(found)))


def read_capture(path):
    """(time stamp or None, Message) for each frame of a candump log or an SLCAN capture."""
    with open(path, "rb") as f:
        head = f.read(1)
    if head in (b"t", b"T"):
        # python-can's slcan interface on a loopback "serial port" (pyserial's loop://, whose
        # buffer is small) fed with the capture one line at a time.
        lines = open(path, "rb").read().split(b"\r")
        bus = can.interface.Bus(interface="slcan", channel="loop://", sleep_after_open=0)
        out = []
        try:
            bus.serialPortOrig.reset_input_buffer()   # what the bus wrote when it opened
            for line in lines[:-1]:
                bus.serialPortOrig.write(line + b"\r")
                msg = bus.recv(timeout=1.0)
                if msg is None:
                    fail("%s: python-can read no frame from %r" % (path, line))
                out.append((None, msg))
        finally:
            bus.shutdown()
        return out
    return [(m.timestamp, m) for m in can.io.CanutilsLogReader(path)]


def cmd_compare(dbc_path, capture, replay_csv, pwm_hz, rate_hz):
    db = load_dbc(dbc_path)
    period = round(pwm_hz / rate_hz)
    rows = list(csv.DictReader(open(replay_csv)))
    frames = read_capture(capture)
    if not frames:
        fail("%s: no frames" % capture)
    by_id = {f.arbitration_id.id: f for f in db.frames}
    base = min(by_id)
    steps = {}
    not_avail = 0
    cycles = 0
    last_counter = None
    for i, (stamp, msg) in enumerate(frames):
        frame = by_id.get(msg.arbitration_id)
        if frame is None:
            fail("frame %d: identifier 0x%X not in the DBC" % (i, msg.arbitration_id))
        data = bytes(msg.data)
        m = msg.arbitration_id - base
        cycle = i // N_MSGS
        if m != i % N_MSGS:
            fail("frame %d: 0x%X out of the message order" % (i, msg.arbitration_id))
        if data[0] != e2e_p01_crc(msg.arbitration_id, data):
            fail("frame %d: E2E CRC 0x%02X, want 0x%02X" % (i, data[0], e2e_p01_crc(msg.arbitration_id, data)))
        decoded = frame.decode(data)
        counter = decoded[frame.name + "_Counter"].raw_value
        if counter != cycle % 15:
            fail("frame %d: counter %d in cycle %d" % (i, counter, cycle))
        if m == 0:
            if last_counter is not None and counter != (last_counter + 1) % 15:
                fail("frame %d: counter jumps" % i)
            last_counter = counter
            cycles += 1
        sample = cycle * period
        if stamp is not None and round(stamp * pwm_hz) != sample:
            fail("frame %d: time stamp %.6f is not sample %d's" % (i, stamp, sample))
        row = rows[sample]
        for s in frame.signals:
            if s.name.startswith(frame.name + "_"):
                continue
            value = decoded[s.name]
            if s.name == "flags":
                if value.raw_value != int(row["flags"], 16):
                    fail("frame %d: flags 0x%08x, replay 0x%s" % (i, value.raw_value, row["flags"]))
                continue
            converged = int(row["flags"], 16) & EST_CONVERGED != 0
            if value.raw_value == na_raw(s):
                if s.name != "mass_kg" or converged:
                    fail("frame %d: %s not available, replay flags %s" % (i, s.name, row["flags"]))
                not_avail += 1
                continue
            if s.name == "mass_kg" and not converged:
                fail("frame %d: mass_kg %s before EST_CONVERGED, not \"%s\""
                     % (i, value.phys_value, NOT_AVAILABLE))
            err = abs(float(value.phys_value) - float(row[s.name])) / float(s.factor)
            steps[s.name] = max(steps.get(s.name, 0.0), err)
    worst = max(steps.values())
    print("compare: %d cycles, %d frames of %s decoded by python-can + canmatrix against "
          "build/host/replay; max error in DBC steps:" % (cycles, len(frames), capture))
    print("  " + ", ".join("%s %.3f" % (k, v) for k, v in steps.items()))
    print("  %d signals \"%s\" (the mass before EST_CONVERGED)" % (not_avail, NOT_AVAILABLE))
    if worst > 1.0:
        fail("a signal is more than one DBC step from the host replay")


def main(argv):
    if len(argv) == 6 and argv[1] == "dbc":
        cmd_dbc(argv[2], argv[3], int(argv[4], 0), int(argv[5], 0))
    elif len(argv) == 7 and argv[1] == "compare":
        cmd_compare(argv[2], argv[3], argv[4], float(argv[5]), float(argv[6]))
    else:
        print(__doc__)
        sys.exit(2)


if __name__ == "__main__":
    main(sys.argv)
