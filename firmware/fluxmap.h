/* The flux map's part of the torque (calib.h obs_fmap_t; docs/signals.md "The flux map"): the
 * observer's factor of iq at a current, evaluated by the background once per block (bilinear
 * in the table), so that the interrupt's torque stays two products (observer.h). */
#ifndef FLUXMAP_H
#define FLUXMAP_H

#include <stdint.h>
#include "fixed.h"
#include "calib.h"

/* The magnet's flux as the params give it, in the format of fluxmap_tm_k_iq's flux_q30. */
#define FLUXMAP_FLUX_NOMINAL ((int32_t)0x40000000)

/* tm_k_iq's factor (calib.h) at the current id, iq (Q15 of FS(i)): the magnet's part
 * tm_k_iq times flux_q30 (the magnet's flux over motor.flux_wb, Q30: FLUXMAP_FLUX_NOMINAL is
 * the params' flux), plus the map's Phi at (id, iq), bilinear in its grid and its edge value
 * beyond it; saturated to Q31. Without a map, tm_k_iq times flux_q30 alone: tm_k_iq itself
 * for FLUXMAP_FLUX_NOMINAL. */
q31_t fluxmap_tm_k_iq(const obs_calib_t *c, q15_t id, q15_t iq, int32_t flux_q30);

#endif
