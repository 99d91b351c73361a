/* The recording writer (recording.h): CSV counts or the binary format, through an outfile_t so
 * that the file appears only when rec_writer_close succeeds. */
#include "recording.h"
#include "errmsg.h"
#include "outfile.h"
#include "rec_format.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define BIN_STDOUT "-.bin"   /* the binary format on stdout (recording.h) */
#define WBUF 65536u

struct rec_writer {
    outfile_t out;
    int bin, three_phase, volts, winding;
    double rate_hz, t0_s;
    uint64_t count, expect;   /* frames written; announced by rec_writer_expect (0: none) */
    size_t nextra;
    int brake_i;   /* the extra that is the brake switch, -1 if none */
    char name[REC_MAX_COLS][REC_NAME_LEN];
    double scale[REC_MAX_COLS];
    size_t wlen;
    unsigned char wbuf[WBUF];
};

static void bin_chan(unsigned char *e, const char *name, int is_signed, double scale, double offset)
{
    memset(e, 0, BIN_CHAN_SIZE);
    memcpy(e, name, strlen(name));
    e[32] = (unsigned char)(is_signed != 0);
    put_f64(e + 40, scale);
    put_f64(e + 48, offset);
}

/* The header goes into the write buffer (it is smaller than WBUF), so that rec_writer_expect
 * can still fill in the frame count before the first flush. */
static void bin_write_header(rec_writer_t *w, const params_t *p)
{
    unsigned char *h = w->wbuf;
    size_t nch = 0, i, size;
    double half = ldexp(1.0, (int)p->sensing_adc_bits - 1);
    double i_lsb = p->sensing_current_full_scale_a / half;
    double th_lsb = TWO_PI / ldexp(1.0, (int)p->sensing_angle_bits);
    unsigned char *t = h + BIN_FIXED_SIZE;
    bin_chan(t + BIN_CHAN_SIZE * nch++, "ia_cnt", 0, i_lsb, half);
    bin_chan(t + BIN_CHAN_SIZE * nch++, "ib_cnt", 0, i_lsb, half);
    if (w->three_phase) {
        bin_chan(t + BIN_CHAN_SIZE * nch++, "ic_cnt", 0, i_lsb, half);
    }
    bin_chan(t + BIN_CHAN_SIZE * nch++, "theta_cnt", 0, th_lsb, 0.0);
    if (w->volts) {
        const double period = p->sensing_pwm_period_cnt;
        for (i = VIN_VA; i <= VIN_VC; i++) {
            bin_chan(t + BIN_CHAN_SIZE * nch++, RAW_V_NAME[i], 0, 1.0 / period, 0.5 * period);
        }
        bin_chan(t + BIN_CHAN_SIZE * nch++, RAW_V_NAME[VIN_VDC], 0,
                 p->sensing_vdc_full_scale_v / ldexp(1.0, (int)p->sensing_vdc_adc_bits), 0.0);
    }
    if (w->winding) {
        bin_chan(t + BIN_CHAN_SIZE * nch++, WINDING_NAME, 1, WINDING_LSB_C, 0.0);
    }
    for (i = 0; i < w->nextra; i++) {
        bin_chan(t + BIN_CHAN_SIZE * nch++, w->name[i], (int)i != w->brake_i, w->scale[i], 0.0);
    }
    size = BIN_FIXED_SIZE + BIN_CHAN_SIZE * nch;
    memcpy(h, BIN_MAGIC, sizeof BIN_MAGIC);
    put_u16(h + 8, BIN_VERSION);
    put_u16(h + 10, (uint16_t)size);
    put_u16(h + 12, (uint16_t)nch);
    put_u16(h + 14, 0);
    put_f64(h + 16, w->rate_hz);
    put_f64(h + 24, w->t0_s);
    put_u64(h + BIN_OFF_FRAMES, 0);   /* rec_writer_expect, or patched by rec_writer_close */
    w->wlen = size;
}

static void csv_write_header(rec_writer_t *w, const params_t *p)
{
    size_t i;
    FILE *f = w->out.f;
    fprintf(f, "# EV recording (counts): pwm_hz=%.9g current_full_scale_a=%.9g adc_bits=%d "
            "angle_bits=%d", p->sensing_pwm_hz, p->sensing_current_full_scale_a,
            (int)p->sensing_adc_bits, (int)p->sensing_angle_bits);
    if (w->volts) {
        fprintf(f, " pwm_period_cnt=%d vdc_adc_bits=%d vdc_full_scale_v=%.9g",
                (int)p->sensing_pwm_period_cnt, (int)p->sensing_vdc_adc_bits,
                p->sensing_vdc_full_scale_v);
    }
    fprintf(f, "\nt_s,ia_cnt,ib_cnt%s,theta_cnt%s%s", w->three_phase ? ",ic_cnt" : "",
            w->volts ? ",va_cnt,vb_cnt,vc_cnt,vdc_cnt" : "", w->winding ? "," WINDING_NAME : "");
    for (i = 0; i < w->nextra; i++) {
        fprintf(f, ",%s", w->name[i]);
    }
    fputc('\n', f);
}

