/* Golden test: the FTP-75 cold start (0 .. 505 s) synthesised at 20 kHz by the scenario
 * library, written as a binary recording, played through the host HAL stub and the PWM task
 * exactly as replay does, beside the double reference on the same counts.
 *
 * Tolerances, and why:
 *   - 0.01 % of full scale for id, iq, Tm, Tw, Tas, Fx, Fzf, Fzr, ax: both sides see the same
 *     counts, so what differs is the fixed-point arithmetic only (Q15 currents: 1 LSB is
 *     0.003 % of I_fs; the Q31 closed forms are far finer). 0.01 % leaves room for a few LSB
 *     of the Q15 stages and of the sin/cos table, and nothing for a wrong coefficient or sign.
 *   - |vx_fixed - vx_ref| <= 0.005 m/s at the end: vx integrates ax, so a bias of ax as small
 *     as 1e-4 m/s^2 (7e-4 % of its full scale, well inside the per-sample tolerance) would
 *     show over the 100 s stretches of driving between stops.
 *   - Fzf + Fzr = m g cos(phi) at every sample within FZ_SUM_LSB LSB of the Fzf full scale:
 *     the observer evaluates (21) and (22) as two closed forms in the same Psi and W, so their
 *     sum is constant up to each one's final rounding (half an LSB each) and the quantisation
 *     of their coefficients; the reference must hold it to rounding (1e-9 relative).
 *   - ax included at every sample, stops too: the output is the closed form (24), and the
 *     standstill rule only shapes what is integrated into vx (docs/observer.md step 4), so the
 *     two sides agree on ax even when their vx reach 0 a few samples apart.
 *
 * Under ASan/UBSan the same check runs on the first SAN_SLICE_S seconds (vx checked at the
 * end of the slice): the sanitized build is slower (-O1 plus checks on every access) and runs
 * after the plain one in make test, and the slice still covers the idle start, the first hills
 * up to 14.5 m/s and the first stop (125 s), where the standstill rule acts. */
#include "check.h"
#include "testutil.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "calibgen.h"
#include "cli.h"
#include "cycle.h"
#include "estimates.h"
#include "hal_host.h"
#include "params.h"
#include "pwm_task.h"
#include "recording.h"
#include "sensing.h"
#include "reference.h"
#include "scenario.h"

#if defined(__SANITIZE_ADDRESS__)
#define SAN_SLICE_S 130.0
#else
#define SAN_SLICE_S 0.0   /* 0 = whole cycle */
#endif
#define TOL_PCT_FS   0.01
#define TOL_VX_MPS   0.005
#define FZ_SUM_LSB   2.0

enum {
#define X(name, col, unit) G_##name,
    SIGNALS(X)
#undef X
    G_N
};
static const char *const g_col[G_N] = {
#define X(name, col, unit) col,
    SIGNALS(X)
#undef X
};
/* Signals held to TOL_PCT_FS (the speeds and dwm follow the PLL, whose fixed-point state is
 * compared through vx and the closed forms that use wm). */
static const int g_strict[G_N] = {
    [G_id] = 1, [G_iq] = 1, [G_tm] = 1, [G_tw] = 1, [G_tas] = 1,
    [G_fx] = 1, [G_fzf] = 1, [G_fzr] = 1, [G_ax] = 1,
};

static struct {
    obs_scales_t fs;
    ref_t ref;
    double fz_sum_n, fz_tol_n;
    double max_err[G_N];
    uint64_t max_at[G_N];
    double fz_fix_max, fz_ref_max, vx_fix, vx_ref, vx_ref_max;
    uint64_t n;
} g;

static void values(const est_t *e, double v[G_N])
{
    size_t i = 0;
#define X(name, col, unit) v[i++] = e->name;
    SIGNALS(X)
#undef X
}

static void golden_hook(void)
{
    est_t fix, ref;
    double vf[G_N], vr[G_N], fs[G_N], d;
    size_t i;
    calibgen_to_si(pwm_task_output(), &g.fs, &fix);
    ref_step(&g.ref, hal_host_sample(), &ref);
    values(&fix, vf);
    values(&ref, vr);
    values(&g.fs, fs);
    for (i = 0; i < G_N; i++) {
        d = 100.0 * fabs(vf[i] - vr[i]) / fs[i];
        if (d > g.max_err[i]) {
            g.max_err[i] = d;
            g.max_at[i] = hal_host_index();
        }
    }
    d = fabs(fix.fzf + fix.fzr - g.fz_sum_n);
    g.fz_fix_max = d > g.fz_fix_max ? d : g.fz_fix_max;
    d = fabs(ref.fzf + ref.fzr - g.fz_sum_n);
    g.fz_ref_max = d > g.fz_ref_max ? d : g.fz_ref_max;
    g.vx_fix = fix.vx;
    g.vx_ref = ref.vx;
    g.vx_ref_max = ref.vx > g.vx_ref_max ? ref.vx : g.vx_ref_max;
    g.n++;
}

