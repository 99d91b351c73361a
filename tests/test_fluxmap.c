/* The flux map ([motor] flux_map): the compiled table's torque against an analytic saturating
 * motor at the grid's points and between them (the bound of bilinear interpolation derived
 * below), a map of the constant model giving today's torque, the PWM task taking the map's
 * factor two blocks after the current it was evaluated at, and every error of the map file. */
#include "check.h"
#include "bg_task.h"
#include "calibgen.h"
#include "cli.h"
#include "fluxmap.h"
#include "fmapgen.h"
#include "params.h"
#include "plant.h"
#include "pwm_task.h"
#include "recording.h"
#include "testutil.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The analytic motor: psid = lambda_f + Ld id (the params'), psiq = Lq0 iq / (1 + |iq| / isat),
 * saturating in iq only; Lq0 above the params' Lq, so that the map and the constant model
 * differ by up to (Lq0 / (1 + 1) - Lq) id iq at 600 A. */
#define LQ0 0.35e-3
#define ISAT 600.0
#define STEP_A 75.0

typedef struct {
    double lq0;      /* 0: the params' constant model */
    int id_inner;    /* 1: id the inner loop of the rows */
} motor_t;

static double psid_of(const params_t *p, double id) { return p->motor_flux_wb + p->motor_ld_h * id; }
static double psiq_of(const params_t *p, const motor_t *m, double iq)
{
    return m->lq0 == 0.0 ? p->motor_lq_h * iq : m->lq0 * iq / (1.0 + fabs(iq) / ISAT);
}

/* id -600 .. 0, iq -600 .. 600 A, STEP_A apart: 9 x 17 points. */
static void write_map(const char *path, const params_t *p, const motor_t *m)
{
    FILE *f = fopen(path, "w");
    int a, b;
    CHECK(f != NULL);
    if (f == NULL) {
        return;
    }
    fprintf(f, "%s\n", FMAP_HEADER);
    for (a = 0; a < (m->id_inner ? 17 : 9); a++) {
        for (b = 0; b < (m->id_inner ? 9 : 17); b++) {
            double id = -600.0 + STEP_A * (m->id_inner ? b : a);
            double iq = -600.0 + STEP_A * (m->id_inner ? a : b);
            fprintf(f, "%.6f,%.6f,%.17g,%.17g\n", id, iq, psid_of(p, id), psiq_of(p, m, iq));
        }
    }
    (void)fclose(f);
}

static int build(const params_t *p, obs_calib_t *c, obs_scales_t *fs)
{
    char err[600];
    int rc = calibgen_build(p, c, fs, err, sizeof err);
    if (rc != 0) {
        check_fail(__FILE__, __LINE__, "calibgen_build: %s", err);
    }
    return rc;
}

/* The saturating map written to `map` and compiled with p (p's flux_map set to it). */
static int map_calib(params_t *p, const char *map, obs_calib_t *c, obs_scales_t *fs)
{
    const motor_t m = { LQ0, 0 };
    write_map(map, p, &m);
    (void)snprintf(p->motor_flux_map, sizeof p->motor_flux_map, "%s", map);
    return build(p, c, fs);
}

/* The recording `rec` through the PWM and background tasks as a board runs them
 * (cli_replay), `hook` after every sample. */
static void replay_tasks(const char *rec, const params_t *p, const obs_calib_t *c,
                         pwm_task_hook_fn hook)
{
    char err[600];
    rec_reader_t *r = rec_open(rec, p, err, sizeof err);
    if (r == NULL) {
        check_fail(__FILE__, __LINE__, "%s", err);
        return;
    }
    CHECK_EQ_INT(cli_replay(r, c, hook, err, sizeof err), 0);
    pwm_task_set_hook(NULL);
    rec_close(r);
}

