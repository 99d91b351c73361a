/* Fault diagnosis (diag.h); every threshold and why it is what it is: docs/faults.md.
 *
 * Formats: phase currents are int32 in Q15 of the current full scale (the ADC count scaled as
 * the observer does, i = cnt 2^adc_shift - 2^15), so |i| <= 2^15 for a measured phase and
 * <= 2^16 for a phase inferred from the other two. Angles are turn32 (2^32 = one turn, so
 * differences wrap for free), as in the observer. Every product is noted with its bound. */
#include "diag.h"

#include <stdbool.h>
#include <stddef.h>
#include "crc32.h"
#include "trig.h"

/* Persistence, in samples or in evaluations (one per sector change). */
#define CLIP_RUN      2u    /* consecutive samples with a count at a rail */
#define OC_RUN        2u    /* consecutive samples over the overcurrent limit */
#define ISUM_SCORE    8u    /* leaky count of samples with a large current sum */
#define EVAL_RUN      2u    /* consecutive sector evaluations (open phase, offset) */

/* Thresholds without a calibration field yet (docs/faults.md, "Proposed calibration
 * fields"): each is derived here from fields that exist. */
#define OC_FRAC_Q15   29491   /* overcurrent limit: 0.9 of the current full scale */
#define IMIN_Q15      983     /* open-phase and stuck tests need >= 3 % of full scale */
#define ADC_FLOOR_LSB 3u      /* current thresholds never below 3 ADC LSB (quantisation) */
#define JUMP_COUNTS   8u      /* angle second difference: 8 sensor counts ... */
#define JUMP_MIN      0x400000u   /* ... but never below 1/1024 turn (4 counts of 12 bits) */
#define REV_DIV       4u      /* one electrical turn within 1/4 s to evaluate the sectors */
#define STEADY_X      2       /* offset verdict: what the model leaves, <= 2 x the threshold */
#define ZERO_Q14      1638    /* a phase "at 0" in a sector: mean |ix| < 0.1 of the modulus */
#define ZERO_SECTORS  5u      /* open phase or switch: the phase at 0 in 5 sectors or more */

#define SECTOR_SHIFT  28u     /* sector of an electrical turn32 angle: its top 4 bits */
#define SECTOR_MASK   (DIAG_SECTORS - 1u)
#define ALL_SECTORS   0xFFFFu       /* one bit per sector */

/* Clarke and its inverse, Q31: 1/3, 1/sqrt(3), sqrt(3)/2. */
#define K_THIRD       715827883
#define K_RSQRT3      1239850262
#define K_SQRT3_2     1859775393


static uint32_t u32_max(uint32_t a, uint32_t b) { return (a > b) ? a : b; }
static int32_t i32_max(int32_t a, int32_t b) { return (a > b) ? a : b; }
static int32_t i32_abs(int32_t x) { return (x < 0) ? -x : x; }   /* |x| < 2^31 here */

/* floor(sqrt(x)), bitwise (16 rounds). */
static uint32_t isqrt32(uint32_t x)
{
    uint32_t rem = x;
    uint32_t root = 0u;
    uint32_t bit = 0x40000000u;
    while (bit > rem) {
        bit >>= 2;
    }
    while (bit != 0u) {
        if (rem >= (root + bit)) {
            rem -= root + bit;
            root = (root >> 1) + bit;
        } else {
            root >>= 1;
        }
        bit >>= 2;
    }
    return root;
}

/* --- calibration --------------------------------------------------------------------------- */

/* The fields diag and the observer's input stage rely on: the params' ranges
 * (params_keys.def) and the derived fields' definitions (calib.h). */
