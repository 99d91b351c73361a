/* scenario: a recording of the observer's inputs (and the truth) synthesised from a speed trace
 * by inverting the vehicle model (host_sim/sim/scenario.h).
 *
 *   scenario [--params FILE] (--cycle FILE | --builtin) --out REC [--mtpa] [--noise-a A]
 *            [--seed N] [--three-phase] [--raw] [--fault KIND@T_S]
 *
 * REC: *.csv has physical columns t_s, ia_A, ib_A[, ic_A], theta_m_rad (the recording reader
 * quantises them as the converters would), or with --raw the counts ia_cnt, ... made here by
 * the same converters; *.bin is the binary format (counts); "-" is CSV and "-.bin" binary on
 * stdout. The truth columns vx_mps, ax_mps2, id_A, iq_A, Tm_Nm, wm_radps follow. The file
 * appears only when complete. Exit 0, 1 on a write error, 2 on bad options or bad input. */
#include "cycle.h"
#include "params.h"
#include "outfile.h"
#include "recording.h"
#include "rec_format.h"
#include "sensing.h"
#include "scenario.h"

#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define ERR_MAX 1024

typedef struct {
    const char *params_path, *cycle_path, *out_path;
    int builtin, raw, three_phase;
    scen_opts_t o;
} cfg_t;

/* --- options: one row per option; a new option is a row (and a setter if it has a value that
 * needs checking) ----------------------------------------------------------------------------- */

typedef int (*opt_set_fn)(cfg_t *c, const char *arg, char *err, size_t errlen);

typedef enum { OPT_FLAG, OPT_STRING, OPT_SETTER } opt_kind_t;

typedef struct {
    const char *name;
    const char *arg;     /* argument name for --help; NULL for OPT_FLAG */
    opt_kind_t kind;
    size_t offset;       /* OPT_FLAG: of an int set to 1; OPT_STRING: of a const char * */
    opt_set_fn set;      /* OPT_SETTER */
    const char *help;
} option_t;

static int set_noise(cfg_t *c, const char *a, char *err, size_t errlen)
{
    char *end;
    double x = strtod(a, &end);
    if (end == a || *end != '\0' || !isfinite(x) || x < 0.0) {
        snprintf(err, errlen, "'%s' is not a number >= 0 (amps RMS)", a);
        return -1;
    }
    c->o.noise_a = x;
    return 0;
}

static int set_seed(cfg_t *c, const char *a, char *err, size_t errlen)
{
    char *end;
    unsigned long long x;
    errno = 0;
    x = strtoull(a, &end, 0);
    if (end == a || *end != '\0' || a[0] == '-' || errno == ERANGE) {
        snprintf(err, errlen, "'%s' is not a whole number 0 .. 2^64-1", a);
        return -1;
    }
    c->o.seed = (uint64_t)x;
    return 0;
}

/* --fault KIND[=VALUE]@T_S (host_sim/sim/faultinj.h, docs/faults.md) */
static int set_fault(cfg_t *c, const char *a, char *err, size_t errlen)
{
    if (fi_parse(a, &c->o.fault, err, errlen) != 0) {
        return -1;
    }
    if (!fi_recordable(c->o.fault.kind)) {
        snprintf(err, errlen, "%s: a count past one turn does not fit a recording "
                 "(build/host/faults injects it in memory)", fi_name(c->o.fault.kind));
        return -1;
    }
    return 0;
}

#define FLAG(name, field, help)        { name, NULL, OPT_FLAG, offsetof(cfg_t, field), NULL, help }
#define STRING(name, arg, field, help) { name, arg, OPT_STRING, offsetof(cfg_t, field), NULL, help }
#define SETTER(name, arg, fn, help)    { name, arg, OPT_SETTER, 0, fn, help }
static const option_t options[] = {
    STRING("--params", "FILE", params_path, "params file (default: the built-in defaults)"),
    STRING("--cycle", "FILE", cycle_path, "speed trace: time_s,speed_mps CSV or EPA *col.txt"),
    FLAG("--builtin", builtin, "the built-in 5-minute city + highway profile"),
    STRING("--out", "REC", out_path, "output recording: *.csv, *.bin (counts, ~1/30 the size), - or -.bin (stdout)"),
    FLAG("--mtpa", o.mtpa, "MTPA currents (default id = 0)"),
    SETTER("--noise-a", "A", set_noise, "Gaussian noise on each phase current, A RMS (0)"),
    SETTER("--seed", "N", set_seed, "noise generator seed (0)"),
    FLAG("--three-phase", three_phase, "record ic as well"),
    SETTER("--fault", "KIND@T_S", set_fault, "inject a fault from T_S on: open-a|b|c, "
           "offset-a|b|c=A, clip, sensor-sum, overcurrent=A, angle-jump=DEG, angle-stuck"),
    FLAG("--raw", raw, "CSV with ADC/encoder counts instead of amps/radians"),
};
#define N_OPTIONS (sizeof options / sizeof options[0])

