/* Clarke, Park and the electrical angle of the observer core, through observer_step (the only
 * way in), against double evaluations of EQUATIONS.md (1) written here. Tolerances in LSB of
 * Q15 (1 LSB = I_fs / 32768); each says where it comes from. */
#include "check.h"
#include "calibgen.h"
#include "observer.h"

#include <math.h>
#include <string.h>

#define TWO_PI 6.283185307179586
#define SQRT3 1.7320508075688772

/* Park's error against the exact transform of the same counts: sin/cos err <= 9.4e-6
 * (trig.h) times |i_alpha| + |i_beta| <= 2.2 gives 0.7 LSB; i_alpha (three currents) and
 * i_beta are truncated to Q17 first (< 0.25 LSB each, times |cos| + |sin| <= 1.42: 0.36); the
 * result is rounded (0.5 LSB). */
#define PARK_TOL_LSB 1.6

typedef struct {
    params_t p;
    obs_calib_t c;
    obs_scales_t fs;
    obs_state_t s;
} rig_t;

/* Defaults with a 16-bit ADC (so that a current is nearly exact in counts), `poles` poles. */
static void rig_init(rig_t *r, double adc_bits, double poles)
{
    char err[256];
    params_defaults(&r->p);
    r->p.sensing_adc_bits = adc_bits;
    r->p.motor_poles = poles;
    CHECK_EQ_INT(calibgen_build(&r->p, &r->c, &r->fs, err, sizeof err), 0);
    observer_init(&r->s, calib_accept(&r->c, NULL));
}

/* Amperes to an ADC count, clamped to the converter. */
static uint16_t count_of(const rig_t *r, double i_a)
{
    double half = ldexp(1.0, (int)r->p.sensing_adc_bits - 1);
    double k = floor(i_a / r->p.sensing_current_full_scale_a * half + half + 0.5);
    return (uint16_t)fmin(fmax(k, 0.0), 2.0 * half - 1.0);
}
static double amps_of(const rig_t *r, uint16_t cnt)
{
    double half = ldexp(1.0, (int)r->p.sensing_adc_bits - 1);
    return (cnt - half) / half * r->p.sensing_current_full_scale_a;
}

static void step(rig_t *r, uint16_t ia, uint16_t ib, uint16_t ic, int three, uint16_t theta, obs_output_t *o)
{
    obs_sample_t in;
    in.ia_cnt = ia;
    in.ib_cnt = ib;
    in.ic_cnt = ic;
    in.theta_cnt = theta;
    in.three_phase = (uint16_t)three;
    observer_step(&r->s, &r->c, &in, o);
}

/* The electrical angle of a sensor count, exactly: (P/2) (cnt + 1/2) modulo one turn (a count
 * stands for the centre of its cell, docs/observer.md). */
static double theta_e_of(const rig_t *r, uint16_t theta)
{
    unsigned long turn = 1ul << (unsigned)r->p.sensing_angle_bits;
    unsigned long pp = (unsigned long)(r->p.motor_poles / 2.0);
    return TWO_PI * (double)((pp * (2ul * theta + 1ul)) % (2ul * turn)) / (2.0 * (double)turn);
}

/* x limited to [-I_fs, I_fs) as docs/observer.md says, at the resolution of `bits` (17 for
 * i_alpha and i_beta, 15 for id and iq); *sat records a limit, *margin the smallest distance
 * of any value to the limit. */
static double lim1(double x, double i_fs, int bits, int *sat, double *margin)
{
    double hi = i_fs * (1.0 - ldexp(1.0, -bits));
    if (x > hi || x < -i_fs) {
        *sat = 1;
    }
    *margin = fmin(*margin, fabs(fabs(x) - i_fs));
    return x > hi ? hi : (x < -i_fs ? -i_fs : x);
}

/* EQUATIONS.md (1) on the counts, with the limits of docs/observer.md step 1. */
static void park_double(const rig_t *r, uint16_t a, uint16_t b, uint16_t cc, int three, uint16_t theta,
                        double *id, double *iq, int *sat)
{
    double ia = amps_of(r, a), ib = amps_of(r, b), ic = amps_of(r, cc), al, be, th, i_fs, margin = 1e300;
    i_fs = r->p.sensing_current_full_scale_a;
    *sat = 0;
    if (three) {
        al = (2.0 * ia - ib - ic) / 3.0;
        be = (ib - ic) / SQRT3;
    } else {
        al = ia;
        be = (ia + 2.0 * ib) / SQRT3;
    }
    al = lim1(al, i_fs, 17, sat, &margin);
    be = lim1(be, i_fs, 17, sat, &margin);
    th = theta_e_of(r, theta);
    *id = lim1(al * cos(th) + be * sin(th), i_fs, 15, sat, &margin);
    *iq = lim1(-al * sin(th) + be * cos(th), i_fs, 15, sat, &margin);
    if (margin < 2.0 * i_fs / 32768.0) {
        *sat = -1;   /* within rounding of a limit: either reading is right */
    }
}