/* Tm of the observer's two products (calib.h) with the map's factor of iq, N m. */
static double tm_fixed(const obs_calib_t *c, const obs_scales_t *fs, q15_t id, q15_t iq)
{
    const q31_t k = fluxmap_tm_k_iq(c, id, iq, c->tm_k_iq);
    const int64_t acc = ((int64_t)k * (iq * 32768)) + ((int64_t)c->tm_k_idiq * (id * iq));
    return (double)q31_from_acc61(acc) / 2147483648.0 * fs->tm;
}

static q15_t q15_of(double i_a, const obs_scales_t *fs)
{
    return (q15_t)fmin(floor(i_a / fs->id * 32768.0 + 0.5), 32767.0);
}

/* The map's own bilinear interpolation in double (the reference: psid, psiq of the grid
 * interpolated, then kT (psid iq - psiq id)), for this file's grid. */
static double tm_map(const params_t *p, const motor_t *m, double id, double iq)
{
    const double kt = 0.75 * p->motor_poles;
    const double fi = (id + 600.0) / STEP_A, fj = (iq + 600.0) / STEP_A;
    const double i0 = fmin(floor(fi), 7.0), j0 = fmin(floor(fj), 15.0);
    const double ti = fi - i0, tj = fj - j0;
    const double ida = -600.0 + STEP_A * i0, iqa = -600.0 + STEP_A * j0;
    /* psid depends on id alone, psiq on iq alone: each interpolation is along its own axis */
    const double pd = (1.0 - ti) * psid_of(p, ida) + ti * psid_of(p, ida + STEP_A);
    const double pq = (1.0 - tj) * psiq_of(p, m, iqa) + tj * psiq_of(p, m, iqa + STEP_A);
    return kt * (pd * iq - pq * id);
}

/* The table interpolates Phi = Delta-psid - id g, g = Delta-psiq / iq, where the reference
 * interpolates psiq: along iq in a cell [a, a + h] at place t the two differ by exactly
 * kT |id| t (1 - t) h |g(a) - g(a + h)| (psiq here depends on iq alone; along id both are
 * linear). At iq = 0 the table's g is its neighbours' mean. */
static double g_node(const params_t *p, const motor_t *m, double iq)
{
    if (iq == 0.0) {
        return 0.5 * (g_node(p, m, -STEP_A) + g_node(p, m, STEP_A));
    }
    return (psiq_of(p, m, iq) - p->motor_lq_h * iq) / iq;
}

static double scheme_gap(const params_t *p, const motor_t *m, double id, double iq)
{
    const double fj = (iq + 600.0) / STEP_A, j0 = fmin(floor(fj), 15.0), t = fj - j0;
    const double a = -600.0 + STEP_A * j0;
    return 0.75 * p->motor_poles * fabs(id) * t * (1.0 - t) * STEP_A *
           fabs(g_node(p, m, a) - g_node(p, m, a + STEP_A));
}

