/* The CSV reader (recording.h): a header line naming the columns, then one line per sample, in
 * counts or in physical units (converted as the converters do it, sensing.h). */
#include "rec_internal.h"
#include "sensing.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char *trim(char *s)
{
    char *e;
    while (*s == ' ' || *s == '\t') {
        s++;
    }
    e = s + strlen(s);
    while (e > s && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\r')) {
        *--e = '\0';
    }
    return s;
}

/* The next line, NUL-terminated in place (no '\n'). 1 = line, 0 = end of input, -1 = error. */
static int next_line(rec_reader_t *r, char **line)
{
    unsigned char *start, *nl;
    size_t avail = r->len - r->pos;
    nl = memchr(r->buf + r->pos, '\n', avail);
    if (nl == NULL) {
        avail = rec_refill(r);
        if (rec_io_failed(r) != 0) {
            return -1;
        }
        if (avail == 0) {
            return 0;
        }
        nl = memchr(r->buf + r->pos, '\n', avail);
        if (nl == NULL && !r->eof) {
            return rec_fail(r, "%s:%lu: line longer than %u bytes", r->name, r->line + 1, REC_BUF);
        }
    }
    start = r->buf + r->pos;
    if (nl == NULL) {   /* a last line without '\n': the buffer has one spare byte for the NUL */
        nl = r->buf + r->len;
        r->pos = r->len;
    } else {
        r->pos = (size_t)(nl - r->buf) + 1u;
    }
    *nl = '\0';
    r->line++;
    *line = (char *)start;
    return 1;
}

/* A line that carries no data: blank, or a '#' comment. A "# ERROR" comment is what a
 * producer writes when it failed, so the input is incomplete: that is an error. */
static int skip_line(rec_reader_t *r, char *s, int *skip)
{
    s = trim(s);
    *skip = (s[0] == '\0' || s[0] == '#');
    if (strncmp(s, "# ERROR", 7) == 0) {
        return rec_fail(r, "%s:%lu: input: its producer failed (%s)", r->name, r->line, s);
    }
    return 0;
}

/* The voltages: counts if any *_cnt of them is there, else volts; all four or none. */
static int csv_voltage_columns(rec_reader_t *r)
{
    int k;
    rec_find_voltages(r, RAW_V_NAME);
    r->v_raw = r->has_v;
    if (!r->has_v) {
        rec_find_voltages(r, PHYS_V_NAME);
    }
    for (k = 0; k < VIN_N && r->has_v; k++) {
        if (r->v_col[k] < 0) {
            const char *const *n = r->v_raw ? RAW_V_NAME : PHYS_V_NAME;
            return rec_fail(r, "%s:%lu: %s: column missing (the voltages are %s, %s, %s, %s: all "
                            "or none)", r->name, r->line, n[k], n[0], n[1], n[2], n[3]);
        }
    }
    return 0;
}

