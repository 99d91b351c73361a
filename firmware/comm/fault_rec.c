/* The fault record's format, check and reports (see fault_rec.h). */
#include "fault_rec.h"

#include <stddef.h>
#include "crc32.h"
#include "le.h"

#define REC_CRC_BYTES ((uint32_t)offsetof(fault_rec_t, crc))

static uint32_t rec_crc(const fault_rec_t *r)
{
    return crc32_ieee(r, REC_CRC_BYTES);
}

uint32_t fault_rec_valid(const fault_rec_t *r)
{
    return ((r->magic == FAULT_REC_MAGIC) && (r->crc == rec_crc(r))) ? 1u : 0u;
}

void fault_rec_store(fault_rec_t *r, const fault_rec_t *what)
{
    const uint32_t count = (fault_rec_valid(r) != 0u) ? r->count : 0u;
    *r = *what;   /* cause .. flags as the handler found them */
    r->magic = FAULT_REC_MAGIC;
    r->count = count + 1u;
    r->reset = FAULT_RESET_UNKNOWN;
    r->pending = 1u;
    r->crc = rec_crc(r);
}

uint32_t fault_rec_boot(fault_rec_t *r, uint32_t reset)
{
    if (fault_rec_valid(r) == 0u) {
        fault_rec_t empty = { 0 };
        *r = empty;
        r->magic = FAULT_REC_MAGIC;
    }
    if ((r->pending == 0u) && (reset == FAULT_RESET_WATCHDOG)) {
        fault_rec_t wd = { 0 };
        wd.cause = FAULT_CAUSE_WATCHDOG;
        fault_rec_store(r, &wd);
    }
    if (r->pending != 0u) {
        r->reset = reset;
    }
    r->crc = rec_crc(r);
    return r->pending;
}

void fault_rec_reported(fault_rec_t *r)
{
    r->pending = 0u;
    r->crc = rec_crc(r);
}

uint32_t fault_rec_fsr(uint32_t cfsr)
{
    const uint32_t lo = cfsr & 0xFFFFu;
    const uint32_t hi = (cfsr >> 16) & 0x3FFu;
    return (lo != 0u) ? (lo & ~0x4000u) : ((hi != 0u) ? (hi | 0x4000u) : 0u);
}

void fault_rec_frame(can_frame_t *f, const fault_rec_t *r, const can_calib_t *c)
{
    const uint32_t count = (r->count < 15u) ? r->count : 15u;
    f->id = c->base_id + FAULT_REC_MSG;
    f->data[1] = (uint8_t)((r->cause & 15u) | (count << 4));
    le_put32(&f->data[2], r->pc);
    le_put16(&f->data[6], fault_rec_fsr(r->cfsr));
    f->data[0] = can_e2e_crc(f);
}

/* "name=" and the value, in hex (0x and 8 digits) or decimal; returns the new end. */
static uint32_t put_field(char *buf, uint32_t at, const char *name, uint32_t v, uint32_t hex)
{
    uint32_t n = at;
    uint32_t i;
    for (i = 0u; name[i] != '\0'; i++) {
        buf[n] = name[i];
        n++;
    }
    buf[n] = '=';
    n++;
    if (hex != 0u) {
        buf[n] = '0';
        buf[n + 1u] = 'x';
        n += 2u;
        for (i = 0u; i < 8u; i++) {
            buf[n] = "0123456789abcdef"[(v >> (28u - (4u * i))) & 15u];
            n++;
        }
    } else {
        char d[10];
        uint32_t k = 0u;
        uint32_t x = v;
        do {
            d[k] = "0123456789"[x % 10u];
            x /= 10u;
            k++;
        } while (x != 0u);
        while (k != 0u) {
            k--;
            buf[n] = d[k];
            n++;
        }
    }
    buf[n] = ' ';
    return n + 1u;
}

uint32_t fault_rec_line(char *buf, const fault_rec_t *r)
{
    static const char head[] = "fault_record: ";
    uint32_t n = 0u;
    while (head[n] != '\0') {
        buf[n] = head[n];
        n++;
    }
    n = put_field(buf, n, "cause", r->cause, 0u);
    n = put_field(buf, n, "count", r->count, 0u);
    n = put_field(buf, n, "pc", r->pc, 1u);
    n = put_field(buf, n, "lr", r->lr, 1u);
    n = put_field(buf, n, "xpsr", r->xpsr, 1u);
    n = put_field(buf, n, "cfsr", r->cfsr, 1u);
    n = put_field(buf, n, "hfsr", r->hfsr, 1u);
    n = put_field(buf, n, "mmfar", r->mmfar, 1u);
    n = put_field(buf, n, "bfar", r->bfar, 1u);
    n = put_field(buf, n, "flags", r->flags, 0u);
    n = put_field(buf, n, "reset", r->reset, 0u);
    buf[n - 1u] = '\n';   /* the last field's space */
    return n;
}