static uint32_t check_ranges(const obs_calib_t *c)
{
    bool bad = false;
    size_t k;
    if ((c->pwm_hz < 1000u) || (c->pwm_hz > 100000u)) { bad = true; }
    if ((c->adc_bits < 8u) || (c->adc_bits > 16u)) { bad = true; }
    if ((c->angle_bits < 8u) || (c->angle_bits > 16u)) { bad = true; }
    if ((c->pole_pairs < 1u) || (c->pole_pairs > 32u)) { bad = true; }
    if (!bad) {
        if (c->adc_shift != (16u - c->adc_bits)) { bad = true; }
        if (c->adc_rail != (((uint32_t)1u << c->adc_bits) - 2u)) { bad = true; }
        if (c->angle_shift != (32u - c->angle_bits)) { bad = true; }
    }
    if (c->i0_lim_q15 < 0) { bad = true; }
    /* a speed step of less than a quarter turn per sample, so angle differences are unique */
    if (((int64_t)c->w_max <= 0) || ((int64_t)c->w_max > 0x40000000)) { bad = true; }
    if ((c->e_jump == 0u) || (c->e_jump > 0x80000000u)) { bad = true; }
    if ((c->pll_kp <= 0) || (c->pll_ki <= 0) || (c->wm_shift > 30u)) { bad = true; }
    if ((int64_t)c->vx_lim <= 0) { bad = true; }
    /* the products of the closed forms need every coefficient above Q31_MIN */
    if ((c->tm_k_iq == Q31_MIN) || (c->tm_k_idiq == Q31_MIN)) { bad = true; }
    for (k = 0u; k < (size_t)OBS_LIN_N; k++) {
        if ((c->lin[k].k1 == Q31_MIN) || (c->lin[k].k2 == Q31_MIN)) { bad = true; }
    }
    return bad ? OBS_ST_CALIB_RANGE : 0u;
}

uint32_t diag_calib_check(const obs_calib_t *c)
{
    uint32_t st;
    if ((c != NULL) && (c->version != OBS_CALIB_VERSION)) {
        st = OBS_ST_CALIB_VERSION;
    } else if ((c == NULL) || (c->size != (uint32_t)sizeof(obs_calib_t)) ||
               (c->crc32 != crc32_ieee(c, (uint32_t)offsetof(obs_calib_t, crc32)))) {
        st = OBS_ST_CALIB_CRC;   /* no calibration at all counts as a corrupt one */
    } else {
        st = check_ranges(c);
    }
    return st;
}

/* --- init, reset, clear -------------------------------------------------------------------- */

void diag_init(diag_state_t *s, const obs_calib_t *c)
{
    s->calib = c;
    s->calib_st = diag_calib_check(c);
    s->oc_lim_q15 = 0;
    s->isum_lim_q15 = 0;
    s->imin_q15 = 0;
    s->offset_lim_q15 = 0;
    s->cnt_lim = 0u;
    s->jump_lim = 0u;
    s->rev_max = 0u;
    s->stuck_mode = 2u;
    if (s->calib_st == 0u) {
        const uint32_t floor_u = ADC_FLOOR_LSB << c->adc_shift;   /* <= 3 * 2^8 */
        const int32_t floor_q15 = (int32_t)floor_u;
        /* one sensor count in electrical turn32 (< 2^32: angle_bits >= 8, pole pairs <= 32) */
        const uint64_t count_e = ((uint64_t)1u << c->angle_shift) * c->pole_pairs;
        s->oc_lim_q15 = OC_FRAC_Q15;
        s->isum_lim_q15 = 3 * i32_max(c->i0_lim_q15, floor_q15);
        s->offset_lim_q15 = i32_max(c->i0_lim_q15, floor_q15);
        s->imin_q15 = IMIN_Q15;
        s->cnt_lim = (uint32_t)1u << c->angle_bits;
        s->jump_lim = u32_max(JUMP_COUNTS << c->angle_shift, JUMP_MIN);
        s->rev_max = c->pwm_hz / REV_DIV;
        /* While a count stands the rotor moves less than one count: the current vector may
         * turn that much against the sensor angle, so the threshold must be well above it. */
        if (count_e < 0x04000000u) {          /* < 1/64 turn (5.6 degrees): test at 45 */
            s->stuck_mode = 0u;
        } else if (count_e < 0x10000000u) {   /* < 1/16 turn: test at 90 */
            s->stuck_mode = 1u;
        } else {
            s->stuck_mode = 2u;               /* too coarse a sensor for this test */
        }
    }
    diag_reset(s);
}

