/* faults: how fast the diagnosis (firmware/diag.h) sees each injected fault, and how often it
 * cries wolf on healthy drive cycles. Prints two tables (docs/faults.md shows them):
 *
 *   1. per fault kind: injections at times spread over every cycle where the fault can show
 *      (e.g. an open phase needs current), the latency from the moment the fault first shows
 *      in the inputs to its status bit, against the target max(one electrical period, 10 ms);
 *   2. per cycle: false alarms (latched bits, counted and cleared) over the whole cycle,
 *      sampled with two and with three currents.
 *
 *   faults [--params FILE] --cycles DIR [--only NAME] [--noise-a A] [--seconds S]
 *          [--per-cycle N] [--kind KIND] [--no-latency] [--no-false-alarms]
 *
 * DIR: every *_mps.csv in it (../shared/cycles). Exit 0 when every injection was detected
 * within its target and there was no false alarm, 1 otherwise, 2 on bad options or input. */
#include "cli.h"
#include "cycle.h"
#include "calibgen.h"
#include "diag.h"
#include "faultinj.h"
#include "faultrun.h"
#include "params.h"
#include "scenario.h"

#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define ERR_MAX 1024
#define MAX_CYCLES 64
#define TARGET_MIN_S 0.010
#define OC_LIMIT_FRAC 0.9   /* diag's overcurrent limit, of the current full scale */

static const double two_pi = 6.283185307179586;

typedef struct {
    const char *params_path, *cycles_dir, *only, *kind;
    double noise_a, seconds;
    int per_cycle, no_latency, no_false;
} cfg_t;

static const char *const bit_names[32] = {
    [19] = "isum", [20] = "open-a", [21] = "open-b", [22] = "open-c", [23] = "offset",
    [24] = "clip", [25] = "overcurrent", [26] = "angle-jump", [27] = "angle-stuck",
    [28] = "index",
};

static int bit_index(uint32_t bit)
{
    int b = 0;
    while (b < 31 && (bit >> b) != 1u) {
        b++;
    }
    return b;
}

/* "name:count ..." of the bits with a count (minus the justified ones if given), or "-". */
static void bits_text(const uint32_t latches[32], const uint32_t *justified, char *buf, size_t len)
{
    size_t used = 0;
    int b;
    buf[0] = '\0';
    for (b = 0; b < 32; b++) {
        uint32_t n = latches[b] - (justified != NULL ? justified[b] : 0u);
        if (n != 0u && used < len) {
            used += (size_t)snprintf(buf + used, len - used, "%s%s:%u", used ? " " : "",
                                     bit_names[b] ? bit_names[b] : "?", (unsigned)n);
        }
    }
    if (buf[0] == '\0') {
        snprintf(buf, len, "0");
    }
}

static int usage(FILE *f, int rc)
{
    fprintf(f, "usage: faults [--params FILE] --cycles DIR [--only NAME] [--noise-a A] [--seconds S]\n"
               "              [--per-cycle N] [--kind KIND] [--no-latency] [--no-false-alarms]\n"
               "Fault-detection latency per injected fault and false alarms per drive cycle.\n"
               "KIND: %s\n", fi_help());
    return rc;
}

static int number(const char *opt, const char *a, double lo, double *out)
{
    char *end;
    double x = strtod(a, &end);
    if (end == a || *end != '\0' || !isfinite(x) || x < lo) {
        fprintf(stderr, "faults: %s: '%s' is not a number >= %g\n", opt, a, lo);
        return -1;
    }
    *out = x;
    return 0;
}

