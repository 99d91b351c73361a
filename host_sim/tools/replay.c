/* replay: a recording in, the observer's estimates out, through the host HAL stub and the
 * same PWM task a board runs. --compare runs the double reference beside it on the same
 * counts; --bench times both over a binary recording. Bad input: message, exit 2. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "calibgen.h"
#include "can_dbc.h"
#include "can_log.h"
#include "cli.h"
#include "estcsv.h"
#include "hal_host.h"
#include "params.h"
#include "pwm_task.h"
#include "outfile.h"
#include "recording.h"
#include "reference.h"
#include "xcp_host.h"

static const char usage[] =
    "usage: replay [--params FILE] [--in REC] [--out EST.csv] [--every N] [--compare]\n"
    "              [--can-log FILE] [--can-rx FILE [--xcp-syms NM_FILE]]\n"
    "              [--calib-swap BLOCK:FILE.bin]...\n"
    "       replay [--params FILE] --in REC.bin --bench\n"
    "  --in REC       recording, CSV or binary (default -: stdin)\n"
    "  --out EST.csv  estimates CSV (default -: stdout)\n"
    "  --every N      write every Nth sample (default 1)\n"
    "  --compare      run the double reference too; report max errors in % of full scale\n"
    "  --can-log FILE the CAN frames a board sends for this recording, as a candump -l log\n"
    "                 (time stamp = the time of the sample the frames carry)\n"
    "  --can-rx FILE  received frames, a candump -l log (time = from the recording's start):\n"
    "                 the XCP slave takes its commands, its answers go to --can-log\n"
    "  --xcp-syms NM_FILE  the XCP addresses of a board image (arm-none-eabi-nm -S of it)\n"
    "  --calib-swap BLOCK:FILE.bin  run with the calibration image FILE.bin (calib --out-bin)\n"
    "                 from block BLOCK on, as an XCP download swaps it in on a board (again\n"
    "                 for more swaps, in increasing blocks)\n"
    "  --bench        time the fixed-point observer and the reference (no CSV output)\n";

/* The status bits of the algorithm (observer.h), which the reference computes too; the bits
 * from 16 up are the core's own diagnostics, reported apart. */
#define ALGO_FLAGS 0x0000ffffu

/* How far the fixed-point core may stray from the double reference (README "Measured"):
 * the line of --compare that make run's summary shows. */
#define VS_REF_TARGET_PCT_FS 0.01

/* Largest |a - b| of one signal over the run, and where. */
typedef struct {
    double max;
    uint64_t at;
    double at_t_s;
} maxerr_t;

static void maxerr_add(maxerr_t *m, double d, uint64_t k, double t_s)
{
    if (d > m->max) {
        m->max = d;
        m->at = k;
        m->at_t_s = t_s;
    }
}

#define REPLAY_SWAPS 8

/* Everything the per-sample hook needs (the hook takes no arguments). */
static struct {
    FILE *out;
    uint64_t every;
    int compare, progress;
    double progress_end_s;
    obs_scales_t fs;
    ref_t ref;
    rec_reader_t *rec;
    int truth[N_SIG];            /* extra column of each signal's truth, -1 if none */
    est_t fix, ref_out;
    maxerr_t vs_ref[N_SIG], vs_truth_fix[N_SIG], vs_truth_ref[N_SIG];
    uint64_t flags_differ, diag_samples;
    uint32_t diag_bits;
    double ts_s, dist_fix_m, dist_ref_m, dist_truth_m, vx_truth_mps;
    double t_end_s;
    int can_on;                  /* --can-log or --can-rx: the CAN schedule runs */
    FILE *can_out;               /* --can-log, or NULL */
    can_calib_t can_calib;
    can_tx_t can_tx;
    int xcp_on;                  /* --can-rx */
    uint32_t pwm_hz;
    int rebased;                 /* [estimator] enable: Fx, Fzf, Fzr, ax, vx are re-based */
    size_t n_swaps, next_swap;   /* --calib-swap: the sample whose block close takes each */
    uint64_t swap_at[REPLAY_SWAPS];
    obs_calib_t swap_calib[REPLAY_SWAPS];
} run;

