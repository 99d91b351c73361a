/* The flux map's part of the torque (calib.h obs_fmap_t; docs/signals.md "The flux map"): the
 * observer's factor of iq at a current, evaluated by the background once per block (bilinear
 * in the table), so that the interrupt's torque stays two products (observer.h). */
#ifndef FLUXMAP_H
#define FLUXMAP_H

#include <stdint.h>
#include "fixed.h"
#include "calib.h"

/* tm_k_iq's factor (calib.h) at the current id, iq (Q15 of FS(i)): the magnet's part k_magnet
 * (calib tm_k_iq for the params' flux_wb; the flux estimate's factor, tm_k_iq times the flux
 * over flux_wb, once there is one) plus the map's Phi at (id, iq), bilinear in its grid and
 * its edge value beyond it; saturated to Q31 (above Q31_MIN). Without a map, k_magnet. */
q31_t fluxmap_tm_k_iq(const obs_calib_t *c, q15_t id, q15_t iq, q31_t k_magnet);

#endif
