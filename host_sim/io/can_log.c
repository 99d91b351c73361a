/* candump -l and SLCAN captures (see can_log.h). */
#include "can_log.h"

#include <math.h>
#include <stdarg.h>
#include <string.h>

#include "can_dbc.h"

#define LINE_MAX_CHARS 256u

unsigned long long can_sample_us(unsigned long long sample, uint32_t pwm_hz)
{
    return sample * 1000000ull / pwm_hz;
}

unsigned long long can_rx_sample(unsigned long long t_us, uint32_t pwm_hz)
{
    return (t_us * pwm_hz + 999999ull) / 1000000ull;
}

int can_rx_standard(const can_frame_t *fr, int dlc)
{
    return dlc >= 0 && fr->id <= 0x7FFu;
}

void can_log_line(FILE *f, const can_frame_t *fr, uint32_t len, unsigned long long t_us)
{
    unsigned i;
    fprintf(f, "(%010llu.%06llu) can0 %03lX#", t_us / 1000000ull, t_us % 1000000ull,
            (unsigned long)fr->id);
    for (i = 0; i < len && i < CAN_DLC; i++) {
        fprintf(f, "%02X", fr->data[i]);
    }
    fputc('\n', f);
}

void can_reader_open(can_reader_t *r, FILE *f, const char *path, const can_calib_t *c,
                     uint32_t pwm_hz)
{
    memset(r, 0, sizeof *r);
    r->f = f;
    r->path = path;
    r->calib = c;
    r->pwm_hz = pwm_hz;
    r->slcan = -1;
}

int can_capture_kind(FILE *f)
{
    int ch = getc(f);
    while (ch == '\r' || ch == '\n') {
        ch = getc(f);   /* an SLCAN adapter's acknowledgements of what it was sent */
    }
    if (ch == EOF) {
        return 0;
    }
    (void)ungetc(ch, f);
    return ch == '(' || ch == 't' || ch == 'T';
}

static int report(char *why, size_t whylen, const can_reader_t *r, const char *fmt, ...)
{
    va_list ap;
    int n = snprintf(why, whylen, "%lu: ", r->line);
    va_start(ap, fmt);
    if (n >= 0 && (size_t)n < whylen) {
        vsnprintf(why + n, whylen - (size_t)n, fmt, ap);
    }
    va_end(ap);
    return -1;
}

/* One line without its terminator ('\n', '\r' or both); 0 at the end, -1 if too long. */
static int read_line(can_reader_t *r, char *buf, size_t cap)
{
    size_t n = 0;
    int ch;
    for (;;) {
        ch = getc(r->f);
        if (ch == EOF) {
            if (n == 0) {
                return 0;
            }
            break;
        }
        if (ch == '\r' || ch == '\n') {
            if (n == 0) {
                continue;   /* the other half of "\r\n", or an empty line */
            }
            break;
        }
        if (n + 1 >= cap) {
            return -1;
        }
        buf[n++] = (char)ch;
    }
    buf[n] = '\0';
    r->line++;
    return 1;
}

static int hexval(char c)
{
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    return -1;
}

/* n hex digits at p; -1 if any is not one. */
static long hexn(const char *p, unsigned n)
{
    long v = 0;
    unsigned i;
    for (i = 0; i < n; i++) {
        int d = hexval(p[i]);
        if (d < 0) {
            return -1;
        }
        v = v * 16 + d;
    }
    return v;
}

/* Data bytes as hex pairs: the count, or -1. */
static int hex_bytes(const char *p, size_t nchars, uint8_t *out)
{
    size_t i;
    if (nchars % 2u != 0u || nchars > 2u * CAN_DLC) {
        return -1;
    }
    for (i = 0; i < nchars / 2u; i++) {
        long v = hexn(p + 2u * i, 2u);
        if (v < 0) {
            return -1;
        }
        out[i] = (uint8_t)v;
    }
    return (int)(nchars / 2u);
}

