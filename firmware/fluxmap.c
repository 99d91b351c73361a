/* The flux map's part of the torque (see fluxmap.h). Background task only: a loop and two
 * divisions per call, once per block. */
#include "fluxmap.h"

#define ONE_Q15 32768

/* The cell of an axis (n >= 2 points, strictly ascending: calib_check) that holds x, and x's
 * place in it, Q15 (0 .. 2^15): below the first point the first cell at 0, beyond the last
 * the last cell at 2^15, so that the table's edge holds beyond it. */
static uint32_t axis_cell(const int16_t *ax, uint32_t n, int32_t x, int32_t *f_q15)
{
    uint32_t i = 0u;
    int32_t lo, hi, xc;
    uint32_t into, span, f;
    while (((i + 2u) < n) && (x >= ax[i + 1u])) {
        i++;
    }
    lo = ax[i];
    hi = ax[i + 1u];
    xc = fx_clamp32(x, lo, hi);
    into = (uint32_t)xc - (uint32_t)lo;   /* < 2^16: the dividend is below 2^31 */
    span = (uint32_t)hi - (uint32_t)lo;   /* > 0: the axis ascends */
    f = (into << 15u) / span;
    *f_q15 = (int32_t)f;
    return i;
}

/* One row's value at iq's place fj, Q15 of an entry (|result| < 2^30). */
static int32_t row_at(const int16_t *row, int32_t fj)
{
    return ((int32_t)row[0] * (ONE_Q15 - fj)) + ((int32_t)row[1] * fj);
}

q31_t fluxmap_tm_k_iq(const obs_calib_t *c, q15_t id, q15_t iq, q31_t k_magnet)
{
    const obs_fmap_t *m = &c->fmap;
    int64_t k = k_magnet;
    if (m->n_id != 0u) {
        int32_t fi, fj;
        const uint32_t i = axis_cell(m->id_ax, m->n_id, id, &fi);
        const uint32_t j = axis_cell(m->iq_ax, m->n_iq, iq, &fj);
        const int64_t wi = (int64_t)ONE_Q15 - fi;
        const int64_t v = ((int64_t)row_at(&m->phi[i][j], fj) * wi) +
                          ((int64_t)row_at(&m->phi[i + 1u][j], fj) * fi);   /* Q30 of an entry */
        k += fx_rshr64(v, 30u - m->sh);
    }
    /* not Q31_MIN: the observer's products need a factor above it (calib_check) */
    return q31_sat((k < -(int64_t)Q31_MAX) ? -(int64_t)Q31_MAX : k);
}
