/* The estimates CSV by column name (estread.h). */
#include "estread.h"
#include "errmsg.h"

#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#define LINE_CHARS 8192

/* The next line that carries data, without its end of line; 1, 0 at the end, -1 error. */
static int data_line(estread_t *r, char *buf, size_t n, char *err, size_t errlen)
{
    while (fgets(buf, (int)n, r->f) != NULL) {
        size_t len = strlen(buf);
        r->line++;
        if (len > 0 && buf[len - 1] != '\n' && !feof(r->f)) {
            return err_say(err, errlen, "%s:%lu: row: longer than %d characters", r->path, r->line,
                       LINE_CHARS - 2);
        }
        while (len > 0 && (buf[len - 1] == '\n' || buf[len - 1] == '\r')) {
            buf[--len] = '\0';
        }
        if (strncmp(buf, "# ERROR", 7) == 0) {
            return err_say(err, errlen, "%s:%lu: input: its producer failed (%s)", r->path, r->line, buf);
        }
        if (len > 0 && buf[0] != '#') {
            return 1;
        }
    }
    return ferror(r->f) ? err_say(err, errlen, "%s:%lu: file: read error", r->path, r->line) : 0;
}

int estread_open(estread_t *r, const char *path, char *err, size_t errlen)
{
    char buf[LINE_CHARS], *s, *comma;
    int rc;
    memset(r, 0, sizeof *r);
    snprintf(r->path, sizeof r->path, "%s", path);
    r->f = fopen(path, "r");
    if (r->f == NULL) {
        return err_say(err, errlen, "%s:0: file: cannot open", path);
    }
    rc = data_line(r, buf, sizeof buf, err, errlen);
    if (rc <= 0) {
        if (rc == 0) {
            err_say(err, errlen, "%s:%lu: header: no header line (empty input)", path, r->line);
        }
        estread_close(r);
        return -1;
    }
    for (s = buf;; s = comma + 1) {
        comma = strchr(s, ',');
        if (comma != NULL) {
            *comma = '\0';
        }
        if (r->ncols == ESTREAD_MAX_COLS || s[0] == '\0' || strlen(s) >= sizeof r->name[0]
            || estread_col(r, s) >= 0) {
            err_say(err, errlen, "%s:%lu: header: column %zu '%s': empty, too long, named twice or "
                "more than %d columns", path, r->line, r->ncols + 1, s, ESTREAD_MAX_COLS);
            estread_close(r);
            return -1;
        }
        strcpy(r->name[r->ncols++], s);
        if (comma == NULL) {
            break;
        }
    }
    if (estread_col(r, "t_s") != 0) {
        err_say(err, errlen, "%s:%lu: t_s: the first column must be t_s (an estimates CSV)", path, r->line);
        estread_close(r);
        return -1;
    }
    return 0;
}

int estread_col(const estread_t *r, const char *name)
{
    size_t i;
    for (i = 0; i < r->ncols; i++) {
        if (strcmp(r->name[i], name) == 0) {
            return (int)i;
        }
    }
    return -1;
}

int estread_next(estread_t *r, char *err, size_t errlen)
{
    char buf[LINE_CHARS], *s, *comma, *end;
    size_t n = 0;
    int rc = data_line(r, buf, sizeof buf, err, errlen);
    if (rc <= 0) {
        return rc;
    }
    for (s = buf;; s = comma + 1) {
        comma = strchr(s, ',');
        if (comma != NULL) {
            *comma = '\0';
        }
        if (n < r->ncols) {
            double v = strtod(s, &end);
            if (s[0] == '\0' || *end != '\0' || !isfinite(v)) {
                return err_say(err, errlen, "%s:%lu: %s: '%s' is not a finite number", r->path, r->line,
                           r->name[n], s);
            }
            r->val[n] = v;
        }
        n++;
        if (comma == NULL) {
            break;
        }
    }
    if (n != r->ncols) {
        return err_say(err, errlen, "%s:%lu: row: %zu fields, the header has %zu", r->path, r->line, n,
                   r->ncols);
    }
    return 1;
}

void estread_close(estread_t *r)
{
    if (r->f != NULL) {
        fclose(r->f);
        r->f = NULL;
    }
}