static int parse_args(int argc, char **argv, cfg_t *c)
{
    int i;
    double x;
    memset(c, 0, sizeof *c);
    c->per_cycle = 4;
    for (i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            return 1;
        } else if (strcmp(a, "--no-latency") == 0) {
            c->no_latency = 1;
            continue;
        } else if (strcmp(a, "--no-false-alarms") == 0) {
            c->no_false = 1;
            continue;
        }
        if (v == NULL) {
            fprintf(stderr, "faults: %s needs a value (or is unknown; see --help)\n", a);
            return -1;
        }
        i++;
        if (strcmp(a, "--params") == 0) {
            c->params_path = v;
        } else if (strcmp(a, "--cycles") == 0) {
            c->cycles_dir = v;
        } else if (strcmp(a, "--only") == 0) {
            c->only = v;
        } else if (strcmp(a, "--kind") == 0) {
            c->kind = v;
        } else if (strcmp(a, "--noise-a") == 0) {
            if (number(a, v, 0.0, &c->noise_a) != 0) { return -1; }
        } else if (strcmp(a, "--seconds") == 0) {
            if (number(a, v, 0.0, &c->seconds) != 0) { return -1; }
        } else if (strcmp(a, "--per-cycle") == 0) {
            if (number(a, v, 1.0, &x) != 0 || x != floor(x) || x > 1000.0) {
                fprintf(stderr, "faults: --per-cycle: want a whole number 1 .. 1000\n");
                return -1;
            }
            c->per_cycle = (int)x;
        } else {
            fprintf(stderr, "faults: unknown option '%s' (see --help)\n", a);
            return -1;
        }
    }
    if (c->cycles_dir == NULL) {
        fprintf(stderr, "faults: --cycles DIR is required\n");
        return -1;
    }
    return 0;
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* The *_mps.csv names in dir, sorted; returns the count or -1. */
static int list_cycles(const char *dir, const char *only, char *names[MAX_CYCLES])
{
    DIR *d = opendir(dir);
    struct dirent *e;
    int n = 0;
    if (d == NULL) {
        fprintf(stderr, "%s:0: cycles: cannot open directory\n", dir);
        return -1;
    }
    while ((e = readdir(d)) != NULL && n < MAX_CYCLES) {
        size_t len = strlen(e->d_name);
        if (len > 8 && strcmp(e->d_name + len - 8, "_mps.csv") == 0 &&
            (only == NULL || strstr(e->d_name, only) != NULL)) {
            names[n++] = strdup(e->d_name);
        }
    }
    closedir(d);
    qsort(names, (size_t)n, sizeof names[0], cmp_str);
    if (n == 0) {
        fprintf(stderr, "%s:0: cycles: no *_mps.csv%s%s\n", dir, only ? " matching " : "",
                only ? only : "");
    }
    return n;
}

/* --- where a fault can show --------------------------------------------------------------- */

typedef struct {
    const params_t *p;
    scen_model_t m;
    const cycle_t *cyc;
} model_t;

static void truth_at(const model_t *md, double t, double *v, double *i_a)
{
    double a, id, iq;
    cycle_eval(md->cyc, t, v, &a);
    scen_dq_for_torque(md->p, 0, scen_force_n(&md->m, *v, a) * md->m.tm_per_fx_m, &id, &iq);
    *i_a = sqrt(id * id + iq * iq);
}

/* Can the fault show at t? The speed (m/s) and current (A) it needs over [t, t + hold]
 * (an open phase or a stuck angle shows only with current flowing, an offset only with the
 * rotor turning, an index loss only when the index comes round), and no current demand of
 * the cycle itself near the overcurrent limit in the second before or after (that would be
 * a true overcurrent, not the injected one). */
static int eligible(const model_t *md, fi_kind_t k, double t)
{
    const double i_cap = 0.8 * OC_LIMIT_FRAC * md->p->sensing_current_full_scale_a;
    double v_min = 0.0, i_min = 0.0, hold = 0.2, dt;
    switch (k) {
    case FI_OPEN_A: case FI_OPEN_B: case FI_OPEN_C: v_min = 2.0; i_min = 100.0; break;
    case FI_SENSOR_SUM: i_min = 100.0; break;
    case FI_OFFSET_A: case FI_OFFSET_B: case FI_OFFSET_C: v_min = 2.0; break;
    case FI_ANGLE_STUCK: v_min = 1.0; i_min = 100.0; break;
    case FI_INDEX_LOSS: v_min = 1.0; hold = 1.0; break;
    default: break;
    }
    for (dt = 0.0; dt <= hold + 1e-9; dt += hold / 4.0) {
        double v, i;
        truth_at(md, t + dt, &v, &i);
        if (v < v_min || i < i_min) {
            return 0;
        }
    }
    for (dt = -1.0; dt <= 1.0 + 1e-9; dt += 0.05) {
        double v, i;
        truth_at(md, t + dt, &v, &i);
        if (i > i_cap) {
            return 0;
        }
    }
    return 1;
}

/* --- the two tables ----------------------------------------------------------------------- */

typedef struct {
    int runs, detected, in_time, early;
    double sum_ms, max_ms, worst_ratio;
    uint32_t other[32];
} kind_stats_t;