static double lsb_of(const rig_t *r) { return r->p.sensing_current_full_scale_a / 32768.0; }

/* Random counts away from the rails and random angles, two and three currents. */
TEST(transforms_park_matches_double)
{
    rig_t r;
    unsigned k, x = 777u;
    double worst = 0.0;
    rig_init(&r, 16.0, 8.0);
    for (k = 0; k < 200000u; k++) {
        obs_output_t o;
        uint16_t a, b, cc, th;
        double id, iq;
        int three = (int)(k & 1u), sat;
        x = x * 1103515245u + 12345u;
        a = (uint16_t)(1u + (x >> 16) % 65534u);
        x = x * 1103515245u + 12345u;
        b = (uint16_t)(1u + (x >> 16) % 65534u);
        x = x * 1103515245u + 12345u;
        cc = (uint16_t)(1u + (x >> 16) % 65534u);
        th = (uint16_t)(x & 4095u);
        step(&r, a, b, cc, three, th, &o);
        park_double(&r, a, b, cc, three, th, &id, &iq, &sat);
        worst = fmax(worst, fmax(fabs(o.id_q15 * lsb_of(&r) - id), fabs(o.iq_q15 * lsb_of(&r) - iq)) / lsb_of(&r));
        if (sat >= 0 && ((o.status & OBS_ST_INPUT_SAT) != 0) != (sat != 0)) {
            CHECK_EQ_INT((o.status & OBS_ST_INPUT_SAT) != 0, sat);
        }
    }
    CHECK(worst <= PARK_TOL_LSB);
    printf("note: Clarke+Park max error %.3f LSB of Q15 (bound %.1f)\n", worst, PARK_TOL_LSB);
}

/* CMSIS-DSP's Q31 Clarke wraps for |ib| > 0.866 FS: here i_beta saturates. */
TEST(transforms_clarke_saturates_not_wraps)
{
    rig_t r;
    static const double ib_fs[] = { 0.87, 0.9, 0.95, 0.999, -0.87, -0.9, -0.95, -0.999 };
    size_t k;
    rig_init(&r, 16.0, 8.0);
    for (k = 0; k < sizeof ib_fs / sizeof ib_fs[0]; k++) {
        double i_fs = r.p.sensing_current_full_scale_a, id, iq;
        uint16_t a = count_of(&r, 0.2 * i_fs * (ib_fs[k] > 0 ? 1 : -1)), b = count_of(&r, ib_fs[k] * i_fs);
        uint16_t th;
        int sat;
        for (th = 0; th < 4096u; th += 97u) {
            obs_output_t o;
            step(&r, a, b, 0, 0, th, &o);
            park_double(&r, a, b, 0, 0, th, &id, &iq, &sat);
            CHECK(sat != 0);
            CHECK((o.status & OBS_ST_INPUT_SAT) != 0);
            CHECK_NEAR(o.id_q15 * lsb_of(&r), id, PARK_TOL_LSB * lsb_of(&r));
            CHECK_NEAR(o.iq_q15 * lsb_of(&r), iq, PARK_TOL_LSB * lsb_of(&r));
        }
    }
}

/* CMSIS-DSP's Park wraps at alpha = cos = -1: here id saturates at +1 - 2^-15. */
TEST(transforms_park_saturates_at_alpha_cos_minus_one)
{
    rig_t r;
    obs_output_t o;
    uint16_t mid = 32768u, half_turn_e = 2048u / 4u;   /* theta_e = pi + 4 half counts, 4 pole pairs */
    double d = TWO_PI * 4.0 * 0.5 / 4096.0;            /* those 4 half counts: 3.1e-3 rad */
    rig_init(&r, 16.0, 8.0);
    /* i_alpha = ia = -FS (count 0, a rail), i_beta = (ia + 2 ib)/sqrt3 with ib = +FS/2 -> 0:
     * id = FS cos(d) = 32767.85 LSB, rounded to 32768, saturated */
    step(&r, 0, (uint16_t)(mid + 16384u), 0, 0, half_turn_e, &o);
    CHECK_EQ_INT(o.id_q15, 32767);
    CHECK((o.status & OBS_ST_INPUT_SAT) != 0);
    step(&r, 0, (uint16_t)(mid + 16384u), 0, 0, 0, &o);   /* theta_e = d: id = -FS cos(d) */
    CHECK_EQ_INT(o.id_q15, -32768);
    CHECK_NEAR(o.iq_q15, 32768.0 * sin(d), 1.0);
    /* three currents: i_alpha = (2 ia - ib - ic)/3 = -4/3 FS saturates to -1 first */
    step(&r, 0, 65535u, 65535u, 1, half_turn_e, &o);
    CHECK_EQ_INT(o.id_q15, 32767);
    CHECK((o.status & OBS_ST_INPUT_SAT) != 0);
}

