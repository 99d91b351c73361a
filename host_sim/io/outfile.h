/* An output file that appears only when complete: any tool's output, and the recording writer's
 * (recording.h). */
#ifndef OUTFILE_H
#define OUTFILE_H

#include <stddef.h>
#include <stdio.h>

/* Written to "<path>.tmp.<pid>", renamed to `path` by outfile_commit.
 * path "-" is stdout (commit flushes; abort writes "# ERROR: why" and flushes). */
typedef struct {
    FILE *f;
    char path[4096], tmp[4096 + 32];
    int is_stdout;
} outfile_t;

/* Errors ("FILE: why") go into `err`: 0, or -1 with `err` filled. */
int outfile_open(outfile_t *o, const char *path, const char *mode, char *err, size_t errlen);
int outfile_commit(outfile_t *o, char *err, size_t errlen);
void outfile_abort(outfile_t *o, const char *why);

#endif
