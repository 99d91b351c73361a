/* estscore: issue 9's target metrics for one drive, from a plant recording (its truth columns)
 * and the estimates CSV that replay wrote from it (any --every: the recording is read in step
 * and only the samples that have an estimates row count). Prints one line per metric:
 *
 *     NAME  VALUE UNIT  (target TARGET)  PASS|FAIL|n/a  [at T s: a maximum's time]
 *
 * and a last line "estscore: N pass, N fail" (score.h has the metrics' definitions).
 * The exit status is 0 whatever the verdicts (it measures), 2 on bad input. */
#include <math.h>
#include <stdio.h>

#include "cli.h"
#include "estread.h"
#include "params.h"
#include "plant.h"
#include "recording.h"
#include "score.h"

#define ERR_MAX (REC_ERR_MAX + 256)

static const char usage_text[] =
    "usage: estscore [--params FILE] --rec REC --est EST.csv\n"
    "  --rec REC      a plant recording (plant --out), CSV or binary (- = stdin)\n"
    "  --est EST.csv  the estimates replay wrote from REC (any --every)\n"
    "  --params FILE  the params REC was recorded with (the sensing chain; default: defaults)\n"
    "Prints each of issue 9's target metrics with PASS/FAIL against its target.\n";

int main(int argc, char **argv)
{
    const char *params_path = NULL, *rec_path = NULL, *est_path = NULL;
    params_t p;
    params_src_t src;
    rec_reader_t *rec;
    estread_t est;
    char err[ERR_MAX];
    int truth[SC_N_ALL], ecol[SC_N_ALL], slip_col, flags_col, i, rc = 0;
    double ts_s;
    score_t sc;

    {
        const cli_opt_t opts[] = {
            { "--params", &params_path },
            { "--rec", &rec_path },
            { "--est", &est_path },
            { NULL, NULL }
        };
        int args = cli_args("estscore", usage_text, argc, argv, opts);
        if (args != 0) {
            return args == 1 ? 0 : args;
        }
    }
    if (rec_path == NULL || est_path == NULL) {
        fprintf(stderr, "estscore: --rec and --est are required\n%s", usage_text);
        return 2;
    }
    if (cli_load_params(params_path, &p, &src) != 0) {
        return 2;
    }
    score_init(&sc, p.vehicle_gravity_m_s2, plant_max_torque_nm(&p));
    rec = rec_open(rec_path, &p, err, sizeof err);
    if (rec == NULL) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    if (estread_open(&est, est_path, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        rec_close(rec);
        return 2;
    }
    for (i = 0; i < SC_N_ALL; i++) {
        truth[i] = rec_extra_find(rec, score_col[i]);
        ecol[i] = estread_col(&est, score_col[i]);
        if ((truth[i] < 0 || ecol[i] < 0) && i < SC_N_COL) {
            fprintf(stderr, "%s: no column %s: not a plant recording and its estimates\n",
                    truth[i] < 0 ? rec_path : est_path, score_col[i]);
            rc = 2;
        }
    }
    if (estread_col(&est, "t_s") != 0) {
        fprintf(stderr, "%s:1: t_s: the first column must be t_s\n", est_path);
        rc = 2;
    }
    slip_col = rec_extra_find(rec, "slip");
    flags_col = estread_col(&est, "flags");
    ts_s = 1.0 / rec_rate_hz(rec);

    while (rc == 0) {
        double t_rec, t_est, tv[SC_N_ALL], ev[SC_N_ALL];
        obs_sample_t s;
        int r = estread_next(&est, err, sizeof err);
        if (r <= 0) {
            rc = r < 0 ? 2 : 0;
            break;
        }
        t_est = est.val[0];
        /* the recording's sample of this row (rows may skip samples, never go back) */
        do {
            r = rec_read(rec, &t_rec, &s);
        } while (r == 1 && t_rec < t_est - 0.5 * ts_s);
        if (r <= 0 || t_rec > t_est + 0.5 * ts_s) {
            if (r < 0) {
                snprintf(err, sizeof err, "%s", rec_error(rec));
            } else {
                snprintf(err, sizeof err, "%s:%lu: t_s: %.9g has no sample in %s", est_path,
                         est.line, t_est, rec_path);
            }
            rc = 2;
            break;
        }
        for (i = 0; i < SC_N_ALL; i++) {
            int both = truth[i] >= 0 && ecol[i] >= 0;
            tv[i] = both ? rec_extra_value(rec, (size_t)truth[i]) : (double)NAN;
            ev[i] = both ? est.val[ecol[i]] : (double)NAN;
        }
        score_row(&sc, t_rec, tv, ev,
                  slip_col >= 0 ? rec_extra_value(rec, (size_t)slip_col) : (double)NAN,
                  flags_col >= 0 ? est.val[flags_col] : (double)NAN);
    }
    estread_close(&est);
    rec_close(rec);
    if (rc == 0 && sc.rows == 0) {
        snprintf(err, sizeof err, "%s: no rows", est_path);
        rc = 2;
    }
    if (rc == 0) {
        (void)score_print(stdout, &sc, "");
    } else {
        fprintf(stderr, "%s\n", err);
    }
    score_free(&sc);
    return rc;
}
