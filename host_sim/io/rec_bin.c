/* The binary reader (recording.h; the layout is README "File formats"): the header and channel
 * table, checked against the params, and the generic path of a frame, which the fast one
 * (recording.c, rec_read) must agree with. */
#include "rec_internal.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#define SCALE_TOL    1e-9         /* binary channel scale vs the params, relative */

/* The channel an input needs: unsigned counts (signed: the winding), with the params' scale
 * and offset. */
static int bin_check_input(rec_reader_t *r, int col, int is_signed, double scale, double offset,
                           const char *unit, const char *why)
{
    const bin_chan_t *c = &r->chan[col];
    if (c->is_signed != is_signed) {
        return rec_fail(r, "%s: header: %s: must be %s", r->name, r->col[col],
                        is_signed ? "signed" : "unsigned counts");
    }
    if (fabs(c->scale - scale) > SCALE_TOL * scale || c->offset != offset) {
        return rec_fail(r, "%s: header: %s: scale %.9g %s/count, offset %.9g do not match the "
                        "params (%s: %.9g, offset %.9g)", r->name, r->col[col], c->scale, unit,
                        c->offset, why, scale, offset);
    }
    return 0;
}

/* The voltage channels (all four or none) and the winding's, checked against the params. */
static int bin_voltage_channels(rec_reader_t *r)
{
    const double period = r->p.sensing_pwm_period_cnt;
    const double vdc_lsb = r->p.sensing_vdc_full_scale_v / ldexp(1.0, (int)r->p.sensing_vdc_adc_bits);
    int k;
    rec_find_voltages(r, RAW_V_NAME);
    for (k = 0; k < VIN_N && r->has_v; k++) {
        int rc;
        if (r->v_col[k] < 0) {
            return rec_fail(r, "%s: header: %s: channel missing (the voltages are va_cnt, vb_cnt, "
                            "vc_cnt, vdc_cnt: all or none)", r->name, RAW_V_NAME[k]);
        }
        rc = (k == VIN_VDC)
             ? bin_check_input(r, r->v_col[k], 0, vdc_lsb, 0.0, "V",
                               "vdc_full_scale_v / 2^vdc_adc_bits")
             : bin_check_input(r, r->v_col[k], 0, 1.0 / period, 0.5 * period, "of vdc",
                               "1 / pwm_period_cnt, offset pwm_period_cnt / 2");
        if (rc != 0) {
            return -1;
        }
    }
    if (r->winding_col >= 0
        && bin_check_input(r, r->winding_col, 1, WINDING_LSB_C, 0.0, "degC", "1/16 degC") != 0) {
        return -1;
    }
    r->v_off = r->has_v ? 2u * (size_t)r->v_col[VIN_VA] : 0u;
    r->winding_off = r->winding_col >= 0 ? 2u * (size_t)r->winding_col : 0u;
    return 0;
}

/* The fast path's layout: the inputs first, in the order the writer writes them (ia_cnt,
 * ib_cnt, [ic_cnt,] theta_cnt: channel k at byte 2 k), on a little-endian host, so that a
 * frame's first 8 bytes read as one word hold them in obs_sample_t's order of ia_cnt .. theta_cnt
 * once theta_cnt is moved up over the absent ic_cnt (two currents). Any other layout, or a
 * big-endian host, takes the generic path at every frame. */
typedef char sample_laid_out_as_a_word[(offsetof(obs_sample_t, ia_cnt) == 0u &&
                                        offsetof(obs_sample_t, ib_cnt) == 2u &&
                                        offsetof(obs_sample_t, ic_cnt) == 4u &&
                                        offsetof(obs_sample_t, theta_cnt) == 6u) ? 1 : -1];
/* The voltages likewise: va_cnt, vb_cnt, vc_cnt, vdc_cnt in a row in the sample and, for the
 * fast path, in a frame (anywhere in it), read and stored as one word. */
#define V_AT(f) (offsetof(obs_sample_t, f) - offsetof(obs_sample_t, va_cnt))
typedef char voltages_laid_out_as_a_word[(V_AT(vb_cnt) == 2u && V_AT(vc_cnt) == 4u &&
                                          V_AT(vdc_cnt) == 6u) ? 1 : -1];