/* The signals the estimators re-base ([estimator] enable = 1) or add: the double reference
 * is the paper's open closed forms, so for these it is no oracle (the truth table is). */
static int sig_rebased(size_t i)
{
    return (i == SIG_fx) || (i == SIG_fzf) || (i == SIG_fzr) || (i == SIG_ax) || (i == SIG_vx) ||
           (i >= SIG_mass);
}

static void can_frame_out(const can_frame_t *f, uint32_t sample, void *ctx)
{
    (void)ctx;
    if (run.can_out != NULL) {
        can_log_line(run.can_out, f, CAN_DLC, can_sample_us(sample, run.pwm_hz));
    }
}

/* The board's main loop after each sample: the XCP slave's turn before the CAN schedule's
 * (it reads the cycle can_tx_poll is about to send), as on the boards. */
static void loop_turn(void)
{
    if (run.xcp_on) {
        xcp_host_turn(hal_host_index(), &run.can_tx);
    }
    (void)can_tx_poll(&run.can_tx, can_frame_out, NULL);
}

static void compare_sample(uint64_t k, double t_s)
{
    double vf[N_SIG], vr[N_SIG];
    size_t i;
    if ((run.fix.flags & OBS_ST_FLUX_EST) != 0u) {
        /* the reference's torque at the flux the firmware estimates: the estimator's error is
         * estscore's to judge, not the fixed point's */
        run.ref.p.motor_flux_wb = run.fix.flux;
    }
    ref_step(&run.ref, hal_host_sample(), &run.ref_out);
    est_values(&run.fix, vf);
    est_values(&run.ref_out, vr);
    for (i = 0; i < N_SIG; i++) {
        maxerr_add(&run.vs_ref[i], fabs(vf[i] - vr[i]), k, t_s);
        if (run.truth[i] >= 0) {
            double tv = rec_extra_value(run.rec, (size_t)run.truth[i]);
            maxerr_add(&run.vs_truth_fix[i], fabs(vf[i] - tv), k, t_s);
            maxerr_add(&run.vs_truth_ref[i], fabs(vr[i] - tv), k, t_s);
        }
    }
    if (((run.fix.flags ^ run.ref_out.flags) & ALGO_FLAGS) != 0u) {
        run.flags_differ++;
    }
    if ((run.fix.flags & ~ALGO_FLAGS) != 0u) {
        run.diag_samples++;
        run.diag_bits |= run.fix.flags & ~ALGO_FLAGS;
    }
    /* Distance as the observer would integrate it: vx at the end of each sample times Ts. */
    run.dist_fix_m += run.fix.vx * run.ts_s;
    run.dist_ref_m += run.ref_out.vx * run.ts_s;
}

static void on_sample(void)
{
    uint64_t k = hal_host_index();
    double t_s = hal_host_time_s();
    int vx_truth = run.truth[SIG_vx];
    if ((run.next_swap < run.n_swaps) && (k == run.swap_at[run.next_swap])) {
        /* in the last sample of the block before: the PWM task takes it at this close */
        (void)pwm_task_calib_next(&run.swap_calib[run.next_swap]);
        run.next_swap++;
    }
    calibgen_to_si(pwm_task_output(), &run.fs, &run.fix);
    if (run.can_on) {
        /* As a board does: latch on the PWM side; the background's turn is loop_turn. */
        can_tx_latch(&run.can_tx, (uint32_t)k, pwm_task_output());
    }
    if (run.xcp_on) {
        xcp_host_latch((uint32_t)k, pwm_task_output());
    }
    if (run.compare) {
        compare_sample(k, t_s);
    }
    if (vx_truth >= 0) {
        run.vx_truth_mps = rec_extra_value(run.rec, (size_t)vx_truth);
        run.dist_truth_m += run.vx_truth_mps * run.ts_s;
    }
    if (run.out != NULL && k % run.every == 0) {
        est_csv_row(run.out, t_s, &run.fix);
    }
    if (run.progress && (k & 0x3ffffu) == 0) {
        fprintf(stderr, "\rreplay: %.1f s", t_s);
        if (run.progress_end_s > 0.0) {
            fprintf(stderr, " of %.1f s", run.progress_end_s);
        }
    }
    run.t_end_s = t_s;
}

