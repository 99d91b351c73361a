/* Fault diagnosis (diag.h); every threshold and why it is what it is: docs/faults.md.
 *
 * Formats: phase currents are int32 in Q15 of the current full scale (the ADC count scaled as
 * the observer does, i = cnt 2^adc_shift - 2^15), so |i| <= 2^15 for a measured phase and
 * <= 2^16 for a phase inferred from the other two. Angles are turn32 (2^32 = one turn, so
 * differences wrap for free), as in the observer. Every product is noted with its bound. */
#include "diag.h"

#include <stdbool.h>
#include <stddef.h>
#include "trig.h"

/* Persistence, in samples or in evaluations (at most two a block: sector_change, diag_bg_run). */
#define CLIP_RUN      2u    /* consecutive samples with a count at a rail */
#define OC_RUN        2u    /* consecutive samples over the overcurrent limit */
#define ISUM_SCORE    8u    /* leaky count of samples with a large current sum */
#define EVAL_RUN      2u    /* consecutive turn evaluations (open phase, offset) */

/* Thresholds without a calibration field yet (docs/faults.md, "Proposed calibration
 * fields"): each is derived here from fields that exist. */
#define OC_FRAC_Q15   29491   /* overcurrent limit: 0.9 of the current full scale */
#define IMIN_Q15      983     /* open-phase and stuck tests need >= 3 % of full scale */
#define STUCK_SAMPLES 8u      /* the stuck test's turn must hold this many samples */
#define ADC_FLOOR_LSB 3u      /* current thresholds never below 3 ADC LSB (quantisation) */
#define JUMP_COUNTS   8u      /* angle second difference: 8 sensor counts ... */
#define JUMP_MIN      0x400000u   /* ... but never below 1/1024 turn (4 counts of 12 bits) */
#define REV_DIV       4u      /* one electrical turn within 1/4 s to evaluate the sectors */
#define STEADY_X      2       /* offset verdict: what the model leaves, <= 2 x the threshold */
#define IMIN_HALF     ((((uint32_t)IMIN_Q15) + 1u) / 2u)
#define STRONG_Q      (IMIN_HALF * IMIN_HALF)   /* close_sector: ceil(imin / 2)^2 */
#define ZERO_Q14      1638    /* a phase "at 0" in a sector: mean |ix| < 0.1 of the modulus */
#define ZERO_SECTORS  5u      /* open phase or switch: the phase at 0 in 5 sectors or more */

#define SECTOR_SHIFT  28u     /* sector of an electrical turn32 angle: its top 4 bits */
#define SECTOR_BITS   4u      /* DIAG_SECTORS = 2^4 */
typedef char diag_sector_bits[(DIAG_SECTORS == (1u << SECTOR_BITS)) ? 1 : -1];
#define SECTOR_MASK   (DIAG_SECTORS - 1u)
#define ALL_SECTORS   0xFFFFu       /* one bit per sector */

/* Q31: 1/3 (the zero sequence), sqrt(3)/2 (the inverse Clarke of the offsets). */
#define K_THIRD       715827883
#define K_SQRT3_2     1859775393


static uint32_t u32_max(uint32_t a, uint32_t b) { return (a > b) ? a : b; }
static int32_t i32_max(int32_t a, int32_t b) { return (a > b) ? a : b; }

/* One Newton step of y ~ Y = 2^47 / sqrt(qn), qn in [2^30, 2^32): y (3 - qn y^2 / 2^94) / 2,
 * with qn y^2 / 2^94 in Q30 (y < 2^32, so y^2 fits 64 bits and (y^2 / 2^32) qn as well). The
 * relative error e becomes about 1.5 e^2 (from below). */
static uint32_t rsqrt_step(uint32_t y, uint32_t qn)
{
    const uint64_t y2 = (uint64_t)y * y;
    const uint32_t e30 = (uint32_t)(((y2 >> 32) * qn) >> 32);   /* ~ 2^30 */
    const uint32_t f = 0xC0000000u - e30;                        /* 3 - e, Q30 */
    return (uint32_t)(((uint64_t)y * f) >> 31);
}

/* 2^32 / (2 sqrt(q)) for q in [2^16, 2^31): the reciprocal of the modulus 2 sqrt(q) that
 * close_sector's ratios divide by, without a square root or a division: q normalised by an
 * even shift to qn = q 4^k in [2^30, 2^32), 2^47 / sqrt(qn) from a table on qn's top 6 bits
 * (2^34 / sqrt(16.5 + i), within 1.6 %) and two Newton steps (within 2e-5 of the exact value,
 * at every q). Then 2^32 / (2 sqrt(q)) = (2^47 / sqrt(qn)) 2^k / 2^16. */
static int64_t recip_mod(uint32_t q)
{
    static const uint32_t rsqrt_q34[48] = {
        4229391425u, 4106774231u, 3994238453u, 3890474265u,
        3794398344u, 3705105875u, 3621834435u, 3543936417u,
        3470857714u, 3402121052u, 3337312811u, 3276072511u,
        3218084345u, 3163070302u, 3110784547u, 3061008783u,
        3013548408u, 2968229309u, 2924895168u, 2883405191u,
        2843632180u, 2805460890u, 2768786621u, 2733514014u,
        2699556000u, 2666832900u, 2635271635u, 2604805043u,
        2575371273u, 2546913259u, 2519378252u, 2492717415u,
        2466885449u, 2441840278u, 2417542755u, 2393956408u,
        2371047208u, 2348783360u, 2327135126u, 2306074646u,
        2285575798u, 2265614055u, 2246166364u, 2227211035u,
        2208727636u, 2190696905u, 2173100661u, 2155921730u,
    };
    const uint32_t sh = (uint32_t)__builtin_clz(q) & ~1u;   /* 2k: q >= 2^16, so k <= 7 */
    const uint32_t qn = q << sh;
    uint32_t y = rsqrt_q34[(qn >> 26) - 16u];
    y = rsqrt_step(y, qn);
    y = rsqrt_step(y, qn);
    y >>= 16u - (sh / 2u);
    return (int64_t)y;
}

/* An empty record (sums, counts, flags). */
static void rec_clear(diag_rec_t *r)
{
    r->ca = 0u;
    r->cb = 0u;
    r->d = 0;
    r->q = 0;
    r->n = 0u;
    r->n3 = 0u;
    r->cc3 = 0u;
    r->ab3 = 0u;
    r->sector = 0u;
    r->flags = 0u;
}