static int apply_option(cfg_t *c, const option_t *o, const char *val, char *err, size_t errlen)
{
    char *base = (char *)c;
    switch (o->kind) {
    case OPT_FLAG:
        *(int *)(void *)(base + o->offset) = 1;
        return 0;
    case OPT_STRING:
        *(const char **)(void *)(base + o->offset) = val;
        return 0;
    case OPT_SETTER:
        return o->set(c, val, err, errlen);
    }
    return -1;
}

static void usage(FILE *f)
{
    size_t i;
    fprintf(f, "usage: scenario [--params FILE] (--cycle FILE | --builtin) --out REC [options]\n"
               "Synthesises the observer's inputs for a speed trace by inverting the vehicle model.\n");
    for (i = 0; i < N_OPTIONS; i++) {
        char left[40];
        snprintf(left, sizeof left, "%s%s%s", options[i].name, options[i].arg ? " " : "",
                 options[i].arg ? options[i].arg : "");
        fprintf(f, "  %-20s %s\n", left, options[i].help);
    }
}

/* 0, 1 = --help given, -1 = error (message printed). */
static int parse_args(int argc, char **argv, cfg_t *c)
{
    int i;
    memset(c, 0, sizeof *c);
    for (i = 1; i < argc; i++) {
        const char *a = argv[i], *val = NULL, *eq = strchr(a, '=');
        size_t len = eq != NULL ? (size_t)(eq - a) : strlen(a), k;
        char err[256];
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            return 1;
        }
        for (k = 0; k < N_OPTIONS; k++) {
            if (strlen(options[k].name) == len && strncmp(a, options[k].name, len) == 0) {
                break;
            }
        }
        if (k == N_OPTIONS) {
            fprintf(stderr, "scenario: unknown option '%s' (see --help)\n", a);
            return -1;
        }
        if (options[k].arg == NULL) {
            if (eq != NULL) {
                fprintf(stderr, "scenario: %s takes no value\n", options[k].name);
                return -1;
            }
        } else if (eq != NULL) {
            val = eq + 1;
        } else if (i + 1 < argc) {
            val = argv[++i];
        } else {
            fprintf(stderr, "scenario: %s needs a value (%s)\n", options[k].name, options[k].arg);
            return -1;
        }
        if (apply_option(c, &options[k], val, err, sizeof err) != 0) {
            fprintf(stderr, "scenario: %s: %s\n", options[k].name, err);
            return -1;
        }
    }
    if ((c->cycle_path != NULL) == (c->builtin != 0)) {
        fprintf(stderr, "scenario: give exactly one of --cycle FILE and --builtin\n");
        return -1;
    }
    if (c->out_path == NULL) {
        fprintf(stderr, "scenario: --out REC is required\n");
        return -1;
    }
    if (fi_needs_three_phase(c->o.fault.kind) && !c->three_phase) {
        fprintf(stderr, "scenario: --fault %s needs --three-phase\n", fi_name(c->o.fault.kind));
        return -1;
    }
    return 0;
}

/* --- output: the recording writer (counts), or a physical-units CSV ------------------------ */

enum { TRUTH_N = 6 };
static const char *const TRUTH_NAME[TRUTH_N] = {
    "vx_mps", "ax_mps2", "id_A", "iq_A", "Tm_Nm", "wm_radps"
};

typedef struct {
    rec_writer_t *rec;    /* counts (--raw, or a .bin name) */
    outfile_t phys;       /* else: physical CSV */
    int three_phase;
    const params_t *p;
} sink_t;