static void print_report(FILE *f, uint64_t n)
{
    double vf[N_SIG], vr[N_SIG], fs[N_SIG], worst = -1.0;
    size_t i, worst_sig = 0;
    int any_truth = 0;
    est_values(&run.fs, fs);
    est_values(&run.fix, vf);
    est_values(&run.ref_out, vr);
    fprintf(f, "compare: %llu samples, %.3f s; fixed-point vs double reference, max |error| in %% "
            "of full scale\n", (unsigned long long)n, (double)n * run.ts_s);
    fprintf(f, "  %-11s %12s %-7s %12s %11s %12s\n", "signal", "full scale", "unit", "max err %FS",
            "at sample", "at t_s");
    for (i = 0; i < N_SIG; i++) {
        const maxerr_t *m = &run.vs_ref[i];
        if (run.rebased && sig_rebased(i)) {
            fprintf(f, "  %-11s %12.6g %-7s %12s   (estimator: against the truth below)\n",
                    sig_col[i], fs[i], sig_unit[i], "-");
        } else {
            fprintf(f, "  %-11s %12.6g %-7s %12.3e %11llu %12.6f\n", sig_col[i], fs[i],
                    sig_unit[i], 100.0 * m->max / fs[i], (unsigned long long)m->at, m->at_t_s);
            if (100.0 * m->max / fs[i] > worst) {
                worst = 100.0 * m->max / fs[i];
                worst_sig = i;
            }
        }
        any_truth |= run.truth[i] >= 0;
    }
    fprintf(f, "  status bits 0..15 differ in %llu samples (e.g. STANDSTILL where the two vx reach 0 "
            "a few samples apart)\n", (unsigned long long)run.flags_differ);
    fprintf(f, "  fixed-point diagnostics (status bits 16..31): 0x%08x in %llu samples\n",
            (unsigned)run.diag_bits, (unsigned long long)run.diag_samples);
    fprintf(f, "fixed point vs double reference: max %.3e %%FS (%s at t = %.3f s), target %g %%FS"
            "  %s\n", worst, sig_col[worst_sig], run.vs_ref[worst_sig].at_t_s, VS_REF_TARGET_PCT_FS,
            worst <= VS_REF_TARGET_PCT_FS ? "PASS" : "FAIL");
    fprintf(f, "vx at end (t = %.6f s): fixed %.6f m/s, reference%s %.6f m/s, difference %.3e m/s\n",
            run.t_end_s, vf[SIG_vx], run.rebased ? " (the paper's open integral)" : "",
            vr[SIG_vx], vf[SIG_vx] - vr[SIG_vx]);
    fprintf(f, "distance (sum of vx Ts): fixed %.3f m, reference%s %.3f m", run.dist_fix_m,
            run.rebased ? " (open integral)" : "", run.dist_ref_m);
    if (run.truth[SIG_vx] >= 0) {
        fprintf(f, ", recording truth %.3f m (fixed %+.3f %%)", run.dist_truth_m,
                run.dist_truth_m > 0.0 ? 100.0 * (run.dist_fix_m - run.dist_truth_m) / run.dist_truth_m
                                       : 0.0);
    }
    fputc('\n', f);
    if (!any_truth) {
        return;
    }
    fprintf(f, "against the recording's truth columns (max |error| in %% of full scale):\n");
    fprintf(f, "  %-11s %12s %12s %11s %12s\n", "signal", "fixed %FS", "ref %FS", "at sample",
            "at t_s");
    for (i = 0; i < N_SIG; i++) {
        if (run.truth[i] >= 0) {
            const maxerr_t *m = &run.vs_truth_fix[i];
            fprintf(f, "  %-11s %12.3e %12.3e %11llu %12.6f\n", sig_col[i], 100.0 * m->max / fs[i],
                    100.0 * run.vs_truth_ref[i].max / fs[i], (unsigned long long)m->at, m->at_t_s);
        }
    }
    if (run.truth[SIG_vx] >= 0) {
        fprintf(f, "vx at end: truth %.6f m/s, fixed - truth %.3e m/s\n", run.vx_truth_mps,
                vf[SIG_vx] - run.vx_truth_mps);
    }
}

