/* The fault diagnosis (firmware/diag.h) on hand-made inputs: a rotor turning at a set speed
 * with balanced sinusoidal currents, into which each test puts one fault. Every expectation
 * comes from the physics of the test input (the electrical period, the injected offset, the
 * counts of a rail), never from the code under test. The scenario-based measurement over the
 * drive cycles is at the end (and in full in `make faults`). */
#include "check.h"
#include "calibgen.h"
#include "diagrun.h"
#include "faultinj.h"
#include "faultrun.h"
#include "crc32.h"
#include "fuzz/obs_props.h"
#include "params.h"

#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

static const double two_pi = 6.283185307179586;

static params_t P;
static obs_calib_t C;
static obs_scales_t FS;

static void setup(void)
{
    char err[256];
    params_defaults(&P);
    if (calibgen_build(&P, &C, &FS, err, sizeof err) != 0) {
        check_fail(__FILE__, __LINE__, "calibgen_build: %s", err);
    }
}

/* The converters of docs/formats.md, written out here. */
static uint16_t cnt_of(double i_a)
{
    double half = ldexp(1.0, (int)P.sensing_adc_bits - 1);
    double x = floor(i_a / P.sensing_current_full_scale_a * half + half + 0.5);
    return (uint16_t)(x < 0.0 ? 0.0 : (x > 2.0 * half - 1.0 ? 2.0 * half - 1.0 : x));
}
static uint16_t angle_of(double theta_m)
{
    double turn = ldexp(1.0, (int)P.sensing_angle_bits);
    double n = floor(theta_m / two_pi * turn);
    return (uint16_t)(n - turn * floor(n / turn));
}

/* A test bench: rotor at wm (mechanical rad/s), currents of amplitude amp_a (A) at angle
 * phase_rad from the d axis, plus what a test changes. */
typedef struct {
    double t, theta_m, wm, amp_a, damp_a, phase_rad, noise_a;
    double off_a[3];
    int open;          /* -1, or the phase (0..2) that carries no current */
    int open_switch;   /* 1: phase a cannot carry positive current */
    int three;
    int three_every;   /* n > 0: three sensors on one sample in n only (the rest two) */
    int n_steps;
    int stuck, jump_counts, index_loss;
    uint16_t theta_hold;
    uint64_t rng;
    obs_state_t o;     /* diag takes id and iq from the observer's output */
    diagrun_t d;
} bench_t;

static void bench_init(bench_t *b, double wm, double amp_a)
{
    memset(b, 0, sizeof *b);
    b->wm = wm;
    b->amp_a = amp_a;
    b->phase_rad = two_pi / 4.0;   /* q axis: torque */
    b->open = -1;
    b->rng = 7u;
    observer_init(&b->o, calib_accept(&C, NULL));
    diagrun_init(&b->d, &C);
}

static double gauss(bench_t *b)
{
    double u1, u2;
    b->rng = b->rng * 6364136223846793005u + 1442695040888963407u;
    u1 = ((double)(b->rng >> 11) + 1.0) * 0x1p-53;
    b->rng = b->rng * 6364136223846793005u + 1442695040888963407u;
    u2 = (double)(b->rng >> 11) * 0x1p-53;
    return sqrt(-2.0 * log(u1)) * cos(two_pi * u2);
}

/* One PWM period (observer, diag_step, diag_bg_run as the host stub runs them); returns the
 * diagnosis' bits of the status word. */