void diag_reset(diag_state_t *s)
{
    uint32_t k;
    uint32_t x;
    s->latched = 0u;
    s->now = 0u;
    s->clip_run = 0u;
    s->oc_run = 0u;
    s->isum_score = 0u;
    s->angle_n = 0u;
    s->theta_prev = 0u;
    s->dtheta_prev = 0;
    s->stuck_ref = false;
    s->stuck_d = 0;
    s->stuck_q = 0;
    s->sector = 0u;
    s->dir_fwd = true;
    s->n = 0u;
    s->railed = false;
    s->sum_over = false;
    s->valid = 0u;
    s->offset_run = 0u;
    s->eval_part = 0u;
    s->open_sig = false;
    for (x = 0u; x < 3u; x++) {
        s->sum[x] = 0;
        s->sabs[x] = 0;
        s->dqsum[x] = 0;
        s->open_run[x] = 0u;
        s->offset_q15[x] = 0;
    }
    for (k = 0u; k < DIAG_SECTORS; k++) {
        diag_sector_t *e = &s->sec[k];
        for (x = 0u; x < 3u; x++) {
            e->rmean[x] = 0;
            e->rabs[x] = 0;
            e->dq0[x] = 0;
        }
        e->strong = false;
        e->sum_over = false;
        e->stamp = 0u;
    }
}

void diag_clear(diag_state_t *s)
{
    s->latched = 0u;
}

uint32_t diag_status(const diag_state_t *s)
{
    return s->latched | s->calib_st;
}

void diag_offsets(const diag_state_t *s, int32_t off_q15[3])
{
    off_q15[0] = s->offset_q15[0];
    off_q15[1] = s->offset_q15[1];
    off_q15[2] = s->offset_q15[2];
}

/* --- per-sample detectors ------------------------------------------------------------------ */

/* A count beyond the converter's range reads as its top rail, as in the observer (and is a
 * rail for CLIP), so |i| <= 2^15 for a measured phase. */
static int32_t current_q15(const obs_calib_t *c, uint16_t cnt)
{
    const uint32_t top = c->adc_rail + 1u;
    const uint32_t k = ((uint32_t)cnt > top) ? top : (uint32_t)cnt;
    const uint32_t scaled = k << c->adc_shift;   /* <= 2^16 */
    return (int32_t)scaled - 32768;
}

static bool at_rail(const obs_calib_t *c, uint16_t cnt)
{
    return ((uint32_t)cnt - 1u) >= c->adc_rail;
}

/* ADC rails, overcurrent and the three-current sum; returns true if this sample is no good
 * measurement of the phase currents (a count at a rail, or three far from summing to 0). */
static bool check_currents(diag_state_t *s, const obs_calib_t *c, const obs_sample_t *in,
                           const int32_t i[3])
{
    const bool three = in->three_phase != 0u;
    const bool rail_a = at_rail(c, in->ia_cnt);
    const bool rail_b = at_rail(c, in->ib_cnt);
    const bool rail_c = three ? at_rail(c, in->ic_cnt) : (rail_a || rail_b);
    bool over = false;
    bool sum_off = false;

    s->clip_run = (rail_a || rail_b || rail_c) ? (s->clip_run + 1u) : 0u;
    if (s->clip_run >= CLIP_RUN) {
        s->clip_run = CLIP_RUN;
        s->latched |= OBS_ST_FAULT_CLIP;
    }

    /* The Park's-vector modulus (2/3 (ia^2 + ib^2 + ic^2) > lim^2, the limit being on |is|
     * as the params' current limit is) or any one phase over. A railed phase is not a
     * measurement of the current: that sample is CLIP's, not this test's. */
    if (!(rail_a || rail_b || rail_c)) {
        const int64_t sq = ((int64_t)i[0] * i[0]) + ((int64_t)i[1] * i[1]) + ((int64_t)i[2] * i[2]);
        const int64_t lim2 = (int64_t)s->oc_lim_q15 * s->oc_lim_q15;
        if ((2 * sq) > (3 * lim2)) { over = true; }   /* < 2^36 */
        if (i32_abs(i[0]) > s->oc_lim_q15) { over = true; }
        if (i32_abs(i[1]) > s->oc_lim_q15) { over = true; }
        if (i32_abs(i[2]) > s->oc_lim_q15) { over = true; }
    }
    s->oc_run = over ? (s->oc_run + 1u) : 0u;
    if (s->oc_run >= OC_RUN) {
        s->oc_run = OC_RUN;
        s->latched |= OBS_ST_FAULT_OVERCURRENT;
    }

    /* Leaky: a wrong sensor gain gives a sum that crosses zero twice a period. */
    if (three) {
        const int32_t sum = i32_abs(i[0] + i[1] + i[2]);
        /* far off (twice the limit: a dead sensor, not an offset near the limit, which the
         * offset test is to measure) spoils the sample for the averages */
        sum_off = sum > (2 * s->isum_lim_q15);
        if (sum > s->isum_lim_q15) {
            s->sum_over = true;   /* for the sector being visited */
            s->isum_score++;
        } else if (s->isum_score > 0u) {
            s->isum_score--;
        } else {
            /* already 0 */
        }
        if (s->isum_score >= ISUM_SCORE) {
            s->isum_score = ISUM_SCORE;
            s->latched |= OBS_ST_FAULT_ISUM;
        }
    }
    return rail_a || rail_b || rail_c || sum_off;
}