/* The CAN paths a replay may have. */
typedef struct {
    const char *log;    /* --can-log */
    const char *rx;     /* --can-rx */
    const char *syms;   /* --xcp-syms */
} can_paths_t;

/* The CAN schedule, its log and the XCP slave, as asked; 0 or -1 with err. */
static int can_open(const can_paths_t *cp, const params_t *p, const obs_calib_t *calib,
                    outfile_t *log, char *err, size_t errlen)
{
    run.can_on = (cp->log != NULL) || (cp->rx != NULL);
    if (!run.can_on) {
        return 0;
    }
    if (can_calib_build(p, &run.fs, &run.can_calib, err, errlen) != 0) {
        return -1;
    }
    if (cp->log != NULL) {
        if (outfile_open(log, cp->log, "w", err, errlen) != 0) {
            return -1;
        }
        run.can_out = log->f;
    }
    if (cp->rx != NULL) {
        if (xcp_host_open(cp->rx, cp->syms, &run.can_calib, calib, run.can_out, err, errlen) != 0) {
            if (run.can_out != NULL) {
                outfile_abort(log, err);
            }
            return -1;
        }
        run.xcp_on = 1;
    }
    run.pwm_hz = calib->pwm_hz;
    can_tx_init(&run.can_tx, &run.can_calib);
    hal_host_loop(loop_turn);
    return 0;
}