static uint32_t bench_step(bench_t *b)
{
    const double ts = 1.0 / P.sensing_pwm_hz, pp = P.motor_poles / 2.0;
    double th_e = pp * b->theta_m + b->phase_rad, i[3];
    obs_sample_t in;
    obs_output_t out;
    int k;
    for (k = 0; k < 3; k++) {
        i[k] = b->amp_a * cos(th_e - k * two_pi / 3.0);
    }
    if (b->open >= 0) {
        int p1 = (b->open + 1) % 3, p2 = (b->open + 2) % 3;
        double m = (i[p1] - i[p2]) / 2.0;
        i[b->open] = 0.0;
        i[p1] = m;
        i[p2] = -m;
    }
    if (b->open_switch && i[0] > 0.0) {
        double m = (i[1] - i[2]) / 2.0;
        i[0] = 0.0;
        i[1] = m;
        i[2] = -m;
    }
    for (k = 0; k < 3; k++) {
        i[k] += b->off_a[k] + (b->noise_a > 0.0 ? b->noise_a * gauss(b) : 0.0);
    }
    in.ia_cnt = cnt_of(i[0]);
    in.ib_cnt = cnt_of(i[1]);
    if (b->three_every > 0) {
        b->three = (b->n_steps++ % b->three_every) == 0;
    }
    in.ic_cnt = b->three ? cnt_of(i[2]) : 0u;
    in.three_phase = (uint16_t)b->three;
    in.theta_cnt = angle_of(b->theta_m);
    if (b->jump_counts != 0) {
        in.theta_cnt = (uint16_t)((uint32_t)(in.theta_cnt + b->jump_counts) & ((1u << C.angle_bits) - 1u));
    }
    if (b->stuck) {
        in.theta_cnt = b->theta_hold;
    } else {
        b->theta_hold = in.theta_cnt;
    }
    if (b->index_loss) {
        in.theta_cnt = (uint16_t)(in.theta_cnt + (1u << C.angle_bits));
    }
    observer_step(&b->o, &C, &in, &out);
    diagrun_step(&b->d, &C, &in, &out, 1);
    b->t += ts;
    b->theta_m = fmod(b->theta_m + b->wm * ts, two_pi);
    if (b->theta_m < 0.0) {
        b->theta_m += two_pi;
    }
    b->amp_a += b->damp_a * ts;
    return out.status & 0xFFFF0000u;   /* the diagnosis' bits (16..31) */
}

/* Run for t_s seconds; returns the time from the start to the first status with `bit`
 * (-1: never) and ORs every status seen into *seen. */
static double bench_run(bench_t *b, double t_s, uint32_t bit, uint32_t *seen)
{
    double t0 = b->t, first = -1.0;
    while (b->t - t0 < t_s) {
        uint32_t st = bench_step(b);
        *seen |= st;
        if (first < 0.0 && (st & bit) != 0u) {
            first = b->t - t0;
        }
    }
    return first;
}

static double period_s(double wm) { return two_pi / (fabs(wm) * P.motor_poles / 2.0); }
static double target_s(double wm) { return fmax(period_s(wm), 0.010); }

/* --- calibration ------------------------------------------------------------------------- */

static void reseal(obs_calib_t *c)
{
    c->crc32 = crc32_ieee(c, (uint32_t)offsetof(obs_calib_t, crc32));
}

TEST(diag_calib_checks)
{
    obs_calib_t c;
    diagrun_t d;
    obs_sample_t in = { .ia_cnt = 2048, .ib_cnt = 2048, .ic_cnt = 2048, .theta_cnt = 0, .three_phase = 0 };
    obs_output_t out;
    setup();
    CHECK_EQ_INT(calib_check(&C), 0);
    c = C;
    c.version = OBS_CALIB_VERSION + 1u;
    reseal(&c);
    CHECK_EQ_INT(calib_check(&c), OBS_ST_CALIB_VERSION);   /* the version alone */
    c = C;
    c.pll_kp ^= 1;   /* one bit, CRC not updated */
    CHECK_EQ_INT(calib_check(&c), OBS_ST_CALIB_CRC);
    c = C;
    c.size = 12;
    reseal(&c);
    CHECK_EQ_INT(calib_check(&c), OBS_ST_CALIB_CRC);
    c = C;
    c.adc_bits = 20u;   /* sealed with a valid CRC, but out of range */
    reseal(&c);
    CHECK_EQ_INT(calib_check(&c), OBS_ST_CALIB_RANGE);
    c = C;
    c.adc_shift = 3u;   /* inconsistent with adc_bits */
    reseal(&c);
    CHECK_EQ_INT(calib_check(&c), OBS_ST_CALIB_RANGE);
    c = C;
    c.lin[OBS_LIN_FX].k1 = Q31_MIN;
    reseal(&c);
    CHECK_EQ_INT(calib_check(&c), OBS_ST_CALIB_RANGE);
    CHECK_EQ_INT(calib_check(NULL), OBS_ST_CALIB_CRC);

    /* A refused calibration marks every output invalid, and diag_clear cannot heal it. */
    c = C;
    c.version = 0u;
    reseal(&c);
    diagrun_init(&d, &c);
    memset(&out, 0, sizeof out);
    diagrun_step(&d, &c, &in, &out, 0);
    CHECK_EQ_INT(out.status, OBS_ST_CALIB_VERSION | OBS_ST_INVALID);
    diag_clear(&d.d);
    memset(&out, 0, sizeof out);
    diagrun_step(&d, &c, &in, &out, 0);
    CHECK_EQ_INT(out.status, OBS_ST_CALIB_VERSION | OBS_ST_INVALID);
    /* A step with another calibration than the one checked is refused too. */
    diagrun_init(&d, &C);
    memset(&out, 0, sizeof out);
    diagrun_step(&d, &c, &in, &out, 0);
    CHECK((out.status & OBS_ST_INVALID) != 0u);
}

