/* The grade profile reader (grade.h). */
#include "grade.h"
#include "errmsg.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define LINE_MAX_CHARS 1024
#define GRADE_MAX_PCT 100.0

static char *trim(char *s)
{
    char *e;
    while (*s == ' ' || *s == '\t') {
        s++;
    }
    e = s + strlen(s);
    while (e > s && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\r' || e[-1] == '\n')) {
        *--e = '\0';
    }
    return s;
}

/* One field as a finite number, or an error naming the column. */
static int number(const char *path, unsigned long line, const char *col, char *field, double *v,
                  char *err, size_t errlen)
{
    char *end, *f = trim(field);
    *v = strtod(f, &end);
    if (f[0] == '\0' || *end != '\0') {
        return err_say(err, errlen, "%s:%lu: %s: '%s' is not a number", path, line, col, f);
    }
    if (!isfinite(*v)) {
        return err_say(err, errlen, "%s:%lu: %s: '%s' is not a finite number", path, line, col, f);
    }
    return 0;
}

static int parse(FILE *f, const char *path, grade_t *g, char *err, size_t errlen)
{
    char buf[LINE_MAX_CHARS];
    unsigned long line = 0;
    size_t cap = 0;
    int have_header = 0;
    while (fgets(buf, sizeof buf, f) != NULL) {
        char *s, *comma;
        double x, pct;
        line++;
        if (strchr(buf, '\n') == NULL && !feof(f)) {
            return err_say(err, errlen, "%s:%lu: row: longer than %d characters", path, line,
                       LINE_MAX_CHARS - 2);
        }
        s = trim(buf);
        if (s[0] == '\0' || s[0] == '#') {
            continue;
        }
        if (!have_header) {
            if (strcmp(s, "distance_m,grade_pct") != 0) {
                return err_say(err, errlen, "%s:%lu: header: '%s', want 'distance_m,grade_pct'", path,
                           line, s);
            }
            have_header = 1;
            continue;
        }
        comma = strchr(s, ',');
        if (comma == NULL || strchr(comma + 1, ',') != NULL) {
            return err_say(err, errlen, "%s:%lu: row: want 2 fields (distance_m,grade_pct)", path, line);
        }
        *comma = '\0';
        if (number(path, line, "distance_m", s, &x, err, errlen) != 0
            || number(path, line, "grade_pct", comma + 1, &pct, err, errlen) != 0) {
            return -1;
        }
        if (g->n > 0 && !(x > g->x_m[g->n - 1])) {
            return err_say(err, errlen, "%s:%lu: distance_m: %.9g is not after the previous row's %.9g",
                       path, line, x, g->x_m[g->n - 1]);
        }
        if (fabs(pct) > GRADE_MAX_PCT) {
            return err_say(err, errlen, "%s:%lu: grade_pct: %.9g is outside -%g..%g", path, line, pct,
                       GRADE_MAX_PCT, GRADE_MAX_PCT);
        }
        if (g->n == cap) {
            size_t nc = cap ? 2 * cap : 64;
            double *nx = realloc(g->x_m, nc * sizeof *nx), *np;
            if (nx == NULL) {
                return err_say(err, errlen, "%s:%lu: row: out of memory", path, line);
            }
            g->x_m = nx;
            np = realloc(g->pct, nc * sizeof *np);
            if (np == NULL) {
                return err_say(err, errlen, "%s:%lu: row: out of memory", path, line);
            }
            g->pct = np;
            cap = nc;
        }
        g->x_m[g->n] = x;
        g->pct[g->n] = pct;
        g->n++;
    }
    if (ferror(f)) {
        return err_say(err, errlen, "%s:%lu: file: read error", path, line);
    }
    if (g->n == 0) {
        return err_say(err, errlen, "%s:0: file: no rows (want a distance_m,grade_pct header and rows)",
                   path);
    }
    return 0;
}

int grade_load(const char *path, grade_t *g, char *err, size_t errlen)
{
    FILE *f = fopen(path, "r");
    int rc;
    memset(g, 0, sizeof *g);
    if (f == NULL) {
        return err_say(err, errlen, "%s:0: file: cannot open: %s", path, strerror(errno));
    }
    rc = parse(f, path, g, err, errlen);
    fclose(f);
    if (rc != 0) {
        grade_free(g);
    }
    return rc;
}

void grade_free(grade_t *g)
{
    free(g->x_m);
    free(g->pct);
    memset(g, 0, sizeof *g);
}
