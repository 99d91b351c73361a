/* The RLS watching itself (estimator.h est_watch_t, docs/estimator.md "Self-watch"): after every
 * update, an error that stays implausible, an unknown held at its bound, or a covariance at its
 * floor while the residual stays high, each for watch_n updates in a row, resets what is wrong
 * and flags it (OBS_ST_EST_RESET) until watch_n updates in a row have had none of them; a reset
 * mass restarts its convergence count (OBS_ST_EST_CONVERGED), so it is not valid until then. */
#include <stddef.h>
#include "est_internal.h"

/* n + 1 while cond holds, else 0. */
static uint32_t run_of(uint32_t n, uint32_t cond)
{
    uint32_t r = 0u;
    if (cond != 0u) {
        r = n + 1u;
    }
    return r;
}

/* 1 if a condition has stood n updates in a row, the watch's span. */
static uint32_t stood(const obs_est_calib_t *c, uint32_t n)
{
    return (n >= c->watch_n) ? 1u : 0u;
}

/* The mass: back to the params' (val) or only its covariance reopened, the count from 0. */
static void mass_reset(est_mass_t *x, const obs_est_calib_t *c, uint32_t val)
{
    if (val != 0u) {
        x->x1 = c->x1_init;
        est_set_mass(x, c);
    }
    x->p1 = c->p1_max;
    x->updates = 0u;
}

/* The grade: back to the params' road angle (val) or only its covariance reopened; its slope
 * over distance (the carry's, the mass update's trend) starts from 0. */
static void grade_reset(est_state_t *s, const obs_est_calib_t *c, uint32_t val)
{
    est_mass_t *x = &s->mass;
    if (val != 0u) {
        x->x2 = c->x2_init;
        est_set_grade(x, c);
    }
    x->p2 = c->p2_max;
    s->brake.x2_lp = (int64_t)x->x2 * EST_WIDE;
}

void est_watch_rls(est_state_t *s, const obs_est_calib_t *c, int32_t e, const int32_t *e1)
{
    est_watch_t *w = &s->watch;
    est_mass_t *x = &s->mass;
    const int32_t ae = q31_abs_sat(e), high = c->watch_e / 4;
    uint32_t m_val, m_cov, g_val, g_cov;
    w->r += fx_mul_asr_sat(ae - w->r, c->watch_lp, EST_Q30_SH);
    if (e1 != NULL) {
        w->r1 += fx_mul_asr_sat(q31_abs_sat(*e1) - w->r1, c->watch_lp, EST_Q30_SH);
    }
    w->e_n = run_of(w->e_n, (ae > c->watch_e) ? 1u : 0u);
    /* the batch start owns x1 while it runs (its own bounds tell a spin) */
    /* at a bound: within 1/64 of it (the updates' noise moves it off and back) */
    w->m_n = run_of(w->m_n, (((x->x1 <= (c->x1_min + (c->x1_min / 64))) ||
                              (x->x1 >= (c->x1_max - (c->x1_max / 64)))) &&
                             (s->batch.phase != 1u)) ? 1u : 0u);
    w->g_n = run_of(w->g_n, (q31_abs_sat(x->gs) >= (c->gs_max - (c->gs_max / 64))) ? 1u : 0u);
    w->p1_n = run_of(w->p1_n, ((x->p1 <= c->p1_min) && (w->r1 > high)) ? 1u : 0u);
    w->p2_n = run_of(w->p2_n, ((x->p2 <= c->p2_min) && (w->r > high)) ? 1u : 0u);
    /* valid again after watch_n updates in a row with none of the conditions standing */
    if ((w->e_n | w->m_n | w->g_n | w->p1_n | w->p2_n) != 0u) {
        w->grade_wait = (w->grade_wait > 0u) ? c->watch_n : 0u;
    } else if (w->grade_wait > 0u) {
        w->grade_wait--;
    } else {
        /* no reset stands */
    }
    /* x2 takes up what a wrong mass leaves (one equation): a mass reset resets the grade */
    m_val = stood(c, w->e_n) | stood(c, w->m_n);
    m_cov = m_val | stood(c, w->p1_n);
    g_val = m_val | stood(c, w->g_n);
    g_cov = g_val | m_cov | stood(c, w->p2_n);
    if (m_cov != 0u) {
        mass_reset(x, c, m_val);
    }
    if (g_cov != 0u) {
        grade_reset(s, c, g_val);
        w->e_n = 0u;
        w->m_n = 0u;
        w->g_n = 0u;
        w->p1_n = 0u;
        w->p2_n = 0u;
        w->grade_wait = c->watch_n;
        w->resets++;
    }
}

uint32_t est_watch_status(const est_watch_t *w)
{
    return (w->grade_wait > 0u) ? OBS_ST_EST_RESET : 0u;
}