/* Index and jump tests on the angle; returns the angle in turn32 and the step in *d. */
static uint32_t check_angle(diag_state_t *s, const obs_calib_t *c, const obs_sample_t *in,
                            int32_t *d)
{
    uint32_t cnt = in->theta_cnt;
    uint32_t theta;

    /* The index resets the encoder count once a turn; a count of a whole turn or more means
     * the reset did not come. The angle goes on modulo one turn. */
    if (cnt >= s->cnt_lim) {
        s->latched |= OBS_ST_FAULT_INDEX;
        cnt &= s->cnt_lim - 1u;
    }
    theta = cnt << c->angle_shift;
    *d = 0;
    if (s->angle_n > 0u) {
        *d = fx_wrap_diff(theta, s->theta_prev);
        /* Speed envelope: no step beyond max_speed Ts (+ 4 counts), the observer's e_jump. */
        if ((uint32_t)i32_abs(i32_max(*d, -Q31_MAX)) > c->e_jump) {
            s->latched |= OBS_ST_FAULT_ANGLE_JUMP;
        }
        /* Acceleration envelope: the step may change by quantisation and jitter only (any
         * drivable acceleration changes it by far less than a count per sample). */
        if (s->angle_n > 1u) {
            const int64_t d2 = (int64_t)*d - s->dtheta_prev;
            if ((d2 > (int64_t)s->jump_lim) || (d2 < -(int64_t)s->jump_lim)) {
                s->latched |= OBS_ST_FAULT_ANGLE_JUMP;
            }
        }
        s->dtheta_prev = *d;
        if (s->angle_n < 2u) {
            s->angle_n++;
        }
    } else {
        s->angle_n = 1u;
    }
    s->theta_prev = theta;
    return theta;
}

/* Clarke and Park at the sensor's electrical angle: dq0 = { id, iq, i0 }, Q15. */
static void park(uint32_t theta_e, const int32_t i[3], int32_t dq0[3])
{
    q31_t sn;
    q31_t cs;
    /* x / 3 = hi32(2x * (2^31 / 3)): |2 (2 ia - ib - ic)| < 2^19, |2 (ib - ic)| < 2^18, so
     * every factor fits 32 bits and each product is one 32 x 32 -> 64 multiply */
    const int32_t al2 = 2 * ((2 * i[0]) - i[1] - i[2]);
    const int32_t be2 = 2 * (i[1] - i[2]);
    const int32_t z2 = 2 * (i[0] + i[1] + i[2]);
    const int32_t ial = fx_hi32((int64_t)al2 * K_THIRD);
    const int32_t ibe = fx_hi32((int64_t)be2 * K_RSQRT3);
    /* 2 ial, 2 ibe < 2^18 fit 32 bits, so each product is one 32 x 32 -> 64 multiply */
    const int32_t ial2 = 2 * ial;
    const int32_t ibe2 = 2 * ibe;
    trig_sincos_q31(theta_e, &sn, &cs);
    dq0[0] = fx_hi32(((int64_t)ial2 * cs) + ((int64_t)ibe2 * sn));
    dq0[1] = fx_hi32(((int64_t)ibe2 * cs) - ((int64_t)ial2 * sn));
    dq0[2] = fx_hi32((int64_t)z2 * K_THIRD);
}

/* Stuck: while the count stands, the rotor moves less than a count, and so does the current
 * vector against the sensor's angle (it is locked to the rotor: torque needs it there). If it
 * turns further, the rotor is turning and the sensor is not. Needs current to see a vector. */