int rec_csv_header(rec_reader_t *r)
{
    char *line, *s, *comma;
    int rc, skip, k, raw_any;
    const char *const *names;
    do {
        rc = next_line(r, &line);
        if (rc <= 0) {
            return rc < 0 ? -1 : rec_fail(r, "%s:%lu: header: no header line (empty input)", r->name, r->line);
        }
        if (skip_line(r, line, &skip) != 0) {
            return -1;
        }
    } while (skip);
    r->ncols = 0;
    for (s = line;; s = comma + 1) {
        char *name;
        comma = strchr(s, ',');
        if (comma != NULL) {
            *comma = '\0';
        }
        name = trim(s);
        if (r->ncols == REC_MAX_COLS) {
            return rec_fail(r, "%s:%lu: header: more than %d columns", r->name, r->line,
                            REC_MAX_COLS);
        }
        if (name[0] == '\0') {
            return rec_fail(r, "%s:%lu: header: column %zu has no name", r->name, r->line, r->ncols + 1);
        }
        if (strlen(name) >= REC_NAME_LEN) {
            return rec_fail(r, "%s:%lu: header: column %zu: name longer than %d characters",
                            r->name, r->line, r->ncols + 1, REC_NAME_LEN - 1);
        }
        if (rec_find_col(r, name) >= 0) {
            return rec_fail(r, "%s:%lu: %s: column named twice", r->name, r->line, name);
        }
        strcpy(r->col[r->ncols++], name);
        if (comma == NULL) {
            break;
        }
    }
    r->t_col = rec_find_col(r, "t_s");
    if (r->t_col < 0) {
        return rec_fail(r, "%s:%lu: t_s: required column missing", r->name, r->line);
    }
    raw_any = rec_find_col(r, "ia_cnt") >= 0 || rec_find_col(r, "ib_cnt") >= 0 || rec_find_col(r, "theta_cnt") >= 0;
    r->raw = raw_any;
    names = raw_any ? RAW_NAME : PHYS_NAME;
    for (k = 0; k < IN_N; k++) {
        r->in_col[k] = rec_find_col(r, names[k]);
        if (r->in_col[k] < 0 && k != IN_IC) {
            return rec_fail(r, "%s:%lu: %s: required column missing (%s)", r->name, r->line,
                            names[k], raw_any ? "counts: t_s, ia_cnt, ib_cnt, theta_cnt"
                                    : "physical: t_s, ia_A, ib_A, theta_m_rad; or counts *_cnt");
        }
    }
    r->three_phase = r->in_col[IN_IC] >= 0;
    r->brake_col = rec_find_col(r, BRAKE_NAME);
    if (csv_voltage_columns(r) != 0) {
        return -1;
    }
    rec_list_extras(r);
    return 0;
}

/* A count column: a whole number in 0 .. max. */
static int csv_count(rec_reader_t *r, int col, uint32_t max, uint16_t *cnt)
{
    double v = r->val[col];
    if (v != floor(v)) {
        return rec_fail(r, "%s:%lu: %s: %.9g is not a whole count", r->name, r->line,
                        r->col[col], v);
    }
    if (v < 0.0 || v > (double)max) {
        return rec_fail(r, "%s:%lu: %s: %.9g is outside 0..%lu", r->name, r->line, r->col[col], v,
                        (unsigned long)max);
    }
    *cnt = (uint16_t)v;
    return 0;
}

/* The pole voltages in volts: each a fraction of the row's DC link (sensing.h). */
static int csv_volts(rec_reader_t *r, obs_sample_t *s)
{
    uint16_t *const cnt[3] = { &s->va_cnt, &s->vb_cnt, &s->vc_cnt };
    const double vdc = r->val[r->v_col[VIN_VDC]];
    int k;
    if (!(vdc > 0.0)) {
        return rec_fail(r, "%s:%lu: vdc_V: %.9g is not positive (the pole voltages are fractions "
                        "of it)", r->name, r->line, vdc);
    }
    s->vdc_cnt = rec_vdc_to_cnt(&r->p, vdc);
    for (k = VIN_VA; k <= VIN_VC; k++) {
        const double v = r->val[r->v_col[k]];
        if (rec_pole_to_cnt(&r->p, v, vdc, cnt[k]) != 0) {
            return rec_fail(r, "%s:%lu: %s: %.9g V is beyond the DC link's rails, +-vdc_V/2 = "
                            "+-%.9g V", r->name, r->line, PHYS_V_NAME[k], v, 0.5 * vdc);
        }
    }
    return 0;
}

/* The voltages and the winding temperature of a row (obs_sample_t's defaults without them). */
static int csv_voltages(rec_reader_t *r, obs_sample_t *s)
{
    int rc = 0;
    s->has_v = (uint16_t)r->has_v;
    s->va_cnt = s->vb_cnt = s->vc_cnt = s->vdc_cnt = 0u;
    s->winding_c16 = INT16_MIN;
    if (r->has_v && r->v_raw) {
        rc = (csv_count(r, r->v_col[VIN_VA], r->period_max, &s->va_cnt) != 0
              || csv_count(r, r->v_col[VIN_VB], r->period_max, &s->vb_cnt) != 0
              || csv_count(r, r->v_col[VIN_VC], r->period_max, &s->vc_cnt) != 0
              || csv_count(r, r->v_col[VIN_VDC], r->vdc_max, &s->vdc_cnt) != 0) ? -1 : 0;
    } else if (r->has_v) {
        rc = csv_volts(r, s);
    }
    if (rc == 0 && r->winding_col >= 0
        && rec_winding_to_c16(r->val[r->winding_col], &s->winding_c16) != 0) {
        rc = rec_fail(r, "%s:%lu: " WINDING_NAME ": %.9g is outside %.9g..%.9g degC", r->name,
                      r->line, r->val[r->winding_col], WINDING_MIN_C, WINDING_MAX_C);
    }
    return rc;
}

