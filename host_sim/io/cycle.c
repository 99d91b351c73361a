/* Drive-cycle reader and PCHIP evaluation; see cycle.h for the formats and the choice of
 * interpolation. */
#include "cycle.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#define MPH_TO_MPS 0.44704   /* exact, by definition of the mile and the hour */
#define EPA_HEADER_LINES 2   /* the most header lines an EPA file has (ftpcol.txt has one) */

static void set_err(char *err, size_t errlen, const char *fmt, ...)
{
    va_list ap;
    if (err == NULL || errlen == 0) {
        return;
    }
    va_start(ap, fmt);
    vsnprintf(err, errlen, fmt, ap);
    va_end(ap);
}

static void cycle_clear(cycle_t *c)
{
    c->n = 0;
    c->t_s = c->v_mps = c->slope_mps2 = c->dist_m = NULL;
}

void cycle_free(cycle_t *c)
{
    free(c->t_s);
    free(c->v_mps);
    free(c->slope_mps2);
    free(c->dist_m);
    cycle_clear(c);
}

/* --- fitting ----------------------------------------------------------------------------- */

static int sign_of(double x) { return (x > 0.0) - (x < 0.0); }

/* One-sided three-point slope at an end, limited so the end interval stays monotone
 * (the shape-preserving end condition of Fritsch-Carlson / SciPy). */
static double end_slope(double h0, double h1, double d0, double d1)
{
    double m = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
    if (sign_of(m) != sign_of(d0)) {
        m = 0.0;
    } else if (sign_of(d0) != sign_of(d1) && fabs(m) > 3.0 * fabs(d0)) {
        m = 3.0 * d0;
    }
    return m;
}

static double seg_distance(const cycle_t *c, size_t k, double s);

/* Takes ownership of t and v (n >= 2, checked); computes slopes and distances. */
static int cycle_fit(cycle_t *c, double *t, double *v, size_t n)
{
    size_t k;
    cycle_clear(c);
    c->t_s = t;
    c->v_mps = v;
    c->n = n;
    c->slope_mps2 = malloc(n * sizeof *c->slope_mps2);
    c->dist_m = malloc(n * sizeof *c->dist_m);
    if (c->slope_mps2 == NULL || c->dist_m == NULL) {
        cycle_free(c);
        return -1;
    }
    if (n == 2) {
        c->slope_mps2[0] = c->slope_mps2[1] = (v[1] - v[0]) / (t[1] - t[0]);
    } else {
        for (k = 1; k + 1 < n; k++) {
            double h0 = t[k] - t[k - 1], h1 = t[k + 1] - t[k];
            double d0 = (v[k] - v[k - 1]) / h0, d1 = (v[k + 1] - v[k]) / h1;
            if (sign_of(d0) * sign_of(d1) <= 0) {
                c->slope_mps2[k] = 0.0;   /* a local extremum or a flat side: no overshoot */
            } else {
                double w1 = 2.0 * h1 + h0, w2 = h1 + 2.0 * h0;
                c->slope_mps2[k] = (w1 + w2) / (w1 / d0 + w2 / d1);
            }
        }
        c->slope_mps2[0] = end_slope(t[1] - t[0], t[2] - t[1], (v[1] - v[0]) / (t[1] - t[0]),
                                     (v[2] - v[1]) / (t[2] - t[1]));
        c->slope_mps2[n - 1] = end_slope(t[n - 1] - t[n - 2], t[n - 2] - t[n - 3],
                                         (v[n - 1] - v[n - 2]) / (t[n - 1] - t[n - 2]),
                                         (v[n - 2] - v[n - 3]) / (t[n - 2] - t[n - 3]));
    }
    c->dist_m[0] = 0.0;
    for (k = 0; k + 1 < n; k++) {
        c->dist_m[k + 1] = c->dist_m[k] + seg_distance(c, k, 1.0);
    }
    return 0;
}

/* The sample checks shared by the file reader and cycle_from_samples: NULL or a reason. */
static const char *check_time(double t, double t_prev, int have_prev)
{
    if (!isfinite(t)) {
        return "not a finite number";
    }
    if (have_prev && !(t > t_prev)) {
        return "time not increasing";
    }
    return NULL;
}

