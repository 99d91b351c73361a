/* The reader API (recording.h): rec_open picks the format, rec_read dispatches to the format's
 * reader (rec_csv.c, rec_bin.c), and what both readers share (rec_internal.h). A binary frame
 * is read by one of two paths that give the same results: the generic one (rec_bin_read: any
 * channel order, every check at every frame) and, for the layout the writer writes, a fast one
 * in rec_read (one 8-byte load, its range check a mask; bin_fast_setup, fast_update). */
#include "rec_internal.h"
#include "errmsg.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int rec_fail(rec_reader_t *r, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    (void)vsnprintf(r->err, sizeof r->err, fmt, ap);
    va_end(ap);
    r->failed = 1;
    return -1;
}

/* Keep the unread tail, top the buffer up. Returns the unread byte count. */
size_t rec_refill(rec_reader_t *r)
{
    size_t keep = r->len - r->pos;
    if (!r->eof && keep < REC_BUF) {
        if (r->pos > 0) {
            memmove(r->buf, r->buf + r->pos, keep);
        }
        r->pos = 0;
        r->len = keep;
        while (!r->eof && r->len < REC_BUF) {
            size_t got = fread(r->buf + r->len, 1, REC_BUF - r->len, r->f);
            r->len += got;
            if (got == 0) {
                r->eof = 1;
            }
        }
    }
    return r->len - r->pos;
}

int rec_io_failed(rec_reader_t *r)
{
    if (ferror(r->f)) {
        return rec_fail(r, "%s: read error: %s", r->name, strerror(errno));
    }
    return 0;
}

int rec_find_col(const rec_reader_t *r, const char *name)
{
    size_t i;
    for (i = 0; i < r->ncols; i++) {
        if (strcmp(r->col[i], name) == 0) {
            return (int)i;
        }
    }
    return -1;
}

void rec_find_voltages(rec_reader_t *r, const char *const names[VIN_N])
{
    int k;
    r->has_v = 0;
    for (k = 0; k < VIN_N; k++) {
        r->v_col[k] = rec_find_col(r, names[k]);
        r->has_v |= r->v_col[k] >= 0;
    }
    r->winding_col = rec_find_col(r, WINDING_NAME);
}

/* Every column that is not an input (nor the CSV time) is an extra. */
void rec_list_extras(rec_reader_t *r)
{
    size_t i;
    int k, used;
    r->nextra = 0;
    for (i = 0; i < r->ncols; i++) {
        used = (r->fmt == FMT_CSV && (int)i == r->t_col) || (int)i == r->brake_col
               || (int)i == r->winding_col;
        for (k = 0; k < IN_N; k++) {
            used |= (r->in_col[k] == (int)i);
        }
        for (k = 0; k < VIN_N && r->has_v; k++) {
            used |= (r->v_col[k] == (int)i);
        }
        if (!used) {
            r->extra_col[r->nextra++] = i;
        }
    }
}

/* The brake switch of this sample from its field (raw value, or NAN if absent): 0 or 1. */
int rec_set_brake(rec_reader_t *r, double v, const char *where)
{
    if (r->brake_col < 0) {
        r->brake = HAL_BRAKE_UNKNOWN;
    } else if (v == 0.0 || v == 1.0) {
        r->brake = v == 0.0 ? HAL_BRAKE_RELEASED : HAL_BRAKE_PRESSED;
    } else {
        return rec_fail(r, "%s: " BRAKE_NAME ": %.9g is not 0 (released) or 1 (pressed)", where, v);
    }
    return 0;
}

/* The frames the fast path may return from pos on: whole frames in the buffer, no further
 * than the header's frame count (reaching the count, running dry and errors are the generic
 * path's). */