/* Binary truth channels are int16: one LSB is 1/16384 of twice the envelope each can reach
 * within the sensing range (|phase current| <= I_fs, |wm| <= max_speed), or of 32 m/s^2. */
static void truth_channels(const params_t *p, rec_channel_t ch[TRUTH_N])
{
    double i2 = 2.0 * p->sensing_current_full_scale_a, w2 = 2.0 * p->sensing_max_speed_radps;
    double tm2 = 3.0 * p->motor_poles / 4.0 *
                 (p->motor_flux_wb + fabs(p->motor_ld_h - p->motor_lq_h) * i2) * i2;
    double full[TRUTH_N];
    size_t k;
    full[0] = w2 * p->vehicle_wheel_radius_m / p->vehicle_gear_ratio;
    full[1] = 32.0;
    full[2] = full[3] = i2;
    full[4] = tm2;
    full[5] = w2;
    for (k = 0; k < TRUTH_N; k++) {
        ch[k].name = TRUTH_NAME[k];
        ch[k].scale = full[k] / 16384.0;
    }
}

static int sink_open(sink_t *s, const cfg_t *c, const params_t *p, double t0_s, char *err,
                     size_t errlen)
{
    memset(s, 0, sizeof *s);
    s->three_phase = c->three_phase;
    s->p = p;
    if (c->raw || rec_ends_with(c->out_path, ".bin")) {
        rec_channel_t ch[TRUTH_N];
        truth_channels(p, ch);
        s->rec = rec_writer_open(c->out_path, p, c->three_phase, t0_s, ch, TRUTH_N, err, errlen);
        return s->rec != NULL ? 0 : -1;
    }
    if (strcmp(c->out_path, "-") != 0 && !rec_ends_with(c->out_path, ".csv")) {
        snprintf(err, errlen, "%s: recording name must end in .csv or .bin (or be - for stdout)",
                 c->out_path);
        return -1;
    }
    if (outfile_open(&s->phys, c->out_path, "w", err, errlen) != 0) {
        return -1;
    }
    fprintf(s->phys.f, "# EV recording (physical, from scenario): pwm_hz=%.9g\n", p->sensing_pwm_hz);
    fprintf(s->phys.f, "t_s,ia_A,ib_A%s,theta_m_rad", c->three_phase ? ",ic_A" : "");
    {
        size_t k;
        for (k = 0; k < TRUTH_N; k++) {
            fprintf(s->phys.f, ",%s", TRUTH_NAME[k]);
        }
    }
    fputc('\n', s->phys.f);
    return 0;
}

static int sink_write(sink_t *s, const scen_sample_t *x, char *err, size_t errlen)
{
    double truth[TRUTH_N];
    truth[0] = x->vx_mps;
    truth[1] = x->ax_mps2;
    truth[2] = x->id_A;
    truth[3] = x->iq_A;
    truth[4] = x->tm_Nm;
    truth[5] = x->wm_radps;
    if (s->rec != NULL) {
        obs_sample_t o;
        o.ia_cnt = rec_current_to_cnt(s->p, x->ia_A);
        o.ib_cnt = rec_current_to_cnt(s->p, x->ib_A);
        o.ic_cnt = s->three_phase ? rec_current_to_cnt(s->p, x->ic_A) : 0;
        o.theta_cnt = rec_angle_to_cnt(s->p, x->theta_m_rad);
        o.three_phase = (uint16_t)(s->three_phase != 0);
        return rec_write(s->rec, &o, truth, err, errlen);
    } else {
        FILE *f = s->phys.f;
        size_t k;
        /* sensor columns with 17 digits: they read back to the same doubles, so the reader's
         * counts equal those of --raw; the truth with 9 */
        fprintf(f, "%.9f,%.17g,%.17g", x->t_s, x->ia_A, x->ib_A);
        if (s->three_phase) {
            fprintf(f, ",%.17g", x->ic_A);
        }
        fprintf(f, ",%.17g", x->theta_m_rad);
        for (k = 0; k < TRUTH_N; k++) {
            fprintf(f, ",%.9g", truth[k]);
        }
        if (fputc('\n', f) == EOF) {
            snprintf(err, errlen, "%.512s: write error: %s", s->phys.path, strerror(errno));
            return -1;
        }
        return 0;
    }
}

