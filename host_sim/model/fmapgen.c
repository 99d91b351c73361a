/* The flux map's reader and compiler (see fmapgen.h). */
#include "fmapgen.h"
#include "errmsg.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_ROWS (OBS_FMAP_MAX * OBS_FMAP_MAX)
#define LINE_CHARS 256
/* psid(0, 0) against motor.flux_wb: the magnet's part the flux estimate scales is flux_wb */
#define FLUX_AGREE 0.05

static const char *const col_name[4] = { "id_A", "iq_A", "psid_Wb", "psiq_Wb" };

/* The rows as read, and where each axis value first appeared. */
typedef struct {
    const char *file;
    double v[MAX_ROWS][4];
    unsigned line[MAX_ROWS];
    unsigned n;
    double ax[2][OBS_FMAP_MAX];   /* distinct values in the file's order */
    unsigned ax_line[2][OBS_FMAP_MAX];
    unsigned n_ax[2];
    unsigned last_line;
} rows_t;

/* One data line's four numbers. */
static int parse_row(char *s, rows_t *r, unsigned lineno, char *err, size_t errlen)
{
    unsigned k;
    char *field = s;
    if (r->n == MAX_ROWS) {
        return err_say(err, errlen, "%s:%u: more than %u rows (a grid of %u x %u points at most)",
                       r->file, lineno, MAX_ROWS, OBS_FMAP_MAX, OBS_FMAP_MAX);
    }
    for (k = 0; k < 4u; k++) {
        char *comma = strchr(field, ','), *end, *f;
        double x;
        if ((comma == NULL) != (k == 3u)) {   /* the next field missing, or one too many */
            return err_say(err, errlen, "%s:%u: %s: want 4 fields (%s)", r->file, lineno,
                           col_name[comma == NULL ? k + 1u : 3u], FMAP_HEADER);
        }
        if (comma != NULL) {
            *comma = '\0';
        }
        f = params_trim(field);
        errno = 0;
        x = strtod(f, &end);
        if (f[0] == '\0' || *end != '\0' || errno == ERANGE) {
            return err_say(err, errlen, "%s:%u: %s: \"%s\" is not a number", r->file, lineno,
                           col_name[k], f);
        }
        if (!isfinite(x)) {
            return err_say(err, errlen, "%s:%u: %s: \"%s\": NaN or inf is not a value", r->file,
                           lineno, col_name[k], f);
        }
        r->v[r->n][k] = x;
        field = comma + 1;
    }
    r->line[r->n++] = lineno;
    return 0;
}

/* A row's value of axis a among the distinct ones: a new one must go on in the direction of
 * the first two. */
static int note_axis(rows_t *r, unsigned a, char *err, size_t errlen)
{
    const double x = r->v[r->n - 1u][a];
    const unsigned lineno = r->line[r->n - 1u];
    unsigned k, n = r->n_ax[a];
    for (k = 0; k < n; k++) {
        if (r->ax[a][k] == x) {
            return 0;
        }
    }
    if (n == OBS_FMAP_MAX) {
        return err_say(err, errlen, "%s:%u: %s: %g A is one value more than the %u an axis "
                       "may have", r->file, lineno, col_name[a], x, OBS_FMAP_MAX);
    }
    if (n >= 2u && ((x > r->ax[a][n - 1u]) != (r->ax[a][1] > r->ax[a][0]))) {
        return err_say(err, errlen, "%s:%u: %s: %g A after %g A and %g A: the axis is not "
                       "monotone", r->file, lineno, col_name[a], x, r->ax[a][n - 2u],
                       r->ax[a][n - 1u]);
    }
    r->ax[a][n] = x;
    r->ax_line[a][n] = lineno;
    r->n_ax[a] = n + 1u;
    return 0;
}

static int read_rows(const char *path, rows_t *r, char *err, size_t errlen)
{
    char buf[LINE_CHARS];
    unsigned lineno = 0;
    int rc = 0;
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        return err_say(err, errlen, "%s:0: cannot open: %s", path, strerror(errno));
    }
    while (rc == 0 && fgets(buf, sizeof buf, f) != NULL) {
        char *s;
        lineno++;
        if (strchr(buf, '\n') == NULL && !feof(f)) {
            rc = err_say(err, errlen, "%s:%u: line longer than %d characters", path, lineno,
                         LINE_CHARS - 2);
            break;
        }
        s = params_trim(buf);
        if (lineno == 1u) {
            if (strcmp(s, FMAP_HEADER) != 0) {
                rc = err_say(err, errlen, "%s:1: header: \"%s\", want %s", path, s, FMAP_HEADER);
            }
        } else if (s[0] != '\0') {
            rc = parse_row(s, r, lineno, err, errlen);
            if (rc == 0) {
                rc = note_axis(r, 0u, err, errlen);
            }
            if (rc == 0) {
                rc = note_axis(r, 1u, err, errlen);
            }
        }
    }
    (void)fclose(f);
    r->last_line = lineno;
    if (rc == 0 && lineno == 0u) {
        rc = err_say(err, errlen, "%s:1: header: empty file, want %s", path, FMAP_HEADER);
    }
    return rc;
}

