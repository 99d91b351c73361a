/* Recordings: what the ADC and the angle sensor delivered, one sample per PWM period, as a
 * CSV file or the compact binary format (README "File formats"). Readers and writers stream
 * with constant memory, so hours of 20 kHz data are fine.
 *
 * Reading: rec_open() picks the format by content (binary magic, or a .bin name) and yields
 * per sample the time and the obs_sample_t the observer takes. A CSV with physical columns
 * (t_s, ia_A, ib_A, [ic_A], theta_m_rad) is converted to counts exactly as the converters
 * would (rec_current_to_cnt, rec_angle_to_cnt: sensing.h); a raw CSV (t_s, ia_cnt, ib_cnt,
 * [ic_cnt], theta_cnt) and the binary format carry counts. Every other column is an "extra" (e.g. the
 * truth of a plant simulation), readable by name. The optional column/channel `brake` (the
 * brake-light switch, 0 or 1; binary: unsigned, scale 1, offset 0) is an input, not an extra:
 * rec_brake() gives it, HAL_BRAKE_UNKNOWN when the recording has none. Truth columns are named
 * like the estimates CSV columns (host_sim/io/estimates.h: "vx_mps", "Tm_Nm", ...) so tools can
 * pair them.
 *
 * Writing: rec_writer_open() chooses by name: "*.bin" binary, "-" CSV on stdout, "-.bin"
 * binary on stdout (a pipe: nothing is seeked), anything else CSV (counts, lossless). The file
 * appears under its name only when rec_writer_close() succeeds; until then it is a temp file
 * beside it. A binary stream cannot have its frame count patched at the end: a writer that
 * knows it announces it (rec_writer_expect), else the header says 0 = until end of file.
 *
 * Errors: every function that can fail fills `err` with "FILE:LINE: field: why" (CSV) or
 * "FILE: record N: field: why" (binary; N counts frames from 1, "header" for the header). */
#ifndef RECORDING_H
#define RECORDING_H

#include <stddef.h>
#include <stdint.h>
#include "hal.h"
#include "observer.h"
#include "params.h"

/* Longest error message any function here produces, with the file name. */
#define REC_ERR_MAX 1536

/* --- reader ---------------------------------------------------------------------------------- */

typedef struct rec_reader rec_reader_t;

/* Open `path` ("-" = stdin). `p` gives the sensing chain (pwm_hz, current_full_scale_a,
 * adc_bits, angle_bits): the sample period must match pwm_hz within 1 %, and a binary file's
 * channel scales must match the params. Returns NULL with `err` filled on failure. */
rec_reader_t *rec_open(const char *path, const params_t *p, char *err, size_t errlen);

/* Next sample: 1 = `t_s` and `s` filled, 0 = end of input, -1 = bad input (rec_error()).
 * `t_s` may be NULL (rec_time_s gives the time when it is wanted). */
int rec_read(rec_reader_t *r, double *t_s, obs_sample_t *s);
const char *rec_error(const rec_reader_t *r);
/* The time of the sample rec_read() returned last, as it gave it in `t_s` (NAN before the
 * first). */
double rec_time_s(const rec_reader_t *r);
/* Read every further frame of a binary recording through the generic path, which the fast one
 * (recording.c) must agree with: for the tests that compare the two. */
void rec_fast_path_off(rec_reader_t *r);

/* Samples returned so far (the index of the next one). */
uint64_t rec_count(const rec_reader_t *r);
/* 1 for the binary format, 0 for CSV. */
int rec_is_binary(const rec_reader_t *r);
/* 1 if three currents are recorded (ic present), else 0. */
int rec_three_phase(const rec_reader_t *r);
/* The nominal sample rate: the binary header's, or pwm_hz for CSV. */
double rec_rate_hz(const rec_reader_t *r);
/* Frames in the file if known up front (binary with a frame count), else 0. */
uint64_t rec_frames_hint(const rec_reader_t *r);

/* The brake-light switch in the sample rec_read() returned last: HAL_BRAKE_RELEASED (0),
 * HAL_BRAKE_PRESSED (1), or HAL_BRAKE_UNKNOWN if the recording has no `brake` column. */
unsigned rec_brake(const rec_reader_t *r);

/* Extra columns/channels: index by name (-1 if absent), name by index, and the physical value
 * in the sample rec_read() returned last. */
size_t rec_extra_count(const rec_reader_t *r);
const char *rec_extra_name(const rec_reader_t *r, size_t i);
int rec_extra_find(const rec_reader_t *r, const char *name);
double rec_extra_value(const rec_reader_t *r, size_t i);

void rec_close(rec_reader_t *r);

/* --- writer ---------------------------------------------------------------------------------- */

/* An extra channel: its name and, for the binary format, the physical value of one int16 LSB
 * (raw = round(value / scale), which must fit in -32768 .. 32767). CSV writes values as %.9g.
 * An extra named "brake" is the brake-light switch input instead: its value must be 0 or 1
 * (rec_write fails otherwise) and the binary channel is unsigned, scale 1 (`scale` ignored). */
typedef struct {
    const char *name;
    double scale;
} rec_channel_t;

typedef struct rec_writer rec_writer_t;

/* The inputs a recording carries beyond ia, ib and the angle (rec_writer_open's `inputs`; 1
 * and 0 are a three-phase and a two-phase recording, as ever). */
#define REC_W_THREE_PHASE 1   /* ic_cnt */
#define REC_W_VOLTAGES    2   /* va_cnt, vb_cnt, vc_cnt, vdc_cnt (from s, has_v ignored) */
#define REC_W_WINDING     4   /* winding_C (s->winding_c16 at or above -273.15 degC: not
                                 INT16_MIN, which means no sensor) */

/* Sample k is at t0_s + k / pwm_hz. `inputs`: REC_W_* or'ed. `extras` (n_extras of them, may
 * be NULL/0) are copied. */
rec_writer_t *rec_writer_open(const char *path, const params_t *p, int inputs, double t0_s,
                              const rec_channel_t *extras, size_t n_extras,
                              char *err, size_t errlen);
/* Announce the number of frames (> 0) before the first rec_write: the binary header carries it
 * from the start, so a reader of a stream knows it (rec_frames_hint) and can tell a stream cut
 * short; rec_writer_close fails unless exactly that many were written. 0, or -1 if called
 * late, twice or with 0. */
int rec_writer_expect(rec_writer_t *w, uint64_t frames);
/* One sample: counts from `s` (ic_cnt, the voltages, the winding as `inputs` said), `extra` the
 * n_extras values in physical units (may be NULL if n_extras is 0). 0, or -1 with `err`
 * filled. */
int rec_write(rec_writer_t *w, const obs_sample_t *s, const double *extra, char *err, size_t errlen);
/* Flush, fill in the frame count, rename into place; frees `w`. 0, or -1 with `err` filled
 * (the temp file is removed). */
int rec_writer_close(rec_writer_t *w, char *err, size_t errlen);
/* Give up: remove the temp file (CSV on stdout: end with a line "# ERROR: why"; binary on
 * stdout: just stop, short of the announced count); frees `w`. */
void rec_writer_abort(rec_writer_t *w, const char *why);

#endif