/* --- init, reset, clear -------------------------------------------------------------------- */

/* The thresholds derived from calibration c (accepted, or NULL), and c itself. */
static void derive(diag_state_t *s, const obs_calib_t *c)
{
    s->calib = c;
    s->calib_ok = s;   /* no calibration lies here: every diag_step refuses */
    s->oc_lim_q15 = 0;
    s->isum_lim_q15 = 0;
    s->imin_q15 = 0;
    s->offset_lim_q15 = 0;
    s->cnt_lim = 0u;
    s->e_lim = 0u;
    s->e_span = 0u;
    s->jump_lim = 0u;
    s->rev_max = 0u;
    s->stuck_mode = 2u;
    s->oc_sq_lim = 0;
    s->imin2 = 0;
    s->mid3 = 0u;
    s->isum_cnt = 0u;
    s->dead_cnt = 0u;
    if (c != NULL) {
        const uint32_t floor_u = ADC_FLOOR_LSB << c->adc_shift;   /* <= 3 * 2^8 */
        const int32_t floor_q15 = (int32_t)floor_u;
        /* one sensor count in electrical turn32 (< 2^32: angle_bits >= 8, pole pairs <= 32) */
        const uint64_t count_e = ((uint64_t)1u << c->angle_shift) * c->pole_pairs;
        s->calib_ok = c;
        s->oc_lim_q15 = OC_FRAC_Q15;
        s->isum_lim_q15 = 3 * i32_max(c->i0_lim_q15, floor_q15);
        s->offset_lim_q15 = i32_max(c->i0_lim_q15, floor_q15);
        s->imin_q15 = IMIN_Q15;
        s->cnt_lim = (uint32_t)1u << c->angle_bits;
        s->e_lim = c->e_jump;                   /* < 0x78000000 (checked): the span fits */
        s->e_span = (2u * c->e_jump) + 1u;
        s->jump_lim = u32_max(JUMP_COUNTS << c->angle_shift, JUMP_MIN);   /* <= 2^27 */
        s->rev_max = c->pwm_hz / REV_DIV;
        s->oc_sq_lim = (uint32_t)OC_FRAC_Q15 * (uint32_t)OC_FRAC_Q15;
        s->imin2 = (uint32_t)IMIN_Q15 * (uint32_t)IMIN_Q15;
        /* |ia + ib + ic| = |counts - mid3| 2^adc_shift, so |sum| > lim <=> |counts - mid3| >
         * floor(lim / 2^adc_shift): the same test on the counts, exactly */
        s->mid3 = 3u * ((uint32_t)1u << (c->adc_bits - 1u));
        s->isum_cnt = (uint32_t)s->isum_lim_q15 >> c->adc_shift;
        s->dead_cnt = (2u * (uint32_t)s->isum_lim_q15) >> c->adc_shift;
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
}

void diag_init(diag_state_t *s, const obs_calib_t *c, uint32_t st, const diag_pos_t *pos)
{
    derive(s, c);
    s->calib_st = st;
    s->pos = pos;
    s->latched = 0u;
    diag_reset(s);
}

void diag_set_calib(diag_state_t *s, const obs_calib_t *c)
{
    s->calib_st = 0u;   /* accepted: nothing to report of it (diag_refuse's bits go) */
    derive(s, c);
}

void diag_refuse(diag_state_t *s, uint32_t st)
{
    s->calib_ok = s;    /* no calibration lies here: every step refuses, the background rests */
    s->calib_st = st;
}

void diag_note(diag_state_t *s, uint32_t bits)
{
    s->latched = (s->latched & ~OBS_ST_CALIB_FALLBACK) | (bits & OBS_ST_CALIB_FALLBACK);
}

void diag_reset(diag_state_t *s)
{
    uint32_t k;
    uint32_t x;
    s->latched &= OBS_ST_CALIB_FALLBACK;   /* the note outlasts a restart of the detectors */
    s->clip_run = 0u;
    s->oc_run = 0u;
    s->isum_score = 0u;
    s->angle_n = 0u;
    s->jump_span = 0u;   /* every sample a detour until two are seen (check_angle) */
    s->theta_prev = 0u;
    s->dtheta_prev = 0;
    s->stuck_ref = false;
    s->stuck_d = 0;
    s->stuck_q = 0;
    s->stuck_pd = 0;
    s->stuck_pq = 0;
    s->stuck_n = 0u;
    s->run_block = 0u;
    s->isum_prior = 0u;
    s->bg_cnt = UINT32_MAX;   /* no previous sample: no count is still */
    s->valid = 0u;
    s->oldest = 0u;
    s->eval_due = false;
    s->eval_stamp = 0u;
    s->block_evals = 0u;
    s->offset_run = 0u;
    s->open_sig = false;
    rec_clear(&s->visit);
    for (x = 0u; x < 3u; x++) {
        s->open_run[x] = 0u;
        s->offset_q15[x] = 0;
        s->turn.dq0[x] = 0;
        s->turn.rmean[x] = 0;
        s->turn.rabs[x] = 0;
    }
    s->turn.rot[0] = 0;
    s->turn.rot[1] = 0;
    s->turn.counts = 0u;
    for (k = 0u; k < DIAG_SECTORS; k++) {
        diag_sector_t *e = &s->sec[k];
        for (x = 0u; x < 3u; x++) {
            e->rmean[x] = 0;
            e->rabs[x] = 0;
            e->dq0[x] = 0;
        }
        e->rot[0] = 0;
        e->rot[1] = 0;
        e->counts = 0u;
        e->stamp = 0u;
    }
}

void diag_blk_reset(diag_blk_t *b)
{
    b->rail = 0u;
    b->three = 0u;
    b->isum = 0u;
    b->res = 0u;
}

void diag_clear(diag_state_t *s)
{
    s->latched &= OBS_ST_CALIB_FALLBACK;   /* a note, not a fault to acknowledge */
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

/* --- per-sample detectors (the interrupt) ------------------------------------------------ */
/* Written for the interrupt's instruction budget (docs/faults.md, "Cost"): every test of the
 * common path is one compare, and each rare event (a rail, a latch, the first samples of the
 * angle) is a detour. */

/* A count beyond the converter's range reads as its top rail (the observer reads it as it is and
 * limits the current): that keeps |i| <= 2^15 for the bounds of the sector sums. */
static inline uint32_t clamp_cnt(const obs_calib_t *c, uint32_t cnt)
{
    const uint32_t top = c->adc_rail + 1u;
    return (cnt > top) ? top : cnt;
}

/* A persistence count: +1 while `cause` stands (latching `bit` at `run`), else 0. */
static inline void persist(diag_state_t *s, uint32_t *count, bool cause, uint32_t run,
                           uint32_t bit)
{
    uint32_t n = 0u;
    if (RARE(cause)) {
        n = *count + 1u;
        if (n >= run) {
            n = run;
            s->latched |= bit;
        }
    }
    *count = n;
}

/* Overcurrent on an unrailed sample: the Park's-vector modulus |is|, that of the observer's
 * id and iq of the same sample (m2 = id^2 + iq^2), over the limit, which is on |is| as the
 * params' current limit is. No separate test of each phase is needed: a phase current is the
 * projection of the vector on its axis, |ix| <= |is|, plus the zero sequence, which cannot
 * flow in the machine's isolated neutral (a sum that large is the sum test's sensor fault). */
static inline bool over_current(const diag_state_t *s, uint32_t m2)
{
    return m2 > s->oc_sq_lim;
}

/* x outside [-lim, lim], span = 2 lim + 1, in one add and one unsigned compare; with span 0
 * always (check_angle's first samples). */
static inline bool outside_span(int32_t x, uint32_t lim, uint32_t span)
{
    return ((uint32_t)x + lim) >= span;
}

/* The angle's first two samples (check_angle's detour while jump_span is 0): the first has no
 * step, the second a step but no change of it yet. */
static void angle_start(diag_state_t *s, int32_t step)
{
    if (s->angle_n == 0u) {
        s->angle_n = 1u;
    } else {
        if (fx_outside(step, s->e_lim)) {
            s->latched |= OBS_ST_FAULT_ANGLE_JUMP;
        }
        s->angle_n = 2u;
        s->jump_span = (2u * s->jump_lim) + 1u;
    }
}

/* Index and jump tests on the angle; e: the sample's log entry, whose count is the one read
 * (diag_step has copied it), modulo one turn after it. */
static inline void check_angle(diag_state_t *s, const obs_calib_t *c, uint32_t count,
                               diag_log_t *e)
{
    uint32_t cnt = count;
    uint32_t theta;
    int32_t step;
    int32_t d2;

    /* The index resets the encoder count once a turn; a count of a whole turn or more means
     * the reset did not come. The angle goes on modulo one turn, and so does the log's count
     * (bg_sample compares the counts as logged). */
    if (RARE(cnt >= s->cnt_lim)) {
        s->latched |= OBS_ST_FAULT_INDEX;
        cnt &= s->cnt_lim - 1u;
        e->in.theta_cnt = (uint16_t)cnt;
    }
    theta = cnt << c->angle_shift;
    /* Speed envelope: no step beyond max_speed Ts (+ 4 counts), the observer's e_jump.
     * Acceleration envelope: the step may change by quantisation and jitter only (any
     * drivable acceleration changes it by far less than a count per sample). The change is
     * taken modulo 2^32: where that wraps, one of the two steps is beyond e_jump or the
     * wrapped change still beyond 2^31 - e_jump - |step| > jump_lim (e_jump < 2^31 - 2^27,
     * checked at init; jump_lim <= 2^27), so the verdict is the same. Until two samples are
     * seen jump_span is 0: a detour to angle_start at every sample. */
    step = fx_wrap_diff(theta, s->theta_prev);
    d2 = fx_wrap_diff((uint32_t)step, (uint32_t)s->dtheta_prev);
    if (RARE(outside_span(step, s->e_lim, s->e_span) ||
             outside_span(d2, s->jump_lim, s->jump_span))) {
        if (RARE(s->angle_n < 2u)) {
            angle_start(s, step);
        } else {
            s->latched |= OBS_ST_FAULT_ANGLE_JUMP;
        }
    }
    s->dtheta_prev = step;
    s->theta_prev = theta;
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
 * a sector holds, as the dq means vary slowly); the phase offsets are the inverse Clarke of o,
 * plus the mean i0 z. */
typedef struct {
    int32_t fd, fq;   /* F */
    int32_t oa, ob;   /* o */
} turn_model_t;

static void turn_model(const diag_state_t *s, turn_model_t *m, int32_t off[3])
{
    /* the turn's sums: 16 sectors of < 2^17, < 2^21; means (floor: < 1 LSB) */
    const int32_t z = fx_asr32(s->turn.dq0[2], SECTOR_BITS);
    int32_t half_al;
    int32_t ob2;
    int32_t obe_s;
    m->fd = fx_asr32(s->turn.dq0[0], SECTOR_BITS);
    m->fq = fx_asr32(s->turn.dq0[1], SECTOR_BITS);
    m->oa = fx_asr32(s->turn.rot[0], SECTOR_BITS);
    m->ob = fx_asr32(s->turn.rot[1], SECTOR_BITS);
    half_al = fx_asr32(m->oa, 1u);
    ob2 = 2 * m->ob;
    obe_s = fx_hi32((int64_t)ob2 * K_SQRT3_2);
    off[0] = m->oa + z;
    off[1] = (obe_s - half_al) + z;
    off[2] = (-half_al - obe_s) + z;
}

/* The turn is steady when t_k = dq_k - F - R(-theta_k) o stays within STEADY_X times the
 * offset threshold everywhere: the currents "averaged out over the turn" and o is trusted (a
 * ramp that passes this leaks at most ~1/pi of it into o); else there is no verdict this
 * time. Twice the threshold lets a turn that is half before and half after a new offset of
 * up to 3.5 thresholds (in the dq magnitude) pass, so detection takes about half a turn. */
static bool turn_steady(const diag_state_t *s, const turn_model_t *m)
{
    const int32_t lim = STEADY_X * s->offset_lim_q15;
    uint32_t k;
    bool steady = true;
    /* R(-theta_k) o at the 16 sector centres from the first quarter's: a quarter turn on it is
     * (x, y) -> (y, -x) (one LSB from rotating by the table's centre there, which is the
     * quarter's exactly); the first sector off the model ends the test */
    for (k = 0u; (k < (DIAG_SECTORS / 4u)) && steady; k++) {
        int32_t r[2];
        uint32_t q;
        rotate(k, true, m->oa, m->ob, &r[0], &r[1]);
        for (q = 0u; (q < 4u) && steady; q++) {
            const diag_sector_t *e = &s->sec[k + ((DIAG_SECTORS / 4u) * q)];
            const int32_t x = r[0];
            steady = (fx_abs32(e->dq0[0] - m->fd - r[0]) <= lim) &&
                     (fx_abs32(e->dq0[1] - m->fq - r[1]) <= lim);
            r[0] = r[1];
            r[1] = -x;   /* |x| < 2^17 */
        }
    }
    return steady;
}

/* A count over the turn's sectors (DIAG_LANE_*). */
static uint32_t turn_count(const diag_turn_t *t, uint32_t lane)
{
    return (t->counts >> lane) & DIAG_LANE_MASK;
}

/* The open tests need a turning current vector (a fundamental, the mean dq vector, of imin
 * at least: a DC offset alone has a modulus but no fundamental), the ratios of 12 sectors at
 * least (an open phase leaves the modulus near 0 in a few), and clean sums: with three
 * sensors a dead one reads exactly like an open phase, so a turn with any sample summing
 * beyond the ISUM limit, or ISUM standing, gives no open verdict. */
static bool open_tests_apply(const diag_state_t *s, bool isum)
{
    const int64_t lim = (int64_t)DIAG_SECTORS * s->imin_q15;
    const int32_t sd = s->turn.dq0[0];
    const int32_t sq = s->turn.dq0[1];
    return ((((int64_t)sd * sd) + ((int64_t)sq * sq)) >= (lim * lim)) &&
           (turn_count(&s->turn, DIAG_LANE_STRONG) >= 12u) &&
           (turn_count(&s->turn, DIAG_LANE_SUM_OVER) == 0u) && (!isum);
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
    /* Q14 sums over the strong sectors: 16 of < 2^16 (|ix| <= 2 |is| for an inferred ic) */
    const int32_t rm = s->turn.rmean[x];
    const int32_t ra = s->turn.rabs[x];
    /* n sectors of ratio 1.0 (Q14) */
    const int32_t one = (int32_t)turn_count(&s->turn, DIAG_LANE_STRONG) * 16384;
    const int32_t am = fx_abs32(rm);
    const bool open_phase = (4 * ra) < one;
    const bool open_switch = ((4 * am) > one) && ((8 * (ra - am)) < one);
    return (open_phase || open_switch) &&
           (turn_count(&s->turn, DIAG_LANE_ZERO(x)) >= ZERO_SECTORS);
}

/* Over the last electrical turn (every sector fresh), in the background: first the open
 * tests ... (bits latched go to *lat) */
static void evaluate_open(diag_state_t *s, bool isum, uint32_t *lat)
{
    const bool apply = open_tests_apply(s, isum);
    uint32_t x;
    s->open_sig = false;
    for (x = 0u; x < 3u; x++) {
        if (apply && open_signature(s, x)) {
            s->open_sig = true;
            s->open_run[x]++;
            if (s->open_run[x] >= EVAL_RUN) {
                s->open_run[x] = EVAL_RUN;
                *lat |= (OBS_ST_FAULT_OPEN_A << x);
            }
        } else {
            s->open_run[x] = 0u;
        }
    }
}

/* ... then the offsets. (A turn summing beyond the ISUM limit still gets an offset verdict:
 * with three sensors a single-sensor offset is a sum fault too, and both bits are right.)
 * The steady test (turn_steady, a pass over the 16 sectors) only where its answer can change
 * the count: for an estimate within the threshold with no count standing, a steady turn and
 * an unsteady one both leave the count at 0, and the estimate is kept either way. So
 * s->offset_q15 holds the latest estimate that was steady or within the threshold. */
static void evaluate_offsets(diag_state_t *s, uint32_t *lat)
{
    turn_model_t m;
    int32_t off[3];
    bool offset_over = false;
    uint32_t x;
    turn_model(s, &m, off);
    for (x = 0u; x < 3u; x++) {
        if (fx_abs32(off[x]) > s->offset_lim_q15) {
            offset_over = true;
        }
    }
    /* An open phase or switch shifts the means too: that is OPEN's, not an offset. A turn
     * without a verdict (not steady) leaves the count as it was. */
    if (s->open_sig) {
        s->offset_run = 0u;
    } else if ((!offset_over && (s->offset_run == 0u)) || turn_steady(s, &m)) {
        for (x = 0u; x < 3u; x++) {
            s->offset_q15[x] = off[x];
        }
        if (offset_over) {
            s->offset_run++;
            if (s->offset_run >= EVAL_RUN) {
                s->offset_run = EVAL_RUN;
                *lat |= OBS_ST_FAULT_OFFSET;
            }
        } else {
            s->offset_run = 0u;
        }
    } else {
        /* no verdict */
    }
}

/* x / d by one product with r = floor(2^32 / d) (r <= 2^32, |x r| < 2^63): floor(x r / 2^32),
 * which is floor(x / d) or one below it. The background's means and ratios take one division
 * each per visit this way, not several. d >= 1; the division is a 32-bit one (the Cortex-M4's
 * udiv, not a 64-bit library call): floor((2^32 - 1) / d), one more where d divides 2^32. */
static int64_t recip(int32_t d)
{
    const uint32_t ud = (uint32_t)d;
    const uint32_t q = 0xFFFFFFFFu / ud;
    return (int64_t)q + (int64_t)(((q + 1u) * ud) == 0u);
}
static int32_t div_r(int64_t x, int64_t r)
{
    return fx_hi32(x * r);
}

/* A field of a sector replaced by its new visit's value, and the turn's sum of the field with
 * it: the old share out and the new one in, in one add (every field is below 2^18 in
 * magnitude, so the difference cannot overflow and the sum is the same). */
static inline void turn_swap(int32_t *sum, int32_t *field, int32_t now)
{
    *sum += now - *field;
    *field = now;
}

/* The zero-sequence current i0 = sum / 3, Q15, of a sum of three phase currents (|sum| <= 3
 * 2^15): hi32(2 sum * 2^31 / 3). */
static inline int32_t zero_seq(int32_t sum)
{
    const int32_t z2 = 2 * sum;
    return fx_hi32((int64_t)z2 * K_THIRD);
}

/* End the visit of s->visit.sector: store its averages (each within 1 LSB below the exact
 * quotient: close enough for tests with thresholds of tens of LSB), in place of the sector's
 * previous visit in the turn's sums (turn_swap). The visit holds sums of counts: a phase current
 * is cnt 2^adc_shift - 2^15, so its sum is the counts' sum times 2^adc_shift less n 2^15; an
 * inferred ic (two sensors) is -ia - ib, and the zero sequence is that of the three-sensor
 * samples' sums (0 without any). */
#if defined(__GNUC__)
__attribute__((noinline))   /* its frame apart from sector_change's (each <= 128 B) */
#endif
static void close_sector(diag_state_t *s, uint32_t stamp)
{
    const diag_rec_t *v = &s->visit;
    diag_sector_t *e = &s->sec[v->sector];
    diag_turn_t *t = &s->turn;
    const uint32_t sh = s->calib->adc_shift;
    /* n: 1 .. rev_max + DIAG_BLOCK <= 25020, each count < 2^16 >> sh: every count sum << sh
     * (ab3's included, < 2 n 2^16) fits 32 bits unsigned, and every current sum below is a sum
     * of n currents of |i| <= 2^16 (an inferred ic), < 2^31: as wrapped differences, exact */
    const int64_t rn = recip((int32_t)v->n);
    int32_t sum[3];
    int32_t d, q, rot0, rot1;
    int32_t z = 0;
    uint32_t counts = 0u;
    uint32_t quarter;
    uint32_t x;
    sum[0] = fx_wrap_diff(v->ca << sh, v->n << 15);
    sum[1] = fx_wrap_diff(v->cb << sh, v->n << 15);
    sum[2] = -(sum[0] + sum[1]);   /* two sensors: ic = -ia - ib */
    if (v->n3 != 0u) {
        const int32_t sab3 = fx_wrap_diff(v->ab3 << sh, v->n3 << 16);   /* ia + ib, three sensors */
        const int32_t sc3 = fx_wrap_diff(v->cc3 << sh, v->n3 << 15);    /* ic, three sensors */
        /* and ic = -ia - ib for the rest: (sa + sb) - sab3 is their ia + ib */
        sum[2] = sc3 - ((sum[0] + sum[1]) - sab3);
        z = zero_seq(div_r(sab3, rn) + div_r(sc3, rn));   /* |ia + ib + ic| <= 3 2^15 */
    }
    d = div_r(v->d, rn);
    q = div_r(v->q, rn);
    turn_swap(&t->dq0[0], &e->dq0[0], d);
    turn_swap(&t->dq0[1], &e->dq0[1], q);
    turn_swap(&t->dq0[2], &e->dq0[2], z);
    /* The Park's-vector modulus of the visit: |mean dq|, which over 1/16 turn is the mean
     * |is| to well within 1 % (the vector turns by 22.5 degrees at most). d^2 + q^2 < 2^33, so
     * a quarter of it fits 31 bits, and the modulus is twice its root. Strong (the modulus >=
     * imin) is tested on the quarter, quarter >= ceil(imin / 2)^2; the ratios of a strong
     * sector divide by the modulus through its reciprocal, recip_mod (no root taken). */
    {
        const int64_t m2 = ((int64_t)d * d) + ((int64_t)q * q);
        const uint64_t m2u = (uint64_t)m2;   /* >= 0 */
        quarter = (uint32_t)(m2u >> 2);      /* < 2^31 */
    }
    if (quarter >= STRONG_Q) {
        /* quarter >= 2^17 (imin >= 2^9 LSB), rm <= 2^32 / imin: ratios in Q14 */
        /* sum / n / |is| in Q14 = sum rn rm / 2^50, by one product with rnm = rn rm / 2^18
         * (rn <= 2^32, rm < 2^23: the product fits 64 bits; |sum| <= n 2^16, so |sum rnm| <
         * 2^62 / |is|) */
        const uint64_t rnm64 = ((uint64_t)rn * (uint64_t)recip_mod(quarter)) >> 18;
        const int64_t rnm = (int64_t)rnm64;
        counts = (uint32_t)1u << DIAG_LANE_STRONG;
        for (x = 0u; x < 3u; x++) {
            const int32_t r = div_r(sum[x], rnm);
            const int32_t ra = fx_abs32(r);
            turn_swap(&t->rmean[x], &e->rmean[x], r);
            turn_swap(&t->rabs[x], &e->rabs[x], ra);
            if (ra < ZERO_Q14) {
                counts += (uint32_t)1u << DIAG_LANE_ZERO(x);
            }
        }
    } else {
        for (x = 0u; x < 3u; x++) {   /* no ratios for a weak sector */
            turn_swap(&t->rmean[x], &e->rmean[x], 0);
            turn_swap(&t->rabs[x], &e->rabs[x], 0);
        }
    }
    if ((v->flags & DIAG_REC_SUM_OVER) != 0u) {
        counts += (uint32_t)1u << DIAG_LANE_SUM_OVER;
    }
    /* the counts' lanes never borrow: the share taken out was added before */
    t->counts = (t->counts - e->counts) + counts;
    e->counts = counts;
    rotate(v->sector, false, d, q, &rot0, &rot1);
    turn_swap(&t->rot[0], &e->rot[0], rot0);
    turn_swap(&t->rot[1], &e->rot[1], rot1);
    e->stamp = stamp;
    s->valid |= (uint32_t)1u << v->sector;
}

/* The turn after a sector change, if every sector is fresh: sectors visited longer than
 * rev_max before this change hold an older turn (a stale sector stays stale until visited
 * again, so it is enough to look when every bit stands). Then the open tests and the offsets;
 * returns the bits latched. */
static uint32_t diag_eval(diag_state_t *s, uint32_t stamp, bool isum)
{
    uint32_t lat = 0u;
    /* oldest: no valid sector's stamp is older (a stamp only grows, and a sector is valid
     * again only by a visit, which stamps it now), so while every sector is valid and oldest
     * within rev_max, each is fresh without a look at it */
    if ((s->valid == ALL_SECTORS) && ((stamp - s->oldest) > s->rev_max)) {
        uint32_t age = 0u;
        uint32_t k;
        for (k = 0u; k < DIAG_SECTORS; k++) {
            const uint32_t a = stamp - s->sec[k].stamp;
            if (a > s->rev_max) {
                s->valid &= ~((uint32_t)1u << k);   /* fresh again only at its next visit */
            } else if (a > age) {
                age = a;
            } else {
                /* younger */
            }
        }
        s->oldest = stamp - age;
    }
    if (s->valid == ALL_SECTORS) {
        evaluate_open(s, isum, &lat);
        evaluate_offsets(s, &lat);
    }
    return lat;
}

/* Whether ISUM stands for an evaluation in the background's run of a block: latched as the
 * interrupt saw it (at the block's last sample), or latched here and not handed over yet
 * (lat: the bits this run has latched so far; and the previous block's, which the interrupt
 * takes in at the start of the next block): isum_prior holds the first and the last. */
static bool isum_stands(const diag_state_t *s, uint32_t lat)
{
    const uint32_t isum = s->isum_prior | lat;
    return (isum & OBS_ST_FAULT_ISUM) != 0u;
}

/* A sample in sector `next` after the visit of another (whose samples are all in s->visit):
 * close the visit (a sector with a bad sample stays invalid until visited clean); evaluate the
 * turn if it is the block's first change (lat: the bits latched in the block so far, for
 * isum_stands), else mark it for an evaluation at the block's end (diag_bg_run) as of this
 * change; start the next visit. Returns the bits latched (returned, not stored through a
 * pointer, so that the caller's locals stay off the stack). */
#if defined(__GNUC__)
__attribute__((noinline))   /* its frame apart from the per-sample loop's (each <= 128 B) */
#endif
static uint32_t sector_change(diag_state_t *s, uint32_t next, uint32_t stamp, uint32_t lat_so_far)
{
    diag_rec_t *v = &s->visit;
    uint32_t lat = 0u;
    if (v->n > 0u) {
        const uint32_t old = v->sector;
        const uint32_t step = (next - old) & SECTOR_MASK;
        uint32_t k;
        close_sector(s, stamp);
        if ((v->flags & DIAG_REC_RAILED) != 0u) {
            s->valid &= ~((uint32_t)1u << old);
        }
        /* Sectors jumped over hold an older turn: not part of this one. */
        if (step < (DIAG_SECTORS / 2u)) {
            for (k = 1u; k < step; k++) {
                s->valid &= ~((uint32_t)1u << ((old + k) & SECTOR_MASK));
            }
        } else {
            for (k = 1u; k < (DIAG_SECTORS - step); k++) {
                s->valid &= ~((uint32_t)1u << ((old - k) & SECTOR_MASK));
            }
        }
        if (s->block_evals == 0u) {
            s->block_evals = 1u;
            lat = diag_eval(s, stamp, isum_stands(s, lat_so_far));
        } else {
            s->eval_due = true;
            s->eval_stamp = stamp;
        }
    }
    rec_clear(v);
    v->sector = next;
    return lat;
}

/* Stuck: while the count stands, the rotor moves less than a count, and so does the current
 * vector against the sensor's angle (it is locked to the rotor: torque needs it there). If it
 * turns further, the rotor is turning and the sensor is not. Needs current to see a vector;
 * a bad sample is no measurement of it (CLIP's or ISUM's). In the background, on the log, for
 * a good sample whose count is the previous one's, with a current vector (id, iq) of imin at
 * least (bg_sample); ref: the previous sample was one too, and its reference (stuck_d, stuck_q)
 * holds. Bits latched go to *lat; returns whether the reference holds for the next sample. */
static bool check_stuck(diag_state_t *s, bool ref, int32_t id, int32_t iq, uint32_t *lat)
{
    if (s->stuck_mode > 1u) {
        /* too coarse a sensor for this test */
    } else if (!ref || ((((int64_t)s->stuck_pd * id) + ((int64_t)s->stuck_pq * iq)) < 0)) {
        /* a start, or the vector reversed from one sample to the next: a torque reversed
         * through zero, not a turn (90 electrical degrees a sample: 31 400 rad/s at 20 kHz) */
        s->stuck_d = id;
        s->stuck_q = iq;
        s->stuck_n = 0u;
    } else {
        /* id, iq and the held vector are the observer's Q15 values, |x| <= 2^15: each product
         * is at most 2^30, the cross product fits signed 32 bits; the dot product may reach
         * 2^31 (64 bits). |cross| = |i0| |i| sin, dot = |i0| |i| cos of the angle turned since */
        const int32_t cross = (s->stuck_d * iq) - (s->stuck_q * id);
        const int64_t dot = ((int64_t)s->stuck_d * id) + ((int64_t)s->stuck_q * iq);
        const int64_t across = (cross < 0) ? -(int64_t)cross : (int64_t)cross;
        if (((s->stuck_mode == 0u) && (across > dot)) || (dot < 0)) {
            /* a turning rotor keeps it turned; a torque step's spiral through zero falls
             * below imin (the reference dropped) within a few samples */
            s->stuck_n++;
            if (s->stuck_n >= STUCK_SAMPLES) {
                *lat |= OBS_ST_FAULT_ANGLE_STUCK;
            }
        } else {
            s->stuck_n = 0u;
        }
    }
    s->stuck_pd = id;
    s->stuck_pq = iq;
    return s->stuck_mode <= 1u;
}

/* Three sensors, an unrailed sample (a railed phase is not a measurement: CLIP's), |sum| of
 * its currents in counts (asum 2^adc_shift = |ia + ib + ic|): the leaky count of large
 * current sums (a wrong sensor gain gives a sum that crosses zero twice a period); bits
 * latched go to *lat. */
static void current_sum(diag_state_t *s, uint32_t asum, uint32_t *lat)
{
    if (RARE(asum > s->isum_cnt)) {
        s->isum_score++;
        if (s->isum_score >= ISUM_SCORE) {
            s->isum_score = ISUM_SCORE;
            *lat |= OBS_ST_FAULT_ISUM;
        }
    } else if (RARE(s->isum_score > 0u)) {
        s->isum_score--;
    } else {
        /* already 0 */
    }
}

/* An unrailed three-sensor sample whose counts sum to abc: the current sum's count, and its
 * DIAG_REC_* flags (nonzero for a bad sample). */
static inline uint32_t sum_test(diag_state_t *s, uint32_t abc, uint32_t *lat)
{
    const uint32_t asum = (abc > s->mid3) ? (abc - s->mid3) : (s->mid3 - abc);
    uint32_t flags = 0u;
    current_sum(s, asum, lat);
    if (RARE(asum > s->isum_cnt)) {
        /* beyond the ISUM limit; twice beyond it, a dead sensor (not an offset near the
         * limit, which the offset test is to measure): a bad sample */
        flags = DIAG_REC_SUM_OVER;
        if (asum > s->dead_cnt) {
            flags |= DIAG_REC_RAILED;
        }
    }
    return flags;
}

/* A sample with a count at a rail, after its sector's visit is the current one (bg_sample adds
 * its counts as they came into the visit): the counts clamped to the rails, so that the
 * visit's sums keep their bounds (the difference added into them, modulo 2^32), and with three
 * sensors the three-sensor sums (no current sum: a railed phase is not a measurement, CLIP's);
 * a bad sample of the visit. */
#if defined(__GNUC__) && !defined(__clang__)
__attribute__((noinline, noipa))   /* off the loop (noipa: its arguments stay pointers, so the
                                      loop keeps no field of the entry live for it) */
#elif defined(__GNUC__)
__attribute__((noinline))          /* off the loop */
#endif
static void bg_railed(diag_state_t *s, const diag_log_t *e)
{
    diag_rec_t *v = &s->visit;
    const uint32_t ca = clamp_cnt(s->calib, e->in.ia_cnt);
    const uint32_t cb = clamp_cnt(s->calib, e->in.ib_cnt);
    v->ca += ca - e->in.ia_cnt;
    v->cb += cb - e->in.ib_cnt;
    if (e->in.three_phase != 0u) {
        /* < 2^16 each, n3 <= 25020 samples: < 2^32 */
        v->n3++;
        v->cc3 += clamp_cnt(s->calib, e->in.ic_cnt);
        v->ab3 += ca + cb;
    }
    v->flags |= DIAG_REC_RAILED;
}

/* What diag_bg_run's loop over a block carries from sample to sample, as locals (in
 * registers, not stored into the state at every sample): the previous angle count and sector, the
 * stuck test's reference, and the visit's sums over this block's part of it (from entry
 * `start` on; added into s->visit at a sector change and at the block's end). */
typedef struct {
    uint32_t cnt;
    uint32_t sector;
    bool stuck_ref;
    uint32_t start;
    uint32_t ca, cb;
    int32_t d, q;
    uint32_t n3, ab3, cc3;   /* diag_rec_t's, of the unrailed three-sensor samples */
} bg_loop_t;

/* Add the block's part of the visit, up to entry j, into the visit, and start a new part. */
static inline void bg_flush(diag_rec_t *v, bg_loop_t *b, uint32_t j)
{
    v->ca += b->ca;   /* modulo 2^32 (bg_railed's corrections), in range once the visit's */
    v->cb += b->cb;
    v->d += b->d;
    v->q += b->q;
    v->n += j - b->start;
    v->n3 += b->n3;
    v->ab3 += b->ab3;
    v->cc3 += b->cc3;
    b->ca = 0u;
    b->cb = 0u;
    b->d = 0;
    b->q = 0;
    b->n3 = 0u;
    b->ab3 = 0u;
    b->cc3 = 0u;
    b->start = j;
}

/* Logged sample j of the block l: a sector change first ends the visit; then the sums, the
 * odd cases (railed: the sample had a count at a rail; odd: it did, or it had three sensors)
 * and the stuck test. The angle as check_angle read it: the logged count (modulo one turn) and
 * its electrical turn32 angle, cnt kpp (kpp = pole pairs 2^angle_shift). A count that stands
 * stays in its sector: the sector is computed, and compared, only when the count moves, and the
 * stuck test looks only while it stands. n <= rev_max + DIAG_BLOCK <= 25020 samples
 * (diag_bg_run) of counts < 2^16 and |d|, |q| <= 2^15: every sum < 2^31. */
#if defined(__GNUC__)
__attribute__((always_inline))   /* into bg_block's loops, so that b stays in registers */
#endif
static inline void bg_sample(diag_state_t *s, bg_loop_t *b, const diag_log_t *l, uint32_t j,
                             uint32_t kpp, bool railed, bool odd, uint32_t *lat)
{
    const diag_log_t *const e = &l[j];
    const uint32_t cnt = e->in.theta_cnt;
    const bool still = cnt == b->cnt;
    bool bad = false;
    if (!still) {
        const uint32_t sector = (cnt * kpp) >> SECTOR_SHIFT;
        if (RARE(sector != b->sector)) {
            const uint32_t stamp = (s->run_block * DIAG_BLOCK) + j + 1u;   /* up to it */
            bg_flush(&s->visit, b, j);
            *lat |= sector_change(s, sector, stamp, *lat);
            b->sector = sector;
        }
        b->cnt = cnt;
    }
    /* into this visit (first: nothing is live across the rare calls below) */
    b->ca += e->in.ia_cnt;
    b->cb += e->in.ib_cnt;
    b->d += e->dq[0];
    b->q += e->dq[1];
    if (odd && railed) {
        bg_railed(s, e);
        bad = true;
    } else if (odd && (e->in.three_phase != 0u)) {   /* three sensors, no rail */
        const uint32_t ab = (uint32_t)e->in.ia_cnt + e->in.ib_cnt;
        const uint32_t flags = sum_test(s, ab + e->in.ic_cnt, lat);
        b->n3++;
        b->ab3 += ab;
        b->cc3 += e->in.ic_cnt;
        if (RARE(flags != 0u)) {
            s->visit.flags |= flags;
            bad = true;
        }
    } else {
        /* two sensors, no rail */
    }
    /* the stuck test: only while the count stands (else it only says not still), with a
     * current vector to see (|id|, |iq| <= 2^15: the squares' sum fits 32 bits unsigned) */
    if (RARE(still)) {
        const int32_t id = e->dq[0];
        const int32_t iq = e->dq[1];
        const int32_t id2 = id * id;
        const int32_t iq2 = iq * iq;
        const uint32_t m2 = (uint32_t)id2 + (uint32_t)iq2;
        b->stuck_ref = (m2 >= s->imin2) && !bad && check_stuck(s, b->stuck_ref, id, iq, lat);
    } else {
        b->stuck_ref = false;
    }
}

/* The samples of a block (its slot part bk) into the sector visits; returns the bits latched. */
#if defined(__GNUC__)
__attribute__((noinline))   /* its frame apart from diag_bg_run's (each <= 128 B) */
#endif
static uint32_t bg_block(diag_state_t *s, const diag_blk_t *bk)
{
    const diag_log_t *const l = bk->log;
    uint32_t j;
    const obs_calib_t *const c = s->calib;
    const uint32_t kpp = c->pole_pairs << c->angle_shift;   /* modulo 2^32 */
    uint32_t lat = 0u;
    bg_loop_t b;
    b.cnt = s->bg_cnt;
    b.sector = s->visit.sector;
    b.stuck_ref = s->stuck_ref;
    b.start = 0u;
    b.ca = 0u;
    b.cb = 0u;
    b.d = 0;
    b.q = 0;
    b.n3 = 0u;
    b.ab3 = 0u;
    b.cc3 = 0u;
    /* the same loop; without a railed or three-sensor sample, with that known */
    if ((bk->rail | bk->three) == 0u) {
        for (j = 0u; j < DIAG_BLOCK; j++) {
            bg_sample(s, &b, l, j, kpp, false, false, &lat);
        }
    } else {
        for (j = 0u; j < DIAG_BLOCK; j++) {
            bg_sample(s, &b, l, j, kpp, ((bk->rail >> j) & 1u) != 0u, true, &lat);
        }
    }
    bg_flush(&s->visit, &b, DIAG_BLOCK);
    s->bg_cnt = b.cnt;
    s->stuck_ref = b.stuck_ref;
    return lat;
}

void diag_bg_run(diag_state_t *s, uint32_t k, diag_blk_t *blk, const diag_blk_t *prev)
{
    if ((const void *)s->calib == s->calib_ok) {   /* else diag_step logged nothing */
        uint32_t lat;
        s->run_block = k;
        s->isum_prior = blk->isum | prev->res;
        s->block_evals = 0u;
        lat = bg_block(s, blk);
        if (s->eval_due) {
            /* The turn as of the block's last sector change, when it had more than one: at
             * most two evaluations a block (the first change's and this one), not one after
             * every change (up to 16 a block at speed), for less than a block more latency at
             * speed and none below one change a block. ISUM as at a change. */
            s->eval_due = false;
            lat |= diag_eval(s, s->eval_stamp, isum_stands(s, lat));
        }
        if (RARE(s->visit.n > s->rev_max)) {
            /* Too slow for a turn within rev_max: forget everything. Checked once a block,
             * so a visit holds at most rev_max + DIAG_BLOCK samples: the sums stay in range
             * and the stamps unambiguous. */
            const uint32_t sector = s->visit.sector;
            s->valid = 0u;
            rec_clear(&s->visit);
            s->visit.sector = sector;
        }
        blk->res = lat;
    }
}

/* The log entry copies the sample's five halfwords and the output's id, iq as they lie, in 16
 * bytes (diag.h). */
typedef char diag_log_counts_first[((offsetof(obs_sample_t, ia_cnt) == 0u) &&
                                    (offsetof(obs_sample_t, theta_cnt) == 6u) &&
                                    (offsetof(obs_sample_t, three_phase) == 8u) &&
                                    (offsetof(diag_counts_t, theta_cnt) == 6u) &&
                                    (offsetof(diag_counts_t, three_phase) == 8u) &&
                                    (sizeof(diag_counts_t) == 10u) &&
                                    (sizeof(diag_log_t) == 16u)) ? 1 : -1];
typedef char diag_log_dq_first[((offsetof(obs_output_t, id_q15) == 0u) &&
                                (offsetof(obs_output_t, iq_q15) == 2u)) ? 1 : -1];

void diag_step(diag_state_t *s, const obs_calib_t *c, const obs_sample_t *in, obs_output_t *out)
{
    if (RARE((const void *)c != s->calib_ok)) {
        /* refused at init: why; else another calibration than the accepted one */
        const uint32_t why = (s->calib_st != 0u) ? s->calib_st : OBS_ST_CALIB_RANGE;
        out->status |= why | OBS_ST_INVALID;
    } else {
        const diag_pos_t pos = *s->pos;
        diag_blk_t *const blk = pos.blk;
        const uint32_t phase = pos.phase;
        diag_log_t *const e = &blk->log[phase];
        /* a count at a rail (0 or 2^adc_bits - 1) or beyond: cnt - 1 >= adc_rail, for the
         * largest cnt - 1 of the sample (0 wraps to the largest) */
        uint32_t top = u32_max((uint32_t)in->ia_cnt - 1u, (uint32_t)in->ib_cnt - 1u);
        uint32_t m2;
        if (RARE(phase == 0u)) {
            /* A block starts: the verdicts of two blocks ago. Only now: until this block
             * starts the background may still be working on the block two before it (and
             * on this buffer's marks). */
            s->latched |= blk->res;
            blk->rail = 0u;
            blk->three = 0u;
        }
        if (in->three_phase != 0u) {
            top = u32_max(top, (uint32_t)in->ic_cnt - 1u);
            blk->three = in->three_phase;   /* for the background: nonzero */
        }
        {
            /* |id|, |iq| <= 2^15: each square <= 2^30, their sum <= 2^31 */
            const int32_t id = out->id_q15;
            const int32_t iq = out->iq_q15;
            const int32_t id2 = id * id;
            const int32_t iq2 = iq * iq;
            m2 = (uint32_t)id2 + (uint32_t)iq2;
        }
        /* ADC clipping: two samples in a row with a count at a rail. Overcurrent: two unrailed
         * samples in a row over the limit (a railed phase is not a measurement: CLIP's). */
        if (RARE((top >= c->adc_rail) || over_current(s, m2))) {
            const bool rail = top >= c->adc_rail;
            persist(s, &s->clip_run, rail, CLIP_RUN, OBS_ST_FAULT_CLIP);
            persist(s, &s->oc_run, !rail, OC_RUN, OBS_ST_FAULT_OVERCURRENT);
            if (rail) {
                blk->rail |= (uint32_t)1u << phase;   /* for the background */
            }
        } else {
            s->clip_run = 0u;
            s->oc_run = 0u;
        }
        /* The sample for the background (bg_sample), as it came (but for an angle count past
         * one turn: check_angle), with id and iq. */
        __builtin_memcpy(&e->in, in, sizeof e->in);
        __builtin_memcpy(e->dq, out, sizeof e->dq);
        check_angle(s, c, in->theta_cnt, e);
        if (RARE(phase == (DIAG_BLOCK - 1u))) {   /* the block's end: its ISUM mark */
            blk->isum = s->latched & OBS_ST_FAULT_ISUM;
        }
        if (RARE(s->latched != 0u)) {   /* nothing to add to the status without a fault */
            uint32_t lat = s->latched;
            if ((lat & ~OBS_ST_CALIB_FALLBACK) != 0u) {   /* a fault, not the note alone */
                lat |= OBS_ST_INVALID;
            }
            out->status |= lat;
        }
    }
}
