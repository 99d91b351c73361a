/* Observer + diagnosis over a scenario slice (faultrun.h). */
#include "faultrun.h"

#include <math.h>
#include <stdio.h>
#include <string.h>
#include "diagrun.h"
#include "faultinj.h"
#include "sensing.h"

uint32_t fr_expected_bit(int kind)
{
    switch (kind) {
    case FI_OPEN_A: return OBS_ST_FAULT_OPEN_A;
    case FI_OPEN_B: return OBS_ST_FAULT_OPEN_B;
    case FI_OPEN_C: return OBS_ST_FAULT_OPEN_C;
    case FI_OFFSET_A:
    case FI_OFFSET_B:
    case FI_OFFSET_C: return OBS_ST_FAULT_OFFSET;
    case FI_CLIP: return OBS_ST_FAULT_CLIP;
    case FI_SENSOR_SUM: return OBS_ST_FAULT_ISUM;
    case FI_OVERCURRENT: return OBS_ST_FAULT_OVERCURRENT;
    case FI_ANGLE_JUMP: return OBS_ST_FAULT_ANGLE_JUMP;
    case FI_ANGLE_STUCK: return OBS_ST_FAULT_ANGLE_STUCK;
    case FI_INDEX_LOSS: return OBS_ST_FAULT_INDEX;
    default: return 0u;
    }
}

int fr_run(const params_t *p, const obs_calib_t *c, const cycle_t *cyc, const scen_opts_t *o,
           int three_phase, double t0_s, double t1_s, fr_result_t *r, char *err, size_t errlen)
{
    scen_t sc;
    scen_sample_t x;
    obs_state_t os;
    diagrun_t dr;
    double k0;
    int b, seen = 0;

    memset(r, 0, sizeof *r);
    for (b = 0; b < 32; b++) {
        r->first_s[b] = -1.0;
    }
    r->t_visible_s = -1.0;
    if (scen_init(&sc, p, cyc, o, err, errlen) != 0) {
        return -1;
    }
    /* Start at t0 directly: the scenario's angle comes from the exact distance, so a sample
     * does not depend on the ones before it (only the noise stream differs). */
    k0 = ceil((t0_s - cycle_start_s(cyc)) * p->sensing_pwm_hz - 1e-9);
    if (k0 > 0.0) {
        sc.k = (uint64_t)k0;
    }
    observer_init(&os, calib_accept(c, NULL));
    diagrun_init(&dr, c);
    while (scen_next(&sc, &x) && x.t_s <= t1_s) {
        obs_sample_t in;
        obs_output_t out = { 0 };   /* observer_step leaves the estimators' fields */
        uint32_t st;
        in.ia_cnt = rec_current_to_cnt(p, x.ia_A);
        in.ib_cnt = rec_current_to_cnt(p, x.ib_A);
        in.ic_cnt = three_phase ? rec_current_to_cnt(p, x.ic_A) : 0u;
        in.theta_cnt = fi_angle_cnt(p, x.theta_m_rad);
        in.three_phase = (uint16_t)(three_phase != 0);
        observer_step(&os, c, &in, &out);
        diagrun_step(&dr, c, &in, &out, 1);
        r->samples++;
        if (!seen && sc.o.fault.kind != FI_NONE && sc.o.fault.t_visible_s >= 0.0) {
            seen = 1;
            r->t_visible_s = sc.o.fault.t_visible_s;
            r->wm_visible_radps = x.wm_radps;
        }
        st = diag_status(&dr.d);
        if ((st & OBS_ST_FAULT_ALL) != 0u) {
            /* the current the cycle asks for, against diag's limit (3 sigma of noise below) */
            double lim_a = dr.d.oc_lim_q15 / 32768.0 * p->sensing_current_full_scale_a;
            int over = hypot(x.id_A, x.iq_A) >= lim_a - 3.0 * o->noise_a - 1.0;
            for (b = 0; b < 32; b++) {
                if ((st & (1u << b)) != 0u) {
                    if (r->first_s[b] < 0.0) {
                        r->first_s[b] = x.t_s;
                    }
                    r->latches[b]++;
                    r->justified[b] += (1u << b) == OBS_ST_FAULT_OVERCURRENT && over;
                }
            }
            diag_clear(&dr.d);
        }
    }
    if ((diag_status(&dr.d) & OBS_ST_CALIB_ALL) != 0u) {
        snprintf(err, errlen, "calibration refused (status 0x%08x)",
                 (unsigned)diag_status(&dr.d));
        return -1;
    }
    return 0;
}