/* Axis a, ascending, into out; at least two values, spanning 0. */
static int take_axis(const rows_t *r, unsigned a, double *out, unsigned *n_out, char *err,
                     size_t errlen)
{
    const unsigned n = r->n_ax[a];
    const int desc = n >= 2u && r->ax[a][1] < r->ax[a][0];
    unsigned k;
    if (n < 2u) {
        return err_say(err, errlen, "%s:%u: %s: %s: a grid needs two values per axis", r->file,
                       r->last_line, col_name[a], n == 0u ? "no rows" : "one value only");
    }
    for (k = 0; k < n; k++) {
        out[k] = r->ax[a][desc ? n - 1u - k : k];
    }
    if (!(out[0] <= 0.0 && out[n - 1u] >= 0.0)) {
        return err_say(err, errlen, "%s:%u: %s: the axis spans %g .. %g A: it must include 0 "
                       "(psid(0, 0) is the magnet's flux)", r->file, r->ax_line[a][0],
                       col_name[a], out[0], out[n - 1u]);
    }
    *n_out = n;
    return 0;
}

static unsigned index_of(const double *ax, unsigned n, double x)
{
    unsigned k = 0;
    while (k + 1u < n && ax[k] != x) {
        k++;
    }
    return k;
}

/* Every row into its grid point, once; every point filled. */
static int place_rows(const rows_t *r, fmap_t *m, unsigned line_of[][OBS_FMAP_MAX], char *err,
                      size_t errlen)
{
    unsigned k, i, j;
    memset(line_of, 0, sizeof(unsigned) * OBS_FMAP_MAX * OBS_FMAP_MAX);
    for (k = 0; k < r->n; k++) {
        i = index_of(m->id, m->n_id, r->v[k][0]);
        j = index_of(m->iq, m->n_iq, r->v[k][1]);
        if (line_of[i][j] != 0u) {
            return err_say(err, errlen, "%s:%u: id_A,iq_A: (%g A, %g A) again (first on line %u)",
                           r->file, r->line[k], m->id[i], m->iq[j], line_of[i][j]);
        }
        line_of[i][j] = r->line[k];
        m->psi[0][i][j] = r->v[k][2];
        m->psi[1][i][j] = r->v[k][3];
    }
    for (i = 0; i < m->n_id; i++) {
        for (j = 0; j < m->n_iq; j++) {
            if (line_of[i][j] == 0u) {
                return err_say(err, errlen, "%s:%u: id_A,iq_A: no row for (%g A, %g A): the "
                               "%u x %u grid is incomplete", r->file, r->last_line, m->id[i],
                               m->iq[j], m->n_id, m->n_iq);
            }
        }
    }
    return 0;
}

/* psid rising with id along every column, psiq with iq along every row. */
static int check_monotone(const rows_t *r, const fmap_t *m, unsigned line_of[][OBS_FMAP_MAX],
                          char *err, size_t errlen)
{
    unsigned i, j;
    for (j = 0; j < m->n_iq; j++) {
        for (i = 1; i < m->n_id; i++) {
            if (!(m->psi[0][i][j] > m->psi[0][i - 1u][j])) {
                return err_say(err, errlen, "%s:%u: psid_Wb: %g at id = %g A is not above %g at "
                               "id = %g A (iq = %g A): psid must rise with id", r->file,
                               line_of[i][j], m->psi[0][i][j], m->id[i], m->psi[0][i - 1u][j],
                               m->id[i - 1u], m->iq[j]);
            }
        }
    }
    for (i = 0; i < m->n_id; i++) {
        for (j = 1; j < m->n_iq; j++) {
            if (!(m->psi[1][i][j] > m->psi[1][i][j - 1u])) {
                return err_say(err, errlen, "%s:%u: psiq_Wb: %g at iq = %g A is not above %g at "
                               "iq = %g A (id = %g A): psiq must rise with iq", r->file,
                               line_of[i][j], m->psi[1][i][j], m->iq[j], m->psi[1][i][j - 1u],
                               m->iq[j - 1u], m->id[i]);
            }
        }
    }
    return 0;
}

int fmap_read(const char *path, fmap_t *m, char *err, size_t errlen)
{
    static rows_t r;   /* 20 KB: not on the stack */
    unsigned line_of[OBS_FMAP_MAX][OBS_FMAP_MAX];
    memset(&r, 0, sizeof r);
    memset(m, 0, sizeof *m);
    r.file = path;
    if (read_rows(path, &r, err, errlen) != 0 ||
        take_axis(&r, 0u, m->id, &m->n_id, err, errlen) != 0 ||
        take_axis(&r, 1u, m->iq, &m->n_iq, err, errlen) != 0 ||
        place_rows(&r, m, line_of, err, errlen) != 0) {
        return -1;
    }
    return check_monotone(&r, m, line_of, err, errlen);
}

