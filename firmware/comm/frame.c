/* Telemetry frames (format in frame.h). Shared by the boards (encode) and the host decoder
 * (decode), so both sides use one definition of the layout. */
#include "frame.h"
#include "crc32.h"

static uint8_t *put16(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    return p + 2;
}

static uint8_t *put32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
    return p + 4;
}

static uint32_t get16(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8);
}

static uint32_t get32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

/* Two's complement reinterpretation, without implementation-defined conversions. */
static int32_t as_i32(uint32_t v)
{
    return v < 0x80000000u ? (int32_t)v : -(int32_t)(~v) - 1;
}

static int16_t as_i16(uint32_t v)
{
    return (int16_t)(v < 0x8000u ? (int32_t)v : (int32_t)v - 0x10000);
}

/* The q31 fields of obs_output_t after id/iq, in order. */
#define FRAME_Q31_FIELDS(X) X(tm) X(wm) X(ww) X(dwm) X(tw) X(tas) X(fx) X(fzf) X(fzr) X(ax) X(vx)
/* The estimators' fields, after status. */
#define FRAME_EST_FIELDS(X) X(mass) X(grade) X(fbrake)

uint32_t frame_encode(uint8_t *buf, uint16_t seq, uint32_t sample, const obs_output_t *o)
{
    uint8_t *p = buf;
    *p++ = FRAME_SYNC0;
    *p++ = FRAME_SYNC1;
    *p++ = FRAME_VERSION;
    *p++ = FRAME_PAYLOAD_BYTES;
    p = put16(p, seq);
    p = put32(p, sample);
    p = put16(p, (uint32_t)(uint16_t)o->id_q15);
    p = put16(p, (uint32_t)(uint16_t)o->iq_q15);
#define X(f) p = put32(p, (uint32_t)o->f##_q31);
    FRAME_Q31_FIELDS(X)
#undef X
    p = put32(p, o->status);
#define X(f) p = put32(p, (uint32_t)o->f##_q31);
    FRAME_EST_FIELDS(X)
#undef X
    (void)put32(p, crc32_ieee(buf + 2, FRAME_HEADER_BYTES - 2u + FRAME_PAYLOAD_BYTES));
    return FRAME_BYTES;
}

frame_status_t frame_decode(const uint8_t *buf, uint16_t *seq, uint32_t *sample, obs_output_t *o)
{
    const uint8_t *p = buf + FRAME_HEADER_BYTES;
    if (buf[0] != FRAME_SYNC0 || buf[1] != FRAME_SYNC1) {
        return FRAME_BAD_SYNC;
    }
    if (buf[2] != FRAME_VERSION || buf[3] != FRAME_PAYLOAD_BYTES) {
        return FRAME_BAD_HEADER;
    }
    if (get32(buf + FRAME_HEADER_BYTES + FRAME_PAYLOAD_BYTES) !=
        crc32_ieee(buf + 2, FRAME_HEADER_BYTES - 2u + FRAME_PAYLOAD_BYTES)) {
        return FRAME_BAD_CRC;
    }
    *seq = (uint16_t)get16(buf + 4);
    *sample = get32(p);
    p += 4;
    o->id_q15 = as_i16(get16(p));
    o->iq_q15 = as_i16(get16(p + 2));
    p += 4;
#define X(f) o->f##_q31 = as_i32(get32(p)); p += 4;
    FRAME_Q31_FIELDS(X)
#undef X
    o->status = get32(p);
    p += 4;
#define X(f) o->f##_q31 = as_i32(get32(p)); p += 4;
    FRAME_EST_FIELDS(X)
#undef X
    return FRAME_OK;
}