/* --- healthy: nothing at all -------------------------------------------------------------- */

TEST(diag_healthy_is_silent)
{
    static const double wm[] = { 0.0, 5.0, 40.0, 300.0, 990.0, -150.0 };
    static const double amp[] = { 0.0, 30.0, 400.0, 850.0 };
    size_t a, w;
    int three;
    setup();
    for (three = 0; three < 2; three++) {
        for (w = 0; w < sizeof wm / sizeof wm[0]; w++) {
            for (a = 0; a < sizeof amp / sizeof amp[0]; a++) {
                bench_t b;
                uint32_t seen = 0;
                bench_init(&b, wm[w], amp[a]);
                b.three = three;
                b.noise_a = 3.0;   /* 6 LSB RMS: more than any default */
                bench_run(&b, 0.5, 0u, &seen);
                if (seen != 0u) {
                    check_fail(__FILE__, __LINE__, "wm %g amp %g three %d: status 0x%08x",
                               wm[w], amp[a], three, (unsigned)seen);
                }
            }
        }
    }
}

/* A torque change at low speed: the current ramps from 0 to 600 A within one electrical turn
 * and back. The plain mean of a phase current over a turn is then off by up to ~ramp/(2 pi)
 * ~ 95 A, far above the 20 A offset threshold: the turn is not steady, and no verdict may come
 * of it (nor an open phase from the sectors at no current). */
TEST(diag_current_ramp_is_not_an_offset)
{
    bench_t b;
    uint32_t seen = 0;
    int32_t off[3];
    setup();
    bench_init(&b, 10.0, 0.0);   /* 40 rad/s electrical: a turn in 157 ms */
    bench_run(&b, 0.5, 0u, &seen);
    b.damp_a = 600.0 / period_s(10.0);
    bench_run(&b, period_s(10.0), 0u, &seen);
    b.damp_a = -b.damp_a;   /* and down again */
    bench_run(&b, period_s(10.0), 0u, &seen);
    CHECK_EQ_INT(seen, 0);
    diag_offsets(&b.d.d, off);
    CHECK(abs(off[0]) < 33 * 20 && abs(off[1]) < 33 * 20);   /* below 20 A */
}

/* --- open phase / open switch ------------------------------------------------------------- */

/* A prepared bench, first healthy (silent for 0.4 s), then with phase ph open: the open bit
 * of that phase alone within one period; returns the bits seen while open. */
static uint32_t open_phase_case(bench_t *b, double wm, int ph)
{
    uint32_t seen = 0, bit = OBS_ST_FAULT_OPEN_A << ph;
    double lat;
    b->noise_a = 1.0;
    bench_run(b, 0.4, 0u, &seen);
    CHECK_EQ_INT(seen, 0);
    b->open = ph;
    seen = 0;
    lat = bench_run(b, 2.0 * target_s(wm), bit, &seen);
    CHECK(lat >= 0.0 && lat <= target_s(wm));
    CHECK_EQ_INT(seen & OBS_ST_FAULT_OPEN, bit);   /* the right phase only */
    return seen;
}