static int replay(const char *in, const char *out_path, const can_paths_t *cp, const params_t *p,
                  const obs_calib_t *calib)
{
    char err[REC_ERR_MAX + 64];
    outfile_t out, can;
    size_t i;
    uint64_t n;
    int rc;
    run.rebased = p->estimator_enable != 0.0;
    run.rec = rec_open(in, p, err, sizeof err);
    if (run.rec == NULL) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    if (outfile_open(&out, out_path, "w", err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        rec_close(run.rec);
        return 2;
    }
    if (can_open(cp, p, calib, &can, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        outfile_abort(&out, err);
        rec_close(run.rec);
        return 2;
    }
    /* A large buffer: one row is ~200 bytes and a run may write millions. */
    (void)setvbuf(out.f, NULL, _IOFBF, 1u << 20);
    run.out = out.f;
    run.ts_s = 1.0 / rec_rate_hz(run.rec);
    for (i = 0; i < N_SIG; i++) {
        run.truth[i] = rec_extra_find(run.rec, sig_col[i]);
    }
    run.progress = isatty(fileno(stderr));
    run.progress_end_s = (double)rec_frames_hint(run.rec) * run.ts_s;
    if (run.compare) {
        (void)ref_init(&run.ref, p);
    }
    est_csv_header(run.out);
    rc = cli_replay(run.rec, calib, on_sample, err, sizeof err);
    n = rec_count(run.rec);
    if (run.progress) {
        fputc('\n', stderr);
    }
    rec_close(run.rec);
    if (run.xcp_on && xcp_host_close(err, sizeof err) != 0) {
        rc = -1;
    }
    if (rc == 0) {
        rc = outfile_commit(&out, err, sizeof err);
    } else {
        outfile_abort(&out, err);
    }
    if (run.can_out != NULL) {
        if (rc == 0) {
            rc = outfile_commit(&can, err, sizeof err);
        } else {
            outfile_abort(&can, err);
        }
    }
    if (rc != 0) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    if (run.compare) {
        print_report(out.is_stdout ? stderr : stdout, n);
    }
    return 0;
}

/* --- --bench ---------------------------------------------------------------------------------- */

/* CPU time of this process (user + system, so the file reads count): on a shared machine
 * it measures the work, not the wait for a core. */
static double now_s(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* PASS_STEP and PASS_REF do the same work on either side (read a sample, one step), so their
 * ratio compares the two observers; PASS_TASK is what a replay runs: the HAL stub firing the
 * PWM task, which adds the fault diagnosis (firmware/diag.c) to the step. */
typedef enum { PASS_READ, PASS_STEP, PASS_TASK, PASS_REF, PASS_N } pass_t;

/* Each pass runs this many times and the fastest counts: the machine is shared, and the
 * fastest run is the one least disturbed by others. */
#define BENCH_REPS 3

/* One pass over the file; returns seconds, or -1 on bad input. */
static double bench_pass(pass_t pass, const char *in, const params_t *p, const obs_calib_t *calib,
                         uint64_t *n)
{
    char err[REC_ERR_MAX + 64];
    rec_reader_t *r = rec_open(in, p, err, sizeof err);
    static ref_t ref;
    static obs_state_t obs;
    obs_output_t o;
    obs_sample_t s;
    est_t e;
    double t0, t1, t_s;
    int rc = 0;
    /* The reader loop's result must be used, or it could be optimised away. */
    static volatile uint32_t sink;
    if (r == NULL) {
        fprintf(stderr, "%s\n", err);
        return -1.0;
    }
    if (!rec_is_binary(r)) {
        fprintf(stderr, "%s: --bench reads the binary format (write one with scenario --out FILE.bin)\n",
                in);
        rec_close(r);
        return -1.0;
    }
    t0 = now_s();
    switch (pass) {
    case PASS_READ:
        while ((rc = rec_read(r, &t_s, &s)) == 1) {
            sink += s.ia_cnt;
        }
        break;
    case PASS_STEP:
        observer_init(&obs, calib_accept(calib, NULL));
        while ((rc = rec_read(r, &t_s, &s)) == 1) {
            observer_step(&obs, calib, &s, &o);
        }
        sink += o.status;
        break;
    case PASS_TASK:
        rc = cli_replay(r, calib, NULL, err, sizeof err) == 0 ? 0 : -1;
        break;
    case PASS_N:
        break;
    case PASS_REF:
        (void)ref_init(&ref, p);
        while ((rc = rec_read(r, &t_s, &s)) == 1) {
            ref_step(&ref, &s, &e);
        }
        break;
    }
    t1 = now_s();
    if (rc < 0) {
        fprintf(stderr, "%s\n", pass == PASS_TASK ? err : rec_error(r));
        rec_close(r);
        return -1.0;
    }
    *n = rec_count(r);
    rec_close(r);
    return t1 - t0;
}

static int bench(const char *in, const params_t *p, const obs_calib_t *calib)
{
    static const char *const label[PASS_N] = { "read only (binary reader)",
                                               "fixed-point observer_step",
                                               "PWM task (HAL stub, step, diagnosis)",
                                               "double reference" };
    double sec[PASS_N], rate[PASS_N];
    uint64_t n = 0;
    int i;
    if (strcmp(in, "-") == 0) {
        fprintf(stderr, "replay: --bench needs a file (--in FILE.bin): it reads it several times\n");
        return 2;
    }
    for (i = 0; i < (int)PASS_N; i++) {
        int rep;
        for (rep = 0; rep < BENCH_REPS; rep++) {
            double s = bench_pass((pass_t)i, in, p, calib, &n);
            if (s < 0.0) {
                return 2;
            }
            sec[i] = (rep == 0 || s < sec[i]) ? s : sec[i];
        }
        rate[i] = (double)n / sec[i];
        printf("  %-38s %8.2f M samples/s  (%.3f s CPU, %.0fx real time)\n", label[i], rate[i] * 1e-6,
               sec[i], rate[i] * (1.0 / p->sensing_pwm_hz));
    }
    printf("bench: %s, %llu samples (%.1f s at %.0f Hz), best of %d runs each; "
           "observer_step / reference = %.2f, PWM task / observer_step = %.2f\n", in,
           (unsigned long long)n, (double)n / p->sensing_pwm_hz, p->sensing_pwm_hz, BENCH_REPS,
           rate[PASS_STEP] / rate[PASS_REF], rate[PASS_TASK] / rate[PASS_STEP]);
    return 0;
}

/* --- main ------------------------------------------------------------------------------------- */

/* --calib-swap BLOCK:FILE: the image must be a whole obs_calib_t that calib_check accepts,
 * BLOCK after the last swap's. */
static int load_swap(const char *arg)
{
    char *end;
    unsigned long long b;
    FILE *f;
    size_t got;
    obs_calib_t *const c = &run.swap_calib[run.n_swaps];
    errno = 0;
    b = strtoull(arg, &end, 10);
    if (*end != ':' || b == 0u || errno != 0 ||
        (run.n_swaps > 0u && (uint64_t)b * BG_TASK_DECIM - 1u <= run.swap_at[run.n_swaps - 1u])) {
        fprintf(stderr, "replay: --calib-swap: want BLOCK:FILE with BLOCK >= 1, after the last "
                "swap's, got %s\n", arg);
        return 2;
    }
    if (run.n_swaps == REPLAY_SWAPS) {
        fprintf(stderr, "replay: --calib-swap: at most %d\n", REPLAY_SWAPS);
        return 2;
    }
    f = fopen(end + 1, "rb");
    if (f == NULL) {
        fprintf(stderr, "replay: %s: %s\n", end + 1, strerror(errno));
        return 2;
    }
    got = fread(c, 1, sizeof *c, f);
    if (got != sizeof *c || fgetc(f) != EOF) {
        fclose(f);
        fprintf(stderr, "replay: %s: not an image of %zu bytes\n", end + 1, sizeof *c);
        return 2;
    }
    fclose(f);
    if (calib_check(c) != 0u) {
        fprintf(stderr, "replay: %s: refused by calib_check (0x%08x)\n", end + 1,
                (unsigned)calib_check(c));
        return 2;
    }
    run.swap_at[run.n_swaps] = (uint64_t)b * BG_TASK_DECIM - 1u;
    run.n_swaps++;
    return 0;
}

static int bad_usage(const char *why, const char *arg)
{
    fprintf(stderr, "replay: %s%s%s\n%s", why, arg != NULL ? ": " : "", arg != NULL ? arg : "", usage);
    return 2;
}

int main(int argc, char **argv)
{
    const char *params_path = NULL, *in = "-", *out = "-";
    can_paths_t cp = { NULL, NULL, NULL };
    int do_bench = 0, i;
    params_t p;
    obs_calib_t calib;
    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has_val = i + 1 < argc;
        if (strcmp(a, "--compare") == 0) {
            run.compare = 1;
        } else if (strcmp(a, "--bench") == 0) {
            do_bench = 1;
        } else if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            fputs(usage, stdout);
            return 0;
        } else if (!has_val && (strcmp(a, "--params") == 0 || strcmp(a, "--in") == 0
                                || strcmp(a, "--out") == 0 || strcmp(a, "--every") == 0
                                || strcmp(a, "--can-log") == 0 || strcmp(a, "--can-rx") == 0
                                || strcmp(a, "--xcp-syms") == 0
                                || strcmp(a, "--calib-swap") == 0)) {
            return bad_usage("missing value after", a);
        } else if (strcmp(a, "--params") == 0) {
            params_path = argv[++i];
        } else if (strcmp(a, "--in") == 0) {
            in = argv[++i];
        } else if (strcmp(a, "--out") == 0) {
            out = argv[++i];
        } else if (strcmp(a, "--can-log") == 0) {
            cp.log = argv[++i];
        } else if (strcmp(a, "--can-rx") == 0) {
            cp.rx = argv[++i];
        } else if (strcmp(a, "--xcp-syms") == 0) {
            cp.syms = argv[++i];
        } else if (strcmp(a, "--calib-swap") == 0) {
            if (load_swap(argv[++i]) != 0) {
                return 2;
            }
        } else if (strcmp(a, "--every") == 0) {
            char *end;
            unsigned long long v;
            errno = 0;
            v = strtoull(argv[++i], &end, 10);
            if (argv[i][0] < '1' || argv[i][0] > '9' || *end != '\0' || errno != 0) {
                return bad_usage("--every: want a whole number >= 1, got", argv[i]);
            }
            run.every = v;
        } else {
            return bad_usage("unknown argument", a);
        }
    }
    if (run.every == 0) {
        run.every = 1;
    }
    if (cp.syms != NULL && cp.rx == NULL) {
        return bad_usage("--xcp-syms needs --can-rx", NULL);
    }
    if (cli_load_calib(params_path, &p, NULL, &calib, &run.fs) != 0) {
        return 2;
    }
    if (do_bench) {
        return bench(in, &p, &calib);
    }
    return replay(in, out, &cp, &p, &calib);
}