#undef V_AT
static void bin_fast_setup(rec_reader_t *r)
{
    static const uint16_t one = 1u;
    const uint64_t adc_bad = (uint64_t)(0xffffu & ~r->adc_max);
    const uint64_t angle_bad = (uint64_t)(0xffffu & ~r->angle_max);
    int k, in_order = 1;
    for (k = 0; k < IN_N; k++) {
        int want = (k == IN_TH) ? 2 + r->three_phase : k;
        if (r->in_col[k] >= 0 && r->in_col[k] != want) {
            in_order = 0;
        }
    }
    for (k = 0; k < VIN_N && r->has_v; k++) {
        if (r->v_col[k] != r->v_col[VIN_VA] + k) {
            in_order = 0;
        }
    }
    r->fast_layout = in_order && *(const unsigned char *)&one == 1u;
    r->fast_vdc_bad = (uint64_t)(0xffffu & ~r->vdc_max) << 48;
    if (r->three_phase) {   /* ia ib ic theta: the word is the sample */
        r->fast_bad = adc_bad | (adc_bad << 16) | (adc_bad << 32) | (angle_bad << 48);
        r->fast_keep = UINT64_MAX;
        r->fast_move = 0u;
    } else {                /* ia ib theta x: theta up 16 bits, ic_cnt = 0 */
        r->fast_bad = adc_bad | (adc_bad << 16) | (angle_bad << 32);
        r->fast_keep = 0xffffffffu;
        r->fast_move = (uint64_t)0xffffu << 32;
    }
}

/* The channel table: its nch entries from `t` on, into r->col and r->chan. */
static int bin_channels(rec_reader_t *r, const unsigned char *t, size_t nch)
{
    size_t i;
    r->ncols = nch;
    for (i = 0; i < nch; i++) {
        const unsigned char *e = t + BIN_CHAN_SIZE * i;
        bin_chan_t *c = &r->chan[i];
        if (memchr(e, '\0', BIN_NAME_SIZE) == NULL || e[0] == '\0') {
            return rec_fail(r, "%s: header: channel %zu: name empty or not NUL-terminated", r->name, i + 1);
        }
        memcpy(r->col[i], e, BIN_NAME_SIZE);
        if (rec_find_col(r, (const char *)e) != (int)i) {
            return rec_fail(r, "%s: header: %s: channel named twice", r->name, r->col[i]);
        }
        c->is_signed = e[32] != 0;
        c->scale = get_f64(e + 40);
        c->offset = get_f64(e + 48);
        if (!isfinite(c->scale) || !isfinite(c->offset)) {
            return rec_fail(r, "%s: header: %s: scale or offset not a finite number", r->name, r->col[i]);
        }
    }
    return 0;
}