/* theta_e = (P/2) theta_m wraps exactly for every even pole count: a current vector placed at
 * the expected electrical angle reads as pure id. The vector is 0.5 FS; the 16-bit ADC rounds
 * each phase by 0.5 LSB, which moves id and iq by at most 1.1 LSB (|(1, 2/sqrt3)| / 2 ... plus
 * the Park bound). */
TEST(transforms_theta_e_every_pole_count)
{
    double poles;
    for (poles = 2.0; poles <= 64.0; poles += 2.0) {
        rig_t r;
        unsigned k;
        rig_init(&r, 16.0, poles);
        for (k = 0; k < 64u; k++) {
            obs_output_t o;
            uint16_t th = (uint16_t)((k * 2654435761u) >> 20);
            double amp = 0.5 * r.p.sensing_current_full_scale_a, te = theta_e_of(&r, th);
            step(&r, count_of(&r, amp * cos(te)), count_of(&r, amp * cos(te - TWO_PI / 3.0)), 0, 0, th, &o);
            CHECK_NEAR(o.id_q15 * lsb_of(&r), amp, (PARK_TOL_LSB + 1.1) * lsb_of(&r));
            CHECK_NEAR(o.iq_q15 * lsb_of(&r), 0.0, (PARK_TOL_LSB + 1.1) * lsb_of(&r));
        }
    }
}

/* id, iq are invariant to adding the same offset to theta_e and rotating the current vector by
 * it; and a vector fixed in the rotor frame reads constant id, iq at any speed. Both compare
 * with the exact (unquantised) vector, so the tolerance is the ADC rounding (1.1 LSB, above)
 * plus the Park bound, on each reading. */
static void check_rotor_frame(rig_t *r, double id0, double iq0, double w_e_counts_per_sample, unsigned n)
{
    unsigned k;
    double pos = 0.0, tol = (PARK_TOL_LSB + 1.1) * lsb_of(r), worst = 0.0;
    for (k = 0; k < n; k++) {
        obs_output_t o;
        uint16_t th = (uint16_t)((unsigned long)floor(pos) % 4096ul);
        double te = theta_e_of(r, th);
        /* the phase currents of (id0, iq0) at te, inverse of (1) */
        double al = id0 * cos(te) - iq0 * sin(te), be = id0 * sin(te) + iq0 * cos(te);
        double ia = al, ib = -0.5 * al + SQRT3 / 2.0 * be;
        step(r, count_of(r, ia), count_of(r, ib), 0, 0, th, &o);
        worst = fmax(worst, fmax(fabs(o.id_q15 * lsb_of(r) - id0), fabs(o.iq_q15 * lsb_of(r) - iq0)));
        pos += w_e_counts_per_sample;
    }
    CHECK(worst <= tol);
}

TEST(transforms_rotation_invariance)
{
    rig_t r;
    unsigned k;
    rig_init(&r, 16.0, 8.0);
    for (k = 0; k < 50u; k++) {
        double amp = r.p.sensing_current_full_scale_a * (0.1 + 0.018 * k), ang = 0.37 * k;
        /* every sensor count: each is a different offset of theta_e */
        check_rotor_frame(&r, amp * cos(ang), amp * sin(ang), 1.0, 4096u);
    }
}

TEST(transforms_constant_rotor_current_any_speed)
{
    rig_t r;
    static const double counts_per_sample[] = { 0.0, 0.01, 0.3, 1.7, 13.0, 26.1, 31.9 };
    size_t k;
    rig_init(&r, 16.0, 8.0);
    for (k = 0; k < sizeof counts_per_sample / sizeof counts_per_sample[0]; k++) {
        check_rotor_frame(&r, 300.0, -650.0, counts_per_sample[k], 20000u);
        check_rotor_frame(&r, -700.0, 200.0, counts_per_sample[k], 20000u);
    }
}