TEST(fluxmap_torque_at_the_grid_and_between)
{
    static obs_calib_t c;
    obs_scales_t fs;
    params_t p;
    const motor_t m = { LQ0, 0 };
    const char *path = test_tmp_path("sat_map.csv");
    double worst_grid = 0.0, worst_mid = 0.0, worst_const = 0.0, lsb, tol_q;
    double true_tab = 0.0, true_map = 0.0;   /* against the analytic motor itself */
    int a, b;
    params_defaults(&p);
    write_map(path, &p, &m);
    (void)snprintf(p.motor_flux_map, sizeof p.motor_flux_map, "%s", path);
    if (build(&p, &c, &fs) != 0) {
        return;
    }
    CHECK_EQ_INT(c.fmap.n_id, 9);
    CHECK_EQ_INT(c.fmap.n_iq, 17);
    /* quantisation: an entry's rounding (half of 2^sh of the factor, times |iq| / FS <= 1), the
     * factors' own (1), the bilinear sums' (1) and the output's truncation (4), in Q31 of FS(Tm) */
    lsb = fs.tm / 2147483648.0;
    tol_q = (ldexp(0.5, (int)c.fmap.sh) + 8.0) * lsb;
    /* every grid point, and three points inside every cell, at currents as Q15 reads them */
    for (a = 0; a <= 32; a++) {
        for (b = 0; b <= 64; b++) {
            const q15_t id = q15_of(-600.0 + STEP_A * 0.25 * a, &fs);
            const q15_t iq = q15_of(-600.0 + STEP_A * 0.25 * b, &fs);
            const double id_a = id / 32768.0 * fs.id, iq_a = iq / 32768.0 * fs.iq;
            const double t_ref = tm_map(&p, &m, id_a, iq_a);
            const double t_const = 0.75 * p.motor_poles *
                                   (p.motor_flux_wb * iq_a + (p.motor_ld_h - p.motor_lq_h) * id_a * iq_a);
            const double err = fabs(tm_fixed(&c, &fs, id, iq) - t_ref);
            const double gap = scheme_gap(&p, &m, id_a, iq_a);
            if ((a % 4) == 0 && (b % 4) == 0) {
                /* a grid point, but for the current's Q15 rounding (< 0.02 A off the point) */
                CHECK(err <= tol_q + 1e-4);
                worst_grid = fmax(worst_grid, err);
            } else if (!(err <= gap + tol_q + 1e-4)) {
                check_fail(__FILE__, __LINE__, "id %g A, iq %g A: Tm %g N m off, the schemes' gap "
                           "%g", id_a, iq_a, err, gap);
            }
            worst_mid = fmax(worst_mid, err);
            worst_const = fmax(worst_const, fabs(t_const - t_ref));
            {
                const double t_true = 0.75 * p.motor_poles *
                                      (psid_of(&p, id_a) * iq_a - psiq_of(&p, &m, iq_a) * id_a);
                true_tab = fmax(true_tab, fabs(tm_fixed(&c, &fs, id, iq) - t_true));
                true_map = fmax(true_map, fabs(t_ref - t_true));
            }
        }
    }
    /* the map matters: the constant model is off by far more than the tolerance */
    CHECK(worst_const > 100.0 * tol_q + 1.0);
    printf("note: flux map: Tm within %.4f N m of the map at its points (tolerance %.4f), %.3f N m "
           "between; the constant model %.1f N m off; against the analytic motor the table %.3f, "
           "the map's own interpolation %.3f N m\n", worst_grid, tol_q, worst_mid, worst_const,
           true_tab, true_map);
    (void)remove(path);
}

TEST(fluxmap_of_the_constant_model_is_todays_torque)
{
    static obs_calib_t c0, c1;
    obs_scales_t fs0, fs1;
    params_t p;
    const motor_t m = { 0.0, 1 };   /* and id the inner loop */
    const char *path = test_tmp_path("lin_map.csv");
    int32_t worst = 0;
    int a, b;
    unsigned i, j;
    params_defaults(&p);
    if (build(&p, &c0, &fs0) != 0) {
        return;
    }
    CHECK_EQ_INT(c0.fmap.n_id, 0);
    write_map(path, &p, &m);
    (void)snprintf(p.motor_flux_map, sizeof p.motor_flux_map, "%s", path);
    if (build(&p, &c1, &fs1) != 0) {
        return;
    }
    CHECK_EQ_INT(c1.fmap.n_id, 9);
    CHECK_NEAR(fs1.tm, fs0.tm, 0.0);
    CHECK_EQ_INT(c1.tm_k_iq, c0.tm_k_iq);
    for (i = 0; i < c1.fmap.n_id; i++) {
        for (j = 0; j < c1.fmap.n_iq; j++) {
            CHECK_EQ_INT(c1.fmap.phi[i][j], 0);
        }
    }
    for (a = -32768; a < 32768; a += 1021) {
        for (b = -32768; b < 32768; b += 977) {
            const q15_t id = (q15_t)a, iq = (q15_t)b;
            const int64_t t0 = ((int64_t)c0.tm_k_iq * (iq * 32768)) +
                               ((int64_t)c0.tm_k_idiq * (id * iq));
            const int64_t t1 = ((int64_t)fluxmap_tm_k_iq(&c1, id, iq, c1.tm_k_iq) *
                                (iq * 32768)) + ((int64_t)c1.tm_k_idiq * (id * iq));
            const int32_t d = q31_from_acc61(t1) - q31_from_acc61(t0);
            worst = d < 0 ? (d < -worst ? -d : worst) : (d > worst ? d : worst);
        }
    }
    CHECK(worst <= 4);   /* one LSB of Tm's format, a multiple of 4 (calib.h) */
    (void)remove(path);
}