int rec_bin_header(rec_reader_t *r)
{
    const unsigned char *h = r->buf + r->pos;
    size_t have = r->len - r->pos, hsize;
    unsigned version, nch;
    int k;
    double half, ts;
    if (memcmp(h, BIN_MAGIC, have < sizeof BIN_MAGIC ? have : sizeof BIN_MAGIC) != 0) {
        return rec_fail(r, "%s: header: magic: not an EV recording (want \"EVREC\\r\\n\\x1a\")", r->name);
    }
    if (have < BIN_FIXED_SIZE) {
        return rec_fail(r, "%s: header: truncated (%zu of %u bytes)", r->name, have,
                        BIN_FIXED_SIZE);
    }
    version = get_u16(h + 8);
    hsize = get_u16(h + 10);
    nch = get_u16(h + 12);
    r->rate_hz = get_f64(h + 16);
    r->t0_s = get_f64(h + 24);
    r->frames = get_u64(h + 32);
    if (version != BIN_VERSION) {
        return rec_fail(r, "%s: header: version: %u is not supported (this reader reads %u)",
                        r->name, version, BIN_VERSION);
    }
    if (nch == 0 || nch > REC_MAX_COLS) {
        return rec_fail(r, "%s: header: channel_count: %u, want 1..%d", r->name, nch, REC_MAX_COLS);
    }
    if (hsize < BIN_FIXED_SIZE + BIN_CHAN_SIZE * nch) {
        return rec_fail(r, "%s: header: header_size: %zu is less than the %u bytes of %u channels",
                        r->name, hsize, BIN_FIXED_SIZE + BIN_CHAN_SIZE * nch, nch);
    }
    if (have < hsize) {
        return rec_fail(r, "%s: header: truncated (%zu of %zu bytes)", r->name, have, hsize);
    }
    if (!(fabs(r->rate_hz - r->pwm_hz) <= PERIOD_TOL * r->pwm_hz)) {
        return rec_fail(r, "%s: header: sample_rate_hz: %.9g is off pwm_hz %.9g by more than %g %%",
                        r->name, r->rate_hz, r->pwm_hz, 100.0 * PERIOD_TOL);
    }
    if (!isfinite(r->t0_s)) {
        return rec_fail(r, "%s: header: t0_s: not a finite number", r->name);
    }
    if (bin_channels(r, h + BIN_FIXED_SIZE, nch) != 0) {
        return -1;
    }
    for (k = 0; k < IN_N; k++) {
        r->in_col[k] = rec_find_col(r, RAW_NAME[k]);
        if (r->in_col[k] < 0 && k != IN_IC) {
            return rec_fail(r, "%s: header: %s: required channel missing", r->name, RAW_NAME[k]);
        }
    }
    r->three_phase = r->in_col[IN_IC] >= 0;
    half = ldexp(1.0, (int)r->adc_bits - 1);
    for (k = 0; k < IN_N; k++) {
        if (r->in_col[k] < 0) {
            continue;
        }
        if (k == IN_TH) {
            ts = TWO_PI / ldexp(1.0, (int)r->angle_bits);
            if (bin_check_input(r, r->in_col[k], 0, ts, 0.0, "rad", "2 pi / 2^angle_bits") != 0) {
                return -1;
            }
        } else if (bin_check_input(r, r->in_col[k], 0, r->i_fs / half, half, "A",
                                   "current_full_scale_a / 2^(adc_bits-1)") != 0) {
            return -1;
        }
    }
    if (bin_voltage_channels(r) != 0) {
        return -1;
    }
    for (k = 0; k < IN_N; k++) {
        r->in_off[k] = r->in_col[k] >= 0 ? 2u * (size_t)r->in_col[k] : 0u;
    }
    r->brake_col = rec_find_col(r, BRAKE_NAME);
    if (r->brake_col >= 0) {
        const bin_chan_t *c = &r->chan[r->brake_col];
        if (c->is_signed || c->scale != 1.0 || c->offset != 0.0) {
            return rec_fail(r, "%s: header: " BRAKE_NAME ": must be unsigned, scale 1, offset 0 "
                            "(0 released, 1 pressed)", r->name);
        }
    }
    r->brake_off = r->brake_col >= 0 ? 2u * (size_t)r->brake_col : 0u;
    r->frame_bytes = 2u * nch;
    r->period_s = 1.0 / r->rate_hz;
    r->pos += hsize;
    rec_list_extras(r);
    bin_fast_setup(r);
    return 0;
}

/* The slow part of reading a frame: the buffer ran dry, or the declared frames are done.
 * 1 = a whole frame is buffered, 0 = end of input, -1 = error. */
static int bin_need_frame(rec_reader_t *r)
{
    size_t avail;
    if (r->frames != 0 && r->count == r->frames) {
        if (rec_refill(r) != 0) {
            return rec_fail(r, "%s: record %llu: data beyond the header's frame count %llu",
                            r->name, (unsigned long long)r->count + 1u,
                            (unsigned long long)r->frames);
        }
        return rec_io_failed(r);
    }
    avail = rec_refill(r);
    if (rec_io_failed(r) != 0) {
        return -1;
    }
    if (avail >= r->frame_bytes) {
        return 1;
    }
    if (avail != 0) {
        return rec_fail(r, "%s: record %llu: truncated frame (%zu of %zu bytes)", r->name,
                        (unsigned long long)r->count + 1u, avail, r->frame_bytes);
    }
    if (r->frames != 0) {
        return rec_fail(r, "%s: record %llu: truncated: the header says %llu frames", r->name,
                        (unsigned long long)r->count + 1u, (unsigned long long)r->frames);
    }
    return 0;
}

