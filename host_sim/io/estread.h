/* Reading an estimates CSV (README "File formats") by column name, row by row, as the report
 * pairs it with a plant recording: later columns (e.g. the estimators' mass_kg, grade_rad,
 * Fbrake_N after `flags`) are found by name, and a file without them simply lacks them. Every
 * field must be a number (flags, 0x%08x, reads as one). Constant memory. */
#ifndef ESTREAD_H
#define ESTREAD_H

#include <stddef.h>
#include <stdio.h>

#define ESTREAD_MAX_COLS 64

typedef struct {
    FILE *f;
    char path[1024];
    unsigned long line;
    size_t ncols;
    char name[ESTREAD_MAX_COLS][48];
    double val[ESTREAD_MAX_COLS];   /* the row estread_next() returned last */
} estread_t;

/* Open and read the header. 0, or -1 with "FILE:LINE: field: why" in err (the file closed). */
int estread_open(estread_t *r, const char *path, char *err, size_t errlen);
/* The column's index, or -1 if the file has none of that name. */
int estread_col(const estread_t *r, const char *name);
/* The next row: 1, 0 at the end, -1 with "FILE:LINE: field: why" in err (a "# ERROR" line that
 * a failed producer left is an error too). */
int estread_next(estread_t *r, char *err, size_t errlen);
void estread_close(estread_t *r);

#endif
