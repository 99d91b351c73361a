/* The A2L (ASAM MCD-2 MC 1.6) of a firmware image, for an XCP master (firmware/comm/xcp.h):
 * written by the calibration compiler (`calib --a2l`) from the params, the full scales and the
 * linked image's symbols (arm-none-eabi-nm output). docs/formats.md, "A2L", has the
 * conventions.
 *
 * Addresses are a symbol's address plus a field's offset. The offsets are the host's offsetof;
 * a2l_write_check_c writes a C file that the target compiler compiles only if each of them is
 * the target's too (make a2l compiles it before writing the A2L). */
#ifndef A2L_H
#define A2L_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "calib.h"
#include "can_msg.h"
#include "estimates.h"

/* The image's objects the A2L points into. */
enum {
    A2L_SYM_VIEW,      /* xcp_view: the outputs' view (obs_output_t) the master measures */
    A2L_SYM_CAL_WORK,  /* xcp_cal_work: the working page (obs_calib_t, RAM) */
    A2L_SYM_CAL_REF,   /* obs_calib: the reference page (obs_calib_t, flash) */
    A2L_SYM_EPK,       /* xcp_epk: the EPK string (char array) */
    A2L_SYM_EST,       /* est: the estimators' state (est_state_t, est_task.c) */
    A2L_N_SYMS
};

extern const char *const a2l_sym_name[A2L_N_SYMS];

typedef struct {
    uint32_t addr[A2L_N_SYMS];
    uint32_t size[A2L_N_SYMS];   /* 0: the listing had no sizes (nm without -S) */
    int found[A2L_N_SYMS];
} a2l_syms_t;

/* Reads nm output ("ADDR [SIZE] TYPE NAME" lines; others are skipped) from f (named `path`).
 * Every symbol above must be there once with its expected size (when the listing has sizes).
 * 0, or -1 with "PATH[:LINE]: symbol: why" in err. */
int a2l_syms_read(FILE *f, const char *path, a2l_syms_t *s, char *err, size_t errlen);

typedef struct {
    const char *project;       /* PROJECT and MODULE name, the image's name */
    const char *epk;           /* the EPK string in the image at xcp_epk */
    const obs_calib_t *calib;  /* the calibration (rates) */
    const obs_scales_t *fs;    /* the full scales: the measurements' conversions */
    const can_calib_t *cc;     /* XCP identifiers */
    double can_rate_hz;        /* event 1's cycle */
    const a2l_syms_t *syms;
} a2l_in_t;

/* The A2L. 0, or -1 on a write error. */
int a2l_write(FILE *f, const a2l_in_t *in);

/* The C file that compiles only where the A2L's offsets and sizes are the compiler's. 0 or -1. */
int a2l_write_check_c(FILE *f);

/* The calibration's field list covers obs_calib_t, each field once, in order, without a gap;
 * every listed field's type has its member's size. 0, or -1 with the field and why in err. */
int a2l_tables_check(char *err, size_t errlen);

/* The `size` bytes at address `addr` of a 32-bit little-endian ELF image (its section
 * headers). 0, or -1 with "PATH: why" in err. */
int a2l_elf_read(const char *path, uint32_t addr, uint8_t *buf, uint32_t size, char *err,
                 size_t errlen);

#endif
