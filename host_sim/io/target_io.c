/* Files exchanged with the firmware images (see target_io.h). */
#include "target_io.h"

#include <string.h>

typedef char sample_layout_is_the_targets[sizeof(obs_sample_t) + 2u == TARGET_SAMPLE_BYTES ? 1 : -1];
typedef char output_layout_is_the_targets[sizeof(obs_output_t) == TARGET_OUTPUT_BYTES ? 1 : -1];

int target_io_check(void)
{
    const uint32_t one = 1u;
    uint8_t b;
    memcpy(&b, &one, 1);
    return b == 1u ? 0 : -1;
}

int target_read_output(FILE *f, obs_output_t *o)
{
    size_t n = fread(o, 1, TARGET_OUTPUT_BYTES, f);
    if (n == TARGET_OUTPUT_BYTES) {
        return 1;
    }
    return n == 0 ? 0 : -1;
}

int target_write_output(FILE *f, const obs_output_t *o)
{
    return fwrite(o, 1, TARGET_OUTPUT_BYTES, f) == TARGET_OUTPUT_BYTES ? 0 : -1;
}

int target_write_sample(FILE *f, const obs_sample_t *s, unsigned brake)
{
    const uint8_t b[2] = { (uint8_t)(brake & 0xffu), (uint8_t)(brake >> 8) };
    return fwrite(s, 1, sizeof *s, f) == sizeof *s && fwrite(b, 1, 2, f) == 2 ? 0 : -1;
}

int target_write_rx(FILE *f, uint32_t sample, uint32_t id, uint32_t len, const uint8_t data[8])
{
    uint8_t b[TARGET_RX_BYTES];
    const uint32_t w[3] = { sample, id, len };
    unsigned i;
    for (i = 0; i < 12u; i++) {
        b[i] = (uint8_t)(w[i / 4u] >> (8u * (i % 4u)));
    }
    memcpy(b + 12, data, 8);
    return fwrite(b, 1, sizeof b, f) == sizeof b ? 0 : -1;
}

void target_frames_open(target_frames_t *r, FILE *f)
{
    memset(r, 0, sizeof *r);
    r->f = f;
}

int target_frames_next(target_frames_t *r, int strict, uint16_t *seq, uint32_t *sample,
                       obs_output_t *o, char *why, size_t whylen)
{
    for (;;) {
        const char *bad = NULL;
        unsigned long long at = r->pos;
        frame_status_t st;
        r->have += fread(r->buf + r->have, 1, FRAME_BYTES - r->have, r->f);
        if (r->have < FRAME_BYTES) {
            if (r->have == 0) {
                return 0;
            }
            r->skipped += r->have;
            r->have = 0;
            if (strict) {
                snprintf(why, whylen, "%llu: frame: capture ends inside a frame", at);
                return -1;
            }
            return 0;
        }
        st = frame_decode(r->buf, seq, sample, o);
        if (st == FRAME_OK) {
            int gap = r->have_seq && *seq != (uint16_t)(r->last_seq + 1u);
            if (gap) {
                r->lost += (uint16_t)(*seq - r->last_seq - 1u);
            }
            r->have_seq = 1;
            r->last_seq = *seq;
            r->pos += FRAME_BYTES;
            r->have = 0;
            if (gap && strict) {
                snprintf(why, whylen, "%llu: frame: frames lost before this one (sequence gap)", at);
                return -1;
            }
            r->good++;
            return 1;
        }
        /* Not a frame here: drop one byte and look again. */
        if (st == FRAME_BAD_SYNC) {
            r->skipped++;
            bad = "no sync";
        } else {
            r->damaged++;
            bad = st == FRAME_BAD_CRC ? "bad CRC" : "unknown version or length";
        }
        memmove(r->buf, r->buf + 1, FRAME_BYTES - 1u);
        r->have = FRAME_BYTES - 1u;
        r->pos++;
        if (strict) {
            snprintf(why, whylen, "%llu: frame: %s", at, bad);
            return -1;
        }
    }
}

static const char *const field_name[TARGET_OUTPUT_FIELDS] = {
    "id_q15", "iq_q15", "tm_q31", "wm_q31", "ww_q31", "dwm_q31", "tw_q31",
    "tas_q31", "fx_q31", "fzf_q31", "fzr_q31", "ax_q31", "vx_q31", "status",
    "mass_q31", "grade_q31", "fbrake_q31", "flux_q31", "magnet_q31"};

const char *target_output_field(unsigned i)
{
    return i < TARGET_OUTPUT_FIELDS ? field_name[i] : "?";
}

long long target_output_value(const obs_output_t *o, unsigned i)
{
    switch (i) {
    case 0: return o->id_q15;
    case 1: return o->iq_q15;
    case 2: return o->tm_q31;
    case 3: return o->wm_q31;
    case 4: return o->ww_q31;
    case 5: return o->dwm_q31;
    case 6: return o->tw_q31;
    case 7: return o->tas_q31;
    case 8: return o->fx_q31;
    case 9: return o->fzf_q31;
    case 10: return o->fzr_q31;
    case 11: return o->ax_q31;
    case 12: return o->vx_q31;
    case 13: return (long long)o->status;
    case 14: return o->mass_q31;
    case 15: return o->grade_q31;
    case 16: return o->fbrake_q31;
    case 17: return o->flux_q31;
    case 18: return o->magnet_q31;
    default: return 0;
    }
}