static const char *check_speed(double v)
{
    if (!isfinite(v)) {
        return "not a finite number";
    }
    if (v < 0.0) {
        return "negative speed";
    }
    return NULL;
}

int cycle_from_samples(cycle_t *c, const double *t_s, const double *v_mps, size_t n, char *err,
                       size_t errlen)
{
    size_t k;
    double *t, *v;
    cycle_clear(c);
    if (n < 2) {
        set_err(err, errlen, "need at least 2 samples, got %zu", n);
        return -1;
    }
    for (k = 0; k < n; k++) {
        const char *why = check_time(t_s[k], k > 0 ? t_s[k - 1] : 0.0, k > 0);
        if (why != NULL) {
            set_err(err, errlen, "sample %zu: time_s: %s (%g)", k, why, t_s[k]);
            return -1;
        }
        why = check_speed(v_mps[k]);
        if (why != NULL) {
            set_err(err, errlen, "sample %zu: speed_mps: %s (%g)", k, why, v_mps[k]);
            return -1;
        }
    }
    t = malloc(n * sizeof *t);
    v = malloc(n * sizeof *v);
    if (t == NULL || v == NULL) {
        free(t);
        free(v);
        set_err(err, errlen, "out of memory");
        return -1;
    }
    memcpy(t, t_s, n * sizeof *t);
    memcpy(v, v_mps, n * sizeof *v);
    if (cycle_fit(c, t, v, n) != 0) {
        set_err(err, errlen, "out of memory");
        return -1;
    }
    return 0;
}

/* --- reading ----------------------------------------------------------------------------- */

typedef struct {
    const char *name;
    size_t line;
    char *err;
    size_t errlen;
} where_t;

static char *trim(char *s)
{
    char *e;
    while (*s == ' ' || *s == '\t') {
        s++;
    }
    e = s + strlen(s);
    while (e > s && isspace((unsigned char)e[-1])) {
        *--e = '\0';
    }
    return s;
}

/* A whole field as a finite double; 0, or -1 with the message written. */
static int parse_number(const char *field, const char *col, const where_t *w, double *out)
{
    char *end;
    double x;
    if (field == NULL || field[0] == '\0') {
        set_err(w->err, w->errlen, "%s:%zu: %s: missing", w->name, w->line, col);
        return -1;
    }
    errno = 0;
    x = strtod(field, &end);
    if (end == field || *end != '\0') {
        set_err(w->err, w->errlen, "%s:%zu: %s: not a number: '%s'", w->name, w->line, col, field);
        return -1;
    }
    if (!isfinite(x) || errno == ERANGE) {
        set_err(w->err, w->errlen, "%s:%zu: %s: not a finite number: '%s'", w->name, w->line, col,
                field);
        return -1;
    }
    *out = x;
    return 0;
}

static int looks_numeric(const char *tok)
{
    char *end;
    (void)strtod(tok, &end);
    return end != tok;
}

/* Split a trimmed line into its first two fields (the second "" if absent); returns 1 if
 * there are more than two. */
static int split2(char *line, int csv, char **f0, char **f1)
{
    char *rest;
    *f0 = line;
    if (csv) {
        char *comma = strchr(line, ',');
        if (comma == NULL) {
            *f1 = line + strlen(line);
            return 0;
        }
        *comma = '\0';
        rest = strchr(comma + 1, ',');
        if (rest != NULL) {
            *rest = '\0';
        }
        *f0 = trim(line);
        *f1 = trim(comma + 1);
        return rest != NULL;
    }
    rest = line + strcspn(line, " \t");
    if (*rest != '\0') {
        *rest++ = '\0';
    }
    *f1 = trim(rest);
    rest = *f1 + strcspn(*f1, " \t");
    if (*rest == '\0') {
        return 0;
    }
    *rest = '\0';
    return 1;
}

static int push(double **t, double **v, size_t *n, size_t *cap, double tk, double vk)
{
    if (*n == *cap) {
        size_t ncap = *cap == 0 ? 1024 : 2 * *cap;
        double *nt = realloc(*t, ncap * sizeof *nt);
        double *nv;
        if (nt == NULL) {
            return -1;
        }
        *t = nt;
        nv = realloc(*v, ncap * sizeof *nv);
        if (nv == NULL) {
            return -1;
        }
        *v = nv;
        *cap = ncap;
    }
    (*t)[*n] = tk;
    (*v)[*n] = vk;
    (*n)++;
    return 0;
}