/* The cycle as a binary recording of counts (what the ADC and encoder would deliver). */
static int synthesise(const params_t *p, const cycle_t *cyc, const char *path, uint64_t max_n,
                      uint64_t *written)
{
    char err[REC_ERR_MAX];
    scen_opts_t o;
    scen_t sc;
    scen_sample_t x;
    obs_sample_t s;
    rec_writer_t *w;
    uint64_t k = 0;
    memset(&o, 0, sizeof o);
    if (scen_init(&sc, p, cyc, &o, err, sizeof err) != 0) {
        check_fail(__FILE__, __LINE__, "scen_init: %s", err);
        return -1;
    }
    w = rec_writer_open(path, p, 0, cycle_start_s(cyc), NULL, 0, err, sizeof err);
    if (w == NULL) {
        check_fail(__FILE__, __LINE__, "%s", err);
        return -1;
    }
    while ((max_n == 0 || k < max_n) && scen_next(&sc, &x)) {
        s.ia_cnt = rec_current_to_cnt(p, x.ia_A);
        s.ib_cnt = rec_current_to_cnt(p, x.ib_A);
        s.ic_cnt = 0;
        s.theta_cnt = rec_angle_to_cnt(p, x.theta_m_rad);
        s.three_phase = 0;
        if (rec_write(w, &s, NULL, err, sizeof err) != 0) {
            check_fail(__FILE__, __LINE__, "%s", err);
            rec_writer_abort(w, err);
            return -1;
        }
        k++;
    }
    if (rec_writer_close(w, err, sizeof err) != 0) {
        check_fail(__FILE__, __LINE__, "%s", err);
        return -1;
    }
    *written = k;
    return 0;
}

TEST(golden_ftp75_fixed_point_vs_reference)
{
    char err[REC_ERR_MAX];
    const char *rec_path;
    params_t p;
    cycle_t cyc;
    obs_calib_t calib;
    rec_reader_t *r;
    double fs[G_N], mg, t_end_s;
    uint64_t max_n, n_rec = 0;
    size_t i;

    params_defaults(&p);
    p.estimator_enable = 0.0;   /* the paper's open closed forms, as the reference computes */
    if (test_load_cycle("ftp75_coldstart_0_505_mps.csv", &cyc) != 0) {
        return;
    }
    max_n = (uint64_t)(SAN_SLICE_S * p.sensing_pwm_hz);
    rec_path = test_tmp_path("golden.bin");
    if (synthesise(&p, &cyc, rec_path, max_n, &n_rec) != 0) {
        cycle_free(&cyc);
        return;
    }
    t_end_s = max_n != 0 ? SAN_SLICE_S : cycle_end_s(&cyc);
    cycle_free(&cyc);

    memset(&g, 0, sizeof g);
    CHECK_EQ_INT(calibgen_build(&p, &calib, &g.fs, err, sizeof err), 0);
    CHECK_EQ_INT(ref_init(&g.ref, &p), 0);
    mg = p.vehicle_mass_kg * p.vehicle_gravity_m_s2;
    g.fz_sum_n = mg * cos(p.vehicle_road_angle_rad);
    g.fz_tol_n = FZ_SUM_LSB * g.fs.fzf / 2147483648.0;
    r = rec_open(rec_path, &p, err, sizeof err);
    CHECK(r != NULL);
    if (r == NULL) {
        fprintf(stderr, "  %s\n", err);
        (void)remove(rec_path);
        return;
    }
    /* the replay as the host tools run it */
    CHECK_EQ_INT(cli_replay(r, &calib, golden_hook, err, sizeof err), 0);
    pwm_task_set_hook(NULL);
    rec_close(r);
    (void)remove(rec_path);

    /* Every sample ran, and it is a real drive, not a car at rest: the FTP-75 cold start
     * peaks at 25.3 m/s (240 s) and at 14.5 m/s before its first stop. */
    CHECK_EQ_INT(g.n, n_rec);
    CHECK_EQ_INT(n_rec, (uint64_t)floor(t_end_s * p.sensing_pwm_hz + 1e-6) + (max_n != 0 ? 0u : 1u));
    CHECK(g.vx_ref_max > (max_n != 0 ? 12.0 : 23.0));

    values(&g.fs, fs);
    printf("# golden: %llu samples (%.1f s); max |fixed - ref| in %% of full scale:\n",
           (unsigned long long)g.n, (double)g.n / p.sensing_pwm_hz);
    for (i = 0; i < G_N; i++) {
        printf("#   %-11s %.3e %% (full scale %.6g, at sample %llu)%s\n", g_col[i], g.max_err[i],
               fs[i], (unsigned long long)g.max_at[i], g_strict[i] ? "" : "  [not asserted]");
        if (g_strict[i] && !(g.max_err[i] <= TOL_PCT_FS)) {
            check_fail(__FILE__, __LINE__, "%s: max error %.3e %% of full scale at sample %llu, "
                       "want <= %g %%", g_col[i], g.max_err[i], (unsigned long long)g.max_at[i],
                       TOL_PCT_FS);
        }
    }
    printf("#   vx at %.1f s: fixed %.6f, ref %.6f m/s; |Fzf + Fzr - m g cos phi| max: fixed %.3e N "
           "(tol %.3e), ref %.3e N\n", t_end_s, g.vx_fix, g.vx_ref, g.fz_fix_max, g.fz_tol_n,
           g.fz_ref_max);
    CHECK_NEAR(g.vx_fix, g.vx_ref, TOL_VX_MPS);
    CHECK(g.fz_fix_max <= g.fz_tol_n);
    CHECK(g.fz_ref_max <= 1e-9 * g.fz_sum_n);
}