static int sink_close(sink_t *s, char *err, size_t errlen)
{
    return s->rec != NULL ? rec_writer_close(s->rec, err, errlen)
                          : outfile_commit(&s->phys, err, errlen);
}

static void sink_abort(sink_t *s, const char *why)
{
    if (s->rec != NULL) {
        rec_writer_abort(s->rec, why);
    } else {
        outfile_abort(&s->phys, why);
    }
}

/* --- main ---------------------------------------------------------------------------------- */

int main(int argc, char **argv)
{
    cfg_t cfg;
    params_t p;
    params_src_t src;
    cycle_t cyc;
    scen_t sc;
    scen_sample_t x;
    sink_t sink;
    char err[ERR_MAX];
    unsigned warned = 0;
    int tty = isatty(STDERR_FILENO), progress = 0, rc;
    uint64_t n;

    rc = parse_args(argc, argv, &cfg);
    if (rc != 0) {
        if (rc > 0) {
            usage(stdout);
            return 0;
        }
        return 2;
    }
    if (cfg.params_path != NULL) {
        if (params_load_src(cfg.params_path, &p, &src, err, sizeof err) != 0) {
            fprintf(stderr, "%s\n", err);
            return 2;
        }
    } else {
        params_defaults(&p);
    }
    if ((cfg.builtin ? cycle_builtin(&cyc) : cycle_load(cfg.cycle_path, &cyc, err, sizeof err)) != 0) {
        fprintf(stderr, "%s\n", cfg.builtin ? "scenario: out of memory" : err);
        return 2;
    }
    if (scen_init(&sc, &p, &cyc, &cfg.o, err, sizeof err) != 0) {
        char located[ERR_MAX + 256];
        if (cfg.params_path != NULL) {
            params_locate(&src, err, located, sizeof located);
        } else {
            snprintf(located, sizeof located, "scenario: %s", err);
        }
        fprintf(stderr, "%s\n", located);
        cycle_free(&cyc);
        return 2;
    }
    if (sink_open(&sink, &cfg, &p, cycle_start_s(&cyc), err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        cycle_free(&cyc);
        return 2;
    }
    n = scen_count(&sc);
    if (sink.rec != NULL) {
        (void)rec_writer_expect(sink.rec, n);   /* in the header up front: a stream can carry it */
    }
    while (scen_next(&sc, &x)) {
        unsigned fresh = x.flags & ~warned;
        if (sink_write(&sink, &x, err, sizeof err) != 0) {
            if (progress) {
                fputc('\n', stderr);
            }
            fprintf(stderr, "%s\n", err);
            sink_abort(&sink, err);
            cycle_free(&cyc);
            return 1;
        }
        if (fresh != 0) {
            if (progress) {
                fputc('\n', stderr);
                progress = 0;
            }
            if (fresh & SCEN_I_OVER) {
                fprintf(stderr, "scenario: warning: t = %.6f s: the cycle asks for a phase current "
                        "beyond current_full_scale_a = %g A (iq = %.1f A, id = %.1f A); clamped at "
                        "the rails (reported once)\n", x.t_s, p.sensing_current_full_scale_a,
                        x.iq_A, x.id_A);
            }
            if (fresh & SCEN_SPEED_OVER) {
                fprintf(stderr, "scenario: warning: t = %.6f s: rotor speed %.1f rad/s beyond "
                        "max_speed_radps = %g (reported once)\n", x.t_s, x.wm_radps,
                        p.sensing_max_speed_radps);
            }
            warned |= fresh;
        }
        if (tty && (sc.k & 0xFFFFu) == 0) {
            fprintf(stderr, "\rscenario: %.1f of %.1f s (%.0f %%)", x.t_s - cycle_start_s(&cyc),
                    cycle_end_s(&cyc) - cycle_start_s(&cyc), 100.0 * (double)sc.k / (double)n);
            progress = 1;
        }
    }
    if (progress) {
        fputc('\n', stderr);
    }
    cycle_free(&cyc);
    if (sink_close(&sink, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 1;
    }
    return 0;
}
