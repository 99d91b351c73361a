/* The magnet's flux from the inverter's own voltages (docs/estimator.md "The magnet's flux"):
 * once per block, on one sample of it (its pole-voltage references, DC link, currents, angle
 * and speed: est_task_volt), the q-axis voltage equation
 *     vq = Rs iq + we (Ld id + lambda_f)
 * solved for lambda_f, with the inverter's dead time and device drop taken off each pole
 * voltage by its phase current's sign and Rs at the winding's temperature; gated to speeds
 * where the back-EMF dominates and filtered over seconds (the rotor heats over minutes). The
 * torque's factor follows the estimate; the magnet's temperature is the estimate through
 * lambda_f(T) = flux_wb (1 + beta (T - flux_ref_temp_c)). Formats: calib.h obs_flux_calib_t. */
#include "est_internal.h"
#include "trig.h"

#define INV_SQRT3_Q31 1239850262     /* 1/sqrt(3) 2^31 */
#define INV_3_Q32 1431655765         /* 1/3 2^32 */
#define SQRT3_Q30 1859775393         /* sqrt(3) 2^30 */

#define W16_MIN (-50 * 16)          /* winding_c16 taken within [-50, 250] degC */
#define W16_MAX (250 * 16)

/* Product of a V (or I, L) and a Q30 factor. */
static int32_t mul_q30(int32_t x, int32_t k)
{
    return (int32_t)fx_asr64((int64_t)x * k, EST_Q30_SH);
}

/* The winding's temperature (1/16 degC) less a reference (K), in the range taken. */
static int32_t w16_from(int32_t w16, int32_t ref_k)
{
    return fx_clamp32(w16, W16_MIN, W16_MAX) - fx_asr32(ref_k, 12u);
}

/* A pole voltage (V) less the inverter's loss dv (V) by the sign of its phase current. */
static int32_t pole_v(const obs_flux_calib_t *c, uint32_t cnt, int32_t vdc, int32_t dv, int32_t i)
{
    int64_t x = ((2 * (int64_t)cnt) - (int64_t)c->period) * (int64_t)vdc;
    int32_t v = est_mulk64(x, c->v_pole);
    if (i > 0) {
        v -= dv;
    } else if (i < 0) {
        v += dv;
    } else {
        /* no current: no loss */
    }
    return v;
}

/* The winding resistance's drop (V) of current i (I) at the winding's temperature, if known. */
static int32_t rs_drop(const obs_flux_calib_t *c, int32_t i, int32_t w16)
{
    int32_t r = est_mulk(i, c->rs);
    if (w16 != INT16_MIN) {
        r = mul_q30(r, EST_ONE_Q30 + (c->rs_a16 * w16_from(w16, c->rs_t)));
    }
    return r;
}

/* One sample's flux (L): its voltages in dq at the period's middle angle (the reference is of
 * the period that ends at the sample: half a period of rotation back). */
static int32_t flux_sample(const obs_calib_t *cal, const est_acc_t *a)
{
    const obs_flux_calib_t *c = &cal->flux;
    const obs_sample_t *s = &a->vs;
    const int32_t wm = a->v_wm;
    uint32_t th = (((uint32_t)s->theta_cnt * cal->angle_k) + cal->angle_half) * cal->pole_pairs;
    int32_t sn, cs, id, iq, ial, ibe, vdc, dv, va, vb, vc, val, vbe, vq, we;
    int64_t e;
    trig_sincos_q30(th, &sn, &cs);
    id = est_mulk(a->v_id, c->i_q15);
    iq = est_mulk(a->v_iq, c->i_q15);
    ial = mul_q30(id, cs) - mul_q30(iq, sn);   /* the sample's current in alpha, beta */
    ibe = mul_q30(id, sn) + mul_q30(iq, cs);
    vdc = est_mulk((int32_t)s->vdc_cnt, c->v_dc);
    dv = est_mulk(vdc, c->v_dt) + c->v_drop;
    va = pole_v(c, s->va_cnt, vdc, dv, ial);
    vb = pole_v(c, s->vb_cnt, vdc, dv, mul_q30(ibe, SQRT3_Q30) - ial);     /* 2 ib */
    vc = pole_v(c, s->vc_cnt, vdc, dv, -mul_q30(ibe, SQRT3_Q30) - ial);    /* 2 ic */
    val = fx_hi32((((int64_t)va * 2) - vb - vc) * (int64_t)INV_3_Q32);
    vbe = fx_hi32((((int64_t)vb - vc) * (int64_t)INV_SQRT3_Q31) * 2);
    trig_sincos_q30(th - (uint32_t)est_mulk(wm, c->half_ts), &sn, &cs);
    vq = mul_q30(vbe, cs) - mul_q30(val, sn);
    we = est_mulk(wm, c->we);
    e = ((int64_t)vq - rs_drop(c, iq, s->winding_c16)) * EST_ONE_Q24;
    return (we != 0) ? ((int32_t)(e / we) - est_mulk(id, c->ld)) : c->flux0;
}