static void check_stuck(diag_state_t *s, int32_t d, bool rail, const int32_t dq0[3])
{
    const int64_t imin2 = (int64_t)s->imin_q15 * s->imin_q15;
    const int64_t mag2 = ((int64_t)dq0[0] * dq0[0]) + ((int64_t)dq0[1] * dq0[1]);
    /* a bad sample is no measurement of the current vector (CLIP's or ISUM's) */
    if ((d != 0) || rail || (mag2 < imin2) || (s->stuck_mode > 1u)) {
        s->stuck_ref = false;
    } else if (!s->stuck_ref) {
        s->stuck_ref = true;
        s->stuck_d = dq0[0];
        s->stuck_q = dq0[1];
    } else {
        /* |cross| = |i0| |i| sin, dot = |i0| |i| cos of the angle turned since (< 2^35) */
        const int64_t cross = ((int64_t)s->stuck_d * dq0[1]) - ((int64_t)s->stuck_q * dq0[0]);
        const int64_t dot = ((int64_t)s->stuck_d * dq0[0]) + ((int64_t)s->stuck_q * dq0[1]);
        const int64_t across = (cross < 0) ? -cross : cross;
        if (((s->stuck_mode == 0u) && (across > dot)) || (dot < 0)) {
            s->latched |= OBS_ST_FAULT_ANGLE_STUCK;
        }
    }
}

/* --- sector averages: open phase, open switch, offset ------------------------------------- */

/* Rotate (v0, v1) (Q15, |v| < 2^17) by the sector centre's angle, or by minus it. */
static void rotate(uint32_t k, bool inv, int32_t v0, int32_t v1, int32_t *r0, int32_t *r1)
{
    /* cos and sin of each sector's centre, round(2^31 cos, sin((k + 1/2) pi / 8)): a table, so
     * an evaluation costs no trigonometry. A wrong entry biases every offset estimate, which
     * tests/test_diag.c (diag_offset_detected_and_estimated) checks to 1.5 A. */
    static const q31_t centre_q31[DIAG_SECTORS][2] = {
        {  2106220352,   418953276 },   /*  0:  11.25 deg */
        {  1785567396,  1193077991 },   /*  1:  33.75 deg */
        {  1193077991,  1785567396 },   /*  2:  56.25 deg */
        {   418953276,  2106220352 },   /*  3:  78.75 deg */
        {  -418953276,  2106220352 },   /*  4: 101.25 deg */
        { -1193077991,  1785567396 },   /*  5: 123.75 deg */
        { -1785567396,  1193077991 },   /*  6: 146.25 deg */
        { -2106220352,   418953276 },   /*  7: 168.75 deg */
        { -2106220352,  -418953276 },   /*  8: 191.25 deg */
        { -1785567396, -1193077991 },   /*  9: 213.75 deg */
        { -1193077991, -1785567396 },   /* 10: 236.25 deg */
        {  -418953276, -2106220352 },   /* 11: 258.75 deg */
        {   418953276, -2106220352 },   /* 12: 281.25 deg */
        {  1193077991, -1785567396 },   /* 13: 303.75 deg */
        {  1785567396, -1193077991 },   /* 14: 326.25 deg */
        {  2106220352,  -418953276 },   /* 15: 348.75 deg */
    };
    const q31_t cs = centre_q31[k][0];
    const q31_t sn = inv ? -centre_q31[k][1] : centre_q31[k][1];   /* |sin| < Q31_MAX */
    const int32_t v02 = 2 * v0;   /* 2 v < 2^18: one 32 x 32 -> 64 multiply each */
    const int32_t v12 = 2 * v1;
    *r0 = fx_hi32(((int64_t)v02 * cs) - ((int64_t)v12 * sn));
    *r1 = fx_hi32(((int64_t)v02 * sn) + ((int64_t)v12 * cs));
}

/* The offsets over the last turn, when it can tell them. In the rotor frame each sector's
 * mean current is dq_k = F + R(-theta_k) o + t_k: the fundamental F, a stator-frame constant
 * o (the offset) seen from the rotor, and whatever else changed during the turn (a torque
 * transient). F is the mean of dq_k, o the mean of R(theta_k) dq_k (exact however few samples
 * a sector holds, as the dq means vary slowly). When t_k = dq_k - F - R(-theta_k) o stays
 * within STEADY_X times the offset threshold everywhere, the currents "averaged out over the
 * turn" and o is trusted (a ramp that passes this leaks at most ~1/pi of it into o); else
 * there is no verdict this time. Twice the threshold lets a turn that is half before and half
 * after a new offset of up to 3.5 thresholds (in the dq magnitude) pass, so detection takes
 * about half a turn. Returns true with s->offset_q15 set (inverse Clarke of o, plus i0). */
