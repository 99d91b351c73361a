/* CAN messages of the observer's estimates (see can_msg.h). */
#include "can_msg.h"

#include "fixed.h"
#include "le.h"

uint8_t can_crc8(uint8_t crc, const uint8_t *p, uint32_t n)
{
    uint32_t i, b;
    uint32_t r = crc;
    for (i = 0; i < n; i++) {
        r ^= p[i];
        for (b = 0; b < 8u; b++) {
            r = ((r & 0x80u) != 0u) ? ((r << 1) ^ 0x1Du) : (r << 1);
        }
        r &= 0xFFu;
    }
    return (uint8_t)r;
}

uint8_t can_e2e_crc(const can_frame_t *f)
{
    uint8_t id[2];
    le_put16(id, f->id);
    return can_crc8(can_crc8(0x00u, id, 2u), &f->data[1], CAN_DLC - 1u);
}

/* 2^(31 - q): the factor that turns a Q-q field into Q31. */
static int32_t q_scale(uint32_t q)
{
    uint32_t s = 1u << (31u - q);
    return (int32_t)s;
}

/* A Q31 value in raw steps of its signal, rounded, saturated to its range (signed, or
 * unsigned when u != 0): never the "not available" value beyond. */
static int32_t to_raw(q31_t v, int32_t k, uint32_t shift, uint32_t u)
{
    const int32_t raw_max = CAN_RAW_MAX;
    int32_t r = (int32_t)fx_rshr64((int64_t)v * k, 31u + shift);
    int32_t lo = (u != 0u) ? 0 : -raw_max;
    int32_t hi = (u != 0u) ? (int32_t)CAN_URAW_MAX : CAN_RAW_MAX;
    return (r > hi) ? hi : ((r < lo) ? lo : r);
}

/* A signal's "not available" raw value (can_msg.h), as its 16 bits. */
static uint32_t raw_na(uint32_t u)
{
    return (u != 0u) ? CAN_URAW_NA : 0x8000u;   /* CAN_RAW_NA's two's complement */
}

void can_pack(can_frame_t *f, uint32_t m, uint32_t counter, const obs_output_t *o,
              const can_calib_t *c)
{
    /* No calibration runs (refused at init, or by the run-time check): nothing is estimated. */
    const uint32_t na = o->status & OBS_ST_CALIB_INVALID;
    uint32_t i;
    f->id = c->base_id + m;
    for (i = 0; i < CAN_DLC; i++) {
        f->data[i] = 0;
    }
    f->data[1] = (uint8_t)(counter % CAN_COUNTER_MOD);
    /* Q15 fields times 2^16 are Q31 (|q15| <= 2^15: the product fits). */
#define CAN_PACK_SIGNAL(name, field, q, msg, byte, u, factor, comment)                        \
    if (m == (uint32_t)(msg)) {                                                               \
        le_put16(&f->data[byte], (na != 0u) ? raw_na(u) :                                     \
                  (uint32_t)to_raw((q31_t)o->field * q_scale((uint32_t)(q)),                  \
                                   c->k[CAN_SIG_##name], c->shift[CAN_SIG_##name], (u)));     \
    }
    CAN_SIGNALS(CAN_PACK_SIGNAL)
    /* The mass is the params' m0 until the estimator has converged on one: not an estimate. */
    if ((m == (uint32_t)CAN_MSG_mass) && ((o->status & OBS_ST_EST_CONVERGED) == 0u)) {
        le_put16(&f->data[CAN_BYTE_mass], CAN_URAW_NA);
    }
    /* The grade the self-watch reset is the params' until it has been learned again. */
    if ((m == (uint32_t)CAN_MSG_grade) && ((o->status & OBS_ST_EST_RESET) != 0u)) {
        le_put16(&f->data[CAN_BYTE_grade], (uint32_t)CAN_RAW_NA & 0xFFFFu);
    }
    if (m == CAN_STATUS_MSG) {
        le_put32(&f->data[CAN_STATUS_BYTE], o->status);
    }
    f->data[0] = can_e2e_crc(f);
}

int32_t can_raw16(const can_frame_t *f, uint32_t b)
{
    uint32_t v = le_get16(&f->data[b]);
    return (int32_t)v - (int32_t)((v & 0x8000u) << 1);
}

uint32_t can_raw32(const can_frame_t *f, uint32_t b)
{
    return le_get32(&f->data[b]);
}

void can_tx_init(can_tx_t *t, const can_calib_t *c)
{
    t->calib = c;
    t->countdown = 0;   /* sample 0 is due */
    t->latched = 0;
    t->sent = 0;
    t->overrun = 0;
    t->slot_sample = 0;
}

int can_tx_poll(can_tx_t *t, can_send_fn send, void *ctx)
{
    obs_output_t o;
    uint32_t n = t->latched;
    int sent = 0;
    if (n != t->sent) {
        uint32_t sample;
        can_barrier();
        o = t->slot;
        sample = t->slot_sample;
        can_barrier();
        if (t->latched != n) {
            /* The next cycle overwrote the slot while it was copied: take that one next time. */
            t->overrun++;
        } else {
            if ((n - t->sent) > 1u) {
                t->overrun += n - t->sent - 1u;
            }
            uint32_t m;
            for (m = 0; m < CAN_N_MSGS; m++) {
                can_frame_t f;
                can_pack(&f, m, n - 1u, &o, t->calib);   /* counter = cycle index: a gap shows */
                send(&f, sample, ctx);
            }
            t->sent = n;
            sent = 1;
        }
    }
    return sent;
}

static uint32_t u32_min(uint32_t a, uint32_t b)
{
    return (a < b) ? a : b;
}

static char hex_digit(uint32_t v)
{
    return "0123456789ABCDEF"[v & 15u];
}

uint32_t can_slcan_format(char *buf, const can_frame_t *f, uint32_t len, uint32_t ms)
{
    /* "t", 3 identifier digits, the length digit, 2 digits per data byte, 4 of the stamp, CR */
    const uint32_t n = u32_min(len, CAN_DLC);
    const uint32_t stamp_at = 5u + (2u * n);
    const uint32_t stamp = ms % 60000u;
    uint32_t end = stamp_at;
    uint32_t i;
    buf[0] = 't';
    buf[1] = hex_digit(f->id >> 8);
    buf[2] = hex_digit(f->id >> 4);
    buf[3] = hex_digit(f->id);
    buf[4] = hex_digit(n);
    for (i = 0; i < n; i++) {
        buf[5u + (2u * i)] = hex_digit((uint32_t)f->data[i] >> 4);
        buf[6u + (2u * i)] = hex_digit(f->data[i]);
    }
    if (ms != CAN_SLCAN_NO_STAMP) {
        for (i = 0; i < 4u; i++) {
            buf[stamp_at + i] = hex_digit(stamp >> (12u - (4u * i)));
        }
        end += 4u;
    }
    buf[end] = '\r';
    return end + 1u;
}
