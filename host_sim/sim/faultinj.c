/* Fault injection (faultinj.h). */
#include "faultinj.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const double two_pi = 6.283185307179586;

/* One row per kind: spec name, whether it takes =VALUE, its default, unit (for --help). */
typedef struct {
    const char *name;
    int has_value;
    double def;
    const char *unit;
} fi_row_t;

static const fi_row_t rows[FI_N] = {
    [FI_NONE]        = { "none",        0, 0.0,   "" },
    [FI_OPEN_A]      = { "open-a",      0, 0.0,   "" },
    [FI_OPEN_B]      = { "open-b",      0, 0.0,   "" },
    [FI_OPEN_C]      = { "open-c",      0, 0.0,   "" },
    [FI_OFFSET_A]    = { "offset-a",    1, 50.0,  "A" },
    [FI_OFFSET_B]    = { "offset-b",    1, 50.0,  "A" },
    [FI_OFFSET_C]    = { "offset-c",    1, 50.0,  "A" },
    [FI_CLIP]        = { "clip",        0, 0.0,   "" },
    [FI_SENSOR_SUM]  = { "sensor-sum",  0, 0.0,   "" },
    [FI_OVERCURRENT] = { "overcurrent", 1, 950.0, "A" },
    [FI_ANGLE_JUMP]  = { "angle-jump",  1, 30.0,  "deg" },
    [FI_ANGLE_STUCK] = { "angle-stuck", 0, 0.0,   "" },
    [FI_INDEX_LOSS]  = { "index-loss",  0, 0.0,   "" },
};

void fi_none(fi_t *f)
{
    memset(f, 0, sizeof *f);
    f->kind = FI_NONE;
    f->t_visible_s = -1.0;
}

const char *fi_name(fi_kind_t k)
{
    return (k >= FI_NONE && k < FI_N) ? rows[k].name : "?";
}

const char *fi_help(void)
{
    return "open-a|b|c, offset-a|b|c=A (50), clip, sensor-sum, overcurrent=A (950), "
           "angle-jump=DEG (30), angle-stuck, index-loss";
}

int fi_needs_three_phase(fi_kind_t k)
{
    return k == FI_SENSOR_SUM || k == FI_OFFSET_C;
}

int fi_recordable(fi_kind_t k)
{
    return k != FI_INDEX_LOSS;
}

int fi_parse(const char *spec, fi_t *f, char *err, size_t errlen)
{
    const char *at = strrchr(spec, '@'), *eq = strchr(spec, '=');
    size_t name_len;
    char *end;
    int k;
    fi_none(f);
    if (at == NULL) {
        snprintf(err, errlen, "'%s': want KIND@T_S or KIND=VALUE@T_S (KIND: %s)", spec, fi_help());
        return -1;
    }
    if (eq != NULL && eq > at) {
        eq = NULL;
    }
    name_len = (size_t)((eq != NULL ? eq : at) - spec);
    for (k = FI_NONE + 1; k < FI_N; k++) {
        if (strlen(rows[k].name) == name_len && strncmp(spec, rows[k].name, name_len) == 0) {
            break;
        }
    }
    if (k == FI_N) {
        snprintf(err, errlen, "'%.*s': unknown fault (one of: %s)", (int)name_len, spec, fi_help());
        return -1;
    }
    f->kind = (fi_kind_t)k;
    f->value = rows[k].def;
    if (eq != NULL) {
        if (!rows[k].has_value) {
            snprintf(err, errlen, "%s takes no =VALUE", rows[k].name);
            return -1;
        }
        f->value = strtod(eq + 1, &end);
        if (end == eq + 1 || end != at || !isfinite(f->value)) {
            snprintf(err, errlen, "%s: '%.*s' is not a number (%s)", rows[k].name,
                     (int)(at - eq - 1), eq + 1, rows[k].unit);
            return -1;
        }
    }
    f->t_s = strtod(at + 1, &end);
    if (end == at + 1 || *end != '\0' || !isfinite(f->t_s)) {
        snprintf(err, errlen, "%s: '%s' is not a time in seconds", rows[k].name, at + 1);
        return -1;
    }
    return 0;
}