static int ends_with_csv(const char *name)
{
    size_t len = strlen(name);
    return len >= 4 && name[len - 4] == '.' && tolower((unsigned char)name[len - 3]) == 'c' &&
           tolower((unsigned char)name[len - 2]) == 's' && tolower((unsigned char)name[len - 1]) == 'v';
}

int cycle_read(FILE *f, const char *name, cycle_format_t fmt, cycle_t *c, char *err, size_t errlen)
{
    char *buf = NULL;
    size_t bufcap = 0, n = 0, cap = 0;
    double *t = NULL, *v = NULL;
    int header_done = 0, rc = -1;
    where_t w;
    w.name = name;
    w.line = 0;
    w.err = err;
    w.errlen = errlen;
    cycle_clear(c);
    if (fmt == CYCLE_AUTO && ends_with_csv(name)) {
        fmt = CYCLE_CSV;
    }
    for (;;) {
        char *line, *f0, *f1;
        double tk, vk;
        const char *why;
        int extra;
        errno = 0;
        if (getline(&buf, &bufcap, f) < 0) {
            if (ferror(f)) {
                set_err(err, errlen, "%s:%zu: read error: %s", name, w.line, strerror(errno));
                goto out;
            }
            break;
        }
        w.line++;
        line = trim(buf);
        if (w.line == 1 && (unsigned char)line[0] == 0xEF && (unsigned char)line[1] == 0xBB &&
            (unsigned char)line[2] == 0xBF) {
            line += 3;   /* a UTF-8 byte-order mark, as spreadsheet exports write */
        }
        if (line[0] == '\0') {
            continue;
        }
        if (fmt == CYCLE_AUTO) {
            fmt = strncmp(line, "time_s,", 7) == 0 ? CYCLE_CSV : CYCLE_EPA_TXT;
        }
        if (!header_done) {
            if (fmt == CYCLE_CSV) {
                char *h0, *h1;
                if (split2(line, 1, &h0, &h1) != 0 || strcmp(h0, "time_s") != 0 ||
                    strcmp(h1, "speed_mps") != 0) {
                    set_err(err, errlen, "%s:%zu: header: expected 'time_s,speed_mps'", name, w.line);
                    goto out;
                }
                header_done = 1;
                continue;
            }
            if (w.line <= EPA_HEADER_LINES && !looks_numeric(line)) {
                continue;   /* an EPA title or column-name line */
            }
            header_done = 1;
        }
        extra = split2(line, fmt == CYCLE_CSV, &f0, &f1);
        if (parse_number(f0, "time_s", &w, &tk) != 0 ||
            parse_number(f1, fmt == CYCLE_CSV ? "speed_mps" : "speed_mph", &w, &vk) != 0) {
            goto out;
        }
        if (extra) {
            set_err(err, errlen, "%s:%zu: columns: more than 2 fields", name, w.line);
            goto out;
        }
        why = check_time(tk, n > 0 ? t[n - 1] : 0.0, n > 0);
        if (why != NULL) {
            set_err(err, errlen, "%s:%zu: time_s: %s (%g after %g)", name, w.line, why, tk,
                    t[n - 1]);
            goto out;
        }
        why = check_speed(vk);
        if (why != NULL) {
            set_err(err, errlen, "%s:%zu: %s: %s (%g)", name, w.line,
                    fmt == CYCLE_CSV ? "speed_mps" : "speed_mph", why, vk);
            goto out;
        }
        if (push(&t, &v, &n, &cap, tk, fmt == CYCLE_CSV ? vk : vk * MPH_TO_MPS) != 0) {
            set_err(err, errlen, "%s:%zu: out of memory", name, w.line);
            goto out;
        }
    }
    if (n == 0) {
        set_err(err, errlen, "%s:0: no samples (empty file)", name);
        goto out;
    }
    if (n < 2) {
        set_err(err, errlen, "%s:0: only 1 sample, need at least 2", name);
        goto out;
    }
    if (cycle_fit(c, t, v, n) != 0) {
        t = v = NULL;   /* owned (and freed) by cycle_fit */
        set_err(err, errlen, "%s:0: out of memory", name);
        goto out;
    }
    t = v = NULL;
    rc = 0;
out:
    free(buf);
    free(t);
    free(v);
    return rc;
}