/* --- the HAL stub on its own: one task call per sample, in order, with that sample's counts -- */

static struct {
    unsigned calls;
    obs_sample_t seen[16];
    uint64_t index[16];
    uint32_t cycles[16];
    uint16_t brake[16];
    double t_s[16];
} stub;

static void stub_task(void)
{
    if (stub.calls < 16u) {
        hal_currents_read(&stub.seen[stub.calls]);
        stub.seen[stub.calls].theta_cnt = hal_angle_read();
        stub.index[stub.calls] = hal_host_index();
        stub.cycles[stub.calls] = hal_cycles();
        stub.t_s[stub.calls] = hal_host_time_s();
        stub.brake[stub.calls] = hal_brake_read();
    }
    stub.calls++;
}

TEST(hal_host_stub_fires_the_task_once_per_sample)
{
    const char *path = test_tmp_path("stub.bin");
    const rec_channel_t brake = { "brake", 1.0 };
    char err[REC_ERR_MAX];
    double pressed;
    params_t p;
    rec_writer_t *w;
    rec_reader_t *r;
    obs_sample_t s;
    unsigned k;
    params_defaults(&p);
    w = rec_writer_open(path, &p, 1, 3.0, &brake, 1, err, sizeof err);
    CHECK(w != NULL);
    if (w == NULL) {
        return;
    }
    for (k = 0; k < 10u; k++) {
        pressed = (double)(k % 3u == 1u);
        s.ia_cnt = (uint16_t)(100u + k);
        s.ib_cnt = (uint16_t)(200u + k);
        s.ic_cnt = (uint16_t)(300u + k);
        s.theta_cnt = (uint16_t)(400u + k);
        s.three_phase = 1;
        CHECK_EQ_INT(rec_write(w, &s, &pressed, err, sizeof err), 0);
    }
    CHECK_EQ_INT(rec_writer_close(w, err, sizeof err), 0);

    memset(&stub, 0, sizeof stub);
    hal_pwm_task_register(stub_task);
    hal_host_attach(NULL);
    CHECK_EQ_INT(hal_brake_read(), HAL_BRAKE_UNKNOWN);
    CHECK_EQ_INT(hal_host_run(0, err, sizeof err), -1);   /* nothing attached */
    r = rec_open(path, &p, err, sizeof err);
    CHECK(r != NULL);
    if (r == NULL) {
        return;
    }
    hal_host_attach(r);
    CHECK_EQ_INT(hal_cycles_hz(), 20000);
    CHECK_EQ_INT(hal_host_run(4, err, sizeof err), 0);    /* stops after 4 ... */
    CHECK_EQ_INT(stub.calls, 4);
    CHECK_EQ_INT(hal_host_run(0, err, sizeof err), 0);    /* ... and goes on from there */
    CHECK_EQ_INT(stub.calls, 10);
    for (k = 0; k < 10u; k++) {
        CHECK_EQ_INT(stub.seen[k].ia_cnt, 100u + k);
        CHECK_EQ_INT(stub.seen[k].ib_cnt, 200u + k);
        CHECK_EQ_INT(stub.seen[k].ic_cnt, 300u + k);
        CHECK_EQ_INT(stub.seen[k].theta_cnt, 400u + k);
        CHECK_EQ_INT(stub.seen[k].three_phase, 1);
        CHECK_EQ_INT(stub.index[k], k);
        CHECK_EQ_INT(stub.cycles[k], k);
        CHECK_NEAR(stub.t_s[k], 3.0 + (double)k / 20000.0, 1e-12);
        CHECK_EQ_INT(stub.brake[k], k % 3u == 1u ? HAL_BRAKE_PRESSED : HAL_BRAKE_RELEASED);
    }
    rec_close(r);

    /* Bad input part-way: the samples before it ran, then -1 with the reader's message. */
    CHECK_EQ_INT(truncate(path, 40 + 5 * 56 + 10 * 6 + 3), 0);
    r = rec_open(path, &p, err, sizeof err);
    CHECK(r != NULL);
    if (r != NULL) {
        memset(&stub, 0, sizeof stub);
        hal_host_attach(r);
        CHECK_EQ_INT(hal_host_run(0, err, sizeof err), -1);
        CHECK_EQ_INT(stub.calls, 6);
        CHECK(strstr(err, "record 7: truncated frame (3 of 10 bytes)") != NULL);
        rec_close(r);
    }
    hal_host_attach(NULL);
    (void)remove(path);
}