static int latency_table(const cfg_t *cfg, const params_t *p, const obs_calib_t *c,
                         cycle_t *cycles, char **names, int nc)
{
    fi_kind_t k;
    int bad = 0;
    printf("Detection latency: from the first sample showing the fault to its status bit;\n"
           "target max(one electrical period, %.0f ms); noise %.3g A RMS; %d injection(s) per cycle\n\n",
           TARGET_MIN_S * 1e3, cfg->noise_a, cfg->per_cycle);
    printf("| fault | injections | detected in target | latency mean ms | latency max ms | "
           "worst latency/target | other bits latched |\n|---|---|---|---|---|---|---|\n");
    for (k = (fi_kind_t)(FI_NONE + 1); k < FI_N; k++) {
        kind_stats_t ks;
        char other[256];
        int ci;
        if (cfg->kind != NULL && strcmp(cfg->kind, fi_name(k)) != 0) {
            continue;
        }
        memset(&ks, 0, sizeof ks);
        for (ci = 0; ci < nc; ci++) {
            model_t md;
            double t, t0 = cycle_start_s(&cycles[ci]) + 2.0, t1 = cycle_end_s(&cycles[ci]) - 3.0;
            int n_el = 0, j;
            md.p = p;
            md.cyc = &cycles[ci];
            scen_model(p, &md.m);
            for (t = t0; t <= t1; t += 1.0) {
                n_el += eligible(&md, k, t);
            }
            for (j = 0; j < cfg->per_cycle && n_el > 0; j++) {
                /* the (j + 1/2)/N quantile of the eligible whole seconds, plus a fraction so
                 * injections do not all fall at the same electrical angle */
                int want = (int)((j + 0.5) * n_el / cfg->per_cycle), seen = 0;
                char err[ERR_MAX];
                scen_opts_t o;
                fr_result_t r;
                uint32_t bit = fr_expected_bit((int)k);
                double t_inj = t0;
                for (t = t0; t <= t1; t += 1.0) {
                    if (eligible(&md, k, t) && seen++ == want) {
                        t_inj = t + 0.37 * (j + 1) - floor(0.37 * (j + 1));
                        break;
                    }
                }
                memset(&o, 0, sizeof o);
                o.noise_a = cfg->noise_a;
                o.seed = 1000u + (uint64_t)j;
                fi_none(&o.fault);
                o.fault.kind = k;
                o.fault.t_s = t_inj;
                {
                    fi_t def;
                    char spec[64];
                    snprintf(spec, sizeof spec, "%s@0", fi_name(k));
                    if (fi_parse(spec, &def, err, sizeof err) == 0) {
                        o.fault.value = def.value;
                    }
                }
                if (fr_run(p, c, &cycles[ci], &o, fi_needs_three_phase(k), t_inj - 1.0,
                           t_inj + (k == FI_INDEX_LOSS ? 2.5 : 1.0), &r, err, sizeof err) != 0) {
                    fprintf(stderr, "faults: %s: %s\n", names[ci], err);
                    return -1;
                }
                ks.runs++;
                {
                    int b;
                    for (b = 0; b < 32; b++) {
                        if (r.first_s[b] >= 0.0 && r.first_s[b] < r.t_visible_s) {
                            ks.early++;   /* a latch before the fault: a false alarm */
                        }
                        if ((1u << b) != bit && r.latches[b] != 0u) {
                            ks.other[b]++;
                        }
                    }
                }
                if (r.t_visible_s >= 0.0 && r.first_s[bit_index(bit)] >= r.t_visible_s) {
                    double lat = r.first_s[bit_index(bit)] - r.t_visible_s;
                    double we = fabs(r.wm_visible_radps) * p->motor_poles / 2.0;
                    double target = we > 0.0 ? fmax(two_pi / we, TARGET_MIN_S) : HUGE_VAL;
                    int in_time = lat <= target + 0.5 / p->sensing_pwm_hz;
                    ks.detected++;
                    ks.in_time += in_time;
                    if (!in_time) {
                        fprintf(stderr, "faults: %s at %s t = %.3f s: latency %.2f ms > %.2f ms\n",
                                fi_name(k), names[ci], t_inj, lat * 1e3, target * 1e3);
                    }
                    ks.sum_ms += lat * 1e3;
                    ks.max_ms = fmax(ks.max_ms, lat * 1e3);
                    ks.worst_ratio = fmax(ks.worst_ratio, lat / target);
                } else {
                    fprintf(stderr, "faults: %s at %s t = %.3f s: %s (visible %.4f s, latched %.4f s)\n",
                            fi_name(k), names[ci], t_inj, r.t_visible_s < 0.0 ? "never visible" :
                            r.first_s[bit_index(bit)] < 0.0 ? "not detected" : "latched before",
                            r.t_visible_s, r.first_s[bit_index(bit)]);
                }
            }
        }
        bits_text(ks.other, NULL, other, sizeof other);
        printf("| %s | %d | %d | %.2f | %.2f | %.2f | %s |\n", fi_name(k), ks.runs, ks.in_time,
               ks.detected ? ks.sum_ms / ks.detected : 0.0, ks.max_ms, ks.worst_ratio, other);
        if (ks.in_time != ks.runs || ks.early != 0 || ks.runs == 0) {
            bad = 1;
            if (ks.early != 0) {
                printf("  (%s: %d latch(es) before the fault showed)\n", fi_name(k), ks.early);
            }
        }
    }
    printf("\n");
    return bad;
}

