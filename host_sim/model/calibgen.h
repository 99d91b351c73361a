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

/* Fill `c` (version and CRC set) and `fs` from validated params. Returns 0, or -1 with
 * "key: why" in err (e.g. a coefficient that cannot be represented in its format). */
int calibgen_build(const params_t *p, obs_calib_t *c, obs_scales_t *fs, char *err, size_t errlen);

/* Write `c` as a C source file defining `const obs_calib_t obs_calib` (for firmware builds),
 * with the full scales in a comment. Returns 0 or -1 on a write error. */
int calibgen_write_c(FILE *f, const obs_calib_t *c, const obs_scales_t *fs);

/* One observer output in SI units (flags = status). */
void calibgen_to_si(const obs_output_t *o, const obs_scales_t *fs, est_t *e);

#endif