/* The PWM task and the background on a recording of two constant currents (the second from
 * block 5 on): block j's torque uses the map at block j - 2's last current. */
static obs_output_t seen[200];
static unsigned n_seen;
static void keep(void)
{
    if (n_seen < 200u) {
        seen[n_seen++] = pwm_task_out;
    }
}

TEST(fluxmap_takes_effect_two_blocks_later)
{
    static obs_calib_t c;
    obs_scales_t fs;
    params_t p;
    const char *map = test_tmp_path("task_map.csv"), *rec = test_tmp_path("task_rec.csv");
    char err[600];
    rec_writer_t *w;
    unsigned n;
    params_defaults(&p);
    if (map_calib(&p, map, &c, &fs) != 0) {
        return;
    }
    w = rec_writer_open(rec, &p, 0, 0.0, NULL, 0, err, sizeof err);
    CHECK(w != NULL);
    if (w == NULL) {
        return;
    }
    for (n = 0; n < 200u; n++) {   /* ia, ib: about (-300, 500) A, then (-100, 250) A */
        obs_sample_t s = { 0 };
        s.ia_cnt = n < 100u ? 1434u : 1843u;
        s.ib_cnt = n < 100u ? 3072u : 2560u;
        CHECK_EQ_INT(rec_write(w, &s, NULL, err, sizeof err), 0);
    }
    CHECK_EQ_INT(rec_writer_close(w, err, sizeof err), 0);
    n_seen = 0;
    replay_tasks(rec, &p, &c, keep);
    CHECK_EQ_INT(n_seen, 200);
    for (n = 0; n < n_seen; n++) {
        const unsigned blk = n / BG_TASK_DECIM;
        const obs_output_t *o = &seen[n];
        /* the factor of iq in use: the calibration's for blocks 0 and 1, then the map's at
         * the last sample of block blk - 2 */
        const q31_t k = blk < 2u ? c.tm_k_iq
                        : fluxmap_tm_k_iq(&c, seen[(blk - 1u) * BG_TASK_DECIM - 1u].id_q15,
                                          seen[(blk - 1u) * BG_TASK_DECIM - 1u].iq_q15,
                                          c.tm_k_iq);
        const int64_t acc = ((int64_t)k * (o->iq_q15 * 32768)) +
                            ((int64_t)c.tm_k_idiq * (o->id_q15 * o->iq_q15));
        CHECK_EQ_INT(o->tm_q31, q31_from_acc61(acc));
    }
    /* and the map's factor differs from the calibration's at these currents */
    CHECK(fluxmap_tm_k_iq(&c, seen[0].id_q15, seen[0].iq_q15, c.tm_k_iq) != c.tm_k_iq);
    (void)remove(map);
    (void)remove(rec);
}

/* A map file with one fault; the message must hold `want` (FILE:LINE: field: why). */
static void map_error(const char *text, const char *want)
{
    const char *path = test_tmp_path("bad_map.csv");
    char err[600], full[700];
    fmap_t m;
    test_write_text(path, text);
    CHECK_EQ_INT(fmap_read(path, &m, err, sizeof err), -1);
    (void)snprintf(full, sizeof full, "%s:%s", path, want);
    if (strstr(err, full) == NULL) {
        check_fail(__FILE__, __LINE__, "error \"%s\", want \"%s\"", err, full);
    }
    (void)remove(path);
}

