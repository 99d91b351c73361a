/* The flux map's reader and compiler ([motor] flux_map; docs/params.md "Flux maps"): a CSV
 * `id_A,iq_A,psid_Wb,psiq_Wb`, one row per point of a rectangular grid (id the outer or the
 * inner loop, either axis ascending or descending), checked and compiled into the
 * calibration's fixed-point table (calib.h obs_fmap_t). */
#ifndef FMAPGEN_H
#define FMAPGEN_H

#include <stddef.h>
#include "calib.h"
#include "params.h"

#define FMAP_HEADER "id_A,iq_A,psid_Wb,psiq_Wb"

/* A map as read, axes ascending; psi[0] is psid, psi[1] psiq, each [id row][iq column]. */
typedef struct {
    unsigned n_id, n_iq;
    double id[OBS_FMAP_MAX], iq[OBS_FMAP_MAX];
    double psi[2][OBS_FMAP_MAX][OBS_FMAP_MAX];
} fmap_t;

/* Read and check a map: the header, every value a finite number, at most OBS_FMAP_MAX values
 * per axis, the axes monotone in the file's order and spanning 0, every grid point once,
 * psid increasing with id and psiq with iq. 0, or -1 with "FILE:LINE: field: why". */
int fmap_read(const char *path, fmap_t *m, char *err, size_t errlen);

/* The map's flux by bilinear interpolation (which = 0: psid, 1: psiq), its edge value
 * beyond the grid (the firmware's rule). */
double fmap_psi(const fmap_t *m, unsigned which, double id, double iq);

/* Phi of calib.h obs_fmap_t, Wb, at grid point (i, j) for the params' flux_wb, Ld, Lq: at
 * iq = 0 the limit of Delta-psiq / iq from the neighbouring columns. */
double fmap_phi(const fmap_t *m, const params_t *p, unsigned i, unsigned j);

/* max |Phi| over the grid, Wb (the torque's full scale covers it). */
double fmap_phi_max(const fmap_t *m, const params_t *p);

/* The table for the calibration, for current full scale fs_i (A) and the torque's factor of
 * iq per Wb, k_wb = kT FS(i) / FS(Tm) 2^31. 0, or -1 with "flux_map: why" (an axis point
 * beyond the current's full scale, or two that are one in Q15). */
int fmap_compile(const fmap_t *m, const params_t *p, double fs_i, double k_wb, obs_fmap_t *out,
                 char *err, size_t errlen);

#endif
