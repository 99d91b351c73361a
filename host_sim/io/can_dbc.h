/* The host side of the CAN output (firmware/comm/can_msg.h): its calibration from the params,
 * the DBC that describes it, and the decoding of frames back into SI estimates. */
#ifndef CAN_DBC_H
#define CAN_DBC_H

#include <stdio.h>
#include <stddef.h>
#include "estimates.h"
#include "params.h"
#include "can_msg.h"

/* The SI value of one raw step of each CAN signal, in CAN_SIGNALS order. */
extern const double can_factor[CAN_N_SIGNALS];

/* The CAN calibration of validated params and their full scales. 0, or -1 with "key: why". */
int can_calib_build(const params_t *p, const obs_scales_t *fs, can_calib_t *cc, char *err,
                    size_t errlen);

/* `const can_calib_t can_calib = {...};` for the generated calib.c. 0 or -1 (write error). */
int can_calib_write_c(FILE *f, const can_calib_t *cc);

/* The DBC of the message set, identifiers from base_id, cycle time 1 / rate_hz. 0 or -1. */
int can_dbc_write(FILE *f, uint32_t base_id, double rate_hz);

/* Signals of message m (a frame already checked) into e; the others are left alone. */
void can_unpack_si(const can_frame_t *fr, uint32_t m, est_t *e);

#endif
