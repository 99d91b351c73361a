/* The estimates as arrays and as CSV (see estcsv.h). */
#include "estcsv.h"

const char *const sig_col[N_SIG] = {
#define X(name, col, unit) col,
    SIGNALS(X)
#undef X
};

const char *const sig_unit[N_SIG] = {
#define X(name, col, unit) unit,
    SIGNALS(X)
#undef X
};

void est_values(const est_t *e, double v[N_SIG])
{
#define X(name, col, unit) v[SIG_##name] = e->name;
    SIGNALS(X)
#undef X
}

void est_csv_header(FILE *f)
{
    size_t i;
    fputs("t_s", f);
    for (i = 0; i < N_SIG; i++) {
        fprintf(f, ",%s", sig_col[i]);
    }
    fputs(",flags\n", f);
}

void est_csv_row(FILE *f, double t_s, const est_t *e)
{
    double v[N_SIG];
    size_t i;
    est_values(e, v);
    fprintf(f, "%.9f", t_s);
    for (i = 0; i < N_SIG; i++) {
        fprintf(f, ",%.9g", v[i]);
    }
    fprintf(f, ",0x%08x\n", (unsigned)e->flags);
}