static int running(fi_t *f, double t_s)
{
    if (f->kind == FI_NONE || t_s < f->t_s) {
        return 0;
    }
    f->started = 1;
    return 1;
}

/* The fault shows in the inputs from now on (the first call wins). */
static void visible(fi_t *f, double t_s)
{
    if (f->t_visible_s < 0.0) {
        f->t_visible_s = t_s;
    }
}

void fi_currents(fi_t *f, double t_s, double theta_e_rad, double *ia, double *ib, double *ic)
{
    double *ph[3] = { ia, ib, ic };
    if (!running(f, t_s)) {
        return;
    }
    switch (f->kind) {
    case FI_OPEN_A:
    case FI_OPEN_B:
    case FI_OPEN_C: {
        /* The other two phases are in series: they carry their difference current. */
        int x = (int)(f->kind - FI_OPEN_A);
        double *p1 = ph[(x + 1) % 3], *p2 = ph[(x + 2) % 3];
        double i = (*p1 - *p2) / 2.0;
        *ph[x] = 0.0;
        *p1 = i;
        *p2 = -i;
        visible(f, t_s);
        break;
    }
    case FI_OVERCURRENT: {
        /* The current vector becomes VALUE amps on the q axis (amplitude-invariant). */
        double q = theta_e_rad + two_pi / 4.0;
        *ia = f->value * cos(q);
        *ib = f->value * cos(q - two_pi / 3.0);
        *ic = f->value * cos(q + two_pi / 3.0);
        visible(f, t_s);
        break;
    }
    default:
        break;
    }
}

void fi_sensors(fi_t *f, double t_s, const params_t *p, double *ia, double *ib, double *ic,
                double *theta_m_rad)
{
    if (!running(f, t_s)) {
        if (f->kind == FI_INDEX_LOSS) {
            f->theta_prev_rad = *theta_m_rad;
        }
        return;
    }
    switch (f->kind) {
    case FI_OFFSET_A: *ia += f->value; visible(f, t_s); break;
    case FI_OFFSET_B: *ib += f->value; visible(f, t_s); break;
    case FI_OFFSET_C: *ic += f->value; visible(f, t_s); break;
    case FI_CLIP:
        *ia = 2.0 * p->sensing_current_full_scale_a;   /* beyond the top: the converter clamps */
        visible(f, t_s);
        break;
    case FI_SENSOR_SUM:
        *ic = 0.0;
        visible(f, t_s);
        break;
    case FI_ANGLE_JUMP:
        *theta_m_rad = fmod(*theta_m_rad + f->value * two_pi / 360.0 + two_pi, two_pi);
        visible(f, t_s);
        break;
    case FI_ANGLE_STUCK:
        if (f->t_visible_s < 0.0) {
            f->theta_hold_rad = *theta_m_rad;
        }
        *theta_m_rad = f->theta_hold_rad;
        visible(f, t_s);
        break;
    case FI_INDEX_LOSS: {
        /* A wrap of the reading is the index position passing: the count now goes on. */
        double th = *theta_m_rad;
        if (th < f->theta_prev_rad - two_pi / 2.0) {
            f->extra_rad += two_pi;
        } else if (th > f->theta_prev_rad + two_pi / 2.0) {
            f->extra_rad -= two_pi;
        }
        f->theta_prev_rad = th;
        if (f->extra_rad != 0.0) {
            visible(f, t_s);
        }
        *theta_m_rad = th + f->extra_rad;
        break;
    }
    default:
        break;
    }
}

uint16_t fi_angle_cnt(const params_t *p, double theta_m_rad)
{
    double n = floor(theta_m_rad * ldexp(1.0, (int)p->sensing_angle_bits) / two_pi);
    n -= 65536.0 * floor(n / 65536.0);
    if (!(n >= 0.0) || n >= 65536.0) {
        n = 0.0;
    }
    return (uint16_t)n;
}
