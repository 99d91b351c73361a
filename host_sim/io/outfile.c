/* The output file that appears only when complete (outfile.h). */
#include "outfile.h"
#include "errmsg.h"

#include <errno.h>
#include <string.h>
#include <unistd.h>

int outfile_open(outfile_t *o, const char *path, const char *mode, char *err, size_t errlen)
{
    memset(o, 0, sizeof *o);
    if (strcmp(path, "-") == 0) {
        o->f = stdout;
        o->is_stdout = 1;
        snprintf(o->path, sizeof o->path, "<stdout>");
        return 0;
    }
    if (strlen(path) >= sizeof o->path) {
        err_say(err, errlen, "%s: path too long", path);
        return -1;
    }
    snprintf(o->path, sizeof o->path, "%s", path);
    snprintf(o->tmp, sizeof o->tmp, "%s.tmp.%ld", path, (long)getpid());
    o->f = fopen(o->tmp, mode);
    if (o->f == NULL) {
        err_say(err, errlen, "%s: cannot create: %s", o->tmp, strerror(errno));
        return -1;
    }
    return 0;
}

int outfile_commit(outfile_t *o, char *err, size_t errlen)
{
    int bad;
    if (o->is_stdout) {
        if (fflush(stdout) != 0 || ferror(stdout)) {
            err_say(err, errlen, "%s: write error: %s", o->path, strerror(errno));
            return -1;
        }
        return 0;
    }
    bad = ferror(o->f);
    if (fclose(o->f) != 0 || bad) {
        err_say(err, errlen, "%s: write error: %s", o->tmp, strerror(errno));
        (void)remove(o->tmp);
        return -1;
    }
    if (rename(o->tmp, o->path) != 0) {
        err_say(err, errlen, "%s: cannot rename from %s: %s", o->path, o->tmp, strerror(errno));
        (void)remove(o->tmp);
        return -1;
    }
    return 0;
}

void outfile_abort(outfile_t *o, const char *why)
{
    if (o->is_stdout) {
        fprintf(stdout, "\n# ERROR: %s\n", why);
        (void)fflush(stdout);
        return;
    }
    (void)fclose(o->f);
    (void)remove(o->tmp);
}