TEST(diag_open_phase_named_within_one_period)
{
    static const double wm[] = { 20.0, 150.0, 700.0 };
    size_t w;
    int ph, three;
    setup();
    for (three = 0; three < 2; three++) {
        for (ph = 0; ph < 3; ph++) {
            for (w = 0; w < 3; w++) {
                bench_t b;
                bench_init(&b, wm[w], 300.0);
                b.three = three;
                CHECK((open_phase_case(&b, wm[w], ph) & OBS_ST_INVALID) != 0u);
            }
        }
    }
}

/* Blocks that mix two- and three-sensor samples (the background's general loop; one in 7 with
 * three, so ic is mostly inferred): a healthy rotor stays silent, and an open phase is named
 * within one period as with either alone. */
TEST(diag_mixed_sensors_open_phase)
{
    static const double wm[] = { 20.0, 700.0 };
    size_t w;
    int ph;
    setup();
    for (ph = 0; ph < 3; ph++) {
        for (w = 0; w < 2; w++) {
            bench_t b;
            bench_init(&b, wm[w], 300.0);
            b.three_every = 7;
            (void)open_phase_case(&b, wm[w], ph);
        }
    }
}

TEST(diag_open_switch_named)
{
    bench_t b;
    uint32_t seen = 0;
    double lat;
    setup();
    bench_init(&b, 150.0, 300.0);
    bench_run(&b, 0.4, 0u, &seen);
    b.open_switch = 1;
    lat = bench_run(&b, 2.0 * target_s(150.0), OBS_ST_FAULT_OPEN_A, &seen);
    CHECK(lat >= 0.0 && lat <= target_s(150.0));
    CHECK_EQ_INT(seen & OBS_ST_FAULT_OPEN, OBS_ST_FAULT_OPEN_A);
    CHECK_EQ_INT(seen & OBS_ST_FAULT_OFFSET, 0);   /* a switch, not a sensor */
}

/* --- offset ------------------------------------------------------------------------------- */

TEST(diag_offset_detected_and_estimated)
{
    static const double amp[] = { 0.0, 200.0 };   /* also with no current: it averages out */
    size_t a;
    setup();
    for (a = 0; a < 2; a++) {
        bench_t b;
        uint32_t seen = 0;
        int32_t off[3];
        double lat, lsb = P.sensing_current_full_scale_a / 32768.0;
        bench_init(&b, 100.0, amp[a]);
        b.noise_a = 1.0;
        bench_run(&b, 0.4, 0u, &seen);
        CHECK_EQ_INT(seen, 0);
        b.off_a[1] = 40.0;   /* twice the i0 threshold (20 A), on the b sensor */
        lat = bench_run(&b, 2.0 * target_s(100.0), OBS_ST_FAULT_OFFSET, &seen);
        CHECK(lat >= 0.0 && lat <= target_s(100.0));
        CHECK_EQ_INT(seen & OBS_ST_FAULT_OPEN, 0);
        bench_run(&b, 2.0 * period_s(100.0), 0u, &seen);
        diag_offsets(&b.d.d, off);
        /* two sensors: c is inferred, so it carries -40 A */
        CHECK_NEAR(off[0] * lsb, 0.0, 1.5);
        CHECK_NEAR(off[1] * lsb, 40.0, 1.5);
        CHECK_NEAR(off[2] * lsb, -40.0, 1.5);
    }
}

TEST(diag_offset_below_threshold_is_not_a_fault)
{
    bench_t b;
    uint32_t seen = 0;
    setup();
    bench_init(&b, 100.0, 200.0);
    b.off_a[0] = 12.0;   /* below the 20 A threshold */
    bench_run(&b, 1.0, 0u, &seen);
    CHECK_EQ_INT(seen, 0);
}

/* --- per-sample detectors ------------------------------------------------------------------- */