int rec_csv_read(rec_reader_t *r, double *t_s, obs_sample_t *s)
{
    char *line, *field, *comma, *end;
    size_t n;
    int rc, skip;
    double t, dt, ts;
    do {
        rc = next_line(r, &line);
        if (rc <= 0) {
            return rc;
        }
        if (skip_line(r, line, &skip) != 0) {
            return -1;
        }
    } while (skip);
    n = 0;
    for (field = line;; field = comma + 1) {
        comma = strchr(field, ',');
        if (comma != NULL) {
            *comma = '\0';
        }
        if (n < r->ncols) {
            char *v = trim(field);
            double d;
            errno = 0;
            d = strtod(v, &end);
            if (v[0] == '\0' || *end != '\0') {
                return rec_fail(r, "%s:%lu: %s: '%s' is not a number", r->name, r->line,
                                r->col[n], v);
            }
            if (!isfinite(d)) {
                return rec_fail(r, "%s:%lu: %s: '%s' is not a finite number", r->name, r->line, r->col[n], v);
            }
            r->val[n] = d;
        }
        n++;
        if (comma == NULL) {
            break;
        }
    }
    if (n != r->ncols) {
        return rec_fail(r, "%s:%lu: row: %zu fields, the header has %zu", r->name, r->line, n, r->ncols);
    }
    t = r->val[r->t_col];
    if (r->count > 0) {
        ts = 1.0 / r->pwm_hz;
        dt = t - r->t_prev;
        if (!(dt > 0.0)) {
            return rec_fail(r, "%s:%lu: t_s: %.9g is not after the previous sample's %.9g", r->name,
                            r->line, t, r->t_prev);
        }
        if (fabs(dt - ts) > PERIOD_TOL * ts) {
            return rec_fail(r, "%s:%lu: t_s: step %.6g us is %.3g %% off the PWM period %.6g us "
                            "(pwm_hz %.9g; at most %g %%)", r->name, r->line, dt * 1e6,
                            100.0 * fabs(dt - ts) / ts, ts * 1e6, r->pwm_hz, 100.0 * PERIOD_TOL);
        }
    }
    r->t_prev = t;
    if (r->brake_col >= 0) {
        char where[sizeof r->name + 32];
        snprintf(where, sizeof where, "%s:%lu", r->name, r->line);
        if (rec_set_brake(r, r->val[r->brake_col], where) != 0) {
            return -1;
        }
    }
    s->three_phase = (uint16_t)r->three_phase;
    s->ic_cnt = 0;
    if (r->raw) {
        if (csv_count(r, r->in_col[IN_IA], r->adc_max, &s->ia_cnt) != 0
            || csv_count(r, r->in_col[IN_IB], r->adc_max, &s->ib_cnt) != 0
            || (r->three_phase && csv_count(r, r->in_col[IN_IC], r->adc_max, &s->ic_cnt) != 0)
            || csv_count(r, r->in_col[IN_TH], r->angle_max, &s->theta_cnt) != 0) {
            return -1;
        }
    } else {
        s->ia_cnt = rec_current_to_cnt(&r->p, r->val[r->in_col[IN_IA]]);
        s->ib_cnt = rec_current_to_cnt(&r->p, r->val[r->in_col[IN_IB]]);
        if (r->three_phase) {
            s->ic_cnt = rec_current_to_cnt(&r->p, r->val[r->in_col[IN_IC]]);
        }
        s->theta_cnt = rec_angle_to_cnt(&r->p, r->val[r->in_col[IN_TH]]);
    }
    if (csv_voltages(r, s) != 0) {
        return -1;
    }
    if (t_s != NULL) {
        *t_s = t;
    }
    r->count++;
    return 1;
}
