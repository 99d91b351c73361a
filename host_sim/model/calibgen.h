/* The calibration compiler's core: params (double, SI) in, the firmware's fixed-point
 * calibration and every signal's full scale out. Everything is computed in double here,
 * once; the firmware only multiplies and adds. */
#ifndef CALIBGEN_H
#define CALIBGEN_H

#include <stdio.h>
#include <stddef.h>
#include "params.h"
#include "estimates.h"
#include "observer.h"

/* Every field of obs_est_calib_t by kind, in order: U unsigned, S signed, K an est_k_t (for the
 * calibration compiler's C writer and its read-back test). */
#define EST_CALIB_FIELDS(U, S, K)                                                           \
    U(enable) U(decim) K(fd_tm) K(fd_wm) K(fd_regen) S(dm_mot) S(dm_regen) K(v_wm) K(air) S(kv_tb) S(k1_q32) S(k2_q24) S(gmu)  \
    S(x1_init) S(x2_init) S(x2_max) S(gs_init) S(gs_max) S(m0) S(dm) S(x1_min) S(x1_max) U(inv_m_sh) S(v_gate) S(v_move)      \
    S(v_stop) U(coast_max) U(rls_decim) U(rls_window) U(hold_blocks) S(lam1) S(lam2)         \
    S(p1_min) S(p1_max) S(p1_init) S(p2_min) S(p2_max) S(p2_init) S(exc_lp) S(exc_min) K(trend_k)       \
    U(batch_n) S(batch_lam) K(psi_a) K(u_mom) U(th_k) K(th_wm) K(v_th)                                \
    U(conv_updates) S(brake_det) S(carry_inv) S(carry_max) U(rest_blocks) U(blend) K(regen_m) S(regen_w) K(z_dv) K(u_mean) K(u_win) K(phi_u) K(mg) K(s_x2)   \
    K(fz_a2) K(fz_h) K(o_vx) K(o_ax) K(o_f) K(o_fz) K(o_m) K(o_fb) K(o_grade) K(slip_k) K(slip_pk) K(slip_tbc) U(slip_rear) K(aw_th) \
    U(sw_pressed_blocks) U(sw_stops) U(sw_sig_blocks) U(sw_edge_w) U(sw_edge_max) S(watch_e) U(watch_n) S(watch_lp)

/* Every field of obs_flux_calib_t likewise. */
#define FLUX_CALIB_FIELDS(U, S, K)                                                          \
    U(period) K(v_dc) K(v_pole) K(v_dt) S(v_drop) K(i_q15) K(rs) S(rs_t) S(rs_a16) K(we)    \
    K(half_ts) K(ld) S(w_gate) S(flux0) S(flux_min) S(flux_max) U(g_min) U(n_est) K(tm_k)    \
    K(t_per_l) S(t_ref) S(beta16) U(learn) K(o_flux) K(o_magnet)

/* Fill `c` (version and CRC set) and `fs` from validated params. Returns 0, or -1 with
 * "key: why" in err (e.g. a coefficient that cannot be represented in its format). */
int calibgen_build(const params_t *p, obs_calib_t *c, obs_scales_t *fs, char *err, size_t errlen);

/* Write `c` as a C source file defining `const obs_calib_t obs_calib` (for firmware builds),
 * with the full scales in a comment. Returns 0 or -1 on a write error. */
int calibgen_write_c(FILE *f, const obs_calib_t *c, const obs_scales_t *fs);

/* One observer output in SI units (flags = status). */
void calibgen_to_si(const obs_output_t *o, const obs_scales_t *fs, est_t *e);

#endif