/* "(SECONDS.MICROS) IFACE ID#DATA". */
static int parse_candump(can_reader_t *r, const char *s, can_frame_t *fr, int *dlc,
                         unsigned long long *t_us, char *why, size_t whylen)
{
    unsigned long long sec = 0, us = 0;
    const char *p = s + 1, *id, *hash;
    unsigned nd = 0;
    long v;
    while (*p >= '0' && *p <= '9' && nd < 12u) {
        sec = sec * 10u + (unsigned)(*p++ - '0');
        nd++;
    }
    if (nd == 0 || *p++ != '.') {
        return report(why, whylen, r, "candump: want \"(SECONDS.MICROSECONDS) IFACE ID#DATA\"");
    }
    for (nd = 0; nd < 6u; nd++, p++) {
        if (*p < '0' || *p > '9') {
            return report(why, whylen, r, "candump: the time stamp wants 6 digits after the point");
        }
        us = us * 10u + (unsigned)(*p - '0');
    }
    if (*p++ != ')' || *p++ != ' ') {
        return report(why, whylen, r, "candump: want \") \" after the time stamp");
    }
    while (*p != ' ' && *p != '\0') {
        p++;
    }
    if (*p++ != ' ') {
        return report(why, whylen, r, "candump: no frame after the interface name");
    }
    id = p;
    hash = strchr(id, '#');
    if (hash == NULL || (hash - id != 3 && hash - id != 8)) {
        return report(why, whylen, r, "candump: want ID#DATA with a 3- or 8-digit hex identifier");
    }
    v = hexn(id, (unsigned)(hash - id));
    if (v < 0) {
        return report(why, whylen, r, "candump: identifier is not hex");
    }
    if (hash[1] == 'R' || hash[1] == '#') {
        *dlc = -1;   /* a remote or CAN FD frame: not ours */
    } else {
        *dlc = hex_bytes(hash + 1, strlen(hash + 1), fr->data);
        if (*dlc < 0) {
            return report(why, whylen, r, "candump: data is not up to 8 hex byte pairs");
        }
    }
    fr->id = (uint32_t)v + (hash - id == 8 ? 0x80000000u : 0u);   /* extended: never ours */
    *t_us = sec * 1000000ull + us;
    return 0;
}

/* "tIIILDD..[MMMM]" (or "TIIIIIIIIL..."): the time from the ms stamp on the transmit grid. */
static int parse_slcan(can_reader_t *r, const char *s, can_frame_t *fr, int *dlc,
                       unsigned long long *t_us, char *why, size_t whylen)
{
    unsigned idlen = s[0] == 'T' ? 8u : 3u;
    size_t len = strlen(s), rest;
    long v, ms;
    unsigned long long msu, per = r->calib->period_samples, n;
    if (s[0] != 't' && s[0] != 'T') {
        return report(why, whylen, r, "slcan: not a frame (want tIIIL... or TIIIIIIIIL...)");
    }
    v = len > idlen + 1u ? hexn(s + 1, idlen) : -1;
    if (v < 0 || s[idlen + 1u] < '0' || s[idlen + 1u] > '8') {
        return report(why, whylen, r, "slcan: bad identifier or length");
    }
    *dlc = s[idlen + 1u] - '0';
    rest = len - idlen - 2u;
    if (rest != 2u * (size_t)*dlc + 4u) {
        return report(why, whylen, r, "slcan: want %d data bytes and a 4-digit time stamp", *dlc);
    }
    if (hex_bytes(s + idlen + 2u, 2u * (size_t)*dlc, fr->data) != *dlc) {
        return report(why, whylen, r, "slcan: data is not hex");
    }
    ms = hexn(s + idlen + 2u + 2u * (size_t)*dlc, 4u);
    if (ms < 0 || ms >= 60000) {
        return report(why, whylen, r, "slcan: time stamp is not a ms count below 60000");
    }
    /* a wrap, not a frame stamped a little earlier than the one before (a board stamps each
     * frame with its data's sample: an XCP response's "now" may precede a cycle's frames) */
    if (r->have_ms && (uint32_t)ms + 30000u < r->ms_last) {
        r->ms_base += 60000u;
    }
    r->have_ms = 1;
    r->ms_last = (uint32_t)ms;
    msu = r->ms_base + (unsigned long long)ms;
    /* The stamp is floor(sample ms): the cycle is the one whose time is in [ms, ms + 1). */
    n = (unsigned long long)floor(((double)msu + 0.5) * r->pwm_hz / (1000.0 * (double)per) + 0.5);
    fr->id = (uint32_t)v + (idlen == 8u ? 0x80000000u : 0u);
    *t_us = can_sample_us(n * per, r->pwm_hz);
    return 0;
}

static const char *msg_label(uint32_t m)
{
    static const char *const names[CAN_N_MSGS] = {
#define X(i, name, comment) name,
        CAN_MESSAGES(X)
#undef X
    };
    return names[m];
}

int can_reader_frame(can_reader_t *r, can_frame_t *fr, int *dlc, unsigned long long *t_us,
                     char *why, size_t whylen)
{
    char s[LINE_MAX_CHARS];
    int rc = read_line(r, s, sizeof s);
    why[0] = '\0';
    if (rc < 0) {
        r->line++;
        return report(why, whylen, r, "line: longer than %u characters", LINE_MAX_CHARS - 1u);
    }
    if (rc > 0) {
        memset(fr, 0, sizeof *fr);
        rc = (parse_candump(r, s, fr, dlc, t_us, why, whylen) == 0) ? 1 : -1;
    }
    if (rc > 0 && r->have_ms && *t_us < r->last_t_us) {
        rc = report(why, whylen, r, "candump: time stamp before the line's before");
    }
    r->have_ms = 1;
    r->last_t_us = *t_us;
    return rc;
}

