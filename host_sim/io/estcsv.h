/* The observer's estimates (estimates.h) as the host tools index, name and write them, all in
 * SIGNALS order: SIG_<name> indexes a signal, sig_col[] and sig_unit[] name it, est_values()
 * gives an est_t as an array. The estimates CSV writer is here once so that replay, target csv
 * and decode write the same bytes for the same estimates (board/qemu_mps2_an386/run.sh and
 * tests/sh/target_tools.sh compare their files byte for byte). */
#ifndef ESTCSV_H
#define ESTCSV_H

#include <stdio.h>
#include "estimates.h"

enum {
#define X(name, col, unit) SIG_##name,
    SIGNALS(X)
#undef X
    N_SIG
};

extern const char *const sig_col[N_SIG];    /* CSV column: "id_A", ... */
extern const char *const sig_unit[N_SIG];   /* "A", ... */

void est_values(const est_t *e, double v[N_SIG]);

/* The estimates CSV (README "File formats"): header "t_s,<SIGNALS columns>,flags", rows t_s as
 * %.9f, each signal %.9g, flags 0x%08x. */
void est_csv_header(FILE *f);
void est_csv_row(FILE *f, double t_s, const est_t *e);

#endif
