/* The reader's state, shared by the reader API (recording.c) and the two formats' readers
 * (rec_csv.c, rec_bin.c), and what they call of each other. Both formats go through one buffer
 * of REC_BUF bytes filled by large freads, so a sample costs no system call and memory stays
 * constant however long the recording is. */
#ifndef REC_INTERNAL_H
#define REC_INTERNAL_H

#include "recording.h"
#include "rec_format.h"

#define REC_BUF      (1u << 20)   /* read buffer; also the longest CSV line */
#define REC_SLACK    8u           /* bytes after it: the CSV's NUL, the fast path's 8-byte load */
#define PERIOD_TOL   0.01         /* sample period vs 1/pwm_hz */

enum { FMT_CSV, FMT_BIN };

typedef struct {
    int is_signed;
    double scale, offset;
} bin_chan_t;

struct rec_reader {
    FILE *f;
    int own_f, fmt, three_phase, failed;
    char name[1024];
    char err[REC_ERR_MAX];
    /* sensing chain from the params */
    params_t p;
    double pwm_hz, i_fs;
    unsigned adc_bits, angle_bits;
    uint32_t adc_max, angle_max;
    uint64_t count;
    /* input buffer: bytes buf[pos .. len) are unread */
    unsigned char *buf;
    size_t pos, len;
    int eof;
    /* columns (CSV) or channels (binary) */
    size_t ncols;
    char col[REC_MAX_COLS][REC_NAME_LEN];
    int in_col[IN_N];            /* column/channel of each input, -1 if absent */
    size_t in_off[IN_N];         /* binary: byte offset of each input in a frame */
    size_t nextra;
    size_t extra_col[REC_MAX_COLS];
    int brake_col;               /* column/channel of the brake switch, -1 if absent */
    unsigned brake;              /* its value in the last sample: HAL_BRAKE_* */
    /* the inverter's voltages: all four columns/channels or none (has_v), counts or volts
     * (v_raw, CSV), and the winding temperature (-1: absent) */
    int has_v, v_raw, v_col[VIN_N], winding_col;
    size_t v_off, winding_off;   /* binary: byte offsets of va_cnt (the four in a row) and winding_C */
    uint32_t period_max, vdc_max;
    /* CSV */
    unsigned long line;
    int raw, t_col;
    double val[REC_MAX_COLS];
    double t_prev;
    /* binary */
    bin_chan_t chan[REC_MAX_COLS];
    size_t frame_bytes;
    double rate_hz, t0_s, period_s;
    uint64_t frames;
    const unsigned char *frame;   /* the frame last returned */
    size_t brake_off;             /* byte offset of the brake channel in a frame */
    /* the fast path (rec_read, bin_fast_setup, fast_update): the frames it may return,
     * [fast_next, fast_end) of buf, up to where the generic path has to look again (buffer end,
     * frame count; none for CSV, other layouts, after an error; pos stays behind meanwhile,
     * read_slow catches it up), and the masks of the inputs in a frame's first 8 bytes, read
     * as one word */
    const unsigned char *fast_next, *fast_end;
    int fast_layout;
    uint64_t fast_bad, fast_keep, fast_move;
    uint64_t fast_vdc_bad;        /* the mask of vdc_cnt in the voltages' word */
};

/* recording.c: what both formats' readers use. */
int rec_fail(rec_reader_t *r, const char *fmt, ...);
size_t rec_refill(rec_reader_t *r);
int rec_io_failed(rec_reader_t *r);
int rec_find_col(const rec_reader_t *r, const char *name);
void rec_list_extras(rec_reader_t *r);
int rec_set_brake(rec_reader_t *r, double v, const char *where);
/* The voltages' and the winding's columns/channels by name (at the header). */
void rec_find_voltages(rec_reader_t *r, const char *const names[VIN_N]);

/* rec_csv.c and rec_bin.c: the header at open (0, or -1 with the message), and the next
 * sample (as rec_read; the binary one is the fast path's generic fallback). */
int rec_csv_header(rec_reader_t *r);
int rec_csv_read(rec_reader_t *r, double *t_s, obs_sample_t *s);
int rec_bin_header(rec_reader_t *r);
int rec_bin_read(rec_reader_t *r, double *t_s, obs_sample_t *s);

#endif