static int bin_range_error(rec_reader_t *r, const obs_sample_t *s)
{
    const uint16_t v[IN_N] = { s->ia_cnt, s->ib_cnt, s->ic_cnt, s->theta_cnt };
    int k;
    for (k = 0; k < IN_N; k++) {
        uint32_t max = k == IN_TH ? r->angle_max : r->adc_max;
        if (v[k] > max) {
            return rec_fail(r, "%s: record %llu: %s: %u is outside 0..%lu", r->name,
                            (unsigned long long)r->count + 1u, RAW_NAME[k], v[k],
                            (unsigned long)max);
        }
    }
    return -1;
}

/* The voltages and the winding temperature of frame p (obs_sample_t's defaults without them):
 * 0, or -1 for a count out of range. */
static int bin_voltages(rec_reader_t *r, const unsigned char *p, obs_sample_t *s)
{
    uint16_t v[VIN_N] = { 0u, 0u, 0u, 0u };
    int k;
    for (k = 0; k < VIN_N && r->has_v; k++) {
        const uint32_t max = k == VIN_VDC ? r->vdc_max : r->period_max;
        v[k] = get_u16(p + 2u * (size_t)r->v_col[k]);
        if (v[k] > max) {
            return rec_fail(r, "%s: record %llu: %s: %u is outside 0..%lu", r->name,
                            (unsigned long long)r->count + 1u, RAW_V_NAME[k], v[k],
                            (unsigned long)max);
        }
    }
    s->va_cnt = v[VIN_VA];
    s->vb_cnt = v[VIN_VB];
    s->vc_cnt = v[VIN_VC];
    s->vdc_cnt = v[VIN_VDC];
    s->has_v = (uint16_t)r->has_v;
    s->winding_c16 = INT16_MIN;
    if (r->winding_col >= 0) {
        s->winding_c16 = (int16_t)get_u16(p + r->winding_off);
        if (s->winding_c16 < WINDING_MIN_C16) {
            return rec_fail(r, "%s: record %llu: " WINDING_NAME ": %.9g degC is outside %.9g..%.9g "
                            "degC", r->name, (unsigned long long)r->count + 1u,
                            (double)s->winding_c16 * WINDING_LSB_C, WINDING_MIN_C, WINDING_MAX_C);
        }
    }
    return 0;
}

/* The generic path of a frame: any layout, and the fast path's fallback. */
int rec_bin_read(rec_reader_t *r, double *t_s, obs_sample_t *s)
{
    const unsigned char *p;
    if (r->len - r->pos < r->frame_bytes || (r->frames != 0 && r->count == r->frames)) {
        int rc = bin_need_frame(r);
        if (rc <= 0) {
            return rc;
        }
    }
    p = r->buf + r->pos;
    r->frame = p;
    r->pos += r->frame_bytes;
    s->ia_cnt = get_u16(p + r->in_off[IN_IA]);
    s->ib_cnt = get_u16(p + r->in_off[IN_IB]);
    s->ic_cnt = r->three_phase ? get_u16(p + r->in_off[IN_IC]) : 0u;
    s->theta_cnt = get_u16(p + r->in_off[IN_TH]);
    s->three_phase = (uint16_t)r->three_phase;
    if ((uint32_t)(s->ia_cnt | s->ib_cnt | s->ic_cnt) > r->adc_max || s->theta_cnt > r->angle_max) {
        return bin_range_error(r, s);
    }
    if (bin_voltages(r, p, s) != 0) {
        return -1;
    }
    if (r->brake_col >= 0) {
        uint16_t b = get_u16(p + r->brake_off);
        if (b > 1u) {
            char where[sizeof r->name + 32];
            snprintf(where, sizeof where, "%s: record %llu", r->name,
                     (unsigned long long)r->count + 1u);
            return rec_set_brake(r, (double)b, where);
        }
        r->brake = b;
    }
    if (t_s != NULL) {
        *t_s = r->t0_s + (double)r->count * r->period_s;
    }
    r->count++;
    return 1;
}
