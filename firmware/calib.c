/* The one check of a calibration (calib.h). */
#include "calib.h"

#include <stdbool.h>
#include <stddef.h>
#include "crc32.h"

/* The CRC covers the bytes before crc32, so there must be no padding among them: the sum of
 * the member sizes is the offset of crc32 (a negative array size stops the build otherwise). */
typedef char calib_has_no_padding[(offsetof(obs_calib_t, crc32) ==
                                   2u * 4u + 2u * 8u + OBS_LIN_N * 8u + 28u * 4u +
                                   sizeof(obs_est_calib_t) + sizeof(obs_flux_calib_t) +
                                   sizeof(obs_fmap_t) &&
                                   sizeof(obs_fmap_t) == (3u * 4u) + (OBS_FMAP_MAX * 2u * 2u) +
                                   (OBS_FMAP_MAX * OBS_FMAP_MAX * 2u) &&
                                   sizeof(obs_lin_t) == 8u &&
                                   (sizeof(obs_est_calib_t) % 4u) == 0u &&
                                   (sizeof(obs_flux_calib_t) % 4u) == 0u) ? 1 : -1];

/* A flux map's axis: n points, strictly ascending (the background divides by their steps). */
static bool axis_ok(const int16_t *ax, uint32_t n)
{
    bool ok = (n >= 2u) && (n <= OBS_FMAP_MAX);
    uint32_t i;
    for (i = 1u; ok && (i < n); i++) {
        ok = ax[i] > ax[i - 1u];
    }
    return ok;
}

/* The flux map: none (both counts 0), or two ascending axes and a shift within range. */
static bool fmap_ok(const obs_fmap_t *m)
{
    return ((m->n_id == 0u) && (m->n_iq == 0u)) ||
           (axis_ok(m->id_ax, m->n_id) && axis_ok(m->iq_ax, m->n_iq) && (m->sh <= 16u));
}

/* The fields the diagnosis and the observer's input stage rely on: the params' ranges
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
    /* e_jump below half a turn, with room for the jump test's wrapped difference */
    if ((c->e_jump == 0u) || (c->e_jump >= 0x78000000u)) { bad = true; }
    if ((c->pll_kp <= 0) || (c->pll_ki <= 0) || (c->wm_shift > 30u)) { bad = true; }
    if ((int64_t)c->vx_lim <= 0) { bad = true; }
    /* the products of the closed forms need every coefficient above Q31_MIN */
    if ((c->tm_k_iq == Q31_MIN) || (c->tm_k_idiq == Q31_MIN)) { bad = true; }
    for (k = 0u; k < (size_t)OBS_LIN_N; k++) {
        if ((c->lin[k].k1 == Q31_MIN) || (c->lin[k].k2 == Q31_MIN)) { bad = true; }
    }
    /* the flux estimator divides by the flux (its bounds) and counts up to n_est */
    if ((c->flux.flux_min <= 0) || (c->flux.flux_max < c->flux.flux_min) || (c->flux.n_est == 0u)) {
        bad = true;
    }
    if (!fmap_ok(&c->fmap)) { bad = true; }
    return bad ? OBS_ST_CALIB_RANGE : 0u;
}

uint32_t calib_check(const obs_calib_t *c)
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

const obs_calib_t *calib_accept(const obs_calib_t *c, uint32_t *st)
{
    const uint32_t found = calib_check(c);
    if (st != NULL) {
        *st = found;
    }
    return (found == 0u) ? c : NULL;
}
