/* Files exchanged with the firmware images (board/README.md, "Replay on QEMU"):
 *   samples  24-byte records: ia_cnt, ib_cnt, ic_cnt, theta_cnt, three_phase, va_cnt, vb_cnt,
 *            vc_cnt, vdc_cnt, has_v, winding_c16 (obs_sample_t as the target lays it out), then
 *            the brake-light switch (HAL_BRAKE_*), each 16-bit little-endian (replay_sample_t of
 *            board/qemu_mps2_an386/replay.h)
 *   outputs  obs_output_t records, 72 bytes each: id_q15, iq_q15 (i16), tm .. vx (i32),
 *            status (u32), mass, grade, fbrake, flux, magnet (i32), little-endian (the struct
 *            as the target lays it out)
 * Target outputs and telemetry become rows of the estimates CSV with host_sim/io/estcsv.h, the
 * writer the host replay uses, so that the files compare byte for byte. */
#ifndef TARGET_IO_H
#define TARGET_IO_H

#include <stddef.h>
#include <stdio.h>
#include "frame.h"
#include "observer.h"

#define TARGET_SAMPLE_BYTES 24u
#define TARGET_OUTPUT_BYTES 72u

/* 0, or -1 if this host cannot read the images' files byte for byte (not little-endian). */
int target_io_check(void);

/* One record; 1 = read, 0 = clean end of file, -1 = a partial record at the end. */
int target_read_output(FILE *f, obs_output_t *o);
int target_write_output(FILE *f, const obs_output_t *o);   /* 0 or -1 */
/* One samples record: the converters' sample and the brake switch (HAL_BRAKE_*). 0 or -1. */
int target_write_sample(FILE *f, const obs_sample_t *s, unsigned brake);
/* One received-frames record (replay_rx_t of board/qemu_mps2_an386/replay.h): the sample after
 * whose period it arrives, identifier, length, 8 data bytes; u32 little-endian. 0 or -1. */
#define TARGET_RX_BYTES 20u
int target_write_rx(FILE *f, uint32_t sample, uint32_t id, uint32_t len, const uint8_t data[8]);

/* A telemetry capture, frame by frame (firmware/comm/frame.h): hunts for the sync, checks
 * version, length and CRC, resynchronises byte by byte after anything that fails, and counts
 * what it met. Constant memory. */
typedef struct {
    FILE *f;
    uint8_t buf[FRAME_BYTES];
    size_t have;                   /* bytes in buf */
    unsigned long long pos;        /* capture offset of buf[0] */
    unsigned long long good, lost, damaged, skipped;
    int have_seq;
    uint16_t last_seq;
} target_frames_t;

void target_frames_open(target_frames_t *r, FILE *f);
/* The next good frame: 1 with its fields, 0 at the end of the capture. strict: the first
 * skipped byte, damaged frame, sequence gap or cut-off end returns -1 instead, with
 * "BYTE: frame: why" in why. */
int target_frames_next(target_frames_t *r, int strict, uint16_t *seq, uint32_t *sample,
                       obs_output_t *o, char *why, size_t whylen);

/* The fields of obs_output_t, for reports ("tm_q31"), in declaration order. */
#define TARGET_OUTPUT_FIELDS 19u
const char *target_output_field(unsigned i);
/* Field i of o as a signed 64-bit value (status unsigned). */
long long target_output_value(const obs_output_t *o, unsigned i);

#endif