/* The delivery's factor from the first estimate, against the flux the winding's temperature
 * says (a cold start: the magnet at the winding's temperature): 1 / factor, Q30. */
static int32_t delivery_inv(const obs_flux_calib_t *c, int32_t flux, int32_t w16)
{
    int32_t nominal = mul_q30(c->flux0, EST_ONE_Q30 + (c->beta16 * w16_from(w16, c->t_ref)));
    return (int32_t)(((int64_t)nominal * EST_ONE_Q30) / flux);
}

void est_flux_reset(est_flux_t *f, const obs_flux_calib_t *c)
{
    f->x = (int64_t)c->flux0 * EST_WIDE;
    f->n = 0u;
    f->inv_del = EST_ONE_Q30;
    f->last = c->flux0;
    f->k = 0;
    f->k_next = 0;
}

/* The block's update (a sample in the gate), then the outputs and the torque's factor (f->k, 0
 * while the params' flux holds). */
void est_flux_step(est_flux_t *f, const obs_calib_t *cal, const est_acc_t *a, est_result_t *r)
{
    const obs_flux_calib_t *c = &cal->flux;
    int32_t flux;
    const obs_sample_t *s = &a->vs;
    if ((s->has_v != 0u) && (s->vdc_cnt != 0u) && fx_outside(a->v_wm, (uint32_t)c->w_gate)) {
        uint32_t g = c->g_min;
        /* a sample's sanity bounds, 0.5 .. 1.5 flux0, not the torque's room: clipping noisy
         * samples there biased the mean (a 6-pole motor's room is 0.16 %: 2 % low) */
        int32_t x = fx_clamp32(flux_sample(cal, a), c->flux_min, (2 * c->flux0) - c->flux_min);
        f->last = x;
        if (f->n < c->n_est) {
            f->n++;
            g = (f->n > 1u) ? (0xFFFFFFFFu / f->n) : 0u;
            if (f->n == 1u) {
                f->x = (int64_t)x * EST_WIDE;
            }
        }
        f->x += ((int64_t)x - fx_hi32(f->x)) * (int64_t)g;
        if ((f->n == c->n_est) && (g != c->g_min) && (c->learn != 0u) &&
            (s->winding_c16 != INT16_MIN)) {   /* the first estimate, once */
            f->inv_del = delivery_inv(c, fx_hi32(f->x), s->winding_c16);
        }
    }
    flux = c->flux0;
    f->k = f->k_next;
    f->k_next = 0;
    if (f->n >= c->n_est) {
        flux = fx_hi32(f->x);
        f->k_next = est_mulk((flux < c->flux_max) ? flux : c->flux_max, c->tm_k);
        r->status |= OBS_ST_FLUX_EST;
    }
    r->flux_q31 = est_mulk(flux, c->o_flux);
    r->magnet_q31 = est_mulk(c->t_ref + est_mulk(mul_q30(flux, f->inv_del) - c->flux0, c->t_per_l),
                             c->o_magnet);
}