static bool offsets(diag_state_t *s)
{
    const int32_t lim = STEADY_X * s->offset_lim_q15;
    int32_t fd = 0;
    int32_t fq = 0;
    int32_t oa = 0;
    int32_t ob = 0;
    int32_t z = 0;
    uint32_t k;
    bool steady = true;
    for (k = 0u; k < DIAG_SECTORS; k++) {
        int32_t ra;
        int32_t rb;
        rotate(k, false, s->sec[k].dq0[0], s->sec[k].dq0[1], &ra, &rb);
        fd += s->sec[k].dq0[0];   /* 16 sectors of < 2^17: < 2^21 */
        fq += s->sec[k].dq0[1];
        oa += ra;
        ob += rb;
        z += s->sec[k].dq0[2];
    }
    fd /= (int32_t)DIAG_SECTORS;   /* means (divisions truncate: < 1 LSB) */
    fq /= (int32_t)DIAG_SECTORS;
    oa /= (int32_t)DIAG_SECTORS;
    ob /= (int32_t)DIAG_SECTORS;
    z /= (int32_t)DIAG_SECTORS;
    for (k = 0u; k < DIAG_SECTORS; k++) {
        int32_t rd;
        int32_t rq;
        rotate(k, true, oa, ob, &rd, &rq);
        if ((i32_abs(s->sec[k].dq0[0] - fd - rd) > lim) || (i32_abs(s->sec[k].dq0[1] - fq - rq) > lim)) {
            steady = false;
        }
    }
    if (steady) {
        const int32_t half_al = oa / 2;
        const int32_t ob2 = 2 * ob;
        const int32_t obe_s = fx_hi32((int64_t)ob2 * K_SQRT3_2);
        s->offset_q15[0] = oa + z;
        s->offset_q15[1] = (obe_s - half_al) + z;
        s->offset_q15[2] = (-half_al - obe_s) + z;
    }
    return steady;
}

/* The open tests need a turning current vector (a fundamental, the mean dq vector, of imin
 * at least: a DC offset alone has a modulus but no fundamental), the ratios of 12 sectors at
 * least (an open phase leaves the modulus near 0 in a few), and clean sums: with three
 * sensors a dead one reads exactly like an open phase, so a turn with any sample summing
 * beyond the ISUM limit, or ISUM standing, gives no open verdict. */
static bool open_tests_apply(const diag_state_t *s)
{
    const int64_t lim = (int64_t)DIAG_SECTORS * s->imin_q15;
    int32_t sd = 0;
    int32_t sq = 0;
    uint32_t n = 0u;
    uint32_t k;
    bool sum_over = false;
    for (k = 0u; k < DIAG_SECTORS; k++) {
        sd += s->sec[k].dq0[0];
        sq += s->sec[k].dq0[1];
        if (s->sec[k].sum_over) {
            sum_over = true;
        }
        if (s->sec[k].strong) {
            n++;
        }
    }
    return ((((int64_t)sd * sd) + ((int64_t)sq * sq)) >= (lim * lim)) && (n >= 12u) &&
           (!sum_over) && ((s->latched & OBS_ST_FAULT_ISUM) == 0u);
}

/* Phase x over the turn, the normalised average phase currents (Park's-vector method). Per
 * sector, |ix| / |is| of a healthy sinusoid is |cos| of the sector's angle, whatever the
 * amplitude does across the turn: the mean over the turn is 2/pi = 0.64 and the mean of
 * ix / |is| is 0. Open phase: the first falls to 0 (test: < 1/4). Open switch: one polarity
 * is missing, so the mean is as large as the mean of the magnitude (0.39 each in theory;
 * test: mean > 1/4 and magnitude - |mean| < 1/8). Either must also leave the phase at 0
 * (< 1/10 of |is|) in 5 sectors or more (open switch: 8, open phase: all; healthy: 2 at most,
 * near the zero crossings; a sensor offset as large as the current: 2 or 3), which keeps a
 * large offset from reading as an open switch. */
