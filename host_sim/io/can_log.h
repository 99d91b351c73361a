/* CAN captures on the host: candump -l logs ("(1.010000) can0 3A0#0E031027F0D81027") and SLCAN
 * text ("t3A580E031027F0D810271234\r", as the QEMU board sends it on UART1), read line by line
 * and assembled into cycles of the message set (firmware/comm/can_msg.h) with the E2E checks.
 *
 * Time: a candump line carries its own. An SLCAN line carries ms modulo 60000; the reader
 * unwraps it and puts it on the transmit grid (cycle n at sample n * period_samples): that
 * is exact because a cycle lasts more than 1 ms (can.rate_hz <= 500 and pwm_hz >= 1000: at
 * least 1.5 ms) and the stamp is the sample time rounded down to a ms. */
#ifndef CAN_LOG_H
#define CAN_LOG_H

#include <stdio.h>
#include <stddef.h>
#include "estimates.h"
#include "can_msg.h"

/* The time of sample `sample` of a pwm_hz run in microseconds, floored. */
unsigned long long can_sample_us(unsigned long long sample, uint32_t pwm_hz);

/* The sample after whose PWM period a frame received at t_us reaches a board's background:
 * the first whose time (can_sample_us) is t_us or later (docs/xcp.md, "On the host"). */
unsigned long long can_rx_sample(unsigned long long t_us, uint32_t pwm_hz);

/* A received frame a board's slave can be given: a standard data frame (what an SLCAN "t"
 * line or the G474's filter passes), of can_reader_frame's dlc. */
int can_rx_standard(const can_frame_t *fr, int dlc);

/* One candump -l line of frame fr's first len data bytes (at most CAN_DLC) at time t_us.
 * Interface "can0". */
void can_log_line(FILE *f, const can_frame_t *fr, uint32_t len, unsigned long long t_us);

typedef struct {
    FILE *f;
    const char *path;
    const can_calib_t *calib;
    uint32_t pwm_hz;
    unsigned long line;
    int slcan;                     /* -1 not known yet, 0 candump, 1 SLCAN */
    unsigned long long ms_base;    /* SLCAN: ms added by unwrapping */
    uint32_t ms_last;
    int have_ms;
    /* The cycle being assembled. */
    est_t e;
    unsigned long long t_us;
    uint32_t have;                 /* bit m: message m is in */
    uint32_t counter;
    can_frame_t fr[CAN_N_MSGS];
    int have_counter;              /* a previous whole cycle's counter is known */
    uint32_t last_counter;
    unsigned long long last_t_us;  /* the previous whole cycle's time */
    unsigned long long cycles, frames, other_ids, bad_crc, lost, incomplete, bad_time;
} can_reader_t;

void can_reader_open(can_reader_t *r, FILE *f, const char *path, const can_calib_t *c,
                     uint32_t pwm_hz);

/* The first byte of the file says which format (peeked, not consumed): '(' candump, 't' or
 * 'T' SLCAN; line ends before it (an SLCAN capture that begins with the adapter's CR
 * acknowledgements) are skipped, and consumed. */
int can_capture_kind(FILE *f);   /* 1 CAN capture, 0 something else */

/* The next whole cycle: 1 with its estimates, time and CAN_N_MSGS frames, 0 at the end. A line that is neither
 * format is an error (-1, "LINE: why" in why). A CRC failure, a counter jump (cycles lost) or
 * an incomplete cycle is counted and reported in why with return 2 (the caller prints it and
 * goes on, or stops if strict); the frame or cycle is dropped. A whole cycle that is not later
 * than the one before (e.g. an SLCAN capture read with another rate than it was sent at) is
 * returned with a report in why. */
int can_reader_next(can_reader_t *r, est_t *e, unsigned long long *t_us, can_frame_t *frames,
                    char *why, size_t whylen);

/* The next line of a candump -l log as a frame, whatever its identifier (a log of received
 * frames: replay --can-rx): 1 with the frame, its data length (-1: a remote or CAN FD frame)
 * and time, 0 at the end, -1 with "LINE: why" in why for a line that is not candump or goes
 * back in time. (The reader's calib is not used: it may be NULL.) */
int can_reader_frame(can_reader_t *r, can_frame_t *fr, int *dlc, unsigned long long *t_us,
                     char *why, size_t whylen);

#endif