TEST(diag_clip_two_samples_at_a_rail)
{
    diagrun_t d;
    obs_output_t out;
    obs_sample_t mid = { .ia_cnt = 2048, .ib_cnt = 2048, .ic_cnt = 0, .theta_cnt = 0, .three_phase = 0 }, rail = { .ia_cnt = 4095, .ib_cnt = 2048, .ic_cnt = 0, .theta_cnt = 0, .three_phase = 0 };
    setup();
    diagrun_init(&d, &C);
    memset(&out, 0, sizeof out);
    diagrun_step(&d, &C, &rail, &out, 0);          /* one sample: could be a real spike */
    diagrun_step(&d, &C, &mid, &out, 0);
    CHECK_EQ_INT(diag_status(&d.d), 0);
    diagrun_step(&d, &C, &rail, &out, 0);
    rail.ia_cnt = 0;                          /* the bottom rail counts too */
    diagrun_step(&d, &C, &rail, &out, 0);
    CHECK_EQ_INT(diag_status(&d.d), OBS_ST_FAULT_CLIP);   /* a rail is not an overcurrent */
}

TEST(diag_overcurrent)
{
    bench_t b;
    uint32_t seen = 0;
    double lat;
    setup();
    bench_init(&b, 100.0, 850.0);   /* below 0.9 full scale */
    bench_run(&b, 0.2, 0u, &seen);
    CHECK_EQ_INT(seen, 0);
    b.amp_a = 950.0;
    lat = bench_run(&b, 0.1, OBS_ST_FAULT_OVERCURRENT, &seen);
    /* |is| = 950 A is over the 900 A limit at once: 2 samples */
    CHECK(lat >= 0.0 && lat <= 2.5 / P.sensing_pwm_hz);
}

/* n samples of in, each with the background's run after it (as the host stub runs them). */
static void diag_steps(diagrun_t *d, const obs_sample_t *in, obs_output_t *out, int n)
{
    int k;
    for (k = 0; k < n; k++) {
        diagrun_step(d, &C, in, out, 1);
    }
}

TEST(diag_current_sum)
{
    diagrun_t d;
    obs_output_t out;
    obs_sample_t in, zero;
    /* the background's verdict reaches the status at the start of the second block after
     * its own: within 3 blocks */
    const int handoff = 3 * (int)DIAG_BLOCK;
    setup();
    diagrun_init(&d, &C);
    memset(&out, 0, sizeof out);
    /* ia + ib + ic = 70 A, just above 3 x 20 A: the leaky count latches at 8 samples */
    in.ia_cnt = cnt_of(300.0);
    in.ib_cnt = cnt_of(-200.0);
    in.ic_cnt = cnt_of(-30.0);
    in.three_phase = 1;
    in.theta_cnt = 100;
    zero = in;
    zero.ic_cnt = cnt_of(-100.0);   /* a sum of 0 */
    diag_steps(&d, &in, &out, 7);
    diag_steps(&d, &zero, &out, 2 * handoff);   /* 7 and down again: never 8 */
    CHECK_EQ_INT(diag_status(&d.d), 0);
    diagrun_init(&d, &C);
    diag_steps(&d, &in, &out, 8);
    diag_steps(&d, &zero, &out, handoff);
    CHECK_EQ_INT(diag_status(&d.d), OBS_ST_FAULT_ISUM);
    /* 50 A is within the threshold */
    diagrun_init(&d, &C);
    in.ic_cnt = cnt_of(-50.0);
    diag_steps(&d, &in, &out, 100 + handoff);
    CHECK_EQ_INT(diag_status(&d.d), 0);
}

