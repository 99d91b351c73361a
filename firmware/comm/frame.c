/* Telemetry frames (format in frame.h). Shared by the boards (encode) and the host decoder
 * (decode), so both sides use one definition of the layout. */
#include "frame.h"
#include "crc32.h"
#include "le.h"

/* The fields in order (le.h's byte order): each store returns where the next field goes, each
 * take advances the reader past its field. */
static uint8_t *frame_put16(uint8_t *p, uint32_t v)
{
    le_put16(p, v);
    return &p[2];
}

static uint8_t *frame_put32(uint8_t *p, uint32_t v)
{
    le_put32(p, v);
    return &p[4];
}

static uint32_t take16(const uint8_t **p)
{
    uint32_t v = le_get16(*p);
    *p = &(*p)[2];
    return v;
}

static uint32_t take32(const uint8_t **p)
{
    uint32_t v = le_get32(*p);
    *p = &(*p)[4];
    return v;
}

/* Two's complement reinterpretation, without implementation-defined conversions. */
static int32_t as_i32(uint32_t v)
{
    uint32_t inv = ~v;   /* below 2^31 where v is a negative value's pattern */
    return (v < 0x80000000u) ? (int32_t)v : (-(int32_t)inv - 1);
}

static int16_t as_i16(uint32_t v)
{
    return (int16_t)((v < 0x8000u) ? (int32_t)v : ((int32_t)v - 0x10000));
}

/* The q31 fields of obs_output_t after id/iq, in order. */
#define FRAME_Q31_FIELDS(X) X(tm) X(wm) X(ww) X(dwm) X(tw) X(tas) X(fx) X(fzf) X(fzr) X(ax) X(vx)
/* The estimators' fields, after status. */
#define FRAME_EST_FIELDS(X) X(mass) X(grade) X(fbrake) X(flux) X(magnet)
#define FRAME_PUT_Q31(f) p = frame_put32(p, (uint32_t)o->f##_q31);
#define FRAME_TAKE_Q31(f) o->f##_q31 = as_i32(take32(&p));

uint32_t frame_encode(uint8_t *buf, uint16_t seq, uint32_t sample, const obs_output_t *o)
{
    uint8_t *p;
    buf[0] = FRAME_SYNC0;
    buf[1] = FRAME_SYNC1;
    buf[2] = FRAME_VERSION;
    buf[3] = FRAME_PAYLOAD_BYTES;
    p = frame_put16(&buf[4], seq);
    p = frame_put32(p, sample);
    p = frame_put16(p, (uint32_t)(uint16_t)o->id_q15);
    p = frame_put16(p, (uint32_t)(uint16_t)o->iq_q15);
    FRAME_Q31_FIELDS(FRAME_PUT_Q31)
    p = frame_put32(p, o->status);
    FRAME_EST_FIELDS(FRAME_PUT_Q31)
    (void)frame_put32(p, crc32_ieee(&buf[2], FRAME_HEADER_BYTES - 2u + FRAME_PAYLOAD_BYTES));
    return FRAME_BYTES;
}

frame_status_t frame_decode(const uint8_t *buf, uint16_t *seq, uint32_t *sample, obs_output_t *o)
{
    const uint8_t *p = &buf[FRAME_HEADER_BYTES];
    frame_status_t st = FRAME_OK;
    if ((buf[0] != FRAME_SYNC0) || (buf[1] != FRAME_SYNC1)) {
        st = FRAME_BAD_SYNC;
    } else if ((buf[2] != FRAME_VERSION) || (buf[3] != FRAME_PAYLOAD_BYTES)) {
        st = FRAME_BAD_HEADER;
    } else if (le_get32(&buf[FRAME_HEADER_BYTES + FRAME_PAYLOAD_BYTES]) !=
               crc32_ieee(&buf[2], FRAME_HEADER_BYTES - 2u + FRAME_PAYLOAD_BYTES)) {
        st = FRAME_BAD_CRC;
    } else {
        *seq = (uint16_t)le_get16(&buf[4]);
        *sample = take32(&p);
        o->id_q15 = as_i16(take16(&p));
        o->iq_q15 = as_i16(take16(&p));
        FRAME_Q31_FIELDS(FRAME_TAKE_Q31)
        o->status = take32(&p);
        FRAME_EST_FIELDS(FRAME_TAKE_Q31)
    }
    return st;
}
