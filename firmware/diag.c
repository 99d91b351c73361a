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
#define ZERO_Q15      3277    /* a phase "at 0" in a sector: mean |ix| < 0.1 of the modulus */
#define ZERO_SECTORS  5u      /* open phase or switch: the phase at 0 in 5 sectors or more */

#define SECTOR_SHIFT  28u     /* sector of an electrical turn32 angle: its top 4 bits */
#define SECTOR_MASK   (DIAG_SECTORS - 1u)
#define SECTOR_HALF   0x08000000u   /* half a sector, turn32: the centre of sector k */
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
    s->ssq = 0u;
    s->valid = 0u;
    s->offset_run = 0u;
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
    /* |2 ia - ib - ic| < 2^18, |ib - ic| < 2^17: the products are < 2^50 */
    const int32_t ial = fx_hi32((int64_t)((2 * i[0]) - i[1] - i[2]) * (2 * (int64_t)K_THIRD));
    const int32_t ibe = fx_hi32((int64_t)(i[1] - i[2]) * (2 * (int64_t)K_RSQRT3));
    trig_sincos_q31(theta_e, &sn, &cs);
    dq0[0] = fx_hi32(((int64_t)ial * (2 * (int64_t)cs)) + ((int64_t)ibe * (2 * (int64_t)sn)));
    dq0[1] = fx_hi32(((int64_t)ibe * (2 * (int64_t)cs)) - ((int64_t)ial * (2 * (int64_t)sn)));
    dq0[2] = fx_hi32((int64_t)(i[0] + i[1] + i[2]) * (2 * (int64_t)K_THIRD));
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