TEST(diag_angle_jump_index_stuck)
{
    bench_t b;
    uint32_t seen = 0;
    double lat;
    setup();
    /* a 12-count step at speed: seen on the sample it happens */
    bench_init(&b, 200.0, 100.0);
    bench_run(&b, 0.2, 0u, &seen);
    CHECK_EQ_INT(seen, 0);
    b.jump_counts = 12;
    lat = bench_run(&b, 0.01, OBS_ST_FAULT_ANGLE_JUMP, &seen);
    CHECK(lat >= 0.0 && lat <= 1.5 / P.sensing_pwm_hz);

    /* the full-speed and reverse wrap of the angle are not jumps (healthy_is_silent covers
     * them too); an encoder count past one turn is an index loss at once */
    bench_init(&b, -990.0, 100.0);
    seen = 0;
    bench_run(&b, 0.1, 0u, &seen);
    CHECK_EQ_INT(seen, 0);
    b.index_loss = 1;
    lat = bench_run(&b, 0.01, OBS_ST_FAULT_INDEX, &seen);
    CHECK(lat >= 0.0 && lat <= 1.5 / P.sensing_pwm_hz);
    CHECK_EQ_INT(seen & OBS_ST_FAULT_ANGLE_JUMP, 0);

    /* frozen at 50 rad/s with 100 A: the current vector turns against the frozen angle at
     * we = 200 rad/s electrical, and 45 degrees take (pi/4) / 200 = 3.9 ms; the test runs in
     * the background, whose verdict reaches the status word at the start of the second block
     * after the one it came in (bg_task.h): up to 3 blocks later */
    bench_init(&b, 50.0, 100.0);
    seen = 0;
    bench_run(&b, 0.2, 0u, &seen);
    b.stuck = 1;
    lat = bench_run(&b, 0.05, OBS_ST_FAULT_ANGLE_STUCK, &seen);
    CHECK(lat >= 0.0 && lat <= (two_pi / 8.0) / 200.0 + (2.0 + 3.0 * DIAG_BLOCK) / P.sensing_pwm_hz);
    CHECK(lat > (two_pi / 8.0) / 200.0);   /* not before the vector has turned by 45 degrees */
    /* at rest a still angle with current (hill hold) is just a car standing */
    bench_init(&b, 0.0, 100.0);
    seen = 0;
    bench_run(&b, 0.5, 0u, &seen);
    CHECK_EQ_INT(seen, 0);
    /* ... and so is its torque reversed from one sample to the next while the brakes hold it
     * (the plant's van at a stop: 121 A to -59 A): 180 degrees, not a turn */
    b.phase_rad = -two_pi / 4.0;
    b.amp_a = 60.0;
    bench_run(&b, 0.5, 0u, &seen);
    CHECK_EQ_INT(seen, 0);
    /* ... or a step through zero turned 60 degrees for 4 samples (a spiral, fewer than the
     * test's STUCK_SAMPLES = 8), then below imin */
    b.phase_rad = -two_pi / 4.0 + two_pi / 6.0;
    bench_run(&b, 4.0 / P.sensing_pwm_hz, 0u, &seen);
    b.amp_a = 0.0;
    bench_run(&b, 0.01, 0u, &seen);
    CHECK_EQ_INT(seen, 0);
    /* the test restarts there: a turn after them is still seen, within the latency above */
    b.amp_a = 100.0;
    bench_run(&b, 0.01, 0u, &seen);
    b.stuck = 1;
    b.wm = 50.0;
    lat = bench_run(&b, 0.05, OBS_ST_FAULT_ANGLE_STUCK, &seen);
    CHECK(lat >= 0.0 && lat <= (two_pi / 8.0) / 200.0 + (2.0 + 3.0 * DIAG_BLOCK) / P.sensing_pwm_hz);
}

/* A count past one turn is the same angle: the background (the sector visits, the offsets,
 * the stuck test) reads the logged count modulo one turn, as the interrupt does. An index loss
 * that starts while the angle is stuck (the count jumps by a turn and stands again) leaves the
 * stuck test's reference and its latency as they were, and changes nothing but its own bit
 * (and INVALID with it). */
