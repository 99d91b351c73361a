/* The host side of the CAN output (firmware/comm/can_msg.h): its calibration from the params,
 * the DBC that describes it, and the decoding of frames back into SI estimates. */
#ifndef CAN_DBC_H
#define CAN_DBC_H

#include <stdio.h>
#include <stddef.h>
#include "estimates.h"
#include "params.h"
#include "can_msg.h"

/* The SI value of one raw step of each CAN signal, in CAN_SIGNALS order; whether its raw value
 * is unsigned. */
extern const double can_factor[CAN_N_SIGNALS];
extern const int can_unsigned[CAN_N_SIGNALS];

/* Signal i's largest SI value (its range is +-this, or 0..this when unsigned), and its raw
 * "not available" value. */
double can_range(size_t i);
long can_raw_na(size_t i);

/* The CAN calibration of validated params and their full scales. 0, or -1 with "key: why". */
int can_calib_build(const params_t *p, const obs_scales_t *fs, can_calib_t *cc, char *err,
                    size_t errlen);

/* The signals whose full scale is beyond their CAN range (they saturate there on the bus), as
 * "name (full scale ...) saturates at ..." joined by "; " in buf. Returns how many. */
size_t can_saturating(const obs_scales_t *fs, char *buf, size_t len);

/* `const can_calib_t can_calib = {...};` for the generated calib.c. 0 or -1 (write error). */
int can_calib_write_c(FILE *f, const can_calib_t *cc);

/* The DBC of the message set, identifiers from cc's base_id (its XCP identifiers in the
 * comment), cycle time 1 / rate_hz. 0 or -1. */
int can_dbc_write(FILE *f, const can_calib_t *cc, double rate_hz);

/* Signals of message m (a frame already checked) into e, NAN for one "not available"; the
 * others are left alone. */
void can_unpack_si(const can_frame_t *fr, uint32_t m, est_t *e);

#endif
