/* Runs the fixed-point observer and the fault diagnosis (firmware/diag.h) on a synthesised
 * scenario slice, with or without an injected fault, and reports when each status bit latched:
 * the measurement behind `make faults` (build/host/faults) and tests/test_diag.c. */
#ifndef FAULTRUN_H
#define FAULTRUN_H

#include <stddef.h>
#include <stdint.h>
#include "cycle.h"
#include "observer.h"
#include "params.h"
#include "scenario.h"

typedef struct {
    double first_s[32];       /* first latch of each status bit (< 0: never) */
    uint32_t latches[32];     /* how often each bit latched (diag_clear after every latch) */
    uint32_t justified[32];   /* of those, how many the truth explains: the scenario itself
                                 asked for more current than the overcurrent limit */
    uint64_t samples;
    double t_visible_s;       /* when the injected fault first showed in the inputs (< 0: never) */
    double wm_visible_radps;  /* true rotor speed then */
} fr_result_t;

/* Samples with t in [t0_s, t1_s] of the scenario for `cyc` with options `o` (its fault
 * included); `three_phase`: ic recorded. Returns 0, or -1 with "why" in err. */
int fr_run(const params_t *p, const obs_calib_t *c, const cycle_t *cyc, const scen_opts_t *o,
           int three_phase, double t0_s, double t1_s, fr_result_t *r, char *err, size_t errlen);

/* The status bit that names the fault kind (a fi_kind_t), 0 for none. */
uint32_t fr_expected_bit(int kind);

#endif