TEST(diag_index_loss_same_background)
{
    const uint32_t own = OBS_ST_FAULT_INDEX | OBS_ST_INVALID;
    bench_t a, b;
    uint32_t seen_a = 0, seen_b = 0;
    int32_t off_a[3], off_b[3];
    double lat_a, lat_b;
    int k;
    setup();
    bench_init(&a, 50.0, 100.0);
    bench_init(&b, 50.0, 100.0);
    a.off_a[1] = b.off_a[1] = 40.0;   /* an offset fault, on the b sensor */
    (void)bench_run(&a, 0.2, 0u, &seen_a);
    (void)bench_run(&b, 0.2, 0u, &seen_b);
    a.stuck = b.stuck = 1;            /* then a stuck angle, and its index lost 2 ms in */
    (void)bench_run(&a, 0.002, 0u, &seen_a);
    (void)bench_run(&b, 0.002, 0u, &seen_b);
    b.index_loss = 1;
    lat_a = bench_run(&a, 0.05, OBS_ST_FAULT_ANGLE_STUCK, &seen_a);
    lat_b = bench_run(&b, 0.05, OBS_ST_FAULT_ANGLE_STUCK, &seen_b);
    CHECK(lat_a > 0.0);
    CHECK(lat_b == lat_a);
    CHECK_EQ_INT(seen_a & OBS_ST_FAULT_OFFSET, OBS_ST_FAULT_OFFSET);
    CHECK_EQ_INT(seen_a & OBS_ST_FAULT_INDEX, 0);
    CHECK_EQ_INT(seen_b & OBS_ST_FAULT_INDEX, OBS_ST_FAULT_INDEX);
    CHECK_EQ_INT(seen_b & ~own, seen_a & ~own);
    diag_offsets(&a.d.d, off_a);
    diag_offsets(&b.d.d, off_b);
    for (k = 0; k < 3; k++) {
        CHECK_EQ_INT(off_b[k], off_a[k]);
    }
}

TEST(diag_latch_clear_relatch)
{
    diagrun_t d;
    obs_output_t out;
    obs_sample_t rail = { .ia_cnt = 4095, .ib_cnt = 2048, .ic_cnt = 0, .theta_cnt = 0, .three_phase = 0 }, mid = { .ia_cnt = 2048, .ib_cnt = 2048, .ic_cnt = 0, .theta_cnt = 0, .three_phase = 0 };
    int k;
    setup();
    diagrun_init(&d, &C);
    for (k = 0; k < 3; k++) {
        memset(&out, 0, sizeof out);
        diagrun_step(&d, &C, &rail, &out, 0);
    }
    CHECK_EQ_INT(out.status, OBS_ST_FAULT_CLIP | OBS_ST_INVALID);
    memset(&out, 0, sizeof out);
    diagrun_step(&d, &C, &mid, &out, 0);   /* cause gone: still latched */
    CHECK_EQ_INT(out.status, OBS_ST_FAULT_CLIP | OBS_ST_INVALID);
    diag_clear(&d.d);
    memset(&out, 0, sizeof out);
    diagrun_step(&d, &C, &mid, &out, 0);
    CHECK_EQ_INT(out.status, 0);
    for (k = 0; k < 2; k++) {        /* the cause again: latched again */
        diagrun_step(&d, &C, &rail, &out, 0);
    }
    CHECK_EQ_INT(diag_status(&d.d), OBS_ST_FAULT_CLIP);
    /* bits 0..15 belong to the core: diag leaves them as they were */
    memset(&out, 0, sizeof out);
    out.status = 0xFFFFu;
    diag_clear(&d.d);
    diagrun_step(&d, &C, &mid, &out, 0);
    CHECK_EQ_INT(out.status, 0xFFFFu);
}

/* --- random and extreme inputs (make soak runs 10^8) ----------------------------------------- */

TEST(diag_soak_1e6_random_and_extreme_inputs)
{
    obs_state_t os;
    diagrun_t ds;
    props_gen_t g = { 12345u, 0u };
    uint32_t n, bad = 0, seen = 0;
    char why[256];
    setup();
    observer_init(&os, calib_accept(&C, NULL));
    diagrun_init(&ds, &C);
    for (n = 0; n < 1000000u; n++) {
        obs_sample_t in;
        obs_output_t out;
        props_sample(&g, &C, NULL, &in);
        observer_step(&os, &C, &in, &out);
        diagrun_step(&ds, &C, &in, &out, 1);
        seen |= out.status;
        if (props_check(&C, &FS, P.sensing_max_speed_radps, &in, &out, why, sizeof why) != 0 &&
            bad++ < 5u) {
            check_fail(__FILE__, __LINE__, "step %u: %s", (unsigned)n, why);
        }
        if ((n & 0xFFFFu) == 0xFFFFu) {
            diag_clear(&ds.d);
        }
        if ((n & 0x3FFFFu) == 0x3FFFFu) {
            observer_reset(&os);
        }
    }
    CHECK_EQ_INT(bad, 0);
    /* the inputs did reach the edges */
    CHECK((seen & OBS_ST_INPUT_SAT) != 0u && (seen & OBS_ST_ANGLE_JUMP) != 0u);
}