#define H FMAP_HEADER "\n"
#define GRID_OK "-100,-100,0.05,-0.03\n-100,100,0.05,0.03\n0,-100,0.071,-0.03\n0,100,0.071,0.03\n"

TEST(fluxmap_file_errors)
{
    fmap_t m;
    const char *path = test_tmp_path("ok_map.csv");
    char err[600];
    test_write_text(path, H GRID_OK);
    CHECK_EQ_INT(fmap_read(path, &m, err, sizeof err), 0);
    CHECK_EQ_INT(m.n_id, 2);
    CHECK_EQ_INT(m.n_iq, 2);
    (void)remove(path);
    map_error("", "1: header: empty file");
    map_error("id,iq,psid,psiq\n", "1: header:");
    map_error(H "-100,-100,0.05\n", "2: psiq_Wb: want 4 fields");
    map_error(H "-100,-100,0.05,-0.03,1\n", "2: psiq_Wb: want 4 fields");
    map_error(H "-100,x,0.05,-0.03\n", "2: iq_A: \"x\" is not a number");
    map_error(H "-100,-100,nan,-0.03\n", "2: psid_Wb: \"nan\": NaN or inf");
    map_error(H "-100,-100,0.05,inf\n", "2: psiq_Wb: \"inf\": NaN or inf");
    map_error(H GRID_OK "0,100,0.071,0.03\n", "6: id_A,iq_A: (0 A, 100 A) again (first on line 5)");
    map_error(H "-100,-100,0.05,-0.03\n-100,100,0.05,0.03\n0,-100,0.071,-0.03\n",
              "4: id_A,iq_A: no row for (0 A, 100 A): the 2 x 2 grid is incomplete");
    map_error(H "-100,-100,0.05,-0.03\n0,-100,0.071,-0.03\n-50,-100,0.06,-0.03\n",
              "4: id_A: -50 A after -100 A and 0 A: the axis is not monotone");
    map_error(H "-100,-100,0.05,-0.03\n0,-100,0.071,-0.03\n", "3: iq_A: one value only");
    map_error(H "-100,10,0.05,0.003\n-100,100,0.05,0.03\n0,10,0.071,0.003\n0,100,0.071,0.03\n",
              "2: iq_A: the axis spans 10 .. 100 A: it must include 0");
    map_error(H "-100,-100,0.08,-0.03\n-100,100,0.05,0.03\n0,-100,0.071,-0.03\n0,100,0.071,0.03\n",
              "4: psid_Wb: 0.071 at id = 0 A is not above 0.08 at id = -100 A (iq = -100 A)");
    map_error(H "-100,-100,0.05,0.03\n-100,100,0.05,0.03\n0,-100,0.071,-0.03\n0,100,0.071,0.03\n",
              "3: psiq_Wb: 0.03 at iq = 100 A is not above 0.03 at iq = -100 A (id = -100 A)");
    {   /* a 33rd value on an axis */
        char text[4096];
        size_t len = (size_t)snprintf(text, sizeof text, "%s", H);
        int k;
        for (k = 0; k < 33; k++) {
            len += (size_t)snprintf(text + len, sizeof text - len, "%d,0,0.07,0\n", k * 10 - 320);
        }
        map_error(text, "34: id_A: 0 A is one value more than the 32 an axis may have");
    }
}