static int false_alarm_table(const cfg_t *cfg, const params_t *p, const obs_calib_t *c,
                             cycle_t *cycles, char **names, int nc)
{
    int ci, bad = 0;
    double total_s = 0.0;
    uint64_t total_n = 0;
    printf("False alarms on healthy cycles (noise %.3g A RMS%s):\n\n", cfg->noise_a,
           cfg->seconds > 0.0 ? ", first part of each cycle only" : "");
    printf("| cycle | s | samples | false alarms, 2 currents | false alarms, 3 currents | "
           "justified (the cycle's own current beyond the limit) |\n|---|---|---|---|---|---|\n");
    for (ci = 0; ci < nc; ci++) {
        double t0 = cycle_start_s(&cycles[ci]), t1 = cycle_end_s(&cycles[ci]);
        char b2[256], b3[256], bj[256], err[ERR_MAX];
        fr_result_t r2, r3;
        scen_opts_t o;
        int tp;
        if (cfg->seconds > 0.0 && t1 > t0 + cfg->seconds) {
            t1 = t0 + cfg->seconds;
        }
        memset(&o, 0, sizeof o);
        o.noise_a = cfg->noise_a;
        o.seed = 1u;
        for (tp = 0; tp < 2; tp++) {
            fi_none(&o.fault);
            if (fr_run(p, c, &cycles[ci], &o, tp, t0, t1, tp ? &r3 : &r2, err, sizeof err) != 0) {
                fprintf(stderr, "faults: %s: %s\n", names[ci], err);
                return -1;
            }
        }
        bits_text(r2.latches, r2.justified, b2, sizeof b2);
        bits_text(r3.latches, r3.justified, b3, sizeof b3);
        bits_text(r2.justified, NULL, bj, sizeof bj);
        printf("| %s | %.0f | %llu | %s | %s | %s |\n", names[ci], t1 - t0,
               (unsigned long long)r2.samples, b2, b3, bj);
        bad |= strcmp(b2, "0") != 0 || strcmp(b3, "0") != 0;
        total_s += t1 - t0;
        total_n += r2.samples;
        fflush(stdout);
    }
    printf("| all | %.0f | %llu | | | |\n\n", total_s, (unsigned long long)total_n);
    return bad;
}

int main(int argc, char **argv)
{
    cfg_t cfg;
    params_t p;
    obs_calib_t calib;
    obs_scales_t fs;
    char err[ERR_MAX], path[4096], *names[MAX_CYCLES];
    cycle_t cycles[MAX_CYCLES];
    int rc = parse_args(argc, argv, &cfg), nc, i, bad = 0;

    if (rc != 0) {
        return rc > 0 ? usage(stdout, 0) : 2;
    }
    if (cfg.kind != NULL) {
        fi_t f;
        char spec[128];
        snprintf(spec, sizeof spec, "%s@0", cfg.kind);
        if (fi_parse(spec, &f, err, sizeof err) != 0) {
            fprintf(stderr, "faults: --kind: %s\n", err);
            return 2;
        }
    }
    if (cli_load_calib(cfg.params_path, &p, NULL, &calib, &fs) != 0) {
        return 2;
    }
    nc = list_cycles(cfg.cycles_dir, cfg.only, names);
    if (nc <= 0) {
        return 2;
    }
    for (i = 0; i < nc; i++) {
        snprintf(path, sizeof path, "%s/%s", cfg.cycles_dir, names[i]);
        if (cli_load_cycle("faults", path, &cycles[i]) != 0) {
            return 2;
        }
    }
    if (!cfg.no_latency) {
        rc = latency_table(&cfg, &p, &calib, cycles, names, nc);
        bad |= rc != 0;
    }
    if (!cfg.no_false && rc >= 0) {
        rc = false_alarm_table(&cfg, &p, &calib, cycles, names, nc);
        bad |= rc != 0;
    }
    for (i = 0; i < nc; i++) {
        cycle_free(&cycles[i]);
        free(names[i]);
    }
    if (rc < 0) {
        return 2;
    }
    printf("%s\n", bad ? "faults: FAILED (a target missed or a false alarm)" : "faults: all targets met");
    return bad ? 1 : 0;
}