rec_writer_t *rec_writer_open(const char *path, const params_t *p, int inputs, double t0_s,
                              const rec_channel_t *extras, size_t n_extras,
                              char *err, size_t errlen)
{
    rec_writer_t *w;
    size_t i, j;
    int bin = rec_ends_with(path, ".bin"), to_stdout = strcmp(path, "-") == 0 || strcmp(path, BIN_STDOUT) == 0;
    if (!bin && !to_stdout && !rec_ends_with(path, ".csv")) {
        err_say(err, errlen, "%s: recording name must end in .csv or .bin (or be - or -.bin for stdout)",
            path);
        return NULL;
    }
    if (n_extras > REC_MAX_COLS - 9u) {
        err_say(err, errlen, "%s: %zu extra channels, at most %d", path, n_extras, REC_MAX_COLS - 9);
        return NULL;
    }
    for (i = 0; i < n_extras; i++) {
        const char *n = extras[i].name;
        int clash = n == NULL || n[0] == '\0' || strchr(n, ',') != NULL
                    || strlen(n) >= (bin ? BIN_NAME_SIZE : REC_NAME_LEN) || strcmp(n, "t_s") == 0;
        for (j = 0; j < IN_N && !clash; j++) {
            clash = strcmp(n, RAW_NAME[j]) == 0 || strcmp(n, PHYS_NAME[j]) == 0;
        }
        for (j = 0; j < VIN_N && !clash; j++) {
            clash = strcmp(n, RAW_V_NAME[j]) == 0 || strcmp(n, PHYS_V_NAME[j]) == 0;
        }
        clash = clash || strcmp(n, WINDING_NAME) == 0;
        for (j = 0; j < i && !clash; j++) {
            clash = strcmp(n, extras[j].name) == 0;
        }
        if (clash) {
            err_say(err, errlen, "%s: extra channel %zu: name '%s' empty, too long, with a comma, "
                "or taken", path, i + 1, n != NULL ? n : "");
            return NULL;
        }
        if (bin && !(extras[i].scale > 0.0 && isfinite(extras[i].scale))) {
            err_say(err, errlen, "%s: %s: scale must be a positive number", path, n);
            return NULL;
        }
    }
    w = calloc(1, sizeof *w);
    if (w == NULL) {
        err_say(err, errlen, "%s: out of memory", path);
        return NULL;
    }
    w->bin = bin;
    w->three_phase = (inputs & REC_W_THREE_PHASE) != 0;
    w->volts = (inputs & REC_W_VOLTAGES) != 0;
    w->winding = (inputs & REC_W_WINDING) != 0;
    w->rate_hz = p->sensing_pwm_hz;
    w->t0_s = t0_s;
    w->nextra = n_extras;
    w->brake_i = -1;
    for (i = 0; i < n_extras; i++) {
        strcpy(w->name[i], extras[i].name);
        w->scale[i] = extras[i].scale;
        if (strcmp(extras[i].name, BRAKE_NAME) == 0) {
            w->brake_i = (int)i;
            w->scale[i] = 1.0;
        }
    }
    if (outfile_open(&w->out, to_stdout ? "-" : path, bin ? "wb" : "w", err, errlen) != 0) {
        free(w);
        return NULL;
    }
    if (bin) {
        bin_write_header(w, p);
    } else {
        csv_write_header(w, p);
    }
    return w;
}

int rec_writer_expect(rec_writer_t *w, uint64_t frames)
{
    if (w->count != 0 || w->expect != 0 || frames == 0) {
        return -1;
    }
    w->expect = frames;
    if (w->bin) {
        put_u64(w->wbuf + BIN_OFF_FRAMES, frames);
    }
    return 0;
}

static int flush_wbuf(rec_writer_t *w, char *err, size_t errlen)
{
    if (w->wlen > 0 && fwrite(w->wbuf, 1, w->wlen, w->out.f) != w->wlen) {
        err_say(err, errlen, "%s: write error: %s", w->out.path, strerror(errno));
        return -1;
    }
    w->wlen = 0;
    return 0;
}

