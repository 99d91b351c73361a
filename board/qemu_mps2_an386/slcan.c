/* UART1 as an SLCAN adapter (see slcan.h). The commands, as python-can's slcan interface and
 * the Lawicel CAN232/CANUSB protocol have them: Sn bit rate (only S6, 500 kbit/s, is the
 * board's bus), O open, C close, tIIILDD.. a standard frame, T/r/R (extended and remote
 * frames: accepted, never for the board), V version, N serial number, F status flags,
 * Zn time stamps off/on. CR answers success, BEL (0x07) refusal. The UART is polled: qemu's
 * CMSDK UART holds one byte and its character device waits until the guest has read it, so
 * nothing is lost between two polls. */
#include "slcan.h"

#include <stdbool.h>
#include "mps2.h"

#define LINE_MAX 32u   /* the longest command: "T" + 8 + 1 + 16 digits */
#define OK "\r"
#define ERR "\a"

static struct {
    slcan_rx_fn rx;
    bool open;
    bool stamps;
    bool overlong;       /* the current line went past LINE_MAX: refused at its CR */
    uint32_t n;
    uint32_t lost;
    uint32_t lines;
    char line[LINE_MAX];
} s;

void slcan_init(slcan_rx_fn rx)
{
    s.rx = rx;
    s.open = true;
    s.stamps = true;
    s.overlong = false;
    s.n = 0u;
    s.lost = 0u;
    s.lines = 0u;
    UART1->CTRL = UART1->CTRL | UART_CTRL_RXEN;
}

static void reply(const char *text)
{
    uint32_t n = 0u;
    while (text[n] != '\0') {
        n++;
    }
    mps2_uart_write(UART1, (const uint8_t *)text, n);
}

/* One hex digit's value, or 16 if it is none. */
static uint32_t hex_value(char c)
{
    uint32_t v = 16u;
    if ((c >= '0') && (c <= '9')) {
        v = (uint32_t)c - (uint32_t)'0';
    } else if ((c >= 'A') && (c <= 'F')) {
        v = (uint32_t)c - (uint32_t)'A' + 10u;
    } else if ((c >= 'a') && (c <= 'f')) {
        v = (uint32_t)c - (uint32_t)'a' + 10u;
    } else {
        /* not a digit */
    }
    return v;
}

/* n hex digits from line[at]: their value, or 0xFFFFFFFF if one is not a digit. */
static uint32_t hex_field(uint32_t at, uint32_t n)
{
    uint32_t v = 0u;
    uint32_t i;
    for (i = 0u; (i < n) && (v != 0xFFFFFFFFu); i++) {
        const uint32_t d = hex_value(s.line[at + i]);
        v = (d > 15u) ? 0xFFFFFFFFu : ((v << 4) | d);
    }
    return v;
}

/* "tIIILDD..": a standard frame for the board; its length must match its digits. */
static bool frame_in(void)
{
    uint8_t data[CAN_DLC];
    uint32_t id = 0u;
    uint32_t len = 0u;
    bool ok = s.open && (s.n >= 5u);
    if (ok) {
        id = hex_field(1u, 3u);
        len = hex_value(s.line[4]);
        ok = (id <= 0x7FFu) && (len <= CAN_DLC) && (s.n == (5u + (2u * len)));
    }
    if (ok) {
        uint32_t i;
        for (i = 0u; (i < len) && ok; i++) {
            const uint32_t b = hex_field(5u + (2u * i), 2u);
            ok = b <= 0xFFu;
            data[i] = (uint8_t)b;
        }
    }
    if (ok) {
        reply(OK);   /* the adapter's acknowledgement first, then whatever the board answers */
        (void)s.rx(id, data, len);
    }
    return ok;
}

/* One complete line (without its CR): the answer, and what it does. */
static void command(void)
{
    const char c = s.line[0];   /* (line[0] and line[1] are read only where n says so) */
    const char arg = s.line[1];
    bool ok = true;
    bool answered = false;   /* frame_in answers before the board's own reply */
    if (s.overlong || (s.n == 0u)) {
        ok = !s.overlong;    /* an empty line: what a master sends to resynchronise */
    } else if (c == 't') {
        ok = frame_in();
        answered = ok;
    } else if ((c == 'T') || (c == 'r') || (c == 'R')) {
        ok = s.open;   /* a valid frame on the bus, but never one the board receives */
    } else if (c == 'S') {
        ok = !s.open && (s.n == 2u) && (arg == '6');
    } else if ((c == 'O') && (s.n == 1u)) {
        ok = !s.open;
        s.open = true;
    } else if ((c == 'C') && (s.n == 1u)) {
        s.open = false;   /* closing a closed channel is no error (python-can starts so) */
    } else if ((c == 'Z') && (s.n == 2u) && ((arg == '0') || (arg == '1'))) {
        s.stamps = arg == '1';
    } else if ((c == 'V') && (s.n == 1u)) {
        reply("V1013");
    } else if ((c == 'N') && (s.n == 1u)) {
        reply("NEVO1");
    } else if ((c == 'F') && (s.n == 1u)) {
        reply("F00");
    } else {
        ok = false;
    }
    if (!answered) {
        reply(ok ? OK : ERR);
    }
}

uint32_t slcan_poll(void)
{
    uint32_t got = 0u;
    if ((UART1->STATE & UART_STATE_RXOVR) != 0u) {
        UART1->STATE = UART_STATE_RXOVR;   /* write 1 to clear */
        s.lost++;
    }
    while ((UART1->STATE & UART_STATE_RXFULL) != 0u) {
        const char c = (char)(UART1->DATA & 0xFFu);
        got = 1u;
        if (c == '\r') {
            command();
            s.lines++;
            s.n = 0u;
            s.overlong = false;
        } else if (c == '\n') {
            /* a line feed after the CR (a terminal's): nothing */
        } else if (s.n < LINE_MAX) {
            s.line[s.n] = c;
            s.n++;
        } else {
            if (!s.overlong) {
                s.lost++;
            }
            s.overlong = true;
        }
    }
    return got;
}

void slcan_send(const can_frame_t *f, uint32_t len, uint32_t ms)
{
    if (s.open) {
        char buf[CAN_SLCAN_MAX];
        const uint32_t n = can_slcan_format(buf, f, len, s.stamps ? ms : CAN_SLCAN_NO_STAMP);
        mps2_uart_write(UART1, (const uint8_t *)buf, n);
    }
}

uint32_t slcan_rx_lost(void)
{
    return s.lost;
}

uint32_t slcan_rx_lines(void)
{
    return s.lines;
}
