"""A flood of received frames on the QEMU board's SLCAN UART (board/qemu_mps2_an386/run.sh flood):
connects to 127.0.0.1:PORT (qemu's UART1, a TCP server that waits for it), writes SLCAN lines
as fast as the UART takes them (qemu hands the guest a byte when it has read the last; the
client keeps WINDOW lines unanswered, so that one is always waiting) until the board's frames
are stamped STOP_MS (ms, below 60 000), and writes everything the board sent to CAPTURE when
qemu closes the connection at the run's end. (The flood stops before the end so that nothing
sent is unread then: a socket closed with unread data is reset, and a reset may drop what the
board sent last before the client read it.)

  slcan_flood.py PORT CAPTURE CAL_ADDR STOP_MS

The lines, in a repeating mix: frames of foreign identifiers (standard, extended, remote: the
board is not their receiver) and XCP commands on 0x7F0 (CONNECT, GET_STATUS, GET_DAQ_CLOCK,
SET_MTA to the working page at CAL_ADDR and BUILD_CHECKSUM over it, the most expensive command,
an UPLOAD, SYNCH, an unknown command). Prints one line: "flood: N lines sent until STOP_MS ms, A
answered (B BEL), R XCP responses, S s of wall time"."""
import socket
import sys
import threading
import time


def t_line(can_id, data):
    return 't%03X%d%s\r' % (can_id, len(data), data.hex().upper())


def mix(cal_addr):
    """The lines, each as bytes."""
    a = cal_addr.to_bytes(4, 'little')
    lines = [
        t_line(0x123, bytes(range(8))),
        t_line(0x7F0, bytes([0xFF, 0x00])),                      # CONNECT
        t_line(0x3A0, bytes(8)),                                 # an estimate's identifier
        t_line(0x7F0, bytes([0xFD])),                            # GET_STATUS
        'T1ABCDEF08%s\r' % ('55' * 8),                           # extended
        t_line(0x7F0, bytes([0xDC])),                            # GET_DAQ_CLOCK
        'r1232\r',                                               # remote
        t_line(0x7F0, bytes([0xF6, 0, 0, 0]) + a),               # SET_MTA the working page
        t_line(0x7F0, bytes([0xF3, 0, 0, 0, 0x40, 0x02, 0, 0])),  # BUILD_CHECKSUM 576 bytes
        t_line(0x000, b''),
        t_line(0x7F0, bytes([0xF6, 0, 0, 0]) + a),
        t_line(0x7F0, bytes([0xF5, 0x07])),                      # UPLOAD 7
        t_line(0x7FF, bytes([0xAA] * 8)),
        t_line(0x7F0, bytes([0xFC])),                            # SYNCH
        t_line(0x7F0, bytes([0xC0])),                            # unknown
    ]
    return [ln.encode() for ln in lines]


WINDOW = 32   # lines sent and not yet answered: the UART always has the next one waiting


class Board:
    """What the board sends, parsed as it comes: its answers (a bare CR, or BEL) to the lines
    sent, and the ms stamp of its last frame."""

    def __init__(self, sock):
        self.sock, self.got, self.cur = sock, bytearray(), bytearray()
        self.answered, self.bel, self.last_ms = 0, 0, -1
        self.cond, self.done = threading.Condition(), False

    def take(self, b):
        for c in b:
            if c == 0x07:
                self.answered += 1
                self.bel += 1
            elif c == 0x0D:
                if not self.cur:
                    self.answered += 1
                elif self.cur[:1] == b't' and len(self.cur) >= 9:
                    self.last_ms = int(self.cur[-4:], 16)
                self.cur = bytearray()
            else:
                self.cur.append(c)

    def read(self):
        while True:
            try:
                b = self.sock.recv(65536)
            except OSError:
                b = b''
            with self.cond:
                if not b:
                    self.done = True
                    self.cond.notify_all()
                    return
                self.got.extend(b)
                self.take(b)
                self.cond.notify_all()


def connect(port):
    end = time.time() + 30
    while True:
        try:
            return socket.create_connection(('127.0.0.1', port), 1)
        except OSError:
            if time.time() > end:
                return None
            time.sleep(0.1)


def main():
    port, capture, cal_addr, stop_ms = int(sys.argv[1]), sys.argv[2], int(sys.argv[3], 0), int(sys.argv[4])
    lines = mix(cal_addr)
    s = connect(port)
    if s is None:
        print('flood: qemu did not listen on 127.0.0.1:%d' % port)
        return 2
    s.settimeout(None)
    board = Board(s)
    t0 = time.time()
    th = threading.Thread(target=board.read, daemon=True)
    th.start()
    sent = 0
    while True:
        with board.cond:
            while not board.done and board.last_ms < stop_ms and sent - board.answered >= WINDOW:
                board.cond.wait(0.5)
            if board.done or board.last_ms >= stop_ms:
                break
        try:
            s.sendall(lines[sent % len(lines)])
        except OSError:
            break
        sent += 1
    with board.cond:
        while not board.done:
            board.cond.wait(0.5)
    wall = time.time() - t0
    s.close()
    open(capture, 'wb').write(bytes(board.got))
    res = bytes(board.got).count(b't7F1')
    print('flood: %d lines sent until %d ms, %d answered (%d BEL), %d XCP responses, %.1f s of wall '
          'time' % (sent, stop_ms, board.answered, board.bel, res, wall))
    return 0


if __name__ == '__main__':
    sys.exit(main())