/* The calibration compiler's checks of a readable map against the params, keyed flux_map. */
TEST(fluxmap_calib_errors)
{
    static obs_calib_t c;
    obs_scales_t fs;
    params_t p;
    char err[600];
    const char *path = test_tmp_path("far_map.csv");
    params_defaults(&p);
    (void)snprintf(p.motor_flux_map, sizeof p.motor_flux_map, "%s", path);
    test_write_text(path, H "-100,-100,0.05,-0.03\n-100,100,0.05,0.03\n0,-100,0.08,-0.03\n"
                          "0,100,0.08,0.03\n");
    CHECK_EQ_INT(calibgen_build(&p, &c, &fs, err, sizeof err), -1);
    CHECK(strstr(err, "flux_map: psid(0, 0) = 0.08 Wb is more than 5 % from motor.flux_wb") != NULL);
    test_write_text(path, H "-1200,-100,0.05,-0.03\n-1200,100,0.05,0.03\n0,-100,0.071,-0.03\n"
                          "0,100,0.071,0.03\n");
    CHECK_EQ_INT(calibgen_build(&p, &c, &fs, err, sizeof err), -1);
    CHECK(strstr(err, "flux_map: id_A = -1200 A is beyond sensing.current_full_scale_a") != NULL);
    (void)remove(path);
    CHECK_EQ_INT(calibgen_build(&p, &c, &fs, err, sizeof err), -1);   /* no file */
    CHECK(strstr(err, "flux_map: ") == err && strstr(err, ":0: cannot open") != NULL);
}

/* [motor] flux_map in a params file: relative to the file's folder, its line for errors. */
TEST(fluxmap_params_key)
{
    params_t p;
    params_src_t src;
    char err[600], where[800];
    const char *path = test_tmp_path("fm.params");
    const char *slash;
    test_write_text(path, "[motor]\nflux_wb = 0.071\nflux_map = maps/m.csv\n");
    CHECK_EQ_INT(params_load_src(path, &p, &src, err, sizeof err), 0);
    slash = strrchr(path, '/');
    CHECK(slash != NULL && strncmp(p.motor_flux_map, path, (size_t)(slash - path + 1)) == 0 &&
          strcmp(p.motor_flux_map + (slash - path + 1), "maps/m.csv") == 0);
    CHECK_EQ_INT(src.flux_map_line, 3);
    params_locate(&src, "flux_map: x.csv:2: psid_Wb: why", where, sizeof where);
    CHECK(strstr(where, ":3: flux_map: x.csv:2: psid_Wb: why") != NULL);
    test_write_text(path, "[motor]\nflux_map = /abs/m.csv\n");
    CHECK_EQ_INT(params_load_src(path, &p, &src, err, sizeof err), 0);
    CHECK(strcmp(p.motor_flux_map, "/abs/m.csv") == 0);
    test_write_text(path, "[motor]\nflux_map = a.csv\nflux_map = b.csv\n");
    CHECK_EQ_INT(params_load_src(path, &p, &src, err, sizeof err), -1);
    CHECK(strstr(err, ":3: flux_map: duplicate key (first set on line 2)") != NULL);
    test_write_text(path, "[motor]\nflux_map =\n");
    CHECK_EQ_INT(params_load_src(path, &p, &src, err, sizeof err), -1);
    CHECK(strstr(err, ":2: flux_map: missing file name") != NULL);
    test_write_text(path, "[sensing]\nflux_map = a.csv\n");
    CHECK_EQ_INT(params_load_src(path, &p, &src, err, sizeof err), -1);
    CHECK(strstr(err, ":2: flux_map: unknown key in [sensing]") != NULL);
    (void)remove(path);
}

/* What the block rate costs on a drive: the plant (its current loop, 1 kHz, the driver's
 * torque steps) on the built-in profile's first 100 s at 20 kHz with 0.5 A of current noise,
 * replayed through the PWM task with the saturating map, against the map's torque at every
 * sample's own current (fluxmap_tm_k_iq then and there: a per-sample lookup). */
static float drv_t[2000000], drv_e[2000000];
static unsigned drv_n;
static const obs_calib_t *drv_c;
static double drv_fs;
static void drive_sample(void)
{
    const obs_output_t *o = &pwm_task_out;
    const q31_t k = fluxmap_tm_k_iq(drv_c, o->id_q15, o->iq_q15, drv_c->tm_k_iq);
    const int64_t acc = ((int64_t)k * (o->iq_q15 * 32768)) +
                        ((int64_t)drv_c->tm_k_idiq * (o->id_q15 * o->iq_q15));
    const double t_now = (double)q31_from_acc61(acc) / 2147483648.0 * drv_fs;
    if (drv_n < 2000000u) {
        drv_t[drv_n] = (float)t_now;
        drv_e[drv_n] = (float)((double)o->tm_q31 / 2147483648.0 * drv_fs - t_now);
        drv_n++;
    }
}