static bool open_signature(const diag_state_t *s, uint32_t x)
{
    int32_t rm = 0;   /* Q14 sums: 16 sectors of < 2^16 (|ix| <= 2 |is| for an inferred ic) */
    int32_t ra = 0;
    int32_t n = 0;
    uint32_t zero = 0u;
    uint32_t k;
    bool open = false;
    for (k = 0u; k < DIAG_SECTORS; k++) {
        const diag_sector_t *e = &s->sec[k];
        if (e->strong) {
            n++;
            rm += e->rmean[x];
            ra += e->rabs[x];
            if (e->rabs[x] < ZERO_Q14) {
                zero++;
            }
        }
    }
    {
        const int32_t one = n * 16384;   /* n sectors of ratio 1.0 (Q14) */
        const int32_t am = i32_abs(rm);
        const bool open_phase = (4 * ra) < one;
        const bool open_switch = ((4 * am) > one) && ((8 * (ra - am)) < one);
        open = (open_phase || open_switch) && (zero >= ZERO_SECTORS);
    }
    return open;
}

/* Over the last electrical turn (every sector fresh), in two parts on consecutive samples so
 * that no PWM period carries the whole cost: first the open tests ... */
static void evaluate_open(diag_state_t *s)
{
    const bool apply = open_tests_apply(s);
    uint32_t x;
    s->open_sig = false;
    for (x = 0u; x < 3u; x++) {
        if (apply && open_signature(s, x)) {
            s->open_sig = true;
            s->open_run[x]++;
            if (s->open_run[x] >= EVAL_RUN) {
                s->open_run[x] = EVAL_RUN;
                s->latched |= (OBS_ST_FAULT_OPEN_A << x);
            }
        } else {
            s->open_run[x] = 0u;
        }
    }
}

/* ... then the offsets. (A turn summing beyond the ISUM limit still gets an offset verdict:
 * with three sensors a single-sensor offset is a sum fault too, and both bits are right.) */
static void evaluate_offsets(diag_state_t *s)
{
    const bool verdict = offsets(s);
    bool offset_over = false;
    uint32_t x;
    for (x = 0u; x < 3u; x++) {
        if (i32_abs(s->offset_q15[x]) > s->offset_lim_q15) {
            offset_over = true;
        }
    }
    /* An open phase or switch shifts the means too: that is OPEN's, not an offset. A turn
     * without a verdict (not steady) leaves the count as it was. */
    if (s->open_sig) {
        s->offset_run = 0u;
    } else if (verdict) {
        if (offset_over) {
            s->offset_run++;
            if (s->offset_run >= EVAL_RUN) {
                s->offset_run = EVAL_RUN;
                s->latched |= OBS_ST_FAULT_OFFSET;
            }
        } else {
            s->offset_run = 0u;
        }
    } else {
        /* no verdict */
    }
}

static void clear_sums(diag_state_t *s)
{
    uint32_t x;
    for (x = 0u; x < 3u; x++) {
        s->sum[x] = 0;
        s->sabs[x] = 0;
        s->dqsum[x] = 0;
    }
    s->n = 0u;
    s->railed = false;
    s->sum_over = false;
}

/* End the visit of s->sector: store its averages. 32-bit divisions only (one instruction
 * on Cortex-M4; a 64-bit one is a libgcc call of ~100 cycles). */
static void close_sector(diag_state_t *s)
{
    diag_sector_t *e = &s->sec[s->sector];
    const int32_t n = (int32_t)s->n;   /* 1 .. rev_max <= 25000 */
    uint32_t x;
    int32_t mod;
    for (x = 0u; x < 3u; x++) {
        e->dq0[x] = s->dqsum[x] / n;   /* divisions truncate: < 1 LSB of Q15 */
    }
    /* The Park's-vector modulus of the visit: |mean dq|, which over 1/16 turn is the mean
     * |is| to well within 1 % (the vector turns by 22.5 degrees at most). d^2 + q^2 < 2^33, so
     * a quarter of it fits isqrt32, and twice its root is the modulus (+-1 LSB). */
    {
        const int64_t m2 = ((int64_t)e->dq0[0] * e->dq0[0]) + ((int64_t)e->dq0[1] * e->dq0[1]);
        const uint64_t m2u = (uint64_t)m2;   /* >= 0 */
        const uint64_t quarter = m2u >> 2;   /* < 2^31 */
        const uint32_t root = isqrt32((uint32_t)quarter);
        const uint32_t twice = 2u * root;     /* < 2^17 */
        mod = (int32_t)twice;
    }
    e->strong = mod >= s->imin_q15;
    for (x = 0u; x < 3u; x++) {
        /* |mean| <= 2^16, so mean * 2^14 fits 32 bits; ratios in Q14 */
        const int32_t mean = s->sum[x] / n;
        const int32_t mabs = s->sabs[x] / n;
        e->rmean[x] = e->strong ? ((mean * 16384) / mod) : 0;
        e->rabs[x] = e->strong ? ((mabs * 16384) / mod) : 0;
    }
    e->sum_over = s->sum_over;
    e->stamp = s->now;
    s->valid |= (uint32_t)1u << s->sector;
    clear_sums(s);
}