int cycle_load(const char *path, cycle_t *c, char *err, size_t errlen)
{
    FILE *f;
    int rc;
    cycle_clear(c);
    if (strcmp(path, "-") == 0) {
        return cycle_read(stdin, "-", CYCLE_AUTO, c, err, errlen);
    }
    f = fopen(path, "r");
    if (f == NULL) {
        set_err(err, errlen, "%s:0: cannot open: %s", path, strerror(errno));
        return -1;
    }
    rc = cycle_read(f, path, CYCLE_AUTO, c, err, errlen);
    fclose(f);
    return rc;
}

/* --- evaluation -------------------------------------------------------------------------- */

double cycle_start_s(const cycle_t *c) { return c->t_s[0]; }
double cycle_end_s(const cycle_t *c) { return c->t_s[c->n - 1]; }

/* The interval k with t_s[k] <= t < t_s[k+1] (t inside the cycle). */
static size_t find_interval(const cycle_t *c, double t)
{
    size_t lo = 0, hi = c->n - 1;
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if (c->t_s[mid] <= t) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

/* Distance over the first fraction s in [0, 1] of interval k: the integral of the Hermite
 * basis, h * [v0 (s^4/2 - s^3 + s) + h m0 (s^4/4 - 2s^3/3 + s^2/2) + v1 (s^3 - s^4/2)
 *             + h m1 (s^4/4 - s^3/3)]. */
static double seg_distance(const cycle_t *c, size_t k, double s)
{
    double h = c->t_s[k + 1] - c->t_s[k];
    double s2 = s * s, s3 = s2 * s, s4 = s3 * s;
    return h * (c->v_mps[k] * (0.5 * s4 - s3 + s) +
                h * c->slope_mps2[k] * (0.25 * s4 - 2.0 * s3 / 3.0 + 0.5 * s2) +
                c->v_mps[k + 1] * (s3 - 0.5 * s4) +
                h * c->slope_mps2[k + 1] * (0.25 * s4 - s3 / 3.0));
}

void cycle_eval(const cycle_t *c, double t_s, double *v_mps, double *a_mps2)
{
    double v, a;
    if (t_s <= c->t_s[0]) {
        v = c->v_mps[0];
        a = 0.0;
    } else if (t_s >= c->t_s[c->n - 1]) {
        v = c->v_mps[c->n - 1];
        a = 0.0;
    } else {
        size_t k = find_interval(c, t_s);
        double h = c->t_s[k + 1] - c->t_s[k];
        double s = (t_s - c->t_s[k]) / h, s2 = s * s, s3 = s2 * s;
        double v0 = c->v_mps[k], v1 = c->v_mps[k + 1];
        double hm0 = h * c->slope_mps2[k], hm1 = h * c->slope_mps2[k + 1];
        v = (2.0 * s3 - 3.0 * s2 + 1.0) * v0 + (s3 - 2.0 * s2 + s) * hm0 +
            (3.0 * s2 - 2.0 * s3) * v1 + (s3 - s2) * hm1;
        a = ((6.0 * s2 - 6.0 * s) * (v0 - v1) + (3.0 * s2 - 4.0 * s + 1.0) * hm0 +
             (3.0 * s2 - 2.0 * s) * hm1) / h;
        if (v < 0.0) {
            v = 0.0;   /* PCHIP is >= 0 here; this only removes rounding below zero */
        }
    }
    if (v_mps != NULL) {
        *v_mps = v;
    }
    if (a_mps2 != NULL) {
        *a_mps2 = a;
    }
}

double cycle_distance_m(const cycle_t *c, double t_s)
{
    size_t k;
    if (t_s <= c->t_s[0]) {
        return c->v_mps[0] * (t_s - c->t_s[0]);   /* speed held before the start, as cycle_eval */
    }
    if (t_s >= c->t_s[c->n - 1]) {
        return c->dist_m[c->n - 1] + c->v_mps[c->n - 1] * (t_s - c->t_s[c->n - 1]);
    }
    k = find_interval(c, t_s);
    return c->dist_m[k] + seg_distance(c, k, (t_s - c->t_s[k]) / (c->t_s[k + 1] - c->t_s[k]));
}