static void fast_update(rec_reader_t *r)
{
    uint64_t n = 0u;
    if (r->fmt == FMT_BIN && r->fast_layout && !r->failed) {
        n = (uint64_t)((r->len - r->pos) / r->frame_bytes);
        if (r->frames != 0u && r->frames - r->count < n) {
            n = r->frames - r->count;
        }
    }
    r->fast_next = r->buf + r->pos;
    r->fast_end = r->fast_next + (size_t)n * r->frame_bytes;
}

rec_reader_t *rec_open(const char *path, const params_t *p, char *err, size_t errlen)
{
    rec_reader_t *r = calloc(1, sizeof *r);
    int rc;
    if (r == NULL || (r->buf = calloc(1, REC_BUF + REC_SLACK)) == NULL) {
        err_say(err, errlen, "%s: out of memory", path);
        free(r);
        return NULL;
    }
    snprintf(r->name, sizeof r->name, "%s", strcmp(path, "-") == 0 ? "<stdin>" : path);
    r->brake_col = -1;
    r->brake = HAL_BRAKE_UNKNOWN;
    r->winding_col = -1;
    r->period_max = (uint32_t)p->sensing_pwm_period_cnt;
    r->vdc_max = (1u << (unsigned)p->sensing_vdc_adc_bits) - 1u;
    r->p = *p;
    r->pwm_hz = p->sensing_pwm_hz;
    r->i_fs = p->sensing_current_full_scale_a;
    r->adc_bits = (unsigned)p->sensing_adc_bits;
    r->angle_bits = (unsigned)p->sensing_angle_bits;
    r->adc_max = (1u << r->adc_bits) - 1u;
    r->angle_max = (1u << r->angle_bits) - 1u;
    if (strcmp(path, "-") == 0) {
        r->f = stdin;
    } else {
        r->f = fopen(path, "rb");
        r->own_f = 1;
        if (r->f == NULL) {
            err_say(err, errlen, "%s: cannot open: %s", path, strerror(errno));
            free(r->buf);
            free(r);
            return NULL;
        }
    }
    (void)rec_refill(r);
    rc = rec_io_failed(r);
    if (rc == 0) {
        int magic = r->len >= sizeof BIN_MAGIC && memcmp(r->buf, BIN_MAGIC, sizeof BIN_MAGIC) == 0;
        r->fmt = (magic || rec_ends_with(path, ".bin")) ? FMT_BIN : FMT_CSV;
        rc = r->fmt == FMT_BIN ? rec_bin_header(r) : rec_csv_header(r);
    }
    if (rc != 0) {
        err_say(err, errlen, "%s", r->err);
        rec_close(r);
        return NULL;
    }
    fast_update(r);
    return r;
}

/* Every frame the fast path does not take (rec_read); out of line, so that the fast path
 * needs no stack frame. */
__attribute__((noinline)) static int read_slow(rec_reader_t *r, double *t_s, obs_sample_t *s)
{
    int rc = -1;
    r->pos = (size_t)(r->fast_next - r->buf);
    if (!r->failed) {
        rc = (r->fmt == FMT_BIN) ? rec_bin_read(r, t_s, s) : rec_csv_read(r, t_s, s);
    }
    fast_update(r);
    return rc;
}

/* The per-sample path: a replay spends a good part of its time here. The fast path takes a
 * frame the generic one would accept with the same result (the inputs in range, the brake 0 or
 * 1); any other frame, and every frame beyond fast_end, goes the generic way, which reports
 * the error. `inline`: LTO then inlines it into the HAL stub's loop. */
/* A frame's voltages word (va_cnt .. vdc_cnt) the generic path would refuse. */
static inline int fast_v_bad(const rec_reader_t *r, uint64_t v)
{
    const uint32_t top = r->period_max;
    return ((v & r->fast_vdc_bad) != 0u) || ((uint32_t)(v & 0xffffu) > top)
           || ((uint32_t)((v >> 16) & 0xffffu) > top) || ((uint32_t)((v >> 32) & 0xffffu) > top);
}