int can_reader_next(can_reader_t *r, est_t *e, unsigned long long *t_us, can_frame_t *frames,
                    char *why, size_t whylen)
{
    char s[LINE_MAX_CHARS];
    const uint32_t all = (1u << CAN_N_MSGS) - 1u;
    why[0] = '\0';
    for (;;) {
        can_frame_t fr;
        unsigned long long t = 0;
        uint32_t m, ctr;
        int dlc = 0, rc = read_line(r, s, sizeof s);
        if (rc == 0) {
            if (r->have != 0u) {
                r->have = 0;
                r->incomplete++;
                report(why, whylen, r, "cycle: the capture ends inside a cycle");
                return 2;
            }
            return 0;
        }
        if (rc < 0) {
            r->line++;
            return report(why, whylen, r, "line: longer than %u characters", LINE_MAX_CHARS - 1u);
        }
        if (r->slcan < 0) {
            r->slcan = s[0] != '(';
        }
        memset(&fr, 0, sizeof fr);
        rc = r->slcan ? parse_slcan(r, s, &fr, &dlc, &t, why, whylen)
                      : parse_candump(r, s, &fr, &dlc, &t, why, whylen);
        if (rc != 0) {
            return -1;
        }
        if (fr.id < r->calib->base_id || fr.id >= r->calib->base_id + CAN_N_MSGS) {
            r->other_ids++;
            continue;
        }
        m = fr.id - r->calib->base_id;
        r->frames++;
        if (dlc != (int)CAN_DLC) {
            r->bad_crc++;
            report(why, whylen, r, "frame: %s (0x%03lX) with %d data bytes, want 8", msg_label(m),
                   (unsigned long)fr.id, dlc);
            return 2;
        }
        ctr = fr.data[1] & 0x0Fu;
        if (fr.data[0] != can_e2e_crc(&fr) || ctr >= CAN_COUNTER_MOD) {
            r->bad_crc++;
            report(why, whylen, r, "crc: %s (0x%03lX): CRC 0x%02X, counter %lu; E2E profile 1 wants "
                   "CRC 0x%02X and a counter below 15", msg_label(m), (unsigned long)fr.id,
                   fr.data[0], (unsigned long)ctr, can_e2e_crc(&fr));
            return 2;
        }
        if (m == 0u) {
            int was_open = r->have != 0u;
            memset(&r->e, 0, sizeof r->e);
            r->have = 1u;
            r->counter = ctr;
            r->t_us = t;
            r->fr[0] = fr;
            can_unpack_si(&fr, 0u, &r->e);
            if (was_open) {
                r->incomplete++;
                report(why, whylen, r, "cycle: a new cycle starts before the last one was whole");
                return 2;
            }
            continue;
        }
        if (r->have == 0u || ((r->have >> m) & 1u) != 0u || ctr != r->counter || t != r->t_us) {
            r->incomplete++;
            r->have = 0u;
            report(why, whylen, r, "cycle: %s (counter %lu) does not belong to the cycle being read",
                   msg_label(m), (unsigned long)ctr);
            return 2;
        }
        r->have |= 1u << m;
        r->fr[m] = fr;
        can_unpack_si(&fr, m, &r->e);
        if (r->have != all) {
            continue;
        }
        r->have = 0u;
        r->cycles++;
        *e = r->e;
        *t_us = r->t_us;
        memcpy(frames, r->fr, sizeof r->fr);
        if (r->have_counter && r->t_us <= r->last_t_us) {
            r->bad_time++;
            report(why, whylen, r, "time: cycle at %.6f s, not after the one before (%.6f s): "
                   "does --params give the capture's pwm_hz and can.rate_hz?", (double)r->t_us * 1e-6,
                   (double)r->last_t_us * 1e-6);
        } else if (r->have_counter && ctr != (r->last_counter + 1u) % CAN_COUNTER_MOD) {
            unsigned long gap = (unsigned long)((ctr + CAN_COUNTER_MOD - r->last_counter - 1u) %
                                                CAN_COUNTER_MOD);
            r->lost += gap;
            report(why, whylen, r, "counter: %lu after %lu: %lu cycles lost (modulo 15)",
                   (unsigned long)ctr, (unsigned long)r->last_counter, gap);
        }
        r->have_counter = 1;
        r->last_counter = ctr;
        r->last_t_us = r->t_us;
        return 1;
    }
}