/* Rotate v (Q15, |v| < 2^17) by the sector centre's angle, or by minus it (inv != 0). */
static void rotate(uint32_t k, bool inv, const int32_t v[2], int32_t out[2])
{
    q31_t sn;
    q31_t cs;
    trig_sincos_q31((k << SECTOR_SHIFT) + SECTOR_HALF, &sn, &cs);
    if (inv) {
        sn = -sn;   /* |sn| <= Q31_MAX: no overflow */
    }
    out[0] = fx_hi32(((int64_t)v[0] * (2 * (int64_t)cs)) - ((int64_t)v[1] * (2 * (int64_t)sn)));
    out[1] = fx_hi32(((int64_t)v[0] * (2 * (int64_t)sn)) + ((int64_t)v[1] * (2 * (int64_t)cs)));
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
 * about half a turn. Returns 1 with s->offset_q15 set (inverse Clarke of o, plus i0), or 0. */
static bool offsets(diag_state_t *s)
{
    int32_t f[2] = { 0, 0 };
    int32_t o[2] = { 0, 0 };
    int32_t z = 0;
    uint32_t k;
    bool steady = true;
    for (k = 0u; k < DIAG_SECTORS; k++) {
        int32_t st[2];
        rotate(k, false, s->sec[k].dq0, st);
        f[0] += s->sec[k].dq0[0];   /* 16 sectors of < 2^17: < 2^21 */
        f[1] += s->sec[k].dq0[1];
        o[0] += st[0];
        o[1] += st[1];
        z += s->sec[k].dq0[2];
    }
    f[0] /= (int32_t)DIAG_SECTORS;   /* means (divisions truncate: < 1 LSB) */
    f[1] /= (int32_t)DIAG_SECTORS;
    o[0] /= (int32_t)DIAG_SECTORS;
    o[1] /= (int32_t)DIAG_SECTORS;
    z /= (int32_t)DIAG_SECTORS;
    for (k = 0u; k < DIAG_SECTORS; k++) {
        int32_t ro[2];
        rotate(k, true, o, ro);
        if ((i32_abs(s->sec[k].dq0[0] - f[0] - ro[0]) > (STEADY_X * s->offset_lim_q15)) ||
            (i32_abs(s->sec[k].dq0[1] - f[1] - ro[1]) > (STEADY_X * s->offset_lim_q15))) {
            steady = false;
        }
    }
    if (steady) {
        const int32_t half_al = o[0] / 2;
        const int32_t obe_s = fx_hi32((int64_t)o[1] * (2 * (int64_t)K_SQRT3_2));
        s->offset_q15[0] = o[0] + z;
        s->offset_q15[1] = (obe_s - half_al) + z;
        s->offset_q15[2] = (-half_al - obe_s) + z;
    }
    return steady;
}

/* Over the last electrical turn (every sector fresh): the normalised average phase currents
 * (Park's-vector method), and the offsets. */
static void evaluate(diag_state_t *s)
{
    /* ratio sums: 16 sectors of < 2^17 (|ix| <= 2^16 over a modulus >= |ix| / sqrt(2)) */
    int32_t rmean[3] = { 0, 0, 0 };
    int32_t rabs[3] = { 0, 0, 0 };
    int32_t sd = 0;
    int32_t sq = 0;
    int32_t n = 0;
    uint32_t zero[3] = { 0u, 0u, 0u };   /* strong sectors where |ix| < |is| / 10 */
    bool sum_over = false;
    bool open_sig = false;
    bool offset_over = false;
    bool verdict;
    uint32_t k;
    uint32_t x;
    int64_t lim;

    for (k = 0u; k < DIAG_SECTORS; k++) {
        const diag_sector_t *e = &s->sec[k];
        sd += e->dq0[0];
        sq += e->dq0[1];
        if (e->sum_over) {
            sum_over = true;
        }
        if (e->strong) {
            n++;
            for (x = 0u; x < 3u; x++) {
                rmean[x] += e->rmean[x];
                rabs[x] += e->rabs[x];
                if (e->rabs[x] < ZERO_Q15) {
                    zero[x]++;
                }
            }
        }
    }
    /* The open tests need a turning current vector (a fundamental, the mean dq vector, of
     * imin at least: a DC offset alone has a modulus but no fundamental), and the ratios of
     * 12 sectors at least (an open phase leaves the modulus near 0 in a few). Per sector,
     * |ix| / |is| of a healthy sinusoid is |cos| of the sector's angle, whatever the
     * amplitude does across the turn: the mean over the turn is 2/pi = 0.64 and the mean of
     * ix / |is| is 0. Open phase: the first falls to 0 (test: < 1/4). Open switch: one
     * polarity is missing, so the mean is as large as the mean of the magnitude (0.39 each
     * in theory; test: mean > 1/4 and magnitude - |mean| < 1/8). Either must also leave the
     * phase at 0 for 5 sectors or more (open switch: 8, open phase: all; healthy: 2 at most,
     * near the zero crossings; a sensor offset as large as the current: 2 or 3), which keeps
     * a large offset from reading as an open switch. (With three sensors, a sample whose
     * currents do not sum to 0 spoils its sector, as a railed one does: a dead sensor reads
     * like an open phase otherwise; a turn with any sample summing beyond the ISUM limit,
     * or ISUM standing, gives no open verdict at all.) */
    lim = (int64_t)DIAG_SECTORS * s->imin_q15;
    if (((((int64_t)sd * sd) + ((int64_t)sq * sq)) >= (lim * lim)) && (n >= 12) &&
        (!sum_over) && ((s->latched & OBS_ST_FAULT_ISUM) == 0u)) {
        const int32_t one = n * 32768;   /* n sectors of ratio 1.0 */
        for (x = 0u; x < 3u; x++) {
            const int32_t am = i32_abs(rmean[x]);
            const bool open_phase = (4 * rabs[x]) < one;
            const bool open_switch = ((4 * am) > one) && ((8 * (rabs[x] - am)) < one);
            if ((open_phase || open_switch) && (zero[x] >= ZERO_SECTORS)) {
                open_sig = true;
                s->open_run[x]++;
                if (s->open_run[x] >= EVAL_RUN) {
                    s->open_run[x] = EVAL_RUN;
                    s->latched |= (OBS_ST_FAULT_OPEN_A << x);
                }
            } else {
                s->open_run[x] = 0u;
            }
        }
    } else {
        for (x = 0u; x < 3u; x++) {
            s->open_run[x] = 0u;
        }
    }
    /* a turn with currents summing beyond the ISUM limit is ISUM's to judge */
    verdict = offsets(s) && (!sum_over);
    for (x = 0u; x < 3u; x++) {
        if (i32_abs(s->offset_q15[x]) > s->offset_lim_q15) {
            offset_over = true;
        }
    }
    /* An open phase or switch shifts the means too: that is OPEN's, not an offset. A turn
     * without a verdict (not steady) leaves the count as it was. */
    if (open_sig) {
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
    s->ssq = 0u;
    s->n = 0u;
    s->railed = false;
    s->sum_over = false;
}

/* End the visit of s->sector: store its averages. */
static void close_sector(diag_state_t *s)
{
    diag_sector_t *e = &s->sec[s->sector];
    const int32_t n = (int32_t)s->n;   /* 1 .. rev_max <= 25000 */
    /* 2/3 of the mean square: <= 2/3 * 2^30 * (1 + 1 + 4) = 2^32 (inferred ic up to 2^16). */
    const uint64_t ms = (2u * s->ssq) / (3u * (uint64_t)s->n);
    const uint32_t ms32 = (ms > 0xFFFFFFFFu) ? 0xFFFFFFFFu : (uint32_t)ms;
    const uint32_t mod_u = isqrt32(ms32);   /* < 2^16 */
    const int32_t mod = (int32_t)mod_u;
    uint32_t x;
    e->strong = mod >= s->imin_q15;
    for (x = 0u; x < 3u; x++) {
        /* divisions truncate: < 1 LSB of Q15. Ratios: |mean| <= 2^16 * 2^15 / imin: fits */
        const int32_t mean = s->sum[x] / n;
        const int32_t mabs = s->sabs[x] / n;
        const int64_t dq = s->dqsum[x] / n;
        int64_t rm = 0;
        int64_t ra = 0;
        if (e->strong) {
            rm = ((int64_t)mean * 32768) / mod;
            ra = ((int64_t)mabs * 32768) / mod;
        }
        e->rmean[x] = (int32_t)rm;
        e->rabs[x] = (int32_t)ra;
        e->dq0[x] = (int32_t)dq;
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
        if (s->valid == ALL_SECTORS) {
            evaluate(s);
        }
    }
    s->sector = sector;
    if (rail) {
        s->railed = true;
    }
    for (x = 0u; x < 3u; x++) {
        /* n <= rev_max <= 25000 samples of |i| <= 2^16: the int32 sums stay < 2^31 */
        s->sum[x] += i[x];
        s->sabs[x] += i32_abs(i[x]);
        s->dqsum[x] += dq0[x];
        const int64_t sq = (int64_t)i[x] * i[x];   /* >= 0, < 2^33 */
        s->ssq += (uint64_t)sq;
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
        out->status |= s->latched;
        if (s->latched != 0u) {
            out->status |= OBS_ST_INVALID;
        }
    }
}