/* The cell of an ascending axis that holds x and x's place in it, 0 .. 1 (the edge beyond). */
static unsigned cell_of(const double *ax, unsigned n, double x, double *f)
{
    unsigned k = 0;
    while (k + 2u < n && x >= ax[k + 1u]) {
        k++;
    }
    *f = fmin(fmax((x - ax[k]) / (ax[k + 1u] - ax[k]), 0.0), 1.0);
    return k;
}

double fmap_psi(const fmap_t *m, unsigned which, double id, double iq)
{
    double fi, fj;
    const unsigned i = cell_of(m->id, m->n_id, id, &fi), j = cell_of(m->iq, m->n_iq, iq, &fj);
    const double (*t)[OBS_FMAP_MAX] = m->psi[which];
    return (1.0 - fi) * ((1.0 - fj) * t[i][j] + fj * t[i][j + 1u]) +
           fi * ((1.0 - fj) * t[i + 1u][j] + fj * t[i + 1u][j + 1u]);
}

/* Delta-psiq / iq at grid point (i, j), iq != 0. */
static double dpsiq_per_a(const fmap_t *m, const params_t *p, unsigned i, unsigned j)
{
    return (m->psi[1][i][j] - p->motor_lq_h * m->iq[j]) / m->iq[j];
}

double fmap_phi(const fmap_t *m, const params_t *p, unsigned i, unsigned j)
{
    const double dpsid = m->psi[0][i][j] - p->motor_flux_wb - p->motor_ld_h * m->id[i];
    double g;
    if (m->iq[j] != 0.0) {
        g = dpsiq_per_a(m, p, i, j);
    } else if (j == 0u) {
        g = dpsiq_per_a(m, p, i, 1u);
    } else if (j + 1u == m->n_iq) {
        g = dpsiq_per_a(m, p, i, j - 1u);
    } else {   /* between the neighbours, at iq = 0 */
        const double a = dpsiq_per_a(m, p, i, j - 1u), b = dpsiq_per_a(m, p, i, j + 1u);
        g = a + (b - a) * (0.0 - m->iq[j - 1u]) / (m->iq[j + 1u] - m->iq[j - 1u]);
    }
    return dpsid - m->id[i] * g;
}

double fmap_phi_max(const fmap_t *m, const params_t *p)
{
    double mx = 0.0;
    unsigned i, j;
    for (i = 0; i < m->n_id; i++) {
        for (j = 0; j < m->n_iq; j++) {
            mx = fmax(mx, fabs(fmap_phi(m, p, i, j)));
        }
    }
    return mx;
}

/* An axis in Q15 of the current's full scale, still strictly ascending. */
static int axis_q15(const double *ax, unsigned n, const char *col, double fs_i, int16_t *out,
                    char *err, size_t errlen)
{
    unsigned k;
    for (k = 0; k < n; k++) {
        double q = floor(ax[k] / fs_i * 32768.0 + 0.5);
        if (fabs(ax[k]) > fs_i) {
            return err_say(err, errlen, "flux_map: %s = %g A is beyond sensing.current_full_scale_a "
                           "= %g A", col, ax[k], fs_i);
        }
        out[k] = (int16_t)fmin(q, 32767.0);
        if (k > 0u && out[k] <= out[k - 1u]) {
            return err_say(err, errlen, "flux_map: %s = %g A and %g A are one point in Q15 of the "
                           "current's full scale", col, ax[k - 1u], ax[k]);
        }
    }
    return 0;
}

int fmap_compile(const fmap_t *m, const params_t *p, double fs_i, double k_wb, obs_fmap_t *out,
                 char *err, size_t errlen)
{
    const double lam0 = fmap_psi(m, 0u, 0.0, 0.0);
    const double k_max = k_wb * fmap_phi_max(m, p);
    unsigned i, j, sh = 0;
    memset(out, 0, sizeof *out);
    if (fabs(lam0 - p->motor_flux_wb) > FLUX_AGREE * p->motor_flux_wb) {
        return err_say(err, errlen, "flux_map: psid(0, 0) = %g Wb is more than %g %% from "
                       "motor.flux_wb = %g Wb", lam0, FLUX_AGREE * 100.0, p->motor_flux_wb);
    }
    if (axis_q15(m->id, m->n_id, "id_A", fs_i, out->id_ax, err, errlen) != 0 ||
        axis_q15(m->iq, m->n_iq, "iq_A", fs_i, out->iq_ax, err, errlen) != 0) {
        return -1;
    }
    while (sh < 16u && ldexp(k_max, -(int)sh) > 32767.0) {
        sh++;
    }
    out->n_id = m->n_id;
    out->n_iq = m->n_iq;
    out->sh = sh;
    for (i = 0; i < m->n_id; i++) {
        for (j = 0; j < m->n_iq; j++) {
            out->phi[i][j] = (int16_t)llround(ldexp(k_wb * fmap_phi(m, p, i, j), -(int)sh));
        }
    }
    return 0;
}