/* --- the drive-cycle scenario with injected faults (short; make faults has the full table) --- */

static int load_cycle(const char *name, cycle_t *cyc)
{
    char path[1024], err[512];
    snprintf(path, sizeof path, "%s/cycles/%s", test_shared_dir(), name);
    if (cycle_load(path, cyc, err, sizeof err) != 0) {
        check_fail(__FILE__, __LINE__, "%s", err);
        return -1;
    }
    return 0;
}

/* Zero false alarms over the first 60 s of two cycles (city and aggressive), two and three
 * currents. US06 asks for 968 A at 49.6 s (4.8 m/s^2), beyond the 900 A overcurrent limit:
 * those latches are right, and counted apart (justified) when the cycle's own current is over. */
TEST(diag_scenario_no_false_alarms)
{
    static const char *const names[] = { "udds_mps.csv", "us06_mps.csv" };
    size_t k;
    setup();
    for (k = 0; k < 2; k++) {
        cycle_t cyc;
        int tp;
        if (load_cycle(names[k], &cyc) != 0) {
            continue;
        }
        for (tp = 0; tp < 2; tp++) {
            scen_opts_t o;
            fr_result_t r;
            char err[512];
            int b;
            memset(&o, 0, sizeof o);
            fi_none(&o.fault);
            CHECK_EQ_INT(fr_run(&P, &C, &cyc, &o, tp, 0.0, 60.0, &r, err, sizeof err), 0);
            CHECK(r.samples > 1000000u);
            for (b = 0; b < 32; b++) {
                if (r.latches[b] != r.justified[b]) {
                    check_fail(__FILE__, __LINE__, "%s, three_phase %d: bit %d latched %u times, "
                               "first at %.4f s", names[k], tp, b, (unsigned)r.latches[b],
                               r.first_s[b]);
                }
            }
        }
        cycle_free(&cyc);
    }
}

/* Each fault once, in the first US06 acceleration (t = 15.5 s: 14 m/s, 1.3 m/s^2, about
 * 280 A), detected within max(one electrical period, 10 ms) of showing in the inputs. */
TEST(diag_scenario_fault_latency)
{
    cycle_t cyc;
    int k;
    setup();
    if (load_cycle("us06_mps.csv", &cyc) != 0) {
        return;
    }
    for (k = FI_NONE + 1; k < FI_N; k++) {
        scen_opts_t o;
        fr_result_t r;
        char spec[64], err[512];
        uint32_t bit = fr_expected_bit(k);
        int b = 0;
        memset(&o, 0, sizeof o);
        snprintf(spec, sizeof spec, "%s@15.513", fi_name((fi_kind_t)k));
        CHECK_EQ_INT(fi_parse(spec, &o.fault, err, sizeof err), 0);
        CHECK_EQ_INT(fr_run(&P, &C, &cyc, &o, fi_needs_three_phase((fi_kind_t)k), 14.5, 17.0, &r,
                            err, sizeof err), 0);
        while ((1u << b) != bit) {
            b++;
        }
        if (r.t_visible_s < 0.0 || r.first_s[b] < r.t_visible_s) {
            check_fail(__FILE__, __LINE__, "%s: not detected (visible %.4f, latched %.4f)", spec,
                       r.t_visible_s, r.first_s[b]);
        } else {
            double we = fabs(r.wm_visible_radps) * P.motor_poles / 2.0;
            double target = fmax(two_pi / we, 0.010), lat = r.first_s[b] - r.t_visible_s;
            if (lat > target) {
                check_fail(__FILE__, __LINE__, "%s: latency %.2f ms > target %.2f ms", spec,
                           lat * 1e3, target * 1e3);
            }
        }
    }
    cycle_free(&cyc);
}