/* A sector with a bad sample (check_currents) stays invalid until visited clean. */
static void track_sectors(diag_state_t *s, uint32_t theta_e, bool rail, const int32_t i[3],
                          const int32_t dq0[3])
{
    const uint32_t sector = theta_e >> SECTOR_SHIFT;
    uint32_t x;

    if ((sector != s->sector) && (s->n > 0u)) {
        const uint32_t old = s->sector;
        const uint32_t step = (sector - old) & SECTOR_MASK;
        const bool railed = s->railed;
        uint32_t k;
        close_sector(s);
        if (railed) {
            s->valid &= ~((uint32_t)1u << old);
        }
        s->dir_fwd = step < (DIAG_SECTORS / 2u);
        /* Sectors jumped over hold an older turn: not part of this one. */
        if (s->dir_fwd) {
            for (k = 1u; k < step; k++) {
                s->valid &= ~((uint32_t)1u << ((old + k) & SECTOR_MASK));
            }
        } else {
            for (k = 1u; k < (DIAG_SECTORS - step); k++) {
                s->valid &= ~((uint32_t)1u << ((old - k) & SECTOR_MASK));
            }
        }
        for (k = 0u; k < DIAG_SECTORS; k++) {
            if ((s->now - s->sec[k].stamp) > s->rev_max) {
                s->valid &= ~((uint32_t)1u << k);
            }
        }
        if ((s->valid == ALL_SECTORS) && (s->eval_part == 0u)) {
            s->eval_part = 1u;   /* the next two samples evaluate this turn */
        }
    }
    s->sector = sector;
    if (rail) {
        s->railed = true;
    }
    for (x = 0u; x < 3u; x++) {
        /* n <= rev_max <= 25000 samples of |i|, |d|, |q| <= 2^16: the sums stay < 2^31 */
        s->sum[x] += i[x];
        s->sabs[x] += i32_abs(i[x]);
        s->dqsum[x] += dq0[x];
    }
    s->n++;
    /* Too slow for a turn within rev_max: forget everything (also keeps the sums in range
     * and the stamps unambiguous). */
    if (s->n > s->rev_max) {
        s->valid = 0u;
        clear_sums(s);
    }
}

void diag_step(diag_state_t *s, const obs_calib_t *c, const obs_sample_t *in, obs_output_t *out)
{
    if ((s->calib_st != 0u) || (c != s->calib)) {
        const uint32_t other = (c != s->calib) ? OBS_ST_CALIB_RANGE : 0u;
        out->status |= (s->calib_st | other) | OBS_ST_INVALID;
    } else {
        int32_t i[3];
        int32_t dq0[3];
        int32_t d;
        uint32_t theta_e;
        bool rail;
        s->now++;
        i[0] = current_q15(c, in->ia_cnt);
        i[1] = current_q15(c, in->ib_cnt);
        i[2] = (in->three_phase != 0u) ? current_q15(c, in->ic_cnt) : (-i[0] - i[1]);
        rail = check_currents(s, c, in, i);
        theta_e = check_angle(s, c, in, &d) * c->pole_pairs;   /* wraps: electrical turn32 */
        park(theta_e, i, dq0);
        check_stuck(s, d, rail, dq0);
        track_sectors(s, theta_e, rail, i, dq0);
        if (s->valid != ALL_SECTORS) {
            s->eval_part = 0u;   /* the turn is gone */
        } else if (s->eval_part == 1u) {
            evaluate_open(s);
            s->eval_part = 2u;
        } else if (s->eval_part == 2u) {
            evaluate_offsets(s);
            s->eval_part = 0u;
        } else {
            /* nothing due */
        }
        out->status |= s->latched;
        if (s->latched != 0u) {
            out->status |= OBS_ST_INVALID;
        }
    }
}