inline int rec_read(rec_reader_t *r, double *t_s, obs_sample_t *s)
{
    const unsigned char *p = r->fast_next;
    if (p < r->fast_end) {
        uint64_t w;
        memcpy(&w, p, sizeof w);
        if ((w & r->fast_bad) == 0u) {
            uint64_t v = 0u;
            int16_t wc = INT16_MIN;
            if (r->has_v) {
                memcpy(&v, p + r->v_off, sizeof v);
                if (fast_v_bad(r, v)) {
                    return read_slow(r, t_s, s);
                }
            }
            if (r->winding_col >= 0) {
                wc = (int16_t)get_u16(p + r->winding_off);
                if (wc < WINDING_MIN_C16) {
                    return read_slow(r, t_s, s);
                }
            }
            if (r->brake_col >= 0) {
                const unsigned brake = get_u16(p + r->brake_off);
                if (brake > HAL_BRAKE_PRESSED) {
                    return read_slow(r, t_s, s);
                }
                r->brake = brake;
            }
            w = (w & r->fast_keep) | ((w & r->fast_move) << 16);
            memcpy(s, &w, sizeof w);
            s->three_phase = (uint16_t)r->three_phase;
            memcpy(&s->va_cnt, &v, sizeof v);
            s->has_v = (uint16_t)r->has_v;
            s->winding_c16 = wc;
            r->frame = p;
            r->fast_next = p + r->frame_bytes;
            if (t_s != NULL) {
                *t_s = r->t0_s + (double)r->count * r->period_s;
            }
            r->count++;
            return 1;
        }
    }
    return read_slow(r, t_s, s);
}

double rec_time_s(const rec_reader_t *r)
{
    if (r->count == 0u) {
        return (double)NAN;
    }
    return r->fmt == FMT_BIN ? r->t0_s + (double)(r->count - 1u) * r->period_s : r->t_prev;
}

void rec_fast_path_off(rec_reader_t *r)
{
    r->fast_layout = 0;
    r->fast_end = r->fast_next;
}

const char *rec_error(const rec_reader_t *r)
{
    return r->err;
}

uint64_t rec_count(const rec_reader_t *r)
{
    return r->count;
}

int rec_is_binary(const rec_reader_t *r)
{
    return r->fmt == FMT_BIN;
}

int rec_three_phase(const rec_reader_t *r)
{
    return r->three_phase;
}

double rec_rate_hz(const rec_reader_t *r)
{
    return r->fmt == FMT_BIN ? r->rate_hz : r->pwm_hz;
}

uint64_t rec_frames_hint(const rec_reader_t *r)
{
    return r->fmt == FMT_BIN ? r->frames : 0u;
}

unsigned rec_brake(const rec_reader_t *r)
{
    return r->brake;
}

size_t rec_extra_count(const rec_reader_t *r)
{
    return r->nextra;
}

const char *rec_extra_name(const rec_reader_t *r, size_t i)
{
    return i < r->nextra ? r->col[r->extra_col[i]] : NULL;
}

int rec_extra_find(const rec_reader_t *r, const char *name)
{
    size_t i;
    for (i = 0; i < r->nextra; i++) {
        if (strcmp(r->col[r->extra_col[i]], name) == 0) {
            return (int)i;
        }
    }
    return -1;
}

double rec_extra_value(const rec_reader_t *r, size_t i)
{
    size_t c;
    const bin_chan_t *ch;
    uint16_t raw;
    if (i >= r->nextra || r->count == 0) {
        return (double)NAN;
    }
    c = r->extra_col[i];
    if (r->fmt == FMT_CSV) {
        return r->val[c];
    }
    ch = &r->chan[c];
    raw = get_u16(r->frame + 2 * c);
    return ((ch->is_signed ? (double)(int16_t)raw : (double)raw) - ch->offset) * ch->scale;
}

void rec_close(rec_reader_t *r)
{
    if (r == NULL) {
        return;
    }
    if (r->own_f && r->f != NULL) {
        (void)fclose(r->f);
    }
    free(r->buf);
    free(r);
}