int rec_write(rec_writer_t *w, const obs_sample_t *s, const double *extra, char *err, size_t errlen)
{
    size_t i;
    if (w->winding && s->winding_c16 < WINDING_MIN_C16) {   /* INT16_MIN (none) among them */
        err_say(err, errlen, "%s: record %llu: " WINDING_NAME ": %.9g degC is outside %.9g..%.9g "
            "degC", w->out.path, (unsigned long long)w->count + 1u,
            (double)s->winding_c16 * WINDING_LSB_C, WINDING_MIN_C, WINDING_MAX_C);
        return -1;
    }
    if (w->brake_i >= 0 && extra[w->brake_i] != 0.0 && extra[w->brake_i] != 1.0) {
        err_say(err, errlen, "%s: record %llu: " BRAKE_NAME ": %.9g is not 0 or 1", w->out.path,
            (unsigned long long)w->count + 1u, extra[w->brake_i]);
        return -1;
    }
    if (!w->bin) {
        FILE *f = w->out.f;
        fprintf(f, "%.9f,%u,%u", w->t0_s + (double)w->count / w->rate_hz, s->ia_cnt, s->ib_cnt);
        if (w->three_phase) {
            fprintf(f, ",%u", s->ic_cnt);
        }
        fprintf(f, ",%u", s->theta_cnt);
        if (w->volts) {
            fprintf(f, ",%u,%u,%u,%u", s->va_cnt, s->vb_cnt, s->vc_cnt, s->vdc_cnt);
        }
        if (w->winding) {
            fprintf(f, ",%.9g", (double)s->winding_c16 * WINDING_LSB_C);
        }
        for (i = 0; i < w->nextra; i++) {
            fprintf(f, ",%.9g", extra[i]);
        }
        if (fputc('\n', f) == EOF) {
            err_say(err, errlen, "%s: write error: %s", w->out.path, strerror(errno));
            return -1;
        }
    } else {
        unsigned char *p;
        if (w->wlen + 2u * (w->nextra + 9u) > WBUF && flush_wbuf(w, err, errlen) != 0) {
            return -1;
        }
        p = w->wbuf + w->wlen;
        put_u16(p, s->ia_cnt);
        put_u16(p + 2, s->ib_cnt);
        p += 4;
        if (w->three_phase) {
            put_u16(p, s->ic_cnt);
            p += 2;
        }
        put_u16(p, s->theta_cnt);
        p += 2;
        if (w->volts) {
            put_u16(p, s->va_cnt);
            put_u16(p + 2, s->vb_cnt);
            put_u16(p + 4, s->vc_cnt);
            put_u16(p + 6, s->vdc_cnt);
            p += 8;
        }
        if (w->winding) {
            put_u16(p, (uint16_t)s->winding_c16);
            p += 2;
        }
        for (i = 0; i < w->nextra; i++) {
            double raw = floor(extra[i] / w->scale[i] + 0.5);
            if (!(raw >= -32768.0 && raw <= 32767.0)) {
                err_say(err, errlen, "%s: record %llu: %s: %.9g does not fit int16 at scale %.9g",
                    w->out.path, (unsigned long long)w->count + 1u, w->name[i], extra[i], w->scale[i]);
                return -1;
            }
            put_u16(p, (uint16_t)(int16_t)raw);
            p += 2;
        }
        w->wlen = (size_t)(p - w->wbuf);
    }
    w->count++;
    return 0;
}

int rec_writer_close(rec_writer_t *w, char *err, size_t errlen)
{
    int rc = 0;
    if (w->expect != 0 && w->count != w->expect) {
        err_say(err, errlen, "%s: frame count: %llu frames written, %llu announced", w->out.path,
            (unsigned long long)w->count, (unsigned long long)w->expect);
        rc = -1;
    } else if (w->bin) {
        unsigned char n[8];
        put_u64(n, w->count);
        if (flush_wbuf(w, err, errlen) != 0) {
            rc = -1;
        } else if (w->out.is_stdout) {
            /* a stream cannot be patched: the count is in the header if it was announced,
             * else the header says 0 = until end of file */
        } else if (fseek(w->out.f, (long)BIN_OFF_FRAMES, SEEK_SET) != 0 || fwrite(n, 1, 8, w->out.f) != 8) {
            err_say(err, errlen, "%s: cannot write the frame count: %s", w->out.path, strerror(errno));
            rc = -1;
        }
    }
    if (rc != 0) {
        rec_writer_abort(w, err);
        return rc;
    }
    rc = outfile_commit(&w->out, err, errlen);
    free(w);
    return rc;
}

void rec_writer_abort(rec_writer_t *w, const char *why)
{
    if (w->bin && w->out.is_stdout) {
        /* no "# ERROR" text inside binary frames: the stream just ends, short of the
         * announced frame count, which the reader reports */
        (void)fflush(stdout);
    } else {
        outfile_abort(&w->out, why);
    }
    free(w);
}