/* Three currents: Clarke drops i0 = (ia + ib + ic)/3 (EQUATIONS.md (1)): a common current on
 * every phase, inside the range, leaves id and iq as they were to the Park bound, and sets no
 * status bit (the zero-sequence current is the diagnosis' current sum, docs/faults.md, not the
 * observer's); id and iq match the double form (transforms_park_matches_double too). */
TEST(transforms_zero_sequence)
{
    rig_t r;
    obs_output_t o0, o;
    static const double common_a[] = { 30.0, -30.0, 150.0, -150.0 };
    size_t k;
    rig_init(&r, 16.0, 8.0);
    step(&r, count_of(&r, 400.0), count_of(&r, -150.0), count_of(&r, -250.0), 1, 100, &o0);
    CHECK((o0.status & (OBS_ST_INPUT_SAT | 0x10u)) == 0);
    for (k = 0; k < sizeof common_a / sizeof common_a[0]; k++) {
        double id, iq, i0 = common_a[k];
        int sat;
        uint16_t a = count_of(&r, 400.0 + i0), b = count_of(&r, -150.0 + i0), cc = count_of(&r, -250.0 + i0);
        step(&r, a, b, cc, 1, 100, &o);
        park_double(&r, a, b, cc, 1, 100, &id, &iq, &sat);
        CHECK((o.status & (OBS_ST_INPUT_SAT | 0x10u)) == 0);   /* bit 4: once I0_NONZERO */
        CHECK_NEAR(o.id_q15, o0.id_q15, 2.0);
        CHECK_NEAR(o.iq_q15, o0.iq_q15, 2.0);
        CHECK_NEAR(o.id_q15 * lsb_of(&r), id, PARK_TOL_LSB * lsb_of(&r));
        CHECK_NEAR(o.iq_q15 * lsb_of(&r), iq, PARK_TOL_LSB * lsb_of(&r));
    }
}

/* A count at a rail, or above the converter's range, sets INPUT_SAT; one above the range is
 * read as it is (docs/observer.md step 1): id and iq are the double Clarke + Park of its
 * current, beyond full scale, with the limits of i_alpha, i_beta, id and iq. 12-bit ADC as in
 * the defaults. */
TEST(transforms_adc_rails)
{
    rig_t r;
    obs_output_t o1, o2;
    rig_init(&r, 12.0, 8.0);
    step(&r, 2048, 2048, 2048, 0, 0, &o1);
    CHECK((o1.status & OBS_ST_INPUT_SAT) == 0);
    step(&r, 0, 2048, 2048, 0, 0, &o1);
    CHECK((o1.status & OBS_ST_INPUT_SAT) != 0);
    step(&r, 2048, 4095, 2048, 0, 0, &o1);
    CHECK((o1.status & OBS_ST_INPUT_SAT) != 0);
    step(&r, 2048, 2048, 4095, 1, 0, &o1);
    CHECK((o1.status & OBS_ST_INPUT_SAT) != 0);
    step(&r, 2048, 2048, 4095, 0, 0, &o1);    /* ic unused with two currents */
    CHECK((o1.status & OBS_ST_INPUT_SAT) == 0);
    {
        static const uint16_t beyond[][3] = { { 3000, 65535, 2048 }, { 5000, 2048, 2048 },
                                              { 2048, 2048, 4096 }, { 65535, 65535, 65535 },
                                              { 4096, 1, 4094 } };
        size_t k;
        uint16_t th;
        for (k = 0; k < sizeof beyond / sizeof beyond[0]; k++) {
            for (th = 0; th < 4096u; th += 61u) {
                int three, sat;
                for (three = 0; three < 2; three++) {
                    double id, iq;
                    const uint16_t *n = beyond[k];
                    step(&r, n[0], n[1], n[2], three, th, &o2);
                    park_double(&r, n[0], n[1], n[2], three, th, &id, &iq, &sat);
                    /* ic only counts with three currents */
                    CHECK(((o2.status & OBS_ST_INPUT_SAT) != 0) == (three || n[0] > 4095u || n[1] > 4095u));
                    CHECK_NEAR(o2.id_q15 * lsb_of(&r), id, PARK_TOL_LSB * lsb_of(&r));
                    CHECK_NEAR(o2.iq_q15 * lsb_of(&r), iq, PARK_TOL_LSB * lsb_of(&r));
                }
            }
        }
    }
}