static int cmp_float(const void *a, const void *b)
{
    const float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

TEST(fluxmap_block_rate_on_a_drive)
{
    static obs_calib_t c;
    static plant_t pl;
    static float rel[2000000];
    obs_scales_t fs;
    params_t p;
    cycle_t cyc;
    const char *map = test_tmp_path("drv_map.csv"), *rec = test_tmp_path("drv_rec.bin");
    char err[600] = "";
    rec_writer_t *w;
    double v = 0.0, a = 0.0, t_max = 0.0, sq = 0.0, e_max = 0.0;
    unsigned k, n = 2000000u, n_rel = 0;
    params_defaults(&p);
    p.plant_current_noise_a = 0.5;
    if (map_calib(&p, map, &c, &fs) != 0 || plant_init(&pl, &p, err, sizeof err) != 0 ||
        cycle_builtin(&cyc) != 0) {
        check_fail(__FILE__, __LINE__, "setup: %s", err);
        return;
    }
    w = rec_writer_open(rec, &p, 0, 0.0, NULL, 0, err, sizeof err);
    CHECK(w != NULL);
    if (w == NULL) {
        return;
    }
    CHECK_EQ_INT(rec_writer_expect(w, n), 0);
    for (k = 0; k < n; k++) {
        obs_sample_t s;
        plant_truth_t tr;
        if (plant_outer_due(&pl)) {
            cycle_eval(&cyc, cycle_start_s(&cyc) + k / p.sensing_pwm_hz, &v, &a);
        }
        plant_step(&pl, v, a, &s, &tr);
        if (rec_write(w, &s, NULL, err, sizeof err) != 0) {
            check_fail(__FILE__, __LINE__, "%s", err);
            break;
        }
    }
    cycle_free(&cyc);
    CHECK_EQ_INT(rec_writer_close(w, err, sizeof err), 0);
    drv_n = 0;
    drv_c = &c;
    drv_fs = fs.tm;
    replay_tasks(rec, &p, &c, drive_sample);
    for (k = 0; k < drv_n; k++) {
        t_max = fmax(t_max, fabs(drv_t[k]));
        e_max = fmax(e_max, fabs(drv_e[k]));
        sq += (double)drv_e[k] * (double)drv_e[k];
    }
    for (k = 0; k < drv_n; k++) {
        if (fabs(drv_t[k]) > 0.3 * t_max) {
            rel[n_rel++] = (float)fabs(drv_e[k] / drv_t[k]);
        }
    }
    qsort(rel, n_rel, sizeof rel[0], cmp_float);
    CHECK(drv_n == n && n_rel > 1000u);
    if (n_rel > 0u) {
        const double med = rel[n_rel / 2u], p99 = rel[(size_t)(0.99 * n_rel)];
        /* far inside the issue's +-1 % for Tm above 30 % of its maximum */
        CHECK(med <= 0.001);
        CHECK(p99 <= 0.005);
        printf("note: flux map at block rate on a drive (100 s, 20 kHz, max |Tm| %.0f N m): "
               "|error| RMS %.4f %%, max %.3f %% of max Tm; above 30 %%: median %.4f %%, 99th "
               "percentile %.3f %%, max %.3f %% of Tm\n", t_max, 100.0 * sqrt(sq / drv_n) / t_max,
               100.0 * e_max / t_max, 100.0 * med, 100.0 * p99, 100.0 * (double)rel[n_rel - 1u]);
    }
    (void)remove(map);
    (void)remove(rec);
}
